"""Equations of motion (DESIGN.md; Kolar 2003 eqs. 6-9, with gravity and deck motion).

    M q_ddot = -sum_i F_i g_i + (m g (1 - lift_ratio), 0, 0),   M = diag(m, I_yy, I_xx)

Stroke of gear i: delta_i = (g_i . q) - d_i(t) - D0, with D0 = max_j (w_j(0) - d_j(0)) + gap, so
the lowest gear starts at delta = -gap and the others the right distance above the deck.
State y = (z, theta, phi, z_dot, theta_dot, phi_dot) in ft, rad, ft/s, rad/s.

`kinematics = "rigid"` replaces the strokes, the generalised gear forces, the mass matrix and
adds the gyroscopic terms by the exact rigid-body ones of `_kinematics.py`; the contact laws,
deck motion and everything downstream are shared. `"linear"` (the default) is the paper's.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from . import _kinematics as rigid
from ._aircraft import GRAVITY_FT_S2, Aircraft
from ._contact import contact_indicator, smooth_contact_force
from ._deck import Deck
from ._touchdown import Touchdown


class Landing(eqx.Module):
    """Everything a touchdown's vector field needs: aircraft, deck and the stroke datum D0,
    and the (static) kinematics, `"linear"` or `"rigid"`."""

    aircraft: Aircraft
    deck: Deck
    stroke_datum_ft: object  # D0 (ft), scalar
    kinematics: str = eqx.field(static=True, default="linear")

    @classmethod
    def build(
        cls, aircraft: Aircraft, touchdown: Touchdown, deck: Deck, kinematics: str = "linear"
    ) -> Landing:
        y0 = touchdown.initial_state()
        if kinematics == "rigid":
            datum = rigid.stroke_datum(aircraft, deck, y0[:3], touchdown.gap_ft)
            return cls(aircraft, deck, datum, kinematics)
        if kinematics != "linear":
            raise ValueError(f"kinematics = {kinematics!r}: expected 'linear' or 'rigid'")
        w0 = aircraft.gear_matrix() @ y0[:3]
        d0, _ = deck.surface_ft(0.0, aircraft.gear_x_ft, aircraft.gear_y_ft)
        return cls(aircraft, deck, jnp.max(w0 - d0) + touchdown.gap_ft)

    def strokes(self, t, y):
        """(delta_i, delta_dot_i) in ft and ft/s; the deck's velocity enters the stroke rate."""
        if self.kinematics == "rigid":
            return rigid.stroke_kinematics(self.aircraft, self.deck, self.stroke_datum_ft, t, y)[:2]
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
        return _gate(stroke, f, k, contact, width_ft, active)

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

    def free_flight_acceleration(self, y=None):
        """q_ddot with no gear force; rigid kinematics need the state `y` (velocity terms)."""
        if self.kinematics == "rigid":
            if y is None:
                raise ValueError("rigid kinematics: free_flight_acceleration needs the state y")
            return self._rigid_acceleration(y, jnp.zeros_like(self.aircraft.gear_x_ft), None)
        return self.acceleration(jnp.zeros_like(self.aircraft.gear_x_ft))

    def _rigid_acceleration(self, y, forces_lb, jacobian):
        """Lagrange's equations with the exact kinetic energy; Q = -sum_i F_i d delta_i/dq."""
        ac = self.aircraft
        gravity = ac.mass_slug * GRAVITY_FT_S2 * (1.0 - ac.lift_ratio)
        q_force = [gravity, jnp.zeros_like(gravity), jnp.zeros_like(gravity)]
        if jacobian is not None:
            for i in range(ac.n_gears):  # fixed order (batch-invariant arithmetic)
                for j in range(3):
                    q_force[j] = q_force[j] - forces_lb[..., i] * jacobian[i, j]
        return rigid.acceleration(ac, y[:3], y[3:], jnp.stack(q_force))

    def vector_field(self, t, y, contact, width_ft, active=None):
        if self.kinematics == "rigid":
            ac = self.aircraft
            stroke, rate, jac = rigid.stroke_kinematics(ac, self.deck, self.stroke_datum_ft, t, y)
            f, k = ac.gear.strut_force_lb(stroke, rate), ac.gear.stiffness_scale_lb_ft()
            forces = _gate(stroke, f, k, contact, width_ft, active)
            return jnp.concatenate([y[3:], self._rigid_acceleration(y, forces, jac)])
        forces = self.gear_forces(t, y, contact, width_ft, active)
        return jnp.concatenate([y[3:], self.acceleration(forces)])

    def energy_ft_lb(self, t, y, active=None):
        """Kinetic + spring energy (ft lbf) of linear gear: T + sum_i 1/2 k_i delta_i^2 over
        gears in contact (rigid kinematics: the exact T(q, q_dot) and strokes along the struts).
        Conserved with zero damping, still deck and lift = weight."""
        q_dot = y[3:]
        if self.kinematics == "rigid":
            kinetic = rigid.kinetic_energy(self.aircraft, y[:3], q_dot)
        else:
            kinetic = 0.5 * jnp.sum(jnp.diag(self.aircraft.mass_matrix()) * q_dot**2)
        stroke, _, f, k = self.strut_forces(t, y)
        if active is None:
            active = contact_indicator(stroke, f, k) > 0
        return kinetic + jnp.sum(jnp.where(active, 0.5 * k * stroke**2, 0.0))


def _gate(stroke, f, k, contact, width_ft, active):
    """Deck reaction from the ungated strut force: smooth switch or the exact active set."""
    if contact == "smooth":
        return smooth_contact_force(stroke, f, k, width_ft)
    return jnp.where(active, f, 0.0)
