"""Single-DOF closed form and the paper's phase eigenvalue."""

import numpy as np
import pytest
from helpers import EXACT, SMOOTH, approx, single_gear_aircraft

import landing_jax as lj

K, V = 300_000.0, 24.6


@pytest.fixture(scope="module")
def one_gear():
    ac = single_gear_aircraft(K)
    td = lj.Touchdown(V)
    return ac, lj.landing_loads(ac, td, None, EXACT), lj.landing_loads(ac, td, None, SMOOTH)


def test_single_gear_closed_form(one_gear):
    """m z'' + k z = 0, z(0) = 0, z'(0) = v  =>  F_max = v sqrt(k m) at t = (pi/2) sqrt(m/k)."""
    ac, exact, smooth = one_gear
    m = float(ac.mass_slug)
    f_peak = V * np.sqrt(K * m)
    t_peak = 0.5 * np.pi * np.sqrt(m / K)
    assert exact.peak_force_lb[0] == approx(f_peak, rel=1e-8)
    assert exact.time_of_peak_force_s[0] == approx(t_peak, rel=1e-6)
    assert exact.peak_stroke_ft[0] == approx(V * np.sqrt(m / K), rel=1e-8)
    assert exact.first_contact_s[0] == 0.0
    # smooth contact at the default width: stated accuracy 1e-4 relative (measured ~1e-6)
    assert smooth.peak_force_lb[0] == approx(f_peak, rel=1e-4)
    assert smooth.time_of_peak_force_s[0] == approx(t_peak, rel=1e-3)
    assert abs(smooth.first_contact_s[0]) < 1e-6


def test_load_factor_single_gear(one_gear):
    ac, exact, _ = one_gear
    assert exact.peak_load_factor == approx(exact.peak_force_lb[0] / 13_700.0, rel=1e-12)


def test_phase_eigenvalue_right_main(kolar):
    """k (1/m + b^2/I_yy + (c/2)^2/I_xx) = 3106 (rad/s)^2: the paper's "omega1 = 3106"."""
    lam = lj.phase_eigenvalues(kolar, ("right_main",))
    assert lam[:2] == approx([0.0, 0.0], abs=1e-9)
    assert lam[2] == approx(3106.0, abs=0.5)
    b, c = 1.6167, 12.7933
    m = 13_700.0 / lj.GRAVITY_FT_S2
    closed = 300_000.0 * (1 / m + b**2 / 19_000.0 + (c / 2) ** 2 / 5_200.0)
    assert lam[2] == approx(closed, rel=1e-12)


def test_phase_eigenvalues_three_point_match_full_stiffness(kolar):
    """With all gears down the eigenvalues are those of M^-1 K with K = sum k g g^T."""
    lam = lj.phase_eigenvalues(kolar, lj.TRICYCLE)
    g = np.asarray(kolar.gear_matrix())
    kmat = 300_000.0 * g.T @ g
    direct = np.sort(np.linalg.eigvals(np.linalg.solve(np.asarray(kolar.mass_matrix()), kmat)).real)
    assert lam == approx(direct, rel=1e-10)
    with pytest.raises(ValueError, match="no gear named"):
        lj.phase_eigenvalues(kolar, ("tail",))
