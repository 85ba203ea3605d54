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


# the paper's numbers (Kolar 2003, section 3): W, a, b, c, I_xx, I_yy, k
PAPER_W, PAPER_A, PAPER_B, PAPER_C = 13_700.0, 12.2867, 1.6167, 12.7933
PAPER_IXX, PAPER_IYY, PAPER_K = 5_200.0, 19_000.0, 300_000.0


def paper_matrices(in_contact):
    """M and K of the paper's eqs. (6)-(8) for q = (z, theta, phi), written out by hand from its
    potential energy V = 1/2 k_LM (z + b theta - c/2 phi)^2 + 1/2 k_RM (z + b theta + c/2 phi)^2
    + 1/2 k_N (z - a theta)^2, with k = 0 for a gear not in contact (no library code)."""
    k = {g: (PAPER_K if g in in_contact else 0.0) for g in ("left_main", "right_main", "nose")}
    lm, rm, n = k["left_main"], k["right_main"], k["nose"]
    a, b, c = PAPER_A, PAPER_B, PAPER_C
    stiff = np.array(
        [
            [lm + rm + n, b * (lm + rm) - a * n, c / 2 * (rm - lm)],
            [b * (lm + rm) - a * n, b**2 * (lm + rm) + a**2 * n, b * c / 2 * (rm - lm)],
            [c / 2 * (rm - lm), b * c / 2 * (rm - lm), c**2 / 4 * (rm + lm)],
        ]
    )
    mass = np.diag([PAPER_W / lj.GRAVITY_FT_S2, PAPER_IYY, PAPER_IXX])
    return mass, stiff


def paper_eigenvalues(in_contact):
    """Eigenvalues of M^-1 K from `paper_matrices`, ascending, (rad/s)^2."""
    mass, stiff = paper_matrices(in_contact)
    return np.sort(np.linalg.eigvals(np.linalg.solve(mass, stiff)).real)


@pytest.mark.parametrize(
    "in_contact",
    [("right_main",), ("left_main",), ("nose",), ("right_main", "left_main"), lj.TRICYCLE],
)
def test_phase_eigenvalues_match_the_papers_matrices(kolar, in_contact):
    """`phase_eigenvalues` (built from the aircraft's gear_matrix()/mass_matrix()) equals the
    eigenvalues of the paper's eqs. (6)-(8) written out by hand with its numbers, for each
    contact set of the RM -> LM -> N landing (and each gear alone); the rigid-body zeros too."""
    lam = lj.phase_eigenvalues(kolar, in_contact)
    want = paper_eigenvalues(in_contact)
    scale = np.max(np.abs(want))
    np.testing.assert_allclose(lam, want, rtol=1e-10, atol=1e-10 * scale)
    assert np.sum(np.abs(want) < 1e-9 * scale) == 3 - len(in_contact)


def test_phase_eigenvalues_refuse_an_unknown_gear(kolar):
    with pytest.raises(ValueError, match="no gear named"):
        lj.phase_eigenvalues(kolar, ("tail",))
