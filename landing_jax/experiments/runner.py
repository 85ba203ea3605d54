"""The experiment runner: `landing-jax run experiments/NAME.toml [--out DIR] [--force|--resume]`.

One config file is one experiment. Its `kind` picks what runs; the rest of the file has the
same sections as the command that kind wraps:

    kind              runs                                   sections besides the model's
    simulate          one landing (`landing-jax simulate`)   -
    sweep             a case batch (`landing-jax sweep`)     [cases] [sweep]
    sensitivity       batch Jacobians                        [cases] [sensitivity]
    optimize          robust gear sizing                     [cases] [design] [optimize]
    reproduce_paper   Kolar (2003) phase by phase            [reproduce]
    deck_motion       still vs sinusoidal vs sea states      [deck_motion]
    benchmark         landing_jax vs SciPy / NumPy           [benchmark]
    drop_test         one oleo gear dropped (FAR 25.723)     [drop_test]

The run folder (default `runs/NAME-HASH/`, HASH the first 10 hex digits of the SHA-256 of the
resolved config, so an edited config gets a new folder) holds

    config.toml      the file as given (byte for byte; its `extends` parents are in resolved.json)
    resolved.json    {"kind", "name", "config_hash", "source", "config": every default filled in}
    env.json         package versions, jax backend/devices/x64, platform, git commit and dirty
                     flag, start and end time, wall time, the command line, and `status`:
                     "running" until the run ends, then "finished" (with `finished`, the end
                     time), "interrupted" or "failed" (`finished` null, `error` says what)
    .landing_jax_run the marker that makes the folder a run folder: status and the list of every
                     file the run wrote (`landing_jax.io.runs`)
    metrics.json     the numbers (no timestamps, paths or timings: byte-identical on a re-run,
                     except `benchmark`, whose numbers are timings)
    *.csv, *.png     the kind's tables and figures
    log.txt          everything the run printed

Every file is written atomically (temp file + rename). The folder rules are those of every
command (`landing_jax.io.runs.claim`): a non-empty folder without the marker is never written to;
a run folder is refused unless `--force` (deletes the files the marker lists, nothing else: a
user's files in the folder survive) or, for `optimize`, `--resume` (continues from its
checkpoint.npz and gives the design the uninterrupted run gives); the refusal of an interrupted,
killed or failed run says it is incomplete. The run `name` must be folder-safe (`NAME_RULE`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import hashlib
import importlib
import io
import json
import os
import platform
import re
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

from landing_jax.io import files as _io
from landing_jax.io import runs as _runs
from landing_jax.io.schema import ConfigError

ROOT = Path(__file__).resolve().parents[2]
NAME_RULE = "letters, digits, '.', '_', '-', starting with a letter or digit, at most 100 of them"
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")
"""A run `name`: it becomes the folder runs/NAME-HASH on any file system."""


@dataclasses.dataclass(frozen=True)
class Kind:
    """An experiment kind: `check(raw, source) -> resolved dict` (validates; runs nothing) and
    `run(raw, source, out_dir, progress, resume) -> metrics dict` (writes the tables/figures)."""

    check: Callable[[dict, str], dict]
    run: Callable[..., dict]
    resumable: bool = False
    deterministic: bool = True


def _simulate_check(raw, source):
    from landing_jax.io.config import simulation_from_config

    return simulation_from_config(raw, source).resolved


def _simulate_run(raw, source, out_dir, progress=True, resume=False):
    from landing_jax.io.config import simulation_from_config
    from landing_jax.io.outputs import write_landing
    from landing_jax.io.saved_programs import landing_saved

    sim = simulation_from_config(raw, source)
    landed = landing_saved(sim.aircraft, sim.touchdown, sim.deck, sim.settings)
    metrics = write_landing(
        out_dir,
        landed.trajectory,
        sim.settings,
        title=raw.get("name", Path(source).stem),
        stroke_ft=sim.stroke_ft,
        two_mass=sim.aircraft.gear.two_mass,
        sim=sim,
        landed=landed,
    )
    from landing_jax.io.console import landing_table

    print(landing_table(metrics))
    return metrics


def _sweep_check(raw, source):
    from landing_jax.io.cli_batch import check_sweep_config

    study, sweep = check_sweep_config(raw, source)
    return dict(study.resolved, sweep=sweep)


def _sweep_run(raw, source, out_dir, progress=True, resume=False):
    from landing_jax.io.cli_batch import run_sweep

    return run_sweep(raw, source, out_dir, progress=progress)


def _sensitivity_check(raw, source):
    from landing_jax.io.cli_batch import check_sensitivity_config

    study, sens = check_sensitivity_config(raw, source)
    return dict(study.resolved, sensitivity=sens)


def _sensitivity_run(raw, source, out_dir, progress=True, resume=False):
    from landing_jax.io.cli_batch import run_sensitivity

    return run_sensitivity(raw, source, out_dir, progress=progress)


def _optimize_check(raw, source):
    from optimize.cli import build_problem

    return build_problem(raw, source)[2]["resolved"]


def _optimize_run(raw, source, out_dir, progress=True, resume=False):
    from optimize.cli import run_optimize

    return run_optimize(raw, source, out_dir, resume=resume, progress=progress)


def _module_kind(module: str, **kw) -> Kind:
    """A kind whose module (imported lazily) has `check(raw, source)` and `run(...)`."""

    def check(raw, source):
        return importlib.import_module(module).check(raw, source)

    def run(raw, source, out_dir, progress=True, resume=False):
        return importlib.import_module(module).run(raw, source, out_dir, progress=progress)

    return Kind(check, run, **kw)


def _benchmark_check(raw, source):
    from landing_jax.experiments import benchmark

    sim, bench = benchmark.resolve(raw, source)
    return dict(sim.resolved, benchmark=bench)


def _benchmark_run(raw, source, out_dir, progress=True, resume=False):
    from landing_jax.experiments import benchmark

    return benchmark.run_benchmark(raw, source, out_dir, progress=progress)


KINDS: dict[str, Kind] = {
    "simulate": Kind(_simulate_check, _simulate_run),
    "sweep": Kind(_sweep_check, _sweep_run),
    "sensitivity": Kind(_sensitivity_check, _sensitivity_run),
    "optimize": Kind(_optimize_check, _optimize_run, resumable=True),
    "reproduce_paper": _module_kind("landing_jax.experiments.reproduce"),
    "deck_motion": _module_kind("landing_jax.experiments.deck_motion"),
    "drop_test": _module_kind("landing_jax.experiments.drop_test"),
    "benchmark": Kind(_benchmark_check, _benchmark_run, deterministic=False),
}


def experiment_kind(raw: dict, source: str) -> str:
    kind = raw.get("kind")
    if kind is None:
        raise ConfigError(f"{source}: kind: missing; expected one of {', '.join(map(repr, KINDS))}")
    if not isinstance(kind, str) or kind not in KINDS:
        import difflib

        close = difflib.get_close_matches(str(kind), list(KINDS), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(
            f"{source}: kind = {kind!r}: expected one of {', '.join(map(repr, KINDS))}{hint}"
        )
    return kind


def config_hash(resolved: dict) -> str:
    """SHA-256 (hex) of the resolved config as canonical JSON (sorted keys, floats by repr)."""
    text = json.dumps(_io.jsonable(resolved), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


@dataclasses.dataclass(frozen=True)
class Plan:
    """A validated experiment: what would run and where."""

    source: Path
    raw: dict
    kind: str
    name: str
    resolved: dict
    config_hash: str
    out_dir: Path


def plan(config: str | Path, out: str | Path | None = None, runs_dir: str | Path = "runs") -> Plan:
    """Read and validate `config` (raises `ConfigError` naming the key; nothing runs)."""
    from landing_jax.io.config import read_config

    source = Path(config)
    raw = read_config(source)
    kind = experiment_kind(raw, str(source))
    name = raw.get("name", source.stem)
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        shown = repr(name)
        if len(shown) > 60:
            shown = f"{shown[:40]}... ({len(name)} characters)"
        origin = "" if "name" in raw else ' (from the file name; set name = "...")'
        raise ConfigError(
            f"{source}: name = {shown}{origin}: expected a folder-safe string: {NAME_RULE}"
        )
    resolved = KINDS[kind].check(raw, str(source))
    full = dict(resolved)
    full.setdefault("kind", kind)
    full.setdefault("name", name)
    h = config_hash(full)
    out_dir = Path(out) if out is not None else Path(runs_dir) / f"{name}-{h[:10]}"
    return Plan(source, raw, kind, name, full, h, out_dir)


def _git(*args) -> str | None:
    try:
        r = subprocess.run(
            ["git", "-C", str(ROOT), *args], capture_output=True, text=True, timeout=20
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() if r.returncode == 0 else None


def _version(dist: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def environment() -> dict:
    """What produced a run: versions, devices, precision, platform, git state."""
    import jax

    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no")
    dists = (
        "landing_jax",
        "jax",
        "jaxlib",
        "diffrax",
        "equinox",
        "optimistix",
        "lineax",
        "optax",
        "numpy",
        "scipy",
        "matplotlib",
        "tqdm",
    )
    return {
        "packages": {d: _version(d) for d in dists},
        "python": sys.version.split()[0],
        "jax": {
            "backend": jax.default_backend(),
            "devices": [str(d) for d in jax.devices()],
            "device_count": jax.device_count(),
            "process_count": jax.process_count(),
            "x64": bool(jax.config.jax_enable_x64),
        },
        "platform": {
            "system": platform.platform(),
            "machine": platform.machine(),
            "processor": platform.processor(),
            "cpu_count": os.cpu_count(),
        },
        "git": {"commit": commit, "dirty": None if status is None else bool(status)},
        "xla_flags": os.environ.get("XLA_FLAGS"),
        "cpu_devices_env": os.environ.get("LANDING_JAX_CPU_DEVICES"),  # io.devices
    }


class _Tee(io.TextIOBase):
    """Writes to the terminal as is, and to the log with progress-bar redraws (text after a
    carriage return, before the newline) collapsed to their last state."""

    def __init__(self, terminal, log):
        self.terminal, self.log, self._line = terminal, log, ""

    def write(self, s):
        self.terminal.write(s)
        *done, self._line = (self._line + s).split("\n")
        for line in done:
            self.log.write(line.rsplit("\r", 1)[-1] + "\n")
        self._line = self._line.rsplit("\r", 1)[-1]
        return len(s)

    def flush(self):
        self.terminal.flush()
        self.log.flush()

    def isatty(self):
        return False


@contextlib.contextmanager
def _logging_to(path: Path):
    with open(path, "a", buffering=1) as log:
        out, err = sys.stdout, sys.stderr
        tees = (_Tee(out, log), _Tee(err, log))
        sys.stdout, sys.stderr = tees
        try:
            yield
        finally:
            sys.stdout, sys.stderr = out, err
            for t in tees:
                if t._line.strip():
                    log.write(t._line + "\n")


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def run_experiment(
    config,
    out=None,
    force: bool = False,
    resume: bool = False,
    progress: bool = True,
    runs_dir="runs",
) -> tuple[Path, dict]:
    """Validate, then run the experiment `config` into its run folder; return (folder, metrics).

    Raises `ConfigError` (bad config; before anything runs or is written), `OutPathError`
    (the folder cannot be written; before anything runs) or `FileExistsError` (the folder holds
    a run and neither `force` nor `resume` was given, or holds files of no run). An exception
    of the run itself (Ctrl-C, a solver failure) is recorded in env.json and the folder's
    marker (`status`: interrupted or failed, `error`) and raised on.
    """
    p = plan(config, out, runs_dir)
    kind = KINDS[p.kind]
    out_dir = p.out_dir
    if resume and not kind.resumable:
        raise ConfigError(f"{p.source}: kind = {p.kind!r}: --resume is for optimize runs only")
    if resume and _runs.read_marker(out_dir) is not None:
        old = out_dir / "env.json"  # written before the run starts, with the hash
        if not old.exists() or json.loads(old.read_text()).get("config_hash") != p.config_hash:
            raise ConfigError(
                f"{out_dir}: holds a run of another config; --resume needs "
                "the same config (or drop --resume and use --force)"
            )
    with _runs.run_folder(
        out_dir, "run", force=force, resume=resume, resumable=kind.resumable
    ) as folder:
        _io.write_atomic(out_dir / "config.toml", p.source.read_bytes())
        resolved = {
            "kind": p.kind,
            "name": p.name,
            "config_hash": p.config_hash,
            "source": str(p.source),
            "config": p.resolved,
        }
        env = environment()
        env.update(
            command=sys.argv,
            started=_now(),
            finished=None,
            status="running",
            error=None,
            wall_s=None,
            resumed=resume,
            config_hash=p.config_hash,
        )
        _io.write_json(out_dir / "env.json", env)
        t0 = time.perf_counter()

        def on_end(status, error):  # env.json says how the run ended, also after Ctrl-C
            env.update(
                status=status,
                error=error,
                wall_s=time.perf_counter() - t0,
                finished=_now() if status == "finished" else None,
            )
            _io.write_json(out_dir / "env.json", env)

        folder.on_end = on_end
        folder.record(out_dir / "log.txt")
        with _logging_to(out_dir / "log.txt"):
            print(
                f"[{_now()}] landing-jax run {p.source} -> {out_dir} (kind {p.kind}, "
                f"config {p.config_hash[:10]}{', resumed' if resume else ''})"
            )
            try:
                metrics = kind.run(p.raw, str(p.source), out_dir, progress=progress, resume=resume)
            except KeyboardInterrupt:
                print(f"[{_now()}] interrupted")
                raise
            except Exception as e:
                print(f"[{_now()}] failed: {_runs.describe_error(e)}")
                raise
            print(f"[{_now()}] done in {time.perf_counter() - t0:.1f} s")
        # the kind's own resolved.json (if it wrote one) is replaced by the runner's canonical one
        _io.write_json(out_dir / "resolved.json", resolved)
        if not (out_dir / "metrics.json").exists():
            _io.write_json(out_dir / "metrics.json", metrics)
    return out_dir, metrics
