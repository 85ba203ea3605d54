"""Spectral deck motion: spectrum area, realised significant amplitudes, RAO limits, keys."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import approx
from scipy import integrate

import landing_jax as lj
from landing_jax import _spectral as sp

LONG_S = 4 * 3600.0  # a four-hour record
DT_S = 0.5


def _record(deck, t):
    """(h, theta, phi) of a Deck on times t, by numpy (independent of Deck.ship_motion)."""
    out = []
    for a, T, psi in (
        (deck.heave_amplitude_ft, deck.heave_period_s, deck.heave_phase_rad),
        (deck.pitch_amplitude_rad, deck.pitch_period_s, deck.pitch_phase_rad),
        (deck.roll_amplitude_rad, deck.roll_period_s, deck.roll_phase_rad),
    ):
        a, w, psi = np.asarray(a), 2 * np.pi / np.asarray(T), np.asarray(psi)
        out.append(np.sin(np.outer(t + float(deck.time_offset_s), w) + psi) @ a)
    return out


G_FT_S2 = 32.174


def ittc_spectrum(w, hs, tp):
    """The ITTC two-parameter (Bretschneider / modified Pierson-Moskowitz) spectrum, as
    published in terms of the modal frequency w_p = 2 pi / T_p (Lewis (ed.), *Principles of
    Naval Architecture* vol. III, SNAME 1989, sec. 2.6; ITTC 1978), written here in NumPy:
    S(w) = (5/16) H_s^2 w_p^4 / w^5 exp(-(5/4) (w_p / w)^4)."""
    wp = 2 * np.pi / tp
    return 5 / 16 * hs**2 * wp**4 / w**5 * np.exp(-1.25 * (wp / w) ** 4)


def ittc_173_691(w, hs, t1):
    """The same spectrum in ITTC's numerical form with the mean period T_1:
    S(w) = 173 H_s^2 / (T_1^4 w^5) exp(-691 / (T_1^4 w^4)) (ITTC 1978)."""
    return 173 * hs**2 / (t1**4 * w**5) * np.exp(-691 / (t1**4 * w**4))


def hand_raos(w, ship):
    """The ship response of landing_jax/_spectral.py's docstring, written out in NumPy from it
    (not from its code): quasi-static response (heave -eta, pitch k cos mu, roll -k sin mu) x
    box-hull Froude-Krylov averaging x e^{-kT} x a 1-DOF oscillator at the encounter frequency."""
    f = lambda x: float(np.asarray(x))
    k = w**2 / G_FT_S2
    mu = np.radians(f(ship.heading_deg))
    u = k * f(ship.length_ft) * abs(np.cos(mu)) / 2
    v = k * f(ship.beam_ft) * abs(np.sin(mu)) / 2
    we = np.abs(w - k * f(ship.speed_ft_s) * np.cos(mu))
    moment = lambda x: 3 * (np.sin(x) - x * np.cos(x)) / x**3
    decay = np.exp(-k * f(ship.draft_ft))

    def oscillator(period, zeta):
        r = we * f(period) / (2 * np.pi)
        return 1 / (1 - r**2 + 2j * f(zeta) * r)

    heave = -1j * np.sinc(u / np.pi) * np.sinc(v / np.pi) * decay
    pitch = k * np.cos(mu) * moment(u) * decay
    roll = -k * np.sin(mu) * moment(v) * decay
    return (
        heave * oscillator(ship.heave_period_s, ship.heave_damping),
        pitch * oscillator(ship.pitch_period_s, ship.pitch_damping),
        roll * oscillator(ship.roll_period_s, ship.roll_damping),
    )


def test_spectrum_is_the_published_ittc_formula():
    """`wave_spectrum` is the hard-coded ITTC formula (to rounding); ITTC's 173/691 form with
    T_1 = 0.772 T_p agrees to the rounding of its three constants (measured 7.7e-3 where S is
    above 1 % of its peak, 1.8e-3 above the modal frequency); the area is H_s^2 / 16 (quad)."""
    hs, tp = 10.0, 9.7
    w = np.linspace(0.2, 5.0, 97)
    got = np.asarray(sp.wave_spectrum(jnp.asarray(w), hs, tp))
    np.testing.assert_allclose(got, ittc_spectrum(w, hs, tp), rtol=1e-12)
    band = got > 1e-2 * got.max()
    np.testing.assert_allclose(got[band], ittc_173_691(w, hs, 0.772 * tp)[band], rtol=1e-2)
    spectrum = lambda x: float(sp.wave_spectrum(np.float64(x), hs, tp))
    m0, _ = integrate.quad(spectrum, 1e-3, 50.0, limit=200)
    assert m0 == approx(hs**2 / 16, rel=1e-6)


def test_raos_are_the_documented_model():
    """`response_operators` equals the NumPy RAOs written from the module's docstring, at the
    default ship's heading and at beam and head seas."""
    w = np.linspace(0.2, 2.5, 47)
    for ship in (lj.ShipRAO(), lj.ShipRAO(heading_deg=90.0), lj.ShipRAO(heading_deg=180.0)):
        got = sp.response_operators(jnp.asarray(w), ship)
        for axis, want in enumerate(hand_raos(w, ship)):
            np.testing.assert_allclose(np.asarray(got[axis]), want, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("sea_state", [3, 5, 6])
def test_realised_significant_amplitudes_match_spectrum(sea_state):
    """2 std of a 4-hour record of each axis within 5% of 2 sqrt(m0) of the continuous
    response spectrum |X|^2 S, with S the published ITTC formula and X the hand RAOs above (both
    NumPy, integrated here with scipy.simpson): the deck's sinusoids against the model they
    discretise."""
    preset = lj.SEA_STATES[sea_state]
    hs, tp = preset.hs_ft, preset.modal_period_s
    ship = lj.ShipRAO()
    deck = lj.sea_state_deck(jax.random.key(sea_state), sea_state)
    t = np.arange(0.0, LONG_S, DT_S)
    realised = [2 * np.std(x) for x in _record(deck, t)]
    wp = 2 * np.pi / tp
    w = np.linspace(0.05 * wp, 20 * wp, 200_001)  # not the deck's band nor its resolution
    spectrum = ittc_spectrum(w, hs, tp)
    raos = hand_raos(w, ship)
    for axis in range(3):
        m0 = integrate.simpson(np.abs(raos[axis]) ** 2 * spectrum, x=w)
        assert realised[axis] == approx(2 * np.sqrt(m0), rel=0.05), axis
    # the wave elevation itself: 4 std = H_s
    omega, a, psi = sp.wave_components(jax.random.key(0), hs, tp)
    eta = np.sin(np.outer(t, np.asarray(omega)) + np.asarray(psi)) @ np.asarray(a)
    assert 4 * np.std(eta) == approx(hs, rel=0.05)


def test_sea_state_presets_in_feet():
    assert lj.SEA_STATES[3].hs_range_ft == approx((0.5 / 0.3048, 1.25 / 0.3048))
    assert lj.SEA_STATES[5].hs_range_ft == approx((2.5 / 0.3048, 4.0 / 0.3048))
    assert lj.SEA_STATES[6].hs_range_ft == approx((4.0 / 0.3048, 6.0 / 0.3048))
    with pytest.raises(ValueError, match="sea_state"):
        lj.sea_state_deck(jax.random.key(0), 7)


def test_same_key_same_motion_other_key_other_motion():
    a = lj.sea_state_deck(jax.random.key(3), 5)
    b = lj.sea_state_deck(jax.random.key(3), 5)
    c = lj.sea_state_deck(jax.random.key(4), 5)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    t = np.linspace(0, 60, 121)
    assert not np.allclose(_record(a, t)[0], _record(c, t)[0])


def test_long_wave_limit_ship_follows_the_surface():
    """In long waves the RAOs tend to the quasi-static response: heave (down) = -eta, pitch =
    slope along the ship, roll = -slope across it."""
    ship = lj.ShipRAO(speed_ft_s=0.0, heading_deg=135.0)
    w = 1e-4
    k = w**2 / lj.GRAVITY_FT_S2
    heave, pitch, roll = (complex(x) for x in sp.response_operators(jnp.asarray(w), ship))
    assert heave == approx(-1j, abs=1e-4)  # damping phase lag 2 zeta w / w_n ~ 6e-5
    assert pitch / k == approx(np.cos(np.radians(135.0)), rel=1e-4)
    assert roll / k == approx(-np.sin(np.radians(135.0)), rel=1e-4)


def test_resonance_and_encounter_frequency():
    """Beam seas at zero speed: roll RAO / wave slope peaks at the roll natural frequency with
    1/(2 zeta) amplification (long-wave excitation, narrow peak); head seas raise w_e."""
    ship = lj.ShipRAO(speed_ft_s=0.0, heading_deg=90.0, beam_ft=1e-3, draft_ft=0.0)
    wn = 2 * np.pi / float(ship.roll_period_s)
    w = jnp.linspace(0.5 * wn, 1.5 * wn, 20001)
    roll = jnp.abs(sp.response_operators(w, ship)[2]) / (w**2 / lj.GRAVITY_FT_S2)
    zeta = float(ship.roll_damping)
    assert float(w[jnp.argmax(roll)]) == approx(wn * np.sqrt(1 - 2 * zeta**2), rel=1e-3)
    assert float(jnp.max(roll)) == approx(1 / (2 * zeta * np.sqrt(1 - zeta**2)), rel=1e-4)
    head = lj.ShipRAO(speed_ft_s=20.0, heading_deg=180.0)
    w0 = 0.6
    assert float(sp.encounter_frequency(w0, head)) == approx(w0 + w0**2 / lj.GRAVITY_FT_S2 * 20.0)


def test_time_offset_shifts_the_motion():
    deck = lj.sea_state_deck(jax.random.key(9), 4, time_offset_s=0.0)
    later = lj.sea_state_deck(jax.random.key(9), 4, time_offset_s=123.0)
    t = jnp.asarray(2.5)
    np.testing.assert_allclose(
        np.asarray(later.ship_motion(t)[0]),
        np.asarray(deck.ship_motion(t + 123.0)[0]),
        rtol=1e-12,
        atol=1e-12,
    )


def test_deck_is_vmappable_over_keys_and_sea():
    keys = jax.random.split(jax.random.key(0), 4)
    hs = jnp.asarray([3.0, 5.0, 8.0, 12.0])
    decks = jax.vmap(lambda k, h: lj.spectral_deck(k, h, 9.7, n_components=16))(keys, hs)
    assert decks.heave_amplitude_ft.shape == (4, 16)
    sig = np.asarray(sp.deck_significant_amplitudes(decks)[0])
    # amplitudes scale with H_s for the same frequencies; with jitter, roughly
    assert np.all(np.diff(sig) > 0)
