"""Deck motion (docs/conventions.md, "Units and signs": the deck).

Ship heave h (ft, down), pitch theta_s (rad, bow-up) and roll phi_s (rad, starboard-down), each a
sum of sinusoids  A_k sin(2 pi (t + t_off) / T_k + psi_k). The deck surface under gear i moves
down by

    d_i(t) = h(t) - X_i theta_s(t) + Y_i phi_s(t),   X_i = x_i - L,  Y_i = y_i + S,

with L the touchdown point's distance aft of the ship's motion centre and S its distance to
starboard. A still deck has zero amplitudes; a sinusoidal deck has one component per axis; an
irregular sea has many. One pytree structure for all, so mixed batches vmap.

Inside a solve the deck is not evaluated as a sum: `Deck.fit` represents each axis's motion and
rate over the simulated window by piecewise Chebyshev interpolants (`DeckFit`), built once per
solve from the sums at Chebyshev nodes, so the vector field costs the same for 1 or 64
components. The fit is linear in the amplitudes (and smooth in periods, phases and offsets), so
it is differentiable with respect to every deck parameter; its error against the sum is below
1e-12 of the motion's amplitude for any period of at least 1 s (`tests/test_deck_motion.py`;
the bound is stated on `DeckFit`).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float


def _sines(t, amplitude, period, phase):
    """sum_k A_k sin(omega_k t + psi_k) and its time derivative."""
    omega = 2.0 * jnp.pi / period
    arg = omega * t + phase
    return jnp.sum(amplitude * jnp.sin(arg)), jnp.sum(amplitude * omega * jnp.cos(arg))


FIT_TERMS = 16
"""Chebyshev terms per piece of a `DeckFit`."""
FIT_TOLERANCE = 1e-9
"""Largest `DeckFit.relative_error` a solve accepts (in float32: 100 ulps, 1.2e-5, the
rounding of the sums themselves)."""
FIT_PIECE_S = 0.75
"""Longest piece (s) of a `DeckFit`: the window is cut into ceil(length / FIT_PIECE_S) equal
pieces."""


def _chebyshev_nodes_and_transform(n: int):
    """Nodes x_j = cos(pi (j + 1/2) / n) on [-1, 1] and the matrix B with c = f(x) @ B, the
    coefficients of the degree n-1 interpolant sum_k c_k T_k(x) through (x_j, f_j)."""
    j = np.arange(n) + 0.5
    nodes = np.cos(np.pi * j / n)
    transform = (2.0 / n) * np.cos(np.pi * np.outer(j, np.arange(n)) / n)
    transform[:, 0] *= 0.5
    return nodes, transform


def _clenshaw(x, c):
    """sum_k c[..., k] T_k(x) for coefficients c (..., N), scalar x in [-1, 1]."""
    b1 = jnp.zeros_like(c[..., 0])
    b2 = b1
    for k in range(c.shape[-1] - 1, 0, -1):
        b1, b2 = c[..., k] + 2.0 * x * b1 - b2, b1
    return c[..., 0] + x * b1 - b2


class Deck(eqx.Module):
    """Ship motion as sums of sinusoids; every field is a differentiable leaf.

    Component arrays have shape (N,) per axis (N may differ between axes). Angles in rad.
    """

    heave_amplitude_ft: Float[Array, " N"]
    heave_period_s: Float[Array, " N"]
    heave_phase_rad: Float[Array, " N"]
    pitch_amplitude_rad: Float[Array, " N"]
    pitch_period_s: Float[Array, " N"]
    pitch_phase_rad: Float[Array, " N"]
    roll_amplitude_rad: Float[Array, " N"]
    roll_period_s: Float[Array, " N"]
    roll_phase_rad: Float[Array, " N"]
    touchdown_aft_ft: Float[Array, ""]
    touchdown_starboard_ft: Float[Array, ""]
    time_offset_s: Float[Array, ""]

    @classmethod
    def still(cls) -> Deck:
        return cls.sinusoidal()

    @classmethod
    def sinusoidal(
        cls,
        heave_amplitude_ft=0.0,
        heave_period_s=10.0,
        heave_phase_rad=0.0,
        pitch_amplitude_rad=0.0,
        pitch_period_s=10.0,
        pitch_phase_rad=0.0,
        roll_amplitude_rad=0.0,
        roll_period_s=10.0,
        roll_phase_rad=0.0,
        touchdown_aft_ft=0.0,
        touchdown_starboard_ft=0.0,
        time_offset_s=0.0,
    ) -> Deck:
        """One sinusoid per axis (arrays of any length N are also accepted)."""
        v = lambda x: jnp.atleast_1d(jnp.asarray(x, float))
        s = lambda x: jnp.asarray(x, float)
        return cls(
            v(heave_amplitude_ft),
            v(heave_period_s),
            v(heave_phase_rad),
            v(pitch_amplitude_rad),
            v(pitch_period_s),
            v(pitch_phase_rad),
            v(roll_amplitude_rad),
            v(roll_period_s),
            v(roll_phase_rad),
            s(touchdown_aft_ft),
            s(touchdown_starboard_ft),
            s(time_offset_s),
        )

    def fit(self, start_s: float, stop_s: float) -> DeckFit:
        """This deck's motion over [start_s, stop_s] (static floats) as a `DeckFit`."""
        n_pieces = max(1, math.ceil((stop_s - start_s) / FIT_PIECE_S - 1e-9))
        piece_s = (stop_s - start_s) / n_pieces
        nodes, transform = _chebyshev_nodes_and_transform(FIT_TERMS)
        local = 0.5 * (nodes[::-1] + 1.0)  # ascending, in [0, 1]
        times = start_s + piece_s * (np.arange(n_pieces)[:, None] + local[None, :])  # (P, N)
        pos, vel = jax.vmap(jax.vmap(self.ship_motion))(jnp.asarray(times))  # (P, N, 3) each
        samples = jnp.concatenate([pos, vel], axis=-1)[:, ::-1, :]  # nodes in transform order
        # c[p, :, k] = sum_j f[p, j, :] B[j, k], as elementwise sums (a dot's blocking, and so
        # its last bit, depends on the batch size: results would differ between chunk sizes)
        coefficients = sum(
            samples[:, j, :, None] * jnp.asarray(transform[j], samples.dtype)
            for j in range(FIT_TERMS)
        )
        # the fit's own check, in closed form: the interpolation remainder's bound per series
        # (`remainder_bound`) relative to the series' largest sample
        scale = jnp.max(jnp.abs(samples), axis=(0, 1)) + jnp.finfo(samples.dtype).tiny
        error = jnp.max(self.remainder_bound(piece_s) / scale)
        return DeckFit(
            coefficients,
            jnp.asarray(start_s, coefficients.dtype),
            jnp.asarray(piece_s, coefficients.dtype),
            self.touchdown_aft_ft,
            self.touchdown_starboard_ft,
            jax.lax.stop_gradient(error),
        )

    def remainder_bound(self, piece_s: float):
        """Bound on |fit - sum| of a `DeckFit` with pieces of `piece_s` (s), per series (6,):
        (h, theta_s, phi_s) in ft and rad, then their rates.

        Interpolation at N Chebyshev nodes on [-1, 1] leaves |f - p| <= max |f^(N)| /
        (2^(N-1) N!). A piece of length l maps onto it with d/dx = (l / 2) d/dt, and a sum of
        sinusoids has |s^(N)| <= sum_k |A_k| omega_k^N, so

            |s - p| <= 2 sum_k |A_k| (omega_k l / 4)^N / N!,

        and for the rate, fitted from sum_k A_k omega_k cos(...), the same with |A_k| omega_k.
        N = `FIT_TERMS` = 16: 2e-15 of the amplitude for a 1 s period on 0.5 s pieces, 1.3e-12
        on 0.75 s pieces. It bounds the truncation only, not the rounding of the sums, which at
        600 s into the motion is ~1e-13 of the amplitude. Computed from the components'
        frequencies, it costs O(components) per solve, where evaluating both the sums and the
        fit between the nodes cost a seventh of a sea-state batch."""
        n = FIT_TERMS
        positions, rates = [], []
        for amplitude, period in (
            (self.heave_amplitude_ft, self.heave_period_s),
            (self.pitch_amplitude_rad, self.pitch_period_s),
            (self.roll_amplitude_rad, self.roll_period_s),
        ):
            omega = 2.0 * jnp.pi / period
            term = (
                2.0 * jnp.abs(amplitude) * (omega * piece_s / 4.0) ** n / float(math.factorial(n))
            )
            positions.append(jnp.sum(term))
            rates.append(jnp.sum(term * omega))
        return jnp.stack(positions + rates)

    def ship_motion(self, t):
        """((h, theta_s, phi_s), (h_dot, theta_s_dot, phi_s_dot)) at time t (s)."""
        tt = t + self.time_offset_s
        h, hd = _sines(tt, self.heave_amplitude_ft, self.heave_period_s, self.heave_phase_rad)
        p, pd = _sines(tt, self.pitch_amplitude_rad, self.pitch_period_s, self.pitch_phase_rad)
        r, rd = _sines(tt, self.roll_amplitude_rad, self.roll_period_s, self.roll_phase_rad)
        return jnp.stack([h, p, r]), jnp.stack([hd, pd, rd])

    def surface_ft(self, t, gear_x_ft, gear_y_ft):
        """Deck displacement d_i (ft, down) and velocity (ft/s) under each gear, shape (G,)."""
        return _surface(self, t, gear_x_ft, gear_y_ft)


class DeckFit(eqx.Module):
    """A `Deck`'s motion over a window, as piecewise Chebyshev interpolants (`Deck.fit`).

    The window [start, start + P piece] is cut into P equal pieces; on each, the ship's heave,
    pitch and roll and their rates are each the degree-15 interpolant (`FIT_TERMS` = 16) through
    the deck's sums at the Chebyshev nodes: one evaluation is a Clenshaw recurrence of 16 terms
    for the six series, whatever the number of components. The rates are fitted from the sums'
    own derivatives, not by differentiating the fit. Error of a sinusoid of period T on a piece
    of length l: the interpolant's remainder, about 2 (pi l / (2 T))^16 / 16! relative to its
    amplitude (`Deck.remainder_bound`): 1.3e-12 for T = 1 s (the shortest a config may give) on
    0.75 s pieces, 2e-15 on the 0.5 s pieces of a 1 s window, 7e-12 for the 7 rad/s encounter
    frequencies a ship at speed in head seas meets on 0.75 s pieces; measured below 1e-13 of the
    amplitude on sea-state-5 decks (`tests/test_deck_motion.py`). Outside the window the last
    piece's polynomial extends the motion (an adaptive step never evaluates beyond its end).

    `relative_error`: the fit's own check, the interpolation remainder's bound
    (`Deck.remainder_bound`) relative to each series' largest sample, the largest over the six
    series; a solve fails with `Status.deck_unresolved` above
    `FIT_TOLERANCE` (a deck far faster than ship motion, which the fit would smooth away).

    Same interface as `Deck` for the vector field: `ship_motion(t)`, `surface_ft(t, x, y)`,
    `touchdown_aft_ft`, `touchdown_starboard_ft`.
    """

    coefficients: Float[Array, "P 6 N"]  # (h, theta_s, phi_s, h_dot, theta_s_dot, phi_s_dot)
    start_s: Float[Array, ""]
    piece_s: Float[Array, ""]
    touchdown_aft_ft: Float[Array, ""]
    touchdown_starboard_ft: Float[Array, ""]
    relative_error: Float[Array, ""]  # bound on max |fit - sum| / max |sum| over the series

    def ship_motion(self, t):
        """((h, theta_s, phi_s), (h_dot, theta_s_dot, phi_s_dot)) at time t (s)."""
        n_pieces = self.coefficients.shape[0]
        u = (t - self.start_s) / self.piece_s
        if n_pieces == 1:
            c = self.coefficients[0]
        else:
            index = jnp.clip(jnp.floor(jax.lax.stop_gradient(u)), 0, n_pieces - 1)
            c = self.coefficients[index.astype(int)]
            u = u - index
        values = _clenshaw(2.0 * u - 1.0, c)
        return values[:3], values[3:]

    def surface_ft(self, t, gear_x_ft, gear_y_ft):
        """Deck displacement d_i (ft, down) and velocity (ft/s) under each gear, shape (G,)."""
        return _surface(self, t, gear_x_ft, gear_y_ft)


def _surface(deck, t, gear_x_ft, gear_y_ft):
    """d_i = h - X_i theta_s + Y_i phi_s and its rate, X_i = x_i - L, Y_i = y_i + S."""
    (h, p, r), (hd, pd, rd) = deck.ship_motion(t)
    x = gear_x_ft - deck.touchdown_aft_ft
    y = gear_y_ft + deck.touchdown_starboard_ft
    return h - x * p + y * r, hd - x * pd + y * rd
