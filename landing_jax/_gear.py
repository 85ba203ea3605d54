"""Gear force laws.

A law gives the *ungated* strut force f_i(delta_i, delta_dot_i) (lbf) for stroke delta (ft) and
stroke rate (ft/s). The contact model (`_contact.py`) turns it into the force the deck feels,
F_i = f_i while delta_i > 0 and f_i > 0, else 0 (a gear only pushes). The oleo-pneumatic
strut on a tyre (`_oleo.py`) implements the same interface with a second (unsprung) mass.
"""

from __future__ import annotations

import abc
from typing import ClassVar, NamedTuple

import equinox as eqx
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
    """Interface of a gear force law; arrays have one entry per gear, shape (G,).

    `two_mass = False`: the law's force acts between airframe and deck (the paper's gear).
    `two_mass = True` ([`OleoGear`][]): the strut acts between airframe and an unsprung mass
    that has its own coordinate, and a tyre law carries the deck contact (`_oleo.py`).
    `DESIGN_PARAMETERS`: names of the (G,) fields that sizing and sensitivities vary.
    """

    two_mass: ClassVar[bool] = False
    DESIGN_PARAMETERS: ClassVar[tuple[str, ...]] = ()

    @abc.abstractmethod
    def strut_force_lb(
        self, stroke_ft: Float[Array, " G"], stroke_rate_ft_s: Float[Array, " G"]
    ) -> Float[Array, " G"]:
        """Ungated strut force f(delta, delta_dot) (lbf); may be negative (a pull)."""

    @abc.abstractmethod
    def stiffness_scale_lb_ft(self) -> Float[Array, " G"]:
        """A stiffness (lbf/ft) that converts force to an equivalent stroke, f / k, so that
        the contact switch on force has the same width (ft) as the switch on stroke."""


class LinearGear(AbstractGear):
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
