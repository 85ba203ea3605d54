"""Experiment kind `drop_test`: the drop test of a single oleo-pneumatic gear.

    landing-jax run experiments/drop_test_oleo.toml

One gear (`[gear.NAME] model = "oleo"`, under the CG: x_ft = y_ft = 0) carries the dropped weight
`[aircraft] weight_lb` (sprung + unsprung) onto a still platform at the `[touchdown]` sink rate
and at each of `[drop_test] sink_rates_ft_s`, with wing lift `[aircraft] lift_ratio` times the
weight (FAR 25.473 / 25.723: lift = weight, 1.0). From the compression stroke, first contact
(t = 0) to the instant of maximum strut stroke, each drop gives

- the strut's shock-absorber efficiency  eta_s = integral F_s ds / (F_s,max s_max), F_s the
  strut force on the airframe, s the strut stroke from top-out (the strut is rigid there until
  the force across it exceeds the air pre-load, NACA 1154's break-out: `landing_jax._top_out`);
- the gear's efficiency (strut + tyre in series)  eta_g = integral F_g dz / (F_g,max z_max),
  F_g the ground reaction (the tyre force), z the vertical travel of the dropped mass's CG,
  from contact to its maximum;
- peaks (over the whole run; the efficiencies' denominators are the compression's maxima,
  the same unless the strut bottoms and its stop rings just after the max-stroke instant):
  strut and ground force (their times and strokes), stroke, tyre deflection, CG travel,
  load factor (peak ground force / weight); bottoming (s >= S at any time: the stroke used
  up, reported as `stroke_used_fraction` = 1, with the bottoming stop's overrun and its
  metal-to-metal load from the stop model, k_stop times the overrun: docs/oleo.md,
  "Bottoming") and top-out on the rebound (s back to <= 0 after the maximum stroke), with the
  rebound speed there, and the
  lift-off (the ground force back to 0: with lift = weight the air spring throws the gear off
  the platform on the rebound);
- the energy balance at the maximum-stroke instant t_m: the work the strut and the tyre absorb,
  W_s = integral F_s ds, W_t = integral F_g d delta_t (trapezoids over the output grid), plus the
  kinetic energy left at t_m (sprung and unsprung masses) against 1/2 m v^2 plus the work of
  weight less lift, g (m_s - lift m) dz + m_u g du; the residual is relative to 1/2 m v^2.
  W_s splits into the air spring's stored energy (closed form, `air_spring_potential_ft_lb`,
  stops included via `OleoGear.strut_potential_ft_lb`) and the dissipated rest;
- the shape: the air-spring force F_air(s) at the stroke of the peak (`OleoGear.air_force_lb`),
  so the damping share of the peak (F_peak - F_air) / F_peak, the seal friction's part, and the
  stroke fraction at which the peak occurs (early: the orifice's peak; late: the air spring's).

Outputs: `metrics.json` (per drop and for the design drop at the `[touchdown]` sink rate; the
gear's derived numbers: static pressure, compression ratio, pressures), `drop_<v>_ft_s.csv`
per sink rate (time, stroke, strut force, ground force, tyre deflection, CG travel, air-spring
force), `load_stroke.png` (strut force vs stroke with the air spring dashed, efficiency in the
legend; ground force vs CG travel) and `history.png` (forces, stroke and tyre deflection vs time).

The textbook band of oleo-pneumatic shock-absorber efficiency is 0.75-0.90 (Currey, "Aircraft
Landing Gear Design: Principles and Practices", AIAA 1988, ch. 5; Conway, "Landing Gear
Design", 1958); `metrics.json` says whether each drop is inside it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from landing_jax.io import files as _io
from landing_jax.io.schema import ConfigError, Key, is_finite_number, validate, where
from landing_jax.io.units import with_units

METRICS_UNITS = {
    "strut_efficiency": "1 (see efficiency_definitions)",
    "gear_efficiency": "1 (see efficiency_definitions)",
    "textbook_efficiency_band": "1 (strut efficiency)",
    "peak_stroke_fraction": "1 (of the stroke from top-out to max stroke)",
    "stroke_used_fraction": "1 (max stroke / stroke_ft; 1: bottomed, the stroke used up)",
    "damping_share_at_peak": "1 (share of the peak strut force not from the air spring)",
    "load_factor": "g: peak ground force / dropped weight",
    "n_steps": "solver steps",
    "compression_ratio": "1 (air volume extended / at full stroke)",
}
"""metrics.json's fields without a unit suffix (`landing_jax.io.units`)."""

KIND = "drop_test"
SECTION = "drop_test"
TEXTBOOK_EFFICIENCY_BAND = (0.75, 0.90)
EFFICIENCY_SOURCE = (
    "Currey, Aircraft Landing Gear Design: Principles and Practices (AIAA, "
    "1988), ch. 5; Conway, Landing Gear Design (1958): oleo-pneumatic "
    "shock-absorber efficiency 0.75-0.90"
)


def _rates_ok(v):
    return all(is_finite_number(x) and x > 0 for x in v)


SCHEMA = {
    "sink_rates_ft_s": Key(
        list, [], _rates_ok, "a list of positive sink rates (ft/s), dropped besides [touchdown]'s"
    ),
    "figures": Key(bool, True, None, "true or false"),
}
"""`[drop_test]`: further sink rates to drop at (the design drop is `[touchdown]`'s), figures."""

TINY = {"solver": {"n_output": 801}, "drop_test": {"sink_rates_ft_s": []}}
"""Overrides (merged over the real config) for a smoke run: one drop, 801 output points."""


# --- config -----------------------------------------------------------------------------------


def _resolve(raw: dict, source: str):
    """(Simulation, resolved [drop_test] with `sink_rates_ft_s` the full sorted list of drops)."""
    from landing_jax.io.config import simulation_from_config

    if raw.get("kind", KIND) != KIND:
        raise ConfigError(f"{source}: kind = {raw.get('kind')!r}: this module runs {KIND!r}")
    sim = simulation_from_config(raw, source, sections=(SECTION,))
    dt = validate(raw.get(SECTION, {}), SCHEMA, source, SECTION)
    r = sim.resolved
    names = list(r["gear"])
    if len(names) != 1:
        raise ConfigError(
            f"{source}: [gear.*]: a drop test drops one gear; got {len(names)} ({', '.join(names)})"
        )
    name = names[0]
    g = r["gear"][name]
    if g["model"] != "oleo":
        raise ConfigError(
            f"{where(source, f'gear.{name}', 'model')} = {g['model']!r}: a drop "
            'test needs model = "oleo" (its air spring gives the efficiency\'s '
            "reference curve)"
        )
    for key in ("x_ft", "y_ft"):
        if g[key] != 0.0:
            raise ConfigError(
                f"{where(source, f'gear.{name}', key)} = {g[key]!r}: the "
                "dropped gear sits under the CG (0.0): a vertical drop"
            )
    if r["deck"]["model"] != "still":
        raise ConfigError(
            f"{where(source, 'deck', 'model')} = {r['deck']['model']!r}: a drop "
            'test is onto a still platform (model = "still")'
        )
    td = r["touchdown"]
    for key in ("pitch_deg", "roll_deg", "pitch_rate_deg_s", "roll_rate_deg_s", "gap_ft"):
        if td[key] != 0.0:
            raise ConfigError(
                f"{where(source, 'touchdown', key)} = {td[key]!r}: a drop test is "
                "level and starts at contact (0.0)"
            )
    if not td["sink_rate_ft_s"] > 0:
        raise ConfigError(
            f"{where(source, 'touchdown', 'sink_rate_ft_s')} = "
            f"{td['sink_rate_ft_s']!r}: a drop test needs a positive sink "
            "rate"
        )
    rates = sorted({float(td["sink_rate_ft_s"]), *map(float, dt["sink_rates_ft_s"])})
    dt = dict(dt, sink_rates_ft_s=rates, design_sink_rate_ft_s=float(td["sink_rate_ft_s"]))
    return sim, dt


def check(raw: dict, source: str) -> dict:
    """Validate a `drop_test` config without running anything; return it resolved."""
    sim, dt = _resolve(raw, source)
    return dict(sim.resolved, drop_test=dt)


# --- one drop ---------------------------------------------------------------------------------


def _trapezoid(y, x):
    y, x = np.asarray(y, float), np.asarray(x, float)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def _f(x):
    return float(np.asarray(x).reshape(-1)[0])


def gear_numbers(sim) -> dict:
    """The gear's derived numbers: pressures, compression ratio, static stroke, orifice
    coefficients (what a designer checks against practice)."""
    from landing_jax import ATMOSPHERE_PSI, bisect_root

    ac = sim.aircraft
    gear = ac.gear
    g = next(iter(sim.resolved["gear"].values()))
    p0, v0, area, stroke = (
        g[k] for k in ("air_precharge_psi", "air_volume_in3", "piston_area_in2", "stroke_ft")
    )
    sprung = float(ac.weight_lb) - g["unsprung_weight_lb"]
    air = lambda s: _f(gear.air_force_lb(np.full(1, s)))
    static = bisect_root(lambda s: air(s) - sprung, 0.0, stroke) if air(stroke) > sprung else None
    full = air(stroke)
    k_c, k_r = gear.orifice_coefficients_lb_s2_ft2(np.zeros(1))
    return {
        "static_load_lb": sprung,
        "static_pressure_psia": sprung / area + ATMOSPHERE_PSI,
        "static_stroke_ft": static,
        "extended_pressure_psia": p0,
        "full_stroke_pressure_psia": full / area + ATMOSPHERE_PSI,
        "compression_ratio": v0 / (v0 - area * stroke * 12.0),
        "extended_air_force_lb": air(0.0),
        "full_stroke_air_force_lb": full,
        "air_stiffness_at_extension_lb_ft": _f(gear.air_stiffness_lb_ft()),
        "compression_orifice_coefficient_lb_s2_ft2": _f(k_c),
        "rebound_orifice_coefficient_lb_s2_ft2": _f(k_r),
    }


def simulate_drop(sim, sink_rate_ft_s):
    """The drop's Trajectory at `sink_rate_ft_s` (one compiled function for all sink rates)."""
    import jax.numpy as jnp

    import landing_jax as lj

    touchdown = lj.Touchdown(jnp.asarray(float(sink_rate_ft_s)))
    return lj.simulate(sim.aircraft, touchdown, sim.deck, sim.settings)


def analyse_drop(sim, traj, sink_rate_ft_s) -> tuple[dict, dict]:
    """(columns for the CSV, metrics) of one drop's trajectory (module docstring)."""
    x = _drop_signals(sim, traj)
    v = float(sink_rate_ft_s)
    at = _drop_instants(x, v)
    energy = _drop_energy(sim, x, at, v)
    metrics = _drop_metrics(sim, x, at, energy["strut_work"], v)
    metrics["energy_ft_lb"] = energy
    metrics.update(
        solver_peak_ground_force_lb=float(traj.loads.peak_force_lb[0]),
        solver_peak_stroke_ft=float(traj.loads.peak_stroke_ft[0]),
        n_steps=int(traj.loads.n_steps),
    )
    columns = {
        "time_s": x["t"],
        "stroke_ft": x["s"],
        "strut_force_lb": x["f_s"],
        "ground_force_lb": x["f_g"],
        "tyre_deflection_ft": x["tyre"],
        "cg_travel_ft": x["z"] - x["z"][0],
        "air_spring_force_lb": x["air"],
    }
    return columns, metrics


def _drop_signals(sim, traj) -> dict[str, np.ndarray]:
    """The drop's time histories (host float64) of its one gear: time `t`, stroke `s` and
    its rate `s_dot`, strut and ground forces `f_s`, `f_g`, tyre deflection `tyre`, CG travel
    `z` and its rate `z_dot`, the wheel's velocity `u_dot` and the air spring's force `air`."""
    x = {
        "t": np.asarray(traj.time_s, float),
        "s": np.asarray(traj.stroke_ft[:, 0], float),
        "s_dot": np.asarray(traj.stroke_rate_ft_s[:, 0], float),
        "f_s": np.asarray(traj.strut_force_lb[:, 0], float),
        "f_g": np.asarray(traj.force_lb[:, 0], float),
        "tyre": np.asarray(traj.tyre_deflection_ft[:, 0], float),
        "z": np.asarray(traj.q[:, 0], float),
        "z_dot": np.asarray(traj.q_dot[:, 0], float),
    }
    x["u_dot"] = x["z_dot"] - x["s_dot"]  # the wheel's velocity: s = z - u (gear under CG)
    x["air"] = np.asarray(sim.aircraft.gear.air_force_lb(x["s"][:, None]), float)[:, 0]
    return x


def _drop_instants(x: dict, v: float) -> dict[str, int | None]:
    """Sample indices: max stroke (the first compression's; later bounces are smaller), max CG
    travel, peak strut and ground force (the whole run's: a bottomed strut peaks as its stop
    rings, just after the max-stroke instant), top-out and lift-off on the rebound (None if
    not reached). The run must go past the max stroke."""
    t, s, z, f_g = x["t"], x["s"], x["z"], x["f_g"]
    i_m = int(np.argmax(s))
    j_m = int(np.argmax(z))
    if max(i_m, j_m) >= len(t) - 1:
        raise ValueError(
            f"drop at {v} ft/s: the stroke still grows at the end of the run "
            f"(t = {t[-1]} s); raise [solver] duration_s"
        )
    after = np.flatnonzero(s[i_m:] <= 0.0)
    off = np.flatnonzero(f_g[i_m:] <= 0.0)
    return {
        "max_stroke": i_m,
        "max_cg": j_m,
        "peak_strut": int(np.argmax(x["f_s"])),
        "peak_ground": int(np.argmax(f_g)),
        "top_out": i_m + int(after[0]) if after.size else None,
        "lift_off": i_m + int(off[0]) if off.size else None,
    }


def _drop_energy(sim, x: dict, at: dict, v: float) -> dict[str, float]:
    """The energy balance from first contact (t = 0) to max stroke t_m (ft lbf): kinetic
    energy, work of weight less lift, strut work (stored in the air spring, dissipated), tyre
    work, and the residual relative to the kinetic energy at contact."""
    from landing_jax import GRAVITY_FT_S2

    ac, gear = sim.aircraft, sim.aircraft.gear
    s, f_s, f_g, tyre, z = x["s"], x["f_s"], x["f_g"], x["tyre"], x["z"]
    i_m = at["max_stroke"]
    c = slice(0, i_m + 1)  # compression: first contact (t = 0) to max stroke
    s_max = s[i_m]
    weight = float(ac.weight_lb)
    w_u = float(gear.unsprung_weight_lb[0])
    m, m_u = weight / GRAVITY_FT_S2, w_u / GRAVITY_FT_S2
    m_s = m - m_u
    lift = float(ac.lift_ratio)
    w_strut = _trapezoid(f_s[c], s[c])
    w_tyre = _trapezoid(f_g[c], tyre[c])
    ke0 = 0.5 * m * v * v
    ke_m = 0.5 * m_s * x["z_dot"][i_m] ** 2 + 0.5 * m_u * x["u_dot"][i_m] ** 2
    u = tyre  # the wheel's coordinate on a still deck (u(0) = 0)
    w_grav = (weight - w_u - lift * weight) * (z[i_m] - z[0]) + w_u * (u[i_m] - u[0])
    residual = (w_strut + w_tyre + ke_m - ke0 - w_grav) / ke0
    stored = _f(gear.strut_potential_ft_lb(np.full(1, s_max)))  # from top-out, s = 0
    return {
        "kinetic_at_contact": ke0,
        "work_of_weight_less_lift": float(w_grav),
        "strut_work": w_strut,
        "strut_stored": stored,
        "strut_dissipated": w_strut - stored,
        "tyre_work": w_tyre,
        "kinetic_at_max_stroke": float(ke_m),
        "residual_relative": float(residual),
    }


def _drop_metrics(sim, x: dict, at: dict, w_strut: float, v: float) -> dict:
    """The drop's efficiencies, peaks, strokes and rebound instants (metrics.json's entry but
    the energy balance and the solver's own peaks)."""
    gear = sim.aircraft.gear
    t, s, s_dot, f_s, f_g, air = x["t"], x["s"], x["s_dot"], x["f_s"], x["f_g"], x["air"]
    tyre, z, z_dot = x["tyre"], x["z"], x["z_dot"]
    i_m, j_m, k_pk, g_pk = at["max_stroke"], at["max_cg"], at["peak_strut"], at["peak_ground"]
    top, lift_off = at["top_out"], at["lift_off"]
    stroke_avail = float(gear.stroke_ft[0])
    weight = float(sim.aircraft.weight_lb)
    c = slice(0, i_m + 1)  # compression: first contact (t = 0) to max stroke
    s_max = s[i_m]
    f_pk = f_s[k_pk]
    eta_s = w_strut / (np.max(f_s[c]) * s_max)
    cg = slice(0, j_m + 1)
    eta_g = _trapezoid(f_g[cg], z[cg]) / (np.max(f_g[cg]) * (z[j_m] - z[0]))
    seal = float(gear.seal_friction_lb[0]) * math.tanh(s_dot[k_pk] / gear.friction_velocity_ft_s)
    lo, hi = TEXTBOOK_EFFICIENCY_BAND
    bottomed = np.any(s >= stroke_avail)
    return {
        "sink_rate_ft_s": v,
        "strut_efficiency": eta_s,
        "gear_efficiency": eta_g,
        "strut_efficiency_in_textbook_band": bool(lo <= eta_s <= hi),
        "peak_strut_force_lb": float(f_pk),
        "time_of_peak_strut_force_s": float(t[k_pk]),
        "stroke_at_peak_strut_force_ft": float(s[k_pk]),
        "peak_stroke_fraction": float(s[k_pk] / s_max),
        "air_force_at_peak_lb": float(air[k_pk]),
        "seal_force_at_peak_lb": seal,
        "damping_share_at_peak": float((f_pk - air[k_pk]) / f_pk),
        "peak_ground_force_lb": float(f_g[g_pk]),
        "time_of_peak_ground_force_s": float(t[g_pk]),
        "load_factor": float(f_g[g_pk] / weight),
        "max_stroke_ft": float(min(s_max, stroke_avail)),
        "stroke_used_fraction": float(min(s_max, stroke_avail) / stroke_avail),
        "time_of_max_stroke_s": float(t[i_m]),
        "max_tyre_deflection_ft": float(np.max(tyre[c])),
        "max_cg_travel_ft": float(z[j_m] - z[0]),
        "time_of_max_cg_travel_s": float(t[j_m]),
        "bottomed": bool(bottomed),
        "bottoming_stop_overrun_ft": float(max(np.max(s) - stroke_avail, 0.0)),
        "metal_to_metal_load_lb": float(_f(gear.stop_force_lb(np.full(1, np.max(s))))),
        "topped_out_on_rebound": top is not None,
        "time_of_top_out_s": None if top is None else float(t[top]),
        "rebound_speed_at_top_out_ft_s": None if top is None else float(-z_dot[top]),
        "time_of_lift_off_s": None if lift_off is None else float(t[lift_off]),
    }


def csv_name(sink_rate_ft_s) -> str:
    return f"drop_{float(sink_rate_ft_s):g}_ft_s.csv"


# --- figures ----------------------------------------------------------------------------------


def load_stroke_figure(sim, drops, title=""):
    """Strut force vs stroke (compression bold, rebound thin; air spring dashed) and ground force
    vs CG travel, one colour per sink rate."""
    from landing_jax.io.plots import pyplot as _plt

    plt = _plt()
    gear = sim.aircraft.gear
    stroke = float(gear.stroke_ft[0])
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 5))
    colors = plt.cm.viridis(np.linspace(0.0, 0.85, len(drops)))
    for col, (cols, m) in zip(colors, drops):
        _plot_drop(a, b, col, cols, m)
    grid = np.linspace(0.0, stroke, 200)
    a.plot(
        grid,
        np.asarray(gear.air_force_lb(grid[:, None]))[:, 0] / 1e3,
        "k--",
        lw=1.2,
        label="air spring F_air(s)",
    )
    a.axvline(stroke, color="0.5", ls=":", lw=1)
    a.text(stroke, a.get_ylim()[1] * 0.97, " full stroke", va="top", ha="right", rotation=90,
           color="0.4", fontsize=8)  # fmt: skip
    a.set_xlabel("strut stroke s (ft)")
    a.set_ylabel("strut force (1000 lbf)")
    a.set_title("strut: compression (bold, peak dotted) and rebound")
    a.legend(fontsize=8, loc="upper left")
    b.set_xlabel("CG travel z (ft): strut stroke + tyre deflection")
    b.set_ylabel("ground reaction (1000 lbf)")
    b.set_title("gear (strut + tyre): to maximum travel")
    b.legend(fontsize=8, loc="upper left")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.set_xlim(left=0.0)
        ax.set_ylim(bottom=0.0)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def _plot_drop(a, b, col, cols, m) -> None:
    """One drop of `load_stroke_figure`: strut force against stroke on `a` (compression bold,
    its peak dotted, rebound thin), ground force against CG travel on `b`."""
    i_m = int(np.argmax(cols["stroke_ft"]))
    end = (
        len(cols["stroke_ft"])
        if m["time_of_top_out_s"] is None
        else int(np.searchsorted(cols["time_s"], m["time_of_top_out_s"])) + 1
    )
    lab = f"{m['sink_rate_ft_s']:g} ft/s: η_s = {m['strut_efficiency']:.3f}" + (
        " (bottomed)" if m["bottomed"] else ""
    )
    a.plot(
        cols["stroke_ft"][: i_m + 1],
        cols["strut_force_lb"][: i_m + 1] / 1e3,
        color=col,
        lw=2,
        label=lab,
    )
    a.plot(cols["stroke_ft"][i_m:end], cols["strut_force_lb"][i_m:end] / 1e3, color=col, lw=0.8)
    a.plot(
        cols["stroke_ft"][k := int(np.argmax(cols["strut_force_lb"][: i_m + 1]))],
        cols["strut_force_lb"][k] / 1e3,
        "o",
        color=col,
        ms=4,
    )
    j_m = int(np.argmax(cols["cg_travel_ft"]))
    b.plot(
        cols["cg_travel_ft"][: j_m + 1],
        cols["ground_force_lb"][: j_m + 1] / 1e3,
        color=col,
        lw=2,
        label=f"{m['sink_rate_ft_s']:g} ft/s: η_g = {m['gear_efficiency']:.3f}",
    )


def history_figure(sim, drops, title=""):
    """Strut and ground force (top) and stroke and tyre deflection (bottom) against time."""
    from landing_jax.io.plots import pyplot as _plt

    plt = _plt()
    stroke = float(sim.aircraft.gear.stroke_ft[0])
    fig, (a, b) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    colors = plt.cm.viridis(np.linspace(0.0, 0.85, len(drops)))
    for col, (cols, m) in zip(colors, drops):
        v = m["sink_rate_ft_s"]
        a.plot(
            cols["time_s"],
            cols["strut_force_lb"] / 1e3,
            color=col,
            lw=1.5,
            label=f"{v:g} ft/s strut",
        )
        a.plot(cols["time_s"], cols["ground_force_lb"] / 1e3, color=col, lw=0.8, ls="--")
        b.plot(cols["time_s"], cols["stroke_ft"], color=col, lw=1.5, label=f"{v:g} ft/s stroke")
        b.plot(
            cols["time_s"], np.maximum(cols["tyre_deflection_ft"], 0.0), color=col, lw=0.8, ls="--"
        )
    a.plot([], [], "k--", lw=0.8, label="ground (tyre) force")
    b.plot([], [], "k--", lw=0.8, label="tyre deflection (0: wheel off the ground)")
    b.axhline(stroke, color="0.5", ls=":", lw=1, label=f"full stroke {stroke:g} ft")
    a.set_ylabel("force (1000 lbf, compression +)")
    b.set_ylabel("stroke, tyre deflection (ft, compression +)")
    b.set_xlabel("time from contact (s)")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=2, loc="upper right")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


# --- run --------------------------------------------------------------------------------------


def run(raw: dict, source: str, out_dir: Path, progress: bool = True) -> dict:
    """Drop the gear at every sink rate; write metrics.json, one CSV per drop, the figures."""
    out = Path(out_dir)
    sim, dt = _resolve(raw, source)
    gear_name = next(iter(sim.resolved["gear"]))
    drops = []
    for v in dt["sink_rates_ft_s"]:
        traj = simulate_drop(sim, v)
        cols, m = analyse_drop(sim, traj, v)
        drops.append((cols, m))
        _io.write_csv(out / csv_name(v), cols)
        if progress:
            print(
                f"drop {v:g} ft/s: strut efficiency {m['strut_efficiency']:.4f}, gear "
                f"{m['gear_efficiency']:.4f}; peak strut {m['peak_strut_force_lb']:,.0f} lbf at "
                f"{100 * m['peak_stroke_fraction']:.0f}% of the stroke, ground "
                f"{m['peak_ground_force_lb']:,.0f} lbf (n = {m['load_factor']:.2f}); max stroke "
                f"{m['max_stroke_ft']:.4f} ft{' BOTTOMED' if m['bottomed'] else ''}; energy "
                f"residual {m['energy_ft_lb']['residual_relative']:.1e} "
                f"({m['n_steps']} steps)",
                flush=True,
            )
    design = next(m for _, m in drops if m["sink_rate_ft_s"] == dt["design_sink_rate_ft_s"])
    lo, hi = TEXTBOOK_EFFICIENCY_BAND
    metrics = {
        "gear_name": gear_name,
        "dropped_weight_lb": float(sim.aircraft.weight_lb),
        "unsprung_weight_lb": float(sim.aircraft.gear.unsprung_weight_lb[0]),
        "lift_ratio": float(sim.aircraft.lift_ratio),
        "gear": gear_numbers(sim),
        "textbook_efficiency_band": [lo, hi],
        "textbook_efficiency_source": EFFICIENCY_SOURCE,
        "efficiency_definitions": {
            "strut_efficiency": "integral F_strut ds / (F_strut,max s_max) over the "
            "compression (contact to max stroke)",
            "gear_efficiency": "integral F_ground dz / (F_ground,max z_max), z the CG's travel "
            "from contact to its maximum (strut and tyre in series)",
        },
        "design_sink_rate_ft_s": dt["design_sink_rate_ft_s"],
        "design": design,
        "drops": [m for _, m in drops],
    }
    metrics = with_units(metrics, METRICS_UNITS)
    _io.write_json(out / "metrics.json", metrics)
    if dt["figures"]:
        weight, lift = float(sim.aircraft.weight_lb), float(sim.aircraft.lift_ratio)
        sinks = ", ".join(f"{m['sink_rate_ft_s']:g}" for _, m in drops)
        title = (
            f"{raw.get('name', Path(source).stem)}: one main gear, dropped weight "
            f"{weight:,.0f} lb, lift {lift:g} × weight, still platform, sink {sinks} ft/s"
        )
        _io.save_figure(load_stroke_figure(sim, drops, title), out / "load_stroke.png")
        _io.save_figure(history_figure(sim, drops, title), out / "history.png")
    return metrics
