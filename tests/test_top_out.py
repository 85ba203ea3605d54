"""The oleo strut's top-out (landing_jax/_top_out.py) against NACA Report 1154's drop test: the
strut rigid at full extension until the force across it exceeds the air pre-load (break-out),
then the two-mass strut on its tyre. The reference is written here from the report's model:
phase 1 in closed form (the whole dropped mass on the linear tyre), phase 2 by SciPy's DOP853 at
rtol 1e-12, with its own air-spring and orifice formulas."""

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import landing_jax as lj

G = 32.174
f64 = lambda v: jnp.asarray(v, dtype=float)
PATM = 14.696
# dropped weight, unsprung weight (lbf); pre-charge (psia), volume (in^3), area (in^2),
# orifices (in), C_d, n, oil (slug/ft^3), tyre (lbf/ft), stroke (ft): the kolar2003_oleo main
W, W_U, P0, V0, AREA, D_C, D_R, C_D, N, RHO, K_T, STROKE = (
    6050.0, 150.0, 250.0, 180.0, 15.0, 0.75, 0.5, 0.8, 1.1, 1.65, 2.0e5, 0.8
)  # fmt: skip
DURATION_S = 0.2  # past the maximum stroke (~0.15 s), before the strut returns to top-out


def drop_rig():
    """One oleo gear under the CG (heave only), lift = weight, no friction, undamped tyre."""
    gear = lj.OleoGear(
        air_precharge_psi=f64([P0]),
        air_volume_in3=f64([V0]),
        piston_area_in2=f64([AREA]),
        orifice_diameter_in=f64([D_C]),
        rebound_orifice_diameter_in=f64([D_R]),
        discharge_coefficient=f64([C_D]),
        polytropic_exponent=f64([N]),
        oil_density_slug_ft3=f64([RHO]),
        seal_friction_lb=f64([0.0]),
        stroke_ft=f64([STROKE]),
        unsprung_weight_lb=f64([W_U]),
        tyre=lj.LinearTyre(f64([K_T])),
    )
    return lj.Aircraft(
        f64(W), f64(1.0), f64(1.0), f64(1.0), f64([0.0]), f64([0.0]), gear, ("main",)
    )


def naca_1154_drop(sink_ft_s):
    """(break-out time, peak tyre force, maximum stroke) of the rigid-until-break-out drop.

    Phase 1, strut rigid: m x_ddot = W - L - k_t x with L = W, so x = v/w sin(w t), w^2 = k_t/m.
    The unsprung mass moves with the airframe: m_u x_ddot = W_u + F_s - F_t, so the strut
    carries F_s = F_t (1 - W_u / W) - W_u, and breaks out when F_s reaches the pre-load
    (p0 - p_atm) A. Phase 2: m_s z_ddot = -W_u - F_s, m_u u_ddot = W_u + F_s - k_t u,
    F_s = p0 A (V0 / (V0 - A s))^n - p_atm A + rho A^3 / (2 (C_d A_o)^2) s_dot |s_dot|."""
    m, m_u = W / G, W_U / G
    a, v0 = AREA / 144, V0 / 1728
    orifice = lambda d: C_D * np.pi / 4 * (d / 12) ** 2
    k_c, k_r = (RHO * a**3 / (2 * orifice(d) ** 2) for d in (D_C, D_R))
    w = np.sqrt(K_T / m)
    breaks_at = ((P0 - PATM) * 144 * a + W_U) / (1 - W_U / W)
    t_b = np.arcsin(breaks_at * w / (K_T * sink_ft_s)) / w
    x_b, v_b = sink_ft_s / w * np.sin(w * t_b), sink_ft_s * np.cos(w * t_b)

    def rhs(t, x):
        s, s_dot = x[0] - x[1], x[2] - x[3]
        f_s = P0 * 144 * a * (v0 / (v0 - a * s)) ** N - PATM * 144 * a
        f_s += (k_c if s_dot > 0 else k_r) * s_dot * abs(s_dot)
        return [x[2], x[3], (-W_U - f_s) / (m - m_u), (W_U + f_s - K_T * max(x[1], 0.0)) / m_u]

    sol = solve_ivp(
        rhs, (t_b, DURATION_S), [x_b, x_b, v_b, v_b], "DOP853", rtol=1e-12, atol=1e-14,
        dense_output=True,
    )  # fmt: skip
    x = sol.sol(np.linspace(t_b, DURATION_S, 400_001))
    assert np.min(x[0] - x[1]) > -1e-12  # the strut stays off its top-out in the window
    return t_b, K_T * np.max(x[1]), np.max(x[0] - x[1])


SETTINGS = lj.SolverSettings(duration_s=DURATION_S, max_steps=8192, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("sink_ft_s", [6.0, 10.0])
def test_exact_mode_breaks_out_as_naca_1154(sink_ft_s):
    """Exact mode locates the break-out as an event (the top-out pull reaching 0) and matches
    the reference: measured 4e-10 in peak tyre force and 1e-11 in stroke at 6-10 ft/s; the
    penalty stop this replaced (2e6 lbf/ft, the strut starting stretched) was 5.3 % low in
    peak tyre force at 6 ft/s, 1.2 % at 10."""
    t_b, tyre, stroke = naca_1154_drop(sink_ft_s)
    exact = SETTINGS.replace(contact="exact", n_output=5)
    traj = lj.simulate(drop_rig(), lj.Touchdown(sink_rate_ft_s=sink_ft_s), None, exact)
    events = np.asarray(traj.contact_change_s)
    assert np.isfinite(events).sum() == 1  # the break-out, nothing else in the window
    np.testing.assert_allclose(events[0], t_b, rtol=1e-8)
    np.testing.assert_allclose(float(traj.loads.peak_force_lb[0]), tyre, rtol=1e-8)
    np.testing.assert_allclose(float(traj.loads.peak_stroke_ft[0]), stroke, rtol=1e-8)
    # before break-out the strut does not move: the grid's first point is t = 0
    np.testing.assert_allclose(np.asarray(traj.stroke_ft)[0], 0.0, atol=1e-15)


@pytest.mark.parametrize("sink_ft_s", [6.0, 10.0])
def test_smooth_mode_breaks_out_within_the_switch_error(sink_ft_s):
    """Smooth mode (eps = 1e-3 ft: the tyre's contact switch, and the pull's force band
    eps k_t = 200 lbf): measured 3.1e-5 (6 ft/s) and 3.0e-6 (10 ft/s) in peak tyre force,
    7.7e-6 and 2.0e-6 in stroke, against the same reference."""
    _, tyre, stroke = naca_1154_drop(sink_ft_s)
    loads = lj.landing_loads(drop_rig(), lj.Touchdown(sink_rate_ft_s=sink_ft_s), None, SETTINGS)
    np.testing.assert_allclose(float(loads.peak_force_lb[0]), tyre, rtol=1e-4)
    np.testing.assert_allclose(float(loads.peak_stroke_ft[0]), stroke, rtol=3e-5)


def test_pull_solve_is_the_complementarity_solution():
    """`_top_out.solve_pulls` against the complementarity problem solved by enumerating the
    pulling sets, for mobilities like the struts' (negative definite, off-diagonal row sums
    3e-2 of the diagonal on the paper's aircraft, here up to ~0.3): lambda <= 0; a pulling
    strut meets its target, (A lambda)_i = r_i; a free one would not go past it,
    (A lambda - r)_i >= 0 (r = target - s_ddot(0)). With every strut locked (no projection)
    it is the plain linear solve."""
    import itertools

    from landing_jax import _top_out

    rng = np.random.default_rng(0)
    for _ in range(20):
        b = rng.normal(size=(3, 3))
        a = -(np.diag(rng.uniform(2.0, 5.0, 3)) + 0.3 * (b @ b.T) / 3)  # A < 0, strongly diagonal
        r = rng.normal(scale=3.0, size=3)  # residual: target - s_ddot(0)
        locked = _top_out.solve_pulls(jnp.asarray(a), jnp.asarray(r), lambda i, x: x)
        np.testing.assert_allclose(np.asarray(locked), np.linalg.solve(a, r), rtol=1e-9)
        # exact LCP: lambda_S = A_SS^-1 r_S on the pulling set S, 0 elsewhere, lambda_S <= 0
        # and the others' s_ddot - target = (A lambda - r)_i >= 0 (they would not extend)
        want = None
        for mask in itertools.product([False, True], repeat=3):
            s = np.asarray(mask)
            lam = np.zeros(3)
            if s.any():
                lam[s] = np.linalg.solve(a[np.ix_(s, s)], r[s])
            gap = a @ lam - r
            if np.all(lam[s] <= 1e-12) and np.all(gap[~s] >= -1e-12):
                want = lam
        got = _top_out.solve_pulls(jnp.asarray(a), jnp.asarray(r), lambda i, x: jnp.minimum(x, 0.0))
        np.testing.assert_allclose(np.asarray(got), want, atol=1e-9 * np.abs(r).max())
