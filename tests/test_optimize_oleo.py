"""Gear sizing on oleo-pneumatic gear: the design space over `OleoGear.DESIGN_PARAMETERS`
(pre-charge, air volume, orifice diameter), the loop's gradient against central finite
differences, and the `[design]` keys of an oleo aircraft.

One oleo landing costs ~10x the solver steps of a linear one: the loop test uses one case,
0.2 s, and a single compilation of the step (the finite differences reuse it).
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import approx

import landing_jax as lj
import optimize as opt
from landing_jax._oleo import KOLAR2003_OLEO
from landing_jax.io.schema import ConfigError

OLEO = ("air_precharge_psi", "air_volume_in3", "orifice_diameter_in")
BASES = ("air_precharge", "air_volume", "orifice_diameter")


@pytest.fixture(scope="module")
def oleo():
    return lj.kolar2003_oleo()


def test_oleo_design_space_bounds_fixed_and_apply(oleo):
    default = opt.design_space(oleo)
    assert default.parameters == OLEO == lj.OleoGear.DESIGN_PARAMETERS
    np.testing.assert_array_equal(default.bounds_of("air_precharge"), [[20.0, 3000.0]] * 2)
    np.testing.assert_array_equal(default.bounds_of("air_volume_in3"), [[10.0, 2000.0]] * 2)
    np.testing.assert_array_equal(default.bounds_of("orifice_diameter"), [[0.05, 3.0]] * 2)
    bounds = {
        "air_precharge_psi": (50.0, 1000.0),
        "orifice_diameter": {"main": (0.3, 1.5), "nose": (0.2, 1.0)},
    }
    space = opt.design_space(
        oleo,
        bounds=bounds,
        free={"nose": {"air_volume": False}},
        start={"nose": {"air_volume_in3": 5000.0}, "main": {"air_precharge_psi": 4000.0}},
    )
    v = space.group_values(space.init())
    # starts: the preset's (main, nose) values, a free start outside its bounds clipped in
    # (main p0 4000 -> 1000), a fixed one kept exactly (nose V0 5000)
    preset = {p: np.asarray(KOLAR2003_OLEO[p]) for p in OLEO}
    np.testing.assert_allclose(
        v["air_precharge_psi"], [1000.0, preset["air_precharge_psi"][1]], rtol=1e-5
    )
    np.testing.assert_allclose(v["air_volume_in3"][0], preset["air_volume_in3"][0], rtol=1e-12)
    assert float(v["air_volume_in3"][1]) == 5000.0
    np.testing.assert_allclose(v["orifice_diameter_in"], preset["orifice_diameter_in"], rtol=1e-12)
    lo = {p: np.asarray(space.bounds_of(p))[:, 0] for p in OLEO}
    hi = {p: np.asarray(space.bounds_of(p))[:, 1] for p in OLEO}
    for u in (-40.0, -1.0, 0.0, 2.5, 40.0):
        v = space.group_values(space.design({b: jnp.full(2, u) for b in BASES}))
        for p in OLEO:
            x = np.asarray(v[p])
            free = np.asarray(space.free_of(p))
            assert np.all(x[free] >= lo[p][free] * (1 - 1e-12)), (p, u)
            assert np.all(x[free] <= hi[p][free] * (1 + 1e-12)), (p, u)
        assert float(v["air_volume_in3"][1]) == 5000.0  # fixed, whatever u
    # the log-sigmoid map: u = 0 is the geometric mean of the bounds
    v0 = space.group_values(space.design({p: jnp.zeros(2) for p in OLEO}))
    np.testing.assert_allclose(v0["air_precharge_psi"], np.sqrt(50.0 * 1000.0), rtol=1e-12)
    np.testing.assert_allclose(
        v0["orifice_diameter_in"], np.sqrt([0.3 * 1.5, 0.2 * 1.0]), rtol=1e-12
    )
    # apply() sets the three OleoGear fields, the main pair tied, and nothing else
    d = space.design(
        {
            "air_precharge": jnp.asarray([0.4, -0.3]),
            "air_volume": jnp.asarray([-0.2, 0.0]),
            "orifice_diameter": jnp.asarray([0.1, 0.7]),
        }
    )
    ac = space.apply(oleo, d)
    gv, grp = space.gear_values(d), space.group_values(d)
    for p in OLEO:
        x = np.asarray(getattr(ac.gear, p))
        np.testing.assert_array_equal(x, np.asarray(gv[p]))
        np.testing.assert_array_equal(x, np.asarray(grp[p])[[0, 0, 1]])
    assert float(ac.gear.air_volume_in3[2]) == 5000.0
    for f in ("piston_area_in2", "rebound_orifice_diameter_in", "stroke_ft", "unsprung_weight_lb"):
        np.testing.assert_array_equal(
            np.asarray(getattr(ac.gear, f)), np.asarray(getattr(oleo.gear, f))
        )
    assert ac.weight_lb == oleo.weight_lb
    # per-group values with units for design.json
    g = space.as_dict(d)["nose"]
    assert g["gear_indices"] == [2] and g["air_volume"] == "fixed" and g["air_precharge"] == "free"
    assert g["orifice_diameter_bounds_in"] == [0.2, 1.0] and g["air_volume_in3"] == 5000.0
    # a parameter of the linear gear, or a pre-charge bound at or below the atmosphere, is refused
    with pytest.raises(ValueError, match=r"'stiffness'.*a parameter of linear gear"):
        opt.design_space(oleo, bounds={"stiffness": (1e4, 1e6)})
    with pytest.raises(ValueError, match="above the atmosphere"):
        opt.design_space(oleo, bounds={"air_precharge_psi": (14.0, 500.0)})
    # a design of linear gear does not apply to an oleo aircraft
    lin = opt.design_space(lj.kolar2003(3000.0))
    with pytest.raises(ValueError, match="oleo gear has"):
        lin.apply(oleo, lin.init())


SGD_LEARNING_RATE = 1e-3


def sgd_step_problem(oleo, space):
    """The one-case (9 ft/s, still deck) problem and two-step sgd loop whose step's gradient
    the loop-gradient tests read off (the worst peak smooth over gears, T = 0.1, exact Hermite
    peaks in time; no constraint active): shared by test_optimize_pin.py, one program."""
    cases = lj.CaseBatch.stack([(lj.Touchdown.from_degrees(9.0, pitch_deg=3.0), lj.Deck.still())])
    settings = lj.SolverSettings(duration_s=0.2, max_steps=2048, rtol=1e-8, atol=1e-10)
    problem = opt.Problem(
        oleo,
        space,
        cases,
        reference_lb=jnp.asarray(opt.static_load_lb(oleo)),
        stroke_ft=oleo.gear.stroke_ft,
        sink_ref_ft_s=jnp.asarray(9.0),
        settings=settings,
        objective=opt.ObjectiveSpec("max", temperature=0.1, peak="exact"),
        constraints=opt.ConstraintSpec(),
    )
    loop = opt.LoopSpec(
        optimizer="sgd", learning_rate=SGD_LEARNING_RATE, max_iter=2, checkpoint_every=0
    )
    return problem, loop


def test_loop_gradient_on_oleo_gear_matches_finite_differences(oleo):
    """One sgd step of the loop moves u by -lr dJ/du (no constraint active: the penalty and
    its gradient are 0), so the step's gradient of the worst peak load over gears (smooth over
    gears, T = 0.1, so that the nose counts too), through space.apply into the OleoGear
    fields, is read off the history and compared with central differences of the same
    objective, evaluated by the same compiled step.

    The exact (Hermite) peak in time: its finite differences are clean at h = 3e-3 (truncation
    ~1e-4, h^2-scaling checked). The smooth peak's (`peak = "smooth"`) gradient agrees to ~1e-3
    of |grad| too, but its finite differences carry ~2e-3 jumps (its choice of steps)."""
    space = opt.design_space(oleo)
    problem, loop = sgd_step_problem(oleo, space)
    lr = SGD_LEARNING_RATE
    res = opt.run(problem, loop, progress=False)
    h0, h1 = res.history
    assert h0["violation_stroke"] < -0.1  # max strut stroke 0.64 of 0.8 ft: no penalty
    for p in OLEO:  # the history reports the design per group: the preset's (main, nose)
        np.testing.assert_allclose(h0[p], KOLAR2003_OLEO[p], rtol=1e-10)
    u0 = np.concatenate([h0[f"u_{b}"] for b in BASES])
    u1 = np.concatenate([h1[f"u_{b}"] for b in BASES])
    grad = (u0 - u1) / lr
    # the selected design is rebuilt from its history row
    best = res.history[res.best_step]
    assert res.design.names == OLEO
    for b, p in zip(BASES, OLEO):
        np.testing.assert_array_equal(np.asarray(res.design[b]), best[f"u_{b}"])
        np.testing.assert_allclose(
            np.asarray(space.group_values(res.design)[p]), best[p], rtol=1e-14
        )
    # central differences in u through the compiled step's objective
    state = opt.init_state(problem, loop)
    h = 3e-3
    fd = np.zeros(6)
    for j in range(6):
        vals = []
        for sign in (1.0, -1.0):
            x = u0.copy()
            x[j] += sign * h
            d = space.design({p: jnp.asarray(x[2 * i : 2 * i + 2]) for i, p in enumerate(OLEO)})
            _, rep = opt.step(problem, loop, eqx.tree_at(lambda s: s.design, state, d))
            vals.append(float(rep["objective"]))
        fd[j] = (vals[0] - vals[1]) / (2 * h)
    scale = np.linalg.norm(fd)
    assert scale > 1.0  # the objective does move: d J / d u of order 1
    assert np.all(np.abs(grad - fd) <= 1e-3 * scale), (grad, fd)
    # every component above 1e-3 of the norm (all but the nose's air volume), nose included
    big = np.abs(fd) > 1e-3 * scale
    assert big.sum() == 5 and big[1] and big[5]
    np.testing.assert_allclose(grad[big], fd[big], rtol=2e-3)
    # the right way round: more pre-charge stiffens the strut and raises the peak; a larger
    # air volume softens it and a wider main orifice lowers the damping force: both lower it
    assert grad[0] > 0 and grad[2] < 0 and grad[4] < 0


LINEAR_KEY = r"a key of linear gear; this aircraft's gear is oleo \(model = \"oleo\"\)"


def test_oleo_design_config_keys(oleo):
    raw = {
        "design": {
            "air_precharge_min_psi": 50.0,
            "air_volume_max_in3": 500.0,
            "group": {
                "nose": {
                    "orifice_diameter": "fixed",
                    "air_precharge_psi": 120.0,
                    "orifice_diameter_min_in": 0.2,
                }
            },
        }
    }
    space, resolved = opt.design_from_config(raw, "oleo.toml", oleo)
    assert space.parameters == OLEO and space.group_names == ("main", "nose")
    np.testing.assert_array_equal(space.bounds_of("air_precharge_psi"), [[50.0, 3000.0]] * 2)
    np.testing.assert_array_equal(space.bounds_of("air_volume_in3"), [[10.0, 500.0]] * 2)
    np.testing.assert_array_equal(space.bounds_of("orifice_diameter_in"), [[0.05, 3.0], [0.2, 3.0]])
    np.testing.assert_array_equal(space.free_of("orifice_diameter"), [True, False])
    v = space.group_values(space.init())
    np.testing.assert_allclose(
        v["air_precharge_psi"], [KOLAR2003_OLEO["air_precharge_psi"][0], 120.0], rtol=1e-9
    )
    assert float(v["orifice_diameter_in"][1]) == KOLAR2003_OLEO["orifice_diameter_in"][1]  # fixed
    # the resolved table lists the bounds used, defaults included, and only oleo keys
    assert {k: resolved[k] for k in resolved if k not in ("groups", "group")} == {
        "air_precharge_min_psi": 50.0,
        "air_precharge_max_psi": 3000.0,
        "air_volume_min_in3": 10.0,
        "air_volume_max_in3": 500.0,
        "orifice_diameter_min_in": 0.05,
        "orifice_diameter_max_in": 3.0,
    }
    nose = resolved["group"]["nose"]
    assert nose["orifice_diameter_bounds_in"] == [0.2, 3.0]
    assert (
        nose["air_precharge_bounds_psi"] == [50.0, 3000.0] and nose["orifice_diameter"] == "fixed"
    )
    assert not any("stiffness" in k or "damping" in k for k in nose)
    # keys of the linear gear fail, naming the key and the model
    for table, words in (
        ({"stiffness_min_lb_ft": 1e4}, r"oleo.toml: \[design\] stiffness_min_lb_ft: " + LINEAR_KEY),
        (
            {"group": {"main": {"damping": "fixed"}}},
            r"\[design.group.main\] damping: " + LINEAR_KEY,
        ),
        (
            {"group": {"nose": {"stiffness_lb_ft": 2e5}}},
            r"\[design.group.nose\] stiffness_lb_ft: " + LINEAR_KEY,
        ),
    ):
        with pytest.raises(ConfigError, match=words):
            opt.design_from_config({"design": table}, "oleo.toml", oleo)
    # and the other way round, an oleo key on the paper's linear gear
    with pytest.raises(
        ConfigError,
        match=r"\[design\] air_volume_max_in3: a key of oleo gear; "
        r"this aircraft's gear is linear \(model = \"linear\"\)",
    ):
        opt.design_from_config(
            {"design": {"air_volume_max_in3": 500.0}}, "lin.toml", lj.kolar2003(3000.0)
        )
    # a typo gets a did-you-mean; a pre-charge bound at the atmosphere and min >= max fail
    with pytest.raises(
        ConfigError,
        match=r"unknown key 'air_precharge_min_ps'.*did you mean 'air_precharge_min_psi'",
    ):
        opt.design_from_config({"design": {"air_precharge_min_ps": 50.0}}, "oleo.toml", oleo)
    with pytest.raises(
        ConfigError, match=r"\[design\] air_precharge_min_psi = 14.0: must be above the atmosphere"
    ):
        opt.design_from_config({"design": {"air_precharge_min_psi": 14.0}}, "oleo.toml", oleo)
    with pytest.raises(
        ConfigError,
        match=r"\[design.group.main\] air_volume_min_in3: min 600.0 must be below max 500.0",
    ):
        opt.design_from_config(
            {
                "design": {
                    "air_volume_max_in3": 500.0,
                    "group": {"main": {"air_volume_min_in3": 600.0}},
                }
            },
            "oleo.toml",
            oleo,
        )


CONFIG = """
kind = "optimize"
seed = 3
[aircraft]
preset = "kolar2003_oleo"
[cases]
count = 2
generator = "latin_hypercube"
[cases.ranges]
sink_rate_ft_s = [8.0, 10.0]
pitch_deg = [2.0, 4.0]
[solver]
duration_s = 0.2
max_steps = 2048
rtol = 1e-6
atol = 1e-8
[design]
air_precharge_min_psi = 50.0
[design.group.nose]
orifice_diameter = "fixed"
[optimize]
optimizer = "adam"
max_iter = 3
checkpoint_every = 1
learning_rate = 0.1
heldout_seed = 4
heldout_count = 2
eval_samples = 101
[compare]
label = "linear"
[compare.aircraft]
preset = "kolar2003"
"""


# measured on this config (optimized design; train and held-out design cases)
OLEO_EFFICIENCY = {
    "train": {"left_main": 0.86289, "nose": 0.70001},
    "heldout": {"left_main": 0.85851, "nose": 0.70553},
}


def test_oleo_optimize_run_outputs_and_resume(tmp_path):
    """run_optimize on an oleo config (2 cases, 3 steps): design.json, metrics.json and
    history.csv name the oleo parameters per gear and group, with the config's bounds; a run
    interrupted after its step-2 checkpoint and resumed writes the same bytes as the
    uninterrupted one (the design rebuilt from the history's `u_<base>`)."""
    import json
    import tomllib

    from optimize import cli as _cli

    raw = tomllib.loads(CONFIG)
    m = _cli.run_optimize(raw, "oleo_tiny.toml", tmp_path / "a", progress=False)

    def interrupt(i, row):
        if i == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _cli.run_optimize(
            raw, "oleo_tiny.toml", tmp_path / "b", progress=False, _callback=interrupt
        )
    _cli.run_optimize(raw, "oleo_tiny.toml", tmp_path / "b", resume=True, progress=False)
    for f in ("design.json", "metrics.json", "history.csv"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    d = json.loads((tmp_path / "a" / "design.json").read_text())
    assert d["gear_model"] == "oleo"
    assert d["units"] == {
        "air_precharge": "psia",
        "air_volume": "in^3",
        "orifice_diameter": "in",
        "stroke": "ft",
        "load": "lbf",
    }
    lm, nose = d["gears"]["left_main"], d["gears"]["nose"]
    assert "damping_ratio_vs_static_mass" not in lm and lm["stroke_ft"] == 0.8  # the strut's
    for p, b in zip(OLEO, BASES):
        assert lm[f"baseline_{p}"] == KOLAR2003_OLEO[p][0]
        assert nose[f"baseline_{p}"] == KOLAR2003_OLEO[p][1]
        assert lm[p] == d["gears"]["right_main"][p]  # tied
        lo, hi = d["groups"]["main"][f"{b}_bounds_{p[len(b) + 1 :]}"]
        assert lo <= lm[p] <= hi
    assert d["groups"]["main"]["air_precharge_bounds_psi"] == [50.0, 3000.0]
    assert nose["orifice_diameter_in"] == KOLAR2003_OLEO["orifice_diameter_in"][1]  # fixed
    assert lm["air_precharge_psi"] != KOLAR2003_OLEO["air_precharge_psi"][0]  # it moved
    assert m["design"]["gear_model"] == "oleo" and m["design"]["parameters"] == list(OLEO)
    assert m["design"]["optimized"]["left_main"] == {p: lm[p] for p in OLEO}
    assert "linear_spring_damper_optimum" not in m  # a linear spring-damper's bound
    # the struts' efficiency E / (F_strut S_used) in each batch's design case, as measured (the
    # run is deterministic; abs 1e-3 lets the 101-sample trapezoid move a little), mains tied
    for b, want in OLEO_EFFICIENCY.items():
        eta = m["optimized"][b]["efficiency"]
        assert eta["left_main"] == approx(eta["right_main"], rel=1e-12), b
        for g in ("left_main", "nose"):
            assert eta[g] == approx(want[g], abs=1e-3), (b, g, eta[g])
        # [compare]'s gear is the paper's undamped linear spring: eta = 1/2 exactly (F = k s),
        # measured 0.49867 (the trapezoid on 101 samples against the exact peak); ~10x that gap
        linear = m["compare"][b]["efficiency"]
        assert linear["left_main"] == approx(0.5, abs=3e-2) and linear["nose"] is None, b
    header = (tmp_path / "a" / "history.csv").read_text().splitlines()[0].split(",")
    for col in (
        "main_air_precharge_psi",
        "nose_air_volume_in3",
        "main_orifice_diameter_in",
        "worst_peak_force_lb_nose",
    ):
        assert col in header, col
    assert not any(c.startswith("u_") for c in header)
    # [compare]: the paper's linear gear on the same cases, beside baseline and optimised
    assert m["compare"]["label"] == "linear"
    for b in ("train", "heldout"):
        assert m["compare"][b]["n_cases"] == m["optimized"][b]["n_cases"] == 2
        ratio = (
            m["optimized"][b]["worst_peak_force_lb_overall"]
            / m["compare"][b]["worst_peak_force_lb_overall"]
            - 1.0
        )
        assert m["improvement"][f"{b}_worst_peak_vs_compare"] == approx(ratio, rel=1e-12)
    assert (tmp_path / "a" / "peak_distributions_vs_compare.png").stat().st_size > 0


def test_compare_section_is_validated():
    import tomllib

    from optimize import cli as _cli

    for extra, match in (
        ('[compare]\nlabel = "x"\n', r"\[compare\]: give \[compare.aircraft\]"),
        ("[compare.gear.nose]\nstiffness_lb_ft = -1.0\n", r"\[compare.gear.nose\] stiffness_lb_ft"),
        (
            "[compare.gear.tail]\nx_ft = 0.0\ny_ft = 0.0\nstiffness_lb_ft = 1e5\n"
            "[compare.aircraft]\n"
            "weight_lb = 1e4\nixx_slug_ft2 = 1.0\niyy_slug_ft2 = 1.0\n",
            r"needs the same gears",
        ),
    ):
        raw = tomllib.loads(CONFIG.split("[compare]")[0] + extra)
        with pytest.raises(ConfigError, match=match):
            _cli.build_problem(raw, "oleo_tiny.toml")
