"""`landing-jax sweep` and `landing-jax sensitivity`: case batches from a config.

    landing-jax sweep CONFIG.toml --out DIR
        DIR/cases.csv        one row per case: parameters, deck velocity, status, peak load /
                             stroke / first contact per gear, load factor, solver steps
        DIR/metrics.json     count, cases per status, per-gear peak-load and stroke
                             percentiles, the worst case
        DIR/resolved.json    the config with every default filled in
        DIR/worst_case.csv, worst_<gear>.csv  the histories of the worst case and of each
                             gear's worst case (time, per gear force, stroke, stroke rate,
                             deck displacement; n_z)
        DIR/peak_load_hist.png, peak_load_vs_parameters.png, elasticity_heatmap.png,
        DIR/worst_case.png, worst_<gear>.png
    landing-jax sensitivity CONFIG.toml --out DIR
        DIR/jacobians.csv    one row per (case, gear): status, peak load and stroke, their
                             derivatives and elasticities w.r.t. every design parameter
        DIR/elasticity_mean.csv, metrics.json, resolved.json, elasticity_heatmap.png

Both are also functions, `run_sweep(raw, source, out_dir)` and `run_sensitivity(...)`, that
return the metrics dict (the experiment runner calls them). Nothing time-dependent goes into
metrics.json or the CSVs (same config -> same bytes); throughput is printed only.

A case that fails to solve (see `Status`) is kept with its status: its numbers are empty cells
(null) in the CSVs, and it is left out of every percentile, correlation and worst case. A gear
that never touches (t >= 0) has peak force 0 and an empty stroke, first contact and time of peak.
"""

from __future__ import annotations

import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from .. import _status
from . import files as _io
from .console import Stages
from .devices import case_mesh_for
from .schema import Key, validate
from .units import with_units

SWEEP_SCHEMA = {
    "sensitivity_cases": Key(
        int, 16, lambda v: v >= 0, "a number of cases >= 0 for the elasticity heat map (0: none)"
    ),
    "figures": Key(bool, True, None, "true or false"),
}
"""`[sweep]`: how many of the cases feed the sweep's elasticity heat map; figures on/off."""
SENSITIVITY_SCHEMA = {
    "count": Key(int, None, lambda v: v >= 1, "a positive number of cases (default: all)"),
    "chunk_size": Key(int, 32, lambda v: v >= 1, "a positive number of cases per chunk"),
}
"""`[sensitivity]`: how many of the `[cases]` to differentiate (the first `count`), chunk."""

_SECTIONS = ("sweep", "sensitivity")
PERCENTILES = (50, 95, 99)


def _study(raw, source):
    from .cases_config import case_study_from_config

    return case_study_from_config(raw, source, sections=_SECTIONS)


def check_sweep_config(raw: dict, source: str = "<config>"):
    """Validate a sweep config (model, [cases], [sweep]) and build its cases; runs nothing."""
    study = _study(raw, source)
    return study, validate(raw.get("sweep", {}), SWEEP_SCHEMA, source, "sweep")


def check_sensitivity_config(raw: dict, source: str = "<config>"):
    """Validate a sensitivity config (model, [cases], [sensitivity]); runs nothing."""
    from .schema import ConfigError

    study = _study(raw, source)
    s = validate(raw.get("sensitivity", {}), SENSITIVITY_SCHEMA, source, "sensitivity")
    if study.simulation.settings.contact != "smooth":
        raise ConfigError(f'{source}: [solver] contact: sensitivities need contact = "smooth"')
    return study, s


def deck_velocity_at_spot(deck) -> jax.Array:
    """Vertical velocity (ft/s, down positive) of the deck at the landing spot at t = 0, per
    case: it adds to the relative sink speed (sink - this)."""

    def one(d):
        _, v = d.surface_ft(0.0, jnp.zeros(1), jnp.zeros(1))
        return v[0]

    return jax.vmap(one)(deck)


def case_columns(cases) -> dict[str, np.ndarray]:
    """Case index, drawn parameters, deck velocity at the spot and relative sink speed."""
    n = cases.n_cases
    cols = {"case": np.arange(n)}
    params = cases.parameters or {
        "sink_rate_ft_s": cases.touchdown.sink_rate_ft_s,
        "pitch_deg": np.degrees(cases.touchdown.pitch_rad),
        "roll_deg": np.degrees(cases.touchdown.roll_rad),
    }
    for k, v in params.items():
        cols[k] = np.asarray(v, float)
    v_deck = np.asarray(deck_velocity_at_spot(cases.deck))
    cols["deck_velocity_down_ft_s"] = v_deck
    cols["relative_sink_ft_s"] = np.asarray(cases.touchdown.sink_rate_ft_s) - v_deck
    return cols


def _percentiles(x):
    """p50, p95, p99 and max of the finite entries of x (None each if there are none)."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    out = {f"p{q}": float(np.percentile(x, q)) if x.size else None for q in PERCENTILES}
    out["max"] = float(np.max(x)) if x.size else None
    return out


def _ranks(x):
    """Ranks with ties averaged (a constant column has one rank)."""
    x = np.asarray(x, float)
    _, inverse, counts = np.unique(x, return_inverse=True, return_counts=True)
    start = np.cumsum(counts) - counts
    return (start + (counts - 1) / 2.0)[inverse]


def _spearman(x, y):
    """Spearman rank correlation; None (JSON null) for a parameter that does not vary."""
    rx, ry = _ranks(x), _ranks(y)
    if rx.std() == 0 or ry.std() == 0:
        return None
    return float(np.corrcoef(rx, ry)[0, 1])


def _results(loads):
    """Host arrays of `loads` with NaN (null) for what is not a result: every number of a failed
    case, and the stroke and times of a gear that never touched; `ok` (n,), `touched` (n, G)."""
    ok = np.asarray(loads.status) == _status.Status.ok
    touched = np.asarray(loads.touched) & ok[:, None]
    null = lambda x, keep: np.where(keep, np.asarray(x, float), np.nan)
    return dict(
        ok=ok,
        touched=touched,
        peak_force_lb=null(loads.peak_force_lb, ok[:, None]),
        peak_stroke_ft=null(loads.peak_stroke_ft, touched),
        first_contact_s=null(loads.first_contact_s, touched),
        time_of_peak_force_s=null(loads.time_of_peak_force_s, touched),
        peak_load_factor=null(loads.peak_load_factor, ok),
    )


def sweep_metrics(cols, loads, gear_names, stroke_ft=None) -> dict:
    """Cases per status, and over the solved cases: percentiles per gear (strokes of the gears
    that touched), the worst case, rank correlations; with `stroke_ft` (G,; None entries
    allowed) also the count of cases that reach each gear's full stroke (an oleo strut on its
    bottoming stop, or a linear gear beyond the stroke it has)."""
    r = _results(loads)
    ok, touched, force, stroke = r["ok"], r["touched"], r["peak_force_lb"], r["peak_stroke_ft"]
    worst_per_case = force.max(axis=1)
    param_names = [k for k in cols if k != "case"]
    worst = None
    if ok.any():
        w = int(np.nanargmax(worst_per_case))
        g = int(np.argmax(force[w]))
        worst = {
            "case": w,
            "gear": gear_names[g],
            "peak_force_lb": float(force[w, g]),
            "parameters": {k: float(cols[k][w]) for k in param_names},
        }
    worst_g = worst_cases(loads, gear_names)
    per_gear = {
        g: {
            "case": w,
            "peak_force_lb": float(force[w, i]),
            "parameters": {k: float(cols[k][w]) for k in param_names},
        }
        for i, g in enumerate(gear_names)
        if (w := worst_g.get(g)) is not None
    }
    influence = {k: _spearman(np.asarray(cols[k])[ok], worst_per_case[ok]) for k in param_names}
    at_full = lambda i: int(np.sum(stroke[:, i] >= stroke_ft[i]))  # (NaN: False)
    return {
        "count": int(force.shape[0]),
        "failed": int(np.sum(~ok)),
        "status": _status.counts(loads.status),
        "peak_force_lb": {n: _percentiles(force[:, i]) for i, n in enumerate(gear_names)},
        "peak_stroke_ft": {n: _percentiles(stroke[:, i]) for i, n in enumerate(gear_names)},
        "never_touched": {n: int(np.sum(ok & ~touched[:, i])) for i, n in enumerate(gear_names)},
        "peak_load_factor": _percentiles(r["peak_load_factor"]),
        "worst_case": worst,
        "worst_case_per_gear": per_gear,
        "spearman_worst_load_vs_parameter": influence,
        "max_solver_steps": int(np.max(np.asarray(loads.n_steps))),
        **(
            {}
            if stroke_ft is None
            else {
                "cases_at_full_stroke": {
                    n: None if stroke_ft[i] is None else at_full(i)
                    for i, n in enumerate(gear_names)
                }
            }
        ),
    }


def loads_columns(loads, gear_names) -> dict[str, np.ndarray]:
    """Per-case columns: per gear peak force, stroke, first contact and time of peak (NaN, an
    empty cell, where there is no result: see `_results`), load factor, solver steps."""
    r = _results(loads)
    cols = {}
    for i, n in enumerate(gear_names):
        cols[f"{n}_peak_force_lb"] = r["peak_force_lb"][:, i]
        cols[f"{n}_peak_stroke_ft"] = r["peak_stroke_ft"][:, i]
        cols[f"{n}_first_contact_s"] = r["first_contact_s"][:, i]
        cols[f"{n}_time_of_peak_s"] = r["time_of_peak_force_s"][:, i]
    cols["peak_load_factor"] = r["peak_load_factor"]
    cols["solver_steps"] = np.asarray(loads.n_steps)
    return cols


def _log(progress, msg):
    if progress:
        print(msg, flush=True)


def run_sweep(raw: dict, source: str, out_dir, progress: bool = True) -> dict:
    """Run a `[cases]` batch and write cases.csv, metrics.json, resolved.json and figures."""
    from .._batch import batch_loads
    from .._sensitivity import batch_sensitivities

    stage = Stages("sweep", progress)
    study, sw = check_sweep_config(raw, source)
    sim, cases = study.simulation, study.cases
    names = sim.aircraft.gear_names
    stage(f"solving {cases.n_cases} cases in chunks of {min(study.chunk_size, cases.n_cases)}")
    out = Path(out_dir)
    resolved = dict(sim.resolved, cases=study.resolved, sweep=sw)
    _io.write_json(out / "resolved.json", resolved)
    chunk = min(study.chunk_size, cases.n_cases)
    t0 = time.perf_counter()
    loads = batch_loads(
        sim.aircraft,
        cases,
        sim.settings,
        chunk_size=chunk,
        progress="sweep" if progress else False,
        mesh=case_mesh_for(),
    )
    jax.block_until_ready(loads.peak_force_lb)
    elapsed = time.perf_counter() - t0
    stage("writing cases.csv (deck velocity at the spot per case)")
    cols = case_columns(cases)
    metrics = sweep_metrics(cols, loads, names, sim.stroke_ft)
    status = {"status": _status.names(loads.status)}
    _io.write_csv(out / "cases.csv", {**cols, **status, **loads_columns(loads, names)})
    from .plots import deck_label

    sea = {"sea_state": study.resolved.get("sea_state")} if study.resolved.get("sea_state") else {}
    title = (
        f"{Path(source).stem}: {cases.n_cases} cases, {deck_label(sim.resolved.get('deck'), sea)}"
    )
    ok = np.asarray(loads.status) == _status.Status.ok
    if sw["figures"] and ok.any():
        from .plots_batch import load_vs_parameters, peak_load_histograms

        stage("figures: peak-load histograms, load against parameters")

        force_ok = np.asarray(loads.peak_force_lb)[ok]
        _io.save_figure(peak_load_histograms(force_ok, names, title), out / "peak_load_hist.png")
        ranked = sorted(
            (
                (k, v)
                for k, v in metrics["spearman_worst_load_vs_parameter"].items()
                if v is not None
            ),
            key=lambda kv: -abs(kv[1]),
        )
        top = [k for k, _ in ranked[:3]]
        cols_ok = {k: np.asarray(v)[ok] for k, v in cols.items()}
        _io.save_figure(
            load_vs_parameters(cols_ok, force_ok, names, top, title),
            out / "peak_load_vs_parameters.png",
        )
    if ok.any():
        stage(
            f"worst cases: case {metrics['worst_case']['case']} and each gear's (solves, compiles)"
        )
        write_worst_cases(sim, cases, cols, metrics, out, figures=sw["figures"])
    n_sens = min(sw["sensitivity_cases"], cases.n_cases)
    if n_sens and sim.settings.contact == "smooth":
        stage(f"sensitivities of the first {n_sens} cases ([sweep] sensitivity_cases; compiles)")
        sens = batch_sensitivities(
            sim.aircraft,
            cases.slice(0, n_sens),
            sim.settings,
            chunk_size=min(n_sens, 32),
            progress="sweep sensitivities" if progress else False,
            mesh=case_mesh_for(),
        )
        e_sweep = np.asarray(sens.force_elasticity)
        mean_e = _nanmean(e_sweep)
        metrics["mean_force_elasticity"] = {
            g: dict(zip(sens.parameter_names, map(float, mean_e[i]))) for i, g in enumerate(names)
        }
        metrics["sensitivity_cases"] = n_sens
        if sw["figures"]:
            from .plots_batch import elasticity_heatmap

            stage("figures: elasticity heat map")
            _io.save_figure(
                elasticity_heatmap(
                    mean_e,
                    names,
                    sens.parameter_names,
                    f"{Path(source).stem}: mean over the first {n_sens} of {cases.n_cases} "
                    "cases, each gear's over those where it touches",
                    counts=_defined(e_sweep),
                ),
                out / "elasticity_heatmap.png",
            )
    metrics = with_units(metrics)
    _io.write_json(out / "metrics.json", metrics)
    stage("done")
    _log(
        progress,
        f"{cases.n_cases} cases in {elapsed:.2f} s (including compilation): "
        f"{cases.n_cases / elapsed:.0f} cases/s",
    )
    _warn_failed(loads.status, "sweep")
    return metrics


def _warn_failed(status, what):
    """One line on stderr naming the failed cases, if any (they are in the outputs, as null)."""
    import sys

    text = _status.summary(status)
    if text:
        print(
            f"landing-jax {what}: warning: {text}; their results are null (cases.csv "
            "`status` column)",
            file=sys.stderr,
        )


def _defined(x):
    """How many cases (axis 0) have a defined (non-NaN) entry: what `_nanmean` averages."""
    return np.sum(~np.isnan(np.asarray(x, float)), axis=0)


def _nanmean(x):
    """Mean over cases (axis 0) of the defined (non-NaN) entries; NaN where there are none."""
    x = np.asarray(x, float)
    n = np.sum(~np.isnan(x), axis=0)
    total = np.sum(np.where(np.isnan(x), 0.0, x), axis=0)
    return np.where(n > 0, total / np.maximum(n, 1), np.nan)


def worst_cases(loads, gear_names) -> dict[str, int]:
    """{gear: the solved case with that gear's largest peak load}."""
    force = _results(loads)["peak_force_lb"]
    ok = np.isfinite(force).any(axis=0)
    return {g: int(np.nanargmax(force[:, i])) for i, g in enumerate(gear_names) if ok[i]}


def write_worst_cases(sim, cases, cols, metrics, out, figures=True) -> dict:
    """Solve the worst case (`metrics["worst_case"]`) and each gear's worst case again and write
    each history, `worst_case.csv` and `worst_<gear>.csv` (time, per gear force, stroke, stroke
    rate, deck displacement; n_z), and with `figures` its `plots.landing_figure`
    (`worst_case.png`, `worst_<gear>.png`). Returns {file stem: case}."""
    from .._energy import strut_energy
    from .._simulate import simulate
    from .outputs import deck_displacement_ft, history_columns
    from .plots import case_title, deck_label, landing_figure

    names = sim.aircraft.gear_names
    per_gear = metrics.get("worst_case_per_gear") or {}
    todo = {"worst_case": metrics["worst_case"]["case"]}
    todo.update({f"worst_{g}": w["case"] for g, w in per_gear.items()})
    two_mass = sim.aircraft.gear.two_mass
    solved = {}  # the overall worst case is also one gear's: solved once
    for stem, i in todo.items():
        td, dk = cases.case(i)
        if i not in solved:
            solved[i] = simulate(sim.aircraft, td, dk, sim.settings)
        traj = solved[i]
        deck_ft = deck_displacement_ft(dk, sim.aircraft, traj.time_s)
        _io.write_csv(out / f"{stem}.csv", history_columns(traj, two_mass, deck_ft))
        if not figures:
            continue
        params = {k: float(np.asarray(v)[i]) for k, v in cols.items()}
        peak = np.asarray(traj.loads.peak_force_lb)
        g = int(np.argmax(peak)) if stem == "worst_case" else names.index(stem[len("worst_") :])
        head = (
            f"{'worst case' if stem == 'worst_case' else f'worst {names[g]}'}: case {i} of "
            f"{cases.n_cases}, {names[g]} peak {peak[g]:,.0f} lbf"
        )
        text = case_title(
            td, deck_label(sim.resolved.get("deck"), params), params["deck_velocity_down_ft_s"]
        )
        eff = np.asarray(strut_energy(traj).efficiency)
        _io.save_figure(landing_figure(traj, f"{head}\n{text}", deck_ft, eff), out / f"{stem}.png")
    return todo


def sensitivity_columns(sens) -> dict[str, np.ndarray]:
    """One row per (case, gear). A failed case's numbers are empty (null); a gear that never
    touched (its placeholders: force and stroke exactly 0) has force 0 and no stroke."""
    n, n_g, n_p = np.shape(sens.d_force_d_param)
    ok = np.repeat(np.asarray(sens.status) == _status.Status.ok, n_g)
    force = np.asarray(sens.peak_force_lb, float).reshape(-1)
    stroke = np.asarray(sens.peak_stroke_ft, float).reshape(-1)
    touched = ok & ((force != 0) | (stroke != 0))
    cols = {
        "case": np.repeat(np.arange(n), n_g),
        "gear": np.tile(np.asarray(sens.gear_names, dtype=object), n),
        "status": np.repeat(_status.names(sens.status), n_g),
        "peak_force_lb": np.where(ok, force, np.nan),
        "peak_stroke_ft": np.where(touched, stroke, np.nan),
    }
    tables = (
        ("d_force", sens.d_force_d_param),
        ("elasticity_force", sens.force_elasticity),
        ("d_stroke", sens.d_stroke_d_param),
        ("elasticity_stroke", sens.stroke_elasticity),
    )
    for prefix, arr in tables:
        a = np.where(ok[:, None], np.asarray(arr).reshape(n * n_g, n_p), np.nan)
        for j, p in enumerate(sens.parameter_names):
            cols[f"{prefix}.{p}"] = a[:, j]
    return cols


def run_sensitivity(raw: dict, source: str, out_dir, progress: bool = True) -> dict:
    """Jacobians of peak load and stroke for the config's cases; CSVs, metrics, heat map."""
    from .._sensitivity import batch_sensitivities
    from .console import Stages
    from .plots_batch import elasticity_heatmap

    stage = Stages("sensitivity", progress)
    study, s = check_sensitivity_config(raw, source)
    sim, cases = study.simulation, study.cases
    if s["count"] is not None:
        cases = cases.slice(0, min(s["count"], cases.n_cases))
    stage(f"Jacobians of {cases.n_cases} cases (the first chunk compiles)")
    out = Path(out_dir)
    _io.write_json(out / "resolved.json", dict(sim.resolved, cases=study.resolved, sensitivity=s))
    t0 = time.perf_counter()
    sens = batch_sensitivities(
        sim.aircraft,
        cases,
        sim.settings,
        chunk_size=min(s["chunk_size"], cases.n_cases),
        progress="sensitivity" if progress else False,
        mesh=case_mesh_for(),
    )
    elapsed = time.perf_counter() - t0
    stage("writing jacobians.csv, elasticity_mean.csv, metrics.json and the heat map")
    names, pnames = sens.gear_names, sens.parameter_names
    _io.write_csv(out / "jacobians.csv", sensitivity_columns(sens))
    e_f = np.asarray(sens.force_elasticity)
    e_s = np.asarray(sens.stroke_elasticity)
    mean_f, mean_s = _nanmean(e_f), _nanmean(e_s)
    summary = {"gear": np.asarray(names, dtype=object)}
    for j, p in enumerate(pnames):
        summary[f"force.{p}"] = mean_f[:, j]
    for j, p in enumerate(pnames):
        summary[f"stroke.{p}"] = mean_s[:, j]
    _io.write_csv(out / "elasticity_mean.csv", summary)
    table = lambda m: {g: dict(zip(pnames, map(float, m[i]))) for i, g in enumerate(names)}
    dominant = {
        g: pnames[int(np.nanargmax(np.abs(mean_f[i])))] if np.isfinite(mean_f[i]).any() else None
        for i, g in enumerate(names)
    }
    metrics = {
        "count": cases.n_cases,
        "failed": int(np.sum(np.asarray(sens.status) != _status.Status.ok)),
        "status": _status.counts(sens.status),
        "parameters": dict(zip(pnames, map(float, np.asarray(sens.parameter_values)))),
        "mean_force_elasticity": table(mean_f),
        "mean_stroke_elasticity": table(mean_s),
        "p95_abs_force_elasticity": table(_nanpercentile(np.abs(e_f), 95)),
        "dominant_parameter": dominant,
    }
    metrics = with_units(metrics)
    _io.write_json(out / "metrics.json", metrics)
    _io.save_figure(
        elasticity_heatmap(
            mean_f,
            names,
            pnames,
            f"{Path(source).stem}: mean over {cases.n_cases} cases, each gear's over those "
            "where it touches",
            counts=_defined(e_f),
        ),
        out / "elasticity_heatmap.png",
    )
    _log(
        progress,
        f"sensitivities of {cases.n_cases} cases in {elapsed:.2f} s (including compilation)",
    )
    _warn_failed(sens.status, "sensitivity")
    return metrics


def _nanpercentile(x, q):
    """`np.nanpercentile` over axis 0, NaN (no warning) where a column has no defined entry."""
    x = np.asarray(x, float)
    out = np.full(x.shape[1:], np.nan)
    some = np.any(~np.isnan(x), axis=0)
    if some.any():
        out[some] = np.nanpercentile(x[:, some], q, axis=0)
    return out


def _cmd(run):
    def cmd(args) -> int:
        from .config import read_config
        from .runs import run_folder

        raw = read_config(args.config)
        with run_folder(args.out, args.command, force=args.force):  # --out checked: nothing ran
            run(raw, str(args.config), args.out, progress=not args.quiet)
        print(f"wrote {args.out}")
        return 0

    return cmd


SWEEP_EPILOG = """\
writes into DIR:
  cases.csv      one row per case: its drawn parameters, deck_velocity_down_ft_s (the deck's
                 vertical velocity at the spot at t = 0, positive DOWN), relative_sink_ft_s,
                 status, per gear peak force (lbf), peak stroke (ft), first contact and time
                 of peak (s), peak load factor, solver steps
  metrics.json   cases per status, per-gear percentiles of peak load and stroke, cases at full
                 stroke, the worst case, rank correlations, mean elasticities; a `units` block
  peak_load_hist.png, peak_load_vs_parameters.png, elasticity_heatmap.png
  worst_case.csv, worst_case.png, worst_<gear>.csv, worst_<gear>.png
                 the worst case overall and each gear's: time histories (force, stroke,
                 stroke rate, deck displacement per gear, n_z) and their figure
  resolved.json  the config with every default filled in

example:
  landing-jax sweep experiments/sweep_ss5.toml --out out/sweep
"""
SENSITIVITY_EPILOG = """\
writes into DIR:
  jacobians.csv        one row per (case, gear): status, peak force (lbf) and stroke (ft),
                       d_force.P (lbf per unit of P), d_stroke.P (ft per unit of P) and the
                       elasticities d ln F / d ln P, d ln s / d ln P (dimensionless)
  elasticity_mean.csv  per gear, the mean elasticities over the solved cases
  metrics.json         the design parameters, mean and p95 elasticities, the dominant parameter
                       per gear; a `units` block
  elasticity_heatmap.png, resolved.json

example:
  landing-jax sensitivity experiments/sensitivity_ss5.toml --out out/sensitivity
"""


def register(subparsers) -> None:
    """Add `sweep` and `sensitivity` to the `landing-jax` command line."""

    from .console import add_quiet, help_texts

    for name, run, text, epilog in (
        (
            "sweep",
            run_sweep,
            "run a batch of touchdown cases from a config ([cases])",
            SWEEP_EPILOG,
        ),
        (
            "sensitivity",
            run_sensitivity,
            "Jacobians of peak loads w.r.t. the design, per case",
            SENSITIVITY_EPILOG,
        ),
    ):
        p = subparsers.add_parser(
            name,
            help=text,
            **help_texts(
                text[0].upper() + text[1:] + ".",
                epilog,
            ),
        )
        p.add_argument("config", type=Path)
        p.add_argument("--out", type=Path, required=True, help="output folder")
        add_quiet(p)
        p.add_argument("--force", action="store_true", help="replace an earlier run in --out")
        p.set_defaults(func=_cmd(run))
