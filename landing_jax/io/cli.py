"""`landing-jax`: the command line.

    landing-jax simulate CONFIG.toml --out DIR [--force] [--quiet]
        one landing: metrics.json, history.csv, landing.png, resolved.json
    landing-jax --version

Every command that writes an `--out` folder owns it through `runs` (a marker file; `--force`
replaces only what a run wrote). Exit codes: 0 done, 1 the solver failed at run time (the
message names the config key to change), 2 bad config or unusable `--out`, 3 the folder holds
something else, 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _configure_jax():
    """One CPU device per core (see `devices`; before any JAX operation), float64
    everywhere, and the persistent compilation cache (see `cache`)."""
    import jax

    from .cache import enable_compilation_cache
    from .devices import configure_cpu_devices

    configure_cpu_devices()
    jax.config.update("jax_enable_x64", True)
    enable_compilation_cache()


def _cmd_simulate(args) -> int:
    from . import files as _io
    from .config import read_config, simulation_from_config
    from .console import Stages, landing_table
    from .outputs import write_landing
    from .runs import run_folder
    from .saved_programs import landing_saved

    stage = Stages("simulate", progress=not args.quiet)
    raw = read_config(args.config)
    sim = simulation_from_config(raw, source=str(args.config))
    out = Path(args.out)
    with run_folder(out, "simulate", force=args.force):
        stage("solving the landing (the first run compiles)")
        landed = landing_saved(sim.aircraft, sim.touchdown, sim.deck, sim.settings)
        _io.write_json(out / "resolved.json", sim.resolved)
        stage("writing metrics.json, history.csv and landing.png")
        metrics = write_landing(
            out,
            landed.trajectory,
            sim.settings,
            title=Path(args.config).stem,
            stroke_ft=sim.stroke_ft,
            two_mass=sim.aircraft.gear.two_mass,
            sim=sim,
            landed=landed,
        )
    print(landing_table(metrics))
    print(f"wrote {out}/metrics.json, history.csv, landing.png")
    return 0


SIMULATE_EPILOG = """\
writes into DIR:
  metrics.json   per gear: peak force (lbf), max stroke (ft), first contact and time of peak
                 force (s), smooth peak, bottomed, energy absorbed (ft lbf) and strut
                 efficiency; peak load factor n_z; contact changes with the state at each;
                 solver settings; a `units` block naming each field's unit
  history.csv    one row per output time: time_s, CG state (z_ft down, theta_rad nose-up,
                 phi_rad right-wing-down, and their rates), per gear stroke_ft (compression
                 positive), stroke_rate_ft_s, force_lb, deck_displacement_ft (down +); n_z
  landing.png    the landing's figure
  resolved.json  the config with every default filled in
  .landing_jax_run  the marker that makes DIR a run folder (--force replaces its files only)

example:
  landing-jax simulate experiments/simulate_kolar2003.toml --out out/simulate
"""

MAIN_EPILOG = """\
commands write into --out DIR (or, for `run`, runs/NAME-HASH); `landing-jax COMMAND --help`
lists each one's outputs. Exit status: 0 done, 1 solver failure, 2 bad config or --out,
3 --out holds something else, 130 interrupted.

example:
  landing-jax run experiments/simulate_kolar2003.toml
"""


def _version() -> str:
    import platform

    import jax

    from .. import __version__

    return f"landing-jax {__version__} (jax {jax.__version__}, python {platform.python_version()})"


def build_parser(full: bool = True) -> argparse.ArgumentParser:
    """The `landing-jax` parser; `full=False` registers `simulate` only (the other commands'
    modules are not imported: `optimize`'s alone take ~0.2 s), for an argument list that names
    `simulate` or `--version` first (`main` decides), whose parse it does not change."""
    from .console import add_quiet, help_texts

    p = argparse.ArgumentParser(
        prog="landing-jax",
        **help_texts(
            "Aircraft landing-gear dynamics on ships (JAX).",
            MAIN_EPILOG,
        ),
    )
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    s = sub.add_parser(
        "simulate",
        help="simulate one landing from a config",
        **help_texts(
            "Simulate one landing from a config ([aircraft], [gear.*], [touchdown], "
            "[deck], [solver]) and write its metrics, history and figure.",
            SIMULATE_EPILOG,
        ),
    )
    s.add_argument("config", type=Path)
    s.add_argument("--out", type=Path, required=True, help="output folder")
    s.add_argument(
        "--force",
        action="store_true",
        help="replace an earlier run in --out (only the files it wrote)",
    )
    add_quiet(s)
    s.set_defaults(func=_cmd_simulate)
    for register in _command_registrars() if full else ():
        register(sub)
    return p


LIGHT_FIRST_ARGS = ("simulate", "--version")
"""A first argument that `build_parser(full=False)` parses as the full parser does."""


def _command_registrars():
    """The `register(subparsers)` of each module that adds commands (each parser sets `func`):
    sweep and sensitivity, optimize, run."""
    from optimize import cli as optimize_cli

    from ..experiments import cli as experiments_cli
    from . import cli_batch

    return (cli_batch.register, optimize_cli.register, experiments_cli.register)


def main(argv=None) -> int:
    """Run the command line on `argv` (default `sys.argv[1:]`); return its exit code."""
    from . import runs as _runs

    with _runs.exit_on_interrupt():
        return _main(sys.argv[1:] if argv is None else list(argv))


def _use_agg() -> None:
    """Matplotlib's Agg backend (the command line draws into files only), without importing
    matplotlib when it is not yet imported (0.2 s; `simulate` draws in its figure process,
    `figure_process`, and never imports it): `MPLBACKEND` is what it reads."""
    import os

    if "matplotlib" in sys.modules:
        sys.modules["matplotlib"].use("Agg")
    else:
        os.environ["MPLBACKEND"] = "Agg"


def _main(argv: list[str]) -> int:
    from .._status import FailedCasesError
    from .runs import INTERRUPTED_EXIT, OutPathError, describe_error, solver_failure
    from .schema import ConfigError

    args = build_parser(full=not argv or argv[0] not in LIGHT_FIRST_ARGS).parse_args(argv)
    _use_agg()
    try:
        _configure_jax()
    except ValueError as e:  # LANDING_JAX_CPU_DEVICES is not a count (io/devices.py)
        print(f"landing-jax: {e}", file=sys.stderr)
        return 2
    try:
        return args.func(args)
    except ConfigError as e:
        print(f"landing-jax: config error: {e}", file=sys.stderr)
        return 2
    except OutPathError as e:
        print(f"landing-jax: {e}", file=sys.stderr)
        return 2
    except FileExistsError as e:
        print(f"landing-jax {args.command}: {e}", file=sys.stderr)
        return 3
    except FailedCasesError as e:  # optimize and deck_motion need every case to solve
        print(f"landing-jax: {args.config}: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # outside exit_on_interrupt (not the main thread)
        print("landing-jax: interrupted", file=sys.stderr)
        return INTERRUPTED_EXIT
    except Exception as e:
        if not solver_failure(e):
            raise
        print(f"landing-jax: {args.config}: {describe_error(e)}", file=sys.stderr)
        return 1


def entry() -> None:
    """The `landing-jax` executable and `python -m landing_jax`: `main()`, then the process
    ends without tearing the interpreter down (`exit_now`)."""
    if sys.argv[1:2] == ["simulate"]:
        from . import figure_process

        figure_process.start()  # its landing.png, drawn beside the solve; before JAX starts
    try:
        code = main()
    except SystemExit as e:  # argparse: --help, --version, a usage error
        if e.code is not None and not isinstance(e.code, int):
            raise
        code = e.code or 0
    exit_now(code)


def exit_now(code: int) -> None:
    """End the process with `code` once its output is out: flush stdout and stderr, run the
    `atexit` handlers (logging, JAX's backend clean-up), then `os._exit`. What it skips is
    only the interpreter's teardown: freeing every module and object one by one, ~0.6 s after
    a `simulate` (the JAX programs, traces and caches it holds), with nothing left to write:
    every file is written, closed and renamed before `main` returns. Where that cannot be
    known (a flush fails, e.g. a closed pipe; a non-daemon thread still runs) it exits as
    usual (`sys.exit`)."""
    import atexit
    import os
    import threading

    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        sys.exit(code)
    main_thread = threading.main_thread()
    if any(t is not main_thread and not t.daemon for t in threading.enumerate()):
        sys.exit(code)
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    os._exit(code)


if __name__ == "__main__":
    entry()
