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
# peaks are off by 1.7e-8, 1.5e-7 and 1.9e-6, as before.
EXACT_GOLDEN = {
    "peak_force_lb": [219827.67720434457, 159238.35045481325, 44614.01804960494],
    "peak_stroke_ft": [0.732758924014482, 0.5307945015160441, 0.14871339349868315],
    "time_of_peak_force_s": [0.04688583656698765, 0.03993782471432727, 0.0581085447752426],
    "first_contact_s": [0.008889859673570569, 0.0, 0.03935073710103863],
    "peak_load_factor": 29.597670521061552,
    "smooth_peak_force_lb": [219827.86045737678, 159238.6652380828, 44614.01428879498],
}
EXACT_GOLDEN_EVENTS_S = [
    0.008889859677396746,
    0.03935073710791445,
    0.07851804640013993,
    0.08206577889185923,
    0.08858333032564052,
]
SMOOTH_GOLDEN = {  # regenerated for the stages' nested compiled call (see below)
    "peak_force_lb": [172630.53939636686, 137701.99257938316, 30203.02385914857],
    "peak_stroke_ft": [0.5240691893914713, 0.4342698180754546, 0.09457855861105474],
    "time_of_peak_force_s": [0.030921228294903378, 0.03037395086309231, 0.059492521597792],
    "first_contact_s": [0.008412603436830111, 1.830788234472182e-09, 0.045603518299193804],
    "peak_load_factor": 22.650916784668066,
    "smooth_peak_force_lb": [172630.5133775529, 137701.98298275974, 30203.020417060256],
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
    mild = lj.Deck.sinusoidal(
        heave_amplitude_ft=0.5,
        heave_period_s=8.0,
        heave_phase_rad=0.4,
        pitch_amplitude_rad=np.deg2rad(0.5),
        pitch_period_s=6.0,
        pitch_phase_rad=-0.7,
        roll_amplitude_rad=np.deg2rad(1.0),
        roll_period_s=9.0,
        roll_phase_rad=1.0,
        touchdown_aft_ft=50.0,
        touchdown_starboard_ft=5.0,
    )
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
