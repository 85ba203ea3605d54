"""Numbers the README and docs quote, pinned at about 10x what was measured, and golden values
that guard the linear path (a change to it shows up here first, not as a drift in a table).

Each test reuses a solve the suite compiles anyway (tests/helpers.py's shapes): the paper's
undamped RM -> LM -> N landing in exact mode (test_paper_phases.py) and the README's worked
example (the same aircraft with a light damper) in smooth mode, both over 0.3 s.
"""

import re
from pathlib import Path

import numpy as np
import pytest
from helpers import DURATION_S, EXACT, SMOOTH, approx, damped, moving_deck, rel, rm_lm_n_touchdown

import landing_jax as lj

FIELDS = (
    "peak_force_lb",
    "peak_stroke_ft",
    "time_of_peak_force_s",
    "first_contact_s",
    "peak_load_factor",
    "smooth_peak_force_lb",
)

# Produced on commit 1638e96 (jax 0.10.2, diffrax 0.7.2, CPU, float64) by
#   lj.simulate(lj.kolar2003(), rm_lm_n_touchdown(), None, EXACT).loads         (EXACT_GOLDEN)
#   lj.simulate(damped(lj.kolar2003()), rm_lm_n_touchdown(), None, SMOOTH).loads (SMOOTH_GOLDEN)
# printing each field with repr(np.asarray(x).tolist()); gears (left_main, right_main, nose).
# SMOOTH_GOLDEN was produced again when the smooth solve became its own loop (the pre-roll ends
# on a step at t = 0, steps capped on entering the contact switch): every field moved by at
# most 6e-7 relative and the peaks came closer to exact mode (nose 2.5e-6 -> 1.9e-6, mains
# 4e-8 -> 1.7e-8 and 1.5e-7). Produced again (2026-12-20) when the six stages of a step began to
# call the vector field through one nested compiled function and no deck became the still deck
# passed at run time (the same arithmetic, compiled and rounded differently): every field moved
# by at most 4.8e-9 relative (the nose's stroke; its peak 3.1e-10); against exact mode the
# peaks are off by 1.7e-8, 1.5e-7 and 1.9e-6, as before. The smooth peaks of both were produced
# again (2026-12-21) when the smooth peak became the (F/F*)^1000-weighted mean over every step
# (was: exp((F - F*)/T) over the 12 highest steps; docs/accuracy.md): they moved by at most
# 1e-6 relative, the O(tau^2) change of the weight (+3 tau^2/8 against -tau^2/8 at a
# quadratic peak); every other field is unchanged.
# Produced again (2026-12-21) when a closing gear's steps began to end at the contact switch's
# edges (`_smooth_solve._switch_edge_cap`): the peaks moved by at most 6e-7 relative and against
# exact mode (rtol 1e-12) they are off by 9e-9, 1.1e-7 and 1.7e-6 (were 1.7e-8, 1.5e-7 and
# 1.9e-6; the smooth law's own error at rtol 1e-11: 1.8e-7, 1.6e-7, 2.8e-6).
EXACT_GOLDEN = {
    "peak_force_lb": [219827.67720434457, 159238.35045481325, 44614.01804960494],
    "peak_stroke_ft": [0.732758924014482, 0.5307945015160441, 0.14871339349868315],
    "time_of_peak_force_s": [0.04688583656698765, 0.03993782471432727, 0.0581085447752426],
    "first_contact_s": [0.008889859673570569, 0.0, 0.03935073710103863],
    "peak_load_factor": 29.597670521061552,
    "smooth_peak_force_lb": [219827.74786830466, 159238.50488497168, 44614.03657753603],
}
EXACT_GOLDEN_EVENTS_S = [
    0.008889859677396746,
    0.03935073710791445,
    0.07851804640013993,
    0.08206577889185923,
    0.08858333032564052,
]
SMOOTH_GOLDEN = {  # regenerated for the steps that meet the switch's edges (see above)
    "peak_force_lb": [172630.5380731935, 137701.98719309992, 30203.01864838166],
    "peak_stroke_ft": [0.5240692423173469, 0.43426978379300724, 0.09457861329510275],
    "time_of_peak_force_s": [0.030921619301659268, 0.030373991757638195, 0.05949285647577307],
    "first_contact_s": [0.008412603436685599, 1.830775718876767e-09, 0.045603518635303514],
    "peak_load_factor": 22.65091508076161,
    "smooth_peak_force_lb": [172630.59585894615, 137702.05119276175, 30203.031003519256],
}
GOLDEN_RTOL = 1e-10


@pytest.fixture(scope="module")
def paper_exact(kolar):
    """The paper's landing in exact mode: test_paper_phases.py's compiled solve."""
    return lj.simulate(kolar, rm_lm_n_touchdown(), None, EXACT)


@pytest.fixture(scope="module")
def worked_example(kolar):
    """The README's worked example (experiments/simulate_kolar2003.toml: damping 3000, 3000,
    1500 lbf s/ft; 24.6 ft/s, pitch 3 deg, roll 1 deg; still deck; smooth), over 0.3 s."""
    return lj.simulate(damped(kolar), rm_lm_n_touchdown(), None, SMOOTH)


def _assert_golden(loads, golden):
    for f, want in golden.items():
        got = np.asarray(getattr(loads, f))
        np.testing.assert_allclose(got, want, rtol=GOLDEN_RTOL, atol=1e-15, err_msg=f)


def test_linear_exact_golden_values(paper_exact):
    """ "Linear is bit-for-bit unchanged": the exact solve's loads and events, to 1e-10."""
    _assert_golden(paper_exact.loads, EXACT_GOLDEN)
    events = np.asarray(paper_exact.contact_change_s)
    np.testing.assert_allclose(
        events[np.isfinite(events)], EXACT_GOLDEN_EVENTS_S, rtol=GOLDEN_RTOL, atol=0
    )


def test_linear_smooth_golden_values(worked_example):
    """The smooth solve's loads, to 1e-10 (the worked example's case)."""
    _assert_golden(worked_example.loads, SMOOTH_GOLDEN)


def _readme_table():
    """The worked example's printed output in README.md: {gear: (force, stroke in, contact s)}
    and the peak load factor."""
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    factor = float(re.search(r"peak load factor: ([0-9.]+)", readme).group(1))
    rows = re.findall(
        r"^(left_main|right_main|nose)\s+([0-9.]+)\s+([0-9.]+)\s+([0-9.]+)$", readme, re.M
    )
    return {g: tuple(map(float, v)) for g, *v in rows}, factor


def test_readme_worked_example_output(worked_example):
    """README "Worked example": the printed peak forces (0.1 lbf), strokes (0.001 in), first
    contacts (1e-5 s) and load factor (0.001). The config runs 0.5 s; every peak is before
    0.06 s, so the 0.3 s solve shared with the suite prints the same table."""
    table, factor = _readme_table()
    assert set(table) == {"left_main", "right_main", "nose"}
    loads = worked_example.loads
    names = loads.gear_names
    for g, (force, stroke_in, contact_s) in table.items():
        i = names.index(g)
        assert float(loads.peak_force_lb[i]) == approx(force, abs=0.05 + 1e-6), g
        assert 12 * float(loads.peak_stroke_ft[i]) == approx(stroke_in, abs=5e-4 + 1e-9), g
        assert float(loads.first_contact_s[i]) == approx(contact_s, abs=5e-6 + 1e-12), g
    assert float(loads.peak_load_factor) == approx(factor, abs=5e-4 + 1e-9)
    assert np.all(np.asarray(loads.time_of_peak_force_s) < 0.1)  # well inside 0.3 s


def test_exact_matches_the_modal_solution_as_quoted(kolar, paper_exact):
    """docs/accuracy.md, "Exact mode against the paper's closed form", on the paper's RM -> LM ->
    N landing over 0.3 s at exact mode's default rtol 1e-10. Measured (commit 1638e96): contact
    times 3.3e-14 s, every contact change (touchdowns and separations) 8.4e-12 s, states at the
    three phase changes 9.2e-10 of the state's largest component, peak loads 3.8e-9 and peak
    strokes 2.9e-8 relative. Tolerances ~10x those."""
    modal = lj.modal_landing(kolar, rm_lm_n_touchdown(), DURATION_S)
    loads = paper_exact.loads
    contact = np.asarray(loads.first_contact_s) - np.asarray(modal.first_contact_s)
    assert np.max(np.abs(contact)) < 3e-13
    events = np.asarray(paper_exact.contact_change_s)
    boundaries = [p.t_end_s for p in modal.phases[:-1]]
    assert np.max(np.abs(events[np.isfinite(events)] - boundaries)) < 1e-10
    for k, phase in enumerate(modal.phases[1:4]):
        want = np.asarray(phase.state_start)
        err = np.max(np.abs(np.asarray(paper_exact.contact_change_state[k]) - want))
        assert err / np.max(np.abs(want)) < 1e-8, k
    peak = np.asarray(loads.peak_force_lb) / np.asarray(modal.peak_force_lb) - 1
    assert np.max(np.abs(peak)) < 4e-8
    stroke = np.asarray(loads.peak_stroke_ft) / np.asarray(modal.peak_stroke_ft) - 1
    assert np.max(np.abs(stroke)) < 3e-7


def test_rigid_smooth_batch_matches_exact_with_every_gear_down(kolar):
    """docs/experiments.md (rigid vs linear): smooth-contact batch peaks match single exact-mode
    landings to 1e-5 (measured <= 6.1e-6 on that experiment's cases). test_rigid_kinematics'
    tall aircraft (contact points 5 ft below the CG) and settings, on a still deck (measured
    6.1e-6, the nose) and on a mild moving deck where, unlike the moving deck of its gradient
    test, the nose touches too (0.080 s, 8,250 lbf: measured 6.5e-5, the light nose load being
    the worst). Tolerances ~10x those. test_rigid_kinematics no longer repeats this check on a
    deck where the nose never touches."""
    import test_rigid_kinematics as rk

    ac = rk.tall(damped(kolar), 5.0)
    td = lj.Touchdown.from_degrees(24.6, 3.0, 2.0)
    mild = moving_deck(heave_ft=0.5, pitch_deg=0.5, roll_deg=1.0, aft_ft=50.0)
    decks = (lj.Deck.still(), mild)
    batch = lj.batch_loads(ac, lj.CaseBatch.stack([(td, d) for d in decks]), rk.SMOOTH_RIGID)
    for j, (deck, rtol) in enumerate(zip(decks, (6e-5, 6e-4))):
        exact = lj.simulate(ac, td, deck, rk.EXACT_RIGID).loads
        assert np.all(np.asarray(exact.peak_force_lb) > 5000.0), j  # every gear down
        err = np.asarray(batch.peak_force_lb[j]) / np.asarray(exact.peak_force_lb) - 1
        assert np.max(np.abs(err)) < rtol, (j, err)


# test_smooth_contact's case (damped paper aircraft, 20 ft/s, pitch 4 deg, roll -1.5 deg, its
# lively moving deck), smooth at rtol 1e-9 / atol 1e-11 against exact: the largest relative
# peak-load error at each switch half-width, measured on commit 1638e96
SECOND_ORDER_ERRORS = {0.01: 1.881e-3, 0.005: 4.700e-4, 0.0025: 1.174e-4, 0.001: 1.878e-5}


def test_smooth_error_falls_at_second_order_at_the_quoted_widths(kolar):
    """docs/accuracy.md, "The smooth contact law": the peak-load error against exact at
    eps = 0.01, 0.005, 0.0025 and 0.001 ft (the widths the docs quote) is the measured one to
    2 %, and its order between neighbouring widths is 2 to 0.02 (measured 2.001, 2.000, 2.001).
    The suite's one convergence-in-eps test (a looser one at 0.02, 0.01, 0.005 ft, order > 1.7,
    was a subset of this and went, with its extra compile)."""
    from test_smooth_contact import TD

    ac, deck = damped(kolar), moving_deck()
    exact = lj.landing_loads(ac, TD, deck, EXACT)
    errs = {}
    for width, measured in SECOND_ORDER_ERRORS.items():
        s = SMOOTH.replace(contact_width_ft=width, rtol=1e-9, atol=1e-11)
        errs[width] = rel(lj.landing_loads(ac, TD, deck, s).peak_force_lb, exact.peak_force_lb)
        assert errs[width] == approx(measured, rel=2e-2), width
    widths = list(errs)
    for wide, narrow in zip(widths, widths[1:]):
        order = np.log(errs[wide] / errs[narrow]) / np.log(wide / narrow)
        assert abs(order - 2) < 0.02, (wide, narrow, order)


# docs/python-api.md's snippet printed (duration 0.5 s) these peaks and ratios; every peak
# comes before 0.1 s, so the suite's 0.3-s solves (the worked example's and the paper
# landing's compiled programs: a sinusoidal deck shares them) give the same peaks. Measured at
# 0.3 s (commit 668ac24): the smooth peaks 162428.35, 127559.24, 25499.41 lbf; exact / smooth - 1
# = -9.9e-8, -1.8e-7, -1.9e-6, as the snippet itself prints at 0.5 s.
PYTHON_API_PEAKS = {"left_main": 162428.0, "right_main": 127559.0, "nose": 25499.0}
PYTHON_API_EXACT_VS_SMOOTH = [-9.9e-08, -1.8e-07, -1.9e-06]


def test_python_api_example_prints(kolar):
    """docs/python-api.md, the worked example: `lj.simulate` of the paper's aircraft (dampers
    3000 lbf s/ft on every gear) on a 2 ft, 8 s heave deck 150 ft aft prints its peaks rounded
    to 1 lbf, and exact mode's peaks relative to them; pinned to the printed rounding (0.5 lbf)
    and the ratios to 10x (|ratio| < 10 |printed|). The gradient and the 64-case batch are not
    pinned here (each is a program of its own): running the snippet prints them."""
    import equinox as eqx

    aircraft = eqx.tree_at(lambda a: a.gear.damping_lb_s_ft, kolar, np.full(3, 3000.0))
    np.testing.assert_array_equal(
        np.asarray(aircraft.gear.damping_lb_s_ft),
        np.asarray(lj.kolar2003(damping_lb_s_ft=3000.0).gear.damping_lb_s_ft),
    )
    deck = lj.Deck.sinusoidal(heave_amplitude_ft=2.0, heave_period_s=8.0, touchdown_aft_ft=150.0)
    traj = lj.simulate(aircraft, rm_lm_n_touchdown(), deck, SMOOTH)
    peaks = np.asarray(traj.loads.peak_force_lb)
    assert np.all(np.asarray(traj.loads.time_of_peak_force_s) < 0.1)
    for i, g in enumerate(traj.gear_names):
        assert abs(peaks[i] - PYTHON_API_PEAKS[g]) <= 0.5, (g, peaks[i])
    exact = lj.simulate(aircraft, rm_lm_n_touchdown(), deck, EXACT).loads
    ratio = np.asarray(exact.peak_force_lb) / peaks - 1
    assert np.all(np.abs(ratio) < 10 * np.abs(PYTHON_API_EXACT_VS_SMOOTH)), ratio


# A load peak of the paper's phase-I frequency, F = sin(omega t) (omega^2 = 3106 (rad/s)^2),
# sampled at step points h apart with the peak at a fraction `offset` of its step: what the
# smooth loop hands `_peaks` (each step's ends, values and slopes), built here in closed form.
OMEGA = 55.7
OFFSETS = np.linspace(0.0, 1.0, 10, endpoint=False)


def _sine_steps(h, offset):
    t_star = np.pi / (2 * OMEGA)
    t = t_star + h * (np.arange(-5, 6) - offset)  # 11 points: one shape, one compile
    args = [np.asarray(t), np.sin(OMEGA * t)[:, None], OMEGA * np.cos(OMEGA * t)[:, None]]
    return [*map(np.asarray, args), np.ones(len(t), bool)]


def test_peak_of_the_continuous_solution_not_of_step_points():
    """docs/accuracy.md, "Peaks are peaks of the continuous solution": on steps 1.8 ms apart the
    largest step point is up to 1 - cos(omega h / 2) = 1.26e-3 below the peak (closed form;
    5 ms: 9.7e-3), and the maximum of the steps' cubic Hermite interpolants (`_peaks.peak`)
    is within 10x its measured error (2.6e-7; 5 ms: 1.6e-5) over 10 positions of the peak in
    its step."""
    from landing_jax import _peaks

    for h, measured in ((1.8e-3, 2.6e-7), (5e-3, 1.6e-5)):
        worst_points, worst_hermite = 0.0, 0.0
        for offset in OFFSETS:
            t, v, dv, valid = _sine_steps(h, offset)
            worst_points = max(worst_points, 1 - v.max())
            value, _ = _peaks.peak(t, v, dv, valid)
            worst_hermite = max(worst_hermite, abs(float(value[0]) - 1))
        assert worst_points == approx(1 - np.cos(OMEGA * h / 2), rel=1e-9), h
        assert worst_hermite < 10 * measured, (h, worst_hermite)
    assert 1 - np.cos(OMEGA * 1.8e-3 / 2) == approx(1.26e-3, abs=5e-6)


def test_smooth_peak_quadrature_resolves_its_window(monkeypatch):
    """docs/accuracy.md, "Peaks are peaks of the continuous solution": the smooth peak's weight
    window (~1 ms here) on 5 ms and 2 ms steps. With 5 Gauss nodes per step its gap to the
    exact (Hermite) peak swings with where the peak falls in its step: measured off the
    continuous integral's by up to 2.4e-4; with 3 x 5 nodes by 4.3e-7 (8 x 5: 4.5e-7, the
    Hermite interpolant's own error), against the continuous integral's +3 tau^2 / 8 =
    3.75e-7 (tau = 1e-3; weight sin^1000, scipy quad of the weighted sine, an independent
    truth; the closed form from log sin(pi/2 + u) = -u^2/2 - u^4/12). 10x margins."""
    from scipy.integrate import quad

    from landing_jax import _peaks

    temperature = 1e-3
    p = _peaks.power_exponent(temperature)
    assert p == 1000
    weight = lambda x: np.sin(x) ** p
    kw = dict(points=[np.pi / 2], epsabs=1e-300, epsrel=1e-13, limit=200)
    num = quad(lambda x: np.sin(x) * weight(x), 0, np.pi, **kw)[0]
    den = quad(weight, 0, np.pi, **kw)[0]
    continuous = num / den * (1 + temperature / 2) - 1
    assert continuous == approx(3 * temperature**2 / 8, rel=1e-2)
    gaps = {}
    for subintervals in (1, _peaks.SMOOTH_PEAK_SUBINTERVALS):
        monkeypatch.setattr(_peaks, "SMOOTH_PEAK_SUBINTERVALS", subintervals)
        gaps[subintervals] = []
        for h in (5e-3, 2e-3):
            for offset in OFFSETS:
                t, v, dv, valid = _sine_steps(h, offset)
                exact, _ = _peaks.peak(t, v, dv, valid)
                smooth = _peaks.smooth_peak(t, v, dv, valid, temperature)
                gaps[subintervals].append(float(smooth[0]) / float(exact[0]) - 1)
    five = np.asarray(gaps[1])
    fifteen = np.asarray(gaps[_peaks.SMOOTH_PEAK_SUBINTERVALS])
    assert 1e-4 < np.max(np.abs(five - continuous)) < 2.5e-3, five  # 5 nodes do not resolve it
    assert np.all(np.abs(fifteen - continuous) < 5e-6), fifteen


def test_smooth_peak_of_a_plateau_does_not_depend_on_the_steps():
    """docs/accuracy.md, "The smooth peak of a flat-topped force": a force flat to 0.01 % over
    50 ms, sampled on steps of 0.5 ms and of 0.05 ms, has the same smooth peak to 1e-9
    relative, and it is the continuous integral's (scipy quad, an independent truth), within
    -T ... +T/2 of the exact peak. The
    former smooth peak summed the 12 steps with the highest maxima, 6 ms or 0.6 ms of the
    plateau: its value moved by ~1e-4 with the steps."""
    from scipy.integrate import quad

    from landing_jax import _peaks

    temperature = 1e-3
    f = lambda t: 1.0 - 1e-4 * np.cos(2 * np.pi * t / 0.01) - 0.02 * (t - 0.05) ** 2 / 0.05**2
    df = lambda t: (
        1e-4 * 2 * np.pi / 0.01 * np.sin(2 * np.pi * t / 0.01) - 0.04 * (t - 0.05) / 0.05**2
    )
    kw = dict(epsabs=1e-300, epsrel=1e-12, limit=500)
    out = {}
    for h in (5e-4, 5e-5):
        t = np.arange(0.0, 0.1 + h / 2, h)
        valid = np.ones(len(t), bool)
        smooth = _peaks.smooth_peak(t, f(t)[:, None], df(t)[:, None], valid, temperature)
        exact, _ = _peaks.peak(t, f(t)[:, None], df(t)[:, None], valid)
        out[h] = (float(smooth[0]), float(exact[0]))
    v_star = out[5e-5][1]
    num = quad(lambda t: f(t) * (f(t) / v_star) ** 1000, 0, 0.1, **kw)[0]
    den = quad(lambda t: (f(t) / v_star) ** 1000, 0, 0.1, **kw)[0]
    continuous = num / den * (1 + temperature / 2)
    assert out[5e-4][0] == approx(out[5e-5][0], rel=1e-9)
    assert out[5e-5][0] == approx(continuous, rel=1e-9)
    assert -temperature * v_star <= out[5e-5][0] - v_star <= temperature * v_star / 2


# docs/rigid-kinematics.md's table (python -m landing_jax.experiments.rigid_vs_linear, 1 s):
# peak loads (lbf), peak strokes (in) and peak load factor per column; gears (LM, RM, N)
RIGID_TABLE = {
    "linear": ([183_471, 115_875, 30_502], [6.59, 4.50, 1.15], 21.85),
    "rigid_h0": ([183_392, 115_747, 31_011], None, 21.84),
    "rigid_h5": ([184_017, 117_938, 18_354], [6.63, 4.57, 0.68], 22.03),
}


def test_rigid_vs_linear_table(kolar):
    """docs/rigid-kinematics.md, the table and "the nose meets the deck later (0.055 s instead of
    0.051 s)": the paper's aircraft with light dampers at 24.6 ft/s, 3 deg pitch, 2 deg roll on
    a still deck, exact contact, linear and rigid with contact points 0 and 5 ft below the CG.
    Every peak is before 0.1 s, so the suite's 0.3-s exact programs (the paper landing's and
    the rigid test's above) give the script's 1-s numbers; pinned to their printed rounding."""
    import test_rigid_kinematics as rk

    td = lj.Touchdown.from_degrees(24.6, 3.0, 2.0)
    ac = damped(kolar)
    runs = {
        "linear": lj.simulate(ac, td, None, EXACT).loads,
        "rigid_h0": lj.simulate(rk.tall(ac, 0.0), td, None, rk.EXACT_RIGID).loads,
        "rigid_h5": lj.simulate(rk.tall(ac, 5.0), td, None, rk.EXACT_RIGID).loads,
    }
    for label, (forces, strokes_in, factor) in RIGID_TABLE.items():
        loads = runs[label]
        assert np.all(np.asarray(loads.time_of_peak_force_s) < 0.1), label
        assert np.asarray(loads.peak_force_lb) == approx(forces, abs=0.5), label
        if strokes_in is not None:
            assert 12 * np.asarray(loads.peak_stroke_ft) == approx(strokes_in, abs=0.005), label
        assert float(loads.peak_load_factor) == approx(factor, abs=0.005), label
    nose = lj.TRICYCLE.index("nose")
    assert float(runs["linear"].first_contact_s[nose]) == approx(0.051, abs=5e-4)
    assert float(runs["rigid_h5"].first_contact_s[nose]) == approx(0.055, abs=5e-4)
