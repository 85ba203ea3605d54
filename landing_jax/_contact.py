"""Contact switching: the exact step and its C^2 smoothing.

Exact: F = H(delta) max(0, f), with H the unit step. Smooth (width eps, ft):

    F = S_eps(delta) * f * S_eps(f / k)

with S_eps the quintic smoothstep over [-eps, eps] (C^2, compact support, odd about 1/2). The
switch is centred on the contact point, so S_eps - H is odd and the impulse error of the damper
force, c * integral (S_eps - H) d delta, vanishes; what remains is O(eps^2). A one-sided switch
(0 -> 1 over [0, eps]) would lag contact by eps/2 and converge only at first order.

The two laws are the contact variants of a landing (`_dynamics.Landing.contact`), chosen once
when it is built: `SmoothContact` (its half-width) and `ExactContact` (its active set,
which the exact solver replaces phase by phase). Both gate the ungated force of the element
that touches the deck (the strut of a single-mass gear, the tyre of a two-mass one).
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float

from ._gear import GearState


def smoothstep(x, width):
    """Quintic smoothstep: 0 for x <= -width, 1 for x >= width, C^2, S(0) = 1/2."""
    s = jnp.clip((x + width) / (2.0 * width), 0.0, 1.0)
    return s * s * s * (s * (6.0 * s - 15.0) + 10.0)


def smooth_ramp(x, width):
    """C^2 ramp: 0 for x <= -w, x for x >= w; the integral of the quintic smoothstep."""
    s = jnp.clip((x + width) / (2.0 * width), 0.0, 1.0)
    inner = 2.0 * width * s**4 * (s * (s - 3.0) + 2.5)
    return jnp.where(x >= width, x, inner)


def smooth_ramp_integral(x, width):
    """integral_{-inf}^x r(t) dt, closed form (the stops' elastic energy / k_stop)."""
    s = jnp.clip((x + width) / (2.0 * width), 0.0, 1.0)
    inner = 4.0 * width**2 * s**5 * (s * (s / 7.0 - 0.5) + 0.5)
    return jnp.where(x >= width, 4.0 * width**2 / 7.0 + 0.5 * (x * x - width * width), inner)


def smooth_contact_force(stroke_ft, strut_force_lb, stiffness_lb_ft, width_ft):
    """F = S(delta) f S(f / k): C^2 in (delta, f); equals the exact force outside |.| < width."""
    return (
        smoothstep(stroke_ft, width_ft)
        * strut_force_lb
        * smoothstep(strut_force_lb / stiffness_lb_ft, width_ft)
    )


def contact_indicator(stroke_ft, strut_force_lb, stiffness_lb_ft):
    """c = min(delta, f / k) (ft): the gear pushes on the deck exactly when c > 0.

    Its zero crossings are the contact changes that exact mode locates as events.
    """
    return jnp.minimum(stroke_ft, strut_force_lb / stiffness_lb_ft)


class AbstractContact(eqx.Module):
    """A contact law: the deck's reaction from the ungated gear state; arrays (G,)."""

    @abc.abstractmethod
    def deck_force_lb(self, state: GearState) -> Float[Array, " G"]:
        """Deck reaction F_i >= 0 (lbf) of each gear."""

    @abc.abstractmethod
    def pushing(self, state: GearState) -> Bool[Array, " G"]:
        """Which gears push on the deck (whose contact element stores elastic energy)."""

    @abc.abstractmethod
    def top_out_pull(self, gear: int, pull_lb, gate, scale_lb_ft):
        """A two-mass strut's top-out pull (`_top_out.py`): gear `gear`'s projection of the
        pull `pull_lb` that would hold it at the stop's target; `gate` (1 at top-out, 0 beyond
        the stop's reach) and `scale_lb_ft` (its tyre's stiffness) are that gear's."""


class SmoothContact(AbstractContact):
    """F = S(delta) f S(f / k), the C^2 law above. **Field:** `width_ft` (eps, ft, static)."""

    width_ft: float = eqx.field(static=True)

    def deck_force_lb(self, state):
        return smooth_contact_force(
            state.contact_ft, state.contact_force_lb, state.scale_lb_ft, self.width_ft
        )

    def pushing(self, state):
        """c_i > 0: the gears the exact law would have pushing."""
        return contact_indicator(state.contact_ft, state.contact_force_lb, state.scale_lb_ft) > 0

    def top_out_pull(self, gear, pull_lb, gate, scale_lb_ft):
        """gate smin(pull, 0): C^2 in the pull over |pull| < eps k (the force band of the
        tyre's contact switch)."""
        return -gate * smooth_ramp(-pull_lb, self.width_ft * scale_lb_ft)


class ExactContact(AbstractContact):
    """F = f on the gears of the active set, else 0: between two events the set is fixed and
    the force exact. **Fields:** `active` (G,) bool; `locked` (G,) bool, the two-mass struts
    still rigid at top-out (`_top_out.py`), all False unless given."""

    active: Bool[Array, " G"]
    locked: Bool[Array, " G"] | None = None

    def deck_force_lb(self, state):
        return jnp.where(self.active, state.contact_force_lb, 0.0)

    def pushing(self, state):
        return self.active

    def top_out_pull(self, gear, pull_lb, gate, scale_lb_ft):
        """A locked strut takes the whole pull (the solver ends the phase where it reaches 0,
        the break-out); a free one gate min(pull, 0)."""
        free = gate * jnp.minimum(pull_lb, 0.0)
        if self.locked is None:
            return free
        return jnp.where(self.locked[gear], pull_lb, free)
