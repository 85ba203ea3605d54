"""The benchmark's baselines (landing_jax/experiments/baselines.py) compute the same landings as
landing_jax.

Baseline A (SciPy solve_ivp with contact events) is an independent implementation of the exact
model: docs/benchmark.md quotes its agreement with landing_jax exact mode as 1.1e-7 (100 cases);
on these 8 it is 8.8e-8, pinned at SCIPY_VS_EXACT. Baseline B (fixed-step RK4
of the smooth model) must converge to landing_jax smooth mode and approach exact as dt -> 0.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import approx

import landing_jax as lj
from landing_jax.experiments import baselines as B
from landing_jax.experiments import benchmark as bm
from landing_jax.io.config import read_config

CONFIG = Path(__file__).resolve().parents[1] / "experiments" / "benchmark.toml"
DURATION_S = 0.3  # the peaks of these cases occur in the first ~0.2 s
N_CASES = 8
SCIPY_VS_EXACT = 1e-6
"""DOP853 baseline vs exact mode, relative peak-load error (B.relative_error) on the 8 cases:
measured 8.8e-8 (docs/benchmark.md: 1.1e-7 on the run's 100); ~10x."""


@pytest.fixture(scope="module")
def setup():
    raw = read_config(CONFIG)
    sim, bench = bm.resolve(raw, str(CONFIG))
    cases = bm.make_cases(bench, N_CASES, seed=0)
    settings = sim.settings.replace(duration_s=DURATION_S)
    exact = settings.replace(contact="exact")
    smooth = settings.replace(contact="smooth")
    # one case at a time (the reference; see the benchmark notes on vmapped exact mode)
    ref_exact = np.array(
        [
            np.asarray(lj.landing_loads(sim.aircraft, *cases.case(i), exact).peak_force_lb)
            for i in range(N_CASES)
        ]
    )
    ref_smooth = np.asarray(lj.batch_loads(sim.aircraft, cases, smooth).peak_force_lb)
    model = B.Model.from_aircraft(sim.aircraft)
    return dict(
        sim=sim,
        bench=bench,
        cases=cases,
        model=model,
        np_cases=B.Cases.from_batch(cases),
        exact=ref_exact,
        smooth=ref_smooth,
    )


def test_cases_are_deck_motion_landings_of_all_three_gears(setup):
    peaks = setup["exact"]
    assert peaks.shape == (N_CASES, 3)
    assert np.all(peaks[:, :2] > 3e4), "both mains carry load in every case"
    deck = setup["cases"].deck
    assert (
        np.all(np.asarray(deck.heave_amplitude_ft) >= 0)
        and np.ptp(np.asarray(deck.heave_amplitude_ft)) > 0.5
    )


def test_scipy_baseline_agrees_with_exact_mode(setup):
    out = B.scipy_loop(setup["model"], setup["np_cases"], DURATION_S, method="DOP853")
    err = B.relative_error(out["peak_force_lb"], setup["exact"])
    assert err < SCIPY_VS_EXACT, err
    assert np.all(out["n_phases"] >= 2), "every case has at least one contact change"


def test_scipy_baseline_rk45_agrees_too(setup):
    idx = range(2)
    out = B.scipy_loop(setup["model"], setup["np_cases"], DURATION_S, idx=idx, method="RK45")
    err = B.relative_error(out["peak_force_lb"], setup["exact"][:2])
    assert err < 1.2e-7, err  # measured 1.2e-8 on these 2 cases


def test_scipy_baseline_sees_gear_parameters(setup):
    """Softer mains lower the main gear peaks: the baseline really uses k (a sanity check that
    agreement is not an accident of shared constants)."""
    m = setup["model"]
    soft = m.with_gear(m.stiffness_lb_ft * np.array([0.5, 0.5, 1.0]), m.damping_lb_s_ft)
    a = B.scipy_loop(m, setup["np_cases"], DURATION_S, idx=[0])["peak_force_lb"][0]
    b = B.scipy_loop(soft, setup["np_cases"], DURATION_S, idx=[0])["peak_force_lb"][0]
    assert np.all(b[:2] < 0.95 * a[:2])


def test_rk4_baseline_converges_to_smooth_and_exact(setup):
    m, c = setup["model"], setup["np_cases"]
    eps = setup["sim"].settings.contact_width_ft
    coarse = B.rk4_peak_loads(m, c, DURATION_S, 600, eps)["peak_force_lb"]
    fine = B.rk4_peak_loads(m, c, DURATION_S, 4800, eps)["peak_force_lb"]
    e_coarse = B.relative_error(coarse, setup["smooth"])
    e_fine = B.relative_error(fine, setup["smooth"])
    assert e_fine < 2e-4, e_fine
    assert e_fine < e_coarse / 4, (e_coarse, e_fine)
    # the smooth model itself is within ~1e-4 of exact, so fine RK4 is too
    assert B.relative_error(fine, setup["exact"]) < 5e-4


def test_preroll_centres_the_switch(setup):
    """tau puts the lowest gear 2 eps above the deck: (2 eps + delta(0)) / closing speed."""
    m, c = setup["model"], setup["np_cases"]
    eps = 1e-3
    tau = B.preroll_s(m, c, eps)
    closing = c.y0[:, 3]  # zero rates: the lowest gear closes at about the sink rate
    assert np.all(tau > 0) and np.all(tau <= 1e-2)
    np.testing.assert_allclose(tau * closing, 2 * eps, rtol=0.2)


def test_relative_error_definition():
    ref = np.array([[100.0, 200.0, 0.0]])
    assert B.relative_error(ref * (1 + 1e-5), ref) == approx(1e-5)
    # a gear that does not touch: the error is scaled by 1% of the case's largest load
    assert B.relative_error(np.array([[100.0, 200.0, 1.0]]), ref) == approx(0.5)


def test_numpy_objective_matches_definition():
    peaks = np.array([[1e5, 2e5], [1.5e5, 0.5e5]])
    j = bm.robust_objective_np(peaks, 0.01, 1e5)
    assert 2e5 <= j <= 2e5 + 1e5 * 0.01 * math.log(4)


def test_cases_prefix_is_stable(setup):
    bench = setup["bench"]
    big = bm.make_cases(bench, 2 * N_CASES, seed=0)
    np.testing.assert_array_equal(
        np.asarray(big.touchdown.sink_rate_ft_s[:N_CASES]),
        np.asarray(setup["cases"].touchdown.sink_rate_ft_s),
    )


def test_benchmark_config_errors_name_the_key():
    raw = read_config(CONFIG)
    raw["benchmark"]["batch_size"] = [1]
    with pytest.raises(
        lj.ConfigError, match=r"benchmark.toml: \[benchmark\]: unknown key 'batch_size'"
    ):
        bm.resolve(raw, str(CONFIG))
    raw = read_config(CONFIG)
    raw["benchmark"]["scipy_rtol"] = "tight"
    with pytest.raises(lj.ConfigError, match=r"\[benchmark\] scipy_rtol"):
        bm.resolve(raw, str(CONFIG))


def test_forward_mode_gradient_equals_reverse(setup):
    """The memory row's forward-mode gradient of the robust objective (`jax.jacfwd`, the
    solve's loop a plain while loop) is the reverse-mode one (`jax.grad`, every step
    checkpointed), to 1e-9 of its largest entry (the programs round differently)."""
    import equinox as eqx
    import jax

    sim, cases = setup["sim"], setup["cases"]
    settings = sim.settings.replace(duration_s=DURATION_S, contact="smooth")
    theta = bm.design_of(sim.aircraft)
    args = (sim.aircraft, cases, settings, 0.01, 1e5)
    forward = (sim.aircraft, cases, settings.replace(derivatives="forward"), 0.01, 1e5)
    g_forward = eqx.filter_jit(jax.jacfwd(bm.robust_objective))(theta, *forward)
    g_reverse = eqx.filter_jit(jax.grad(bm.robust_objective))(theta, *args)
    scale = np.max(np.abs(np.asarray(g_reverse)))
    assert np.max(np.abs(np.asarray(g_forward) - np.asarray(g_reverse))) <= 1e-9 * scale


def test_scipy_is_matched_at_the_loosest_tolerance_within_the_librarys_error():
    """`workloads.matched_tolerance`: the loosest rtol whose peaks are within landing_jax's own
    error of the exact solution; if none is, the tightest, flagged."""
    from landing_jax.experiments.workloads import matched_tolerance

    errors = {1e-3: 4e-3, 1e-4: 6e-4, 1e-5: 3e-5, 1e-6: 2e-6}
    assert matched_tolerance(errors, 5e-5) == (1e-5, True)
    assert matched_tolerance(errors, 1e-3) == (1e-4, True)
    assert matched_tolerance(errors, 1e-6) == (1e-6, False)


def test_workload_targets_take_the_better_mode_and_device_count():
    """`workloads.workload_targets`: the gradient target takes the cheapest of reverse and
    forward mode, on one device or split over the cores; the spectral target the faster of
    one device and the split; a row that did not run is no figure."""
    from landing_jax.experiments.workloads import better_mode, workload_targets

    w = dict(
        spectral_ms_per_case=0.31,
        spectral_both_cores_ms_per_case=0.27,
        gradient_over_forward=5.0,
        forward_mode_gradient_over_forward=5.4,
        both_cores_gradient_over_forward=4.5,
        both_cores_forward_mode_gradient_over_forward=4.7,
    )
    t = workload_targets(w)
    assert t["workload_spectral_ms_per_case"] == dict(value=0.27, target=0.15, met=False)
    assert t["workload_spectral_gradient_over_forward"]["value"] == 4.5
    assert better_mode(dict(gradient_over_forward=2.5), "gradient_over_forward") == 2.5
    assert better_mode({}, "gradient_over_forward") is None
    assert workload_targets(dict(spectral_ms_per_case=0.12))["workload_spectral_ms_per_case"]["met"]
