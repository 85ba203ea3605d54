"""Touchdown conditions: the aircraft's state at t = 0 (docs/conventions.md)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float


class Touchdown(eqx.Module):
    """Initial state of the CG; angles in rad (use [`Touchdown.from_degrees`][] for degrees).

    **Fields:** `sink_rate_ft_s` (z_dot(0), down positive), `pitch_rad` (nose-up),
    `roll_rad` (right-wing-down), `pitch_rate_rad_s`, `roll_rate_rad_s`, and `gap_ft`, the height
    of the lowest gear above the deck at t = 0.
    """

    sink_rate_ft_s: Float[Array, ""]
    pitch_rad: Float[Array, ""]
    roll_rad: Float[Array, ""]
    pitch_rate_rad_s: Float[Array, ""]
    roll_rate_rad_s: Float[Array, ""]
    gap_ft: Float[Array, ""]

    def __init__(
        self,
        sink_rate_ft_s=24.6,
        pitch_rad=0.0,
        roll_rad=0.0,
        pitch_rate_rad_s=0.0,
        roll_rate_rad_s=0.0,
        gap_ft=0.0,
    ):
        a = lambda x: jnp.asarray(x, float)
        self.sink_rate_ft_s = a(sink_rate_ft_s)
        self.pitch_rad = a(pitch_rad)
        self.roll_rad = a(roll_rad)
        self.pitch_rate_rad_s = a(pitch_rate_rad_s)
        self.roll_rate_rad_s = a(roll_rate_rad_s)
        self.gap_ft = a(gap_ft)

    @classmethod
    def from_degrees(
        cls,
        sink_rate_ft_s=24.6,
        pitch_deg=0.0,
        roll_deg=0.0,
        pitch_rate_deg_s=0.0,
        roll_rate_deg_s=0.0,
        gap_ft=0.0,
    ) -> Touchdown:
        r = jnp.deg2rad
        return cls(
            sink_rate_ft_s,
            r(pitch_deg),
            r(roll_deg),
            r(pitch_rate_deg_s),
            r(roll_rate_deg_s),
            gap_ft,
        )

    def initial_state(self) -> Float[Array, 6]:
        """y0 = (z, theta, phi, z_dot, theta_dot, phi_dot) with z(0) = 0."""
        zero = jnp.zeros_like(self.sink_rate_ft_s)
        return jnp.stack(
            [
                zero,
                self.pitch_rad,
                self.roll_rad,
                self.sink_rate_ft_s,
                self.pitch_rate_rad_s,
                self.roll_rate_rad_s,
            ]
        )
