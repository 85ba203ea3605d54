"""Design variables, objectives and constraints on their own (no ODE solves: fast)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import approx

import landing_jax as lj
import optimize as opt
from optimize import _constraints, _objective


def _loads(peak, smooth=None, stroke=None, nz=None):
    peak = jnp.asarray(peak, float)
    n, g = peak.shape
    z = jnp.zeros((n, g))
    return lj.Loads(
        peak_force_lb=peak,
        time_of_peak_force_s=z,
        smooth_peak_force_lb=peak if smooth is None else jnp.asarray(smooth, float),
        peak_stroke_ft=z if stroke is None else jnp.asarray(stroke, float),
        first_contact_s=z,
        peak_load_factor=jnp.zeros(n) if nz is None else jnp.asarray(nz),
        n_steps=jnp.zeros(n, int),
        gear_names=tuple(f"g{i}" for i in range(g)),
    )


def test_default_bounds_are_one_table_for_the_api_and_the_config(kolar):
    """Bounds left out take the same defaults in `design_space` and in `[design]`:
    stiffness [1e4, 1e7] lbf/ft, damping [10, 1e6] lbf s/ft, for every group."""
    from optimize import _config

    want = [[[1e4, 1e7]] * 2, [[10.0, 1e6]] * 2]  # (parameter, group, (lo, hi))
    api = opt.design_space(kolar)
    config, _ = _config.design_from_config({}, "t.toml", kolar)
    for space in (api, config):
        assert space.parameters == ("stiffness_lb_ft", "damping_lb_s_ft")
        assert [np.asarray(b).tolist() for b in space.bounds] == want


def test_design_bounds_tying_and_fixed(kolar):
    space = opt.design_space(
        kolar,
        bounds={
            "stiffness_lb_ft": (2e4, 1e6),
            "damping": {"main": (100.0, 1e5), "nose": (50.0, 5e4)},
        },
        free={"nose": {"damping": False}},
        start={"nose": {"damping_lb_s_ft": 0.0}},
    )
    assert space.parameters == ("stiffness_lb_ft", "damping_lb_s_ft")  # LinearGear's order
    assert space.group_names == ("main", "nose") and space.gear_group == (0, 0, 1)
    np.testing.assert_array_equal(space.bounds_of("damping"), [[100.0, 1e5], [50.0, 5e4]])
    d0 = space.init()
    assert d0.names == space.parameters
    v = space.group_values(d0)
    k, c = v["stiffness_lb_ft"], v["damping_lb_s_ft"]
    np.testing.assert_allclose(k, [3e5, 3e5], rtol=1e-12)  # the aircraft's values
    assert float(c[1]) == 0.0  # fixed: kept exactly, even outside the bounds
    assert float(c[0]) == approx(100.0, rel=1e-5)  # free: 0 clipped into [100, 1e5]
    for u in (-50.0, 50.0):  # any unconstrained iterate is physical
        d = space.design({"stiffness": jnp.full(2, u), "damping": jnp.full(2, u)})
        v = space.group_values(d)
        k, c = np.asarray(v["stiffness_lb_ft"]), v["damping_lb_s_ft"]
        assert np.all((k >= 2e4 * (1 - 1e-12)) & (k <= 1e6 * (1 + 1e-12)))
        assert 100.0 * (1 - 1e-12) <= float(c[0]) <= 1e5 * (1 + 1e-12) and float(c[1]) == 0.0
    design = opt.Design(
        {"stiffness_lb_ft": jnp.asarray([0.3, -0.2]), "damping_lb_s_ft": jnp.asarray([0.1, 0.0])}
    )
    ac = space.apply(kolar, design)
    kg = np.asarray(ac.gear.stiffness_lb_ft)
    assert kg[0] == kg[1] != kg[2]  # the main pair tied
    np.testing.assert_array_equal(kg, np.asarray(space.gear_values(design)["stiffness_lb_ft"]))
    # the map is log-sigmoid: d log k / du = (log hi - log lo) s (1 - s)
    f = lambda u: jnp.log(
        space.group_values(space.design({"stiffness": u, "damping": jnp.zeros(2)}))[
            "stiffness_lb_ft"
        ][0]
    )
    u0 = jnp.asarray([0.3, 0.0])
    s = jax.nn.sigmoid(0.3)
    assert float(jax.grad(f)(u0)[0]) == approx(np.log(1e6 / 2e4) * s * (1 - s), rel=1e-12)
    # a fixed parameter gets no gradient
    g = jax.grad(
        lambda dc: jnp.sum(
            space.group_values(space.design({"stiffness": u0, "damping": dc}))["damping_lb_s_ft"]
        )
    )(jnp.zeros(2))
    assert float(g[1]) == 0.0 and float(g[0]) > 0
    # parameters of another gear law are refused by name
    with pytest.raises(ValueError, match=r"air_precharge_psi.*a parameter of oleo gear"):
        opt.design_space(kolar, bounds={"air_precharge_psi": (20.0, 300.0)})


def test_static_load_share(kolar):
    a, b, w = 12.2867, 1.6167, 13_700.0
    f = opt.static_load_lb(kolar)
    np.testing.assert_allclose(f, [w * a / (2 * (a + b))] * 2 + [w * b / (a + b)], rtol=1e-10)


def test_objectives():
    rng = np.random.default_rng(0)
    peak = rng.uniform(1.0, 3.0, (16, 3))
    ref = jnp.asarray([1.0, 2.0, 0.5])
    loads = _loads(peak)
    r = peak / np.asarray(ref)
    t = 0.05
    j = float(_objective.objective(loads, ref, opt.ObjectiveSpec("max", t)))
    assert r.max() <= j <= r.max() + t * np.log(r.size)
    per_case = t * np.log(np.sum(np.exp(r / t), axis=1))
    assert float(_objective.objective(loads, ref, opt.ObjectiveSpec("mean", t))) == approx(
        per_case.mean()
    )
    top4 = np.sort(per_case)[-4:].mean()  # alpha = 0.75 of 16 cases: the 4 worst
    cvar = float(_objective.objective(loads, ref, opt.ObjectiveSpec("cvar", t, 0.75)))
    assert cvar == approx(top4, rel=1e-12)
    ex = float(_objective.exact_objective(loads, ref, opt.ObjectiveSpec("cvar", t, 0.75)))
    assert ex == approx(np.sort(r.max(axis=1))[-4:].mean(), rel=1e-12)
    # temperature -> 0 gives the hard worst case
    j0 = float(_objective.objective(loads, ref, opt.ObjectiveSpec("max", 1e-6)))
    assert j0 == approx(r.max(), abs=1e-5)
    # the smooth worst case's gradient is a softmax: weights sum to 1 / ref
    g = jax.grad(lambda p: _objective.objective(_loads(p), ref, opt.ObjectiveSpec("max", t)))(
        jnp.asarray(peak)
    )
    np.testing.assert_allclose(float(jnp.sum(g * ref)), 1.0, rtol=1e-12)
    with pytest.raises(ValueError, match="objective"):
        opt.ObjectiveSpec("worst")


def test_augmented_lagrangian_terms():
    stroke = jnp.asarray([[0.5, 0.9], [1.1, 0.2]])
    spec = opt.ConstraintSpec(max_load_factor=5.0)
    loads = _loads(np.ones((2, 2)), stroke=stroke, nz=[4.0, 6.0])
    vals = _constraints.constraint_values(loads, jnp.asarray([1.0, 1.0]), spec, 1.0, 1.0)
    np.testing.assert_allclose(vals["stroke"], [[-0.5, -0.1], [0.1, -0.8]])
    np.testing.assert_allclose(vals["load_factor"], [-0.2, 0.2])
    lam = _constraints.init_multipliers(vals)
    mu = 10.0
    # lam = 0: psi = mu/2 * max(0, g)^2
    p = float(_constraints.penalty(vals, lam, mu))
    assert p == approx(mu / 2 * (0.1**2 + 0.2**2))
    lam = _constraints.update_multipliers(vals, lam, mu)
    np.testing.assert_allclose(lam["stroke"], [[0, 0], [1.0, 0]])
    np.testing.assert_allclose(lam["load_factor"], [0, 2.0])
    # d psi / d g = max(0, lam + mu g): the multiplier estimate
    grad = jax.grad(lambda v: _constraints.penalty(v, lam, mu))(vals)
    np.testing.assert_allclose(
        grad["stroke"], np.maximum(0, np.asarray(lam["stroke"]) + mu * np.asarray(vals["stroke"]))
    )
    assert {k: float(v) for k, v in _constraints.worst_violation(vals).items()} == approx(
        {"stroke": 0.1, "load_factor": 0.2}
    )


def test_case_weights_leave_unused_slots_out():
    """The outer loop's padded batch: with weights (1 used, 0 unused) every objective and its
    exact twin equal the unweighted one on the used cases alone, an unused slot gets no
    gradient, and its constraints read -1 (no multiplier, no penalty)."""
    rng = np.random.default_rng(1)
    peak = rng.uniform(1.0, 3.0, (12, 3))
    peak[[3, 7, 8]] *= 10.0  # unused slots with the largest loads: they must not count
    w = np.ones(12)
    w[[3, 7, 8]] = 0.0
    used = w > 0
    ref = jnp.asarray([1.0, 2.0, 0.5])
    for spec in (
        opt.ObjectiveSpec("max", 0.05),
        opt.ObjectiveSpec("mean", 0.05),
        opt.ObjectiveSpec("cvar", 0.05, 0.75),  # 9 used: the ceil(0.25 x 9) = 3 worst
    ):
        for f in (_objective.objective, _objective.exact_objective):
            weighted = float(f(_loads(peak), ref, spec, jnp.asarray(w)))
            assert weighted == approx(float(f(_loads(peak[used]), ref, spec)), rel=1e-12)
        g = jax.grad(lambda p: _objective.objective(_loads(p), ref, spec, jnp.asarray(w)))(
            jnp.asarray(peak)
        )
        assert np.all(np.asarray(g)[~used] == 0.0) and np.all(np.isfinite(np.asarray(g)))
    stroke = jnp.asarray([[0.5, 1.2], [1.1, 0.2]])
    loads = _loads(np.ones((2, 2)), stroke=stroke)
    spec = opt.ConstraintSpec()
    vals = _constraints.constraint_values(
        loads, jnp.asarray([1.0, 1.0]), spec, 1.0, 1.0, case_weight=jnp.asarray([0.0, 1.0])
    )
    np.testing.assert_allclose(vals["stroke"], [[-1.0, -1.0], [0.1, -0.8]])
    lam0 = _constraints.init_multipliers(vals)
    assert float(_constraints.penalty(vals, lam0, 10.0)) == approx(10.0 / 2 * 0.1**2)
    lam = _constraints.update_multipliers(vals, lam0, 10.0)
    np.testing.assert_allclose(lam["stroke"], [[0.0, 0.0], [1.0, 0.0]])


def test_stroke_margin():
    """stroke_margin m: g = delta / (S (1 - m)) - 1, so delta = S (1 - m) is the boundary."""
    stroke = jnp.asarray([[0.76, 0.8], [0.72, 0.4]])
    loads = _loads(np.ones((2, 2)), stroke=stroke)
    s = jnp.asarray([0.8, 0.8])
    vals = _constraints.constraint_values(
        loads, s, opt.ConstraintSpec(stroke_margin=0.05), 1.0, 1.0
    )
    np.testing.assert_allclose(vals["stroke"], np.asarray(stroke) / 0.76 - 1.0, rtol=1e-12)
    assert float(vals["stroke"][0, 0]) == approx(0.0, abs=1e-15)
    plain = _constraints.constraint_values(loads, s, opt.ConstraintSpec(), 1.0, 1.0)
    np.testing.assert_array_equal(plain["stroke"], np.asarray(stroke) / 0.8 - 1.0)
    for m in (-0.1, 1.0):
        with pytest.raises(ValueError, match="stroke_margin"):
            opt.ConstraintSpec(stroke_margin=m)


def test_rebound_speed():
    from types import SimpleNamespace

    t = jnp.linspace(0.0, 1.0, 11)
    # case 0: touches at 0.25 s, then rises at up to 3 ft/s; case 1: never up after contact
    zdot = jnp.stack([jnp.where(t > 0.5, -3.0 * t, 5.0), jnp.full(11, 2.0)])
    q_dot = jnp.stack([zdot, jnp.zeros((2, 11)), jnp.zeros((2, 11))], axis=-1)
    traj = SimpleNamespace(
        time_s=t,
        q_dot=q_dot,
        loads=SimpleNamespace(first_contact_s=jnp.asarray([[0.25, 0.3], [0.1, jnp.inf]])),
    )
    v = _constraints.rebound_speed_ft_s(traj)
    np.testing.assert_allclose(v, [3.0, -2.0])
    spec = opt.ConstraintSpec(max_rebound_ft_s=1.0)
    assert spec.names == ("stroke", "rebound") and spec.needs_trajectory


def test_lbfgs_direction_is_the_newton_step_on_a_quadratic():
    """On f = x.A x / 2 with n A-conjugate pairs (s_i, y_i = A s_i) in memory, the two-loop
    recursion returns -A^-1 g, the Newton step (BFGS's quadratic termination, N&W sec. 6.1);
    with no pairs, steepest descent -g."""
    from optimize._lbfgs import lbfgs_direction

    rng = np.random.default_rng(0)
    m = rng.normal(size=(4, 4))
    a = m @ m.T + 4 * np.eye(4)
    _, vecs = np.linalg.eigh(a)
    s = np.zeros((6, 4))
    s[2:] = 0.3 * vecs.T  # A-conjugate (orthogonal eigenvectors), the oldest rows unused
    y = s @ a
    g = rng.normal(size=4)
    np.testing.assert_allclose(lbfgs_direction(g, s, y, 4), -np.linalg.solve(a, g), rtol=1e-10)
    np.testing.assert_array_equal(lbfgs_direction(g, s, y, 0), -g)


def test_lbfgs_initial_scaling_is_each_variables_inverse_curvature():
    """On a separable quadratic, A = diag(a), every pair has y = A s, so the diagonal H0 is
    1 / a exactly, whatever the steps: a scalar gamma I would give every variable the newest
    pair's s.y / y.y instead. A variable with no positive curvature in memory takes gamma, and
    none strays beyond DIAGONAL_RANGE of it."""
    from optimize._lbfgs import DIAGONAL_RANGE, initial_scaling

    a = np.array([300.0, 1.0, 0.05])  # a spread below DIAGONAL_RANGE: no clipping
    rng = np.random.default_rng(1)
    s = np.zeros((5, 3))
    s[2:] = rng.normal(size=(3, 3)) * [1e-3, 0.1, 0.5]
    np.testing.assert_allclose(initial_scaling(s, s * a, 3), 1.0 / a, rtol=1e-12)
    np.testing.assert_array_equal(initial_scaling(s, s * a, 0), np.ones(3))

    def gamma(y):
        return float(s[-1] @ y[-1]) / float(y[-1] @ y[-1])

    y_bad = s * a * [1.0, 1.0, -1.0]  # no positive curvature along the third variable
    assert initial_scaling(s, y_bad, 3)[2] == gamma(y_bad)
    y_wide = s * [1e9, 1.0, 1.0]
    wide = initial_scaling(s, y_wide, 3)
    assert wide.min() >= gamma(y_wide) / DIAGONAL_RANGE * (1 - 1e-12)
    assert wide.max() <= gamma(y_wide) * DIAGONAL_RANGE * (1 + 1e-12)


def _host_state(u, memory_size, multipliers=None):
    """An `OptState` at unconstrained design `u` (one parameter "x"), an empty L-BFGS memory of
    `memory_size` pairs, penalty 10 and no step taken: the start of the host-side L-BFGS tests
    below, which evaluate with a function of their own instead of a `Problem`."""
    from optimize._design import Design
    from optimize._state import Memory, OptState

    n = int(np.size(u))
    return OptState(
        design=Design({"x": jnp.asarray(u)}),
        opt_state=Memory(
            jnp.zeros((memory_size, n)), jnp.zeros((memory_size, n)), jnp.asarray(0, jnp.int32)
        ),
        multipliers={} if multipliers is None else multipliers,
        penalty=jnp.asarray(10.0),
        step=jnp.asarray(0, jnp.int32),
        feasibility=jnp.asarray(np.inf),
        step_size=jnp.asarray(0.0),
        evaluations=jnp.asarray(0, jnp.int32),
    )


def test_lbfgs_reaches_a_bound_and_leaves_one():
    """The projected L-BFGS works in s = sigmoid(u), so a parameter can sit on a bound and leave
    it: on f = sum (s - c)^2 / 2 with c = (-0.5, 0.3, 1.7), the box's minimiser is s = (S_MIN,
    0.3, 1 - S_MIN). The second parameter starts on its lower bound with the gradient pushing it
    in. The run reaches the projected gradient 2e-6 (the residual of `_problem.kkt_residual`
    clips to [0, 1]: a parameter held at S_MIN = 1e-6 counts S_MIN) in a few steps, with the
    first and last parameters exactly on their bounds. In u, the same residual needs
    u -> -13 (s < 2e-6), where ds/du = 2e-6: steps in u stall on the way."""
    from optimize._design import S_MIN
    from optimize._lbfgs import lbfgs_advance, to_s
    from optimize._state import flat

    c = np.array([-0.5, 0.3, 1.7])

    def ev(state, design=None):
        d = state.design if design is None else design
        s = to_s(flat(d))
        g_s = s - c
        kkt = float(np.max(np.abs(s - np.clip(s - g_s, 0.0, 1.0))))
        report = {"kkt_residual": kkt, "feasibility": 0.0, "status": np.zeros(1, int)}
        g_u = g_s * s * (1 - s)
        return 0.5 * float(np.sum(g_s**2)), g_u, None, {}, report

    s0 = np.array([0.6, S_MIN, 0.5])
    state = _host_state(np.log(s0) - np.log1p(-s0), 10)
    loop = opt.LoopSpec(kkt_tol=2e-6)
    cur = ev(state)
    for _ in range(15):
        if cur[4]["kkt_residual"] <= loop.kkt_tol:
            break
        state, cur = lbfgs_advance(loop, ev, state, cur)
    s = to_s(flat(state.design))
    assert cur[4]["kkt_residual"] <= loop.kkt_tol, (int(state.step), s)
    assert int(state.step) <= 10
    assert s[0] == approx(S_MIN, rel=1e-9) and s[2] == approx(1 - S_MIN, rel=1e-12)
    assert s[1] == approx(0.3, abs=2e-6)


def test_line_search_accepts_a_step_below_the_noise_of_l_a():
    """On a stiff quadratic f = C (s - c)^2 / 2 (C = 3.4e3, as along the steepest descent of the
    pinned oleo sizing), 1.5e-6 from its minimum (gradient 5e-3), the best step gains g^2 / 2C =
    3.7e-9. Every evaluation away from the start reads eps = 1.2e-8 high (the measured noise of
    L_A). The plain sufficient decrease then finds no step in 10 trials; relaxed by 2 eps it
    takes the minimiser's neighbourhood, which the exact gradient's curvature test confirms
    (the backtracking reaches t ~ 1/C from t = 1 in a few trials: bisection would need 12)."""
    from optimize._design import logit
    from optimize._lbfgs import _weak_wolfe, grad_s, to_s
    from optimize._state import flat

    curv, c, eps = 3.4e3, 0.5, 1.2e-8
    s0 = np.array([c + 1.5e-6])

    def ev(state, design=None):
        d = state.design if design is None else design
        s = to_s(flat(d))
        value = 0.5 * curv * float((s[0] - c) ** 2) + (0.0 if design is None else eps)
        g_u = curv * (s - c) * s * (1 - s)
        return value, g_u, None, {}, {"status": np.zeros(1, int)}

    state = _host_state(logit(s0), 2)
    value, g_u, *_ = ev(state)
    x = to_s(flat(state.design))
    g = grad_s(g_u, x)
    assert g[0] == approx(5.1e-3, rel=1e-2)
    n, found, _ = _weak_wolfe(ev, state, x, value, g, -g, 1.0, 10, noise=0.0)
    assert found is None and n == 10
    n, found, _ = _weak_wolfe(ev, state, x, value, g, -g, 1.0, 10, noise=eps)
    assert found is not None and n <= 6
    t, xt = found[0], found[1]
    assert t == approx(1.0 / curv, rel=0.5) and abs(xt[0] - c) < 0.5 * abs(s0[0] - c)


def test_lbfgs_updates_the_multipliers_after_max_inner_steps():
    """On a problem whose inner residual never reaches the inner tolerance (a kink, here a
    residual reported as 0.5), the multipliers are updated anyway once `max_inner` inner steps
    have run since the last update: lam <- max(0, lam + mu g), mu unchanged, at the same point
    (step size 0). Before the cap, a line-search step (the multipliers as they were)."""
    from optimize._lbfgs import lbfgs_advance
    from optimize._state import flat

    def ev(state, design=None):
        d = state.design if design is None else design
        x = flat(d)
        report = {"kkt_residual": 0.5, "feasibility": 0.1, "status": np.zeros(1, int)}
        return float(x @ x), 2 * x, None, {"stroke": jnp.asarray([0.1])}, report

    state = _host_state(np.array([0.5, -0.5]), 10, {"stroke": jnp.zeros(1)})
    loop = opt.LoopSpec(max_inner=3)
    before, _ = lbfgs_advance(loop, ev, state, ev(state), inner_steps=2)
    assert float(before.step_size) > 0 and float(before.multipliers["stroke"][0]) == 0.0
    after, _ = lbfgs_advance(loop, ev, state, ev(state), inner_steps=3)
    assert float(after.step_size) == 0.0 and float(after.penalty) == 10.0
    assert float(after.multipliers["stroke"][0]) == approx(1.0, rel=1e-12)  # 0 + 10 x 0.1
    np.testing.assert_array_equal(flat(after.design), flat(state.design))


def test_kkt_residual_projects_onto_the_bounds(kolar):
    """|| s - clip(s - dL/ds, 0, 1) ||_inf, s = sigmoid(u): interior, the full |dL/ds|; at a
    bound, zero for a gradient pushing out and the room left for one pushing in; a fixed
    parameter never counts."""
    from optimize._problem import kkt_residual

    space = opt.design_space(kolar, free={"nose": {"damping": False}})
    u = {"stiffness_lb_ft": jnp.asarray([0.0, 0.0]), "damping_lb_s_ft": jnp.asarray([-30.0, 0.0])}
    design = space.design(u)
    s_c = float(jax.nn.sigmoid(-30.0))  # 9.4e-14: the main damper at its lower bound

    def res(gk, gc):
        grad = space.design(
            {"stiffness_lb_ft": jnp.asarray(gk), "damping_lb_s_ft": jnp.asarray(gc)}
        )
        return float(kkt_residual(space, design, grad))

    # interior (s = 1/2, ds/du = 1/4): dL/ds = 4 dL/du
    assert res([0.01, -0.02], [0.0, 0.0]) == approx(0.08, rel=1e-12)
    # the main damper at its lower bound: pushing out (dL/du > 0) counts 0, inward it counts
    assert res([0.0, 0.0], [1.0, 0.0]) == approx(s_c, rel=1e-6)
    assert res([0.0, 0.0], [-1e-20, 0.0]) == approx(1e-20 / (s_c * (1 - s_c)), rel=1e-9)
    # the nose damper is fixed: its gradient never counts
    assert res([0.0, 0.0], [0.0, 5.0]) == 0.0


def test_patience_is_opt_in():
    """The patience stop only with `patience` set: the best feasible exact objective improved
    by no more than tol over the last `patience` steps; infeasible rows do not count."""
    from optimize._loop import _stalled

    rows = [
        {"exact_objective": v, "violation_stroke": g}
        for v, g in [(2.0, 0.0), (1.5, 0.0), (1.5, 0.0), (1.0, 0.5), (1.5, 0.0)]
    ]
    assert not _stalled(rows, opt.LoopSpec())
    assert _stalled(rows, opt.LoopSpec(optimizer="adam", patience=3, tol=1e-5))
    assert not _stalled(rows, opt.LoopSpec(optimizer="adam", patience=4, tol=1e-5))
    with pytest.raises(ValueError, match="patience"):
        opt.LoopSpec(patience=0)
