"""`kind = "reproduce_paper"`: Kolar (2003) reproduced, number by number.

The paper's aircraft (`[aircraft] preset = "kolar2003"`) touches down at its sink rate of 24.6 ft/s
on a still deck, right main first, then left main, then nose (the paper's sequence), with
undamped linear gear and lift equal to weight (its eq. 9 has no damping or gravity). The run

1. lists every contact phase with the eigenvalues of M^-1 K_A ((rad/s)^2; the paper's single-point
   value is "omega1 = 3106 rad/sec", which is omega^2);
2. integrates the landing in exact mode (events located by diffrax) and solves it again by the
   paper's own method, phase-by-phase mode superposition (`lj.modal_landing`, NumPy closed form):
   first-contact times tau1 (left main) and tau2 (nose), the state at every phase change, peak
   loads and strokes, each compared between the two;
3. compares every number the paper prints that the model can compute (the eigenvalue, tau1,
   tau2, the states (10) and (11), the zero crossings read off its Figs. 4 and 7) in
   `metrics.json["comparison"]`, a match meaning agreement to the paper's printed rounding;
4. studies the attitude, which the paper does not give (`attitude_study`): phase I's motion
   relative to touchdown does not depend on the attitude (linearised kinematics), so tau1 fixes
   the roll; with that roll it finds the highest pitch at which the nose touches at all, and so
   the latest tau2 the paper's sequence allows;
5. optionally repeats the landing with dampers (`damped`), exact mode only (the modal solution is
   for undamped gear).

Writes metrics.json, phases.csv, history.csv and the figures kolar2003_phases.png (the paper's
Figs. 2-12 as panels: one column per phase, modal closed form as lines, exact mode as dots),
kolar2003_landing.png (the whole landing with phase boundaries) and, when damped,
kolar2003_damped.png.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from landing_jax import bisect_root
from landing_jax.io import files as _io
from landing_jax.io.plots import pyplot as _plt
from landing_jax.io.schema import ConfigError, Key, non_negative, positive, validate, where
from landing_jax.io.units import with_units

METRICS_UNITS = {
    "comparison": "each row's `unit` (relative_difference: 1)",
    "comparison_summary": "rows",
    "roll_deg_for_paper_tau1": "deg, positive right-wing-down",
    "peak_force_change_vs_undamped": "1 (relative change)",
    "max_abs_state_difference_at_phase_changes": "state units (ft, rad, ft/s, rad/s)",
    "max_rel_peak_force_difference": "1 (relative)",
    "max_rel_peak_stroke_difference": "1 (relative)",
    "phase": "phase index (from 0)",
}
"""metrics.json's fields without a unit suffix (`landing_jax.io.units`)."""

KIND = "reproduce_paper"

SCHEMA = {
    "attitude_study": Key(bool, True, None, "true or false"),
    "damped": Key(bool, False, None, "true or false"),
    "damping_main_lb_s_ft": non_negative(3000.0, " (lbf s/ft, each main gear, damped run)"),
    "damping_nose_lb_s_ft": non_negative(1500.0, " (lbf s/ft, nose gear, damped run)"),
    "modal_scan_step_s": positive(2e-5, " (s, grid on which the modal solution seeks events)"),
    "phase_plot_points": Key(int, 400, lambda v: 10 <= v <= 100_000, "an integer in [10, 1e5]"),
    "figures": Key(bool, True, None, "true or false"),
}
"""`[reproduce]`: what to add to the paper's undamped landing, and how finely to resolve it."""

MAX_SCAN_POINTS = 10_000_000
"""Most grid points of the modal solution's event scan (duration_s / modal_scan_step_s)."""

SEQUENCE = ("right_main", "left_main", "nose")
"""The paper's contact order (its section 3)."""

STATE_KEYS = ("z_ft", "theta_rad", "phi_rad", "z_dot_ft_s", "theta_dot_rad_s", "phi_dot_rad_s")

# What the paper prints, as printed (the string gives its rounding). States (10) and (11) are in
# inches and radians, as in the paper.
PAPER_EIGENVALUE = "3106"  # "omega1 = 3106 rad/sec": the non-zero eigenvalue of phase I
PAPER_TAU1_S = "0.008"  # section 3 and Fig. 4 ("t1 = 0.008 secs.")
PAPER_TAU2_S = "0.186"  # Fig. 7 ("zero cross-over at t = 0.186 sec")
PAPER_STATE_TAU1 = dict(
    z_in="1.9215",
    theta_rad="0.1211",
    phi_rad="0.0517",
    z_dot_in_s="219.84",
    theta_dot_rad_s="-0.1984",
    phi_dot_rad_s="-3.2858",
)  # eq. (10)
PAPER_STATE_TAU2 = dict(
    z_in="1.0069",
    theta_rad="-0.0419",
    phi_rad="0.000",
    z_dot_in_s="12.368",
    theta_dot_rad_s="-0.8243",
    phi_dot_rad_s="-0.00609",
)  # eq. (11)


# --- configuration -------------------------------------------------------------------------


def _sim(raw: dict, source: str):
    from landing_jax.io.config import simulation_from_config

    return simulation_from_config(raw, source, sections=("reproduce",))


def _check_model(sim, source: str) -> None:
    """The paper's case: exact contact, still deck, undamped gear, the tricycle, RM lowest."""
    settings, resolved = sim.settings, sim.resolved
    if settings.contact != "exact":
        raise ConfigError(
            f"{where(source, 'solver', 'contact')} = {settings.contact!r}: the reproduction "
            'locates each phase change exactly; set contact = "exact"'
        )
    if resolved["deck"]["model"] != "still":
        raise ConfigError(
            f"{where(source, 'deck', 'model')} = {resolved['deck']['model']!r}: the paper's "
            'landing (and its modal solution) is on a still deck; set model = "still"'
        )
    names = sim.aircraft.gear_names
    if set(names) != set(SEQUENCE):
        raise ConfigError(
            f"{source}: [gear]: the paper's tricycle has gears {', '.join(SEQUENCE)}; "
            f"this config has {', '.join(names)}"
        )
    for name, g in resolved["gear"].items():
        if g["damping_lb_s_ft"] != 0:
            raise ConfigError(
                f"{where(source, 'gear.' + name, 'damping_lb_s_ft')} = {g['damping_lb_s_ft']!r}: "
                "the paper's gear is undamped (its modal solution needs 0); for a damped "
                "comparison set [reproduce] damped = true"
            )
    if resolved["touchdown"]["gap_ft"] != 0:
        raise ConfigError(
            f"{where(source, 'touchdown', 'gap_ft')} = {resolved['touchdown']['gap_ft']!r}: the "
            "paper's times count from the right main's touchdown at t = 0; set gap_ft = 0"
        )
    w0 = _initial_heights(sim)
    rm, lm, n = (names.index(x) for x in SEQUENCE)
    if not (w0[rm] > w0[lm] and w0[rm] > w0[n]):
        raise ConfigError(
            f"{where(source, 'touchdown')} pitch_deg, roll_deg: the paper's landing starts on "
            "the right main alone; this attitude puts "
            f"{names[int(np.argmax(w0))]} lowest (needs roll_deg > 0 and the nose above the "
            "right main)"
        )


def _initial_heights(sim) -> np.ndarray:
    """w_i(0) = g_i . q(0) (ft, down): the lowest gear (largest w) touches first."""
    g = np.asarray(sim.aircraft.gear_matrix(), float)
    return g @ np.asarray(sim.touchdown.initial_state(), float)[:3]


def check(raw: dict, source: str) -> dict:
    """Validate a `reproduce_paper` config without running anything; return it resolved."""
    if raw.get("kind", KIND) != KIND:
        raise ConfigError(f"{source}: kind = {raw.get('kind')!r}: this module runs {KIND!r}")
    sim = _sim(raw, source)
    r = validate(raw.get("reproduce", {}), SCHEMA, source, "reproduce")
    step, duration = r["modal_scan_step_s"], sim.settings.duration_s
    if not (step < duration and duration / step <= MAX_SCAN_POINTS):
        raise ConfigError(
            f"{where(source, 'reproduce', 'modal_scan_step_s')} = {step!r}: expected a step "
            f"shorter than [solver] duration_s = {duration!r} and at least duration_s / "
            f"{MAX_SCAN_POINTS:.0e} (a scan of at most {MAX_SCAN_POINTS:.0e} points)"
        )
    _check_model(sim, source)
    return dict(sim.resolved, reproduce=r)


# --- small numerical helpers ---------------------------------------------------------------


def _modal_state(modal, t):
    """(len(t), 6) closed-form state of the modal solution at times t (across phases)."""
    t = np.atleast_1d(np.asarray(t, float))
    out = np.empty((t.size, 6))
    for k, ph in enumerate(modal.phases):
        last = k == len(modal.phases) - 1
        sel = (t >= ph.t_start_s) & ((t < ph.t_end_s) | last)
        if sel.any():
            out[sel] = ph.state(t[sel])
    return out


def _first_zero_crossing(modal, index, t_end, step):
    """First time state[index] changes sign from its value at t = 0 (None: not before t_end)."""
    grid = np.arange(0.0, t_end + step, step)
    grid = np.minimum(grid, t_end)
    values = _modal_state(modal, grid)[:, index]
    sign0 = np.sign(values[0]) or np.sign(values[1])
    bad = np.flatnonzero(np.sign(values) == -sign0)
    if bad.size == 0:
        return None
    j = int(bad[0])
    return bisect_root(lambda tt: _modal_state(modal, [tt])[0, index], grid[j - 1], grid[j])


def _decimals(text: str) -> int:
    return len(text.split(".")[1]) if "." in text else 0


def _row(quantity, unit, paper_text, ours, note, source_in_paper, case):
    """One comparison row; `matches`: |ours - paper| within half a unit of the paper's last
    printed digit (the paper's rounding)."""
    paper = float(paper_text)
    tol = 0.5 * 10.0 ** (-_decimals(paper_text))
    ours = None if ours is None else float(ours)
    diff = None if ours is None else ours - paper
    rel = None if (ours is None or paper == 0) else diff / abs(paper)
    matches = bool(ours is not None and abs(diff) <= tol * (1 + 1e-12))
    return {
        "quantity": quantity,
        "unit": unit,
        "paper": paper,
        "paper_as_printed": paper_text,
        "landing_jax": ours,
        "absolute_difference": diff,
        "relative_difference": rel,
        "tolerance": tol,
        "matches": matches,
        "source_in_paper": source_in_paper,
        "case": case,
        "note": ("Matches to the paper's rounding; " if matches else "Does not match; ") + note,
    }


def _state_dict(y) -> dict:
    return dict(zip(STATE_KEYS, map(float, y)))


def _paper_units(y) -> dict:
    """A state in the paper's units for eqs. (10) and (11): inches, radians."""
    y = np.asarray(y, float)
    return dict(
        z_in=12 * y[0],
        theta_rad=y[1],
        phi_rad=y[2],
        z_dot_in_s=12 * y[3],
        theta_dot_rad_s=y[4],
        phi_dot_rad_s=y[5],
    )


def _log(progress, msg):
    """A progress line, on stderr (as every command's stage lines)."""
    if progress:
        print(msg, file=sys.stderr, flush=True)


# --- the landing, by both methods ------------------------------------------------------------


def _phases(aircraft, touchdown, traj, modal, n_dense):
    """Phase table of the exact trajectory, with eigenvalues and the modal solution beside it."""
    import landing_jax as lj

    names = aircraft.gear_names
    duration = float(traj.time_s[-1])
    events = np.asarray(traj.contact_change_s, float)
    keep = np.isfinite(events)
    t_events = events[keep]
    states = np.asarray(traj.contact_change_state, float)[keep]
    actives = np.asarray(traj.contact_change_active, bool)[keep]
    first = np.asarray(traj.loads.first_contact_s, float)
    active0 = first <= 0.0  # undamped, still deck: the gears touching at t = 0
    starts = np.concatenate([[0.0], t_events])
    ends = np.concatenate([t_events, [duration]])
    y_starts = np.concatenate([np.asarray(touchdown.initial_state(), float)[None], states])
    sets = np.concatenate([active0[None], actives])
    g = np.asarray(aircraft.gear_matrix(), float)
    k = np.asarray(aircraft.gear.stiffness_lb_ft, float)
    datum = modal.stroke_datum_ft
    rows = []
    for i in range(len(starts)):
        in_contact = tuple(n for n, a in zip(names, sets[i]) if a)
        lam = np.asarray(lj.phase_eigenvalues(aircraft, in_contact), float)
        mp = modal.phases[i] if i < len(modal.phases) else None
        row = {
            "phase": i,
            "in_contact": list(in_contact),
            "t_start_s": float(starts[i]),
            "t_end_s": float(ends[i]),
            "duration_s": float(ends[i] - starts[i]),
            "eigenvalues_rad2_s2": [float(v) for v in lam],
            "frequencies_rad_s": [float(math.sqrt(max(v, 0.0))) for v in lam],
            "state_start": _state_dict(y_starts[i]),
            "modal": None,
        }
        if mp is not None:
            tt = np.linspace(mp.t_start_s, mp.t_end_s, n_dense)
            dense = mp.state(tt)
            stroke = dense[:, :3] @ g.T - datum
            force = np.where(sets[i][None], k * stroke, 0.0)
            row["modal"] = {
                "in_contact": list(mp.in_contact),
                "t_start_s": float(mp.t_start_s),
                "t_end_s": float(mp.t_end_s),
                "state_start": _state_dict(mp.state_start),
                "eigenvalues_rad2_s2": [float(v) for v in mp.eigenvalues],
                "peak_force_lb": {n: float(force[:, j].max()) for j, n in enumerate(names)},
                "peak_stroke_ft": {n: float(stroke[:, j].max()) for j, n in enumerate(names)},
            }
        rows.append(row)
    return rows


def _cross_check(phases, traj, modal) -> dict:
    """Exact mode (diffrax events) against the modal closed form, phase by phase."""
    n = min(len(phases), len(modal.phases))
    same_sets = len(phases) == len(modal.phases) and all(
        set(p["in_contact"]) == set(p["modal"]["in_contact"]) for p in phases
    )
    dt = [abs(p["t_end_s"] - p["modal"]["t_end_s"]) for p in phases[: n - 1]]
    dy = [
        max(abs(p["state_start"][k] - p["modal"]["state_start"][k]) for k in STATE_KEYS)
        for p in phases[1:n]
    ]
    f_exact = np.asarray(traj.loads.peak_force_lb, float)
    s_exact = np.asarray(traj.loads.peak_stroke_ft, float)
    first = np.asarray(traj.loads.first_contact_s, float)
    both = np.isfinite(first) & np.isfinite(modal.first_contact_s)
    touched = f_exact > 0
    return {
        "phase_sets_agree": bool(same_sets),
        "max_abs_phase_change_time_difference_s": float(max(dt, default=0.0)),
        "max_abs_state_difference_at_phase_changes": float(max(dy, default=0.0)),
        "max_abs_first_contact_difference_s": float(
            np.max(np.abs(first[both] - modal.first_contact_s[both]), initial=0.0)
        ),
        "same_gears_touch": bool(
            np.array_equal(np.isfinite(first), np.isfinite(modal.first_contact_s))
        ),
        "max_rel_peak_force_difference": float(
            np.max(np.abs(f_exact[touched] / modal.peak_force_lb[touched] - 1), initial=0.0)
        ),
        "max_rel_peak_stroke_difference": float(
            np.max(np.abs(s_exact[touched] / modal.peak_stroke_ft[touched] - 1), initial=0.0)
        ),
    }


def _by_gear(names, values):
    return {n: (float(v) if np.isfinite(v) else None) for n, v in zip(names, values)}


def _taus(names, first):
    """tau1, tau2: first contacts of the second and third gear of the paper's sequence."""
    lm, n = names.index("left_main"), names.index("nose")
    f = lambda v: float(v) if np.isfinite(v) else None
    return f(first[lm]), f(first[n])


# --- the attitude the paper leaves open ------------------------------------------------------


def _attitude_study(aircraft, touchdown, modal, settings, scan, simulate_exact):
    """Roll from tau1; the highest pitch with a nose touchdown, and the latest tau2."""
    import equinox as eqx
    import jax.numpy as jnp

    import landing_jax as lj

    names = aircraft.gear_names
    rm, lm, n = (names.index(x) for x in SEQUENCE)
    g = np.asarray(aircraft.gear_matrix(), float)
    x = np.asarray(aircraft.gear_x_ft, float)
    y = np.asarray(aircraft.gear_y_ft, float)
    tau1 = float(PAPER_TAU1_S)
    # Phase I (right main alone) depends on the touchdown rates and the gap only, not on the
    # attitude: delta_LM(t) = dw_LM(t) - (w_RM(0) - w_LM(0)) - gap, and
    # w_RM(0) - w_LM(0) = -(x_RM - x_LM) theta0 + (y_RM - y_LM) phi0.
    p1 = modal.phases[0]
    dq = (p1.state([tau1])[0] - p1.state([0.0])[0])[:3]
    theta0 = float(touchdown.pitch_rad)
    gap = float(touchdown.gap_ft)
    phi0 = (g[lm] @ dq - gap + (x[rm] - x[lm]) * theta0) / (y[rm] - y[lm])
    fitted = eqx.tree_at(lambda t: t.roll_rad, touchdown, jnp.asarray(phi0, float))
    w0 = g @ np.asarray(fitted.initial_state(), float)[:3]
    if not (w0[rm] > w0[lm] and w0[rm] > w0[n]):
        return {
            "skipped": f"the roll for the paper's tau1 ({math.degrees(phi0):.4f} deg) does "
            "not put the right main lowest at this pitch"
        }, None
    traj = simulate_exact(fitted)
    modal_fit = lj.modal_landing(aircraft, fitted, settings.duration_s, scan_step_s=scan)
    first = np.asarray(traj.loads.first_contact_s, float)
    tau1_exact, tau2_exact = _taus(names, first)
    k_after = int(np.flatnonzero(np.isfinite(np.asarray(traj.contact_change_s)))[0])
    state_tau1 = np.asarray(traj.contact_change_state, float)[k_after]

    result = _highest_nose_pitch(aircraft, fitted, settings.duration_s, scan)
    return {
        "method": (
            "phase I motion relative to touchdown is independent of the attitude, so the "
            "paper's tau1 fixes the roll: phi0 = (dw_LM(tau1) - gap) / c at the given pitch; "
            "then bisection on the pitch for the highest one at which the nose touches within "
            "duration_s (modal solution)"
        ),
        "paper_tau1_s": tau1,
        "pitch_deg": round(math.degrees(theta0), 12),
        "roll_deg_for_paper_tau1": math.degrees(phi0),
        "tau1_exact_s": tau1_exact,
        "tau1_modal_s": float(modal_fit.first_contact_s[lm]),
        "tau2_exact_s": tau2_exact,
        "tau2_modal_s": float(modal_fit.first_contact_s[n]),
        "state_at_tau1": _state_dict(state_tau1),
        **result,
    }, state_tau1


def _highest_nose_pitch(aircraft, fitted, duration_s, scan) -> dict:
    """The highest pitch at which the nose still touches within `duration_s` (the roll of
    `fitted` held), by bisection on the modal solution, and the latest tau2 it gives; above
    it, how the aircraft rebounds off the mains. None each if the nose does not touch at
    `fitted`'s pitch, or still touches at 30 deg."""
    import equinox as eqx
    import jax.numpy as jnp

    import landing_jax as lj

    names = aircraft.gear_names
    _, lm, n = (names.index(x) for x in SEQUENCE)
    g = np.asarray(aircraft.gear_matrix(), float)

    def nose_touch(pitch_rad):
        td = eqx.tree_at(lambda t: t.pitch_rad, fitted, jnp.asarray(pitch_rad, float))
        return lj.modal_landing(aircraft, td, duration_s, scan_step_s=scan)

    lo = float(fitted.pitch_rad)
    m_lo = nose_touch(lo)
    result = {"pitch_max_for_nose_contact_deg": None, "tau2_latest_s": None}
    if np.isfinite(m_lo.first_contact_s[n]):
        hi = lo
        m_hi = m_lo
        while np.isfinite(m_hi.first_contact_s[n]) and hi < math.radians(30):
            hi = hi + math.radians(1.0)
            m_hi = nose_touch(hi)
        if not np.isfinite(m_hi.first_contact_s[n]):
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                m_mid = nose_touch(mid)
                if np.isfinite(m_mid.first_contact_s[n]):
                    lo, m_lo = mid, m_mid
                else:
                    hi, m_hi = mid, m_mid
            # above the bound the aircraft rebounds off the mains; in free flight (lift =
            # weight) each gear's height changes linearly, so a gear moving up never returns
            last = m_hi.phases[-1]
            rates = last.state_start[3:] @ g.T
            result = {
                "pitch_max_for_nose_contact_deg": math.degrees(lo),
                "tau2_latest_s": float(m_lo.first_contact_s[n]),
                "tau2_latest_after_phase_II_start_s": float(
                    m_lo.first_contact_s[n] - m_lo.first_contact_s[lm]
                ),
                "above_bound_final_contact": list(last.in_contact),
                "above_bound_gear_rates_after_rebound_ft_s": _by_gear(names, rates),
                "above_bound_nose_never_returns": bool(not last.in_contact and rates[n] < 0),
            }
    return result


def _impulse_check(aircraft, tau1_ours_state, sink, lam1):
    """The right-main impulse J (lbf s) each printed rate of eq. (10) implies, and ours.

    Phase I alone: J(t) = m_eff v (1 - cos w t), m_eff = k_RM / w^2, so the paper's J would be
    reached at t = arccos(1 - J / (m_eff v)) / w (if at all)."""
    m = float(aircraft.mass_slug)
    names = aircraft.gear_names
    rm = names.index("right_main")
    b = -float(aircraft.gear_x_ft[rm])
    half_c = float(aircraft.gear_y_ft[rm])
    ixx, iyy = float(aircraft.ixx_slug_ft2), float(aircraft.iyy_slug_ft2)
    p = {k: float(v) for k, v in PAPER_STATE_TAU1.items()}
    ours = np.asarray(tau1_ours_state, float)
    j_paper = m * (sink - p["z_dot_in_s"] / 12)
    m_eff = float(aircraft.gear.stiffness_lb_ft[rm]) / lam1
    ratio = j_paper / (m_eff * sink)
    t_paper = math.acos(1 - ratio) / math.sqrt(lam1) if 0 <= ratio <= 2 else None
    return {
        "paper_from_z_dot_lb_s": m * (sink - p["z_dot_in_s"] / 12),
        "paper_from_phi_dot_lb_s": -ixx * p["phi_dot_rad_s"] / half_c,
        "paper_from_theta_dot_lb_s": -iyy * p["theta_dot_rad_s"] / b,
        "landing_jax_lb_s": m * (sink - ours[3]),
        "time_right_main_gives_paper_impulse_s": t_paper,
        "note": (
            "in phase I only the right main pushes, so its impulse J gives all three rates: "
            "z_dot = v - J/m, theta_dot = -J b/I_yy, phi_dot = -J (c/2)/I_xx"
        ),
    }


# --- run -----------------------------------------------------------------------------------


def run(raw: dict, source: str, out_dir: Path, progress: bool = True) -> dict:
    """Run the reproduction; write metrics.json, phases.csv, history.csv and figures."""
    import landing_jax as lj

    resolved = check(raw, source)
    r = resolved["reproduce"]
    sim = _sim(raw, source)
    aircraft, touchdown, scan = sim.aircraft, sim.touchdown, r["modal_scan_step_s"]

    def simulate_exact(td, ac=aircraft):
        return lj.simulate(ac, td, sim.deck, sim.settings)

    sol = _undamped(sim, scan, simulate_exact, progress)
    study, state_tau1_fit = None, None
    if r["attitude_study"]:
        _log(progress, "  attitude study: roll from the paper's tau1, latest nose touchdown")
        study, state_tau1_fit = _attitude_study(
            aircraft, touchdown, sol["modal"], sim.settings, scan, simulate_exact
        )
    damped, traj_d = None, None
    if r["damped"]:
        damped, traj_d = _damped_run(sim, r, sol["traj"], simulate_exact, progress)
    y_tau1 = sol["state_tau1"] if state_tau1_fit is None else state_tau1_fit
    sink = float(touchdown.sink_rate_ft_s)
    impulse = None if y_tau1 is None else _impulse_check(aircraft, y_tau1, sink, sol["lam1"])
    comparison = _comparison(
        sol["lam1"],
        sol["tau1"],
        sol["tau2"],
        sol["state_tau1"],
        sol["state_tau2"],
        sol["roll_cross"],
        sol["pitch_cross"],
        study,
        state_tau1_fit,
        impulse,
        aircraft,
        touchdown,
    )
    metrics = _metrics(resolved, aircraft, sol, study, impulse, damped, comparison)
    _write_outputs(Path(out_dir), r, aircraft, sol, traj_d, damped, metrics)
    s = metrics["comparison_summary"]
    _log(
        progress,
        f"  phase I eigenvalue {sol['lam1']:.2f} (rad/s)^2 (paper 3106); "
        f"{s['matches']} of {s['rows']} paper numbers match to its rounding",
    )
    return metrics


def _undamped(sim, scan, simulate_exact, progress) -> dict:
    """The undamped landing, exact mode and modal: `traj`, `modal`, `phases` (`_phases`),
    `cross` (`_cross_check`), `first` (first contact per gear, s), `tau1`, `tau2` and their
    modal `tau1_m`, `tau2_m`, the contact `order`, the phase eigenvalues `eig`, `lam1` and
    its closed form `lam1_closed`, the states just after the left main and the nose touch
    (`state_tau1`, `state_tau2`) and the modal roll and pitch zero crossings (`roll_cross`,
    `pitch_cross`)."""
    import landing_jax as lj

    aircraft, touchdown, duration = sim.aircraft, sim.touchdown, sim.settings.duration_s
    names = aircraft.gear_names
    _log(progress, "reproduce_paper: exact-mode landing (compiles once, ~10 s)")
    traj = simulate_exact(touchdown)
    modal = lj.modal_landing(aircraft, touchdown, duration, scan_step_s=scan)
    phases = _phases(aircraft, touchdown, traj, modal, 4001)
    sol = dict(traj=traj, modal=modal, phases=phases, cross=_cross_check(phases, traj, modal))
    first = np.asarray(traj.loads.first_contact_s, float)
    sol.update(zip(("tau1", "tau2"), _taus(names, first)))
    sol.update(zip(("tau1_m", "tau2_m"), _taus(names, modal.first_contact_s)))
    sol["first"] = first
    sol["order"] = [names[i] for i in np.argsort(first) if np.isfinite(first[i])]
    _log(progress, f"  phases: {' -> '.join('+'.join(p['in_contact']) or 'none' for p in phases)}")
    _log(
        progress,
        f"  tau1 = {sol['tau1']} s, tau2 = {sol['tau2']} s (exact); "
        f"modal {sol['tau1_m']}, {sol['tau2_m']}",
    )
    sol.update(zip(("eig", "lam1", "lam1_closed"), _eigenvalues(aircraft)))
    sol["state_tau1"] = _state_after_contact(traj, first, names.index("left_main"))
    sol["state_tau2"] = _state_after_contact(traj, first, names.index("nose"))
    sol["roll_cross"] = _first_zero_crossing(modal, 2, duration, scan)
    sol["pitch_cross"] = _first_zero_crossing(modal, 1, duration, scan)
    return sol


def _eigenvalues(aircraft) -> tuple[dict, float, float]:
    """(eigenvalues of M^-1 K per phase of the paper's sequence, (rad/s)^2; phase I's one
    mode lam1; its closed form k (1/m + b^2/I_yy + (c/2)^2/I_xx), the single gear's mode)."""
    import landing_jax as lj

    eig = {
        "+".join(s): [float(v) for v in lj.phase_eigenvalues(aircraft, s)]
        for s in (SEQUENCE[:1], SEQUENCE[:2], SEQUENCE)
    }
    rm = aircraft.gear_names.index("right_main")
    k_rm = float(aircraft.gear.stiffness_lb_ft[rm])
    x_rm, y_rm = float(aircraft.gear_x_ft[rm]), float(aircraft.gear_y_ft[rm])
    lam1_closed = k_rm * (
        1 / float(aircraft.mass_slug)
        + x_rm**2 / float(aircraft.iyy_slug_ft2)
        + y_rm**2 / float(aircraft.ixx_slug_ft2)
    )
    return eig, max(eig["right_main"]), lam1_closed


def _state_after_contact(traj, first, i):
    """The state recorded at the contact change nearest gear i's first contact (just after
    it touches; the primary attitude), or None if it never touches."""
    t = first[i]
    ev = np.asarray(traj.contact_change_s, float)
    if not np.isfinite(t):
        return None
    k = int(np.argmin(np.abs(ev - t)))
    return np.asarray(traj.contact_change_state, float)[k]


def _damped_run(sim, r, traj, simulate_exact, progress) -> tuple[dict, object]:
    """(metrics of the landing with `[reproduce]`'s dampers, its trajectory): peaks and
    their change against the undamped `traj`, and its contact changes (exact mode only)."""
    import equinox as eqx
    import jax.numpy as jnp

    aircraft, names = sim.aircraft, sim.aircraft.gear_names
    rm = names.index("right_main")
    sink = float(sim.touchdown.sink_rate_ft_s)
    c = [r["damping_nose_lb_s_ft"] if n == "nose" else r["damping_main_lb_s_ft"] for n in names]
    ac_d = eqx.tree_at(lambda a: a.gear.damping_lb_s_ft, aircraft, jnp.asarray(c, float))
    _log(progress, f"  damped run: c = {dict(zip(names, c))} lbf s/ft (exact mode only)")
    traj_d = simulate_exact(sim.touchdown, ac_d)
    ev = np.asarray(traj_d.contact_change_s, float)
    ok = np.isfinite(ev)
    f_u = np.asarray(traj.loads.peak_force_lb, float)
    f_d = np.asarray(traj_d.loads.peak_force_lb, float)
    damped = {
        "damping_lb_s_ft": dict(zip(names, map(float, c))),
        "peak_force_lb": _by_gear(names, f_d),
        "peak_stroke_ft": _by_gear(names, np.asarray(traj_d.loads.peak_stroke_ft)),
        "first_contact_s": _by_gear(names, np.asarray(traj_d.loads.first_contact_s)),
        "peak_force_change_vs_undamped": _by_gear(
            names, np.where(f_u > 0, f_d / np.where(f_u > 0, f_u, 1.0) - 1, np.nan)
        ),
        "peak_load_factor": float(traj_d.loads.peak_load_factor),
        "note": "a linear damper pushes c v at the instant of touchdown (the right main: "
        f"{c[rm] * sink:.0f} lbf at t = 0); no modal cross-check (undamped only)",
        "contact_changes": [
            {"t_s": float(t), "in_contact_after": [n for n, a in zip(names, act) if a]}
            for t, act in zip(ev[ok], np.asarray(traj_d.contact_change_active)[ok])
        ],
    }
    return damped, traj_d


def _metrics(resolved, aircraft, sol, study, impulse, damped, comparison) -> dict:
    """metrics.json: the choices, eigenvalues, taus, peaks (exact and modal), the paper's
    criteria, the phases, the attitude study, the damped run and the comparison."""
    names, traj, modal, phases = aircraft.gear_names, sol["traj"], sol["modal"], sol["phases"]
    return {
        "kind": KIND,
        "choices": _choices(resolved, aircraft),
        "eigenvalues_rad2_s2": sol["eig"],
        "phase_I_eigenvalue_closed_form_rad2_s2": sol["lam1_closed"],
        "phase_I_frequency_rad_s": math.sqrt(sol["lam1"]),
        "contact_order": sol["order"],
        "tau1_s": sol["tau1"],
        "tau2_s": sol["tau2"],
        "tau1_modal_s": sol["tau1_m"],
        "tau2_modal_s": sol["tau2_m"],
        "first_contact_s": _by_gear(names, sol["first"]),
        "first_contact_modal_s": _by_gear(names, modal.first_contact_s),
        "peak_force_lb": _by_gear(names, np.asarray(traj.loads.peak_force_lb)),
        "peak_force_modal_lb": _by_gear(names, modal.peak_force_lb),
        "time_of_peak_force_s": _by_gear(names, np.asarray(traj.loads.time_of_peak_force_s)),
        "peak_stroke_ft": _by_gear(names, np.asarray(traj.loads.peak_stroke_ft)),
        "peak_stroke_modal_ft": _by_gear(names, modal.peak_stroke_ft),
        "peak_load_factor": float(traj.loads.peak_load_factor),
        "paper_criteria": {
            "roll_zero_crossing_s": sol["roll_cross"],
            "pitch_zero_crossing_s": sol["pitch_cross"],
            "note": "the paper ends phase I when the roll crosses zero (Fig. 4) and phase II "
            "when the pitch does (Fig. 7); here phases end when a gear's stroke does",
        },
        "modal_cross_check": sol["cross"],
        "phase_sequence": {
            "paper": ["+".join(SEQUENCE[:k]) for k in (1, 2, 3)],
            "landing_jax": ["+".join(p["in_contact"]) or "none" for p in phases],
            "first_three_match": [set(p["in_contact"]) for p in phases[:3]]
            == [set(SEQUENCE[:k]) for k in (1, 2, 3)],
            "note": "the paper stops at its third phase (all three gears); the undamped "
            "aircraft then rebounds, the gears leaving the deck one by one",
        },
        "phases": phases,
        "attitude_study": study,
        "paper_state_10_impulse": impulse,
        "damped": damped,
        "comparison": comparison,
        "comparison_summary": {
            "rows": len(comparison),
            "matches": sum(row["matches"] for row in comparison),
            "matching": [row["quantity"] for row in comparison if row["matches"]],
        },
        "solver_steps": int(traj.loads.n_steps),
    }


def _write_outputs(out: Path, r, aircraft, sol, traj_d, damped, metrics) -> None:
    """metrics.json, phases.csv, history.csv (with each row's phase) and, with `figures`,
    kolar2003_phases.png, kolar2003_landing.png (and kolar2003_damped.png)."""
    from landing_jax.io.outputs import history_columns

    traj, phases = sol["traj"], sol["phases"]
    _io.write_json(out / "metrics.json", with_units(metrics, METRICS_UNITS))
    _io.write_csv(out / "phases.csv", _phase_columns(phases, aircraft.gear_names))
    hist = history_columns(traj)
    events = np.asarray(traj.contact_change_s, float)
    events = events[np.isfinite(events)]
    hist = {"phase": np.searchsorted(events, np.asarray(traj.time_s), side="right"), **hist}
    _io.write_csv(out / "history.csv", hist)
    if not r["figures"]:
        return
    fig = phases_figure(
        traj,
        sol["modal"],
        phases,
        r["phase_plot_points"],
        aircraft.gear_matrix(),
        aircraft.gear.stiffness_lb_ft,
    )
    _io.save_figure(fig, out / "kolar2003_phases.png")
    _io.save_figure(
        landing_figure(traj, phases, float(PAPER_TAU1_S), float(PAPER_TAU2_S)),
        out / "kolar2003_landing.png",
    )
    if traj_d is not None:
        _io.save_figure(
            damped_figure(traj, traj_d, damped["damping_lb_s_ft"]), out / "kolar2003_damped.png"
        )


def _choices(resolved, aircraft) -> dict:
    td, r = resolved["touchdown"], resolved["reproduce"]
    return {
        "sink_rate_ft_s": td["sink_rate_ft_s"],
        "pitch_deg": td["pitch_deg"],
        "roll_deg": td["roll_deg"],
        "attitude": "from [touchdown]: the paper gives no touchdown attitude, only that the "
        "right main touches first, then the left main, then the nose",
        "damping": "none (the paper gives no damping values)",
        "lift_ratio": float(aircraft.lift_ratio),
        "gravity": "balanced by lift (the paper's eq. 9 has no gravity term)",
        "kinematics": "small angles, linearised (the paper's)",
        "tau_definition": "tau1, tau2: first contact of the left main and of the nose (stroke "
        "crosses zero), measured from the right main's touchdown",
        "match_rule": "|landing_jax - paper| <= half a unit of the paper's last printed digit",
        "damped_run": bool(r["damped"]),
    }


def _phase_columns(phases, names) -> dict:
    cols = {
        "phase": np.array([p["phase"] for p in phases]),
        "in_contact": np.array(["+".join(p["in_contact"]) or "none" for p in phases], object),
        "t_start_s": np.array([p["t_start_s"] for p in phases]),
        "t_end_s": np.array([p["t_end_s"] for p in phases]),
        "t_end_modal_s": np.array(
            [p["modal"]["t_end_s"] if p["modal"] else np.nan for p in phases]
        ),
    }
    for j in range(3):
        cols[f"eigenvalue_{j + 1}_rad2_s2"] = np.array(
            [p["eigenvalues_rad2_s2"][j] for p in phases]
        )
    for key in STATE_KEYS:
        cols[f"{key}_start"] = np.array([p["state_start"][key] for p in phases])
    for n in names:
        cols[f"{n}_peak_force_lb"] = np.array(
            [p["modal"]["peak_force_lb"][n] if p["modal"] else np.nan for p in phases]
        )
        cols[f"{n}_peak_stroke_ft"] = np.array(
            [p["modal"]["peak_stroke_ft"][n] if p["modal"] else np.nan for p in phases]
        )
    return cols


# --- the comparison with the paper -----------------------------------------------------------


def _comparison(
    lam1,
    tau1,
    tau2,
    state_tau1,
    state_tau2,
    roll_cross,
    pitch_cross,
    study,
    state_tau1_fit,
    impulse,
    aircraft,
    touchdown,
) -> list[dict]:
    """Every number the paper prints that the model computes, with a note on each."""
    pitch = round(math.degrees(float(touchdown.pitch_rad)), 9)
    roll = round(math.degrees(float(touchdown.roll_rad)), 9)
    case = f"pitch {pitch:g} deg, roll {roll:g} deg ([touchdown])"
    fit = study or {}
    rows = [_eigenvalue_row(lam1)]
    rows += _tau_rows(tau1, tau2, fit, roll, case)
    rows += _crossing_rows(roll_cross, pitch_cross, case)
    rows += _state_rows(
        state_tau1, state_tau2, state_tau1_fit, impulse, fit, aircraft, touchdown, pitch, case
    )
    return rows


def _eigenvalue_row(lam1) -> dict:
    """The comparison's row of phase I's eigenvalue (any attitude)."""
    return _row(
        "phase I (right main alone): non-zero eigenvalue of M^-1 K",
        "(rad/s)^2",
        PAPER_EIGENVALUE,
        lam1,
        "the paper prints it as 'omega1 = 3106 rad/sec'; it is "
        f"omega^2, so omega = {math.sqrt(lam1):.2f} rad/s ({math.sqrt(lam1) / 2 / math.pi:.2f} "
        "Hz). Independent of the attitude.",
        "section 3",
        "any attitude",
    )


def _tau_rows(tau1, tau2, fit, roll, case) -> list[dict]:
    """The comparison's rows of tau1 and tau2; `fit` is the attitude study's result (empty
    without it)."""
    rows = []
    roll_fit = fit.get("roll_deg_for_paper_tau1")
    latest = fit.get("tau2_latest_s")
    pmax = fit.get("pitch_max_for_nose_contact_deg")
    tau1_note = (
        "the paper gives no attitude. tau1 depends on the roll only (phase I's motion relative "
        "to touchdown does not depend on the attitude)"
        + (
            f"; roll {roll_fit:.4f} deg gives tau1 = {fit['tau1_exact_s']:.6f} s (attitude_study)"
            if roll_fit is not None
            else ""
        )
        + "."
    )
    rows.append(
        _row(
            "tau1: left main touchdown",
            "s",
            PAPER_TAU1_S,
            tau1,
            f"at the configured roll {roll:g} deg; " + tau1_note,
            "section 3, Fig. 4",
            case,
        )
    )
    if latest is not None:
        tau2_why = (
            f" No attitude reproduces 0.186 s: with the roll fitted to tau1 the nose touches "
            f"only for pitch below {pmax:.3f} deg, and then at {latest:.4f} s at the latest "
            f"({fit['tau2_latest_after_phase_II_start_s']:.4f} s after phase II starts, if "
            "Fig. 7 counts from there); above it the undamped aircraft rebounds off the mains "
            "and the nose never touches (lift = weight, no gravity, as in the paper)."
        )
    else:
        tau2_why = ""
    rows.append(
        _row(
            "tau2: nose touchdown",
            "s",
            PAPER_TAU2_S,
            tau2,
            "the paper reads 0.186 s as the pitch zero crossing of Fig. 7 (not a "
            "stroke crossing, see the next rows)." + tau2_why,
            "Fig. 7",
            case,
        )
    )
    return rows


def _crossing_rows(roll_cross, pitch_cross, case) -> list[dict]:
    """The comparison's rows of the paper's phase-end criteria, the roll and pitch zero
    crossings (against its tau1, tau2)."""
    rows = []
    rows.append(
        _row(
            "roll zero crossing (the paper's end-of-phase-I criterion)",
            "s",
            PAPER_TAU1_S,
            roll_cross,
            "the paper ends phase I when the roll reaches zero, a rigid-gear reading of the left "
            "main's touchdown; with compliant gear the right main is compressed when the left "
            "main touches, so the roll is still positive then (phi = stroke_RM / c), and it "
            "crosses zero later.",
            "Fig. 4",
            case,
        )
    )
    rows.append(
        _row(
            "pitch zero crossing (the paper's end-of-phase-II criterion)",
            "s",
            PAPER_TAU2_S,
            pitch_cross,
            "the paper ends phase II when the pitch reaches zero; at a nose touchdown with both "
            "mains compressed theta = mean main stroke / (a + b) > 0, so here the pitch crosses "
            "zero after the nose touches, during the rebound.",
            "Fig. 7",
            case,
        )
    )
    return rows


def _state_rows(
    state_tau1, state_tau2, state_tau1_fit, impulse, fit, aircraft, touchdown, pitch, case
) -> list[dict]:
    """The comparison's rows of the states the paper prints at tau1 (eq. 10; with the roll
    fitted to its tau1 where the attitude study ran) and at tau2 (eq. 11)."""
    rows = []
    roll_fit = fit.get("roll_deg_for_paper_tau1")
    pmax = fit.get("pitch_max_for_nose_contact_deg")
    # state (10), at tau1: with the roll fitted to the paper's tau1, z and the rates at tau1 do
    # not depend on the attitude at all, and phi only through that roll
    y1 = state_tau1_fit if state_tau1_fit is not None else state_tau1
    case1 = (
        f"pitch {pitch:g} deg, roll {roll_fit:.4f} deg (roll fitted to the paper's tau1)"
        if state_tau1_fit is not None
        else case
    )
    if y1 is not None:
        ours = _paper_units(y1)
        notes = _notes_state10(aircraft, ours, impulse, pmax, float(touchdown.sink_rate_ft_s))
        for key, text in PAPER_STATE_TAU1.items():
            rows.append(
                _row(
                    f"state at tau1 (eq. 10): {_label(key)}",
                    _unit(key),
                    text,
                    ours[key],
                    notes[key],
                    "eq. (10)",
                    case1,
                )
            )
    if state_tau2 is not None:
        ours = _paper_units(state_tau2)
        notes = _notes_state11(aircraft, ours)
        for key, text in PAPER_STATE_TAU2.items():
            rows.append(
                _row(
                    f"state at tau2 (eq. 11): {_label(key)}",
                    _unit(key),
                    text,
                    ours[key],
                    notes[key],
                    "eq. (11)",
                    case,
                )
            )
    return rows


def _notes_state10(aircraft, ours, impulse, pmax, sink) -> dict:
    tau1 = float(PAPER_TAU1_S)
    c = float(
        aircraft.gear_y_ft[aircraft.gear_index("right_main")]
        - aircraft.gear_y_ft[aircraft.gear_index("left_main")]
    )
    p = {k: float(v) for k, v in PAPER_STATE_TAU1.items()}
    j_ours = impulse["landing_jax_lb_s"]
    j_paper = impulse["paper_from_z_dot_lb_s"]
    t_paper = impulse["time_right_main_gives_paper_impulse_s"]
    when = (
        f"; the right main's spring delivers that much only at t = {t_paper:.4f} s"
        if t_paper is not None
        else ""
    )
    rates = (
        f"in phase I the right main's impulse J sets all three rates. The paper's z_dot and "
        f"phi_dot both imply J = {j_paper:.0f} lbf s (they agree with each other to "
        f"{abs(impulse['paper_from_phi_dot_lb_s'] / j_paper - 1):.1%}), "
        f"{j_paper / j_ours:.1f} times the {j_ours:.0f} lbf s of a 300,000 lbf/ft spring by "
        f"tau1{when}. Independent of the attitude once tau1 is fixed."
    )
    bound = (
        f" (the nose touches only below {pmax:.3f} deg, attitude_study)" if pmax is not None else ""
    )
    return {
        "z_in": "once tau1 is fixed, z(tau1) does not depend on the attitude. By tau1 the "
        f"spring has barely slowed the sink (z = {ours['z_in']:.3f} in against "
        f"v tau1 = {12 * sink * tau1:.3f} in of free fall); the paper's value needs "
        f"{12 * sink * tau1 - p['z_in']:.2f} in more, of the order of its rates' "
        "larger impulse (below).",
        "theta_rad": "theta(tau1) is the touchdown pitch (it changes by ~1e-4 rad in phase I); "
        f"the paper's {p['theta_rad']} rad = {math.degrees(p['theta_rad']):.2f} "
        "deg would be its touchdown pitch, at which the nose of the undamped "
        f"aircraft never touches{bound}.",
        "phi_rad": "at the left main's touchdown phi = stroke_RM / c > 0, fixed by tau1; the "
        f"paper's phi would need {c * p['phi_rad']:.2f} ft of right-main stroke, "
        f"while its own z is {p['z_in']} in.",
        "z_dot_in_s": rates,
        "theta_dot_rad_s": rates + " The paper's theta_dot implies "
        f"J = {impulse['paper_from_theta_dot_lb_s']:.0f} lbf s, "
        "inconsistent with its own z_dot and phi_dot.",
        "phi_dot_rad_s": rates,
    }


def _notes_state11(aircraft, ours) -> dict:
    x = np.asarray(aircraft.gear_x_ft, float)
    a_plus_b = float(x[aircraft.gear_index("nose")] - x[aircraft.gear_index("right_main")])
    p = {k: float(v) for k, v in PAPER_STATE_TAU2.items()}
    common = "tau2 is not reproducible (see tau2), so neither is the state there."
    return {
        "z_in": common,
        "theta_rad": "at a nose touchdown with both mains compressed, theta = mean main stroke "
        f"/ (a + b) > 0 (ours: {ours['theta_rad']:.4f} rad); the paper's "
        f"{p['theta_rad']} rad would put the mains {-p['theta_rad'] * a_plus_b:.2f} "
        "ft above the deck on average, i.e. off it during its own phase II.",
        "phi_rad": "the paper prints 0.000; here the two mains' strokes differ at the nose's "
        "touchdown, so phi != 0. " + common,
        "z_dot_in_s": common,
        "theta_dot_rad_s": common,
        "phi_dot_rad_s": common,
    }


def _label(key):
    return {
        "z_in": "z",
        "theta_rad": "theta",
        "phi_rad": "phi",
        "z_dot_in_s": "z_dot",
        "theta_dot_rad_s": "theta_dot",
        "phi_dot_rad_s": "phi_dot",
    }[key]


def _unit(key):
    return {
        "z_in": "in",
        "theta_rad": "rad",
        "phi_rad": "rad",
        "z_dot_in_s": "in/s",
        "theta_dot_rad_s": "rad/s",
        "phi_dot_rad_s": "rad/s",
    }[key]


# --- figures -------------------------------------------------------------------------------

_PHASE_NAMES = ("Phase I", "Phase II", "Phase III")
_GEAR_COLOURS = {"left_main": "C0", "right_main": "C3", "nose": "C2"}
_SHORT = {"left_main": "LM", "right_main": "RM", "nose": "N"}


def _set_label(names) -> str:
    return "+".join(_SHORT.get(n, n) for n in names) or "none"


def phases_figure(traj, modal, phases, n_points, gear_matrix, stiffness_lb_ft):
    """The paper's Figs. 2-12 as panels: one column per phase (I, II, III); rows: heave and
    gear strokes, pitch and roll, heave rate, pitch and roll rates, gear loads. Lines: the
    modal closed form (the paper's method); dots: exact mode on the output grid."""
    plt = _plt()
    n_col = min(3, len(phases))
    fig, axes = plt.subplots(5, n_col, figsize=(4.4 * n_col, 13.0), squeeze=False)
    g = np.asarray(gear_matrix, float)
    k = np.asarray(stiffness_lb_ft, float)
    for col in range(n_col):
        _phase_panels(axes[:, col], col, phases[col], modal, traj, n_points, g, k)
    fig.suptitle(
        f"Kolar (2003) Figs. 2-12 reproduced: undamped, still deck, {_case(traj)}\n"
        "lines: modal closed form; dots: landing_jax exact mode",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


_PANEL_LABELS = (
    "displacement (in)",
    "angle (rad)",
    "heave rate (in/s)",
    "angular rate (rad/s)",
    "gear load (1000 lbf)",
)
"""The y labels of the five stacked panels of the phase and landing figures."""


def _phase_panels(ax, col, ph, modal, traj, n_points, g, k) -> None:
    """One column of `phases_figure`: phase `col`'s modal lines and exact-mode dots in the
    five rows `ax` (the first column also carries the labels and legends)."""
    names = traj.gear_names
    t_grid = np.asarray(traj.time_s)
    q, qd = np.asarray(traj.q), np.asarray(traj.q_dot)
    stroke_g, force_g = np.asarray(traj.stroke_ft), np.asarray(traj.force_lb)
    mp = modal.phases[col]
    t0, t1 = ph["t_start_s"], ph["t_end_s"]
    tt = np.linspace(mp.t_start_s, mp.t_end_s, n_points)
    y = mp.state(tt)
    active = np.array([n in mp.in_contact for n in names])
    strokes = y[:, :3] @ g.T - modal.stroke_datum_ft
    forces = np.where(active[None], k * strokes, 0.0)
    sel = (t_grid >= t0) & (t_grid <= t1)
    ms = dict(ls="none", marker="o", ms=2.5, alpha=0.6)
    ax[0].plot(tt, 12 * y[:, 0], "k", label="heave z (down +)")
    ax[0].plot(t_grid[sel], 12 * q[sel, 0], color="k", **ms)
    for j, n in enumerate(names):
        c = _GEAR_COLOURS.get(n, f"C{j + 4}")
        ax[0].plot(
            tt, 12 * strokes[:, j], color=c, lw=1, ls="--", label=f"stroke {_SHORT.get(n, n)}"
        )
        ax[4].plot(tt, forces[:, j] / 1000, color=c, label=n)
        ax[4].plot(t_grid[sel], force_g[sel, j] / 1000, color=c, **ms)
        ax[0].plot(t_grid[sel], 12 * stroke_g[sel, j], color=c, **ms)
    ax[1].plot(tt, y[:, 1], "C1", label="pitch θ (nose-up +)")
    ax[1].plot(tt, y[:, 2], "C4", label="roll φ (right-wing-down +)")
    ax[1].plot(t_grid[sel], q[sel, 1], color="C1", **ms)
    ax[1].plot(t_grid[sel], q[sel, 2], color="C4", **ms)
    ax[1].axhline(0, color="0.5", lw=0.6)
    ax[2].plot(tt, 12 * y[:, 3], "k", label="heave rate ż (down +)")
    ax[2].plot(t_grid[sel], 12 * qd[sel, 0], color="k", **ms)
    ax[3].plot(tt, y[:, 4], "C1", label="pitch rate θ̇")
    ax[3].plot(tt, y[:, 5], "C4", label="roll rate φ̇")
    ax[3].plot(t_grid[sel], qd[sel, 1], color="C1", **ms)
    ax[3].plot(t_grid[sel], qd[sel, 2], color="C4", **ms)
    title = _PHASE_NAMES[col] if col < 3 else f"phase {col}"
    ax[0].set_title(
        f"{title}: {_set_label(ph['in_contact'])} in contact\nt = {t0:.4f} to {t1:.4f} s",
        fontsize=10,
    )
    for a in ax:
        a.grid(alpha=0.3)
        a.set_xlim(t0, t1)
        a.tick_params(labelsize=8)
    ax[4].set_xlabel("time from touchdown (s)")
    if col == 0:
        for a, lab in zip(
            ax,
            _PANEL_LABELS,
        ):
            a.set_ylabel(lab)
            a.legend(fontsize=7, loc="best")


def landing_figure(traj, phases, tau1_paper, tau2_paper):
    """The whole landing: heave and strokes, attitude, rates and gear loads against time, with
    the contact phases shaded and the paper's tau1 and tau2 marked."""
    plt = _plt()
    names = traj.gear_names
    t = np.asarray(traj.time_s)
    last = max((p["t_end_s"] for p in phases if p["in_contact"]), default=t[-1])
    t_max = min(t[-1], max(1.25 * last, 1.1 * tau2_paper))
    keep = t <= t_max
    t = t[keep]
    q, qd = np.asarray(traj.q)[keep], np.asarray(traj.q_dot)[keep]
    stroke, force = np.asarray(traj.stroke_ft)[keep], np.asarray(traj.force_lb)[keep]
    fig, ax = plt.subplots(5, 1, figsize=(8.0, 12.0), sharex=True)
    ax[0].plot(t, 12 * q[:, 0], "k", label="heave z (down +)")
    for j, n in enumerate(names):
        c = _GEAR_COLOURS.get(n, f"C{j + 4}")
        ax[0].plot(t, 12 * stroke[:, j], color=c, ls="--", lw=1, label=f"stroke {n}")
        ax[4].plot(t, force[:, j] / 1000, color=c, label=n)
    ax[1].plot(t, q[:, 1], "C1", label="pitch θ (nose-up +)")
    ax[1].plot(t, q[:, 2], "C4", label="roll φ (right-wing-down +)")
    ax[1].axhline(0, color="0.5", lw=0.6)
    ax[2].plot(t, 12 * qd[:, 0], "k", label="heave rate ż (down +)")
    ax[3].plot(t, qd[:, 1], "C1", label="pitch rate θ̇")
    ax[3].plot(t, qd[:, 2], "C4", label="roll rate φ̇")
    for a, lab in zip(
        ax,
        _PANEL_LABELS,
    ):
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
        _mark_phases(a, phases, t_max, t[-1], (tau1_paper, tau2_paper), legend=a is ax[4])
        a.legend(fontsize=7, loc="upper right")
    top = ax[0].get_ylim()[1]
    for ph in phases:
        mid = 0.5 * (ph["t_start_s"] + min(ph["t_end_s"], t_max))
        ax[0].text(
            mid,
            top,
            _set_label(ph["in_contact"]),
            ha="center",
            va="bottom",
            fontsize=7,
            rotation=90 if ph["duration_s"] < 0.02 * t_max else 0,
        )
    ax[4].set_xlabel("time from touchdown (s)")
    ax[0].set_title(
        f"Kolar (2003) landing, undamped, exact contact: phases shaded\n"
        f"still deck, {_case(traj)}\n\n",
        fontsize=10,
    )
    ax[4].set_xlim(0, t_max)
    fig.tight_layout()
    return fig


def _case(traj) -> str:
    """`sink 24.6 ft/s, pitch 3.00°, roll 1.00°`: the touchdown, from the trajectory's start."""
    pitch, roll = np.degrees(float(traj.q[0, 1])), np.degrees(float(traj.q[0, 2]))
    return f"sink {float(traj.q_dot[0, 0]):.1f} ft/s, pitch {pitch:.2f}°, roll {roll:.2f}°"


def _mark_phases(a, phases, t_max, t_end, taus_paper, legend) -> None:
    """Shade the contact phases on axis `a` (to `t_max`), a dashed line at each phase's start,
    and the paper's tau1 and tau2 (up to `t_end`; labelled where `legend`)."""
    for ph in phases:
        if ph["in_contact"]:
            a.axvspan(
                ph["t_start_s"],
                min(ph["t_end_s"], t_max),
                color=f"C{len(ph['in_contact'])}",
                alpha=0.08,
                lw=0,
            )
        a.axvline(ph["t_start_s"], color="0.5", lw=0.6, ls="--")
    for tp, lab, ls in zip(taus_paper, ("paper τ1", "paper τ2"), (":", "-.")):
        if tp <= t_end:
            a.axvline(tp, color="r", lw=0.9, ls=ls, label=lab if legend else None)


def damped_figure(traj, traj_d, damping):
    """Gear loads and strokes, undamped (the paper) against damped."""
    plt = _plt()
    names = traj.gear_names
    ends = [
        float(e) for tr in (traj, traj_d) for e in np.asarray(tr.contact_change_s) if np.isfinite(e)
    ]
    t_end = min(float(traj.time_s[-1]), 1.4 * max(ends)) if ends else float(traj.time_s[-1])
    fig, ax = plt.subplots(2, 1, figsize=(8.0, 6.5), sharex=True)
    for tr, ls, tag in ((traj, "-", "undamped"), (traj_d, "--", "damped")):
        t = np.asarray(tr.time_s)
        w = t <= t_end  # the shown window only, so that each axis fits the data it shows
        for j, n in enumerate(names):
            c = _GEAR_COLOURS.get(n, f"C{j + 4}")
            f = np.asarray(tr.force_lb)[w, j] / 1000
            ax[0].plot(t[w], f, color=c, ls=ls, label=f"{n}, {tag}")
            ax[1].plot(t[w], 12 * np.asarray(tr.stroke_ft)[w, j], color=c, ls=ls)
    ax[1].axhline(0, color="0.5", lw=0.6)
    ax[0].set_ylabel("gear load (1000 lbf)")
    ax[1].set_ylabel("stroke (in, compression +; < 0: off the deck)")
    ax[1].set_xlabel("time from touchdown (s)")
    cs = ", ".join(f"{_SHORT.get(n, n)} {v:g}" for n, v in damping.items())
    ax[0].set_title(
        f"undamped (the paper) vs damped (c = {cs} lbf s/ft), exact contact\n"
        f"{_case(traj)}, still deck",
        fontsize=10,
    )
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=7, ncol=2)
    ax[1].set_xlim(0, t_end)
    fig.tight_layout()
    return fig
