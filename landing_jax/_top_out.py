"""The two-mass strut's top-out: rigid until break-out (NACA Report 1154), then a damped stop.

In free flight the air pre-load p0 A - p_atm A holds an oleo strut fully extended against its
top-out stop, and the strut does not move until the force across it exceeds that pre-load
(Milwitzky & Cook, NACA Report 1154, 1953: the strut is rigid until "break-out"). The stop is a
workless constraint, s_i >= 0, carried by a pull lambda_i <= 0 added to the strut force:

    F_s,i = F_free,i(s, s_dot) + lambda_i,      lambda_i <= 0,   lambda_i s_i = 0,

lambda_i is the force that keeps the strut's stroke acceleration at the stop's target,

    s_ddot_i = -2 omega s_dot_i - omega^2 s_i   (= 0 on a strut resting at s = s_dot = 0),

so a resting strut is exactly rigid, whatever omega; a strut that comes back to top-out on the
rebound meets a critically damped stop of natural frequency omega = 2 pi f (its overrun is about
v / (e omega), v the rebound speed: 0.05 in at 3.7 ft/s and f = 50 Hz). Because every strut
acceleration is affine in the pulls, s_ddot = s_ddot(0) + A lambda, with A = d s_ddot / d lambda
(G, G) the mobility of the struts (unsprung mass and airframe; diagonal-dominant, negative
definite), the pulls solve a small complementarity problem; it is solved here by projected
Gauss-Seidel sweeps, elementwise (the same arithmetic batched or single):

    lambda_i <- P_i((r_i - sum_{j != i} A_ij lambda_j) / A_ii),   r = target - s_ddot(0),

with the projection P_i by contact law:

- exact (`ExactContact.locked`): a locked strut takes the whole force (P = identity; the exact
  solver ends the phase when lambda_i reaches 0, the break-out); a free one
  P = gate(s_i) min(x, 0);
- smooth (`SmoothContact`): P = gate(s_i) smin(x, 0), with smin(x, 0) = -r_F(-x) the C^2
  ramp of `_contact.smooth_ramp` over the force band |x| < F_w (F_w = eps k_t: the contact
  switch's width eps times the tyre's stiffness, the same band as the tyre's contact switch).

gate(s) = 1 - S_w(s - w) (`_contact.smoothstep`) is 1 at top-out (s <= 0) and 0 beyond 2w
(w: the strut's `stop_width_ft`): the stop only acts at its end of the stroke. The sweeps
converge geometrically, set by the ratio of the airframe's mobility at a gear to the unsprung
mass's (the paper's aircraft on the kolar2003_oleo gear: off-diagonal row sums 3e-2 of the
diagonal, a Gauss-Seidel contraction of 1e-3 per sweep), so `SWEEPS` of them solve the locked
set to rounding.
"""

import jax.numpy as jnp

from ._contact import smoothstep

SWEEPS = 6
"""Projected Gauss-Seidel sweeps of the pull solve (each G^2 multiply-adds)."""


def top_out_gate(stroke_ft, width_ft):
    """1 at top-out (s <= 0), 0 for s >= 2 w, C^2 between."""
    return 1.0 - smoothstep(stroke_ft - width_ft, width_ft)


def stop_target_ft_s2(stroke_ft, stroke_rate_ft_s, frequency_hz):
    """s_ddot the stop asks for: -2 omega s_dot - omega^2 s (critically damped)."""
    omega = 2.0 * jnp.pi * frequency_hz
    return -2.0 * omega * stroke_rate_ft_s - omega * omega * stroke_ft


def solve_pulls(mobility, residual, project):
    """lambda (G,) by projected Gauss-Seidel: mobility A (G, G), residual r (G,),
    `project(i, x)` gear i's projection of its unconstrained pull x."""
    g = residual.shape[-1]
    lam = [jnp.zeros_like(residual[..., i]) for i in range(g)]
    for _ in range(SWEEPS):
        for i in range(g):
            others = residual[..., i]
            for j in range(g):
                if j != i:
                    others = others - mobility[..., i, j] * lam[j]
            lam[i] = project(i, others / mobility[..., i, i])
    return jnp.stack(lam, axis=-1)
