"""Irregular-sea deck motion: a wave spectrum through simple ship RAOs, as sums of sinusoids.

**Sea.** The ITTC two-parameter (Bretschneider / modified Pierson-Moskowitz) spectrum of wave
elevation in terms of significant wave height H_s (ft) and modal (peak) period T_p (s),

    S(w) = (5 / 16) H_s^2 w_p^4 / w^5  exp(-5/4 (w_p / w)^4),   w_p = 2 pi / T_p,

(ITTC 1978; Lewis (ed.), *Principles of Naval Architecture* vol. III, SNAME 1989, sec. 2.6),
whose area is m_0 = H_s^2 / 16 exactly, so H_s = 4 sqrt(m_0).

**Discretisation.** The band [0.5, 4] w_p is split into N equal bins; component k sits at a
random frequency inside bin k (jitter, so the sum does not repeat with period 2 pi / dw) with
amplitude a_k = sqrt(2 S(w_k) dw) and a uniformly random phase; both come from a JAX PRNG key.
The realised elevation variance is sum a_k^2 / 2 ~ m_0.

**Ship response (RAOs).** A deliberately simple, documented model, not a strip theory: for a
long-crested wave a sin(w t + psi) at the ship's motion centre travelling at heading mu relative
to the bow (180 deg = head seas), wave number k = w^2 / g (deep water):

1. quasi-static response (the ship follows the surface): heave (down) = -eta, pitch (bow-up) =
   the surface slope along the ship k a cos mu, roll (starboard-down) = minus the slope across
   it, -k a sin mu;
2. times the Froude-Krylov averaging of a box-shaped hull of length L, beam B and draft T over
   its waterplane (Journee & Massie, *Offshore Hydromechanics*, TU Delft 2001, ch. 6;
   Faltinsen, *Sea Loads on Ships and Offshore Structures*, 1990, ch. 3): heave
   sinc(u) sinc(v) e^{-kT}, pitch 3 (sin u - u cos u) / u^3 e^{-kT}, roll
   3 (sin v - v cos v) / v^3 e^{-kT}, with u = k L |cos mu| / 2, v = k B |sin mu| / 2 (each -> 1
   in long waves);
3. times a one-degree-of-freedom mass-spring-damper transfer 1 / (1 - r^2 + 2 i zeta r),
   r = w_e / w_n, with each axis's natural period and damping ratio (Journee & Massie ch. 6);
4. at the encounter frequency w_e = w - k U cos mu of a ship making U ft/s.

So each axis of the deck is sum_k |X_k| a_k sin(w_e,k t + psi_k + arg X_k), one Deck component
per wave component (all three axes share the wave phases, so they are correlated as at sea).
The default `ShipRAO` is a frigate-sized ship (about 130 m); every number is a parameter.

Sea states (NATO sea-state table, open-ocean North Atlantic; Lee & Bales 1984, as quoted in
STANAG 4194): significant wave height ranges SS3 0.5-1.25 m, SS4 1.25-2.5 m, SS5 2.5-4 m,
SS6 4-6 m, most probable modal periods 7.5, 8.8, 9.7 and 12.4 s. `SEA_STATES` holds them in ft;
the modal-period band drawn for cases (x0.8 to x1.25 of the most probable) is our choice.
"""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._aircraft import GRAVITY_FT_S2
from ._deck import Deck

FT_PER_M = 1.0 / 0.3048
KNOT_FT_S = 1852.0 / 3600.0 * FT_PER_M
BAND = (0.5, 4.0)
"""Discretised frequency band, in units of the modal frequency w_p."""
DEFAULT_COMPONENTS = 64
MAX_COMPONENTS = 4096
"""Most sinusoids per axis of a config's spectral deck."""
MAX_HS_FT = 65.0
"""Largest significant wave height a config may give (ft)."""


@dataclasses.dataclass(frozen=True)
class SeaState:
    """A named sea state: significant wave height range (ft) and modal period (s)."""

    number: int
    hs_range_ft: tuple[float, float]
    modal_period_s: float
    modal_period_range_s: tuple[float, float]

    @property
    def hs_ft(self) -> float:
        """Mid-range significant wave height (ft): the value one realisation uses by default."""
        return 0.5 * (self.hs_range_ft[0] + self.hs_range_ft[1])


def _sea_state(number, hs_m, tp_s):
    lo, hi = hs_m
    return SeaState(number, (lo * FT_PER_M, hi * FT_PER_M), tp_s, (0.8 * tp_s, 1.25 * tp_s))


SEA_STATES = {
    3: _sea_state(3, (0.5, 1.25), 7.5),
    4: _sea_state(4, (1.25, 2.5), 8.8),
    5: _sea_state(5, (2.5, 4.0), 9.7),
    6: _sea_state(6, (4.0, 6.0), 12.4),
}
"""Sea states 3-6 (NATO table): H_s ranges in ft, most probable modal periods in s."""


def sea_state_preset(sea_state: int) -> SeaState:
    if sea_state not in SEA_STATES:
        raise ValueError(f"sea_state = {sea_state!r}: expected one of {sorted(SEA_STATES)}")
    return SEA_STATES[sea_state]


class ShipRAO(eqx.Module):
    """Parameters of the simple ship response model (see the module docstring); all leaves.

    **Fields:** `length_ft`, `beam_ft`, `draft_ft` (box hull), `heave_period_s`,
    `pitch_period_s`, `roll_period_s` (natural periods), `heave_damping`, `pitch_damping`,
    `roll_damping` (damping ratios zeta), `heading_deg` (wave direction relative to the bow,
    180 = head seas), `speed_ft_s` (ship speed U).
    """

    length_ft: Float[Array, ""] = 427.0  # 130 m
    beam_ft: Float[Array, ""] = 49.0  # 15 m
    draft_ft: Float[Array, ""] = 15.0  # 4.6 m
    heave_period_s: Float[Array, ""] = 6.5
    pitch_period_s: Float[Array, ""] = 6.0
    roll_period_s: Float[Array, ""] = 11.0
    heave_damping: Float[Array, ""] = 0.3
    pitch_damping: Float[Array, ""] = 0.3
    roll_damping: Float[Array, ""] = 0.1
    heading_deg: Float[Array, ""] = 150.0
    speed_ft_s: Float[Array, ""] = 10.0 * KNOT_FT_S


def _sinc(x):
    safe = jnp.where(jnp.abs(x) < 1e-4, 1.0, x)
    return jnp.where(jnp.abs(x) < 1e-4, 1.0 - x * x / 6.0, jnp.sin(safe) / safe)


def _complex(x):
    """Real array `x` as the complex dtype of its width (float64 -> complex128): the cast that
    standard dtype promotion applies before real-complex arithmetic, written out so that strict
    promotion accepts it with the same numbers. A Python number (weakly typed) is left as is."""
    if isinstance(x, int | float):
        return x
    return x.astype(np.promote_types(x.dtype, np.complex64))


def _moment_factor(x):
    """3 (sin x - x cos x) / x^3: the first moment of e^{ikx} over a box, normalised to 1."""
    safe = jnp.where(jnp.abs(x) < 1e-2, 1.0, x)
    exact = 3.0 * (jnp.sin(safe) - safe * jnp.cos(safe)) / safe**3
    return jnp.where(jnp.abs(x) < 1e-2, 1.0 - x * x / 10.0, exact)


def wave_spectrum(omega_rad_s, hs_ft, modal_period_s):
    """ITTC two-parameter spectrum S(w) (ft^2 s / rad); area H_s^2 / 16."""
    wp = 2.0 * jnp.pi / modal_period_s
    w = jnp.maximum(omega_rad_s, 1e-6)
    return 5.0 / 16.0 * hs_ft**2 * wp**4 / w**5 * jnp.exp(-1.25 * (wp / w) ** 4)


def encounter_frequency(omega_rad_s, ship: ShipRAO):
    """w_e = w - k U cos mu (rad/s), k = w^2 / g."""
    k = omega_rad_s**2 / GRAVITY_FT_S2
    return omega_rad_s - k * ship.speed_ft_s * jnp.cos(jnp.deg2rad(ship.heading_deg))


def response_operators(omega_rad_s, ship: ShipRAO):
    """Complex RAOs (heave ft/ft, pitch rad/ft, roll rad/ft) at wave frequency w (rad/s).

    The motion of an axis is Re-part of X a e^{i(w_e t + psi)} in the sine convention: a wave
    component a sin(w t + psi) gives |X| a sin(w_e t + psi + arg X).
    """
    w = omega_rad_s
    k = w**2 / GRAVITY_FT_S2
    mu = jnp.deg2rad(ship.heading_deg)
    c, s = jnp.cos(mu), jnp.sin(mu)
    u = k * ship.length_ft * jnp.abs(c) / 2.0
    v = k * ship.beam_ft * jnp.abs(s) / 2.0
    depth = jnp.exp(-k * ship.draft_ft)
    we = jnp.abs(encounter_frequency(w, ship))

    def oscillator(period, zeta):
        r = we * period / (2.0 * jnp.pi)
        return 1.0 / (cx(1.0 - r**2) + 2j * cx(zeta) * cx(r))

    cx = _complex
    heave = (
        -1j
        * cx(_sinc(u))
        * cx(_sinc(v))
        * cx(depth)
        * oscillator(ship.heave_period_s, ship.heave_damping)
    )
    pitch = cx(k * c * _moment_factor(u) * depth) * oscillator(
        ship.pitch_period_s, ship.pitch_damping
    )
    roll = cx(-k * s * _moment_factor(v) * depth) * oscillator(
        ship.roll_period_s, ship.roll_damping
    )
    return heave, pitch, roll


def wave_components(key, hs_ft, modal_period_s, n_components: int = DEFAULT_COMPONENTS):
    """(w_k rad/s, a_k ft, psi_k rad), shape (N,): random-phase discretisation of S(w)."""
    wp = 2.0 * jnp.pi / modal_period_s
    lo, hi = BAND[0] * wp, BAND[1] * wp
    dw = (hi - lo) / n_components
    k_jitter, k_phase = jax.random.split(key)
    u = jax.random.uniform(k_jitter, (n_components,), dtype=float)
    omega = lo + (jnp.arange(n_components, dtype=u.dtype) + u) * dw
    amplitude = jnp.sqrt(2.0 * wave_spectrum(omega, hs_ft, modal_period_s) * dw)
    phase = jax.random.uniform(k_phase, (n_components,), dtype=float, maxval=2.0 * jnp.pi)
    return omega, amplitude, phase


def spectral_deck(
    key,
    hs_ft,
    modal_period_s,
    ship: ShipRAO | None = None,
    n_components: int = DEFAULT_COMPONENTS,
    touchdown_aft_ft=150.0,
    touchdown_starboard_ft=0.0,
    time_offset_s=0.0,
) -> Deck:
    """One realisation of irregular-sea deck motion as a `Deck` with N components per axis.

    Pure and vmappable over `key`, `hs_ft`, `modal_period_s`, the `ship` leaves and the offsets.
    `time_offset_s` is the touchdown time within the ship's motion; `touchdown_aft_ft` the
    landing spot's distance aft of the ship's motion centre (150 ft: a frigate's flight deck).
    """
    ship = ShipRAO() if ship is None else ship
    omega, a, psi = wave_components(key, hs_ft, modal_period_s, n_components)
    we = encounter_frequency(omega, ship)
    # a component met "backwards" (w_e < 0, following seas): sin(-|w| t + p) = sin(|w| t + pi - p)
    backwards = we < 0
    period = 2.0 * jnp.pi / jnp.maximum(jnp.abs(we), 1e-6)
    axes = []
    for rao in response_operators(omega, ship):
        p = psi + jnp.angle(rao)
        axes += [a * jnp.abs(rao), period, jnp.where(backwards, jnp.pi - p, p)]
    s = lambda x: jnp.asarray(x, float)
    return Deck(*axes, s(touchdown_aft_ft), s(touchdown_starboard_ft), s(time_offset_s))


def sea_state_deck(
    key,
    sea_state: int = 5,
    hs_ft=None,
    modal_period_s=None,
    ship: ShipRAO | None = None,
    n_components: int = DEFAULT_COMPONENTS,
    touchdown_aft_ft=150.0,
    touchdown_starboard_ft=0.0,
    time_offset_s=0.0,
) -> Deck:
    """One realisation of sea state 3-6 deck motion (mid-range H_s, most probable T_p unless
    given); see [`spectral_deck`][]. Same key, same motion."""
    preset = sea_state_preset(sea_state)
    hs = preset.hs_ft if hs_ft is None else hs_ft
    tp = preset.modal_period_s if modal_period_s is None else modal_period_s
    return spectral_deck(
        key, hs, tp, ship, n_components, touchdown_aft_ft, touchdown_starboard_ft, time_offset_s
    )


def response_significant_amplitudes(
    hs_ft, modal_period_s, ship: ShipRAO | None = None, n_quad: int = 4000
):
    """Significant amplitudes 2 sqrt(m_0) of (heave ft, pitch rad, roll rad) of the continuous
    response spectra |X(w)|^2 S(w), by trapezoidal quadrature over (0.2, 8) w_p."""
    ship = ShipRAO() if ship is None else ship
    wp = 2.0 * math.pi / modal_period_s
    w = jnp.linspace(0.2 * wp, 8.0 * wp, n_quad)
    spec = wave_spectrum(w, hs_ft, modal_period_s)
    out = []
    for rao in response_operators(w, ship):
        m0 = jnp.trapezoid(jnp.abs(rao) ** 2 * spec, w)
        out.append(2.0 * jnp.sqrt(m0))
    return tuple(out)


def deck_significant_amplitudes(deck: Deck):
    """Significant amplitudes 2 sqrt(sum A_k^2 / 2) of a Deck's (heave, pitch, roll) sums."""
    sig = lambda a: 2.0 * jnp.sqrt(0.5 * jnp.sum(a**2, axis=-1))
    return sig(deck.heave_amplitude_ft), sig(deck.pitch_amplitude_rad), sig(deck.roll_amplitude_rad)
