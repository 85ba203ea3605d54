"""`landing-jax optimize CONFIG.toml --out DIR`: robust gear sizing, and `run_optimize` (the
experiment runner's entry point).

DIR receives `design.json` (the selected design with units, bounds and the baseline),
`history.csv` (one row per step), `metrics.json` (`baseline` and `optimized`, each on `train`
and `heldout` cases, and `design`: the gear model and each gear's design parameters, baseline
and optimized; `heldout`: the verdict on the held-out cases; `outer`: the outer loop's rounds),
`convergence.png`, `peak_distributions.png`, `worst_case_history.png`, `resolved.json` and
`checkpoint.npz` (for `--resume`; `checkpoint_round<r>.npz` for the outer loop's rounds).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import time
import warnings
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from landing_jax import map_chunks, require_ok
from landing_jax.io import files as _io
from landing_jax.io.devices import case_mesh_for
from landing_jax.io.schema import ConfigError, is_finite_number, where
from landing_jax.io.units import with_units

from . import _config as _cfg
from ._compare import compare_from_config
from ._design import PIN, UNIT_LABELS, gear_model, split_parameter
from ._drop import drop_report
from ._evaluate import efficiencies, linear_drop_optimum, summarize
from ._history import multiplier_update_steps
from ._objective import static_load_lb
from ._outer import OuterSpec, run_outer
from ._problem import Problem, batch_trajectories

OPTIMIZE_EPILOG = """\
writes into DIR:
  design.json        the selected design: each gear's parameters with units and bounds, and
                     the baseline's
  history.csv        one row per step: the objective, each constraint, the KKT residual,
                     feasibility, step size, evaluations, multiplier updates, the design
  metrics.json       baseline and optimized (and compare) on the train and held-out cases,
                     the improvement, the design, the optimisation, the held-out verdict
                     (heldout: feasible, cases over, stroke / limit, worst load) and the
                     outer loop's rounds; a `units` block
  convergence.png, peak_distributions.png, worst_case_history.png
  checkpoint.npz     the loop's state, for --resume (checkpoint_round<r>.npz: outer rounds)
  resolved.json      the config with every default filled in

examples:
  landing-jax optimize experiments/gear_sizing_ss5.toml --out out/sizing
  landing-jax optimize experiments/gear_sizing_ss5.toml --out out/sizing --resume
"""


METRICS_UNITS = {
    "worst_peak_force_lb_overall": "lbf (the worst over gears and cases)",
    "worst_case": "case index of each gear's worst peak load (from 0)",
    "worst_normalised_load": "1 (peak force / the gear's reference load)",
    "stroke_violation": "1 (max stroke / stroke_ft - 1)",
    "cases_over_stroke": "cases",
    "cases_bottomed": "cases",
    "max_load_factor": "g: n_z = ΣF / W (deck reaction over weight), dimensionless",
    "efficiency_available_stroke": "1 (E / (F_peak × stroke_ft))",
    "efficiency_median": "1 (median over cases of E / (F_peak × stroke_peak))",
    "improvement": "1 (relative change of the worst peak load: optimized / other - 1)",
    "damping_ratio": "1 (c / (2 sqrt(k m)))",
    "force_factor": "1 (g h: F_peak = m v² g h / S)",
    "constraint_tol": "1 (relative)",
    "temperature": "1 (on loads normalised by the reference loads)",
    "selected_objective_smooth": "1 (loads normalised by the reference loads)",
    "selected_objective_exact": "1 (loads normalised by the reference loads)",
    "selected_violation": "1 (relative)",
    "kkt_tol": "1 (projected gradient of the augmented Lagrangian, normalised log-parameters)",
    "selected_kkt_residual": "1 (projected gradient of the augmented Lagrangian, normalised "
    "log-parameters)",
    "selected_feasibility": "1 (relative: violation and complementarity)",
    "evaluations": "evaluations of the training batch (objective and gradient)",
    "unsolved_trials": "line-search trials (of the evaluations) rejected as unsolved",
    "stroke_margin": "1 (fraction of each gear's stroke kept in reserve by the constraint)",
    "stroke_utilisation": "1 (max stroke / available stroke, the unmargined limit)",
    "strut_efficiency": "1 (the drop test's: strut work / (peak strut force x max stroke))",
    "min_strut_efficiency": "1 (the drop-test constraint's bound)",
    "stroke_used_fraction": "1 (max stroke / stroke_ft)",
    "lift_ratio": "1 (lift / weight)",
    "pool_worst_stroke_utilisation": "1 (max over pool cases and gears of stroke / available "
    "stroke)",
    "pool_cases_over_stroke": "cases",
    "training_cases": "cases",
    "pool_count": "cases",
    "added_pool_cases": "case index of the pool (from 0)",
    "added_per_round": "cases",
    "round": "outer round (from 0)",
    "rounds": "outer rounds (re-optimisations) at most",
    "rounds_run": "outer rounds run (0: the first optimisation only)",
    "pool_seed": "seed",
}
"""metrics.json's fields without a unit suffix (`landing_jax.io.units`)."""


def register(subparsers) -> None:

    from landing_jax.io.console import add_quiet, help_texts

    p = subparsers.add_parser(
        "optimize",
        help="size the gear's design parameters (L-BFGS augmented Lagrangian)",
        **help_texts(
            "Size the gear's design parameters ([design]) for the lowest robust peak "
            "load over a [cases] batch within the stroke limits ([optimize]).",
            OPTIMIZE_EPILOG,
        ),
    )
    p.add_argument("config", type=Path)
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.npz")
    p.add_argument("--force", action="store_true", help="replace an earlier run in --out")
    add_quiet(p)
    p.add_argument(
        "--max-iter",
        type=int,
        default=None,
        help="stop after this many steps in all (per round with [optimize.outer]; the "
        "schedule keeps the config's max_iter as its horizon; with --resume: evaluate a "
        "checkpoint early)",
    )
    p.set_defaults(func=_cmd_optimize)


def _cmd_optimize(args) -> int:
    from landing_jax.io.config import read_config
    from landing_jax.io.runs import run_folder

    raw = read_config(args.config)
    with run_folder(args.out, "optimize", force=args.force, resume=args.resume, resumable=True):
        m = run_optimize(
            raw,
            str(args.config),
            args.out,
            resume=args.resume,
            progress=not args.quiet,
            max_iter=args.max_iter,
        )
    b, o = m["baseline"]["heldout"], m["optimized"]["heldout"]
    print(
        f"held-out worst peak load: baseline {b['worst_peak_force_lb_overall']:.0f} lbf, "
        f"optimised {o['worst_peak_force_lb_overall']:.0f} lbf "
        f"({100 * m['improvement']['heldout_worst_peak_change']:+.1f}%)"
    )
    print(
        f"stroke limits met on held-out cases: {o['meets_stroke']} "
        f"({o['cases_over_stroke']} of {o['n_cases']} over); wrote {args.out}"
    )
    return 0


def _cases(raw, source, seed=None, count=None):
    from landing_jax.io.cases_config import case_study_from_config

    if "cases" not in raw:
        raise ConfigError(f"{where(source, 'cases')}: missing; optimize needs a [cases] batch")
    r = copy.deepcopy(raw)
    if seed is not None:
        r["cases"]["seed"] = seed
    if count is not None:
        r["cases"]["count"] = count
    return case_study_from_config(r, source, sections=tuple(_cfg.OPTIMIZE_SECTIONS)).cases


def _fingerprint(raw) -> str:
    return hashlib.sha256(json.dumps(raw, sort_keys=True, default=str).encode()).hexdigest()


def build_problem(raw: dict, source: str):
    """Validate the config and build (Problem, LoopSpec, extras) without running anything."""
    from landing_jax.io.config import simulation_from_config

    sim = simulation_from_config(raw, source, sections={"cases", *_cfg.OPTIMIZE_SECTIONS})
    o = _cfg.optimize_options(raw, source, sim)
    obj, cons, loop = _cfg.specs_from_options(o, source)
    if sim.settings.contact != "smooth":
        raise ConfigError(
            f'{where(source, "solver", "contact")}: optimize needs "smooth" '
            "contact for gradients (use [optimize] eval_contact for evaluation)"
        )
    aircraft = sim.aircraft
    names = aircraft.gear_names
    stroke = sim.stroke_ft  # an oleo strut's own stroke, or the linear gear's [gear.X] stroke_ft
    for n, s in zip(names, stroke):
        if s is None:
            raise ConfigError(
                f"{where(source, f'gear.{n}', 'stroke_ft')}: missing; optimize "
                "needs every gear's available stroke (ft)"
            )
    ref = _reference_lb(o, aircraft, source)
    space, design_resolved = _cfg.design_from_config(raw, source, aircraft)
    train = _cases(raw, source)
    heldout_count = o["heldout_count"] or train.n_cases
    if raw["cases"].get("seed", raw.get("seed", 0)) == o["heldout_seed"]:
        raise ConfigError(
            f"{where(source, 'optimize', 'heldout_seed')} = {o['heldout_seed']}: "
            "must differ from the training seed"
        )
    heldout = _cases(raw, source, seed=o["heldout_seed"], count=heldout_count)
    ot = o["outer"]
    outer = OuterSpec(ot["rounds"], ot["add_per_round"])
    pool = None
    if outer.rounds:
        sec = "optimize.outer"
        if raw["cases"].get("generator") == "grid":
            raise ConfigError(
                f"{where(source, sec, 'rounds')}: the outer loop draws its pool with another "
                'seed, and a [cases] generator = "grid" gives the same cases for every seed'
            )
        seeds = {"training": raw["cases"].get("seed", raw.get("seed", 0))}
        seeds["held-out"] = o["heldout_seed"]
        for what, other in seeds.items():
            if ot["pool_seed"] == other:
                raise ConfigError(
                    f"{where(source, sec, 'pool_seed')} = {other}: must differ from the {what} seed"
                )
        pool = _cases(raw, source, seed=ot["pool_seed"], count=ot["pool_count"])
    sink_ref = float(np.max(np.asarray(train.touchdown.sink_rate_ft_s)))
    problem = Problem(
        aircraft=aircraft,
        space=space,
        cases=train,
        reference_lb=jnp.asarray(ref),
        stroke_ft=jnp.asarray(stroke, float),
        sink_ref_ft_s=jnp.asarray(max(sink_ref, 1.0)),
        settings=sim.settings,
        objective=obj,
        constraints=cons,
        drop_test=_cfg.drop_test_from_options(o["drop_test"], source, aircraft, space, sink_ref),
        mesh=case_mesh_for(),  # one device per CPU core from the command line (io.devices)
    )
    dropped = o.pop("dropped", {})
    resolved = dict(sim.resolved, optimize=o, design=design_resolved, cases=raw.get("cases", {}))
    if dropped:  # the other optimizer's keys, inherited from a parent config (optimize_options)
        resolved["notes"] = [f"[optimize] {note}" for note in dropped.values()]
    compare = compare_from_config(raw, source, names)
    if compare is not None:
        resolved["compare"] = compare[2]
    return (
        problem,
        loop,
        dict(
            sim=sim,
            options=o,
            heldout=heldout,
            resolved=resolved,
            compare=compare,
            outer=outer,
            pool=pool,
            source=source,
        ),
    )


def _reference_lb(o: dict, aircraft, source: str) -> np.ndarray:
    """Each gear's reference load R_i (lbf): its static load share (`reference = "static"`),
    or `[optimize.allowable_lb]`, which must name every gear and only those."""
    if o["reference"] == "static":
        return static_load_lb(aircraft)
    names = aircraft.gear_names
    al = o["allowable_lb"]
    for k, v in al.items():
        if k not in names:
            raise ConfigError(
                f"{where(source, 'optimize', f'allowable_lb.{k}')}: no gear "
                f"named {k!r}; gears are {', '.join(names)}"
            )
        if not (is_finite_number(v) and v > 0):
            raise ConfigError(
                f"{where(source, 'optimize', f'allowable_lb.{k}')} = {v!r}: "
                "expected a positive load (lbf)"
            )
    missing = [n for n in names if n not in al]
    if missing:
        raise ConfigError(
            f"{where(source, 'optimize', 'allowable_lb')}: missing gears "
            f'{missing} (reference = "allowable")'
        )
    return np.asarray([al[n] for n in names], float)


_trajectories_jit = eqx.filter_jit(batch_trajectories)


def _per_gear(names, arr):
    return {n: (None if not np.isfinite(v) else float(v)) for n, v in zip(names, arr)}


def _eval_settings(problem, extras):
    o = extras["options"]
    return problem.settings.replace(contact=o["eval_contact"], n_output=o["eval_samples"])


def _eval_chunk(extras) -> int:
    """The evaluation's chunk size: [cases] chunk_size, at most the larger of the training
    (as configured) and held-out counts; the outer loop's pool is judged in the same chunks, so
    that one compilation serves it too."""
    chunk = int(extras["resolved"]["cases"].get("chunk_size", 256))
    return min(chunk, max(extras["n_train"], extras["heldout"].n_cases))


def _pool_judge(problem, extras):
    """judge(design) -> (P, G) peak strokes (ft) of the pool, simulated as the final evaluation
    simulates the held-out cases (`eval_contact`, `eval_samples`, the same chunks)."""
    settings, chunk, pool = _eval_settings(problem, extras), _eval_chunk(extras), extras["pool"]

    def judge(design):
        ac = problem.space.apply(problem.aircraft, design)
        tr = map_chunks(lambda c: _trajectories_jit(ac, c, settings, problem.mesh), pool, chunk)
        require_ok(tr.loads.status, "optimize: judging a design on the outer loop's pool")
        return np.asarray(tr.loads.peak_stroke_ft)

    return judge


def _evaluate_all(problem, extras, designs: dict) -> tuple[dict, dict]:
    """metrics per design and batch, and the trajectories the figures need.

    Every case is simulated (`simulate`, output grid of `eval_samples` points) in fixed-size
    chunks: one compilation serves both designs and both batches, and gives each case's exact
    peaks and the energies of the efficiency.
    """
    names = problem.aircraft.gear_names
    g = len(names)
    settings = _eval_settings(problem, extras)
    batches = {"train": problem.cases, "heldout": extras["heldout"]}
    chunk = _eval_chunk(extras)
    metrics, data = {}, {}
    for d, ac in designs.items():
        metrics[d] = {}
        for b, cs in batches.items():
            tr = map_chunks(lambda c: _trajectories_jit(ac, c, settings, problem.mesh), cs, chunk)
            require_ok(tr.loads.status, f"optimize: evaluating the {d} design on the {b} cases")
            peaks = {
                "peak_force_lb": np.asarray(tr.loads.peak_force_lb),
                "peak_stroke_ft": np.asarray(tr.loads.peak_stroke_ft),
                "peak_load_factor": np.asarray(tr.loads.peak_load_factor),
            }
            m = summarize(
                names, peaks, problem.reference_lb, problem.stroke_ft, extras["loop"].constraint_tol
            )
            eff = efficiencies(tr, problem.stroke_ft, two_mass=type(ac.gear).two_mass)
            worst = peaks["peak_force_lb"].argmax(axis=0)  # each gear's design case
            cols = np.arange(g)
            m["efficiency"] = _per_gear(names, eff["efficiency"][worst, cols])
            m["efficiency_available_stroke"] = _per_gear(
                names, eff["efficiency_available"][worst, cols]
            )
            m["energy_ft_lb"] = _per_gear(names, eff["energy_ft_lb"][worst, cols])
            with warnings.catch_warnings():  # a gear that never touches: null, not a warning
                warnings.simplefilter("ignore", RuntimeWarning)
                median = np.nanmedian(eff["efficiency"], axis=0)
            m["efficiency_median"] = _per_gear(names, median)
            metrics[d][b] = m
            data[(d, b)] = dict(
                peaks=peaks, time_s=np.asarray(tr.time_s), force_lb=np.asarray(tr.force_lb)
            )
    return metrics, data


def run_optimize(
    raw: dict,
    source: str,
    out_dir,
    resume: bool = False,
    progress: bool = True,
    max_iter: int | None = None,
    _callback=None,
) -> dict:
    """Run the `[optimize]` experiment of a config into `out_dir`; return metrics.json's dict.

    **Arguments:** `raw` (the config dict, `extends` resolved), `source` (its name, for
    messages), `out_dir`, `resume` (continue from `out_dir/checkpoint.npz` when present),
    `progress` (tqdm bar), `max_iter` (override the step cap; the schedule keeps the config's
    horizon and the checkpoint stays valid). Raises `ConfigError` on a bad config before anything
    is traced.
    """
    if max_iter is not None and max_iter < 1:
        raise ConfigError(f"--max-iter {max_iter}: expected a positive number of steps")
    from landing_jax.io.console import Stages

    stage = Stages("optimize", progress)
    out = Path(out_dir)
    problem, loop, extras = build_problem(raw, source)
    stage(
        f"{loop.optimizer} loop on {problem.cases.n_cases} training cases (the first step "
        "compiles the gradient)"
    )
    if max_iter is not None:
        loop = dataclasses.replace(loop, max_iter=max_iter, schedule_steps=loop.max_iter)
    extras["loop"] = loop
    extras["n_train"] = problem.cases.n_cases
    _io.write_json(out / "resolved.json", extras["resolved"])
    result, rounds, problem = _optimise(
        problem, loop, extras, out, resume, progress, _fingerprint(raw), _callback
    )
    extras["rounds"] = rounds
    designs = {
        "baseline": problem.aircraft,
        "optimized": problem.space.apply(problem.aircraft, result.design),
    }
    if extras["compare"] is not None:
        designs["compare"] = extras["compare"][1]
    stage(
        f"evaluating {', '.join(designs)} on the training and {extras['heldout'].n_cases} "
        "held-out cases"
    )
    metrics, data = _evaluate_all(problem, extras, designs)
    _summarise(metrics, problem, extras, result, designs)
    stage("writing metrics.json, design.json, history.csv and the figures")
    metrics = with_units(metrics, METRICS_UNITS)
    _io.write_json(out / "metrics.json", metrics)
    _io.write_json(out / "design.json", _design_json(problem, result, designs["optimized"]))
    _io.write_csv(out / "history.csv", _history_columns(result, problem))
    _figures(out, problem, extras, result, designs, data, metrics)
    stage("done")
    return metrics


def _optimise(problem, loop, extras, out: Path, resume, progress, fingerprint, callback):
    """The loop (`run`, inside the outer loop of `[optimize.outer]` when it has rounds),
    checkpointing into out/checkpoint.npz (and checkpoint_round<r>.npz); prints its wall time
    with `progress` (not in metrics.json: re-runs stay byte-identical). Returns (result, the
    outer rounds' records, the training problem of the last round: its cases in use)."""
    t0 = time.perf_counter()
    outer = extras["outer"]
    judge = _pool_judge(problem, extras) if outer.rounds else None
    result, rounds, final = run_outer(
        problem,
        loop,
        outer,
        extras["pool"],
        judge,
        checkpoint_path=out / "checkpoint.npz",
        resume=resume,
        progress=progress,
        fingerprint=fingerprint,
        callback=callback,
    )
    wall_opt = time.perf_counter() - t0
    if progress:
        how = f" over {len(rounds)} outer rounds" if rounds else ""
        print(f"optimisation: {result.n_steps} steps{how} in {wall_opt:.1f} s")
    return result, rounds, final


def _summarise(metrics: dict, problem, extras, result, designs) -> None:
    """Add to the per-design metrics the comparison's label, `improvement` (relative change
    of the worst peak), the linear gear's drop optimum, `design` and `optimization`."""
    if "compare" in metrics:
        metrics["compare"] = dict(label=extras["compare"][0], **metrics["compare"])
    best = result.history[result.best_step]
    space, names = problem.space, problem.aircraft.gear_names
    baseline, optimized = designs["baseline"], designs["optimized"]
    bm, om = metrics["baseline"], metrics["optimized"]
    change = lambda b: (
        om[b]["worst_peak_force_lb_overall"] / bm[b]["worst_peak_force_lb_overall"] - 1.0
    )
    model = gear_model(baseline.gear)
    metrics["improvement"] = {
        "train_worst_peak_change": change("train"),
        "heldout_worst_peak_change": change("heldout"),
    }
    if "compare" in metrics:
        cm = metrics["compare"]
        for b in ("train", "heldout"):
            metrics["improvement"][f"{b}_worst_peak_vs_compare"] = (
                om[b]["worst_peak_force_lb_overall"] / cm[b]["worst_peak_force_lb_overall"] - 1.0
            )
    if model == "linear":
        metrics["linear_spring_damper_optimum"] = linear_drop_optimum()
    metrics["design"] = {
        "gear_model": model,
        "parameters": list(space.parameters),
        "optimized": {n: _gear_values(space, optimized, i) for i, n in enumerate(names)},
        "baseline": {n: _gear_values(space, baseline, i) for i, n in enumerate(names)},
    }
    if problem.drop_test is not None:  # the sized strut on the rig (_drop.py)
        rigs = {k: v for k, v in designs.items() if k in ("baseline", "optimized")}
        metrics["drop_test"] = drop_report(problem.drop_test, rigs)
    loop = extras["loop"]
    h = om["heldout"]
    metrics["heldout"] = {
        "feasible": h["meets_stroke"],
        "cases_over_stroke": h["cases_over_stroke"],
        "n_cases": h["n_cases"],
        "stroke_utilisation": {n: h["max_stroke_ft"][n] / h["stroke_ft"][n] for n in names},
        "worst_peak_force_lb": h["worst_peak_force_lb_overall"],
        "stroke_margin": problem.constraints.stroke_margin,
    }
    outer, rounds = extras["outer"], extras.get("rounds", [])
    if outer.rounds:
        ot = extras["options"]["outer"]
        last = rounds[-1]
        metrics["outer"] = {
            "rounds": outer.rounds,
            "added_per_round": outer.add_per_round,
            "pool_count": ot["pool_count"],
            "pool_seed": ot["pool_seed"],
            "rounds_run": len(rounds) - 1,
            "pool_met": last["pool_cases_over_stroke"] == 0,
            "training_cases": last["training_cases"],
            "per_round": rounds,
        }
    metrics["optimization"] = {
        "steps": result.n_steps,
        "selected_step": result.best_step,
        "feasible_on_train": result.feasible,
        "converged": result.converged,
        "stop_reason": result.stop_reason,
        "optimizer": loop.optimizer,
        "evaluations": result.history[-1]["evaluations"],
        "unsolved_trials": result.history[-1].get("unsolved_trials", 0),
        "kkt_tol": loop.kkt_tol,
        "constraint_tol": loop.constraint_tol,
        "objective": problem.objective.kind,
        "temperature": problem.objective.temperature,
        "selected_objective_smooth": best["objective"],
        "selected_objective_exact": best["exact_objective"],
        "selected_kkt_residual": best["kkt_residual"],
        "selected_feasibility": best["feasibility"],
        "selected_violation": {
            k[len("violation_") :]: v for k, v in best.items() if k.startswith("violation_")
        },
        "eval_contact": extras["options"]["eval_contact"],
    }


def _gear_values(space, aircraft, i: int) -> dict:
    """Gear i's design parameters (floats); with the metering pin, the gear's pin table
    (`pin_stroke_ft`, `pin_diameter_in`: lists, None where the gear has no pin) in place of
    the ratio."""
    gear = aircraft.gear
    out = {p: float(getattr(gear, p)[i]) for p in space.parameters if p != PIN}
    if PIN in space.parameters:
        for f in ("pin_stroke_ft", "pin_diameter_in"):
            v = getattr(gear, f)
            out[f] = None if v is None else np.asarray(v)[i].tolist()
    return out


def _design_json(problem, result, optimized) -> dict:
    """design.json: units, the gear model, each group's values and bounds, and per gear the
    optimized and baseline parameters, stroke and reference load (and, for linear gear, the
    damping ratio against the static mass share)."""
    space, baseline, names = problem.space, problem.aircraft, problem.aircraft.gear_names
    model = gear_model(baseline.gear)
    units = {
        split_parameter(p)[0]: UNIT_LABELS.get(split_parameter(p)[1], split_parameter(p)[1])
        for p in space.parameters
    }
    try:
        static = static_load_lb(problem.aircraft)
    except ValueError:  # a layout with a gear carrying no static load: no damping ratio
        static = None
    gears = {}
    for i, n in enumerate(names):
        entry = _gear_values(space, optimized, i)
        entry.update({f"baseline_{k}": v for k, v in _gear_values(space, baseline, i).items()})
        entry["stroke_ft"] = float(problem.stroke_ft[i])
        entry["reference_load_lb"] = float(problem.reference_lb[i])
        if model == "linear" and static is not None:
            # zeta = c / (2 sqrt(k m)), m = the gear's static load / g (whatever the reference)
            k = float(optimized.gear.stiffness_lb_ft[i])
            c = float(optimized.gear.damping_lb_s_ft[i])
            m = float(static[i]) / 32.174
            entry["damping_ratio_vs_static_mass"] = float(c / (2 * np.sqrt(k * m)))
        gears[n] = entry
    return {
        "units": dict(units, stroke="ft", load="lbf"),
        "gear_model": model,
        "groups": space.as_dict(result.design),
        "gears": gears,
        "selected_step": result.best_step,
        "feasible_on_train": result.feasible,
    }


def _history_columns(result, problem) -> dict[str, np.ndarray]:
    """history.csv's columns: one row per step; per-group parameters as `<group>_<field>`,
    other per-gear entries as `<key>_<gear>` (the unconstrained `u_*` left out)."""
    space, names = problem.space, problem.aircraft.gear_names
    cols: dict[str, list] = {"step": list(range(len(result.history)))}
    for k in result.history[0]:
        if k.startswith("u_"):
            continue
        v0 = result.history[0][k]
        if isinstance(v0, list):
            param = k in space.parameters  # per group: "<group>_<field>"
            labels = space.group_names if param else names
            for j, lab in enumerate(labels):
                if isinstance(v0[j], list):  # the pin: "<group>_<field>_<station>"
                    for s in range(len(v0[j])):
                        cols[f"{lab}_{k}_{s}"] = [r[k][j][s] for r in result.history]
                    continue
                cols[f"{lab}_{k}" if param else f"{k}_{lab}"] = [r[k][j] for r in result.history]
        else:
            cols[k] = [r[k] for r in result.history]
    return {k: np.asarray(v) for k, v in cols.items()}


def convergence_title(name, optimizer, steps, stop_reason, best_step, feasible) -> str:
    """convergence.png's title: the run, its optimizer, steps, stop and the selected step."""
    which = "feasible" if feasible else "least infeasible"
    return (
        f"{name}: {optimizer}, {steps} steps, stopped on {stop_reason}\n"
        f"step {best_step} selected ({which} on the training cases)"
    )


_DESIGN_WORDS = {"baseline": "baseline", "optimized": "optimised"}
"""The figures' words for metrics.json's design keys (the docs' spelling)."""


def _figures(out: Path, problem, extras, result, designs, data, metrics) -> None:
    """convergence.png, peak_distributions.png (and _vs_compare), worst_case_history.png."""
    from . import _plots

    names = problem.aircraft.gear_names
    n_heldout = metrics["baseline"]["heldout"]["n_cases"]
    _io.save_figure(
        _plots.convergence_figure(
            result.history,
            extras["loop"].constraint_tol,
            result.best_step,
            extras["loop"].kkt_tol,
            multiplier_update_steps(result.history, extras["loop"]),
            convergence_title(
                Path(extras["source"]).stem,
                extras["loop"].optimizer,
                result.n_steps,
                result.stop_reason,
                result.best_step,
                result.feasible,
            ),
            [r["training_cases"] for r in extras.get("rounds", [])],
        ),
        out / "convergence.png",
    )
    ph = {d: data[(d, "heldout")]["peaks"]["peak_force_lb"] for d in designs}
    _io.save_figure(
        _plots.distribution_figure(
            names,
            ph["baseline"],
            ph["optimized"],
            f"held-out peak loads ({n_heldout} cases)",
        ),
        out / "peak_distributions.png",
    )
    if "compare" in ph:
        _io.save_figure(
            _plots.distribution_figure(
                names,
                ph["compare"],
                ph["optimized"],
                f"held-out peak loads ({n_heldout} cases)",
                labels=(
                    extras["compare"][0],
                    f"optimised {gear_model(problem.aircraft.gear)} gear",
                ),
            ),
            out / "peak_distributions_vs_compare.png",
        )
    panels, worst = [], {}
    for d in ("baseline", "optimized"):
        case, gear = np.unravel_index(np.argmax(ph[d]), ph[d].shape)
        worst.setdefault((int(case), int(gear)), []).append(d)
    before, after = data[("baseline", "heldout")], data[("optimized", "heldout")]
    for (case, gear), ds in worst.items():  # one panel where both designs share a case
        whose = " and ".join(_DESIGN_WORDS[d] for d in ds) + (
            " designs" if len(ds) > 1 else " design"
        )
        panels.append(
            (
                f"worst held-out case for the {whose}\ncase {case}, {names[gear]}: "
                + ", ".join(
                    f"{_DESIGN_WORDS[d]} {ph[d][case, gear]:,.0f} lbf"
                    for d in ("baseline", "optimized")
                ),
                before["time_s"][case],
                before["force_lb"][case],
                after["force_lb"][case],
            )
        )
    _io.save_figure(_plots.worst_case_figure(names, panels), out / "worst_case_history.png")
