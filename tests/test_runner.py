"""`landing-jax run`: every experiment config validates, run folders hold what produced them,
re-runs are byte-identical, an existing folder is refused (tests/test_run_folders.py: what
--force removes, interrupts, unusable --out), a killed optimize run resumes to the
uninterrupted design. Tiny configs reuse the shapes of test_optimize_loop / test_sweep_cli so
that almost nothing compiles anew."""

import json
import os
import re
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import test_config_cli
import test_optimize_loop
import test_sweep_cli
from helpers import approx

import landing_jax as lj
from landing_jax.experiments.runner import KINDS, config_hash, plan, run_experiment
from landing_jax.io.cli import main
from landing_jax.io.config import read_config

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = sorted((ROOT / "experiments").glob("*.toml"))

SIMULATE = 'kind = "simulate"\nname = "tiny_simulate"\n' + test_config_cli.BASE


def _write(tmp_path, text, name):
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("path", EXPERIMENTS, ids=[p.stem for p in EXPERIMENTS])
def test_every_experiment_config_validates(path):
    """Loaded and fully validated (defaults filled), nothing run."""
    raw = read_config(path)
    p = plan(path, runs_dir="runs")
    assert p.kind == raw["kind"] and p.kind in KINDS
    assert p.out_dir == Path("runs") / f"{p.name}-{p.config_hash[:10]}"
    assert p.resolved["kind"] == p.kind
    assert len(json.dumps(p.resolved)) > 100  # the defaults are there, not just the file


def test_config_hash_is_of_the_resolved_config(tmp_path):
    base = plan(_write(tmp_path, SIMULATE, "a"))
    # writing a default out explicitly is the same experiment: same hash, same folder
    same = plan(_write(tmp_path, SIMULATE + "max_steps = 2048\n", "b"))
    assert same.config_hash == base.config_hash
    other = plan(_write(tmp_path, SIMULATE.replace("20.0", "21.0"), "c"))
    assert other.config_hash != base.config_hash
    assert config_hash({"x": 1.0}) == config_hash({"x": 1.0}) != config_hash({"x": 1.0 + 1e-15})


@pytest.mark.parametrize(
    "edit, words",
    [
        (
            ('kind = "simulate"', 'kind = "simulat"'),
            r"kind = 'simulat': expected one of .*did you mean 'simulate'",
        ),
        (('kind = "simulate"\n', ""), r"kind: missing"),
        (
            ("duration_s = 0.3", "duration = 0.3"),
            r"\[solver\]: unknown key 'duration' \(did you mean 'duration_s'\?\)",
        ),
        (
            ('name = "tiny_simulate"', 'name = "a b"'),
            r"name = 'a b': expected a folder-safe string",
        ),
    ],
)
def test_bad_experiment_configs_name_the_key(tmp_path, edit, words, capsys):
    path = _write(tmp_path, SIMULATE.replace(*edit), "bad")
    with pytest.raises(lj.ConfigError, match=words):
        plan(path)
    assert main(["run", str(path), "--out", str(tmp_path / "never")]) == 2
    assert not (tmp_path / "never").exists()  # nothing written before the config is valid
    assert "bad.toml" in capsys.readouterr().err


@pytest.fixture(scope="module")
def simulate_runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("runs")
    cfg = _write(d, SIMULATE, "tiny_simulate")
    a, metrics = run_experiment(cfg, runs_dir=d / "runs", progress=False)
    b, _ = run_experiment(cfg, out=d / "again", progress=False)
    return cfg, a, b, metrics


def test_run_folder_holds_what_produced_it(simulate_runs):
    cfg, a, _, metrics = simulate_runs
    assert a.parent.name == "runs" and a.name.startswith("tiny_simulate-")
    for f in (
        "config.toml",
        "resolved.json",
        "env.json",
        "metrics.json",
        "log.txt",
        "history.csv",
        "landing.png",
    ):
        assert (a / f).is_file(), f
    assert (a / "config.toml").read_bytes() == cfg.read_bytes()
    resolved = json.loads((a / "resolved.json").read_text())
    assert resolved["kind"] == "simulate" and a.name.endswith(resolved["config_hash"][:10])
    assert resolved["config"]["solver"]["max_steps"] == 2048  # a default, filled in
    assert resolved["config"]["gear"]["nose"]["stiffness_lb_ft"] == 300_000.0
    env = json.loads((a / "env.json").read_text())
    assert env["jax"]["x64"] is True and env["jax"]["backend"] == "cpu"
    assert env["packages"]["jax"] and env["packages"]["diffrax"]
    # in a git checkout (this one, when the suite runs from the repository) the commit is a
    # commit of it (HEAD's when the run started: not compared with HEAD now, which may move)
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True)
    if head.returncode == 0:
        commit = env["git"]["commit"]
        assert re.fullmatch(r"[0-9a-f]{40}", commit or ""), env["git"]
        kind = subprocess.run(
            ["git", "-C", str(ROOT), "cat-file", "-t", commit], capture_output=True
        )
        assert kind.stdout.decode().strip() == "commit", commit
        assert isinstance(env["git"]["dirty"], bool)
    else:
        assert env["git"] == {"commit": None, "dirty": None}
    assert env["started"] <= env["finished"] and env["wall_s"] > 0
    assert "landing-jax run" in (a / "log.txt").read_text()
    on_disk = json.loads((a / "metrics.json").read_text())
    assert on_disk["peak_force_lb"]["right_main"] == approx(metrics["peak_force_lb"]["right_main"])


def test_rerun_is_byte_identical(simulate_runs):
    _, a, b, _ = simulate_runs
    for f in ("metrics.json", "history.csv", "resolved.json"):
        assert (a / f).read_bytes() == (b / f).read_bytes(), f


def test_existing_run_folder_is_refused_unless_forced(simulate_runs, tmp_path, capsys):
    cfg, a, _, _ = simulate_runs
    before = (a / "metrics.json").read_bytes()
    with pytest.raises(FileExistsError, match="already holds a run; use --force"):
        run_experiment(cfg, out=a, progress=False)
    assert main(["run", str(cfg), "--out", str(a)]) == 3
    with pytest.raises(lj.ConfigError, match="--resume is for optimize runs only"):
        run_experiment(cfg, out=a, resume=True, progress=False)
    (a / "notes.txt").write_text("x\n")  # a user's file: --force replaces only the run's own
    run_experiment(cfg, out=a, force=True, progress=False)
    assert (a / "metrics.json").read_bytes() == before and (a / "notes.txt").read_text() == "x\n"
    # --force never clears a folder that is not a run folder
    other = tmp_path / "precious"
    other.mkdir()
    (other / "thesis.tex").write_text("...")
    with pytest.raises(FileExistsError, match="not a run folder"):
        run_experiment(cfg, out=other, force=True, progress=False)
    assert (other / "thesis.tex").exists()


# cases.csv's rows against lj.simulate of the same case alone (a single-case program, not the
# batch's: agreement to solver tolerance at the config's rtol 1e-10; measured 3.6e-9 in peak
# force and 4.1e-9 in peak stroke over cases 0, 1 and the worst, 2.4e-12 s in first contact)
ROW_RTOL = 4e-8
# jacobians.csv's force elasticities of cases 0, 1 and 2 (all it holds) against central
# differences of the same single-case solve (step FD_STEP of each parameter),
# |E_csv - E_FD| <= JAC_TOL[case] max(|E_FD|, 0.3): measured 1.9e-5, 6.1e-6 and 2.4e-6 (the
# worst: case 0's nose, 18,721 lbf, to the left main's stiffness), ~10x those. docs/accuracy.md,
# "Gradients". Case 0's error is the finite differences': its light, late nose peak jitters by
# up to 8e-9 relative as a parameter moves the step sequence (the other peaks: <= 3e-9), and
# it moves with the step control (2.5e-4 on e8ebcfd, 9.5e-5 on 58f4522, 1.9e-5 on 668ac24).
FD_STEP, JAC_TOL = 1e-3, {0: 2e-4, 1: 6e-5, 2: 3e-5}


def test_sweep_and_sensitivity_kinds(tmp_path):
    """The runner's sweep and sensitivity kinds on test_sweep_cli's config: 32 rows, and their
    values are the library's. Rows 0, 1 and the worst case of cases.csv equal lj.simulate of that
    case alone (the worst-case figure's compiled solve) in peak force, stroke and first contact;
    jacobians.csv's force elasticities of each of its 3 cases equal central finite differences
    of that case's single solve."""
    import csv

    from landing_jax._sensitivity import design_vector, parameter_names, with_design
    from landing_jax.io.cli_batch import check_sweep_config

    cfg = _write(tmp_path, test_sweep_cli.CONFIG, "tiny_sweep")
    out, m = run_experiment(cfg, out=tmp_path / "sweep", progress=False)
    rows = list(csv.DictReader((out / "cases.csv").open()))
    assert len(rows) == 32 and m["count"] == 32
    study, _ = check_sweep_config(read_config(cfg), str(cfg))
    sim, cases = study.simulation, study.cases
    alone = lambda aircraft, i: lj.simulate(aircraft, *cases.case(i), sim.settings).loads
    for i in sorted({0, 1, m["worst_case"]["case"]}):
        loads = alone(sim.aircraft, i)
        for f in ("peak_force_lb", "peak_stroke_ft", "first_contact_s"):
            got = [float(rows[i][f"{g}_{f}"]) for g in lj.TRICYCLE]
            np.testing.assert_allclose(got, getattr(loads, f), rtol=ROW_RTOL, atol=1e-11)
    sens = _write(
        tmp_path,
        test_sweep_cli.CONFIG.replace('kind = "sweep"', 'kind = "sensitivity"'),
        "tiny_sens",
    )
    out, m = run_experiment(sens, out=tmp_path / "sens", progress=False)
    assert (out / "metrics.json").is_file() and (out / "elasticity_heatmap.png").is_file()
    jacobians = list(csv.DictReader((out / "jacobians.csv").open()))
    assert sorted({int(r["case"]) for r in jacobians}) == sorted(JAC_TOL)
    p0 = design_vector(sim.aircraft)
    for case, tol in JAC_TOL.items():
        jac = [r for r in jacobians if r["case"] == str(case)]
        assert [r["gear"] for r in jac] == list(lj.TRICYCLE)
        force = np.array([float(r["peak_force_lb"]) for r in jac])
        np.testing.assert_allclose(force, alone(sim.aircraft, case).peak_force_lb, rtol=ROW_RTOL)
        for j, name in enumerate(parameter_names(sim.aircraft)):
            h = FD_STEP * float(p0[j])
            up, down = (
                np.asarray(
                    alone(with_design(sim.aircraft, p0.at[j].add(s * h)), case).peak_force_lb
                )
                for s in (1.0, -1.0)
            )
            e_fd = (up - down) / (2 * h) * float(p0[j]) / force
            e_csv = np.array([float(r[f"elasticity_force.{name}"]) for r in jac])
            err = np.abs(e_csv - e_fd) / np.maximum(np.abs(e_fd), 0.3)
            assert np.all(err <= tol), (case, name, err, e_csv, e_fd)


OPTIMIZE = test_optimize_loop.CONFIG.replace("max_iter = 6", "max_iter = 40").replace(
    'kind = "optimize"', 'kind = "optimize"\nname = "tiny_optimize"'
)


def test_killed_optimize_run_resumes_to_the_uninterrupted_design(tmp_path):
    """SIGKILL a `landing-jax run` of an optimize config mid-way, `--resume` it: design.json and
    metrics.json are byte-identical to those of a run that was never interrupted."""
    cfg = _write(tmp_path, OPTIMIZE, "tiny_optimize")
    killed = tmp_path / "killed"
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    )
    # one device, as the suite's own process has (the command line would take one per core:
    # resuming on another count agrees to the solver's tolerance, not bit for bit)
    env["LANDING_JAX_CPU_DEVICES"] = "1"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "landing_jax.io.cli",
            "run",
            str(cfg),
            "--out",
            str(killed),
            "--quiet",
        ],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    ckpt = killed / "checkpoint.npz"
    deadline = time.monotonic() + 240
    while not ckpt.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert ckpt.exists(), proc.stderr.read().decode()[-2000:]
    assert not (killed / "metrics.json").exists(), "the run finished before it could be killed"
    with np.load(ckpt) as z:
        steps_done = len(json.loads(str(z["meta"]))["history"])
    assert 0 < steps_done < 40  # killed mid-way
    with warnings.catch_warnings():
        warnings.filterwarnings("error", message=".*device")  # the same device count
        out, resumed = run_experiment(cfg, out=killed, resume=True, progress=False)
    ref, uninterrupted = run_experiment(cfg, out=tmp_path / "uninterrupted", progress=False)
    for f in ("design.json", "metrics.json", "history.csv"):
        assert (out / f).read_bytes() == (ref / f).read_bytes(), f
    assert json.loads((out / "env.json").read_text())["resumed"] is True
    assert resumed["optimized"]["heldout"]["worst_peak_force_lb_overall"] > 0
    # resuming a folder of another config is refused
    other = _write(tmp_path, OPTIMIZE.replace("max_linesearch = 3", "max_linesearch = 4"), "other")
    with pytest.raises(lj.ConfigError, match="another config"):
        run_experiment(other, out=killed, resume=True, progress=False)
