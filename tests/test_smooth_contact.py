"""Smooth contact: second-order convergence to exact, accuracy at the default width, the
differentiable peak's gap, gradients against finite differences."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import EXACT, SMOOTH, approx, damped, moving_deck, rel

import landing_jax as lj

TD = lj.Touchdown.from_degrees(20.0, pitch_deg=4.0, roll_deg=-1.5)


@pytest.fixture(scope="module")
def case(kolar):
    ac = damped(kolar)
    deck = moving_deck()
    return ac, deck, lj.landing_loads(ac, TD, deck, EXACT)


def test_default_width_within_1e_3_of_exact(case):
    """Damped gear, moving deck, default width and tolerances: peaks within 1e-3
    (measured ~2e-5)."""
    ac, deck, exact = case
    sm = lj.landing_loads(ac, TD, deck, SMOOTH)
    assert rel(sm.peak_force_lb, exact.peak_force_lb) < 1e-4
    assert rel(sm.peak_stroke_ft, exact.peak_stroke_ft) < 1e-4
    np.testing.assert_allclose(sm.first_contact_s, exact.first_contact_s, atol=1e-5)


def _heavily_damped_gear():
    """One gear under the CG, k = 3e5 lbf/ft, c = 2e4 lbf s/ft, at 24.6 ft/s: c^2 > k m, so
    the load F = c z' + k z falls from the first instant (dF/dt(0) = v (k - c^2/m) < 0) and
    its peak is the damper's jump at touchdown, c v = 492,000 lbf at t = 0 (closed form). The
    shapes of test_closed_forms' (exact) and test_smooth_peak_gap's (smooth) single gear."""
    from helpers import single_gear_aircraft

    ac, c, v = single_gear_aircraft(c=20_000.0), 20_000.0, 24.6
    assert c**2 > 300_000.0 * float(ac.mass_slug)
    return ac, lj.Touchdown(v), c * v


def test_damper_jump_at_touchdown_is_c_v():
    """docs/accuracy.md, "The smooth contact law": a damper makes the load jump to c v at
    touchdown; exact mode's peak is that jump, c v at t = 0, to rounding."""
    ac, td, jump = _heavily_damped_gear()
    exact = lj.landing_loads(ac, td, None, EXACT)
    assert float(exact.peak_force_lb[0]) == approx(jump, rel=1e-12)
    assert float(exact.time_of_peak_force_s[0]) == 0.0


# measured (commit of this test) on the heavily damped gear: the reported smooth peak over the
# closed-form jump c v, at the default width and at half of it
DAMPER_JUMP_LAW = {1e-3: -1.284e-3, 5e-4: -6.44e-4}
"""The smooth law's own peak of the damper's jump, relative to c v, by width: smooth mode at
rtol 1e-11 (measured -1.2838e-3 and -6.442e-4)."""


def test_smooth_peak_of_a_damper_jump_is_the_laws_own():
    """docs/accuracy.md, "The smooth contact law": a heavily damped gear's peak is the damper's
    jump c v at touchdown (exact mode: test_damper_jump_at_touchdown_is_c_v). The smooth law's
    force S(delta) (k delta + c delta') peaks just below it, by -1.3e-3 of c v at eps = 1e-3 ft
    and -6.4e-4 at 5e-4 ft (smooth mode at rtol 1e-11, `DAMPER_JUMP_LAW`), and at the default
    tolerances the reported peak is that: -1.30e-3 and -6.48e-4 measured. Until 2026-12-21 it
    was +4.6e-3 and +9.1e-3 above c v: a step straddled the edge where the switch's 81-us ramp
    (2 eps / v) ends, and its cubic Hermite maximiser overshot; steps now end at the switch's
    edges (`_smooth_solve._switch_edge_cap`)."""
    ac, td, jump = _heavily_damped_gear()
    for width, law in DAMPER_JUMP_LAW.items():
        smooth = lj.landing_loads(ac, td, None, SMOOTH.replace(contact_width_ft=width))
        peak = float(smooth.peak_force_lb[0]) / jump - 1
        assert peak == approx(law, rel=0.05), width


def test_smooth_peak_gap(case):
    """Boltzmann-weighted peak: within T/2 of the exact peak (T = temperature * peak), and
    O(T^2) for an interior peak: the undamped single gear's sine-shaped load."""
    from helpers import single_gear_aircraft

    ac, deck, _ = case
    temperature = SMOOTH.smooth_peak_temperature
    sm = lj.landing_loads(ac, TD, deck, SMOOTH)
    gap = np.asarray(sm.smooth_peak_force_lb) / np.asarray(sm.peak_force_lb) - 1
    assert np.all(np.abs(gap) <= 0.5 * temperature)
    one = lj.landing_loads(single_gear_aircraft(), lj.Touchdown(24.6), None, SMOOTH)
    gap1 = float(one.smooth_peak_force_lb[0] / one.peak_force_lb[0] - 1)
    assert abs(gap1) < 10 * temperature**2


FLOAT32 = SMOOTH.replace(rtol=1e-5, atol=1e-7)
# measured (commit of this test): smooth float32 at rtol 1e-5 / atol 1e-7 against float64 exact
# on this module's case, gears (left_main, right_main, nose); float64 smooth at the same
# tolerances is 2.7e-5, 2.0e-4, 1.2e-4 off (the tolerance's error, not float32's)
FLOAT32_ERRORS = {
    "peak_force_lb": [4.9e-6, 1.6e-4, 3.7e-5],
    "peak_stroke_ft": [6.7e-5, 1.5e-4, 3.5e-5],
}


def test_float32_smooth_agrees_with_float64_exact(case):
    """docs/accuracy.md, "float32": smooth mode in float32 at rtol 1e-5 / atol 1e-7 on this
    module's damped moving-deck landing gives peak loads and strokes within 10x the measured
    FLOAT32_ERRORS (per gear) of float64 exact. Solved in this process with x64 switched off
    for the call (the aircraft, touchdown and deck built inside, so every leaf is float32)."""
    _, _, exact = case
    with jax.enable_x64(False):
        ac = damped(lj.kolar2003())
        td = lj.Touchdown.from_degrees(20.0, pitch_deg=4.0, roll_deg=-1.5)
        loads = lj.landing_loads(ac, td, moving_deck(), FLOAT32)
        got = {f: np.asarray(getattr(loads, f)) for f in FLOAT32_ERRORS}
    for f, measured in FLOAT32_ERRORS.items():
        assert got[f].dtype == np.float32, f
        err = np.abs(got[f].astype(float) / np.asarray(getattr(exact, f)) - 1)
        print(f, err)
        assert np.all(err < 10 * np.asarray(measured)), (f, err)


# measured (commit 668ac24) on the worked example's still-deck landing over 0.3 s (helpers'
# damped paper aircraft, RM -> LM -> N touchdown): float32 smooth at FLOAT32's tolerances
# against float64 exact, gears (left_main, right_main, nose)
FLOAT32_WORKED_EXAMPLE_ERRORS = {
    "peak_force_lb": [9.3e-6, 1.5e-6, 1.3e-5],
    "peak_stroke_ft": [1.2e-6, 4.6e-7, 3.1e-5],
}


def test_float32_on_the_worked_example(case):
    """docs/accuracy.md, "float32", the worked example's still deck: float32 smooth within 10x
    the measured FLOAT32_WORKED_EXAMPLE_ERRORS of float64 exact. The float32 solve is
    test_float32_smooth_agrees_with_float64_exact's program (a still deck is a sinusoid of zero
    amplitude), the float64 exact one this module's."""
    from helpers import rm_lm_n_touchdown

    ac = damped(lj.kolar2003())
    exact = lj.landing_loads(ac, rm_lm_n_touchdown(), None, EXACT)
    with jax.enable_x64(False):
        loads = lj.landing_loads(
            damped(lj.kolar2003()), rm_lm_n_touchdown(), lj.Deck.still(), FLOAT32
        )
        got = {f: np.asarray(getattr(loads, f)) for f in FLOAT32_WORKED_EXAMPLE_ERRORS}
    for f, measured in FLOAT32_WORKED_EXAMPLE_ERRORS.items():
        assert got[f].dtype == np.float32, f
        err = np.abs(got[f].astype(float) / np.asarray(getattr(exact, f)) - 1)
        assert np.all(err < 10 * np.asarray(measured)), (f, err)


def _with_gear(ac, k, c):
    import equinox as eqx

    return eqx.tree_at(lambda a: (a.gear.stiffness_lb_ft, a.gear.damping_lb_s_ft), ac, (k, c))


TIGHT = SMOOTH.replace(rtol=1e-10, atol=1e-12)


def test_grad_peak_vs_finite_differences(case):
    """d(peak force of each gear)/d(k, c) by reverse mode vs central differences.

    At tight tolerances (rtol 1e-10) the two agree to 2.0e-5 of each peak's largest derivative;
    at the default rtol 1e-7 the gradient of the discretised solve differs from the true one by
    up to 2.4e-3 (docs/accuracy.md, "Gradients"; measured by `python -m
    landing_jax.experiments.gradient_accuracy`, not here: a program of its own).
    """
    ac, deck, _ = case
    k0, c0 = ac.gear.stiffness_lb_ft, ac.gear.damping_lb_s_ft

    def objective(k, c):  # mixes every gear's exact and smooth (Boltzmann) peaks
        # throw=False and the status returned: a traced `throw` puts eqx.error_if's host
        # callbacks into the program, which JAX's persistent cache does not store
        loads = lj.landing_loads(_with_gear(ac, k, c), TD, deck, TIGHT, throw=False)
        value = jnp.sum(loads.peak_force_lb * jnp.array([1.0, 0.5, 2.0])) + jnp.sum(
            loads.smooth_peak_force_lb * jnp.array([0.3, 1.0, 0.2])
        )
        return value, loads.status

    # one program: see test_rigid_*
    (gk, gc), status = jax.jit(jax.grad(objective, argnums=(0, 1), has_aux=True))(k0, c0)
    assert int(status) == lj.Status.ok
    objective = jax.jit(objective)

    def value(*args):
        v, status = objective(*args)
        assert int(status) == lj.Status.ok
        return v

    for i in range(3):
        for g, base, step, which in ((gk, k0, 300.0, 0), (gc, c0, 10.0, 1)):
            e = jnp.zeros(3).at[i].set(step)
            args_p = (k0 + e, c0) if which == 0 else (k0, c0 + e)
            args_m = (k0 - e, c0) if which == 0 else (k0, c0 - e)
            fd = (value(*args_p) - value(*args_m)) / (2 * step)
            assert float(g[i]) == approx(float(fd), rel=1e-4, abs=1e-8)
