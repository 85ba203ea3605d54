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


def test_smooth_converges_at_second_order(case):
    """Error in peak force at widths 8, 4, 2 mm-ish (0.02, 0.01, 0.005 ft) falls ~4x per halving."""
    ac, deck, exact = case
    errs = []
    for width in (0.02, 0.01, 0.005):
        s = SMOOTH.replace(contact_width_ft=width, rtol=1e-9, atol=1e-11)
        sm = lj.landing_loads(ac, TD, deck, s)
        errs.append(rel(sm.peak_force_lb, exact.peak_force_lb))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 1.7), (errs, orders)


def test_default_width_within_1e_3_of_exact(case):
    """Damped gear, moving deck, default width and tolerances: peaks within 1e-3
    (measured ~2e-5)."""
    ac, deck, exact = case
    sm = lj.landing_loads(ac, TD, deck, SMOOTH)
    assert rel(sm.peak_force_lb, exact.peak_force_lb) < 1e-4
    assert rel(sm.peak_stroke_ft, exact.peak_stroke_ft) < 1e-4
    np.testing.assert_allclose(sm.first_contact_s, exact.first_contact_s, atol=1e-5)
    # a damper makes the load jump to c v at touchdown; the exact peak sees it
    assert np.all(exact.peak_force_lb > 0)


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


def _with_gear(ac, k, c):
    import equinox as eqx

    return eqx.tree_at(lambda a: (a.gear.stiffness_lb_ft, a.gear.damping_lb_s_ft), ac, (k, c))


TIGHT = SMOOTH.replace(rtol=1e-10, atol=1e-12)


def test_grad_peak_vs_finite_differences(case):
    """d(peak force of each gear)/d(k, c) by reverse mode vs central differences.

    At tight tolerances (rtol 1e-10) the two agree to ~2e-5; at the default rtol 1e-7 the
    gradient of the discretised solve differs from the true one by up to ~5e-4 (README).
    """
    ac, deck, _ = case
    k0, c0 = ac.gear.stiffness_lb_ft, ac.gear.damping_lb_s_ft

    def objective(k, c):  # mixes every gear's exact and smooth (Boltzmann) peaks
        loads = lj.landing_loads(_with_gear(ac, k, c), TD, deck, TIGHT)
        return jnp.sum(loads.peak_force_lb * jnp.array([1.0, 0.5, 2.0])) + jnp.sum(
            loads.smooth_peak_force_lb * jnp.array([0.3, 1.0, 0.2])
        )

    gk, gc = jax.jit(jax.grad(objective, argnums=(0, 1)))(k0, c0)  # one program: see test_rigid_*
    objective = jax.jit(objective)
    for i in range(3):
        for g, base, step, which in ((gk, k0, 300.0, 0), (gc, c0, 10.0, 1)):
            e = jnp.zeros(3).at[i].set(step)
            args_p = (k0 + e, c0) if which == 0 else (k0, c0 + e)
            args_m = (k0 - e, c0) if which == 0 else (k0, c0 - e)
            fd = (objective(*args_p) - objective(*args_m)) / (2 * step)
            assert float(g[i]) == approx(float(fd), rel=1e-4, abs=1e-8)
