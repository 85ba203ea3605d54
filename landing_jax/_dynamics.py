"""Equations of motion (docs/conventions.md; Kolar 2003 eqs. 6-9, with gravity and deck motion).

    M q_ddot = -sum_i F_i g_i + (m g (1 - lift_ratio), 0, 0),   M = diag(m, I_yy, I_xx)

Stroke of gear i: delta_i = (g_i . q) - d_i(t) - D0, with D0 = max_j (w_j(0) - d_j(0)) + gap, so
the lowest gear starts at delta = -gap and the others the right distance above the deck.
State y = (z, theta, phi, z_dot, theta_dot, phi_dot) in ft, rad, ft/s, rad/s.

Two-mass gear (`_oleo.AbstractTwoMassGear`, the oleo strut of `_oleo.py`): the state grows by
each gear's unsprung-mass coordinate u_i (ft, down) and its rate, y = (q, q_dot, u, u_dot),
length 6 + 2G. delta_i above is then the *geometric* stroke (that of a rigid tyre on a strut at
top-out); the tyre deflection is delta_t,i = u_i - d_i(t) and the strut stroke
s_i = delta_i - delta_t,i (0 at top-out). The strut force F_s acts on the airframe in place of
F, the gated tyre force F_t on the deck, and

    m_s z_ddot = ... + g (m_s - lift_ratio m),    m_u u_ddot_i = m_u g + F_s,i - F_t,i

F_s includes the top-out stop's pull lambda_i <= 0 (`_top_out.py`), the force that holds a
strut rigid at top-out until break-out: every acceleration is affine in lambda, so
`Landing.top_out_pull_lb` gets s_ddot(lambda) = s_ddot(0) + A lambda by one linearisation of
the vector field and solves for lambda with the contact law's projection.

with m_s = m - sum m_u (the wing lifts the whole weight, the struts carry the wheels). Gear
positions and inertias are the airframe's (sprung body's); the lift is trimmed: it carries a
constant moment equal and opposite to that of the wheels' lifted weight hanging on the struts,
lift_ratio sum_i W_u,i d delta_i/dq at touchdown (pitch lift_ratio sum W_u x_i, roll
-lift_ratio sum W_u y_i, linear kinematics), so that free flight is an equilibrium.

The variants are types, chosen once by [`Landing.build`][]:

- kinematics (`_kinematics.py`): `LinearKinematics` (the paper's, above) or
  `RigidKinematics`, which replaces the strokes, the generalised gear forces and the mass
  matrix by the exact rigid-body ones and adds the gyroscopic terms;
- contact (`_contact.py`): `SmoothContact` or `ExactContact` with its active set;
- gear (`_gear.py`, `_oleo.py`): the aircraft's gear, single or two mass, which lays out its
  part of the state and its forces, accelerations and energy.

Deck motion and everything downstream are shared.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from . import _top_out
from ._aircraft import Aircraft
from ._contact import AbstractContact, ExactContact, SmoothContact, contact_indicator
from ._deck import Deck, DeckFit
from ._gear import GearState
from ._kinematics import AbstractKinematics, LinearKinematics, RigidKinematics
from ._settings import SolverSettings
from ._touchdown import Touchdown

PRE_ROLL_MAX_S = 1e-2
"""Longest free-flight pre-roll of a smooth solve (s): the deck is fitted from -PRE_ROLL_MAX_S."""


class Landing(eqx.Module):
    """Everything a touchdown's vector field f(t, y) needs: aircraft, deck, the stroke datum D0,
    the constant generalised force,
    and the variants chosen by [`Landing.build`][]: the `kinematics` (`LinearKinematics`
    or `RigidKinematics`) and the `contact` law (`SmoothContact`, or
    `ExactContact` with its active set: [`Landing.with_active`][] gives the landing with
    another set)."""

    aircraft: Aircraft
    deck: Deck | DeckFit  # a DeckFit over the solve's window when built by `build`
    kinematics: AbstractKinematics
    contact: AbstractContact
    stroke_datum_ft: object  # D0 (ft), scalar
    body_force: object  # Q_0: constant generalised force of weight, lift and trim, (3,)

    @classmethod
    def build(
        cls,
        aircraft: Aircraft,
        touchdown: Touchdown,
        deck: Deck,
        settings: SolverSettings = SolverSettings(),
    ) -> Landing:
        """The landing of `aircraft` from `touchdown` on `deck`, with the variants `settings`
        names (`kinematics`, `contact`, `contact_width_ft`); an exact contact starts with no
        gear pushing. The deck enters as its `DeckFit` over [-PRE_ROLL_MAX_S, duration_s]."""
        deck = deck.fit(-PRE_ROLL_MAX_S, settings.duration_s)
        kinematics = {"linear": LinearKinematics, "rigid": RigidKinematics}[settings.kinematics]()
        if settings.contact == "smooth":
            contact = SmoothContact(settings.contact_width_ft)
        else:
            contact = ExactContact(jnp.zeros(aircraft.n_gears, bool))
        y0 = touchdown.initial_state()
        datum = kinematics.stroke_datum(aircraft, deck, y0[:3], touchdown.gap_ft)
        gear = aircraft.gear
        jacobian = kinematics.stroke_jacobian(aircraft, deck, datum, y0)
        return cls(
            aircraft,
            deck,
            kinematics,
            contact,
            datum,
            gear.body_force_lb(aircraft, jacobian),
        )

    def with_active(self, active, locked=None) -> Landing:
        """This landing with exact contact on the gears of the (G,) bool set `active`, the
        two-mass struts of the (G,) bool set `locked` rigid at top-out (none if None)."""
        contact = ExactContact(active, locked)
        return eqx.tree_at(lambda landing: landing.contact, self, contact)

    @property
    def n_positions(self) -> int:
        """Generalised coordinates: 3, plus the gear's unsprung ones (one per gear for a
        two-mass gear)."""
        return 3 + self.aircraft.gear.n_unsprung()

    def initial_state(self, touchdown: Touchdown):
        """y0: the touchdown's (q, q_dot); a two-mass gear adds u, u_dot with each tyre at the
        geometric stroke (the lowest touching at -gap) and the struts at top-out, s = 0."""
        return self.aircraft.gear.initial_state(self, touchdown.initial_state())

    def positions_and_rates(self, y):
        """(positions, rates): (q, u) and (q_dot, u_dot)."""
        g = self.n_positions - 3
        return (
            jnp.concatenate([y[:3], y[6 : 6 + g]]),
            jnp.concatenate([y[3:6], y[6 + g :]]),
        )

    def from_positions_and_rates(self, positions, rates):
        return jnp.concatenate([positions[:3], rates[:3], positions[3:], rates[3:]])

    def geometric_strokes(self, t, y):
        """(delta, delta_dot, d delta / dq or None): stroke of a rigid tyre at top-out."""
        return self.kinematics.strokes(self.aircraft, self.deck, self.stroke_datum_ft, t, y)

    def deck_surface_ft(self, t):
        """(d_i, d_dot_i): the deck under each gear (ft, down) and its rate (ft/s)."""
        ac = self.aircraft
        return self.deck.surface_ft(t, ac.gear_x_ft, ac.gear_y_ft)

    def gear_state(self, t, y) -> GearState:
        """Strokes, deflections and ungated forces of every gear at (t, y)."""
        return self.aircraft.gear.gear_state(self, t, y)

    def strokes(self, t, y):
        """(s_i, s_dot_i): strut strokes (ft) and rates (ft/s); the deck's velocity enters."""
        st = self.gear_state(t, y)
        return st.stroke_ft, st.stroke_rate_ft_s

    def contact_deflections(self, t, y):
        """(delta_i, delta_dot_i) of the element touching the deck (strut or tyre), ft, ft/s."""
        st = self.gear_state(t, y)
        return st.contact_ft, st.contact_rate_ft_s

    def contact_indicators(self, t, y):
        """c_i = min(delta_i, f_i / k_i) (ft) of the contact element; it pushes iff c_i > 0."""
        st = self.gear_state(t, y)
        return contact_indicator(st.contact_ft, st.contact_force_lb, st.scale_lb_ft)

    def gear_forces(self, t, y):
        """Deck reaction F_i >= 0 (lbf) of each gear, by the landing's contact law."""
        return self.contact.deck_force_lb(self.gear_state(t, y))

    def strut_forces_lb(self, t, y):
        """Force each strut puts on the airframe (lbf): the deck reaction for a single-mass
        gear, the (ungated) strut force with the top-out stop's pull for a two-mass one."""
        st = self._with_pull(t, y, self.gear_state(t, y))
        return self.aircraft.gear.airframe_forces_lb(st, self.contact.deck_force_lb(st))

    def _accelerations_at(self, y, st, deck):
        """(q_ddot, u_ddot) for the gear state `st` and deck reactions `deck`."""
        gear = self.aircraft.gear
        on_body = gear.airframe_forces_lb(st, deck)
        body = gear.sprung_body(self.aircraft)
        q_dd = self.kinematics.acceleration(body, self.body_force, y, on_body, st.jacobian)
        return q_dd, gear.unsprung_accelerations(st, deck)

    def top_out_pull_lb(self, t, y, st=None):
        """lambda (G,): the top-out stops' pulls on the two-mass struts (`_top_out.py`), <= 0
        except on a locked strut past break-out; zeros for a single-mass gear.

        A_ij = d s_ddot_i / d lambda_j and s_ddot(0) come from one `jax.linearize` of the
        strokes' second time derivative: in closed form where the kinematics has one (linear:
        the deck cancels), else a jvp of the stroke rate along the vector field (rigid), so
        any kinematics and deck enter exactly."""
        gear = self.aircraft.gear
        st = self.gear_state(t, y) if st is None else st
        if not gear.two_mass:
            return jnp.zeros_like(st.stroke_ft)
        deck = self.contact.deck_force_lb(st)
        g = self.n_positions - 3

        def stroke_acceleration(pull):
            """s_ddot = d^2 (delta + d) / dt^2 - u_ddot (s = delta - (u - d))."""
            pulled = st._replace(strut_force_lb=st.strut_force_lb + pull)
            q_dd, u_dd = self._accelerations_at(y, pulled, deck)
            closed = self.kinematics.deck_relative_stroke_acceleration(self.aircraft, q_dd)
            if closed is not None:
                return closed - u_dd
            y_dot = jnp.concatenate([y[3:6], q_dd, y[6 + g :], u_dd])
            rate = lambda tt, yy: self.gear_state(tt, yy).stroke_rate_ft_s
            return jax.jvp(rate, (t, y), (jnp.ones_like(t), y_dot))[1]

        free, linear = jax.linearize(stroke_acceleration, jnp.zeros_like(st.stroke_ft))
        mobility = jax.vmap(linear, out_axes=1)(jnp.eye(g, dtype=free.dtype))
        target = _top_out.stop_target_ft_s2(st.stroke_ft, st.stroke_rate_ft_s, gear.top_out_stop_hz)
        gate = _top_out.top_out_gate(st.stroke_ft, gear.stop_width_ft)
        scale = st.scale_lb_ft
        project = lambda i, x: self.contact.top_out_pull(i, x, gate[i], scale[i])
        return _top_out.solve_pulls(mobility, target - free, project)

    def _with_pull(self, t, y, st):
        """`st` with the top-out pull in its strut force (two-mass gear)."""
        if not self.aircraft.gear.two_mass:
            return st
        return st._replace(strut_force_lb=st.strut_force_lb + self.top_out_pull_lb(t, y, st))

    def _accelerations(self, t, y):
        """(q_ddot, u_ddot); u_ddot is empty for a single-mass gear."""
        st = self._with_pull(t, y, self.gear_state(t, y))
        return self._accelerations_at(y, st, self.contact.deck_force_lb(st))

    def free_flight_acceleration(self, y):
        """Accelerations of all positions, (q_ddot, u_ddot), at state y with every contact
        force off."""
        free = self.with_active(jnp.zeros(self.aircraft.n_gears, bool))
        return jnp.concatenate(free._accelerations(0.0, y))

    def vector_field(self, t, y):
        """y_dot = f(t, y) = (q_dot, q_ddot, u_dot, u_ddot)."""
        q_dd, u_dd = self._accelerations(t, y)
        g = self.n_positions - 3
        _, q_dot, _, u_dot = jnp.split(y, [3, 6, 6 + g])
        return jnp.concatenate([q_dot, q_dd, u_dot, u_dd])

    def energy_ft_lb(self, t, y):
        """Kinetic + elastic + gravity energy (ft lbf), conserved with no damping or friction on
        a still deck: T (+ 1/2 m_u u_dot^2) + gear potentials over the gears the contact law
        has pushing (linear gear 1/2 k delta^2; two-mass: strut air spring and stops always,
        tyre when pushing) - work of weight less lift. Rigid kinematics: the exact T(q, q_dot),
        strokes along the struts."""
        gear = self.aircraft.gear
        kinetic = self.kinematics.kinetic_energy(gear.sprung_body(self.aircraft), y[:3], y[3:6])
        st = self.gear_state(t, y)
        gravity = -jnp.sum(self.body_force * y[:3])  # potential of the constant forces
        return kinetic + gear.energy_ft_lb(y, st, self.contact.pushing(st)) + gravity
