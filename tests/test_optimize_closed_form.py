r"""The optimiser against a closed-form optimum: a one-DOF drop onto a linear spring-damper.

A mass m (lift = weight, so no net gravity) lands at sink speed v on a spring k and damper c
that only push; S is the available stroke. With omega = sqrt(k/m), zeta = c / (2 sqrt(k m)),
omega_d = omega sqrt(1 - zeta^2), the compression is

    delta(t) = (v / omega_d) exp(-zeta omega t) sin(omega_d t),

and F = k delta + c delta_dot > 0 throughout the compression. In tau = omega_d t, with
r = zeta / sqrt(1 - zeta^2):

- the stroke peaks where delta_dot = 0, tan tau_s = 1 / r:  delta_max = (v / omega) g(zeta),
  g = exp(-r tau_s) sin(tau_s) / sqrt(1 - zeta^2);
- F / (m v omega) = exp(-r tau) (A sin tau + B cos tau), A = 1/sqrt(1-zeta^2) - 2 zeta r,
  B = 2 zeta. dF/dt(0) = v (k - c^2/m) is > 0 iff zeta < 1/2; then F peaks at
  tan tau_f = (A - r B) / (B + r A), else at t = 0: F_peak = m v omega h(zeta), h = 2 zeta.

With the stroke limit active, omega = v g / S, so F_peak = (m v^2 / S) g(zeta) h(zeta): the
optimum is the zeta minimising g h, independent of m, v and S. A 1-D minimisation of this
closed form gives zeta* = 0.40397, g h = 0.52060, i.e. the shock-absorber efficiency
eta* = (m v^2 / 2) / (F_peak S) = 1 / (2 g h) = 0.96043 (the energy absorbed at full stroke is
the drop's kinetic energy). Then k* = m (v g / S)^2, c* = 2 zeta* sqrt(k* m). The closed form is
checked below against `scipy.integrate.solve_ivp` of the same ODE.

The aircraft is a single gear at x = y = 0: only heave couples. The optimiser sees the exact
Hermite peak (`peak = "exact"`, differentiable at a unique interior maximum); the smooth
peak in time carries a relative bias of up to T/2 = 5e-4, enough to move this very flat optimum.
"""

import math

import jax.numpy as jnp
import numpy as np
import pytest
from helpers import approx
from scipy.optimize import minimize_scalar

import landing_jax as lj
import optimize as opt

WEIGHT_LB = 10_000.0
SINK_FT_S = 10.0
STROKE_FT = 0.25


def _g_h(z):
    wd = math.sqrt(1 - z * z)
    r = z / wd
    ts = math.atan2(wd, z)
    g = math.exp(-r * ts) * math.sin(ts) / wd
    if z >= 0.5:
        return g, 2 * z
    a, b = 1 / wd - 2 * z * r, 2 * z
    tf = math.atan2(a - r * b, b + r * a)
    return g, math.exp(-r * tf) * (a * math.sin(tf) + b * math.cos(tf))


@pytest.fixture(scope="module")
def truth():
    res = minimize_scalar(
        lambda z: math.prod(_g_h(z)),
        bounds=(0.05, 0.95),
        method="bounded",
        options={"xatol": 1e-12},
    )
    z = res.x
    gh = math.prod(_g_h(z))
    m = WEIGHT_LB / lj.GRAVITY_FT_S2
    k = m * (SINK_FT_S * _g_h(z)[0] / STROKE_FT) ** 2
    return dict(
        zeta=z, gh=gh, force=m * SINK_FT_S**2 * gh / STROKE_FT, k=k, c=2 * z * math.sqrt(k * m), m=m
    )


def test_closed_form_optimum_values(truth):
    # the closed form itself, and the library's copy of it used in reports
    assert truth["zeta"] == approx(0.40397, abs=2e-5)
    assert 1 / (2 * truth["gh"]) == approx(0.96043, abs=2e-5)
    lin = opt.linear_drop_optimum()
    assert lin["damping_ratio"] == approx(truth["zeta"], rel=1e-6)
    assert lin["efficiency"] == approx(1 / (2 * truth["gh"]), rel=1e-9)


def test_closed_form_matches_ode(truth):
    from scipy.integrate import solve_ivp

    for z in (0.2, truth["zeta"], 0.6):
        sol = solve_ivp(
            lambda t, y: [y[1], -y[0] - 2 * z * y[1]],
            [0, 4],
            [0.0, 1.0],
            max_step=1e-3,
            rtol=1e-11,
            atol=1e-12,
        )
        force = sol.y[0] + 2 * z * sol.y[1]  # omega = v = m = 1
        g, h = _g_h(z)
        assert sol.y[0].max() == approx(g, rel=1e-6)
        assert force.max() == approx(h, rel=1e-6)


@pytest.fixture(scope="module")
def single_gear():
    ac = lj.single_gear(WEIGHT_LB, 3e5, 3000.0)
    cases = lj.CaseBatch.stack([(lj.Touchdown(SINK_FT_S), lj.Deck.still())])
    return ac, cases


def _drop_problem(ac, cases, start):
    """The closed-form drop as a sizing problem with every default: one gear, its stroke
    `STROKE_FT`, loads against the weight, from the design `start`."""
    return opt.Problem(
        ac,
        opt.design_space(ac, start=start),
        cases,
        reference_lb=jnp.asarray([WEIGHT_LB]),
        stroke_ft=jnp.asarray([STROKE_FT]),
        sink_ref_ft_s=jnp.asarray(SINK_FT_S),
        settings=lj.SolverSettings(duration_s=0.3),
        objective=opt.ObjectiveSpec(),
        constraints=opt.ConstraintSpec(),
    )


# docs/sizing.md, "Choosing the optimizer" (the L-BFGS closed-form rows, the same loop as
# `python -m optimize.measure closed_form --optimizer lbfgs --start F`), measured 2026-12-21 with
# the projected L-BFGS in s, its diagonal H0 and its noise-relaxed line search
# (optimize/_lbfgs.py): start factor -> (steps, evaluations, selected peak / optimum - 1,
# zeta / zeta* - 1, stroke / S - 1)
MEASURED = {
    10.0: (33, 34, -1.747e-4, 3.15e-6, 1.736e-4),
    0.1: (29, 31, -1.746e-4, 3.15e-6, 1.736e-4),
}


@pytest.mark.parametrize("factor", [10.0, 0.1], ids=["10x_too_stiff", "10x_too_soft"])
def test_default_settings_reach_closed_form_optimum(truth, single_gear, factor):
    """Only the problem stated (the default [design] bounds, objective, constraints and loop:
    L-BFGS on the augmented Lagrangian, stopped on its KKT residual), from a gear 10x too stiff
    (k and c x 10: 25% over the optimal peak, the stroke 68% unused) and 10x too soft (/ 10:
    the stroke overrun 3x): the optimum in peak force and damping ratio, the stroke met to 1e-3,
    and the run stops on first-order optimality, not on its step cap. docs/sizing.md's
    figures for these two runs (MEASURED): steps to 3 and evaluations to 5 of the measured
    counts, peak and zeta to 10x their measured distance from the optimum."""
    ac, cases = single_gear
    start = {
        "gear": {"stiffness_lb_ft": factor * truth["k"], "damping_lb_s_ft": factor * truth["c"]}
    }
    problem = _drop_problem(ac, cases, start)
    loop = opt.LoopSpec(checkpoint_every=0)
    assert loop == opt.LoopSpec(checkpoint_every=0, optimizer="lbfgs")  # the default
    res = opt.run(problem, loop, progress=False)
    assert res.converged and res.stop_reason == "kkt" and res.feasible
    steps, evaluations, peak_off, zeta_off, _ = MEASURED[factor]
    assert abs(res.n_steps - steps) <= 3, res.n_steps
    assert abs(res.history[-1]["evaluations"] - evaluations) <= 5, res.history[-1]["evaluations"]
    first, row = res.history[0], res.history[res.best_step]
    if factor > 1:  # the start is far off: the peak well above the optimum, stroke unused
        assert first["worst_peak_force_lb"][0] > 1.2 * truth["force"]
        assert first["max_stroke_ft"][0] < 0.5 * STROKE_FT
    else:
        assert first["max_stroke_ft"][0] > 2.0 * STROKE_FT
    v = problem.space.group_values(res.design)
    k, c = float(v["stiffness_lb_ft"][0]), float(v["damping_lb_s_ft"][0])
    zeta = c / (2 * math.sqrt(k * truth["m"]))
    assert zeta == approx(truth["zeta"], rel=10 * abs(zeta_off))
    assert row["worst_peak_force_lb"][0] == approx(truth["force"], rel=10 * abs(peak_off))
    assert abs(row["max_stroke_ft"][0] / STROKE_FT - 1) <= 1e-3
    # the stop's own measures, as reported
    assert row["kkt_residual"] <= loop.kkt_tol and row["feasibility"] <= loop.constraint_tol
    # efficiency of the reached design, from its own peak force and stroke
    eta = (
        0.5 * truth["m"] * SINK_FT_S**2 / (row["worst_peak_force_lb"][0] * row["max_stroke_ft"][0])
    )
    assert eta == approx(1 / (2 * truth["gh"]), rel=5e-3)
    # the stroke constraint is active at the optimum: its multiplier is the force's
    # sensitivity to the stroke, dJ/d(delta/S) = J (F_peak ~ 1/S at fixed energy), J = F/W
    assert float(np.max(np.asarray(res.state.multipliers["stroke"]))) == approx(
        truth["force"] / WEIGHT_LB, rel=0.02
    )


def test_outer_loop_adds_the_worst_pool_case(truth):
    """The outer loop (`[optimize.outer]`) on the same drop: trained on one case at 10 ft/s, the
    optimum uses the whole stroke there, so a pool case at 12 ft/s needs 12/10 of it (the linear
    gear's stroke is proportional to the sink speed: delta_max = (v / omega) g(zeta)). The outer
    loop judges the design on the pool, adds its worst case (the 12 ft/s one) in the padded slot,
    and the warm-started re-optimisation reaches the closed-form optimum of 12 ft/s, which meets
    the stroke on every pool case."""
    from optimize import _outer

    ac = lj.single_gear(WEIGHT_LB, 3e5, 3000.0)
    cases = lj.CaseBatch.stack([(lj.Touchdown(SINK_FT_S), lj.Deck.still())])
    sinks = (9.0, 12.0, 11.0, 10.5)
    pool = lj.CaseBatch.stack([(lj.Touchdown(v), lj.Deck.still()) for v in sinks])
    start = {"gear": {"stiffness_lb_ft": truth["k"], "damping_lb_s_ft": truth["c"]}}
    problem = _drop_problem(ac, cases, start)
    settings = problem.settings

    def judge(design):
        loads = lj.batch_loads(problem.space.apply(ac, design), pool, settings, chunk_size=4)
        return np.asarray(loads.peak_stroke_ft)

    loop = opt.LoopSpec(checkpoint_every=0)
    spec = _outer.OuterSpec(rounds=2, add_per_round=1)
    res, rounds, final = _outer.run_outer(problem, loop, spec, pool, judge, progress=False)
    assert [r["round"] for r in rounds] == [0, 1]  # met after one re-optimisation, not two
    first, second = rounds
    assert first["training_cases"] == 1 and second["training_cases"] == 2
    assert first["stop_reason"] == "kkt" and second["stop_reason"] == "kkt"
    # the inner loop alone: the stroke met at 10 ft/s, 12/10 of it used at 12 ft/s
    assert first["pool_worst_stroke_utilisation"] == approx(12.0 / SINK_FT_S, rel=2e-3)
    assert first["pool_cases_over_stroke"] == 3  # 12, 11 and 10.5 ft/s
    assert first["added_pool_cases"] == [1]  # the worst, 12 ft/s
    # ... and after: every pool case within the stroke, the worst one at it
    assert second["pool_cases_over_stroke"] == 0 and second["added_pool_cases"] == []
    assert second["pool_worst_stroke_utilisation"] == approx(1.0, abs=1.5e-3)
    # the design is the closed-form optimum at 12 ft/s: k* ~ v^2, c* ~ v, zeta* unchanged
    v = problem.space.group_values(res.design)
    k, c = float(v["stiffness_lb_ft"][0]), float(v["damping_lb_s_ft"][0])
    assert k == approx(truth["k"] * 1.44, rel=1e-2)
    assert c / (2 * math.sqrt(k * truth["m"])) == approx(truth["zeta"], rel=5e-3)
    # the training set the design was last sized on: the original case and the added one
    np.testing.assert_array_equal(np.asarray(final.cases.touchdown.sink_rate_ft_s), [10.0, 12.0])
    assert final.case_weight is None
    assert [r["round"] for r in res.history] == [0] * first["steps"] + [1] * second["steps"]
