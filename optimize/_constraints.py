"""Constraints of the gear design and their augmented Lagrangian.

Every constraint is written g <= 0 in relative (dimensionless) form, one per case n and gear i:

- stroke:      g_ni = delta_max,ni / (S_i (1 - m)) - 1   (S_i = available stroke `stroke_ft`, ft;
               m = `stroke_margin`, the fraction of it kept in reserve, default 0)
- load factor: g_n  = n_max,n / n_limit - 1         (optional; n = sum_i F_i / W)
- rebound:     g_n  = (v_up,n - v_limit) / v_ref    (optional; v_up = max_t (-z_dot), the CG's
               largest upward speed after the first contact, ft/s; v_ref = the sink rate)

Inequalities enter the Powell-Hestenes-Rockafellar augmented Lagrangian (Nocedal & Wright 2006,
eq. 17.65 and the update 17.66, for g <= 0):

    psi(g, lam, mu) = (max(0, lam + mu g)^2 - lam^2) / (2 mu),   lam <- max(0, lam + mu g),

with a multiplier lam >= 0 per constraint and a penalty mu. At a KKT point lam g = 0, and the
feasibility reached is reported as the largest g (relative violation) on the training cases.

A training batch padded for the outer loop (`_outer.py`) carries a weight per case (1 in use,
0 an unused slot): an unused slot's constraints read g = -1 (inactive: no multiplier, no
penalty).
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp


@dataclasses.dataclass(frozen=True)
class ConstraintSpec:
    """Static description of the constraints (hashable).

    **Fields:** `max_load_factor` (None: no limit), `max_rebound_ft_s` (None: no limit),
    `rebound_samples` (output points per landing used for the rebound speed), `stroke_margin`
    m in [0, 1): the stroke constraint is delta_max <= S (1 - m).
    """

    max_load_factor: float | None = None
    max_rebound_ft_s: float | None = None
    rebound_samples: int = 64
    stroke_margin: float = 0.0

    def __post_init__(self):
        if self.max_load_factor is not None and not self.max_load_factor > 0:
            raise ValueError(f"optimize.max_load_factor = {self.max_load_factor!r}: expected > 0")
        if self.max_rebound_ft_s is not None and not self.max_rebound_ft_s >= 0:
            raise ValueError(
                f"optimize.max_rebound_ft_s = {self.max_rebound_ft_s!r}: expected >= 0"
            )
        if int(self.rebound_samples) < 2:
            raise ValueError("optimize.rebound_samples: expected an integer >= 2")
        if not 0 <= self.stroke_margin < 1:
            raise ValueError(
                f"optimize.stroke_margin = {self.stroke_margin!r}: expected a fraction in [0, 1)"
            )

    @property
    def names(self) -> tuple[str, ...]:
        out = ("stroke",)
        if self.max_load_factor is not None:
            out += ("load_factor",)
        if self.max_rebound_ft_s is not None:
            out += ("rebound",)
        return out

    @property
    def needs_trajectory(self) -> bool:
        return self.max_rebound_ft_s is not None


def rebound_speed_ft_s(traj):
    """v_up (per case) = max over output times after first contact of -z_dot (ft/s, up)."""
    first = jnp.min(traj.loads.first_contact_s, axis=-1)  # (N,)
    after = traj.time_s[None, :] >= first[:, None]  # (N, n)
    up = -traj.q_dot[..., 0]
    return jnp.max(jnp.where(after, up, -1e6), axis=-1)  # finite: no NaN gradients


def constraint_values(
    loads, stroke_ft, spec: ConstraintSpec, weight_lb, sink_ref_ft_s, traj=None, case_weight=None
) -> dict:
    """The constraint values g (<= 0 feasible) by name: arrays (N, G) or (N,); with
    `case_weight` (N,), a case of weight 0 reads g = -1 (see the module)."""
    del weight_lb  # the load factor is already normalised by W
    limit = stroke_ft if spec.stroke_margin == 0 else stroke_ft * (1.0 - spec.stroke_margin)
    out = {"stroke": loads.peak_stroke_ft / limit - 1.0}
    if spec.max_load_factor is not None:
        out["load_factor"] = loads.peak_load_factor / spec.max_load_factor - 1.0
    if spec.max_rebound_ft_s is not None:
        if traj is None:
            raise ValueError("the rebound constraint needs trajectories")
        out["rebound"] = (rebound_speed_ft_s(traj) - spec.max_rebound_ft_s) / sink_ref_ft_s
    if case_weight is not None:
        used = case_weight > 0
        out = {
            k: jnp.where(used.reshape(used.shape + (1,) * (g.ndim - 1)), g, -1.0)
            for k, g in out.items()
        }
    return out


def init_multipliers(values: dict) -> dict:
    return {k: jnp.zeros_like(v) for k, v in values.items()}


def penalty(values: dict, multipliers: dict, mu):
    """sum over all constraints of psi(g, lam, mu) (PHR; see the module docstring)."""
    total = 0.0
    for k, g in values.items():
        lam = multipliers[k]
        total = total + jnp.sum(jnp.maximum(0.0, lam + mu * g) ** 2 - lam**2) / (2.0 * mu)
    return total


def update_multipliers(values: dict, multipliers: dict, mu) -> dict:
    return {k: jnp.maximum(0.0, multipliers[k] + mu * g) for k, g in values.items()}


def worst_violation(values: dict) -> dict:
    """max g per constraint (positive: violated, relative)."""
    return {k: jnp.max(g) for k, g in values.items()}
