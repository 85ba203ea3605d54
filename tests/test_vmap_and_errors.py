"""vmap over cases equals a loop; failures raise instead of returning garbage; kinematics."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import landing_jax as lj
from helpers import SMOOTH, damped, moving_deck


def _cases(n=64):
    rng = np.random.default_rng(0)
    cases = []
    for i in range(n):
        td = lj.Touchdown.from_degrees(
            sink_rate_ft_s=rng.uniform(8, 24), pitch_deg=rng.uniform(-1, 6),
            roll_deg=rng.uniform(-3, 3), pitch_rate_deg_s=rng.uniform(-2, 2),
            gap_ft=0.0 if i % 4 else 0.2,
        )  # fmt: skip
        deck = lj.Deck.still() if i % 3 == 0 else lj.Deck.sinusoidal(
            heave_amplitude_ft=rng.uniform(0, 4), heave_period_s=rng.uniform(6, 12),
            heave_phase_rad=rng.uniform(0, 6.28), pitch_amplitude_rad=np.deg2rad(rng.uniform(0, 2)),
            pitch_period_s=7.0, roll_amplitude_rad=np.deg2rad(rng.uniform(0, 3)), roll_period_s=9.0,
            touchdown_aft_ft=rng.uniform(0, 200),
        )  # fmt: skip
        cases.append((td, deck))
    return cases


def test_vmap_equals_loop(kolar):
    ac = damped(kolar)
    cases = _cases()
    batch = lj.CaseBatch.stack(cases)
    batched = lj.batch_loads(ac, batch, SMOOTH)
    for i, (td, deck) in enumerate(cases):
        one = lj.landing_loads(ac, td, deck, SMOOTH)
        for field in ("peak_force_lb", "peak_stroke_ft", "first_contact_s", "smooth_peak_force_lb"):
            np.testing.assert_allclose(
                getattr(batched, field)[i], getattr(one, field), rtol=1e-12, atol=1e-12
            )
    # the batch really is mixed: some gear never touches within the window in some case
    assert np.any(~np.isfinite(np.asarray(batched.first_contact_s)))


def test_max_steps_exhausted_raises(kolar):
    s = SMOOTH.replace(max_steps=16)
    with pytest.raises(Exception, match="maximum number of solver steps"):
        jax.block_until_ready(lj.landing_loads(kolar, lj.Touchdown(24.6), None, s))


def test_non_finite_parameters_raise(kolar):
    bad = eqx.tree_at(lambda a: a.weight_lb, kolar, jnp.asarray(jnp.nan))
    with pytest.raises(Exception):
        jax.block_until_ready(lj.landing_loads(bad, lj.Touchdown(24.6), None, SMOOTH))


def test_deck_velocity_enters_stroke_rate(kolar):
    """delta_dot from `strokes` equals the time derivative of delta on a moving deck."""
    td = lj.Touchdown.from_degrees(20.0, 2.0, 1.0)
    landing = lj.Landing.build(kolar, td, moving_deck())
    y = jnp.asarray([0.01, 0.03, -0.01, 18.0, 0.1, -0.2])
    _, rate = landing.strokes(0.37, y)
    f = lambda t: landing.strokes(t, y.at[:3].add(y[3:] * (t - 0.37)))[0]  # noqa: E731
    h = 1e-6
    np.testing.assert_allclose(rate, (f(0.37 + h) - f(0.37 - h)) / (2 * h), rtol=1e-7)
    # and the deck's own velocity is part of it: a still deck gives a different rate
    still = lj.Landing.build(kolar, td, lj.Deck.still())
    assert not np.allclose(still.strokes(0.37, y)[1], rate)


def test_lowest_gear_touches_first(kolar):
    """Attitude decides the order: nose-down pitch puts the nose gear down first."""
    landing = lj.Landing.build(kolar, lj.Touchdown.from_degrees(10.0, pitch_deg=-2.0), lj.Deck.still())
    stroke, _ = landing.strokes(0.0, lj.Touchdown.from_degrees(10.0, pitch_deg=-2.0).initial_state())
    assert kolar.gear_names[int(jnp.argmax(stroke))] == "nose"
    assert float(jnp.max(stroke)) == 0.0


def test_gravity_with_partial_lift(kolar):
    """lift_ratio < 1 adds m g (1 - lift_ratio) in free flight: z'' = g (1 - L/W)."""
    ac = eqx.tree_at(lambda a: a.lift_ratio, kolar, jnp.asarray(0.25))
    landing = lj.Landing.build(ac, lj.Touchdown(gap_ft=10.0), lj.Deck.still())
    acc = landing.free_flight_acceleration()
    np.testing.assert_allclose(acc, [0.75 * lj.GRAVITY_FT_S2, 0, 0], rtol=1e-14)
