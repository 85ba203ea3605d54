"""Robust peak-load objectives over a batch of cases (docs/conventions.md, "Peak loads").

Each gear's peak load is normalised by a reference R_i (its static load share, or a given
allowable), r_ni = P_ni / R_i for case n and gear i. Three aggregates:

- `"max"`: the smooth worst case over cases and gears,
      J = T log sum_{n,i} exp(r_ni / T),   max r <= J <= max r + T log(N G),
  with temperature T (in units of r; T -> 0 gives the exact worst case);
- `"mean"`: the mean over cases of the per-case smooth worst gear,
      m_n = T log sum_i exp(r_ni / T),   J = mean_n m_n;
- `"cvar"`: the conditional value at risk at level alpha of m_n: the mean of the
  ceil((1 - alpha) N) largest m_n (Rockafellar & Uryasev 2000; alpha = 0 is the mean).

P_ni is the smooth-in-time peak `Loads.smooth_peak_force_lb` (`peak = "smooth"`) or the exact
Hermite peak `Loads.peak_force_lb` (`peak = "exact"`; differentiable almost everywhere by the
envelope theorem). Whatever the gradient sees, `exact_objective` reports the non-smooth value.

With a weight per case (`case_weight`, 1 or 0: the outer loop's padded training batch,
`_outer.py`) a case of weight 0 takes no part: it is left out of the sums and maxima, the mean
is over the cases in use, and CVaR's tail has ceil((1 - alpha) N_used) cases.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from landing_jax import Aircraft, Loads

OBJECTIVES = ("max", "mean", "cvar")
PEAKS = ("smooth", "exact")


@dataclasses.dataclass(frozen=True)
class ObjectiveSpec:
    """Static description of the objective (hashable: part of the jitted step's cache key).

    **Fields:** `kind` (one of `OBJECTIVES`), `temperature` T (> 0, units of the normalised
    load), `cvar_alpha` in [0, 1), `peak` (one of `PEAKS`).
    """

    kind: str = "max"
    temperature: float = 0.02
    cvar_alpha: float = 0.9
    peak: str = "smooth"

    def __post_init__(self):
        if self.kind not in OBJECTIVES:
            raise ValueError(f"optimize.objective = {self.kind!r}: expected one of {OBJECTIVES}")
        if self.peak not in PEAKS:
            raise ValueError(f"optimize.peak = {self.peak!r}: expected one of {PEAKS}")
        if not self.temperature > 0:
            raise ValueError(f"optimize.temperature = {self.temperature!r}: expected > 0")
        if not 0 <= self.cvar_alpha < 1:
            raise ValueError(f"optimize.cvar_alpha = {self.cvar_alpha!r}: expected in [0, 1)")


def static_load_lb(aircraft: Aircraft) -> np.ndarray:
    """Each gear's share of the weight at rest: the least-norm F >= 0 solving G^T F = (W, 0, 0)
    (force and pitch/roll moment balance; exact for a tricycle: mains W a / (2 (a + b)) each,
    nose W b / (a + b)). Evaluated once, outside tracing (numpy)."""
    gmat = np.asarray(aircraft.gear_matrix(), float)
    w = float(aircraft.weight_lb)
    f, *_ = np.linalg.lstsq(gmat.T, np.array([w, 0.0, 0.0]), rcond=None)
    if np.any(f <= 0):
        raise ValueError(
            f"static load share {f.tolist()} has a gear carrying no load; give allowable_lb"
        )
    return f


def _soft_max(x, temperature, axis=None):
    return temperature * jax.scipy.special.logsumexp(x / temperature, axis=axis)


def _top_mean(x, alpha):
    n = x.shape[0]
    k = max(1, math.ceil((1.0 - alpha) * n - 1e-9))
    top, _ = jax.lax.top_k(x, k)
    return jnp.mean(top)


def normalised_peaks(loads: Loads, reference_lb, peak: str):
    """r (N, G) = peak force / reference."""
    p = loads.smooth_peak_force_lb if peak == "smooth" else loads.peak_force_lb
    return p / reference_lb


def _masked_top_mean(x, alpha, weight):
    """`_top_mean` over the cases of weight > 0: a fixed shape, a traced tail count."""
    used = weight > 0
    n = jnp.sum(used.astype(x.dtype))
    k = jnp.maximum(1.0, jnp.ceil((1.0 - alpha) * n - 1e-9))
    top = -jnp.sort(-jnp.where(used, x, -jnp.inf))  # descending, unused last
    take = jnp.arange(x.shape[0], dtype=x.dtype) < k
    return jnp.sum(jnp.where(take, top, 0.0)) / k


def _weighted(per_case, spec, weight):
    used = weight > 0
    if spec.kind == "mean":
        return jnp.sum(jnp.where(used, per_case, 0.0)) / jnp.sum(used.astype(per_case.dtype))
    return _masked_top_mean(per_case, spec.cvar_alpha, weight)


def objective(loads: Loads, reference_lb, spec: ObjectiveSpec, case_weight=None):
    """The smooth objective J (scalar) of a batch of `loads` (leading case axis); with
    `case_weight` (N,) only the cases of weight > 0 (see the module)."""
    r = normalised_peaks(loads, reference_lb, spec.peak)
    t = spec.temperature
    if case_weight is not None:
        if spec.kind == "max":  # an unused case at -inf: weight 0 in the sum, no gradient
            return _soft_max(jnp.where((case_weight > 0)[:, None], r, -jnp.inf), t)
        return _weighted(_soft_max(r, t, axis=1), spec, case_weight)
    if spec.kind == "max":
        return _soft_max(r, t)
    per_case = _soft_max(r, t, axis=1)
    if spec.kind == "mean":
        return jnp.mean(per_case)
    return _top_mean(per_case, spec.cvar_alpha)


def exact_objective(loads: Loads, reference_lb, spec: ObjectiveSpec, case_weight=None):
    """The same aggregate with the exact peaks and hard maxima (what the smooth one tracks)."""
    r = loads.peak_force_lb / reference_lb
    per_case = jnp.max(r, axis=1)
    if case_weight is not None:
        if spec.kind == "max":
            return jnp.max(jnp.where(case_weight > 0, per_case, -jnp.inf))
        return _weighted(per_case, spec, case_weight)
    if spec.kind == "max":
        return jnp.max(per_case)
    if spec.kind == "mean":
        return jnp.mean(per_case)
    return _top_mean(per_case, spec.cvar_alpha)
