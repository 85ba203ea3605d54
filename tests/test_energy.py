"""Energy absorbed by the strut, strut efficiency and n_z (`lj.strut_energy`) against closed
forms and conservation of energy."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from helpers import EXACT, approx, single_gear_aircraft

import landing_jax as lj

K, V = 300_000.0, 24.6


def test_linear_spring_absorbs_half_k_s2_at_efficiency_one_half():
    """Undamped linear spring, lift = weight: at maximum stroke the strut holds 1/2 k s_max^2 =
    1/2 m v^2 (all the kinetic energy) and eta = E / (k s_max * s_max) = 1/2."""
    ac = single_gear_aircraft(K)
    traj = lj.simulate(ac, lj.Touchdown(V), None, EXACT)
    e = lj.strut_energy(traj)
    m = float(ac.mass_slug)
    s_max = float(e.peak_stroke_ft[0])
    k = int(np.argmax(np.asarray(traj.stroke_ft)[:, 0]))
    z_dot = float(traj.q_dot[k, 0])  # the grid's max-stroke point is ~1e-4 s off the true one
    # the trapezoid rule over the 501-point grid: measured -8.5e-5 against both, -4.2e-5 in eta
    assert e.energy_absorbed_ft_lb[0] == approx(0.5 * K * s_max**2, rel=1e-3)
    assert e.energy_absorbed_ft_lb[0] == approx(0.5 * m * (V**2 - z_dot**2), rel=1e-3)
    assert e.efficiency[0] == approx(0.5, rel=1e-3)
    assert s_max == approx(V * np.sqrt(m / K), rel=1e-4)  # closed-form amplitude (-1.7e-5)
    assert e.peak_strut_force_lb[0] == approx(K * s_max, rel=1e-12)
    assert e.time_of_max_stroke_s[0] == approx(0.5 * np.pi * np.sqrt(m / K), abs=1e-3)
    # n_z = sum F / W: its peak is the spring's k s_max / W
    assert e.n_z == approx(np.asarray(traj.force_lb)[:, 0] / 13_700.0, rel=1e-12, abs=1e-15)
    assert e.peak_n_z == approx(K * s_max / 13_700.0, rel=1e-12)


def test_damped_drop_conserves_energy_up_to_max_stroke():
    """Spring-damper, lift = half the weight: the strut's work up to the maximum stroke equals
    the kinetic energy lost plus the work of weight less lift, 1/2 m (v^2 - z_dot(t_m)^2)
    + W (1 - lift) z(t_m) (z from touchdown, down positive)."""
    ac = eqx.tree_at(lambda a: a.lift_ratio, single_gear_aircraft(K, c=3000.0), jnp.asarray(0.5))
    traj = lj.simulate(ac, lj.Touchdown(V), None, EXACT)
    e = lj.strut_energy(traj)
    k = int(np.argmax(np.asarray(traj.stroke_ft)[:, 0]))
    z, z_dot = float(traj.q[k, 0]), float(traj.q_dot[k, 0])
    m, w = float(ac.mass_slug), 13_700.0
    lost = 0.5 * m * (V**2 - z_dot**2) + w * 0.5 * z
    # measured -6.3e-5 (the trapezoid rule); eta measured 0.706
    assert e.energy_absorbed_ft_lb[0] == approx(lost, rel=1e-3)
    # damping makes the loop fuller than a spring's triangle
    assert 0.5 < float(e.efficiency[0]) < 1.0


def test_a_gear_that_never_compresses_absorbs_nothing():
    """A gear held 10 ft above the deck never touches: E = 0, no efficiency (NaN)."""
    ac = single_gear_aircraft(K)
    traj = lj.simulate(ac, lj.Touchdown(V, gap_ft=10.0), None, EXACT)
    e = lj.strut_energy(traj)
    assert float(e.energy_absorbed_ft_lb[0]) == 0.0
    assert np.isnan(float(e.efficiency[0]))
    assert float(np.max(np.abs(np.asarray(e.n_z)))) == 0.0
