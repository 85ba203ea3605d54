"""Equations of motion (DESIGN.md; Kolar 2003 eqs. 6-9, with gravity and deck motion).

    M q_ddot = -sum_i F_i g_i + (m g (1 - lift_ratio), 0, 0),   M = diag(m, I_yy, I_xx)

Stroke of gear i: delta_i = (g_i . q) - d_i(t) - D0, with D0 = max_j (w_j(0) - d_j(0)) + gap, so
the lowest gear starts at delta = -gap and the others the right distance above the deck.
State y = (z, theta, phi, z_dot, theta_dot, phi_dot) in ft, rad, ft/s, rad/s.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from ._aircraft import GRAVITY_FT_S2, Aircraft
from ._contact import contact_indicator, smooth_contact_force
from ._deck import Deck
from ._touchdown import Touchdown


class Landing(eqx.Module):
    """Everything a touchdown's vector field needs: aircraft, deck and the stroke datum D0."""

    aircraft: Aircraft
    deck: Deck
    stroke_datum_ft: object  # D0 (ft), scalar

    @classmethod
    def build(cls, aircraft: Aircraft, touchdown: Touchdown, deck: Deck) -> Landing:
        y0 = touchdown.initial_state()
        w0 = aircraft.gear_matrix() @ y0[:3]
        d0, _ = deck.surface_ft(0.0, aircraft.gear_x_ft, aircraft.gear_y_ft)
        return cls(aircraft, deck, jnp.max(w0 - d0) + touchdown.gap_ft)

    def strokes(self, t, y):
        """(delta_i, delta_dot_i) in ft and ft/s; the deck's velocity enters the stroke rate."""
        ac = self.aircraft
        d, d_dot = self.deck.surface_ft(t, ac.gear_x_ft, ac.gear_y_ft)
        # w_i = z - x_i theta + y_i phi, written elementwise (not as a matmul) so that a batched
        # (vmapped) solve performs bit-for-bit the same arithmetic as a single one
        w = y[0] - ac.gear_x_ft * y[1] + ac.gear_y_ft * y[2]
        w_dot = y[3] - ac.gear_x_ft * y[4] + ac.gear_y_ft * y[5]
        return w - d - self.stroke_datum_ft, w_dot - d_dot

    def strut_forces(self, t, y):
        """(delta, delta_dot, f, k): strokes, ungated strut forces and stiffness scales."""
        stroke, rate = self.strokes(t, y)
        gear = self.aircraft.gear
        return stroke, rate, gear.strut_force_lb(stroke, rate), gear.stiffness_scale_lb_ft()

    def contact_indicators(self, t, y):
        """c_i = min(delta_i, f_i / k_i) (ft); gear i pushes iff c_i > 0."""
        stroke, _, f, k = self.strut_forces(t, y)
        return contact_indicator(stroke, f, k)

    def gear_forces(self, t, y, contact: str, width_ft: float, active=None):
        """Deck reaction F_i >= 0 (lbf) of each gear.

        `contact="smooth"`: the C^2 law of `_contact.py` with half-width `width_ft`.
        `contact="exact"`: f_i on the gears in the boolean `active` set, else 0 (between events
        the set is fixed and the force is the exact one).
        """
        stroke, _, f, k = self.strut_forces(t, y)
        if contact == "smooth":
            return smooth_contact_force(stroke, f, k, width_ft)
        return jnp.where(active, f, 0.0)

    def acceleration(self, forces_lb):
        """q_ddot = M^-1 (-G^T F + (m g (1 - lift_ratio), 0, 0))."""
        ac = self.aircraft
        gravity = ac.mass_slug * GRAVITY_FT_S2 * (1.0 - ac.lift_ratio)
        # -sum_i F_i g_i, summed gear by gear in a fixed order (batch-invariant arithmetic)
        heave, pitch, roll = gravity, jnp.zeros_like(gravity), jnp.zeros_like(gravity)
        for i in range(ac.n_gears):
            f = forces_lb[..., i]
            heave = heave - f
            pitch = pitch + f * ac.gear_x_ft[i]
            roll = roll - f * ac.gear_y_ft[i]
        return jnp.stack([heave / ac.mass_slug, pitch / ac.iyy_slug_ft2, roll / ac.ixx_slug_ft2])

    def free_flight_acceleration(self):
        return self.acceleration(jnp.zeros_like(self.aircraft.gear_x_ft))

    def vector_field(self, t, y, contact, width_ft, active=None):
        forces = self.gear_forces(t, y, contact, width_ft, active)
        return jnp.concatenate([y[3:], self.acceleration(forces)])

    def energy_ft_lb(self, t, y, active=None):
        """Kinetic + spring energy (ft lbf) of linear gear: T + sum_i 1/2 k_i delta_i^2 over
        gears in contact. Conserved with zero damping, still deck and lift = weight."""
        q_dot = y[3:]
        kinetic = 0.5 * jnp.sum(jnp.diag(self.aircraft.mass_matrix()) * q_dot**2)
        stroke, _, f, k = self.strut_forces(t, y)
        if active is None:
            active = contact_indicator(stroke, f, k) > 0
        return kinetic + jnp.sum(jnp.where(active, 0.5 * k * stroke**2, 0.0))
