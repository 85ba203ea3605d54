"""The smooth solve's own step loop (`_smooth_solve`) and the deck fit it integrates.

Independent truths: diffrax's `Tsit5.step` (one step, same tableau); a `diffrax.diffeqsolve`
with the same solver and controller that saves every step, reduced by the row-based peak
functions; and the deck's sums of sinusoids.
"""

from pathlib import Path

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
from helpers import SMOOTH, damped, moving_deck, rm_lm_n_touchdown

import landing_jax as lj
from landing_jax import _simulate, _smooth_solve


def _landing(kolar, deck):
    return lj.Landing.build(damped(kolar), rm_lm_n_touchdown(), deck, SMOOTH)


def test_deck_fit_matches_the_sums_of_sinusoids():
    """docs/conventions.md and `DeckFit`: the fit is within 1e-9 relative (the issue's bound)
    of the deck's sums, in displacement and velocity, on sea-state-5 decks (64 components per
    axis, touchdown up to 600 s into the ship's motion) and on a 1 s sinusoid (the shortest
    period a config accepts). Measured: 7e-13 and 1.1e-11 (velocity of the 1 s sinusoid)."""
    cases = lj.sea_state_cases(8, 3, sea_state=5)
    decks = [cases.case(i)[1] for i in range(8)]
    decks.append(
        lj.Deck.sinusoidal(2.0, 1.0, 0.3, 0.02, 1.0, 1.0, 0.05, 1.0, 2.0, 150.0, 5.0, 600.0)
    )
    t = jnp.linspace(-0.01, 1.0, 1501)
    for deck in decks:
        fit = deck.fit(-0.01, 1.0)
        (p0, v0), (p1, v1) = (jax.vmap(d.ship_motion)(t) for d in (deck, fit))
        for exact, fitted in ((p0, p1), (v0, v1)):
            exact, fitted = np.asarray(exact), np.asarray(fitted)
            scale = np.max(np.abs(exact), axis=0)
            err = np.max(np.abs(fitted - exact), axis=0) / np.where(scale > 0, scale, 1.0)
            assert err.max() < 1e-10, err
        assert float(fit.relative_error) < 1e-11


def test_fit_check_bounds_the_truncation_error_it_cannot_see():
    """`Deck.remainder_bound`, the fit's check in closed form (Chebyshev interpolation's
    remainder), against the fit's measured error on sinusoids fast enough that truncation, not
    rounding, dominates (periods 0.3-0.5 s on the 0.505 s pieces of a 1.01 s window): it must
    hold, and be tight enough to mean something. Measured: 1.1-4.2x the error."""
    t = jnp.linspace(-0.01, 1.0, 3001)
    for period in (0.3, 0.4, 0.5):
        deck = lj.Deck.sinusoidal(heave_amplitude_ft=2.0, heave_period_s=period)
        fit = deck.fit(-0.01, 1.0)
        (p0, v0), (p1, v1) = (jax.vmap(d.ship_motion)(t) for d in (deck, fit))
        measured = np.array([np.max(np.abs(p1 - p0)[:, 0]), np.max(np.abs(v1 - v0)[:, 0])])
        bound = np.asarray(deck.remainder_bound(1.01 / 2))[[0, 3]]
        assert np.all(measured <= bound) and np.all(bound < 10 * measured), (measured, bound)


def test_deck_fit_flags_a_deck_it_cannot_resolve():
    """A 0.2 s heave period (not ship motion) is beyond 16 terms on a 0.75 s piece: the fit's
    own check says so (3.6e-4 against the 1e-9 allowed) and the solve reports
    `deck_unresolved` rather than the loads of a smoothed deck."""
    fast = lj.Deck.sinusoidal(heave_amplitude_ft=2.0, heave_period_s=0.2)
    assert float(fast.fit(-0.01, 1.0).relative_error) > 1e-5
    loads = lj.landing_loads(lj.kolar2003(), rm_lm_n_touchdown(), fast, SMOOTH, throw=False)
    assert lj.Status(int(loads.status)) == lj.Status.deck_unresolved


def test_tsit5_step_is_diffraxs(kolar):
    """The straight-line step equals `diffrax.Tsit5().step` (stages in a loop) to rounding."""
    landing = _landing(kolar, moving_deck())
    y0 = landing.initial_state(rm_lm_n_touchdown())
    t0, t1 = jnp.asarray(0.01), jnp.asarray(0.0137)
    f0 = landing.vector_field(t0, y0)
    y1, err, k, f1 = _smooth_solve.tsit5_step(landing, t0, t1, y0, f0)
    solver = diffrax.Tsit5()
    state = solver.init(_smooth_solve.TERM, t0, t1, y0, landing)
    y1_d, err_d, dense, state_d, _ = solver.step(
        _smooth_solve.TERM, t0, t1, y0, landing, state, False
    )
    scale = np.max(np.abs(np.asarray(y1_d)))
    assert np.max(np.abs(np.asarray(y1 - y1_d))) < 1e-14 * scale
    assert np.max(np.abs(np.asarray(err - err_d))) < 1e-14 * scale
    assert np.max(np.abs(np.asarray(k - dense["k"]))) < 1e-14 * scale
    np.testing.assert_allclose(np.asarray(f1), np.asarray(state_d[1]), rtol=1e-13, atol=1e-9)


CARRIED_RTOL = dict(  # measured: 6.0e-9, 3.3e-8, 3.6e-7, 7.5e-9, 1.4e-11, 1.2e-10
    peak_force=6e-8,
    time_of_peak=3e-7,
    smooth_peak=4e-6,
    peak_stroke=8e-8,
    first_contact=2e-10,
    peak_load_factor=2e-9,
)


def test_carried_loads_equal_the_reduced_rows_of_diffraxs_steps(kolar):
    """From a touchdown with a gap (no pre-roll), step with diffrax's own `Tsit5.step` and
    `PIDController.adapt_step_size` (and the loop's cap on entering the switch) in a Python
    loop, keep every accepted step's row, and reduce the rows with the row-based peak
    functions (`_simulate._reduce_rows`, exact mode's): the loop's carried peaks, times,
    strokes, first contacts, load factor and smooth peak agree. Not bitwise: the compiled loop
    and the step-by-step calls round differently in the last bit, and the adaptive steps
    diverge after a dozen steps (as batched and unbatched solves do), so this runs at rtol
    1e-11 and checks to 10x the differences measured (stated)."""
    aircraft = damped(kolar)
    td = lj.Touchdown.from_degrees(20.0, pitch_deg=3.0, roll_deg=1.0, gap_ft=0.05)
    settings = SMOOTH.replace(rtol=1e-11, atol=1e-13)
    landing = lj.Landing.build(aircraft, td, moving_deck(), settings)
    y0 = landing.initial_state(td)
    reduced, _, _, status = _smooth_solve.smooth_solve(landing, 0.0, y0, settings)
    assert int(status) == 0

    term, solver = _smooth_solve.TERM, diffrax.Tsit5()
    control = _smooth_solve.controller(settings)
    duration = settings.duration_s
    width = settings.contact_width_ft

    @jax.jit
    def attempt(t, t_next, y, solver_state, control_state):
        y1, err, _, state1, _ = solver.step(term, t, t_next, y, landing, solver_state, False)
        keep, t_prev, t_next, _, control_state, _ = control.adapt_step_size(
            t, t_next, y, y1, landing, err, 5, control_state
        )
        t_prev = jnp.minimum(t_prev, duration)
        # the loop's cap on entering the contact switch (its own rule, applied to the state the
        # next step starts from), then diffrax's clip to t1: within 100 ulps of it or past, the
        # end if kept, else halfway
        y_next = jnp.where(keep, y1, y)
        f_next = landing.vector_field(t_prev, y_next)
        sample = _smooth_solve._sample(landing, t_prev, y_next, f_next)
        t_next = jnp.minimum(t_next, t_prev + _smooth_solve._switch_edge_cap(sample, width))
        clip = t_next > duration - 100 * jnp.finfo(float).eps * duration
        t_next = jnp.where(
            clip, jnp.where(keep, duration, t_prev + 0.5 * (duration - t_prev)), t_next
        )
        return keep, t_prev, t_next, y1, state1, control_state

    t = jnp.asarray(0.0)
    t_next, control_state = control.init(term, t, duration, y0, None, landing, solver.func, 5)
    solver_state = solver.init(term, t, t_next, y0, landing)
    y, ts, ys = y0, [0.0], [y0]
    while float(t) < duration:
        keep, t, t_next, y1, state1, control_state = attempt(
            t, t_next, y, solver_state, control_state
        )
        if bool(keep):
            y, solver_state = y1, state1
            ts.append(float(t))
            ys.append(y)
    rows = jax.vmap(lambda t, y: _simulate._channels(t, y, landing))(jnp.asarray(ts), jnp.stack(ys))
    expected = _simulate._reduce_rows(landing, jnp.asarray(ts), rows, settings)
    for key, value in expected.items():
        a, b = np.asarray(reduced[key]), np.asarray(value)
        np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b), err_msg=key)
        ok = np.isfinite(b)
        np.testing.assert_allclose(a[ok], b[ok], rtol=CARRIED_RTOL[key], atol=0, err_msg=key)
    first = np.asarray(reduced["first_contact"])
    assert np.all(np.isfinite(first)) and np.all(first > 0)  # every gear touches after the gap


def test_steps_meet_the_switch_at_its_edge():
    """`_smooth_solve._switch_edge_cap`: a closing gear's step ends at an edge of its contact
    switch (or eps / 4 past it). The benchmark's case 77 (experiments/benchmark.toml, seed 0:
    the paper's gear damped 3000/3000/1500, a nose touchdown 19 ms after the first, on a
    sinusoidal deck) at the default tolerances, against exact mode at rtol 1e-12, from the
    benchmark's own arrays and from the same numbers typed in (rounded differently in the
    last bit, another step sequence). Its nose peak was 3.5e-4 off on the first when steps
    went to the switch's centre, and on the second when steps then moved eps at a time inside
    it, where the smooth law's own error is 1e-6 (smooth mode at rtol 1e-11). Measured now:
    3.8e-8 on both."""
    from landing_jax.experiments import benchmark as bm
    from landing_jax.io.config import read_config

    config = Path(__file__).resolve().parents[1] / "experiments" / "benchmark.toml"
    sim, bench = bm.resolve(read_config(config), str(config))
    typed = (
        lj.Touchdown(24.538215965965087, 0.060651522871021504, 0.034163832946187266),
        lj.Deck.sinusoidal(
            1.0012804326813507,
            8.466337636891216,
            5.5880632943087765,
            0.02613954130640896,
            8.457139818825102,
            2.0734911369163367,
            0.003846705716592,
            11.98539791726256,
            1.6299554383781198,
            174.16736105053212,
            2.0036602967791186,
        ),
    )
    settings = lj.SolverSettings(duration_s=0.5, max_steps=384)
    exact = settings.replace(contact="exact", rtol=1e-12, atol=1e-14, max_steps=1536)
    for touchdown, deck in (bm.make_cases(bench, 78, seed=0).case(77), typed):
        got = lj.landing_loads(sim.aircraft, touchdown, deck, settings).peak_force_lb
        ref = lj.landing_loads(sim.aircraft, touchdown, deck, exact).peak_force_lb
        err = np.abs(np.asarray(got) / np.asarray(ref) - 1)
        assert err[2] < 1e-5, err
