"""Exact contact's event finder on touchdowns late in the ship's motion.

A deck's sines are evaluated at t + time_offset_s, which rounds t to ulp(time_offset_s)
(1.1e-13 s at 500 s): the event margin is a staircase of ~2e-13 ft stairs, none of which need
lie within the finder's atol = 1e-13 ft of zero. optimistix's Bisection, which stops only once
|margin| < atol, then bisected two adjacent floats until its step cap ("maximum number of steps
was reached in the nonlinear solver"): 14 of the 60 random cases below, 5 of 50 random sea-state
5-6 touchdowns. The shapes (damped paper aircraft, one-sinusoid decks, tests/helpers.py EXACT,
batches of 5) are test_vmap_and_errors.py's, so nothing here compiles a new solve.
"""

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
import pytest
from helpers import EXACT, damped

import landing_jax as lj
from landing_jax._simulate import _EventBisection

ATOL = 1e-13  # the event finder's tolerances (landing_jax._simulate)


def _stairs(t, _):
    """Falls through zero in stairs of 10 ulp(600 s) ~ 1.1e-12 ft, none within ATOL of 0."""
    return 10.0 * ((600.0 + 0.3) - (600.0 + t)) + 5e-13


def test_bisection_stops_on_a_staircase():
    with pytest.raises(Exception, match="maximum number of steps was reached in the nonlinear"):
        optx.root_find(
            _stairs,
            optx.Bisection(rtol=ATOL, atol=ATOL, flip=True),
            0.4,
            options=dict(lower=0.2, upper=0.4),
        )
    sol = optx.root_find(
        _stairs,
        _EventBisection(rtol=ATOL, atol=ATOL, flip=True),
        0.4,
        options=dict(lower=0.2, upper=0.4),
    )
    t = float(sol.value)
    assert _stairs(t - 2e-13, None) > 0 > _stairs(t + 2e-13, None)  # at the stair's edge
    assert int(sol.stats["num_steps"]) < 60


def test_bisection_unchanged_where_the_margin_reaches_zero():
    """A smooth margin stops on the same iterate as optimistix's Bisection: same root, bits."""
    fn = lambda t, _: 25.0 * (0.123456789 - t)  # (25 ft/s through zero)
    kw = dict(options=dict(lower=0.0, upper=0.4))
    ours = optx.root_find(fn, _EventBisection(rtol=ATOL, atol=ATOL, flip=True), 0.4, **kw)
    plain = optx.root_find(fn, optx.Bisection(rtol=ATOL, atol=ATOL, flip=True), 0.4, **kw)
    assert float(ours.value) == float(plain.value)
    assert int(ours.stats["num_steps"]) == int(plain.stats["num_steps"])
    assert abs(float(ours.value) - 0.123456789) < 1e-14


# (sink ft/s, pitch deg, roll deg, pitch rate deg/s, roll rate deg/s), then the deck's heave
# (ft, s, rad), pitch (rad, s, rad), roll (rad, s, rad) and time offset (s), 150 ft aft: five of
# the fourteen that failed. The fourth's nose never touches; the fifth's left main touches at 5 ms.
FAILED = [
    (
        (
            19.290369775982903,
            -4.604265724722594,
            -9.180529521276107,
            -4.834723644714709,
            3.1327023920027237,
        ),
        (
            7.47653346366633,
            11.0331788788359,
            4.58123840297951,
            0.0324467612529659,
            9.740289695151073,
            5.1235603198832225,
            0.017692271742620842,
            13.144425659525416,
            0.21091741291831614,
            518.8966339289832,
        ),
    ),
    (
        (
            20.80917855184273,
            -2.2215715204179247,
            -7.298069899551775,
            2.214883401940817,
            0.25354322475725866,
        ),
        (
            3.861451253353734,
            10.429176794158945,
            5.585983599711722,
            0.04948198303582352,
            7.431180786836281,
            3.589207336982899,
            0.04554169569826552,
            11.565800181198181,
            2.122082496184797,
            417.48570015844837,
        ),
    ),
    (
        (
            16.398565024854513,
            -1.144943420509371,
            8.6203463196231,
            -4.594892888115654,
            2.320061956565608,
        ),
        (
            5.686239481693979,
            8.141826825567605,
            4.516700173351929,
            0.009424417093158435,
            9.031804009425713,
            3.2201247820858505,
            0.09853293125536396,
            8.396494980344448,
            5.283472515965767,
            320.00700263013044,
        ),
    ),
    (
        (
            12.680442109086334,
            6.3624194194182095,
            2.5301292483950704,
            4.590776426974422,
            -1.305955889083191,
        ),
        (
            5.315669063127723,
            10.969621008065841,
            5.327268787967377,
            0.015074126799673347,
            7.626041346992507,
            5.714542279239225,
            0.02121158754046664,
            12.936237681089011,
            2.608611754691291,
            548.9411955834308,
        ),
    ),
    (
        (
            11.14865706193635,
            1.5381528623252407,
            0.5564015622495475,
            -1.4465081882730368,
            1.374209792381814,
        ),
        (
            6.05460465168476,
            10.791394739875171,
            2.4322120665257687,
            0.03594954065294691,
            8.367611132856442,
            2.137233824350585,
            0.04391257235180382,
            11.27449327411572,
            3.845506120931623,
            483.2395316765426,
        ),
    ),
]


def _deck(p, fold_offset=False):
    """The deck of row p; `fold_offset`: the same motion with the time offset folded into the
    phases (time_offset_s = 0), so t is not rounded to ulp(time_offset_s)."""
    a = dict(zip(("heave", "pitch", "roll"), (p[0:3], p[3:6], p[6:9])))
    offset = p[9]
    kw = {}
    for axis, (amp, period, phase) in a.items():
        if fold_offset:
            phase = float(np.mod(2 * np.pi * offset / period + phase, 2 * np.pi))
        unit = "ft" if axis == "heave" else "rad"
        kw.update(
            {
                f"{axis}_amplitude_{unit}": amp,
                f"{axis}_period_s": period,
                f"{axis}_phase_rad": phase,
            }
        )
    offset = 0.0 if fold_offset else offset
    return lj.Deck.sinusoidal(**kw, touchdown_aft_ft=150.0, time_offset_s=offset)


def test_failed_cases_solve_batched_and_agree_with_folded_phases(kolar):
    ac = damped(kolar)
    cases = [(lj.Touchdown.from_degrees(*td), _deck(dk)) for td, dk in FAILED]
    # the premise: on these decks the surface height moves in stairs wider than ATOL
    for _, deck in cases:
        t = 0.1 + jnp.arange(4000, dtype=float) * 1e-16
        height = lambda tt: deck.surface_ft(tt, ac.gear_x_ft, ac.gear_y_ft)[0][0]
        d = np.asarray(jax.vmap(height)(t))
        assert np.max(np.abs(np.diff(d))) > ATOL and len(np.unique(d)) < 10
    batched = lj.batch_loads(ac, lj.CaseBatch.stack(cases), EXACT)
    for i, (td, dk) in enumerate(FAILED):
        td, folded = lj.Touchdown.from_degrees(*td), _deck(dk, fold_offset=True)
        ref = lj.landing_loads(ac, td, folded, EXACT)
        for field in ("peak_force_lb", "peak_stroke_ft"):
            got, want = np.asarray(getattr(batched, field))[i], np.asarray(getattr(ref, field))
            np.testing.assert_allclose(got, want, rtol=1e-9, err_msg=field)
        np.testing.assert_allclose(
            np.asarray(batched.first_contact_s)[i], np.asarray(ref.first_contact_s), atol=1e-11
        )
    first = np.asarray(batched.first_contact_s)
    assert np.isinf(first[3, 2]) and 0.004 < first[4, 0] < 0.006


def test_random_late_touchdowns_all_solve(kolar):
    """60 touchdowns over sink 0.5-30 ft/s, attitudes +-10 deg, rates +-5 deg/s on lively decks
    300-600 s into the ship's motion (14 failed before): every one solves, one at a time."""
    ac = damped(kolar)
    rng = np.random.default_rng(0)
    forces = []
    for _ in range(60):
        td = lj.Touchdown.from_degrees(
            rng.uniform(0.5, 30),
            rng.uniform(-10, 10),
            rng.uniform(-10, 10),
            rng.uniform(-5, 5),
            rng.uniform(-5, 5),
        )
        deck = lj.Deck.sinusoidal(
            heave_amplitude_ft=rng.uniform(2, 8),
            heave_period_s=rng.uniform(8, 13),
            heave_phase_rad=rng.uniform(0, 6.28),
            pitch_amplitude_rad=np.deg2rad(rng.uniform(0.5, 3)),
            pitch_period_s=rng.uniform(6, 10),
            pitch_phase_rad=rng.uniform(0, 6.28),
            roll_amplitude_rad=np.deg2rad(rng.uniform(1, 6)),
            roll_period_s=rng.uniform(8, 14),
            roll_phase_rad=rng.uniform(0, 6.28),
            touchdown_aft_ft=150.0,
            time_offset_s=rng.uniform(300, 600),
        )
        forces.append(np.asarray(lj.landing_loads(ac, td, deck, EXACT).peak_force_lb))
    forces = np.asarray(forces)
    assert np.all(np.isfinite(forces)) and np.all(forces >= 0) and forces.max() > 1e5
