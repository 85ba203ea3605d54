"""Metrics, tables and figures of one simulated landing (written by `landing-jax simulate`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import files as _io
from .units import with_units


def _by_gear(names, values, touched=None):
    values = np.asarray(values, float)
    out = {}
    for i, n in enumerate(names):
        v = float(values[i])
        out[n] = v + 0.0 if (np.isfinite(v) and (touched is None or touched[i])) else None
    return out


def landing_metrics(traj, settings, stroke_ft=None, two_mass=False) -> dict:
    """metrics.json of a landing, over t >= 0 (`write_landing` adds its `units` block). A
    gear that never touches has 0 peak force and smooth peak, and null (no such value) stroke
    and times. With `stroke_ft` (G,; None entries allowed): whether each gear reached its full
    stroke (`bottomed`: false for a gear that never touches, null only where no `stroke_ft`
    is given) and, for a two-mass (oleo) gear, whether having compressed it came back to
    top-out (`topped_out`, the strut at s <= 0 on the output grid)."""
    L = traj.loads
    names = traj.gear_names
    touched = np.asarray(L.touched)
    changes = []
    for t, y, act in zip(
        np.asarray(traj.contact_change_s),
        np.asarray(traj.contact_change_state),
        np.asarray(traj.contact_change_active),
    ):
        if np.isfinite(t):
            changes.append(
                {
                    "t_s": float(t),
                    "in_contact_after": [n for n, a in zip(names, act) if a],
                    "state": dict(
                        zip(
                            (
                                "z_ft",
                                "theta_rad",
                                "phi_rad",
                                "z_dot_ft_s",
                                "theta_dot_rad_s",
                                "phi_dot_rad_s",
                            ),
                            map(float, y),
                        )
                    ),
                }
            )
    extra = {}
    if stroke_ft is not None:
        s, peak = np.asarray(traj.stroke_ft), np.asarray(L.peak_stroke_ft)
        extra["bottomed"] = {
            n: None if stroke_ft[i] is None else bool(touched[i] and peak[i] >= stroke_ft[i])
            for i, n in enumerate(names)
        }
    if stroke_ft is not None and two_mass:
        # back at (or beyond) top-out after having compressed by more than 0.01 ft
        compressed = np.cumsum(s > 0.01, axis=0) > 0
        extra["topped_out"] = {
            n: bool(np.any(s[compressed[:, i], i] <= 0)) for i, n in enumerate(names)
        }
    return {
        **extra,
        "contact": settings.contact,
        "peak_force_lb": _by_gear(names, L.peak_force_lb),
        "max_stroke_ft": _by_gear(names, L.peak_stroke_ft, touched),
        "first_contact_s": _by_gear(names, L.first_contact_s, touched),
        "time_of_peak_force_s": _by_gear(names, L.time_of_peak_force_s, touched),
        "smooth_peak_force_lb": _by_gear(names, L.smooth_peak_force_lb),
        "peak_load_factor": float(L.peak_load_factor),
        "contact_changes": changes,
        "solver_steps": int(L.n_steps),
        "settings": {
            "duration_s": settings.duration_s,
            "contact_width_ft": settings.contact_width_ft if settings.contact == "smooth" else None,
            "rtol": settings.tolerances[0],
            "atol": settings.tolerances[1],
        },
    }


def history_columns(traj, two_mass=False) -> dict[str, np.ndarray]:
    q, qd = np.asarray(traj.q), np.asarray(traj.q_dot)
    cols = {
        "time_s": np.asarray(traj.time_s),
        "z_ft": q[:, 0],
        "theta_rad": q[:, 1],
        "phi_rad": q[:, 2],
        "z_dot_ft_s": qd[:, 0],
        "theta_dot_rad_s": qd[:, 1],
        "phi_dot_rad_s": qd[:, 2],
    }
    for i, n in enumerate(traj.gear_names):
        cols[f"{n}_stroke_ft"] = np.asarray(traj.stroke_ft)[:, i]
        cols[f"{n}_stroke_rate_ft_s"] = np.asarray(traj.stroke_rate_ft_s)[:, i]
        cols[f"{n}_force_lb"] = np.asarray(traj.force_lb)[:, i]
        if two_mass:
            cols[f"{n}_strut_force_lb"] = np.asarray(traj.strut_force_lb)[:, i]
            cols[f"{n}_tyre_deflection_ft"] = np.asarray(traj.tyre_deflection_ft)[:, i]
    cols["load_factor"] = np.asarray(traj.load_factor)
    return cols


def write_landing(out_dir, traj, settings, title: str = "", stroke_ft=None, two_mass=False) -> dict:
    """Write metrics.json (with its `units` block), history.csv and landing.png into
    `out_dir`; return the metrics.
    A two-mass gear's history adds each strut's force and tyre's deflection."""
    from .plots import landing_figure

    out = Path(out_dir)
    metrics = with_units(landing_metrics(traj, settings, stroke_ft, two_mass))
    _io.write_json(out / "metrics.json", metrics)
    _io.write_csv(out / "history.csv", history_columns(traj, two_mass))
    _io.save_figure(landing_figure(traj, title), out / "landing.png")
    return metrics
