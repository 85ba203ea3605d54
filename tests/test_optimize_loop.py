"""The loop on the paper's aircraft: one compilation, bitwise resume, the command line.

A tiny problem (4 sinusoidal-deck cases, 0.3 s, 6 steps of the default L-BFGS) so that the
evaluation compiles once for the whole module: every run below reuses it, which the recompile
guard checks. `max_inner = 2` forces an outer multiplier update after every two inner steps,
so that the first steps take both branches of the loop: L-BFGS steps that fill the memory
(steps 1-2, the first after a trial that hits max_steps), the outer update (step 3), L-BFGS
steps again.
"""

import dataclasses
import json
import tomllib
import warnings

import equinox as eqx
import jax
import matplotlib
import numpy as np
import pytest
from helpers import approx

import optimize as opt
from landing_jax.io.schema import ConfigError
from landing_jax.io.units import missing_units
from optimize import _history, _loop
from optimize import cli as _cli

CONFIG = """
kind = "optimize"
seed = 7
[aircraft]
preset = "kolar2003"
[gear.left_main]
damping_lb_s_ft = 3000.0
stroke_ft = 0.45
[gear.right_main]
damping_lb_s_ft = 3000.0
stroke_ft = 0.45
[gear.nose]
damping_lb_s_ft = 1500.0
stroke_ft = 0.45
[deck]
model = "sinusoidal"
heave_amplitude_ft = 3.0
heave_period_s = 9.0
pitch_amplitude_deg = 1.0
pitch_period_s = 7.0
[cases]
count = 4
generator = "latin_hypercube"
[cases.ranges]
sink_rate_ft_s = [18.0, 24.6]
pitch_deg = [1.0, 5.0]
roll_deg = [-2.0, 2.0]
heave_phase_deg = [0.0, 360.0]
pitch_phase_deg = [0.0, 360.0]
[solver]
duration_s = 0.3
max_steps = 256
rtol = 1e-6
atol = 1e-8
[optimize]
max_iter = 6
checkpoint_every = 2
max_linesearch = 3
max_step = 0.5                # half the log range: the first trial hits max_steps
max_inner = 2                 # an outer update after every two inner steps
heldout_seed = 8
eval_samples = 101
reference = "allowable"
[optimize.allowable_lb]
left_main = 1.0e5
right_main = 1.0e5
nose = 1.0e5
"""


@pytest.fixture(scope="module")
def built():
    raw = tomllib.loads(CONFIG)
    problem, loop, extras = _cli.build_problem(raw, "tiny.toml")
    return raw, problem, loop


@pytest.fixture(scope="module")
def uninterrupted(built):
    _, problem, loop = built
    before = eqx.debug.get_num_traces(_loop.evaluate)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = opt.run(problem, loop, progress=False)
    res.caught = [str(w.message) for w in caught]  # for test_unsolved_trials_are_counted
    return res, eqx.debug.get_num_traces(_loop.evaluate) - before


def test_unsolved_trials_are_counted(uninterrupted):
    """max_step = 0.5 sends the first line searches to designs where cases hit max_steps
    (256): each such trial is rejected, counted in history's cumulative `unsolved_trials`, and
    the run warns once per increase, naming the failure."""
    res, _ = uninterrupted
    counts = [r["unsolved_trials"] for r in res.history]
    assert counts[0] == 0 and counts == sorted(counts) and counts[-1] > 0
    assert counts[-1] < res.history[-1]["evaluations"]
    increases = sum(b > a for a, b in zip(counts, counts[1:]))
    warned = [m for m in res.caught if "rejected because they did not solve" in m]
    assert len(warned) == increases and all("max_steps" in m for m in warned)


def test_step_compiles_once(uninterrupted):
    res, traces = uninterrupted
    assert res.n_steps == 6 and res.stop_reason == "max_iter" and not res.converged
    assert traces <= 1  # 1, or 0 if an earlier test in this process compiled the same function


def test_history_is_consistent(built, uninterrupted):
    _, problem, _ = built
    res, _ = uninterrupted
    ref = np.asarray(problem.reference_lb)
    s = np.asarray(problem.stroke_ft)
    for row in res.history:
        # exact objective = hard worst case of the normalised peaks
        assert row["exact_objective"] == approx(max(np.asarray(row["worst_peak_force_lb"]) / ref))
        assert row["violation_stroke"] == approx(max(np.asarray(row["max_stroke_ft"]) / s - 1))
        # smooth worst case bounds: max - T_p <= J <= max + T log(N G), T_p the relative
        # smooth_peak_temperature (1e-3): each smooth peak is within [-T_p/2, +O(T_p^2)] of its
        # peak at an interior maximum, and was measured at -0.98 T_p where the peak is on the
        # damper's force jump at touchdown (step 4 here: c v at first contact, ramped over the
        # contact width within ~5e-5 s)
        t = problem.objective.temperature
        lo = row["exact_objective"] * (1 - 1e-3) - 1e-3
        assert lo <= row["objective"] <= row["exact_objective"] + t * np.log(12) + 1e-3
    # the design moved, within its bounds, main pair tied
    k0, k5 = (
        np.asarray(res.history[0]["stiffness_lb_ft"]),
        np.asarray(res.history[-1]["stiffness_lb_ft"]),
    )
    assert not np.allclose(k0, k5)
    assert np.all(k5 >= 1e4) and np.all(k5 <= 1e7)
    assert problem.space.gear_group == (0, 0, 1)


def test_resume_reproduces_uninterrupted_run(built, tmp_path):
    _, problem, loop = built
    # two steps more than the config's: the checkpoint after step 5 holds the multipliers of
    # the outer update at step 3 and L-BFGS pairs (the loop is not an argument of `evaluate`:
    # the same compiled function)
    loop = dataclasses.replace(loop, max_iter=8)
    ref = opt.run(problem, loop, progress=False)
    ckpt = tmp_path / "ckpt.npz"
    before = eqx.debug.get_num_traces(_loop.evaluate)

    def interrupt(i, row):
        if i == 7:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        opt.run(
            problem, loop, checkpoint_path=ckpt, progress=False, callback=interrupt, fingerprint="a"
        )
    state2, hist2 = _loop.load_checkpoint(ckpt, _loop.init_state(problem, loop), "a")
    assert len(hist2) == 6 and int(state2.step) == 5  # the last checkpoint before the interrupt
    # the checkpoint carries what the next steps depend on: the multipliers of the outer update
    # at step 3 (forced by max_inner), the penalty, and the L-BFGS pairs (mu unchanged: the
    # memory kept across the update)
    assert [r["multiplier_update"] for r in hist2] == [0, 0, 0, 1, 0, 0]
    sizes = [r["step_size"] for r in hist2]
    assert sizes[0] == sizes[3] == 0.0 and all(sizes[i] > 0 for i in (1, 2, 4, 5))
    assert float(np.max(np.asarray(state2.multipliers["stroke"]))) > 0
    assert int(state2.opt_state.count) == 4
    assert float(state2.feasibility) == hist2[3]["feasibility"]  # of the update at step 3
    res = opt.run(problem, loop, checkpoint_path=ckpt, resume=True, progress=False, fingerprint="a")
    assert res.n_steps == ref.n_steps
    assert res.history == ref.history  # bitwise: floats compared exactly
    for a, b in zip(jax.tree.leaves(res.state), jax.tree.leaves(ref.state)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert res.best_step == ref.best_step
    assert eqx.debug.get_num_traces(_loop.evaluate) == before  # no recompilation across runs
    with pytest.raises(ValueError, match="another problem"):
        opt.run(problem, loop, checkpoint_path=ckpt, resume=True, progress=False, fingerprint="b")


def test_command_line(built, uninterrupted, tmp_path):
    from landing_jax.io.cli import main

    cfg = tmp_path / "tiny.toml"
    cfg.write_text(CONFIG)
    before = eqx.debug.get_num_traces(_loop.evaluate)
    out = tmp_path / "run"
    assert main(["optimize", str(cfg), "--out", str(out), "--no-progress"]) == 0
    assert eqx.debug.get_num_traces(_loop.evaluate) == before  # same structure: the cached one
    for f in (
        "design.json",
        "history.csv",
        "metrics.json",
        "convergence.png",
        "peak_distributions.png",
        "worst_case_history.png",
        "resolved.json",
    ):
        assert (out / f).is_file(), f
    m = json.loads((out / "metrics.json").read_text())
    assert missing_units(m) == [] and next(iter(m)) == "units"  # every number has its unit
    gears = ("left_main", "right_main", "nose")
    for d in ("baseline", "optimized"):
        for b in ("train", "heldout"):
            e = m[d][b]
            assert set(e["worst_peak_force_lb"]) == set(gears)
            assert set(e["max_stroke_ft"]) == set(gears)
            for g in gears:
                # E by the trapezoidal rule on 101 points (3 ms): its first interval misses up
                # to half a damper's c v jump at touchdown, an error of order 1% of E here
                # (1.0017 measured, the right main with c = 5,330 lb s/ft at step 2)
                eta = e["efficiency"][g]
                assert eta is None or 0 < eta <= 1.0 + 1e-2
    # the baseline is the config's gear, evaluated on the training batch the loop saw
    res, _ = uninterrupted
    np.testing.assert_allclose(
        [m["baseline"]["train"]["worst_peak_force_lb"][g] for g in gears],
        res.history[0]["worst_peak_force_lb"],
        rtol=1e-5,  # solver rtol 1e-6: jit vs grad graphs
    )
    d = json.loads((out / "design.json").read_text())
    assert d["units"]["stiffness"] == "lbf/ft" and d["units"]["damping"] == "lbf s/ft"
    assert d["gear_model"] == "linear"
    assert d["gears"]["left_main"]["stiffness_lb_ft"] == d["gears"]["right_main"]["stiffness_lb_ft"]
    assert d["gears"]["nose"]["baseline_damping_lb_s_ft"] == 1500.0  # the config's gear
    assert d["groups"]["main"]["stiffness_bounds_lb_ft"] == [1e4, 1e7]  # [design] defaults
    assert d["groups"]["nose"]["damping_bounds_lb_s_ft"] == [10.0, 1e6]
    # zeta = c / (2 sqrt(k m)), m the gear's static share of the mass, not the allowable
    # (1e5 lbf here): a main carries W a / (2 (a + b)) of the paper's W = 13,700 lb
    lm = d["gears"]["left_main"]
    m_main = 13_700.0 * 12.2867 / (2 * (12.2867 + 1.6167)) / 32.174
    zeta = lm["damping_lb_s_ft"] / (2 * np.sqrt(lm["stiffness_lb_ft"] * m_main))
    assert lm["damping_ratio_vs_static_mass"] == approx(zeta, rel=1e-12)
    # metrics.json: each gear's design, baseline and optimized, the linear drop optimum
    assert m["design"]["gear_model"] == "linear"
    assert m["design"]["parameters"] == ["stiffness_lb_ft", "damping_lb_s_ft"]
    assert (
        m["design"]["optimized"]["nose"]["stiffness_lb_ft"] == d["gears"]["nose"]["stiffness_lb_ft"]
    )
    assert m["design"]["baseline"]["left_main"] == {
        "stiffness_lb_ft": 300_000.0,
        "damping_lb_s_ft": 3000.0,
    }
    assert m["linear_spring_damper_optimum"]["damping_ratio"] == approx(0.40397, abs=2e-5)
    rows = (out / "history.csv").read_text().splitlines()
    assert len(rows) == 1 + 6 and "exact_objective" in rows[0]
    header = rows[0].split(",")
    for col in (
        "main_stiffness_lb_ft",
        "nose_damping_lb_s_ft",
        "worst_peak_force_lb_left_main",
        "kkt_residual",
        "feasibility",
        "worst_violation",
        "step_size",
        "evaluations",
        "multiplier_update",
    ):
        assert col in header, col
    assert (
        m["optimization"]["stop_reason"] == "max_iter" and m["optimization"]["optimizer"] == "lbfgs"
    )
    assert m["optimization"]["evaluations"] == res.history[-1]["evaluations"]
    assert not any(c.startswith("u_") for c in header)
    # convergence.png drawn again from the folder alone: the same markers, where history.csv
    # says (step 3, the outer update forced by max_inner), and, from a
    # history.csv without the column (written before it existed), the same by the rule
    from optimize.replot import convergence_from_run

    flags = [int(r.split(",")[header.index("multiplier_update")]) for r in rows[1:]]
    expected = [i for i, f in enumerate(flags) if f]
    assert expected == [i for i, r in enumerate(res.history) if r["multiplier_update"]]
    assert 3 in expected
    old = tmp_path / "old"
    old.mkdir()
    for f in ("metrics.json", "resolved.json"):
        (old / f).write_text((out / f).read_text())
    drop = header.index("multiplier_update")
    (old / "history.csv").write_text(
        "\n".join(",".join(c for j, c in enumerate(r.split(",")) if j != drop) for r in rows)
    )
    for d in (out, old):
        fig = convergence_from_run(d)
        (line,) = [ln for ln in fig.axes[2].get_lines() if ln.get_label().startswith("multip")]
        assert np.asarray(line.get_xdata()).tolist() == expected, d
        assert "lbfgs, 6 steps, stopped on max_iter" in fig._suptitle.get_text()
        assert _round_marks(fig) == ([[], [], []], [], [])  # no outer loop: no round marks
        matplotlib.pyplot.close(fig)
    # the resolved config lists the default bounds used
    r = json.loads((out / "resolved.json").read_text())["design"]
    assert (r["stiffness_min_lb_ft"], r["stiffness_max_lb_ft"]) == (1e4, 1e7)
    assert (r["damping_min_lb_s_ft"], r["damping_max_lb_s_ft"]) == (10.0, 1e6)


def _round_marks(fig):
    """The convergence figure's outer-round marks: per panel the x of the round lines, the top
    panel's round labels (x, text), and its legend's round entries."""
    mark = lambda artist: (artist.get_gid() or "").startswith("round ")
    lines = [
        [float(np.asarray(ln.get_xdata())[0]) for ln in a.get_lines() if mark(ln)] for a in fig.axes
    ]
    labels = [(t.get_position()[0], t.get_text().strip()) for t in fig.axes[0].texts if mark(t)]
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    return lines, labels, [s for s in legend if "round" in s]


def _marked_updates(result, problem, loop, path):
    """history.csv's `multiplier_update` steps (written as the CLI writes it), its
    multiplier_max and penalty columns, and the convergence figure's marker line (x, y)."""
    from landing_jax.io import files as _io
    from optimize import _plots

    history = result.history
    _io.write_csv(path, _cli._history_columns(result, problem))
    table = np.genfromtxt(path, delimiter=",", names=True)
    steps = np.flatnonzero(table["multiplier_update"] == 1)
    fig = _plots.convergence_figure(
        history,
        loop.constraint_tol,
        0,
        loop.kkt_tol,
        _history.multiplier_update_steps(history, loop),
    )
    (line,) = [ln for ln in fig.axes[2].get_lines() if ln.get_label().startswith("multiplier")]
    marked = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
    matplotlib.pyplot.close(fig)
    return steps, table["multiplier_max"], marked, table["penalty"]


def test_convergence_figure_marks_the_multiplier_updates(built, uninterrupted, tmp_path):
    """The x markers sit where history.csv says the multipliers were updated, for L-BFGS (the
    outer iteration, step 3 here) and for Adam (every `multiplier_every` steps, whose steps
    all have a non-zero rate); the multipliers (multiplier_max) change at those steps only,
    and a history without the column (before it existed) gives the same steps by the rule."""
    _, problem, loop = built
    res, _ = uninterrupted
    adam_loop = dataclasses.replace(
        loop, optimizer="adam", learning_rate=0.2, multiplier_every=2, max_iter=5
    )
    adam = opt.run(problem, adam_loop, progress=False)
    for name, r, lp, expected in (
        ("lbfgs", res, loop, None),
        ("adam", adam, adam_loop, [2, 4]),
    ):
        steps, mult, (x, y), penalty = _marked_updates(r, problem, lp, tmp_path / f"{name}.csv")
        if expected is not None:
            assert steps.tolist() == expected
            assert all(row["step_size"] > 0 for row in r.history[1:])  # the old test's blind spot
        else:  # L-BFGS: the outer iterations are the steps of size 0
            sizes = np.asarray([row["step_size"] for row in r.history])
            assert steps.tolist() == [i for i in range(1, len(sizes)) if sizes[i] == 0]
            assert 3 in steps.tolist()
        assert steps.size > 0
        changed = np.flatnonzero(np.diff(mult) != 0) + 1
        assert set(changed.tolist()) <= set(steps.tolist())
        assert mult[steps[0]] > 0 and mult[steps[0] - 1] == 0  # the first update moved them
        np.testing.assert_array_equal(x, steps)
        np.testing.assert_array_equal(y, penalty[steps])
        stripped = [{k: v for k, v in row.items() if k != "multiplier_update"} for row in r.history]
        np.testing.assert_array_equal(_history.multiplier_update_steps(stripped, lp), steps)


@pytest.mark.parametrize(
    "edit, words",
    [
        (("optimize", "learning_rat", 0.1), "learning_rat"),
        (
            ("optimize", "learning_rate", 0.1),
            r"\[optimize\] learning_rate: a setting of first-order optimizers; this run's "
            r'optimizer is "lbfgs"',
        ),
        (("optimize", "objective", "worst"), "objective"),
        (("design", "stiffnes_min_lb_ft", 1.0), "stiffnes_min_lb_ft"),
        (("optimize", "stroke_margin", 1.0), r"\[optimize\] stroke_margin = 1.0: expected a fr"),
        (("optimize", "outer", {"round": 1}), r"\[optimize.outer\]: unknown key 'round'"),
        (("optimize", "outer", {"rounds": -1}), r"\[optimize.outer\] rounds = -1: expected"),
        (("optimize", "outer", {"rounds": 1}), r"\[optimize.outer\] pool_seed: missing"),
        (
            ("optimize", "outer", {"rounds": 1, "pool_seed": 8}),
            r"\[optimize.outer\] pool_seed = 8: must differ from the held-out seed",
        ),
        (
            ("optimize", "outer", {"rounds": 1, "pool_seed": 7}),
            r"\[optimize.outer\] pool_seed = 7: must differ from the training seed",
        ),
        (
            (
                "optimize",
                "outer",
                {"rounds": 2, "pool_seed": 9, "pool_count": 5, "add_per_round": 3},
            ),
            r"\[optimize.outer\] pool_count = 5: fewer than rounds x add_per_round = 6",
        ),
        (
            ("design", "orifice_diameter_min_in", 0.1),
            r"\[design\] orifice_diameter_min_in: a key of oleo gear; "
            r"this aircraft's gear is linear",
        ),
    ],
)
def test_config_errors_name_the_key(edit, words):
    raw = tomllib.loads(CONFIG)
    section, key, value = edit
    raw.setdefault(section, {})[key] = value
    with pytest.raises(ConfigError, match=words):
        _cli.build_problem(raw, "tiny.toml")


def test_a_child_config_switches_the_optimizer(tmp_path):
    """`extends`: a child's `optimizer` choice drops the other optimizer's keys that it only
    inherits (a note per key in resolved), while such a key given in the file that makes the
    choice, or in a file that extends it, or with no choice made, is an error naming the key."""
    from landing_jax.io.config import read_config

    (tmp_path / "lbfgs.toml").write_text(CONFIG)  # optimizer by default; max_linesearch, max_step
    adam = 'optimizer = "adam"\nlearning_rate = 0.2\nschedule = "cosine"'
    first_order = (
        CONFIG.replace("max_step = 0.5", "")
        .replace("max_inner = 2", "")
        .replace("max_linesearch = 3", adam)
    )
    (tmp_path / "adam.toml").write_text(first_order)

    def build(name, parent, optimize):
        (tmp_path / name).write_text(f'extends = "{parent}"\n[optimize]\n{optimize}\n')
        return _cli.build_problem(read_config(tmp_path / name), name)

    lbfgs = 'optimizer = "lbfgs"\nmemory_size = 4'
    _, loop, extras = build("to_lbfgs.toml", "adam.toml", lbfgs)
    assert (loop.optimizer, loop.memory_size) == ("lbfgs", 4)
    assert (loop.learning_rate, loop.schedule) == (0.05, "constant")  # the defaults
    notes = extras["resolved"]["notes"]
    assert notes == [
        f"[optimize] {key} from adam.toml (extends) dropped: a setting of first-order "
        'optimizers, and this config chose optimizer = "lbfgs"'
        for key in ("learning_rate = 0.2", "schedule = 'cosine'")
    ]
    assert extras["resolved"]["optimize"]["schedule"] == "constant"
    _, loop, extras = build("to_adam.toml", "lbfgs.toml", 'optimizer = "adam"')
    assert (loop.optimizer, loop.max_linesearch) == ("adam", 10)
    assert extras["resolved"]["notes"] == [
        f"[optimize] {key} from lbfgs.toml (extends) dropped: a setting of L-BFGS, "
        'and this config chose optimizer = "adam"'
        for key in ("max_step = 0.5", "max_linesearch = 3", "max_inner = 2")
    ]
    _, loop, extras = build("same.toml", "adam.toml", "max_iter = 3")
    assert (loop.optimizer, loop.learning_rate, loop.max_iter) == ("adam", 0.2, 3)
    assert "notes" not in extras["resolved"]
    for name, parent, text, key in [
        ("own.toml", "adam.toml", lbfgs + "\nwarmup_steps = 2", "warmup_steps"),
        ("below.toml", "to_lbfgs.toml", "final_lr_factor = 0.1", "final_lr_factor"),
        ("unchosen.toml", "lbfgs.toml", "learning_rate = 0.1", "learning_rate"),
    ]:
        with pytest.raises(
            ConfigError,
            match=rf"^{name}: \[optimize\] {key}: a setting of first-order optimizers; "
            r'this run\'s optimizer is "lbfgs"',
        ):
            build(name, parent, text)
    with pytest.raises(ConfigError, match=r'max_step: a setting of L-BFGS; .* is "adam"$'):
        build("own_adam.toml", "lbfgs.toml", 'optimizer = "adam"\nmax_step = 2.0')


def test_config_errors_design_and_stroke():
    raw = tomllib.loads(CONFIG)
    raw["design"] = {"groups": {"main": ["left_main", "right_main"], "nose": ["nosе"]}}
    with pytest.raises(ConfigError, match=r"\[design\] groups.nose: no gear named"):
        _cli.build_problem(raw, "tiny.toml")
    raw = tomllib.loads(CONFIG)
    del raw["gear"]["nose"]["stroke_ft"]
    with pytest.raises(ConfigError, match=r"\[gear.nose\] stroke_ft: missing"):
        _cli.build_problem(raw, "tiny.toml")
    raw = tomllib.loads(CONFIG)
    raw["optimize"]["heldout_seed"] = 7
    with pytest.raises(ConfigError, match="heldout_seed"):
        _cli.build_problem(raw, "tiny.toml")


def test_failed_training_case_is_refused(built, uninterrupted):
    """A NaN sink rate in training case 2: the step still differentiates through the batch (a
    finite gradient, the status in its report, no recompilation), and `run` refuses at the first
    iterate, naming how many cases failed and why."""
    import jax.numpy as jnp

    import landing_jax as lj

    _, problem, loop = built
    sink = problem.cases.touchdown.sink_rate_ft_s
    bad = eqx.tree_at(lambda p: p.cases.touchdown.sink_rate_ft_s, problem, sink.at[2].set(jnp.nan))
    before = eqx.debug.get_num_traces(_loop.evaluate)
    s = _loop.init_state(bad, loop)
    _, _, _, report = _loop.evaluate(bad, s.design, s.multipliers, s.penalty)
    assert np.asarray(report["status"]).tolist() == [0, 0, int(lj.Status.non_finite_touchdown), 0]
    assert np.isfinite(float(report["grad_norm"])) and float(report["grad_norm"]) > 0
    with pytest.raises(
        lj.FailedCasesError,
        match=r"training cases at step 0: 1 of 4 cases "
        r"failed \(non_finite_touchdown: 1; cases 2\)",
    ):
        opt.run(bad, loop, progress=False)
    assert eqx.debug.get_num_traces(_loop.evaluate) == before


OUTER = "\n[optimize.outer]\nrounds = 1\nadd_per_round = 2\npool_count = 6\npool_seed = 9\n"


def test_outer_loop_command_line_and_resume(tmp_path, monkeypatch):
    """The outer loop through the command line on the tiny problem (4 training cases, 2 padded
    slots, a pool of 6): metrics.json's rounds and held-out verdict agree with the files, the
    convergence figure (the run's and replot's) marks each round where history.csv starts it,
    and a run interrupted in round 1 and resumed (`--resume`) is bitwise the uninterrupted one."""
    from optimize import _plots
    from optimize.replot import convergence_from_run

    # 2 steps a round: the start and one short L-BFGS step (its first trial hits max_steps,
    # see the module), so round 0 selects a gear next to the paper's, over 0.45 ft
    tiny = CONFIG.replace("max_iter = 6", "max_iter = 2").replace(
        "checkpoint_every = 2", "checkpoint_every = 1"
    )
    raw = tomllib.loads(tiny + OUTER)
    before = eqx.debug.get_num_traces(_loop.evaluate)
    drawn, draw = [], _plots.convergence_figure
    monkeypatch.setattr(
        _plots, "convergence_figure", lambda *a, **k: drawn.append(draw(*a, **k)) or drawn[-1]
    )
    m = _cli.run_optimize(raw, "tiny.toml", tmp_path / "a", progress=False)
    monkeypatch.undo()
    assert eqx.debug.get_num_traces(_loop.evaluate) - before <= 1  # one shape for every round
    assert missing_units(m) == []
    o = m["outer"]
    assert (o["rounds"], o["added_per_round"], o["pool_count"]) == (1, 2, 6)
    first = o["per_round"][0]
    assert first["training_cases"] == 4 and first["steps"] == 2 and first["selected_step"] == 1
    assert first["pool_cases_over_stroke"] > 0 and first["pool_worst_stroke_utilisation"] > 1
    assert len(first["added_pool_cases"]) == 2 and o["rounds_run"] == 1
    assert o["training_cases"] == 6 and m["optimized"]["train"]["n_cases"] == 6
    rows = (tmp_path / "a" / "history.csv").read_text().splitlines()
    assert len(rows) == 1 + 4 and "round" in rows[0].split(",")
    col = rows[0].split(",").index("evaluations")
    evals = [int(float(r.split(",")[col])) for r in rows[1:]]
    assert evals == sorted(evals) and evals[2] > evals[1]  # counted on over the rounds
    # the round marks: a line on every panel at each round's first step in history.csv, its
    # label with the round's training cases (metrics.json), one legend entry
    col = rows[0].split(",").index("round")
    rnd = [int(float(r.split(",")[col])) for r in rows[1:]]
    starts = [i for i in range(len(rnd)) if i == 0 or rnd[i] != rnd[i - 1]]
    assert rnd == [0, 0, 1, 1] and starts == [0, 2]
    assert [r["training_cases"] for r in o["per_round"]] == [4, 6]
    (ran,) = drawn
    for fig in (ran, convergence_from_run(tmp_path / "a")):
        assert _round_marks(fig) == (
            [starts] * 3,
            [(0, "round 0, 4 cases"), (2, "round 1, 6 cases")],
            ["outer round starts (2 rounds)"],
        )
        matplotlib.pyplot.close(fig)
    assert m["optimization"]["steps"] == 4 and m["optimization"]["selected_step"] >= 2
    h, oh = m["heldout"], m["optimized"]["heldout"]
    assert h["feasible"] == oh["meets_stroke"] and h["cases_over_stroke"] == oh["cases_over_stroke"]
    assert h["worst_peak_force_lb"] == oh["worst_peak_force_lb_overall"]
    for g in ("left_main", "right_main", "nose"):
        assert h["stroke_utilisation"][g] == approx(oh["max_stroke_ft"][g] / 0.45, rel=1e-12)

    def interrupt(i, row):
        if i == 3:  # round 1's first step, after its checkpoint
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _cli.run_optimize(raw, "tiny.toml", tmp_path / "b", progress=False, _callback=interrupt)
    assert (tmp_path / "b" / "checkpoint_round1.npz").is_file()
    m2 = _cli.run_optimize(raw, "tiny.toml", tmp_path / "b", resume=True, progress=False)
    assert m2 == m
    for f in ("history.csv", "design.json", "metrics.json"):
        assert (tmp_path / "b" / f).read_bytes() == (tmp_path / "a" / f).read_bytes(), f


def test_forward_gradient_is_the_reverse_gradient(built):
    """The tiny problem's design (stiffness and damping, mains tied: 4 entries) is differentiated
    in forward mode (`_problem.derivatives_mode`); reverse mode gives the same L_A, to 1e-12,
    and gradient, to 1e-7 of its largest entry (the two programs round differently). A design
    of 6 entries goes to reverse mode (and any two-mass gear's: test_optimize_oleo)."""
    from optimize import _problem

    _, problem, loop = built
    state = _loop.init_state(problem, loop)
    assert _problem.derivatives_mode(problem, state.design) == "forward"
    six = opt.Design({"a": np.zeros(3), "b": np.zeros(3)})
    assert _problem.derivatives_mode(problem, six) == "reverse"
    args = (state.multipliers, state.penalty)
    (v_f, _), g_f = eqx.filter_jit(_problem.value_and_gradient)(problem, state.design, *args)
    reverse = _problem._with_derivatives(problem, "reverse")
    grad = jax.value_and_grad(_problem._lagrangian, has_aux=True)
    (v_r, _), g_r = eqx.filter_jit(grad)(state.design, reverse, *args)
    g_f, g_r = (np.concatenate([np.asarray(u) for u in g.u]) for g in (g_f, g_r))
    np.testing.assert_allclose(float(v_f), float(v_r), rtol=1e-12)
    assert np.max(np.abs(g_f - g_r)) <= 1e-7 * np.max(np.abs(g_r)), (g_f, g_r)
    # and the forward program runs its loops once, as the value alone does (reverse mode adds
    # a loop backwards over the stored steps)
    loops = lambda f, *a: str(eqx.filter_make_jaxpr(f)(*a)[0]).count(" while[")
    value = lambda d, p, *a: _problem._lagrangian(d, p, *a)[0]
    assert loops(_problem.value_and_gradient, problem, state.design, *args) == loops(
        value, state.design, problem, *args
    )
    assert loops(grad, state.design, reverse, *args) > loops(value, state.design, reverse, *args)
