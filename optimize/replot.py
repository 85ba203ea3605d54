"""Draw an `optimize` run's convergence.png again from its folder, without running anything:
from history.csv, metrics.json (`optimization`; `outer`, each round's training cases) and
resolved.json (the loop's optimizer and `multiplier_every`, for a history.csv written before its
`multiplier_update` column).

    python -m optimize.replot DIR [DIR ...]

DIR is the `--out` folder of `landing-jax optimize` or a `landing-jax run` folder of kind
`optimize`. The other figures need each case's peak loads, which the folder does not keep:
`landing-jax run CONFIG --out DIR --resume` (or `optimize ... --resume`) redraws every figure,
evaluating the designs again but not repeating the loop's steps.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path


def history_rows(path) -> list[dict]:
    """history.csv's rows as dicts of floats (an empty cell, null, as NaN)."""
    with open(path, newline="") as f:
        return [
            {k: float(v) if v != "" else float("nan") for k, v in r.items()}
            for r in csv.DictReader(f)
        ]


def convergence_from_run(run_dir):
    """The convergence figure of the run in `run_dir` (a matplotlib Figure)."""
    from . import _plots
    from ._config import specs_from_options
    from ._history import multiplier_update_steps
    from .cli import convergence_title

    run_dir = Path(run_dir)
    history = history_rows(run_dir / "history.csv")
    metrics = json.loads((run_dir / "metrics.json").read_text())
    o = metrics["optimization"]
    resolved = json.loads((run_dir / "resolved.json").read_text())
    config = resolved.get("config", resolved)  # a `landing-jax run` folder nests it
    name = config.get("name") or run_dir.name
    loop = specs_from_options(config["optimize"], name)[2]
    return _plots.convergence_figure(
        history,
        o["constraint_tol"],
        o["selected_step"],
        o["kkt_tol"],
        multiplier_update_steps(history, loop),
        convergence_title(
            name,
            o["optimizer"],
            o["steps"],
            o["stop_reason"],
            o["selected_step"],
            o["feasible_on_train"],
        ),
        [r["training_cases"] for r in metrics.get("outer", {}).get("per_round", [])],
    )


def main(argv=None) -> int:
    from landing_jax.io import files as _io

    p = argparse.ArgumentParser(
        prog="python -m optimize.replot", description=__doc__.split("\n")[0]
    )
    p.add_argument("run_dir", nargs="+")
    args = p.parse_args(argv)
    for d in args.run_dir:
        path = _io.save_figure(convergence_from_run(d), Path(d) / "convergence.png")
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
