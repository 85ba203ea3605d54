"""vmap over cases equals a loop; failures raise instead of returning garbage; kinematics."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import EXACT, SMOOTH, approx, damped, moving_deck

import landing_jax as lj


def _cases(n=64):
    rng = np.random.default_rng(0)
    cases = []
    for i in range(n):
        td = lj.Touchdown.from_degrees(
            sink_rate_ft_s=rng.uniform(8, 24),
            pitch_deg=rng.uniform(-1, 6),
            roll_deg=rng.uniform(-3, 3),
            pitch_rate_deg_s=rng.uniform(-2, 2),
            gap_ft=0.0 if i % 4 else 0.2,
        )
        deck = (
            lj.Deck.still()
            if i % 3 == 0
            else lj.Deck.sinusoidal(
                heave_amplitude_ft=rng.uniform(0, 4),
                heave_period_s=rng.uniform(6, 12),
                heave_phase_rad=rng.uniform(0, 6.28),
                pitch_amplitude_rad=np.deg2rad(rng.uniform(0, 2)),
                pitch_period_s=7.0,
                roll_amplitude_rad=np.deg2rad(rng.uniform(0, 3)),
                roll_period_s=9.0,
                touchdown_aft_ft=rng.uniform(0, 200),
            )
        )
        cases.append((td, deck))
    return cases


# Batched vs one-at-a-time smooth solves, relative error (measured, default rtol 1e-7, 64 cases,
# commit 668ac24): median 1.2e-12 / max 5.1e-6 peak force, 3.2e-12 / 5.2e-6 stroke,
# 2.8e-16 / 8.5e-9 first contact, 1.8e-12 / 4.9e-6 smooth peak (docs/accuracy.md; on commit
# 1638e96 the medians were ~4e-11 and the smooth peak's max 1.2e-4). XLA's vectorised kernels
# differ from the scalar ones in the last bit and adaptive step control turns that into a
# different step sequence, so agreement is to the solver tolerance, not bitwise
# (tests/test_batch.py pins the bitwise batch-kernel cases). Field: (max, median), ~10x.
SMOOTH_BATCH_RTOL = {
    "peak_force_lb": (5e-5, 2e-11),
    "peak_stroke_ft": (5e-5, 4e-11),
    "first_contact_s": (1e-7, 1e-14),
    "smooth_peak_force_lb": (5e-5, 2e-11),
}


def _relative_errors(batched, one_by_one, field):
    errs = []
    for i, one in enumerate(one_by_one):
        a, b = np.asarray(getattr(batched, field))[i], np.asarray(getattr(one, field))
        np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b), err_msg=f"case {i} {field}")
        ok = np.isfinite(b) & (b != 0)
        errs.append(np.max(np.abs(a[ok] - b[ok]) / np.abs(b[ok])) if ok.any() else 0.0)
    return np.asarray(errs)


def test_vmap_equals_loop(kolar):
    ac = damped(kolar)
    cases = _cases()
    batched = lj.batch_loads(ac, lj.CaseBatch.stack(cases), SMOOTH)
    one_by_one = [lj.landing_loads(ac, td, deck, SMOOTH) for td, deck in cases]
    for field, (rtol, median) in SMOOTH_BATCH_RTOL.items():
        errs = _relative_errors(batched, one_by_one, field)
        assert errs.max() < rtol, (field, errs.max())
        assert np.median(errs) < median, (field, np.median(errs))
    # the batch really is mixed: some gear never touches within the window in some case
    assert np.any(~np.isfinite(np.asarray(batched.first_contact_s)))


def test_vmapped_histories_equal_each_cases_simulate(kolar):
    """`jax.vmap(lj.simulate)`: each case's history on the output grid and its loads as its own
    `simulate` gives them, to the batch tolerances above (the step history is a loop buffer,
    written in place: `_smooth_solve`), the force history relative to the case's peak."""
    ac = damped(kolar)
    cases = _cases()[:8]
    batch = lj.CaseBatch.stack(cases)
    trajs = eqx.filter_jit(jax.vmap(lambda td, dk: lj.simulate(ac, td, dk, SMOOTH)))(
        batch.touchdown, batch.deck
    )
    for i, (td, deck) in enumerate(cases):
        one = lj.simulate(ac, td, deck, SMOOTH)
        peak = np.max(np.asarray(one.force_lb))
        err = np.max(np.abs(np.asarray(trajs.force_lb)[i] - np.asarray(one.force_lb))) / peak
        assert err < 5e-5, (i, err)
        np.testing.assert_allclose(np.asarray(trajs.q)[i], np.asarray(one.q), rtol=0, atol=1e-5)
    for field, (rtol, _) in SMOOTH_BATCH_RTOL.items():
        one_by_one = [lj.landing_loads(ac, td, deck, SMOOTH) for td, deck in cases]
        assert _relative_errors(trajs.loads, one_by_one, field).max() < rtol, field


def test_no_deck_the_still_deck_and_weak_types_share_one_compiled_solve(kolar):
    """No deck is the still deck (a one-component sinusoid of zero amplitude), and a weakly
    typed leaf (`eqx.tree_at(..., jnp.full(3, x))`) is made strong before the compiled solve:
    `landing_loads` with no deck, `Deck.still()`, a sinusoidal deck and a weakly typed aircraft
    runs one program (test_vmap_equals_loop's, so at most one new compile here), and the same
    landing gives the same numbers, bit for bit, however it was passed."""
    from landing_jax import _simulate

    compiled = _simulate._landing_loads._cached._cache_size
    ac = damped(kolar)
    td, deck = _cases()[1]
    before = compiled()
    none = lj.landing_loads(ac, td, None, SMOOTH)
    still = lj.landing_loads(ac, td, lj.Deck.still(), SMOOTH)
    lj.landing_loads(ac, td, deck, SMOOTH)
    weak = jnp.full(3, 2000.0)
    assert weak.aval.weak_type
    edit = lambda c: eqx.tree_at(lambda a: a.gear.damping_lb_s_ft, ac, c)
    strong = lj.landing_loads(edit(jnp.asarray(np.full(3, 2000.0))), td, None, SMOOTH)
    weakly = lj.landing_loads(edit(weak), td, None, SMOOTH)
    assert compiled() - before <= 1
    for field in ("peak_force_lb", "peak_stroke_ft", "first_contact_s"):
        np.testing.assert_array_equal(np.asarray(getattr(none, field)), getattr(still, field))
        np.testing.assert_array_equal(np.asarray(getattr(weakly, field)), getattr(strong, field))
    assert float(none.peak_force_lb[0]) > 1e4


def test_exact_vmap_equals_loop(kolar):
    """Exact mode batched with the aircraft shared (unbatched) across cases agrees with single
    solves at ~10x the measured differences (docs/accuracy.md). Case 19's nose
    touches down at 0.258 s, late in the window, after the mains' phases: a per-gear event list
    under vmap once found spurious events there; the single signed-margin event does not."""
    ac = damped(kolar)
    cases = [_cases()[i] for i in (0, 5, 19, 22, 40)]
    batched = lj.batch_loads(ac, lj.CaseBatch.stack(cases), EXACT)
    one_by_one = [lj.landing_loads(ac, td, deck, EXACT) for td, deck in cases]
    # docs/accuracy.md: measured 7.3e-13, 6.9e-13 and 1.9e-14 relative (commit 1638e96)
    for field, rtol in (
        ("peak_force_lb", 7e-12),
        ("peak_stroke_ft", 7e-12),
        ("first_contact_s", 2e-13),
    ):
        assert _relative_errors(batched, one_by_one, field).max() < rtol, field
    np.testing.assert_allclose(np.asarray(batched.first_contact_s)[2, 2], 0.25795, atol=1e-5)


def test_max_steps_exhausted_raises(kolar):
    s = SMOOTH.replace(max_steps=16)
    with pytest.raises(eqx.EquinoxRuntimeError, match="maximum number of solver steps"):
        jax.block_until_ready(lj.landing_loads(kolar, lj.Touchdown(24.6), None, s))


def _nan_at(tree, where):
    """`tree` with the leaf `where` picks multiplied by NaN (its dtype and shape kept, so the
    solve is the program the finite case compiles)."""
    return eqx.tree_at(where, tree, where(tree) * np.nan)


@pytest.mark.parametrize(
    "what", ["aircraft", "touchdown", "deck"], ids=["aircraft", "touchdown", "deck"]
)
def test_non_finite_parameters_raise(kolar, what):
    """docs/accuracy.md, "Failures are loud": a NaN parameter is named (aircraft, touchdown or
    deck) before the solve, not reported as the solver's step cap it would otherwise hit. The
    case is test_vmap_equals_loop's second (a sinusoidal deck): its compiled solve is reused."""
    ac = damped(kolar)
    td, deck = _cases(2)[1]
    if what == "aircraft":
        ac = _nan_at(ac, lambda a: a.weight_lb)
    elif what == "touchdown":
        td = _nan_at(td, lambda t: t.sink_rate_ft_s)
    else:
        deck = _nan_at(deck, lambda d: d.heave_amplitude_ft)
    message = rf"landing_jax\.simulate: a non-finite \(NaN or inf\) {what} parameter"
    with pytest.raises(eqx.EquinoxRuntimeError, match=message):
        lj.landing_loads(ac, td, deck, SMOOTH)
    status = lj.landing_loads(ac, td, deck, SMOOTH, throw=False).status
    assert lj.Status(int(status)) == lj.Status[f"non_finite_{what}"]


def test_failure_inside_a_users_jit_raises_through_error_if(kolar):
    """Inside the caller's trace the status cannot be read on the host: `eqx.error_if` raises
    the same message when the compiled program runs (under `jax.jit`, as a JaxRuntimeError)."""
    bad = _nan_at(kolar, lambda a: a.weight_lb)
    peak = jax.jit(lambda a: lj.landing_loads(a, lj.Touchdown(24.6), None, SMOOTH).peak_force_lb)
    with pytest.raises(
        jax.errors.JaxRuntimeError, match=r"a non-finite \(NaN or inf\) aircraft parameter"
    ):
        jax.block_until_ready(peak(bad))


def test_non_finite_state_is_reported():
    """A gear force that went infinite (what no finite parameter set should produce, so it is
    fed in as solver rows here) fails the case as `non_finite`, with its message, instead of
    returning an infinite peak; the same rows made finite are `ok`."""
    from landing_jax import _status
    from landing_jax._simulate import _loads, _reduce_rows

    @eqx.filter_jit  # one small compile; eager bisection is slow
    def loads(landing, t, rows, settings, n_steps, status):
        return _loads(landing, _reduce_rows(landing, t, rows, settings), n_steps, status)

    ac = lj.kolar2003()
    landing = lj.Landing.build(ac, lj.Touchdown(24.6), lj.Deck.still())
    t = jnp.linspace(0.0, 0.3, 7)
    force = 1e4 * jnp.outer(jnp.sin(10 * t), jnp.ones(3))
    rows = dict(
        force=force,
        force_rate=1e5 * jnp.outer(jnp.cos(10 * t), jnp.ones(3)),
        stroke=force / 3e5,
        stroke_rate=jnp.outer(jnp.cos(10 * t), jnp.ones(3)) / 3,
    )
    ok = _status.code(lj.Status.ok)
    good = loads(landing, t, rows, SMOOTH, jnp.asarray(7), ok)
    assert lj.Status(int(good.status)) == lj.Status.ok
    assert float(good.peak_force_lb[0]) == approx(1e4, rel=2e-2)  # sin(10 t) peaks at t = 0.157
    rows["force"] = force.at[3, 1].set(jnp.inf)
    bad = loads(landing, t, rows, SMOOTH, jnp.asarray(7), ok)
    assert lj.Status(int(bad.status)) == lj.Status.non_finite
    np.testing.assert_array_equal(np.asarray(bad.peak_force_lb), 0.0)  # placeholders
    with pytest.raises(eqx.EquinoxRuntimeError, match="non-finite gear force or stroke"):
        _status.raise_if_failed(bad, bad.status)


def test_exact_mode_refuses_float32(kolar):
    """docs/accuracy.md, float32: exact mode raises before tracing (its event root finder works
    to 1e-13), naming the fix; smooth mode is not refused."""
    with jax.enable_x64(False):
        with pytest.raises(ValueError, match=r"contact = 'exact' needs float64.*jax_enable_x64"):
            lj.landing_loads(kolar, lj.Touchdown(24.6), None, EXACT)


def test_deck_velocity_enters_stroke_rate(kolar):
    """delta_dot from `strokes` equals the time derivative of delta on a moving deck."""
    td = lj.Touchdown.from_degrees(20.0, 2.0, 1.0)
    landing = lj.Landing.build(kolar, td, moving_deck())
    y = jnp.asarray([0.01, 0.03, -0.01, 18.0, 0.1, -0.2])
    _, rate = landing.strokes(0.37, y)
    f = lambda t: landing.strokes(t, y.at[:3].add(y[3:] * (t - 0.37)))[0]
    h = 1e-6
    np.testing.assert_allclose(rate, (f(0.37 + h) - f(0.37 - h)) / (2 * h), rtol=1e-7)
    # and the deck's own velocity is part of it: the moving deck's rate less the still deck's is
    # -d_i'(t), docs/conventions.md's d_i = h - X_i theta_s + Y_i phi_s differentiated by hand
    # for helpers.moving_deck (X_i = x_i - 150 ft, Y_i = y_i + 5 ft; A sin(2 pi t / T + psi))
    still = lj.Landing.build(kolar, td, lj.Deck.still())
    rate_of = lambda amp, period, phase: (
        amp * 2 * np.pi / period * np.cos(2 * np.pi * 0.37 / period + phase)
    )
    heave = rate_of(3.0, 8.0, 0.4)
    pitch = rate_of(np.deg2rad(1.5), 6.0, -0.7)
    roll = rate_of(np.deg2rad(3.0), 9.0, 1.0)
    a, b, c = 12.2867, 1.6167, 12.7933  # the paper's layout: gears (LM, RM, N)
    x, yy = np.array([-b, -b, a]), np.array([-c / 2, c / 2, 0.0])
    deck_rate = heave - (x - 150.0) * pitch + (yy + 5.0) * roll
    np.testing.assert_allclose(
        np.asarray(rate) - np.asarray(still.strokes(0.37, y)[1]), -deck_rate, rtol=1e-12
    )
    assert np.min(np.abs(deck_rate)) > 1.0  # ft/s: the deck's part is no rounding error


def test_lowest_gear_touches_first(kolar):
    """Attitude decides the order: nose-down pitch puts the nose gear down first."""
    landing = lj.Landing.build(
        kolar, lj.Touchdown.from_degrees(10.0, pitch_deg=-2.0), lj.Deck.still()
    )
    stroke, _ = landing.strokes(
        0.0, lj.Touchdown.from_degrees(10.0, pitch_deg=-2.0).initial_state()
    )
    assert kolar.gear_names[int(jnp.argmax(stroke))] == "nose"
    assert float(jnp.max(stroke)) == 0.0


def test_gravity_with_partial_lift(kolar):
    """lift_ratio < 1 adds m g (1 - lift_ratio) in free flight: z'' = g (1 - L/W)."""
    ac = eqx.tree_at(lambda a: a.lift_ratio, kolar, jnp.asarray(0.25))
    td = lj.Touchdown(gap_ft=10.0)
    landing = lj.Landing.build(ac, td, lj.Deck.still())
    acc = landing.free_flight_acceleration(landing.initial_state(td))
    np.testing.assert_allclose(acc, [0.75 * lj.GRAVITY_FT_S2, 0, 0], rtol=1e-14)


def test_variants_are_chosen_once_and_compile_once(kolar):
    """The contact and kinematics variants are types in the landing's pytree structure: a
    landing built twice from equal settings is tree-equal, and a jitted vector field traces
    once per contact law (another active set reuses the exact law's trace). All three gears
    deep in contact: the accelerations are the hand-written M q_ddot = -sum_i F_i g_i with
    F_i = k_i delta_i + c_i delta_dot_i on the active gears, and the smooth law, well past its
    switch, gives the exact law's numbers."""
    ac = damped(kolar)
    td = lj.Touchdown.from_degrees(20.0, 2.0, 1.0)
    y = jnp.asarray([0.6, 0.01, -0.005, 18.0, 0.1, -0.2])
    vf = eqx.filter_jit(
        eqx.debug.assert_max_traces(lambda lnd: lnd.vector_field(0.0, y), max_traces=2)
    )
    smooth = [lj.Landing.build(ac, td, lj.Deck.still(), SMOOTH) for _ in range(2)]
    assert eqx.tree_equal(smooth[0], smooth[1])
    exact = lj.Landing.build(ac, td, lj.Deck.still(), EXACT)
    sets = (np.array([True, True, True]), np.array([True, False, True]))
    out = [vf(lnd) for lnd in smooth] + [vf(exact.with_active(jnp.asarray(a))) for a in sets]
    x, yy = np.asarray(ac.gear_x_ft), np.asarray(ac.gear_y_ft)
    k, c = np.asarray(ac.gear.stiffness_lb_ft), np.asarray(ac.gear.damping_lb_s_ft)
    z, theta, phi, z_dot, theta_dot, phi_dot = np.asarray(y)
    delta = z - x * theta + yy * phi - float(exact.stroke_datum_ft)
    assert np.all(delta > 0.2)  # far past the switch (half-width 1e-3 ft)
    for a, got in zip(sets, out[2:]):
        f = np.where(a, k * delta + c * (z_dot - x * theta_dot + yy * phi_dot), 0.0)
        mass = float(ac.weight_lb) / lj.GRAVITY_FT_S2
        want = [-f.sum() / mass, (f * x).sum() / 19_000.0, -(f * yy).sum() / 5_200.0]
        np.testing.assert_allclose(np.asarray(got)[3:], want, rtol=1e-13)
    np.testing.assert_allclose(np.asarray(out[0]), np.asarray(out[2]), rtol=1e-15)
    np.testing.assert_array_equal(np.asarray(out[0]), np.asarray(out[1]))


def test_exact_two_separations_microseconds_apart(kolar):
    """The right and left mains separate 4.4e-6 s apart (benchmark case 833): the event margin
    has a kink at its root there, on which a Newton event finder cycled to its step cap. Exact
    (bisection) agrees with smooth to the smooth law's accuracy, batched or alone."""
    ac = damped(kolar)
    td = lj.Touchdown(12.410411607664098, 0.01358536090028452, -0.0012778895131561768)
    deck = lj.Deck.sinusoidal(
        heave_amplitude_ft=0.0078090730928565,
        heave_period_s=9.399556607911613,
        heave_phase_rad=5.089137224083668,
        pitch_amplitude_rad=0.0027753434621316506,
        pitch_period_s=6.872879344829973,
        pitch_phase_rad=0.2972448443773522,
        roll_amplitude_rad=0.03419193279436677,
        roll_period_s=12.625961865058722,
        roll_phase_rad=6.254917053469875,
        touchdown_aft_ft=106.68301136276956,
        touchdown_starboard_ft=-3.785710906329464,
    )
    traj = lj.simulate(ac, td, deck, EXACT)  # the shared settings: no extra compile
    events = np.asarray(traj.contact_change_s)
    events = events[np.isfinite(events)]
    assert len(events) >= 5 and 0 < events[4] - events[3] < 1e-5  # the two separations
    smooth = lj.landing_loads(ac, td, deck, SMOOTH)
    np.testing.assert_allclose(traj.loads.peak_force_lb, smooth.peak_force_lb, rtol=1e-4)
