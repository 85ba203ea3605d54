"""Exact contact on random sea-state touchdowns: how many cases fail to solve (should be none).

    python -m landing_jax.experiments.exact_robustness [--n 1000] [--seed 0] [--duration 1.0]
                                           [--contact exact|smooth] [--finder library|optimistix]

Two case sets, `--n` cases each, every case solved on its own with `landing_loads` (so one
failure does not hide the others) under `SolverSettings(contact, duration_s)`'s defaults:

- `wide`: half on sea state 5, half on 6 (spectral decks, 64 components), sink 0.5-30 ft/s,
  pitch and roll -10..10 deg, pitch and roll rates -5..5 deg/s, touchdown 0-600 s into the
  ship's motion; the paper's aircraft with dampers 3,000 (mains) and 1,500 lb s/ft (nose).
- `sweep_ss5`: experiments/sweep_ss5.toml's aircraft, deck and case ranges (count and seed from
  `--n` and `--seed`).

`--finder optimistix` puts back the plain `optimistix.Bisection` event finder that exact mode
used before, to count the cases it failed (the margin's time-rounding stairs, see
`landing_jax._simulate._EventBisection`). Prints one line per failure and a summary; the exit
code is 1 if any case failed. One core: ~35 s to compile, then ~0.07 s per exact case of 1 s
(~110 s CPU for the two sets of 1,000).

Measured (seed 0, n 1000, 1 s): exact 0 + 0 failures; with `--finder optimistix` 65 (wide) +
31 (sweep_ss5), all "maximum number of steps was reached in the nonlinear solver", all at
touchdown times >= 261 s (ulp >= 5.7e-14 s); smooth 0 + 0 (at most 417 and 237 steps).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
WIDE_RANGES = dict(
    sink_rate_ft_s=(0.5, 30.0),
    pitch_deg=(-10.0, 10.0),
    roll_deg=(-10.0, 10.0),
    pitch_rate_deg_s=(-5.0, 5.0),
    roll_rate_deg_s=(-5.0, 5.0),
)


def case_sets(n: int, seed: int) -> dict:
    """{name: (aircraft, CaseBatch)} of the two sets, n cases each."""
    import jax
    import jax.numpy as jnp

    import landing_jax as lj
    from landing_jax import strong_floats
    from landing_jax.io.cases_config import case_study_from_config
    from landing_jax.io.config import read_config

    half = (n + 1) // 2
    ss5 = lj.sea_state_cases(half, seed=seed, sea_state=5, **WIDE_RANGES)
    ss6 = lj.sea_state_cases(n - half, seed=seed + 1, sea_state=6, **WIDE_RANGES)
    wide = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), ss5, ss6)
    damped = lj.kolar2003((3000.0, 3000.0, 1500.0))
    raw = read_config(ROOT / "experiments" / "sweep_ss5.toml")
    raw["cases"] = dict(raw["cases"], count=n, seed=seed)
    study = case_study_from_config(raw, "sweep_ss5.toml", sections=("sweep",))
    sets = {"wide": (damped, wide), "sweep_ss5": (study.simulation.aircraft, study.cases)}
    return {k: strong_floats(v) for k, v in sets.items()}  # one compiled solve for both


def _reason(error: Exception) -> str:
    """The first sentence of the line of an error's text that names the failure."""
    lines = str(error).splitlines() or [type(error).__name__]
    named = [ln.strip() for ln in lines if "maximum number" in ln or "exact contact" in ln]
    return (named or lines)[0].split(". ")[0]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="cases per set")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=1.0, help="simulated time (s)")
    ap.add_argument("--contact", choices=("exact", "smooth"), default="exact")
    ap.add_argument("--finder", choices=("library", "optimistix"), default="library")
    args = ap.parse_args(argv)

    import jax
    import numpy as np

    jax.config.update("jax_enable_x64", True)
    import landing_jax as lj
    from landing_jax import _simulate

    if args.finder == "optimistix":
        import optimistix as optx

        _simulate._EventBisection = optx.Bisection
    settings = lj.SolverSettings(contact=args.contact, duration_s=args.duration)
    sets = case_sets(args.n, args.seed)
    summary, total_failed = {}, 0
    for name, (aircraft, cases) in sets.items():
        reasons, steps = Counter(), []
        t0 = time.perf_counter()
        for i in range(cases.n_cases):
            try:
                loads = lj.landing_loads(aircraft, *cases.case(i), settings)
                steps.append(int(loads.n_steps))
            except Exception as e:  # every failure is counted, with its reason
                why = _reason(e)
                reasons[why] += 1
                p = {k: round(float(np.asarray(v)[i]), 6) for k, v in cases.parameters.items()}
                print(f"FAIL {name} case {i}: {why} {json.dumps(p)}", flush=True)
        wall = time.perf_counter() - t0
        failed = sum(reasons.values())
        total_failed += failed
        summary[name] = dict(
            cases=cases.n_cases,
            failed=failed,
            reasons=dict(reasons),
            wall_s=round(wall, 1),
            max_steps_used=max(steps, default=0),
        )
        print(
            f"{name}: {failed} of {cases.n_cases} failed ({args.contact}, finder {args.finder}), "
            f"{wall:.1f} s (with compile)",
            flush=True,
        )
    run = dict(contact=args.contact, duration_s=args.duration, finder=args.finder, seed=args.seed)
    print(json.dumps(dict(settings=run, sets=summary)))
    return 1 if total_failed else 0


if __name__ == "__main__":
    sys.exit(main())
