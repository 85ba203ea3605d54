"""The metering pin as a design variable of oleo gear (`pin_stations`, `optimize._design.PIN`):
the design/bounds/config round trip, and the loop's gradient in the pin's u against central
finite differences.

The gradient test takes test_optimize_oleo.py's one case and 0.2 s solve; the pin adds the gear's
pin table to the aircraft (a new pytree structure), so the step compiles once more.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import approx
from test_optimize_oleo import SGD_LEARNING_RATE, sgd_step_problem

import landing_jax as lj
import optimize as opt
from landing_jax._oleo import KOLAR2003_OLEO
from landing_jax.io.schema import ConfigError
from optimize._design import PIN

OLEO = ("air_precharge_psi", "air_volume_in3", "orifice_diameter_in")
STATIONS = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0])
MAIN_START = [0.1, 0.3, 0.5, 0.7]  # d_pin / d_o at the 4 stations


@pytest.fixture(scope="module")
def oleo():
    return lj.kolar2003_oleo()


def test_pin_design_space_config_round_trip(oleo):
    raw = {
        "design": {
            "pin_stations": 4,
            "pin_diameter_max_ratio": 0.9,
            "group": {
                "main": {
                    "pin_diameter_ratio": MAIN_START,
                    "pin_diameter_min_ratio": [0.05, 0.1, 0.2, 0.3],
                },
                "nose": {"pin_diameter": "fixed", "pin_diameter_ratio": 0.4},
            },
        }
    }
    space, resolved = opt.design_from_config(raw, "pin.toml", oleo)
    assert space.parameters == (*OLEO, PIN) and space.group_names == ("main", "nose")
    assert space.pin_stations == approx(STATIONS, rel=0, abs=1e-15)
    bounds = np.asarray(space.bounds_of("pin_diameter"))  # (P, K, 2): per group and station
    assert bounds.shape == (2, 4, 2)
    np.testing.assert_array_equal(bounds[0], [[0.05, 0.9], [0.1, 0.9], [0.2, 0.9], [0.3, 0.9]])
    np.testing.assert_array_equal(bounds[1], [[0.05, 0.9]] * 4)  # the [design] defaults
    np.testing.assert_array_equal(space.free_of(PIN), [[True] * 4, [False] * 4])
    assert resolved["pin_stations"] == 4 and resolved["pin_diameter_min_ratio"] == 0.05
    assert resolved["group"]["nose"]["pin_diameter"] == "fixed"
    # the start: the given ratios (the nose's one number at every station); the others the preset
    v = space.group_values(space.init())
    np.testing.assert_allclose(v[PIN][0], MAIN_START, rtol=1e-9)
    assert np.asarray(v[PIN][1]).tolist() == [0.4] * 4  # fixed: exact
    for p in OLEO:
        np.testing.assert_allclose(v[p], KOLAR2003_OLEO[p], rtol=1e-9)
    # apply: the gear's pin table at s_k = S k / 3, diameters r_k d_o of the designed orifice
    d = space.design(
        {
            "air_precharge": jnp.asarray([0.4, -0.3]),
            "air_volume": jnp.asarray([-0.2, 0.0]),
            "orifice_diameter": jnp.asarray([0.6, -0.5]),
            "pin_diameter": jnp.asarray([[-3.0, -0.5, 0.5, 3.0], [0.0, 0.0, 0.0, 0.0]]),
        }
    )
    ac = space.apply(oleo, d)
    gv = {k: np.asarray(x) for k, x in space.gear_values(d).items()}
    np.testing.assert_array_equal(
        np.asarray(ac.gear.pin_stroke_ft), 0.8 * STATIONS[None] + 0 * gv[PIN]
    )
    np.testing.assert_allclose(
        np.asarray(ac.gear.pin_diameter_in),
        gv[PIN] * gv["orifice_diameter_in"][:, None],
        rtol=1e-15,
    )
    assert float(ac.gear.pin_diameter_in[2, 0]) == pytest.approx(
        0.4 * float(gv["orifice_diameter_in"][2])
    )
    # the log-sigmoid map per station: u = -3 .. 3 inside [lo_k, hi_k], increasing
    main = gv[PIN][0]
    lo, hi = bounds[0, :, 0], bounds[0, :, 1]
    s = 1.0 / (1.0 + np.exp(-np.array([-3.0, -0.5, 0.5, 3.0])))
    np.testing.assert_allclose(main, np.exp(np.log(lo) + (np.log(hi) - np.log(lo)) * s), rtol=1e-12)
    # the orifice stays open: area pi/4 (d_o^2 - d_pin^2) > 0 over the whole stroke, even at u=+40
    wide = space.design({p: jnp.full((2, 4) if p == PIN else 2, 40.0) for p in space.parameters})
    g = space.apply(oleo, wide).gear
    area = g.compression_orifice_area_ft2(jnp.full(3, 0.8))
    ratio = np.asarray(area) / (np.pi / 4 * np.asarray(g.orifice_diameter_in) ** 2 / 144.0)
    np.testing.assert_allclose(ratio[:2], 1 - 0.9**2, rtol=1e-12)  # main at its max 0.9
    np.testing.assert_allclose(ratio[2], 1 - 0.4**2, rtol=1e-12)  # nose fixed at 0.4
    # design.json's per-group entry: ratios, flags, per-station bounds and the pin in inches
    entry = space.as_dict(d)["main"]
    assert entry["pin_diameter"] == "free" and entry["pin_diameter_bounds_ratio"][3] == [0.3, 0.9]
    assert entry["pin_diameter_ratio"] == approx(main, rel=1e-15)
    assert entry["pin_diameter_in"] == approx(np.asarray(ac.gear.pin_diameter_in)[0], rel=1e-15)
    # a gear that has a pin starts from its own table: the sized aircraft's ratios come back
    again = opt.design_space(ac, pin_stations=4)
    np.testing.assert_allclose(
        np.asarray(again.group_values(again.init())[PIN]), gv[PIN][[0, 2]], rtol=1e-6
    )
    # without a pin, the start is u = 0: the geometric mean of the bounds
    plain = opt.design_space(oleo, pin_stations=3)
    assert np.asarray(plain.start_of(PIN)) == approx(np.full((2, 3), np.sqrt(0.05 * 0.95)))
    # no pin_stations: the space is the three parameters' (the existing sizing unchanged)
    assert opt.design_from_config({}, "pin.toml", oleo)[0].parameters == OLEO


@pytest.mark.parametrize(
    ("design", "words"),
    [
        (
            {"pin_diameter_max_ratio": 0.9},
            r"\[design\] pin_diameter_max_ratio: a key of the metering-pin design; set "
            r"\[design\] pin_stations",
        ),
        (
            {"group": {"main": {"pin_diameter": "fixed"}}},
            r"\[design.group.main\] pin_diameter: a key of the metering-pin design",
        ),
        (
            {"pin_stations": 1},
            r"\[design\] pin_stations = 1: expected 0 or an integer >= 2",
        ),
        (
            {"pin_stations": 4, "pin_diameter_max_ratio": 1.0},
            r"\[design\] pin_diameter_max_ratio = 1.0: expected a number in \(0, 1\)",
        ),
        (
            {"pin_stations": 4, "group": {"nose": {"pin_diameter_ratio": [0.1, 0.2, 0.3]}}},
            r"\[design.group.nose\] pin_diameter_ratio = \[0.1, 0.2, 0.3\]: 3 values; "
            r"pin_stations = 4 needs one per station",
        ),
        (
            {
                "pin_stations": 3,
                "pin_diameter_min_ratio": [0.1, 0.5, 0.2],
                "pin_diameter_max_ratio": 0.4,
            },
            r"\[design.group.main\] pin_diameter_min_ratio: min \[0.1, 0.5, 0.2\] must be below "
            r"max 0.4",
        ),
    ],
)
def test_pin_config_errors_name_the_key(oleo, design, words):
    with pytest.raises(ConfigError, match=words):
        opt.design_from_config({"design": design}, "pin.toml", oleo)


def test_pin_keys_on_linear_gear_fail():
    lin = lj.kolar2003(3000.0)
    with pytest.raises(
        ConfigError, match=r"\[design\] pin_stations = 3: a metering pin is a design of oleo gear"
    ):
        opt.design_from_config({"design": {"pin_stations": 3}}, "lin.toml", lin)
    with pytest.raises(ConfigError, match=r"\[design\] pin_diameter_min_ratio: a key of oleo gear"):
        opt.design_from_config({"design": {"pin_diameter_min_ratio": 0.1}}, "lin.toml", lin)
    with pytest.raises(ValueError, match="the linear gear has no metering pin"):
        opt.design_space(lin, pin_stations=3)


def test_loop_gradient_in_the_pin_matches_finite_differences(oleo):
    """One sgd step moves u by -lr dJ/du (no constraint active), so the step's gradient in the
    pin's u (main and nose, 4 stations each) is read off the new state and compared with central
    differences of the same compiled step's objective (test_optimize_oleo.py's case, objective
    and h). The nose's stroke stays below 2/3 of its 0.8 ft: its last station does nothing
    (linear interpolation between the stations the stroke reaches), a zero the gradient must
    reproduce."""
    space = opt.design_space(
        oleo, pin_stations=4, start={"main": {PIN: MAIN_START}, "nose": {PIN: 0.4}}
    )
    problem, loop = sgd_step_problem(oleo, space)
    lr = SGD_LEARNING_RATE
    state = opt.init_state(problem, loop)
    new, rep = opt.step(problem, loop, state)
    assert float(rep["violation"]["stroke"]) < -0.1  # stroke 0.64 of 0.8 ft: no penalty
    u0 = np.asarray(state.design[PIN])  # flat (P K,): main stations, then the nose
    grad = (u0 - np.asarray(new.design[PIN])).ravel() / lr
    h = 3e-3
    fd = np.zeros(8)
    for j in range(8):
        vals = []
        for sign in (1.0, -1.0):
            x = u0.copy().ravel()
            x[j] += sign * h
            u = {p: state.design[p] for p in OLEO}
            d = space.design({**u, PIN: jnp.asarray(x.reshape(2, 4))})
            _, r = opt.step(problem, loop, eqx.tree_at(lambda s: s.design, state, d))
            vals.append(float(r["objective"]))
        fd[j] = (vals[0] - vals[1]) / (2 * h)
    scale = np.linalg.norm(fd)
    assert scale > 1e-2, fd  # the pin does move the objective
    assert np.all(np.abs(grad - fd) <= 2e-3 * scale), (grad, fd)
    big = np.abs(fd) > 2e-2 * scale
    np.testing.assert_allclose(grad[big], fd[big], rtol=1e-2)
    assert big[:4].sum() >= 2  # the main gear's stations the stroke crosses


DROP_TEST = """
[optimize.drop_test]
gear = "left_main"
min_strut_efficiency = 0.8
sink_rate_ft_s = 10.0
duration_s = 0.2
n_output = 401
"""
"""A drop-test constraint for the tiny run (test_optimize_drop.py tests the constraint itself)."""


def test_pin_optimize_run_outputs(tmp_path):
    """run_optimize on test_optimize_oleo.py's tiny config with `pin_stations = 3` and a drop
    test: design.json and metrics.json give each gear's pin table (stations S k / 2, diameters
    r_k d_o), the baseline's none; history.csv one column per group and station, and the drop
    test's efficiency and constraints; metrics.json's drop test of the selected design is the
    history's at the selected step."""
    import csv
    import json
    import tomllib

    from test_optimize_oleo import CONFIG

    from optimize import cli as _cli

    text = CONFIG.split("[compare]")[0].replace("[design]\n", "[design]\npin_stations = 3\n")
    m = _cli.run_optimize(
        tomllib.loads(text + DROP_TEST), "pin_tiny.toml", tmp_path, progress=False
    )
    d = json.loads((tmp_path / "design.json").read_text())
    assert d["units"]["pin_diameter"] == "d_pin/d_o"
    main = d["groups"]["main"]
    assert main["pin_stations_stroke_fraction"] == [0.0, 0.5, 1.0]
    r = np.asarray(main["pin_diameter_ratio"])
    assert r.shape == (3,) and np.all((r > 0.05) & (r < 0.95))
    assert not np.allclose(r, np.sqrt(0.05 * 0.95))  # it moved from u = 0
    lm = d["gears"]["left_main"]
    assert lm["pin_stroke_ft"] == approx([0.0, 0.4, 0.8], rel=1e-15)
    assert lm["pin_diameter_in"] == approx(r * lm["orifice_diameter_in"], rel=1e-12)
    assert lm["pin_diameter_in"] == approx(main["pin_diameter_in"], rel=1e-15)
    assert lm["baseline_pin_diameter_in"] is None and lm["baseline_pin_stroke_ft"] is None
    assert d["gears"]["right_main"]["pin_diameter_in"] == lm["pin_diameter_in"]  # tied
    assert m["design"]["parameters"] == [*OLEO, PIN]
    assert m["design"]["optimized"]["left_main"] == {
        k: lm[k] for k in (*OLEO, "pin_stroke_ft", "pin_diameter_in")
    }
    header = (tmp_path / "history.csv").read_text().splitlines()[0].split(",")
    for g in ("main", "nose"):
        for k in range(3):
            assert f"{g}_pin_diameter_ratio_{k}" in header
    assert not any(c.startswith("u_") for c in header)
    with open(tmp_path / "history.csv") as f:
        row = list(csv.DictReader(f))[m["optimization"]["selected_step"]]
    drop = m["drop_test"]
    assert drop["gear"] == "left_main" and drop["sink_rate_ft_s"] == 10.0
    assert drop["dropped_weight_lb"] == approx(float(opt.static_load_lb(lj.kolar2003_oleo())[0]))
    eta = drop["optimized"]["strut_efficiency"]
    assert 0.5 < eta < 1.0 and drop["baseline"]["strut_efficiency"] != eta
    assert eta == approx(float(row["drop_strut_efficiency"]), rel=1e-9)
    assert float(row["violation_drop_efficiency"]) == approx(1.0 - eta / 0.8, abs=1e-9)
    stroke = drop["optimized"]["max_stroke_ft"]
    assert float(row["violation_drop_stroke"]) == approx(stroke / 0.8 - 1.0, abs=1e-9)
