"""Rigid-body kinematics: `SolverSettings(kinematics="rigid")`.

Checked against independent truth:
- the linear (paper's) kinematics, to which "rigid" must reduce at second order in the angles
  when the gear heights are zero;
- energy conservation of an undamped, large-attitude rigid landing (exact contact);
- an independent Newton-Euler model written here in numpy: quaternion attitude, body rates,
  Euler's equations with the yaw constraint torque as a Lagrange multiplier, wheel forces normal
  to the deck at the wheel points, integrated by scipy's DOP853 at rtol 1e-12 with contact events.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import DURATION_S, approx, damped, moving_deck, rel
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

import landing_jax as lj
from landing_jax._aircraft import GRAVITY_FT_S2
from landing_jax.io.config import simulation_from_config
from landing_jax.io.schema import ConfigError

EXACT_LINEAR = lj.SolverSettings(contact="exact", duration_s=DURATION_S)
EXACT_RIGID = EXACT_LINEAR.replace(kinematics="rigid")
# rtol 1e-10: the finite differences need a quiet solver (as tests/test_sensitivity.py)
SMOOTH_RIGID = lj.SolverSettings(
    contact="smooth", duration_s=DURATION_S, kinematics="rigid", rtol=1e-10, atol=1e-12
)


def tall(aircraft, height_ft=5.0, nose_rake_deg=0.0, ixz=0.0):
    """`aircraft` with every contact point `height_ft` below the CG, the nose strut raked."""
    g = aircraft.n_gears
    rake = jnp.zeros(g).at[aircraft.gear_index("nose")].set(np.deg2rad(nose_rake_deg))
    return eqx.tree_at(
        lambda a: (a.gear_height_ft, a.strut_rake_rad, a.ixz_slug_ft2),
        aircraft,
        (jnp.full(g, float(height_ft)), rake, jnp.asarray(float(ixz))),
    )


# --- 1. reduces to the linear kinematics at second order -----------------------------------


def test_rigid_vector_field_matches_linear_to_second_order(kolar):
    """Heights zero, all gears pushing: strokes, stroke rates and accelerations at attitude,
    heave and rates scaled by s differ from the linear ones by O(s^2) relative (the first-order
    terms agree exactly), so (relative difference) / s^2 tends to a constant."""
    ac = damped(kolar)
    td = lj.Touchdown.from_degrees(24.6, 3.0, 2.0)
    base = jnp.array([0.5, np.deg2rad(6.0), np.deg2rad(-2.0), 20.0, 1.5, -2.0])
    lin = lj.Landing.build(ac, td, lj.Deck.still())
    rig = lj.Landing.build(ac, td, lj.Deck.still(), EXACT_RIGID)
    pushing = jnp.ones(3, bool)
    lin, rig = (
        eqx.tree_at(lambda L: L.stroke_datum_ft, x.with_active(pushing), jnp.asarray(0.0))
        for x in (lin, rig)
    )
    diffs = []
    for s in (0.2, 0.1, 0.05):
        y = base * s
        a = (*lin.strokes(0.0, y), lin.vector_field(0.0, y)[3:])
        b = (*rig.strokes(0.0, y), rig.vector_field(0.0, y)[3:])
        d = [
            np.max(np.abs(np.asarray(u) - np.asarray(v))) / np.max(np.abs(np.asarray(u)))
            for u, v in zip(a, b)
        ]
        diffs.append(np.array(d) / s**2)
    diffs = np.array(diffs)
    assert np.all(diffs > 1e-4)  # the rigid terms are there
    # measured: 4.3e-3, 8.3e-3, 1.6e-2 (strokes, rates, accelerations), constant to 2e-4
    np.testing.assert_allclose(diffs[0], diffs[2], rtol=2e-3)
    np.testing.assert_allclose(diffs[1], diffs[2], rtol=1e-3)


def test_rigid_landing_matches_linear_to_second_order(kolar):
    """Heights zero, the whole touchdown (sink rate and attitude) scaled by s: the linear
    landing scales exactly with s, the rigid one departs from it by O(s^2) (peak loads and
    strokes, exact contact)."""
    ac = damped(kolar)
    out = {}
    for s in (1.0, 0.5, 0.25):
        td = lj.Touchdown.from_degrees(24.6 * s, 3.0 * s, 2.0 * s)
        lin = lj.simulate(ac, td, None, EXACT_LINEAR).loads
        rig = lj.simulate(ac, td, None, EXACT_RIGID).loads
        out[s] = (
            np.asarray(lin.peak_force_lb),
            np.asarray(rig.peak_force_lb),
            np.asarray(lin.peak_stroke_ft),
            np.asarray(rig.peak_stroke_ft),
        )
    # the linear model is homogeneous of degree 1 in the touchdown
    np.testing.assert_allclose(out[0.5][0], 0.5 * out[1.0][0], rtol=1e-7)
    for j in (0, 2):  # forces, strokes: relative difference / s^2 constant
        e = {s: np.max(np.abs(out[s][j + 1] / out[s][j] - 1)) / s**2 for s in out}
        # measured: 0.0167 (forces, nose), 0.0173 (strokes) at every scale, to 0.3 %
        assert e[0.25] > 1e-3, (j, e)
        assert e[0.5] / e[0.25] == approx(1.0, abs=0.01), (j, e)
        assert e[1.0] / e[0.25] == approx(1.0, abs=0.02), (j, e)


# --- 2. energy -------------------------------------------------------------------------------


def test_energy_conserved_undamped_large_attitude(kolar):
    """Undamped, lift = weight, still deck, 10 deg pitch, 5 deg roll, contact points 5 ft below
    the CG, raked nose strut, I_xz != 0: T(q, q_dot) + sum 1/2 k delta^2 constant to 1e-8."""
    ac = tall(kolar, 5.0, nose_rake_deg=8.0, ixz=1500.0)
    td = lj.Touchdown.from_degrees(24.6, 10.0, 5.0)
    traj = lj.simulate(ac, td, None, EXACT_RIGID)
    landing = lj.Landing.build(ac, td, lj.Deck.still(), EXACT_RIGID)
    y = jnp.concatenate([traj.q, traj.q_dot], axis=1)
    # one compiled program (an eager vmap compiles each of its ~100 operations on its own)
    energy = jax.jit(jax.vmap(lambda t, y, a: landing.with_active(a).energy_ft_lb(t, y)))(
        traj.time_s, y, traj.in_contact
    )
    e0 = 0.5 * float(ac.mass_slug) * 24.6**2
    assert np.asarray(traj.in_contact).any(axis=0).sum() >= 2  # two or three gears took part
    assert float(np.max(np.asarray(traj.loads.peak_force_lb))) > 1e5
    # docs/rigid-kinematics.md: "conserves energy to 2e-11" (measured 2e-11); ~10x
    assert np.max(np.abs(np.asarray(energy) / e0 - 1.0)) < 2e-10
    # and the attitude really is large
    assert np.max(np.abs(np.asarray(traj.q[:, 1]))) > np.deg2rad(9.0)


# --- 3. independent Newton-Euler model -------------------------------------------------------


def _quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _quat_matrix(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def newton_euler_peaks(ac, td, duration_s):
    """Peak strut force and stroke of each gear, still deck, by Newton-Euler (numpy/scipy).

    State: CG heave z, z_dot; attitude quaternion (body to world, world z down); body rates w.
    m z_ddot = sum of vertical wheel forces + m g (1 - lift); I w_dot + w x I w = tau + lam a,
    where lam a (a = x_body x e_y, the axis about which the yaw-free attitude cannot turn) is
    the constraint torque that keeps the heading, lam chosen so d/dt (a . w_world) = 0.
    Strut: wheel point r_i - delta u_i on the deck plane; strut force k delta + c delta_dot;
    deck reaction normal (vertical), of magnitude f / (R u_i)_z, at the wheel point.
    """
    f = lambda v: np.asarray(v, float)
    m, lift = float(ac.mass_slug), float(ac.lift_ratio)
    ixz = float(ac.ixz_slug_ft2)
    inertia = np.array(
        [
            [float(ac.ixx_slug_ft2), 0, -ixz],
            [0, float(ac.iyy_slug_ft2), 0],
            [-ixz, 0, float(ac.izz_slug_ft2)],
        ]
    )
    inv = np.linalg.inv(inertia)
    r = np.stack([f(ac.gear_x_ft), f(ac.gear_y_ft), f(ac.gear_height_ft)], axis=1)
    u = np.stack(
        [np.tan(f(ac.strut_rake_rad)), np.tan(f(ac.strut_cant_rad)), np.ones(ac.n_gears)], axis=1
    )
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    k, c = f(ac.gear.stiffness_lb_ft), f(ac.gear.damping_lb_s_ft)
    ez, ey = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    th, ph = float(td.pitch_rad), float(td.roll_rad)
    quat0 = _quat_mul(
        [np.cos(th / 2), 0, np.sin(th / 2), 0], [np.cos(ph / 2), np.sin(ph / 2), 0, 0]
    )
    deck_z = np.max((r @ _quat_matrix(quat0).T)[:, 2]) + float(td.gap_ft)

    def struts(s):
        z, zd, q, w = s[0], s[1], s[2:6], s[6:9]
        rot = _quat_matrix(q)
        p = r @ rot.T + z * ez
        ru = u @ rot.T
        b = ru[:, 2]
        delta = (p[:, 2] - deck_z) / b
        v = zd * ez + np.cross(w, r) @ rot.T
        du = np.cross(w, u) @ rot.T
        rate = (v[:, 2] - delta * du[:, 2]) / b
        return rot, p, ru, b, delta, k * delta + c * rate

    def rhs(t, s, active):
        z, q, w = s[0], s[2:6], s[6:9]
        rot, p, ru, b, delta, force = struts(s)
        normal = np.where(active, force, 0.0) / b
        wheel_force = -normal[:, None] * ez  # up
        arm = p - delta[:, None] * ru - z * ez
        tau = rot.T @ np.sum(np.cross(arm, wheel_force), axis=0)
        zdd = np.sum(wheel_force[:, 2]) / m + GRAVITY_FT_S2 * (1.0 - lift)
        gyro = tau - np.cross(w, inertia @ w)
        xb = rot[:, 0]
        a_w = np.cross(xb, ey)
        a_b = rot.T @ a_w
        w_w = rot @ w
        a_dot = np.cross(np.cross(w_w, xb), ey)
        lam = -(a_b @ inv @ gyro + w_w @ a_dot) / (a_b @ inv @ a_b)
        w_dot = inv @ (gyro + lam * a_b)
        q_dot = 0.5 * _quat_mul(q / np.linalg.norm(q), np.concatenate([[0.0], w]))
        return np.concatenate([[s[1], zdd], q_dot, w_dot])

    def indicator(i):
        return lambda t, s, active: min(struts(s)[4][i], struts(s)[5][i] / k[i])

    w0 = np.array(
        [
            float(td.roll_rate_rad_s),
            float(td.pitch_rate_rad_s) * np.cos(ph),
            -float(td.pitch_rate_rad_s) * np.sin(ph),
        ]
    )
    s = np.concatenate([[0.0, float(td.sink_rate_ft_s)], quat0, w0])
    delta0 = struts(s)[4]
    active = delta0 > -1e-12
    t, peak_f, peak_s = 0.0, np.zeros(ac.n_gears), np.full(ac.n_gears, -np.inf)
    while t < duration_s:
        events = []
        for i in range(ac.n_gears):
            ev = indicator(i)
            ev.terminal, ev.direction = True, (-1.0 if active[i] else 1.0)
            events.append(ev)
        sol = solve_ivp(
            rhs,
            (t, duration_s),
            s,
            method="DOP853",
            rtol=1e-12,
            atol=1e-12,
            events=events,
            dense_output=True,
            args=(active,),
        )
        t_end = sol.t[-1]
        grid = np.linspace(t, t_end, 2001)
        for i in range(ac.n_gears):
            for j, sign in ((5, active[i]), (4, True)):  # force (if pushing), stroke
                if not sign:
                    continue
                vals = np.array([struts(sol.sol(tt))[j][i] for tt in grid])
                n = int(np.argmax(vals))
                lo, hi = grid[max(n - 1, 0)], grid[min(n + 1, len(grid) - 1)]
                best = vals[n]
                if hi > lo:
                    res = minimize_scalar(
                        lambda tt: -struts(sol.sol(tt))[j][i],
                        bounds=(lo, hi),
                        method="bounded",
                        options=dict(xatol=1e-12),
                    )
                    best = max(best, -res.fun)
                if j == 5:
                    peak_f[i] = max(peak_f[i], best)
                else:
                    peak_s[i] = max(peak_s[i], best)
        if sol.status != 1:
            break
        i = int(np.argmin([te[0] if len(te) else np.inf for te in sol.t_events]))
        t, s = sol.t_events[i][0], sol.y_events[i][0]
        active = active.copy()
        active[i] = ~active[i]
    return peak_f, peak_s


def test_rigid_peaks_match_independent_newton_euler(kolar):
    """Rolled, pitched touchdown (3 deg, 2 deg, 24.6 ft/s) with the contact points 5 ft below
    the CG, a raked nose strut and I_xz != 0: peak strut loads and strokes agree to 2e-8."""
    ac = tall(damped(kolar), 5.0, nose_rake_deg=8.0, ixz=1500.0)
    td = lj.Touchdown.from_degrees(24.6, 3.0, 2.0)
    loads = lj.simulate(ac, td, None, EXACT_RIGID).loads
    peak_f, peak_s = newton_euler_peaks(ac, td, DURATION_S)
    assert np.all(peak_f > 1e4)  # all three gears pushed
    # docs/rigid-kinematics.md: "the same peak loads and strokes to 2e-9" (measured 1.6e-9 and
    # 1.8e-9); ~10x
    assert rel(loads.peak_force_lb, peak_f) < 2e-8
    assert rel(loads.peak_stroke_ft, peak_s) < 2e-8
    # and the rigid kinematics matter here: the linear model's nose load is 66 % high
    lin = lj.simulate(ac, td, None, EXACT_LINEAR).loads
    assert rel(lin.peak_force_lb, peak_f) > 0.3


# --- 4. smooth contact, moving deck, batches, gradients, configs ------------------------------


def test_rigid_smooth_batch_gradient_moving_deck(kolar):
    """The gradient of a smooth-contact rigid batch's peak loads (still and moving deck) to the
    gear height against central finite differences. (Smooth rigid batch against exact rigid
    solves, on a still deck and on a moving deck where every gear touches, is
    test_claims.py::test_rigid_smooth_batch_matches_exact_with_every_gear_down; on this moving
    deck the nose never touches.)"""
    ac = tall(damped(kolar), 5.0)
    td = lj.Touchdown.from_degrees(24.6, 3.0, 2.0)
    decks = (lj.Deck.still(), moving_deck())
    cases = lj.CaseBatch.stack([(td, d) for d in decks])

    def objective(h):
        a = eqx.tree_at(lambda x: x.gear_height_ft, ac, jnp.full(3, h))
        # the peak of the continuous solution (envelope theorem); the Boltzmann smooth peak
        # of the right main here has twin maxima and its window switches at the 0.3 lbf level
        return jnp.sum(lj.batch_loads(a, cases, SMOOTH_RIGID).peak_force_lb)

    grad = jax.grad(objective)(5.0)
    step = 1e-3
    fd = (objective(5.0 + step) - objective(5.0 - step)) / (2 * step)
    assert np.isfinite(grad) and abs(float(fd)) > 10.0
    assert float(grad) == approx(float(fd), rel=1e-4)


def test_rigid_config_keys():
    raw = {
        "aircraft": {"preset": "kolar2003", "izz_slug_ft2": 30_000.0, "ixz_slug_ft2": 800.0},
        "gear": {
            "nose": {"height_ft": 4.5, "strut_rake_deg": 6.0},
            "left_main": {"height_ft": 5.0},
            "right_main": {"height_ft": 5.0},
        },
        "solver": {"kinematics": "rigid"},
    }
    sim = simulation_from_config(raw, "cfg.toml")
    ac = sim.aircraft
    assert sim.settings.kinematics == "rigid"
    np.testing.assert_allclose(ac.gear_height_ft, [5.0, 5.0, 4.5])
    np.testing.assert_allclose(ac.strut_rake_rad, [0.0, 0.0, np.deg2rad(6.0)])
    assert float(ac.izz_slug_ft2) == 30_000.0 and float(ac.ixz_slug_ft2) == 800.0
    default = simulation_from_config({"aircraft": {"preset": "kolar2003"}}, "cfg.toml")
    assert default.settings.kinematics == "linear"
    assert default.resolved["gear"]["nose"]["height_ft"] == 0.0
    assert default.resolved["aircraft"]["izz_slug_ft2"] == 24_200.0
    assert jax.tree.structure(default.aircraft) == jax.tree.structure(lj.kolar2003())
    with pytest.raises(ConfigError, match=r"\[solver\] kinematics"):
        simulation_from_config(
            {"aircraft": {"preset": "kolar2003"}, "solver": {"kinematics": "exact"}}, "cfg.toml"
        )
    with pytest.raises(ValueError, match="kinematics"):
        lj.SolverSettings(kinematics="nonlinear")
