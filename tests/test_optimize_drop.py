"""The drop-test constraint of sizing (`[optimize.drop_test]`, optimize/_drop.py): the strut
efficiency against closed forms on written-out histories, against the drop test's own analysis
(landing_jax/experiments/drop_test.py) on one solved drop, its gradient against central finite
differences, the wiring into the problem's constraints, and the config's errors.

One rig, one sink rate and one solver setting: the module compiles `simulate` once and the
constraint's value and gradient once."""

from types import SimpleNamespace

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import landing_jax as lj
import optimize as opt
from landing_jax.experiments import drop_test as dt
from landing_jax.io.schema import ConfigError
from optimize import _config as cfg
from optimize import _drop

WEIGHT_LB = 6050.0  # drop_test_oleo.toml's dropped weight
SINK_FT_S = 12.0  # the preset's main strokes 0.75 of its 0.8 ft: no bottoming
SETTINGS = lj.SolverSettings(
    duration_s=0.15, rtol=1e-7, atol=1e-9, max_steps=4096, n_output=1201, checkpoints=4096
)
"""drop_test_oleo.toml's tolerances and 1.25e-4 s grid, over the compression (max stroke at
~0.12 s)."""


def history(s, f):
    """A written-out one-gear history: stroke s (ft) and strut force f (lbf) per sample."""
    col = lambda x: jnp.asarray(x, float)[:, None]
    return SimpleNamespace(stroke_ft=col(s), strut_force_lb=col(f))


def test_strut_efficiency_closed_forms():
    """eta = W / (F_max s_max) to the sample of maximum stroke: a linear spring F = k s gives
    1/2 exactly (the trapezoids integrate a force linear in s without error), a constant force
    1; what follows the maximum stroke (the rebound, a later spike) takes no part."""
    t = np.linspace(0.0, 1.0, 201)  # the maximum at the middle sample
    s = 0.8 * np.sin(np.pi * t)
    k = 5.0e4
    eta, s_max, truncated = _drop.strut_efficiency(history(s, k * s))
    assert float(s_max) == 0.8 and not bool(truncated)
    assert abs(float(eta) - 0.5) < 1e-12
    spike = np.where(t > 0.7, 1e7, k * s)  # after the maximum: neither in W nor in F_max
    assert abs(float(_drop.strut_efficiency(history(s, spike))[0]) - 0.5) < 1e-12
    rigid = _drop.strut_efficiency(history(0.0 * s, 1e3 * s))  # never leaves top-out
    assert float(rigid[0]) == 0.0 and float(rigid[1]) == 0.0
    assert float(jax.grad(lambda x: _drop.strut_efficiency(history(0.0 * s, x * s))[0])(1.0)) == 0
    flat = np.full_like(s, 3.0e4)
    assert abs(float(_drop.strut_efficiency(history(s, flat))[0]) - 1.0) < 1e-12
    # still compressing at the end of the run: flagged, and refused on the host
    terms = {"drop_status": 0, "drop_truncated": _drop.strut_efficiency(history(t, k * t))[2]}
    with pytest.raises(lj.FailedCasesError, match=r"duration_s = 0.2 s\): .*raise duration_s"):
        _drop.check_drop(terms, 0.2, "at step 3")
    _drop.check_drop(dict(terms, drop_truncated=False), 0.2, "at step 3")  # passes


@pytest.fixture(scope="module")
def rig():
    """The preset's left main on the rig, its design space and the DropTest at 12 ft/s."""
    aircraft = lj.kolar2003_oleo()
    space = opt.design_space(aircraft, pin_stations=4, start={"main": {"pin_diameter": 0.3}})
    drop = _drop.DropTest(
        aircraft=_drop.rig_aircraft(aircraft, "left_main", WEIGHT_LB),
        space=_drop.rig_space(space, aircraft, "left_main"),
        touchdown=lj.Touchdown(SINK_FT_S),
        settings=SETTINGS,
        spec=_drop.DropTestSpec("left_main", 0.85, 0.02),
    )
    return aircraft, space, drop


def eta_by_simulate(drop, design):
    """(eta_s, s_max, trajectory) of `design`'s drop by the library's `simulate` (compiled once
    for every design of the module: the same shapes) and `strut_efficiency` on its output."""
    sized = drop.space.apply(drop.aircraft, design)
    traj = lj.simulate(sized, drop.touchdown, None, SETTINGS)
    eta, s_max, truncated = _drop.strut_efficiency(traj)
    assert not bool(truncated)
    return float(eta), float(s_max), traj


@pytest.fixture(scope="module")
def value_and_grad(rig):
    """eta_s and its gradient in u by reverse mode, with `drop_terms` as the aux (one program)."""
    aircraft, space, drop = rig

    def eta(d):
        terms = _drop.drop_terms(drop, d)
        return terms["drop_strut_efficiency"], terms

    return eqx.filter_jit(jax.value_and_grad(eta, has_aux=True))(space.init())


def test_the_constraint_is_the_drop_tests_efficiency(rig, value_and_grad):
    """On one solved drop of the pinned strut, `strut_efficiency` and the drop test's analysis
    (`analyse_drop`: numpy trapezoids of F_s over s to the max-stroke sample) agree to rounding,
    and `drop_terms` gives g = 1 - eta / 0.85 and s_max / (0.98 S) - 1 from them."""
    aircraft, space, drop = rig
    design = space.init()
    sized = drop.space.apply(drop.aircraft, design)
    assert sized.n_gears == 1 and float(sized.gear_x_ft[0]) == 0.0
    assert float(sized.gear.pin_diameter_in[0, 1]) == pytest.approx(0.3 * 0.75, rel=1e-12)
    eta, s_max, traj = eta_by_simulate(drop, design)
    _, m = dt.analyse_drop(SimpleNamespace(aircraft=sized), traj, SINK_FT_S)
    assert abs(eta - m["strut_efficiency"]) < 1e-12
    assert s_max == m["max_stroke_ft"] and 0.6 < s_max < 0.78  # not bottomed
    assert 0.7 < eta < 0.95
    (value, terms), _ = value_and_grad
    assert abs(float(value) - eta) < 1e-9
    g = terms["constraints"]
    assert float(g["drop_efficiency"][0]) == pytest.approx(1.0 - eta / 0.85, abs=1e-9)
    assert float(g["drop_stroke"][0]) == pytest.approx(s_max / 0.784 - 1.0, abs=1e-9)
    assert int(terms["drop_status"]) == 0 and not bool(terms["drop_truncated"])


def test_efficiency_gradient_matches_finite_differences(rig, value_and_grad):
    """d eta / du by reverse mode (the index of the maximum stroke held: s_dot = 0 there)
    against central differences of `simulate`'s efficiency, in the main's orifice, pre-charge
    and the pin's middle stations: all to 2 %."""
    aircraft, space, drop = rig
    design = space.init()
    _, grad = value_and_grad
    h = 1e-3
    for name, j in (
        ("orifice_diameter_in", 0),
        ("air_precharge_psi", 0),
        ("pin_diameter_ratio", 1),
        ("pin_diameter_ratio", 2),
    ):
        vals = []
        for sign in (1.0, -1.0):
            u = dict(design.as_mapping())
            x = np.array(u[name])
            x[j] += sign * h
            u[name] = jnp.asarray(x)
            vals.append(eta_by_simulate(drop, space.design(u))[0])
        fd = (vals[0] - vals[1]) / (2 * h)
        g = float(grad[name][j])
        assert abs(fd) > 1e-3, (name, j, fd)  # each moves the efficiency
        assert g == pytest.approx(fd, rel=2e-2), (name, j, g, fd)
    assert float(grad["air_volume"][1]) == 0.0  # the nose's: not on the rig


def test_the_problem_carries_the_drop_constraints(rig):
    """A Problem with a drop test has `drop_efficiency` and `drop_stroke` beside `stroke` (one
    value each) and reports the drop's efficiency (shapes only: nothing compiles)."""
    aircraft, space, drop = rig
    cases = lj.CaseBatch(
        jax.tree.map(lambda x: x[None], lj.Touchdown(SINK_FT_S)),
        jax.tree.map(lambda x: x[None], lj.Deck.still()),
    )
    problem = opt.Problem(
        aircraft=aircraft,
        space=space,
        cases=cases,
        reference_lb=jnp.ones(3),
        stroke_ft=jnp.full(3, 0.8),
        sink_ref_ft_s=jnp.asarray(SINK_FT_S),
        settings=SETTINGS,
        objective=opt.ObjectiveSpec(),
        constraints=opt.ConstraintSpec(),
        drop_test=drop,
    )
    out = jax.eval_shape(opt.evaluate_terms, problem, space.init())
    assert set(out["constraints"]) == {"stroke", "drop_efficiency", "drop_stroke"}
    assert out["constraints"]["drop_efficiency"].shape == (1,)
    assert out["drop_strut_efficiency"].shape == ()
    assert set(out["violation"]) == set(out["constraints"])


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ({"min_strut_efficiency": 0.85}, r"\[optimize.drop_test\] gear: missing"),
        ({"gear": "left_main"}, r"\[optimize.drop_test\] min_strut_efficiency: missing"),
        ({"gear": "left_main", "min_strut_efficiency": 1.2}, r"min_strut_efficiency = 1.2"),
        ({"gear": "left_main", "min_strut_efficiency": 0.8, "weigth_lb": 1.0}, r"weigth_lb"),
    ],
)
def test_drop_test_config_errors_name_the_key(table, words):
    with pytest.raises(ConfigError, match=words):
        cfg.optimize_options({"optimize": {"heldout_seed": 2, "drop_test": table}}, "d.toml")


def test_drop_test_gear_errors_name_the_key():
    o = cfg.optimize_options(
        {
            "optimize": {
                "heldout_seed": 2,
                "drop_test": {"gear": "tail", "min_strut_efficiency": 0.85},
            }
        },
        "d.toml",
    )
    oleo = lj.kolar2003_oleo()
    space = opt.design_space(oleo)
    with pytest.raises(ConfigError, match=r"gear = 'tail': no such gear; gears are left_main"):
        cfg.drop_test_from_options(o["drop_test"], "d.toml", oleo, space, 24.6)
    lin = lj.kolar2003(3000.0)
    o["drop_test"]["gear"] = "nose"
    with pytest.raises(ConfigError, match=r"gear = 'nose': the drop test needs oleo gear"):
        cfg.drop_test_from_options(o["drop_test"], "d.toml", lin, opt.design_space(lin), 24.6)
    # the defaults: the gear's static share of the weight, the training sink rate, [optimize]'s
    # stroke margin
    drop = cfg.drop_test_from_options(o["drop_test"], "d.toml", oleo, space, 24.6)
    share = float(opt.static_load_lb(oleo)[oleo.gear_index("nose")])
    assert float(drop.aircraft.weight_lb) == share and 1500.0 < share < 1700.0
    assert float(drop.touchdown.sink_rate_ft_s) == 24.6 and drop.spec.stroke_margin == 0.0
