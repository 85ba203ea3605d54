"""Measure an optimizer on two sizing problems (the figures of docs/sizing.md, "Choosing the
optimizer"); one JSON line per run on stdout.

    python -m optimize.measure closed_form --optimizer lbfgs --start 10
    python -m optimize.measure ss5 --optimizer adam

`closed_form`: the one-gear drop of tests/test_optimize_closed_form.py (gear under the CG, still
deck, lift = weight, W 10,000 lb; default 10 ft/s onto 0.25 ft in 0.3 s), from the optimum's
k and c times `--start`; reported against the closed-form optimum (`linear_drop_optimum`).
`ss5`: experiments/gear_sizing_ss5.toml cut down to 16 training cases, without its stroke margin
and outer loop; with `--optimizer lbfgs` its first-order settings are dropped (the loop's
defaults), with a first-order optimizer the config's own loop is kept. Either runs `--max-iter`
steps at most, without checkpoints; `--max-step` sets L-BFGS's first trial move in s (the
default 0.1 was picked from 0.1 / 0.25 / 0.5 / 1.0 on the closed form: 34 / 32 / 34 / 41 steps
from 10x too stiff, 36 / 81 / 45 / 58 evaluations).
"""

from __future__ import annotations

import argparse
import json
import math
import time
import tomllib
from pathlib import Path

CONFIG = Path(__file__).resolve().parents[1] / "experiments" / "gear_sizing_ss5.toml"


def _closed_form(args):
    import jax.numpy as jnp

    import landing_jax as lj

    from . import Problem, design_space, linear_drop_optimum
    from ._constraints import ConstraintSpec
    from ._evaluate import _drop_factors
    from ._objective import ObjectiveSpec

    w, v, s = 10_000.0, args.sink, args.stroke
    z = linear_drop_optimum()["damping_ratio"]
    m = w / lj.GRAVITY_FT_S2
    g, h = _drop_factors(z)
    k = m * (v * g / s) ** 2
    c = 2 * z * math.sqrt(k * m)
    ac = lj.single_gear(w, 3e5, 3000.0)
    start = {"gear": {"stiffness_lb_ft": args.start * k, "damping_lb_s_ft": args.start * c}}
    problem = Problem(
        ac,
        design_space(ac, start=start),
        lj.CaseBatch.stack([(lj.Touchdown(v), lj.Deck.still())]),
        reference_lb=jnp.asarray([w]),
        stroke_ft=jnp.asarray([s]),
        sink_ref_ft_s=jnp.asarray(v),
        settings=lj.SolverSettings(duration_s=args.duration),
        objective=ObjectiveSpec(),
        constraints=ConstraintSpec(),
    )
    truth = dict(zeta=z, force=m * v * v * g * h / s, m=m)
    return problem, truth


def _ss5(args):
    from .cli import build_problem

    raw = tomllib.loads(CONFIG.read_text())
    raw["cases"]["count"] = raw["cases"]["chunk_size"] = 16
    o = raw["optimize"]
    o.update(heldout_count=16, eval_samples=201)
    for key in ("stroke_margin", "outer"):  # the inner loop alone, as docs/sizing.md measured it
        o.pop(key, None)
    if args.optimizer == "lbfgs":
        for key in ("optimizer", "learning_rate", "schedule", "multiplier_every", "patience"):
            o.pop(key, None)
        o.pop("penalty_growth", None)
    else:
        o["optimizer"] = args.optimizer
        o.pop("patience", None)
    problem, loop, _ = build_problem(raw, str(CONFIG))
    return problem, loop


def main(argv=None) -> int:
    import dataclasses

    import jax

    jax.config.update("jax_enable_x64", True)
    from landing_jax.io.cache import enable_compilation_cache

    from . import LoopSpec, run

    enable_compilation_cache()
    p = argparse.ArgumentParser(prog="python -m optimize.measure", description=__doc__)
    p.add_argument("problem", choices=("closed_form", "ss5"))
    p.add_argument("--optimizer", default="lbfgs")
    p.add_argument("--start", type=float, default=10.0, help="closed_form: k, c x this")
    p.add_argument("--sink", type=float, default=10.0, help="closed_form: ft/s")
    p.add_argument("--stroke", type=float, default=0.25, help="closed_form: ft")
    p.add_argument("--duration", type=float, default=0.3, help="closed_form: s")
    p.add_argument("--max-iter", type=int, default=200)
    p.add_argument("--max-step", type=float, default=None, help="L-BFGS: max_step (default its)")
    args = p.parse_args(argv)
    if args.problem == "closed_form":
        problem, truth = _closed_form(args)
        loop = LoopSpec(optimizer=args.optimizer)
    else:
        (problem, loop), truth = _ss5(args), None
    loop = dataclasses.replace(loop, max_iter=args.max_iter, checkpoint_every=0)
    if args.max_step is not None:
        loop = dataclasses.replace(loop, max_step=args.max_step)
    t0 = time.perf_counter()
    res = run(problem, loop, progress=False)
    wall = time.perf_counter() - t0
    row = res.history[res.best_step]
    out = dict(
        problem=args.problem,
        optimizer=loop.optimizer,
        steps=res.n_steps,
        evaluations=res.history[-1]["evaluations"],
        stop=res.stop_reason,
        wall_s=round(wall, 1),
        selected_step=res.best_step,
        worst_peak_force_lb=max(row["worst_peak_force_lb"]),
        worst_violation=max(v for k, v in row.items() if k.startswith("violation_")),
        kkt_residual=row["kkt_residual"],
    )
    if truth is not None:
        vals = problem.space.group_values(res.design)
        k, c = float(vals["stiffness_lb_ft"][0]), float(vals["damping_lb_s_ft"][0])
        out["start"] = args.start
        out["peak_vs_optimum"] = row["worst_peak_force_lb"][0] / truth["force"] - 1
        out["zeta_vs_optimum"] = c / (2 * math.sqrt(k * truth["m"])) / truth["zeta"] - 1
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
