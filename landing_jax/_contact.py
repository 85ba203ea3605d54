"""Contact switching: the exact step and its C^2 smoothing.

Exact: F = H(delta) max(0, f), with H the unit step. Smooth (width eps, ft):

    F = S_eps(delta) * f * S_eps(f / k)

with S_eps the quintic smoothstep over [-eps, eps] (C^2, compact support, odd about 1/2). The
switch is centred on the contact point, so S_eps - H is odd and the impulse error of the damper
force, c * integral (S_eps - H) d delta, vanishes; what remains is O(eps^2). A one-sided switch
(0 -> 1 over [0, eps]) would lag contact by eps/2 and converge only at first order.
"""

from __future__ import annotations

import jax.numpy as jnp


def smoothstep(x, width):
    """Quintic smoothstep: 0 for x <= -width, 1 for x >= width, C^2, S(0) = 1/2."""
    s = jnp.clip((x + width) / (2.0 * width), 0.0, 1.0)
    return s * s * s * (s * (6.0 * s - 15.0) + 10.0)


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
