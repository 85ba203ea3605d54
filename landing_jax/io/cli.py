"""`landing-jax`: the command line.

    landing-jax simulate CONFIG.toml --out DIR [--force]
        one landing: metrics.json, history.csv, landing.png, resolved.json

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
    """float64 everywhere, and the persistent compilation cache (see `cache`)."""
    import jax

    from .cache import enable_compilation_cache

    jax.config.update("jax_enable_x64", True)
    enable_compilation_cache()


def _cmd_simulate(args) -> int:
    from .._simulate import simulate
    from . import files as _io
    from .config import read_config, simulation_from_config
    from .outputs import write_landing
    from .runs import run_folder

    raw = read_config(args.config)
    sim = simulation_from_config(raw, source=str(args.config))
    out = Path(args.out)
    with run_folder(out, "simulate", force=args.force):
        traj = simulate(sim.aircraft, sim.touchdown, sim.deck, sim.settings)
        _io.write_json(out / "resolved.json", sim.resolved)
        metrics = write_landing(
            out,
            traj,
            sim.settings,
            title=Path(args.config).stem,
            stroke_ft=sim.stroke_ft,
            two_mass=sim.aircraft.gear.two_mass,
            sim=sim,
        )
    _print_summary(metrics)
    print(f"wrote {out}/metrics.json, history.csv, landing.png")
    return 0


def _print_summary(metrics):
    print(f"contact: {metrics['contact']}   peak load factor: {metrics['peak_load_factor']:.3f}")
    print(f"{'gear':<12}{'peak force (lbf)':>18}{'max stroke (in)':>17}{'first contact (s)':>19}")
    for g, f in metrics["peak_force_lb"].items():
        s, t = metrics["max_stroke_ft"][g], metrics["first_contact_s"][g]
        fmt = lambda v, spec: "never" if v is None else format(v, spec)
        print(
            f"{g:<12}{fmt(f, '18.1f')}{fmt(None if s is None else 12 * s, '17.3f')}"
            f"{fmt(t, '19.5f')}"
        )


COMMANDS = {"simulate": (_cmd_simulate, "simulate one landing from a config")}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="landing-jax", description="Aircraft landing-gear dynamics on ships (JAX)."
    )
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help=COMMANDS["simulate"][1])
    s.add_argument("config", type=Path)
    s.add_argument("--out", type=Path, required=True, help="output folder")
    s.add_argument(
        "--force",
        action="store_true",
        help="replace an earlier run in --out (only the files it wrote)",
    )
    for register in _command_registrars():
        register(sub)
    return p


def _command_registrars():
    """The `register(subparsers)` of each module that adds commands (each parser sets `func`):
    sweep and sensitivity, optimize, run."""
    from optimize import cli as optimize_cli

    from ..experiments import cli as experiments_cli
    from . import cli_batch

    return (cli_batch.register, optimize_cli.register, experiments_cli.register)


def main(argv=None) -> int:
    import matplotlib

    from . import runs as _runs

    matplotlib.use("Agg")  # the command line draws into files only
    with _runs.exit_on_interrupt():
        return _main(argv)


def _main(argv) -> int:
    from .._status import FailedCasesError
    from .runs import INTERRUPTED_EXIT, OutPathError, describe_error, solver_failure
    from .schema import ConfigError

    args = build_parser().parse_args(argv)
    _configure_jax()
    try:
        return args.func(args) if hasattr(args, "func") else COMMANDS[args.command][0](args)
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


if __name__ == "__main__":
    sys.exit(main())
