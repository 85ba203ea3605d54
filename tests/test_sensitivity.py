"""Sensitivities: vmap(jacfwd) (forward mode) against central finite differences, and a scaling law.

Uses test_batch.SETTINGS (rtol 1e-10: the finite differences need a quiet solver) so that the
single-case `landing_loads` compiled there is reused for the 54 finite-difference solves.
"""

import jax
import numpy as np
import pytest
from test_batch import SETTINGS

import landing_jax as lj
from landing_jax._batch import strong_floats
from landing_jax._sensitivity import design_vector, with_design

N_CASES = 3
FD_STEP = 1e-3  # relative; measured: truncation ~h^2 and solver noise ~1e-10/h both << 1e-4


@pytest.fixture(scope="session")
def sens_setup():
    aircraft = strong_floats(lj.kolar2003(3000.0))
    cases = strong_floats(lj.sea_state_cases(N_CASES, seed=11, sea_state=5))
    return aircraft, cases, lj.batch_sensitivities(aircraft, cases, SETTINGS)


def test_shapes_and_names(sens_setup):
    aircraft, _, sens = sens_setup
    assert sens.d_force_d_param.shape == (N_CASES, 3, 9)
    assert sens.parameter_names[:3] == tuple(f"stiffness_lb_ft.{g}" for g in lj.TRICYCLE)
    assert sens.parameter_names[-3:] == ("weight_lb", "ixx_slug_ft2", "iyy_slug_ft2")
    np.testing.assert_array_equal(
        np.asarray(with_design(aircraft, design_vector(aircraft)).gear.damping_lb_s_ft), 3000.0
    )


def test_jacobians_match_central_finite_differences(sens_setup):
    """docs/accuracy.md, "Gradients": |E_AD - E_FD| <= 1e-4 max(|E_FD|, 0.3) for every gear,
    parameter and case, peak loads and strokes, in the elasticity form E = (dF/dp) p / F: 1e-4
    relative for every elasticity above 0.3, and 3e-5 of the load per unit log-parameter below
    (where a relative error means nothing). Measured 3.4e-5, 1.3e-5 and 4.6e-5 (cases 0, 1, 2;
    the worst a nose stroke's, finite-difference noise: see test_runner's JAC_TOL)."""
    aircraft, cases, sens = sens_setup
    p0 = design_vector(aircraft)
    for i in range(N_CASES):
        td, dk = cases.case(i)
        fd = np.zeros((2, 3, p0.shape[0]))
        for j in range(p0.shape[0]):
            h = FD_STEP * float(p0[j])
            out = []
            for sign in (1.0, -1.0):
                loads = lj.landing_loads(
                    with_design(aircraft, p0.at[j].add(sign * h)), td, dk, SETTINGS
                )
                out.append(
                    np.stack([np.asarray(loads.peak_force_lb), np.asarray(loads.peak_stroke_ft)])
                )
            fd[:, :, j] = (out[0] - out[1]) / (2 * h)
        ad = np.stack([np.asarray(sens.d_force_d_param[i]), np.asarray(sens.d_stroke_d_param[i])])
        value = np.stack([np.asarray(sens.peak_force_lb[i]), np.asarray(sens.peak_stroke_ft[i])])
        e_ad = ad * np.asarray(p0) / value[..., None]
        e_fd = fd * np.asarray(p0) / value[..., None]
        assert np.all(np.abs(e_ad - e_fd) <= 1e-4 * np.maximum(np.abs(e_fd), 0.3)), (
            i,
            np.max(np.abs(e_ad - e_fd) / np.maximum(np.abs(e_fd), 0.1)),
        )
        # and the elasticity property agrees with its definition
        np.testing.assert_allclose(np.asarray(sens.force_elasticity[i]), e_ad[0], rtol=1e-12)
        assert np.max(np.abs(e_fd)) > 0.3  # the check has something to check


def test_elasticities_obey_the_scaling_law(sens_setup):
    """Scaling every k, c, W and inertia by lambda leaves the motion unchanged and multiplies
    the forces by lambda (lift = weight; the contact switch depends on f/k), so by Euler's
    theorem for homogeneous functions sum_j E_F,j = 1 and sum_j E_S,j = 0 for every gear."""
    _, _, sens = sens_setup
    np.testing.assert_allclose(np.sum(np.asarray(sens.force_elasticity), -1), 1.0, atol=1e-6)
    np.testing.assert_allclose(np.sum(np.asarray(sens.stroke_elasticity), -1), 0.0, atol=1e-6)


def test_never_touching_gear_has_undefined_elasticity():
    fake = lj.Sensitivities(
        parameter_values=jax.numpy.ones(2),
        peak_force_lb=jax.numpy.asarray([[0.0, 5.0]]),
        peak_stroke_ft=jax.numpy.asarray([[-0.1, 0.2]]),
        d_force_d_param=jax.numpy.zeros((1, 2, 2)),
        d_stroke_d_param=jax.numpy.ones((1, 2, 2)),
        parameter_names=("a", "b"),
        gear_names=("x", "y"),
    )
    e = np.asarray(fake.stroke_elasticity)
    assert np.all(np.isnan(e[0, 0])) and np.allclose(e[0, 1], 5.0)
    with pytest.raises(ValueError, match="smooth"):
        lj.batch_sensitivities(
            lj.kolar2003(),
            lj.sea_state_cases(2, 0, n_components=4),
            SETTINGS.replace(contact="exact"),
        )


def test_failed_case_has_a_status_and_null_outputs(sens_setup, tmp_path):
    """A NaN sink rate in case 1: no raise; its status says why, its peaks and Jacobians are 0
    (elasticities undefined) and written as empty cells; cases 0 and 2 are bitwise unchanged."""
    import csv

    import equinox as eqx

    from landing_jax.io import files as _io
    from landing_jax.io.cli_batch import sensitivity_columns

    aircraft, cases, sens = sens_setup
    bad = eqx.tree_at(
        lambda c: c.touchdown.sink_rate_ft_s,
        cases,
        cases.touchdown.sink_rate_ft_s.at[1].set(np.nan),
    )
    out = lj.batch_sensitivities(aircraft, bad, SETTINGS)
    assert np.asarray(out.status).tolist() == [0, int(lj.Status.non_finite_touchdown), 0]
    assert np.asarray(sens.status).tolist() == [0, 0, 0]
    for f in ("peak_force_lb", "peak_stroke_ft", "d_force_d_param", "d_stroke_d_param"):
        a, b = np.asarray(getattr(out, f)), np.asarray(getattr(sens, f))
        np.testing.assert_array_equal(a[[0, 2]], b[[0, 2]], err_msg=f)
        np.testing.assert_array_equal(a[1], 0.0, err_msg=f)
    assert np.all(np.isnan(np.asarray(out.force_elasticity)[1]))
    _io.write_csv(tmp_path / "jacobians.csv", sensitivity_columns(out))
    rows = list(csv.DictReader(open(tmp_path / "jacobians.csv")))
    assert [r["status"] for r in rows] == ["ok"] * 3 + ["non_finite_touchdown"] * 3 + ["ok"] * 3
    keys = ("case", "gear", "status")
    assert all(v == "" for r in rows[3:6] for k, v in r.items() if k not in keys)
    assert all(r["d_force.weight_lb"] != "" for r in rows[:3] + rows[6:])


def test_forward_and_reverse_modes_agree(sens_setup):
    """batch_sensitivities' forward mode (`derivatives="forward"`, P = 9 tangents carried with
    the solve) against `jax.jacrev` with every step checkpointed (`"reverse"`), on case 0 of
    the quiet solve (rtol 1e-10): the same derivatives, as elasticities, to 5e-6 (the two
    programs round differently and take slightly different steps; measured 4.6e-7). jax.grad
    through the forward-mode loop raises."""
    from landing_jax._sensitivity import _peaks

    aircraft, cases, sens = sens_setup
    td, dk = cases.case(0)
    p0 = design_vector(aircraft)
    rev = np.asarray(jax.jit(jax.jacrev(lambda p: _peaks(p, aircraft, td, dk, SETTINGS)[0]))(p0))
    fwd = np.stack([np.asarray(sens.d_force_d_param[0]), np.asarray(sens.d_stroke_d_param[0])])
    value = np.stack([np.asarray(sens.peak_force_lb[0]), np.asarray(sens.peak_stroke_ft[0])])
    elasticity = lambda jac: jac * np.asarray(p0) / value[..., None]
    difference = np.max(np.abs(elasticity(fwd) - elasticity(rev)))
    assert difference <= 5e-6, difference
    forward = SETTINGS.replace(derivatives="forward")
    with pytest.raises(ValueError, match="Reverse-mode differentiation does not work"):
        jax.grad(lambda p: _peaks(p, aircraft, td, dk, forward)[0][0, 0])(p0)
