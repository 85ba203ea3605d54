"""Experiment kind `deck_motion`: the paper's aircraft on a still, a sinusoidal and an
irregular (sea-state 3-6) deck, and how each gear's peak load moves with the touchdown's phase
in the ship's motion.

    landing-jax run experiments/deck_motion_effect.toml

One touchdown (the `[touchdown]` section: the paper's 24.6 ft/s sink) lands

(a) on a still deck (the reference);
(b) on a sinusoidal deck, `[deck_motion.sinusoid]`: ship heave, pitch and roll, each
    A sin(2 pi t / T + psi) (docs/conventions.md, "Units and signs": the deck), with the
    landing spot `touchdown_aft_ft` aft of the ship's motion centre; the touchdown phase phi
    is swept over [0, 360) deg in `n_phases` equal steps through the deck's time offset
    t_off = phi / 360 * T_sweep (T_sweep: the common period of the moving axes, or
    `sweep_period_s`), so phi is the heave phase at touchdown when
    `heave_phase_deg` = 0. With `spot_heave_sweep` the sweep is repeated on the landing spot's
    vertical motion alone, as pure heave (the deck's rotation removed): it separates the effect
    of the relative sink speed from that of the deck's tilt, which changes the gaps and so the
    order in which the gears touch;
(c) on spectral decks of each sea state in `sea_states` (`landing_jax.spectral_deck`: ITTC spectrum
    through the `[deck]` ship's RAOs), `cases_per_sea_state` cases each: the same touchdown, its
    own sea (H_s and T_p drawn over the sea state's ranges, or its nominal values, with
    `sea_parameters`; own random wave phases) and a random touchdown time within the ship's
    motion (`time_offset_range_s`). Every sea state uses the same seed (common random numbers:
    the same touchdown times and wave phases, scaled to each sea), so their differences are the
    sea's, not the draw's.

All cases go through `lj.batch_loads` as one batch of fixed-size chunks: the still and
sinusoidal decks are padded with zero-amplitude components to the spectral decks' component
count (the same motion), so every chunk shares one compiled function.

Outputs: `phase_sweep.csv` (one row per phase), `sea_states.csv` (one row per sea-state case),
`metrics.json`, `deck_motion_phase.png`, `deck_motion_sea_states.png`. The deck velocity in the
tables is the landing spot's (under the CG at touchdown), down positive, at touchdown; the
relative sink speed is sink - deck velocity (a rising deck adds to the sink).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

METRICS_UNITS = {
    "n_phases": "deck phases (cases of the phase sweep)",
    "max_over_still": "1 (ratio to the still deck's peak load)",
    "min_over_still": "1 (ratio to the still deck's peak load)",
    "p99_over_still": "1 (ratio to the still deck's peak load)",
    "correlation_with_relative_sink": "1 (Pearson correlation of the peak load, -1 to 1)",
    "correlation_with_relative_roll": "1 (Pearson correlation of the peak load, -1 to 1)",
}
"""metrics.json's fields without a unit suffix (`landing_jax.io.units`)."""

SECTION = "deck_motion"
PERCENTILES = (50, 90, 99)

_SINUSOID_DEFAULTS = {
    # regular waves: every axis at one encounter period, with its own phase lag
    "heave_amplitude_ft": 3.0,
    "heave_period_s": 8.0,
    "heave_phase_deg": 0.0,
    "pitch_amplitude_deg": 1.5,
    "pitch_period_s": 8.0,
    "pitch_phase_deg": 90.0,
    "roll_amplitude_deg": 3.0,
    "roll_period_s": 8.0,
    "roll_phase_deg": 45.0,
}

TINY = {
    "deck_motion": {
        "n_phases": 8,
        "cases_per_sea_state": 8,
        "sea_states": [3, 6],
        "chunk_size": 64,
    }
}
"""Overrides (merged over the real config) for a smoke run: 33 cases in one chunk."""


def _schemas():
    from landing_jax.io.schema import (
        Key,
        choice,
        is_range,
        non_negative,
        number,
        period,
        positive,
        seed,
    )

    def sea_states_ok(v):
        return (
            len(v) > 0
            and all(isinstance(s, int) and not isinstance(s, bool) and 3 <= s <= 6 for s in v)
            and len(set(v)) == len(v)
        )

    main = {
        "n_phases": Key(
            int, 72, lambda v: v >= 2, "an integer >= 2 (touchdown phases over 360 deg)"
        ),
        "cases_per_sea_state": Key(int, 400, lambda v: v >= 1, "a positive number of cases"),
        "sea_states": Key(
            list,
            [3, 4, 5, 6],
            sea_states_ok,
            "a non-empty list of distinct sea states from 3, 4, 5, 6",
        ),
        "sea_parameters": choice("range", ("range", "nominal")),
        "generator": choice("monte_carlo", ("monte_carlo", "latin_hypercube")),
        "time_offset_range_s": Key(
            list,
            [0.0, 600.0],
            is_range,
            "[lo, hi] in s with lo <= hi (touchdown time in the ship's motion)",
        ),
        "seed": seed(None, " (default: the top-level seed, or 0)"),
        "chunk_size": Key(int, 256, lambda v: v >= 1, "a positive number of cases per chunk"),
        "sweep_period_s": positive(None, " (s; default: the common period of the moving axes)"),
        "spot_heave_sweep": Key(
            bool,
            True,
            None,
            "true or false (also sweep the landing spot's "
            "vertical motion as pure heave, the deck's rotation removed)",
        ),
        "figures": Key(bool, True, None, "true or false"),
        "sinusoid": Key(dict, {}, None, "a table [deck_motion.sinusoid]"),
    }
    sinusoid = {}
    for axis, unit in (("heave", "ft"), ("pitch", "deg"), ("roll", "deg")):
        sinusoid[f"{axis}_amplitude_{unit}"] = non_negative(
            _SINUSOID_DEFAULTS[f"{axis}_amplitude_{unit}"], f" ({unit})"
        )
        sinusoid[f"{axis}_period_s"] = period(_SINUSOID_DEFAULTS[f"{axis}_period_s"])
        sinusoid[f"{axis}_phase_deg"] = number(_SINUSOID_DEFAULTS[f"{axis}_phase_deg"])
    sinusoid["touchdown_aft_ft"] = number(
        None, expected="a number (ft aft of the ship's motion centre; default: [deck]'s)"
    )
    sinusoid["touchdown_starboard_ft"] = number(None, expected="a number (ft; default: [deck]'s)")
    return main, sinusoid


DECK_MOTION_SCHEMA, SINUSOID_SCHEMA = _schemas()
"""`[deck_motion]` and its `[deck_motion.sinusoid]` table (see the module docstring)."""


# --- config -----------------------------------------------------------------------------------


def _resolve(raw: dict, source: str):
    """(Simulation, resolved [deck_motion] dict); validates everything, runs nothing."""
    from landing_jax.io.config import simulation_from_config
    from landing_jax.io.schema import ConfigError, validate, where

    sim = simulation_from_config(raw, source, sections=(SECTION,))
    dm = validate(raw.get(SECTION, {}), DECK_MOTION_SCHEMA, source, SECTION)
    sin = validate(dm["sinusoid"], SINUSOID_SCHEMA, source, f"{SECTION}.sinusoid")
    dk = sim.resolved["deck"]
    if dk["model"] != "spectral":
        raise ConfigError(
            f"{where(source, 'deck', 'model')} = {dk['model']!r}: a deck_motion experiment needs "
            'model = "spectral" (the ship whose sea-state motion is simulated; give a '
            "sea_state too); the sinusoidal deck is [deck_motion.sinusoid]"
        )
    for key in ("touchdown_aft_ft", "touchdown_starboard_ft"):
        if sin[key] is None:
            sin[key] = float(dk[key])
    moving = [
        a
        for a, u in (("heave", "ft"), ("pitch", "deg"), ("roll", "deg"))
        if sin[f"{a}_amplitude_{u}"] > 0
    ]
    periods = sorted({sin[f"{a}_period_s"] for a in moving}) or [sin["heave_period_s"]]
    if dm["sweep_period_s"] is None:
        if len(periods) > 1:
            raise ConfigError(
                f"{where(source, SECTION, 'sweep_period_s')}: missing; the moving axes of "
                f"[{SECTION}.sinusoid] have different periods {periods} s, so the touchdown "
                "phase needs the period it is measured in"
            )
        dm["sweep_period_s"] = float(periods[0])
    if dm["seed"] is None:
        from landing_jax.io.config import config_seed

        dm["seed"] = config_seed(raw, source)
    dm["time_offset_range_s"] = [float(x) for x in dm["time_offset_range_s"]]
    if dm["spot_heave_sweep"] and dk["n_components"] < 3:
        raise ConfigError(
            f"{where(source, 'deck', 'n_components')} = {dk['n_components']}: the spot-heave sweep "
            f"([{SECTION}] spot_heave_sweep = true) needs n_components >= 3"
        )
    _check_sizes(sim, dm, source)
    dm["sinusoid"] = sin
    return sim, dm


def _check_sizes(sim, dm, source):
    """The batch's cases and one chunk of solves within the config memory limit."""
    from landing_jax.io.cases_config import case_floats
    from landing_jax.io.config import check_memory, landing_floats

    ac, n_comp = sim.aircraft, sim.resolved["deck"]["n_components"]
    phases, seas = 2 * dm["n_phases"], len(dm["sea_states"]) * dm["cases_per_sea_state"]
    n = 1 + phases + seas
    key = "n_phases" if phases > seas else "cases_per_sea_state"
    check_memory({"cases": case_floats(sim, n_comp)}, n, source, (SECTION, key, dm[key]))
    floats = landing_floats(sim.settings, ac.n_gears, ac.gear.two_mass, n_comp, grid=False)
    check_memory(
        floats, min(dm["chunk_size"], n), source, (SECTION, "chunk_size", dm["chunk_size"])
    )


def check(raw: dict, source: str) -> dict:
    """Validate a deck_motion config (model sections and `[deck_motion]`); runs nothing.

    **Returns:** the resolved config (every default filled in), JSON-able.
    """
    sim, dm = _resolve(raw, source)
    return dict(sim.resolved, deck_motion=dm)


# --- cases ------------------------------------------------------------------------------------


def _broadcast(tree, n):
    import jax
    import jax.numpy as jnp

    def one(x):
        x = jnp.asarray(x, float)
        return jnp.broadcast_to(x, (n,) + x.shape)

    return jax.tree.map(one, tree)


def sinusoidal_deck(sin: dict, time_offset_s=0.0):
    """The `Deck` of a resolved `[deck_motion.sinusoid]` table (angles from deg to rad)."""
    from landing_jax.io.config import sinusoidal_deck_from_table

    return sinusoidal_deck_from_table(sin, time_offset_s)


def spot_heave_deck(sin: dict, time_offset_s=0.0):
    """The landing spot's vertical motion under the sinusoidal deck, as pure heave (no deck
    rotation): d_spot(t) = h(t) + L theta_s(t) + S phi_s(t) (the conventions' d_i at the spot,
    X = -L, Y = S), three heave components. Same spot velocity, no relative attitude change."""
    import landing_jax as lj

    r = math.radians
    aft, stbd = sin["touchdown_aft_ft"], sin["touchdown_starboard_ft"]
    return lj.Deck.sinusoidal(
        heave_amplitude_ft=[
            sin["heave_amplitude_ft"],
            aft * r(sin["pitch_amplitude_deg"]),
            stbd * r(sin["roll_amplitude_deg"]),
        ],
        heave_period_s=[sin["heave_period_s"], sin["pitch_period_s"], sin["roll_period_s"]],
        heave_phase_rad=[
            r(sin["heave_phase_deg"]),
            r(sin["pitch_phase_deg"]),
            r(sin["roll_phase_deg"]),
        ],
        touchdown_aft_ft=aft,
        touchdown_starboard_ft=stbd,
        time_offset_s=time_offset_s,
    )


def phase_grid(n_phases: int, sweep_period_s: float):
    """(phases in deg, time offsets in s): n equal steps over [0, 360)."""
    phase = 360.0 * np.arange(n_phases) / n_phases
    return phase, phase / 360.0 * sweep_period_s


def phase_cases(touchdown, deck, n_phases: int, sweep_period_s: float, n_components: int):
    """The phase sweep of `deck` as a `CaseBatch`: time offsets from `phase_grid`, decks
    padded to `n_components` sinusoids per axis (the same motion)."""
    import equinox as eqx
    import jax.numpy as jnp

    import landing_jax as lj
    from landing_jax import pad_components

    _, offsets = phase_grid(n_phases, sweep_period_s)
    deck = _broadcast(pad_components(deck, n_components), n_phases)
    deck = eqx.tree_at(lambda d: d.time_offset_s, deck, jnp.asarray(offsets))
    return lj.CaseBatch(_broadcast(touchdown, n_phases), deck)


def still_cases(touchdown, n_components: int):
    """One still-deck case as a `CaseBatch`, padded like the others."""
    import landing_jax as lj
    from landing_jax import pad_components

    return lj.CaseBatch(
        _broadcast(touchdown, 1), _broadcast(pad_components(lj.Deck.still(), n_components), 1)
    )


def sea_state_batch(sim, dm: dict, sea_state: int):
    """`cases_per_sea_state` spectral cases of one sea state (the resolved touchdown fixed)."""
    from landing_jax import SEA_STATES, generate_cases
    from landing_jax.io.deck_config import ship_from_config

    td, dk = sim.resolved["touchdown"], sim.resolved["deck"]
    preset = SEA_STATES[sea_state]
    ranges = {k: float(v) for k, v in td.items()}
    ranges.update(
        time_offset_s=tuple(dm["time_offset_range_s"]),
        touchdown_aft_ft=float(dk["touchdown_aft_ft"]),
        touchdown_starboard_ft=float(dk["touchdown_starboard_ft"]),
        heading_deg=float(dk["heading_deg"]),
    )
    if dm["sea_parameters"] == "range":
        ranges.update(hs_ft=preset.hs_range_ft, modal_period_s=preset.modal_period_range_s)
    else:
        ranges.update(hs_ft=preset.hs_ft, modal_period_s=preset.modal_period_s)
    return generate_cases(
        ranges,
        dm["cases_per_sea_state"],
        dm["seed"],
        dm["generator"],
        "spectral",
        None,
        ship_from_config(dk),
        dk["n_components"],
    )


def _concat(batches):
    import jax
    import jax.numpy as jnp

    import landing_jax as lj

    bare = [lj.CaseBatch(b.touchdown, b.deck) for b in batches]
    return jax.tree.map(lambda *xs: jnp.concatenate(xs), *bare)


def touchdown_deck_state(cases, pitch_deg: float, roll_deg: float) -> dict[str, np.ndarray]:
    """Per case, at touchdown: the spot's deck velocity (ft/s, down +), the deck's pitch and
    roll (deg) and the aircraft's attitude relative to the deck (deg): pitch - theta_s and
    roll - phi_s (the deck's tilt changes the gaps, hence which gear touches first)."""
    import jax

    from landing_jax.io.cli_batch import deck_velocity_at_spot

    motion, _ = jax.vmap(lambda d: d.ship_motion(0.0))(cases.deck)  # (n, 3): h, theta_s, phi_s
    theta_s = np.degrees(np.asarray(motion[:, 1], float))
    phi_s = np.degrees(np.asarray(motion[:, 2], float))
    return {
        "deck_velocity_down_ft_s": np.asarray(deck_velocity_at_spot(cases.deck), float),
        "deck_pitch_deg": theta_s,
        "deck_roll_deg": phi_s,
        "relative_pitch_deg": pitch_deg - theta_s,
        "relative_roll_deg": roll_deg - phi_s,
    }


# --- metrics ----------------------------------------------------------------------------------


def _pct(x) -> dict:
    x = np.asarray(x, float)
    out = {f"p{q}": float(np.percentile(x, q)) for q in PERCENTILES}
    out["max"] = float(np.max(x))
    return out


def _gear_dict(names, values):
    return {n: float(v) for n, v in zip(names, np.asarray(values, float))}


def _corr(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.std() == 0 or b.std() == 0:
        return 0.0
    return float(np.corrcoef(a, b)[0, 1])


def _sweep_metrics(names, phase_deg, force, f_still, cols, dm) -> dict:
    rel = cols["relative_sink_ft_s"]
    out = {
        "n_phases": int(len(phase_deg)),
        "sweep_period_s": float(dm["sweep_period_s"]),
        "deck_velocity_down_ft_s": {
            "min": float(np.min(cols["deck_velocity_down_ft_s"])),
            "max": float(np.max(cols["deck_velocity_down_ft_s"])),
        },
        "relative_sink_ft_s": {"min": float(np.min(rel)), "max": float(np.max(rel))},
        "relative_roll_deg": {
            "min": float(np.min(cols["relative_roll_deg"])),
            "max": float(np.max(cols["relative_roll_deg"])),
        },
        "relative_pitch_deg": {
            "min": float(np.min(cols["relative_pitch_deg"])),
            "max": float(np.max(cols["relative_pitch_deg"])),
        },
        "peak_force_lb": {},
    }
    for i, g in enumerate(names):
        f = force[:, i]
        out["peak_force_lb"][g] = {
            "min": float(f.min()),
            "max": float(f.max()),
            "mean": float(f.mean()),
            "phase_of_max_deg": float(phase_deg[int(np.argmax(f))]),
            "phase_of_min_deg": float(phase_deg[int(np.argmin(f))]),
            "max_over_still": float(f.max() / f_still[i]),
            "min_over_still": float(f.min() / f_still[i]),
            "correlation_with_relative_sink": _corr(f, rel),
            "correlation_with_relative_roll": _corr(f, cols["relative_roll_deg"]),
        }
    return out


def _sea_state_metrics(names, sea_states, cols, loads, f_still) -> dict:
    force = np.asarray(loads.peak_force_lb)
    seas = {}
    for s in sea_states:
        m = cols["sea_state"] == s
        seas[str(s)] = {
            "count": int(m.sum()),
            "peak_force_lb": {g: _pct(force[m, i]) for i, g in enumerate(names)},
            "p99_over_still": {
                g: float(np.percentile(force[m, i], 99) / f_still[i]) for i, g in enumerate(names)
            },
            "relative_sink_ft_s": _pct(cols["relative_sink_ft_s"][m]),
            "deck_velocity_down_ft_s": _pct(cols["deck_velocity_down_ft_s"][m]),
            "abs_deck_roll_deg": _pct(np.abs(cols["deck_roll_deg"][m])),
            "peak_load_factor": _pct(np.asarray(loads.peak_load_factor)[m]),
            "correlation_with_relative_sink": {
                g: _corr(force[m, i], cols["relative_sink_ft_s"][m]) for i, g in enumerate(names)
            },
            "correlation_with_relative_roll": {
                g: _corr(force[m, i], cols["relative_roll_deg"][m]) for i, g in enumerate(names)
            },
        }
    return seas


# --- figures ----------------------------------------------------------------------------------


def _phase_panel(ax, names, phase_deg, force, f_still, v_deck, title):
    for i, g in enumerate(names):
        ax.plot(phase_deg, force[:, i], "-o", ms=2.5, color=f"C{i}", label=g)
        ax.axhline(f_still[i], color=f"C{i}", ls="--", lw=0.9, label=f"{g}, still deck")
    ax.set_ylabel("peak gear load (1000 lbf)")
    ax.set_xlim(0, 360)
    ax.set_xticks(range(0, 361, 45))
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=9)
    axr = ax.twinx()
    axr.plot(phase_deg, v_deck, ":", color="0.25", lw=1.6, label="deck velocity at spot (down +)")
    axr.axhline(0.0, color="0.6", lw=0.6)
    axr.set_ylabel("deck vertical velocity at spot, down + (ft/s)", fontsize=8)
    for a in (ax, axr):  # headroom above both axes' curves for the legend
        lo, hi = a.get_ylim()
        a.set_ylim(lo, hi + LEGEND_HEADROOM * (hi - lo))
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = axr.get_legend_handles_labels()
    axr.legend(h1 + h2, l1 + l2, fontsize=6.5, loc="upper center", ncol=4)


LEGEND_HEADROOM = 0.3
"""The phase panels' y ranges grow by this fraction of themselves at the top, so that the
legend (on the twin axis, drawn above every curve) covers none of the curves."""


def phase_figure(names, phase_deg, force, f_still, cols, sink, spot_force=None, title=""):
    """Left: peak load per gear vs touchdown phase on the sinusoidal deck (top) and on the
    spot-heave deck (bottom, if given), still deck dashed, the deck's vertical velocity at the
    spot (down +, as cases.csv and docs/conventions.md) on a second axis. Right: the aircraft's
    attitude relative to the deck vs phase (top) and peak / still vs relative sink / sink
    (bottom)."""
    from landing_jax.io.plots import pyplot as _plt

    plt = _plt()
    k = 1000.0
    force, f_still = np.asarray(force, float) / k, np.asarray(f_still, float) / k
    v_deck = np.asarray(cols["deck_velocity_down_ft_s"], float)  # down + (a rising deck < 0)
    fig, ax = plt.subplots(2, 2, figsize=(13.0, 8.0), gridspec_kw={"width_ratios": [1.6, 1]})
    _phase_panel(
        ax[0, 0], names, phase_deg, force, f_still, v_deck, "sinusoidal deck (heave, pitch, roll)"
    )
    if spot_force is not None:
        spot_force = np.asarray(spot_force, float) / k
        _phase_panel(
            ax[1, 0],
            names,
            phase_deg,
            spot_force,
            f_still,
            v_deck,
            "the spot's vertical motion only (deck rotation removed)",
        )
    else:
        ax[1, 0].set_axis_off()
    ax[1, 0].set_xlabel("touchdown phase in the ship's motion (deg)")
    a = ax[0, 1]
    a.plot(phase_deg, cols["relative_roll_deg"], "-", color="C4", label="relative roll (deg)")
    a.plot(phase_deg, cols["relative_pitch_deg"], "-", color="C5", label="relative pitch (deg)")
    a.axhline(0.0, color="0.5", lw=0.6)
    a.set_xlim(0, 360)
    a.set_xticks(range(0, 361, 90))
    a.set_xlabel("touchdown phase (deg)")
    a.set_ylabel("aircraft attitude - deck attitude (deg)")
    a.set_title("roll > 0: right main first; pitch > 0: nose last", fontsize=9)
    a.grid(alpha=0.3)
    a.legend(fontsize=7)
    b = ax[1, 1]
    rel = np.asarray(cols["relative_sink_ft_s"], float) / sink
    shown = spot_force if spot_force is not None else force
    for i, g in enumerate(names):
        b.plot(rel, shown[:, i] / f_still[i], "o", ms=3, color=f"C{i}", label=g)
    lim = np.array([rel.min(), rel.max()])
    b.plot(lim, lim, "k--", lw=0.8, label="proportional")
    b.set_xlabel("relative sink speed / sink rate")
    b.set_ylabel("peak load / still-deck peak")
    b.set_title("spot-heave deck" if spot_force is not None else "sinusoidal deck", fontsize=9)
    b.grid(alpha=0.3)
    b.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def sea_state_figure(names, sea_states, cols, loads, f_still, sink, title=""):
    """Box plots (box p25-p75, whiskers to the data within p1-p99, median line, p99 diamond)
    of peak load per gear and of relative sink speed per sea state; still deck dashed."""
    from landing_jax.io.plots import pyplot as _plt

    plt = _plt()
    f = np.asarray(loads.peak_force_lb, float) / 1000.0
    fs = np.asarray(f_still, float) / 1000.0
    n_p = len(names) + 1
    fig, axes = plt.subplots(1, n_p, figsize=(3.3 * n_p, 3.8), squeeze=False)
    pos = np.arange(len(sea_states))
    masks = [cols["sea_state"] == s for s in sea_states]
    panels = [(f[:, i], fs[i], f"{g} peak load (1000 lbf)", f"C{i}") for i, g in enumerate(names)]
    panels.append((cols["relative_sink_ft_s"], sink, "relative sink speed (ft/s)", "C7"))
    for ax, (y, ref, label, color) in zip(axes[0], panels):
        data = [np.asarray(y)[m] for m in masks]
        ax.boxplot(
            data,
            positions=pos,
            whis=(1, 99),
            widths=0.55,
            patch_artist=True,
            boxprops=dict(facecolor=color, alpha=0.35),
            medianprops=dict(color="k"),
            flierprops=dict(marker=".", ms=2, alpha=0.4),
        )
        ax.plot(pos, [np.percentile(d, 99) for d in data], "D", color=color, ms=4, label="p99")
        ax.axhline(ref, color="k", ls="--", lw=0.9, label="still deck")
        ax.set_xticks(pos)
        ax.set_xticklabels([f"SS{s}" for s in sea_states])
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


# --- run --------------------------------------------------------------------------------------


def run(raw: dict, source: str, out_dir, progress: bool = True) -> dict:
    """Run the experiment; write metrics.json, phase_sweep.csv, sea_states.csv and the figures
    into `out_dir`; return the metrics."""
    from landing_jax.io import files as _io
    from landing_jax.io.units import with_units

    sim, dm = _resolve(raw, source)
    out = Path(out_dir)
    groups, seas = _case_groups(sim, dm)
    cases = _concat(list(groups.values()))
    loads, elapsed = _solve(sim, dm, groups, cases, progress)
    td = sim.resolved["touchdown"]
    state = touchdown_deck_state(cases, td["pitch_deg"], td["roll_deg"])
    state["relative_sink_ft_s"] = float(td["sink_rate_ft_s"]) - state["deck_velocity_down_ft_s"]
    part_loads, part_state = _split_groups(groups, loads, state)
    phase_cols, ss_cols = _tables(sim, dm, seas, part_loads, part_state)
    _io.write_csv(out / "phase_sweep.csv", phase_cols)
    _io.write_csv(out / "sea_states.csv", ss_cols)
    metrics = _metrics(sim, dm, part_loads, part_state, ss_cols)
    metrics["max_solver_steps"] = int(np.max(np.asarray(loads.n_steps)))
    metrics = with_units(metrics, METRICS_UNITS)
    _io.write_json(out / "metrics.json", metrics)
    if dm["figures"]:
        _figures(raw, source, out, sim, dm, part_loads, part_state, ss_cols)
    if progress:
        _print_summary(metrics, cases.n_cases, elapsed)
    return metrics


def _case_groups(sim, dm) -> tuple[dict, list]:
    """({group: CaseBatch} in order still, sinusoidal, (spot_heave), sea_states; the
    per-sea-state batches)."""
    n_comp = sim.resolved["deck"]["n_components"]
    n_ph, period, sin = dm["n_phases"], dm["sweep_period_s"], dm["sinusoid"]
    groups = {
        "still": still_cases(sim.touchdown, n_comp),
        "sinusoidal": phase_cases(sim.touchdown, sinusoidal_deck(sin), n_ph, period, n_comp),
    }
    if dm["spot_heave_sweep"]:
        groups["spot_heave"] = phase_cases(
            sim.touchdown, spot_heave_deck(sin), n_ph, period, n_comp
        )
    seas = [sea_state_batch(sim, dm, s) for s in dm["sea_states"]]
    groups["sea_states"] = _concat(seas)
    return groups, seas


def _solve(sim, dm, groups, cases, progress):
    """(Loads of every case, wall time s): one chunked `batch_loads`; every case must solve
    (the statistics need them all)."""
    import jax

    import landing_jax as lj
    from landing_jax import require_ok
    from landing_jax.io.devices import case_mesh_for

    n = cases.n_cases
    chunk = min(dm["chunk_size"], n)
    if progress:
        print(
            f"deck_motion: {n} cases (1 still, {dm['n_phases']} phases x {len(groups) - 2} "
            f"sinusoidal decks, {len(dm['sea_states'])} sea states x "
            f"{dm['cases_per_sea_state']}) in chunks of {chunk}",
            file=sys.stderr,
            flush=True,
        )
    t0 = time.perf_counter()
    loads = lj.batch_loads(
        sim.aircraft,
        cases,
        sim.settings,
        chunk_size=chunk,
        progress="deck_motion" if progress else False,
        mesh=case_mesh_for(),  # one device per core from the command line (io.devices)
    )
    jax.block_until_ready(loads.peak_force_lb)
    elapsed = time.perf_counter() - t0
    require_ok(loads.status, "deck_motion")  # its statistics need every case
    return loads, elapsed


def _split_groups(groups, loads, state) -> tuple[dict, dict]:
    """({group: host Loads}, {group: deck-state columns}): the batch cut back into its groups."""
    import jax

    part_loads, part_state, start = {}, {}, 0
    for key, g in groups.items():
        stop = start + g.n_cases
        part_loads[key] = jax.tree.map(lambda x, a=start, b=stop: np.asarray(x)[a:b], loads)
        part_state[key] = {k: v[start:stop] for k, v in state.items()}
        start = stop
    return part_loads, part_state


def _tables(sim, dm, seas, part_loads, part_state) -> tuple[dict, dict]:
    """The columns of phase_sweep.csv (one row per phase) and sea_states.csv (one per case)."""
    from landing_jax.io.cli_batch import loads_columns

    names = sim.aircraft.gear_names
    sea_states, per = list(dm["sea_states"]), dm["cases_per_sea_state"]
    phase_deg, offsets = phase_grid(dm["n_phases"], dm["sweep_period_s"])
    phase_cols = {
        "phase_deg": phase_deg,
        "time_offset_s": offsets,
        **part_state["sinusoidal"],
        **loads_columns(part_loads["sinusoidal"], names),
    }
    if "spot_heave" in part_loads:
        spot = part_loads["spot_heave"]
        for i, g in enumerate(names):
            phase_cols[f"spot_heave_{g}_peak_force_lb"] = np.asarray(spot.peak_force_lb)[:, i]
    ss_cols = {
        "sea_state": np.repeat(np.asarray(sea_states), per),
        "case": np.tile(np.arange(per), len(sea_states)),
    }
    for key in ("hs_ft", "modal_period_s", "time_offset_s"):
        ss_cols[key] = np.concatenate([np.asarray(b.parameters[key], float) for b in seas])
    ss_cols.update(part_state["sea_states"])
    ss_cols.update(loads_columns(part_loads["sea_states"], names))
    return phase_cols, ss_cols


def _metrics(sim, dm, part_loads, part_state, ss_cols) -> dict:
    """metrics.json (but `max_solver_steps`): the still deck's peaks, each phase sweep's
    statistics against them, and each sea state's."""
    names = sim.aircraft.gear_names
    phase_deg, _ = phase_grid(dm["n_phases"], dm["sweep_period_s"])
    still = part_loads["still"]
    f_still = np.asarray(still.peak_force_lb)[0]
    metrics = {
        "gear_names": list(names),
        "sink_rate_ft_s": float(sim.resolved["touchdown"]["sink_rate_ft_s"]),
        "still": {
            "peak_force_lb": _gear_dict(names, f_still),
            "peak_stroke_ft": _gear_dict(names, np.asarray(still.peak_stroke_ft)[0]),
            "time_of_peak_force_s": _gear_dict(names, np.asarray(still.time_of_peak_force_s)[0]),
            "peak_load_factor": float(np.asarray(still.peak_load_factor)[0]),
        },
    }
    for key in ("sinusoidal", "spot_heave"):
        if key in part_loads:
            metrics[key] = _sweep_metrics(
                names,
                phase_deg,
                np.asarray(part_loads[key].peak_force_lb),
                f_still,
                part_state[key],
                dm,
            )
    metrics["sea_states"] = _sea_state_metrics(
        names, list(dm["sea_states"]), ss_cols, part_loads["sea_states"], f_still
    )
    return metrics


def _figures(raw, source, out, sim, dm, part_loads, part_state, ss_cols) -> None:
    """deck_motion_phase.png (the sweeps against the phase) and deck_motion_sea_states.png."""
    from landing_jax.io import files as _io

    names = sim.aircraft.gear_names
    sink = float(sim.resolved["touchdown"]["sink_rate_ft_s"])
    sin, period, per = dm["sinusoid"], dm["sweep_period_s"], dm["cases_per_sea_state"]
    phase_deg, _ = phase_grid(dm["n_phases"], period)
    f_still = np.asarray(part_loads["still"].peak_force_lb)[0]
    name = raw.get("name", Path(source).stem)
    spot_force = part_loads["spot_heave"].peak_force_lb if "spot_heave" in part_loads else None
    title = (
        f"{name}: sink {sink:g} ft/s; deck heave {sin['heave_amplitude_ft']:g} ft, pitch "
        f"{sin['pitch_amplitude_deg']:g} deg, roll {sin['roll_amplitude_deg']:g} deg, "
        f"period {period:g} s; spot {sin['touchdown_aft_ft']:g} ft aft"
    )
    _io.save_figure(
        phase_figure(
            names,
            phase_deg,
            part_loads["sinusoidal"].peak_force_lb,
            f_still,
            part_state["sinusoidal"],
            sink,
            spot_force,
            title,
        ),
        out / "deck_motion_phase.png",
    )
    _io.save_figure(
        sea_state_figure(
            names,
            list(dm["sea_states"]),
            ss_cols,
            part_loads["sea_states"],
            f_still,
            sink,
            f"{name}: {per} touchdowns per sea state (sink {sink:g} ft/s, own "
            "sea and random touchdown time each)",
        ),
        out / "deck_motion_sea_states.png",
    )


def _print_summary(metrics: dict, n: int, elapsed: float) -> None:
    """The still deck's peaks, each sweep's range, each sea state's p99, the wall time."""
    fs = metrics["still"]["peak_force_lb"]
    print("still deck peak loads (lbf): " + ", ".join(f"{g} {v:.0f}" for g, v in fs.items()))
    for key in ("sinusoidal", "spot_heave"):
        for g, m in metrics.get(key, {}).get("peak_force_lb", {}).items():
            print(
                f"{key} {g}: {m['min']:.0f}-{m['max']:.0f} lbf (max at "
                f"{m['phase_of_max_deg']:g} deg)"
            )
    for s, m in metrics["sea_states"].items():
        p99 = ", ".join(f"{g} {v['p99']:.0f}" for g, v in m["peak_force_lb"].items())
        print(f"SS{s} p99 (lbf): {p99}")
    print(f"{n} cases in {elapsed:.1f} s (including compilation)", flush=True)
