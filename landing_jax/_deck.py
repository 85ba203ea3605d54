"""Deck motion (docs/conventions.md, "Units and signs": the deck).

Ship heave h (ft, down), pitch theta_s (rad, bow-up) and roll phi_s (rad, starboard-down), each a
sum of sinusoids  A_k sin(2 pi (t + t_off) / T_k + psi_k). The deck surface under gear i moves
down by

    d_i(t) = h(t) - X_i theta_s(t) + Y_i phi_s(t),   X_i = x_i - L,  Y_i = y_i + S,

with L the touchdown point's distance aft of the ship's motion centre and S its distance to
starboard. A still deck has zero amplitudes; a sinusoidal deck has one component per axis; an
irregular sea has many. One pytree structure for all, so mixed batches vmap.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float


def _sines(t, amplitude, period, phase):
    """sum_k A_k sin(omega_k t + psi_k) and its time derivative."""
    omega = 2.0 * jnp.pi / period
    arg = omega * t + phase
    return jnp.sum(amplitude * jnp.sin(arg)), jnp.sum(amplitude * omega * jnp.cos(arg))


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

    def ship_motion(self, t):
        """((h, theta_s, phi_s), (h_dot, theta_s_dot, phi_s_dot)) at time t (s)."""
        tt = t + self.time_offset_s
        h, hd = _sines(tt, self.heave_amplitude_ft, self.heave_period_s, self.heave_phase_rad)
        p, pd = _sines(tt, self.pitch_amplitude_rad, self.pitch_period_s, self.pitch_phase_rad)
        r, rd = _sines(tt, self.roll_amplitude_rad, self.roll_period_s, self.roll_phase_rad)
        return jnp.stack([h, p, r]), jnp.stack([hd, pd, rd])

    def surface_ft(self, t, gear_x_ft, gear_y_ft):
        """Deck displacement d_i (ft, down) and velocity (ft/s) under each gear, shape (G,)."""
        (h, p, r), (hd, pd, rd) = self.ship_motion(t)
        x = gear_x_ft - self.touchdown_aft_ft
        y = gear_y_ft + self.touchdown_starboard_ft
        return h - x * p + y * r, hd - x * pd + y * rd
