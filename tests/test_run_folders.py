"""Output folders are never destroyed: a command writes only into a folder it claimed with its
marker, `--force` removes only what a run wrote, an unusable `--out` fails before any solve, an
interrupted or failed run is recognisable and refused as incomplete, Ctrl-C exits 130 with a
message, run names are folder-safe, solver failures name the config key. Almost nothing here
solves: the solves are replaced by stand-ins that must not be reached or that raise."""

import importlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import jax
import pytest
import test_config_cli
import test_optimize_loop
import test_sweep_cli
from helpers import SMOOTH

import landing_jax as lj
from landing_jax.experiments.runner import plan, run_experiment
from landing_jax.io import files as _io
from landing_jax.io import runs as _runs
from landing_jax.io.cli import main

ROOT = Path(__file__).resolve().parents[1]
SIMULATE = 'kind = "simulate"\nname = "tiny_simulate"\n' + test_config_cli.BASE


def _write(tmp_path, text, name):
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return p


def _marker(folder):
    return json.loads((folder / _runs.MARKER).read_text())


@pytest.fixture
def no_solve(monkeypatch):
    """Every solve entry point the commands reach raises: a command that gets there failed."""
    import optimize.cli

    def solved(*args, **kwargs):
        raise AssertionError("a solve started")

    from landing_jax.io import saved_programs

    for module, name in (
        ("landing_jax._simulate", "simulate"),
        ("landing_jax", "simulate"),
        (saved_programs.__name__, "landing_saved"),  # `simulate`'s and the runner's solve
        ("landing_jax._batch", "batch_loads"),
        ("landing_jax._sensitivity", "batch_sensitivities"),
    ):
        monkeypatch.setattr(importlib.import_module(module), name, solved)
    monkeypatch.setattr(optimize.cli, "run_optimize", solved)


def test_force_removes_only_the_files_the_run_wrote(tmp_path):
    out = tmp_path / "run"
    with _runs.run_folder(out, "test"):
        _io.write_json(out / "metrics.json", {"x": 1})
        _io.write_csv(out / "tables" / "cases.csv", {"a": [1.0]})
    assert _marker(out)["status"] == "finished"
    assert _marker(out)["files"] == ["metrics.json", "tables/cases.csv"]
    (out / "notes.txt").write_text("mine")  # a user's files inside the run folder
    (out / "data").mkdir()
    (out / "data" / "raw.bin").write_bytes(b"\x00")
    (out / ".metrics.json.abc.tmp").write_text("half a file of a killed write")
    with pytest.raises(FileExistsError, match="already holds a run; use --force"):
        _runs.claim(out, "test")
    with _runs.run_folder(out, "test", force=True):
        assert sorted(p.name for p in out.iterdir()) == [_runs.MARKER, "data", "notes.txt"]
    assert (out / "notes.txt").read_text() == "mine" and (out / "data" / "raw.bin").exists()
    assert _marker(out)["files"] == []
    # a forced run that fails before writing still leaves a run folder (a later --force works)
    with pytest.raises(RuntimeError), _runs.run_folder(out, "test", force=True):
        raise RuntimeError("solver gave up")
    assert _marker(out)["status"] == "failed" and "solver gave up" in _marker(out)["error"]
    _runs.claim(out, "test", force=True).close()
    # into an empty or missing folder, a run that fails before writing leaves nothing behind
    fresh = tmp_path / "fresh" / "run"
    with pytest.raises(RuntimeError), _runs.run_folder(fresh, "test"):
        raise RuntimeError("bad config")
    assert not (tmp_path / "fresh").exists()


def test_a_folder_without_marker_is_never_written(tmp_path, no_solve, capsys):
    cfg = _write(tmp_path, test_config_cli.BASE, "sim")
    foreign = tmp_path / "thesis"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("...")
    for force in ([], ["--force"]):
        assert main(["simulate", str(cfg), "--out", str(foreign), *force]) == 3
        assert "not a run folder" in capsys.readouterr().err
    assert [p.name for p in foreign.iterdir()] == ["thesis.tex"]
    # another command's finished run: refused too, not overwritten
    other = tmp_path / "other"
    with _runs.run_folder(other, "run"):
        _io.write_json(other / "metrics.json", {"x": 1})
    assert main(["simulate", str(cfg), "--out", str(other)]) == 3
    assert "already holds a run; use --force" in capsys.readouterr().err
    assert json.loads((other / "metrics.json").read_text()) == {"x": 1}


def _unwritable(tmp_path):
    if os.geteuid() != 0:
        d = tmp_path / "read_only"
        d.mkdir(mode=0o555)
        return d / "out"
    if Path("/sys").is_dir():  # root writes anywhere but here
        return Path("/sys/landing_jax_out")
    pytest.skip("no unwritable folder for root")


COMMANDS = {
    "simulate": test_config_cli.BASE,
    "sweep": test_sweep_cli.CONFIG,
    "sensitivity": test_sweep_cli.CONFIG,
    "optimize": test_optimize_loop.CONFIG,
    "run": SIMULATE,
}


@pytest.mark.parametrize("where", ["file", "under_file", "unwritable"])
@pytest.mark.parametrize("command", list(COMMANDS))
def test_unusable_out_fails_before_any_solve(tmp_path, command, where, no_solve, capsys):
    cfg = _write(tmp_path, COMMANDS[command], command)
    (tmp_path / "a_file").write_text("x")
    out = {
        "file": tmp_path / "a_file",
        "under_file": tmp_path / "a_file" / "out",
        "unwritable": None,
    }[where] or _unwritable(tmp_path)
    assert main([command, str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    words = {
        "file": "--out is a file",
        "under_file": "a_file, a file",
        "unwritable": "not writable|cannot write there",
    }[where]
    assert str(out) in err and re.search(words, err), err
    assert (tmp_path / "a_file").read_text() == "x"


def test_interrupted_run_is_refused_as_incomplete(tmp_path, monkeypatch, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    from landing_jax.io import saved_programs  # the CLI's and the runner's solve

    monkeypatch.setattr(saved_programs, "landing_saved", interrupted)
    cfg = _write(tmp_path, SIMULATE, "tiny_simulate")
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run_experiment(cfg, out=out, progress=False)
    env = json.loads((out / "env.json").read_text())
    assert env["status"] == "interrupted" and env["finished"] is None
    assert _marker(out)["status"] == "interrupted"
    assert "interrupted" in (out / "log.txt").read_text()
    with pytest.raises(FileExistsError, match=r"incomplete run \(interrupted\); use --force"):
        run_experiment(cfg, out=out, progress=False)
    # a killed run (never ended) of a resumable kind: --resume is offered
    (out / _runs.MARKER).write_text(json.dumps(dict(_marker(out), status="running")))
    never = r"incomplete run \(started .* never finished: killed.*\); use --resume .* or --force"
    with pytest.raises(FileExistsError, match=never):
        _runs.claim(out, "optimize", resumable=True)


def test_sigint_exits_130_with_a_message(tmp_path):
    """Ctrl-C while the main thread is busy in code that swallows KeyboardInterrupt (as XLA
    compilation and host callbacks can; a stand-in for the solve): the process ends at once,
    exit code 130, one line saying so, the run folder marked interrupted."""
    cfg = _write(tmp_path, SIMULATE, "tiny_simulate")
    out = tmp_path / "run"
    code = """if True:
        import sys, time
        import landing_jax.io.saved_programs as s
        def busy(*args, **kwargs):
            print("solving", flush=True)
            end = time.monotonic() + 120
            while time.monotonic() < end:
                try:
                    time.sleep(1)
                except KeyboardInterrupt:
                    pass
        s.landing_saved = busy  # `simulate`'s and the runner's solve
        from landing_jax.io.cli import main
        sys.exit(main(sys.argv[1:]))
    """
    path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    env = dict(os.environ, PYTHONPATH=path)
    proc = subprocess.Popen(
        [sys.executable, "-c", code, "run", str(cfg), "--out", str(out)],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    log = out / "log.txt"
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        if log.exists() and "solving" in log.read_text():
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    err = err.decode()
    assert proc.returncode == 130, err
    assert "landing-jax: interrupted" in err and "Traceback" not in err
    assert json.loads((out / "env.json").read_text())["status"] == "interrupted"
    assert _marker(out)["status"] == "interrupted"


@pytest.mark.parametrize("name", ["a\\u0000b", "x" * 300, "../up", ".hidden", "a b", "", "-rf"])
def test_unsafe_run_names_are_config_errors(tmp_path, name):
    cfg = _write(tmp_path, SIMULATE.replace('"tiny_simulate"', f'"{name}"'), "named")
    with pytest.raises(lj.ConfigError, match=r"named.toml: name = .*expected a folder-safe string"):
        plan(cfg)


def test_solver_failure_names_the_key_and_marks_the_run_failed(
    tmp_path, monkeypatch, capsys, kolar
):
    """The real failure of `[solver] max_steps = 16` (the shape test_vmap_and_errors compiles),
    raised where the solve is: one line naming the key, exit code 1, the folder marked failed."""

    def out_of_steps(*args, **kwargs):
        settings = SMOOTH.replace(max_steps=16)
        return jax.block_until_ready(lj.landing_loads(kolar, lj.Touchdown(24.6), None, settings))

    from landing_jax.io import saved_programs  # the CLI's and the runner's solve

    monkeypatch.setattr(saved_programs, "landing_saved", out_of_steps)
    cfg = _write(tmp_path, SIMULATE, "tiny_simulate")
    out = tmp_path / "run"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "tiny_simulate.toml" in err
    assert "raise [solver] max_steps" in err
    env = json.loads((out / "env.json").read_text())
    assert env["status"] == "failed" and "[solver] max_steps" in env["error"]
    assert main(["run", str(cfg), "--out", str(out)]) == 3
    err = capsys.readouterr().err
    assert re.search(r"incomplete run \(failed: .*max_steps.*\); use --force", err), err
    # simulate writes nothing before the solve: a failed solve leaves no folder behind
    sim = _write(tmp_path, test_config_cli.BASE, "sim")
    assert main(["simulate", str(sim), "--out", str(tmp_path / "sim_out")]) == 1
    assert "max_steps" in capsys.readouterr().err and not (tmp_path / "sim_out").exists()
