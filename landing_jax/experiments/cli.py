"""`landing-jax run CONFIG.toml [--out DIR] [--force | --resume] [--check] [--quiet]`: see
`landing_jax.experiments.runner`."""

from __future__ import annotations

import sys
from pathlib import Path

KIND_HELP = {
    "simulate": "one landing, as `landing-jax simulate`",
    "sweep": "a [cases] batch, as `landing-jax sweep` ([cases], [sweep])",
    "sensitivity": "batch Jacobians, as `landing-jax sensitivity` ([cases], [sensitivity])",
    "optimize": "robust gear sizing, as `landing-jax optimize` ([cases], [design], [optimize])",
    "reproduce_paper": "Kolar (2003) phase by phase against the modal solution ([reproduce])",
    "deck_motion": "still vs sinusoidal vs sea-state decks ([deck_motion])",
    "drop_test": "one oleo gear dropped on a platform, FAR 25.723 ([drop_test])",
    "benchmark": "landing_jax against SciPy / NumPy, timings ([benchmark])",
}
"""What each experiment `kind` runs (`run --help` lists them; a test checks they are KINDS)."""


def _run_epilog() -> str:
    width = max(map(len, KIND_HELP))
    kinds = "\n".join(f"  {k:<{width}}  {v}" for k, v in KIND_HELP.items())
    return (
        "kinds (the config's top-level `kind`):\n"
        f"{kinds}\n\n"
        "writes into the run folder: config.toml, resolved.json, env.json, log.txt, the marker\n"
        ".landing_jax_run, and the kind's metrics.json, CSVs and figures (`landing-jax KIND\n"
        "--help` lists them for simulate, sweep, sensitivity and optimize; docs/experiments.md\n"
        "for the others)\n\n"
        "examples:\n"
        "  landing-jax run experiments/sweep_ss5.toml\n"
        "  landing-jax run experiments/gear_sizing_ss5.toml --out runs/sizing --resume\n"
        "  landing-jax run experiments/kolar2003_reproduction.toml --check\n"
    )


def register(subparsers) -> None:

    from landing_jax.io.console import add_quiet, help_texts

    p = subparsers.add_parser(
        "run",
        help="run an experiment config into a reproducible run folder (any kind)",
        **help_texts(
            "Run an experiment config (any kind) into a reproducible run folder.",
            _run_epilog(),
        ),
    )
    p.add_argument("config", type=Path)
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="run folder (default runs/NAME-HASH, HASH from the resolved config)",
    )
    p.add_argument(
        "--runs-dir",
        type=Path,
        default=Path("runs"),
        help="parent of the default run folder (default ./runs)",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument("--force", action="store_true", help="replace an existing run folder")
    g.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted optimize run from its checkpoint",
    )
    add_quiet(p)
    p.add_argument(
        "--check",
        action="store_true",
        help="validate the config and print the run folder; run nothing",
    )
    p.set_defaults(func=_cmd_run)


def _cmd_run(args) -> int:
    from .runner import plan, run_experiment

    if args.check:
        pl = plan(args.config, args.out, args.runs_dir)
        print(f"{args.config}: valid {pl.kind} experiment; would run into {pl.out_dir}")
        return 0
    try:
        out, _ = run_experiment(
            args.config,
            args.out,
            force=args.force,
            resume=args.resume,
            progress=not args.quiet,
            runs_dir=args.runs_dir,
        )
    except FileExistsError as e:
        print(f"landing-jax run: {e}", file=sys.stderr)
        return 3
    print(f"wrote {out}")
    return 0
