"""`landing-jax run CONFIG.toml [--out DIR] [--force | --resume]`: see
`landing_jax.experiments.runner`."""

from __future__ import annotations

import sys
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "run", help="run an experiment config into a reproducible run folder (any kind)"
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
    p.add_argument("--quiet", action="store_true", help="no progress bars")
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
