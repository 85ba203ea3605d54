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


ENERGY_DEFINITIONS = {
    "energy_absorbed_ft_lb": "E_i = integral of F_strut,i * stroke_rate_i dt from t = 0 to gear "
    "i's maximum stroke (ft lbf, trapezoid rule on history.csv's grid)",
    "strut_efficiency": "eta_i = E_i / (F_peak,i * s_peak,i): peak strut force up to the maximum "
    "stroke times the maximum stroke (1/2 for a linear spring); null if the gear never compressed",
    "n_z": "CG load factor n_z(t) = sum_i F_i(t) / W, F_i the deck's reaction on gear i, W the "
    "aircraft's weight (history.csv column n_z; 1 carries the weight)",
}
"""What metrics.json's energy, efficiency and n_z fields mean (written into it as `definitions`)."""


def still_deck(deck) -> bool:
    """Whether `deck` (a `Deck`) has no motion: every heave, pitch and roll amplitude is 0, so
    its displacement and velocity are 0 everywhere (a `[deck] model = "still"` config). Read on
    the host: evaluating such a deck op by op would cost ~30 small programs (0.3 s) for zeros."""
    names = ("heave_amplitude_ft", "pitch_amplitude_rad", "roll_amplitude_rad")
    return all(not np.any(np.asarray(getattr(deck, n))) for n in names)


def deck_under_gears_ft(deck, aircraft, time_s):
    """(n, G): the deck's displacement d_i(t) under each gear's position (x_i, y_i), ft, positive
    DOWN (docs/conventions.md); traceable (`saved_programs` computes it with the solve)."""
    import jax

    return jax.vmap(lambda t: deck.surface_ft(t, aircraft.gear_x_ft, aircraft.gear_y_ft)[0])(time_s)


def deck_velocity_at_spot(deck):
    """The deck's vertical velocity (ft/s, down +) at the touchdown spot at t = 0; traceable."""
    import jax.numpy as jnp

    zero = jnp.zeros(1)
    return deck.surface_ft(0.0, zero, zero)[1][0]


def deck_displacement_ft(deck, aircraft, time_s) -> np.ndarray:
    """`deck_under_gears_ft` on the host; zero for a still deck or None."""
    t = np.asarray(time_s)
    if deck is None or still_deck(deck):
        return np.zeros((t.size, len(aircraft.gear_names)))
    return np.asarray(deck_under_gears_ft(deck, aircraft, t))


def energy_metrics(traj, energy=None) -> dict:
    """metrics.json's per-gear `energy_absorbed_ft_lb`, `strut_efficiency` and
    `time_of_max_stroke_s`, and `peak_n_z`, from `energy` (`lj.strut_energy(traj)`, computed
    here when not given)."""
    from .._energy import strut_energy

    e = strut_energy(traj) if energy is None else energy
    names = traj.gear_names
    return {
        "energy_absorbed_ft_lb": _by_gear(names, e.energy_absorbed_ft_lb),
        "strut_efficiency": _by_gear(names, e.efficiency),
        "time_of_max_stroke_s": _by_gear(names, e.time_of_max_stroke_s),
        "peak_n_z": float(e.peak_n_z),
    }


def landing_metrics(traj, settings, stroke_ft=None, two_mass=False, energy=None) -> dict:
    """metrics.json of a landing, over t >= 0 (`write_landing` adds its `units` block). A
    gear that never touches has 0 peak force and smooth peak, and null (no such value) stroke
    and times. With `stroke_ft` (G,; None entries allowed): whether each gear reached its full
    stroke (`bottomed`: false for a gear that never touches, null only where no `stroke_ft`
    is given) and, for a two-mass (oleo) gear, whether having compressed it came back to
    top-out (`topped_out`, the strut at s <= 0 on the output grid), how far a bottomed strut
    went into its stop (`bottoming_stop_overrun_ft`) and `max_stroke_ft` at most the strut's
    stroke."""
    L = traj.loads
    names = traj.gear_names
    touched = np.asarray(L.touched)
    changes = []
    for t, y, act, locked in zip(
        np.asarray(traj.contact_change_s),
        np.asarray(traj.contact_change_state),
        np.asarray(traj.contact_change_active),
        np.asarray(traj.contact_change_locked),
    ):
        if np.isfinite(t):
            rigid = {"rigid_at_top_out_after": [n for n, a in zip(names, locked) if a]}
            changes.append(
                {
                    "t_s": float(t),
                    "in_contact_after": [n for n, a in zip(names, act) if a],
                    **(rigid if two_mass else {}),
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
    max_stroke = _by_gear(names, L.peak_stroke_ft, touched)
    if stroke_ft is not None and two_mass:
        # a strut's stroke ends at S: beyond it the bottoming stop is what gives (docs/oleo.md)
        over = {}
        for i, n in enumerate(names):
            over[n] = None if stroke_ft[i] is None else max(float(peak[i]) - stroke_ft[i], 0.0)
            if over[n] is not None and max_stroke[n] is not None:
                max_stroke[n] = min(max_stroke[n], stroke_ft[i])
        extra["bottoming_stop_overrun_ft"] = over
        # back at (or beyond) top-out after having compressed by more than 0.01 ft
        compressed = np.cumsum(s > 0.01, axis=0) > 0
        extra["topped_out"] = {
            n: bool(np.any(s[compressed[:, i], i] <= 0)) for i, n in enumerate(names)
        }
    return {
        **extra,
        "contact": settings.contact,
        "peak_force_lb": _by_gear(names, L.peak_force_lb),
        "max_stroke_ft": max_stroke,
        "first_contact_s": _by_gear(names, L.first_contact_s, touched),
        "time_of_peak_force_s": _by_gear(names, L.time_of_peak_force_s, touched),
        "smooth_peak_force_lb": _by_gear(names, L.smooth_peak_force_lb),
        "peak_load_factor": float(L.peak_load_factor),
        **energy_metrics(traj, energy),
        "definitions": ENERGY_DEFINITIONS,
        "contact_changes": changes,
        "solver_steps": int(L.n_steps),
        "settings": {
            "duration_s": settings.duration_s,
            "contact_width_ft": settings.contact_width_ft if settings.contact == "smooth" else None,
            "rtol": settings.tolerances[0],
            "atol": settings.tolerances[1],
        },
    }


def history_columns(traj, two_mass=False, deck_ft=None) -> dict[str, np.ndarray]:
    """history.csv's columns: time, CG state, per gear stroke, stroke rate, force (the deck's
    reaction; a two-mass gear adds strut force and tyre deflection) and, with `deck_ft` (n, G),
    the deck's displacement under it (ft, down +); n_z = sum F / W."""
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
        if deck_ft is not None:
            cols[f"{n}_deck_displacement_ft"] = np.asarray(deck_ft)[:, i]
    cols["n_z"] = np.asarray(traj.load_factor)
    return cols


def deck_velocity_at_spot_ft_s(deck) -> float:
    """`deck_velocity_at_spot` on the host; 0 for a still deck or None."""
    if deck is None or still_deck(deck):
        return 0.0
    return float(deck_velocity_at_spot(deck))


def write_landing(
    out_dir, traj, settings, title: str = "", stroke_ft=None, two_mass=False, sim=None, landed=None
) -> dict:
    """Write metrics.json (with its `units` block), history.csv and landing.png into
    `out_dir`; return the metrics.
    A two-mass gear's history adds each strut's force and tyre's deflection. With `sim` (the
    config's `Simulation`) the history and figure add the deck under each gear and the figure's
    title states the case (sink, attitude, deck, deck speed at contact). `landed`: the energies
    and deck motion already computed with `traj` (`saved_programs.landing_saved`); a still
    deck's are the zeros they are either way."""
    from . import figure_process
    from .plots import case_title, deck_label

    out = Path(out_dir)
    energy = None if landed is None else landed.energy
    metrics = with_units(landing_metrics(traj, settings, stroke_ft, two_mass, energy))
    deck_ft = None
    if sim is not None:
        if landed is None or still_deck(sim.deck):
            deck_ft = deck_displacement_ft(sim.deck, sim.aircraft, traj.time_s)
            deck_v0 = deck_velocity_at_spot_ft_s(sim.deck)
        else:
            deck_ft, deck_v0 = np.asarray(landed.deck_ft), float(landed.deck_velocity_ft_s)
        case = case_title(sim.touchdown, deck_label(sim.resolved.get("deck")), deck_v0)
        title = f"{title}: {case}" if title else case
    _io.write_json(out / "metrics.json", metrics)
    _io.write_csv(out / "history.csv", history_columns(traj, two_mass, deck_ft))
    eff = [np.nan if v is None else v for v in metrics["strut_efficiency"].values()]
    _io.write_atomic(out / "landing.png", figure_process.landing_png(traj, title, deck_ft, eff))
    return metrics
