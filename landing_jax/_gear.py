"""Gear force laws, and the masses a gear adds to the state.

A law gives the *ungated* strut force f_i(delta_i, delta_dot_i) (lbf) for stroke delta (ft) and
stroke rate (ft/s). The contact model (`_contact.py`) turns it into the force the deck feels,
F_i = f_i while delta_i > 0 and f_i > 0, else 0 (a gear only pushes).

A gear is one of two mass models (`_dynamics.py` for the equations), each an abstract class
that implements the state layout once for all its laws:

- `AbstractSingleMassGear` (the paper's gear; [`LinearGear`][]): the strut stands on the
  deck; its stroke is the geometric stroke delta_i and its force the contact force. The state
  is y = (q, q_dot).
- `_oleo.AbstractTwoMassGear` ([`OleoGear`][]): the strut acts between the airframe and an
  unsprung mass per gear, with its own coordinate u_i (ft, down), and a tyre touches the deck.
  The state is y = (q, q_dot, u, u_dot), length 6 + 2G.

The layout methods take the `landing` (`_dynamics.Landing`) for its kinematics and deck.
"""

import abc
from typing import ClassVar, NamedTuple

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float


class GearState(NamedTuple):
    """Per-gear quantities at (t, y), each (G,).

    `stroke_ft`, `stroke_rate_ft_s`: the strut's stroke and rate (the stroke a gear has to
    have); `contact_ft`, `contact_rate_ft_s`: the deflection of what touches the deck (the
    strut itself for a single-mass gear, the tyre for a two-mass one); `strut_force_lb`
    (ungated); `contact_force_lb` (ungated force of the contact element); `scale_lb_ft` (its
    stiffness scale); `jacobian` (G, 3) d delta / dq for rigid kinematics, else None.
    """

    stroke_ft: object
    stroke_rate_ft_s: object
    contact_ft: object
    contact_rate_ft_s: object
    strut_force_lb: object
    contact_force_lb: object
    scale_lb_ft: object
    jacobian: object


class AbstractGear(eqx.Module):
    """Interface of a gear; arrays have one entry per gear, shape (G,).

    The force law: `strut_force_lb`, `stiffness_scale_lb_ft`, `strut_potential_ft_lb`.
    The mass model, implemented by `AbstractSingleMassGear` and `AbstractTwoMassGear`:
    `n_unsprung`, `body_force_lb`, `sprung_body`, `initial_state`,
    `gear_state`, `airframe_forces_lb`, `unsprung_accelerations`, `energy_ft_lb`.

    `two_mass`: whether the gear has unsprung masses (`_oleo.py`), for configs and outputs.
    `DESIGN_PARAMETERS`: names of the (G,) fields that sizing and sensitivities vary.
    """

    two_mass: eqx.AbstractClassVar[bool]
    DESIGN_PARAMETERS: eqx.AbstractClassVar[tuple[str, ...]]

    # -- the force law ----------------------------------------------------------------------

    @abc.abstractmethod
    def strut_force_lb(
        self, stroke_ft: Float[Array, " G"], stroke_rate_ft_s: Float[Array, " G"]
    ) -> Float[Array, " G"]:
        """Ungated strut force f(delta, delta_dot) (lbf); may be negative (a pull)."""

    @abc.abstractmethod
    def stiffness_scale_lb_ft(self) -> Float[Array, " G"]:
        """A stiffness (lbf/ft) that converts the contact element's force to an equivalent
        deflection, f / k, so that the contact switch on force has the same width (ft) as the
        switch on deflection."""

    @abc.abstractmethod
    def strut_potential_ft_lb(self, stroke_ft: Float[Array, " G"]) -> Float[Array, " G"]:
        """Elastic energy of the strut from stroke 0 (ft lbf), for the energy balance."""

    # -- the mass model ---------------------------------------------------------------------

    @abc.abstractmethod
    def n_unsprung(self) -> int:
        """Unsprung coordinates the gear adds to q: 0, or one per gear."""

    @abc.abstractmethod
    def body_force_lb(self, aircraft, stroke_jacobian) -> Float[Array, " 3"]:
        """Q_0 (3,): the constant generalised force of weight, lift and trim on the airframe;
        `stroke_jacobian` (G, 3) is d delta / dq at touchdown."""

    @abc.abstractmethod
    def sprung_body(self, aircraft):
        """The airframe whose inertia q moves: `aircraft` less its unsprung masses."""

    @abc.abstractmethod
    def initial_state(self, landing, y0):
        """The state at t = 0 from the touchdown's y0 = (q, q_dot)."""

    @abc.abstractmethod
    def gear_state(self, landing, t, y) -> GearState:
        """Strokes, deflections and ungated forces of every gear at (t, y)."""

    @abc.abstractmethod
    def airframe_forces_lb(self, state: GearState, deck_lb) -> Float[Array, " G"]:
        """Force each gear puts on the airframe (lbf), given the deck reaction `deck_lb`."""

    @abc.abstractmethod
    def unsprung_accelerations(self, state: GearState, deck_lb):
        """u_ddot (n_unsprung,) (ft/s^2)."""

    @abc.abstractmethod
    def energy_ft_lb(self, y, state: GearState, pushing):
        """The gear's share of the landing's energy (ft lbf): its elastic energy (the contact
        element's only where `pushing`), and the unsprung masses' kinetic energy and work of
        their weight."""


class AbstractSingleMassGear(AbstractGear):
    """A strut between airframe and deck, with no mass of its own (the paper's gear): the
    geometric stroke is the strut's, and its force is the one the deck gates."""

    two_mass: ClassVar[bool] = False

    def n_unsprung(self):
        return 0

    def body_force_lb(self, aircraft, stroke_jacobian):
        """(m g (1 - lift_ratio), 0, 0): the paper's model."""
        body = aircraft.weight_lb - aircraft.lift_ratio * aircraft.weight_lb
        zero = jnp.zeros_like(body)
        return jnp.stack([body, zero, zero])

    def sprung_body(self, aircraft):
        return aircraft

    def initial_state(self, landing, y0):
        return y0

    def gear_state(self, landing, t, y):
        delta, delta_dot, jac = landing.geometric_strokes(t, y)
        f = self.strut_force_lb(delta, delta_dot)
        return GearState(
            delta, delta_dot, delta, delta_dot, f, f, self.stiffness_scale_lb_ft(), jac
        )

    def airframe_forces_lb(self, state, deck_lb):
        return deck_lb

    def unsprung_accelerations(self, state, deck_lb):
        return jnp.zeros((0,), deck_lb.dtype)

    def energy_ft_lb(self, y, state, pushing):
        """sum over the pushing gears of the strut's elastic energy."""
        return jnp.sum(jnp.where(pushing, self.strut_potential_ft_lb(state.stroke_ft), 0.0))


class LinearGear(AbstractSingleMassGear):
    """The paper's gear: linear spring and damper, f = k delta + c delta_dot (Kolar 2003, eq. 2-3).

    **Fields:** `stiffness_lb_ft` (k, lbf/ft), `damping_lb_s_ft` (c, lbf s/ft), shape (G,).
    """

    DESIGN_PARAMETERS: ClassVar[tuple[str, ...]] = ("stiffness_lb_ft", "damping_lb_s_ft")

    stiffness_lb_ft: Float[Array, " G"]
    damping_lb_s_ft: Float[Array, " G"]

    def strut_force_lb(self, stroke_ft, stroke_rate_ft_s):
        return self.stiffness_lb_ft * stroke_ft + self.damping_lb_s_ft * stroke_rate_ft_s

    def stiffness_scale_lb_ft(self):
        return self.stiffness_lb_ft

    def strut_potential_ft_lb(self, stroke_ft):
        """1/2 k delta^2."""
        return 0.5 * self.stiffness_lb_ft * stroke_ft**2
