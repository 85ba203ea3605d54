"""Energy absorbed by each strut, its efficiency and the CG load factor, from a `Trajectory`.

On the trajectory's regular output grid (docs/conventions.md, "Energy, efficiency and n_z"):

- energy absorbed by strut i up to its maximum stroke (ft lbf),
      E_i = integral_0^{t_m,i} F_strut,i(t) * stroke_rate_i(t) dt,
  with t_m,i the grid time of gear i's largest stroke (trapezoid rule over the grid);
- strut efficiency  eta_i = E_i / (F_peak,i * s_peak,i), with F_peak,i the largest strut force
  up to t_m,i and s_peak,i = stroke_i(t_m,i) (1/2 for a linear spring, 1 for a constant force);
- the CG load factor  n_z(t) = sum_i F_i(t) / W, F_i the deck's reaction on gear i
  (`Trajectory.load_factor`; 1 is the aircraft's static weight, 0 in free flight).

A gear that never compresses (largest stroke <= 0) absorbs 0 and has no efficiency (NaN).
Pure JAX: no I/O; works under `jax.jit` and `jax.vmap`.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float


class StrutEnergy(eqx.Module):
    """Per gear (G,): `energy_absorbed_ft_lb`, `efficiency` (NaN where the gear never
    compressed), `peak_strut_force_lb` and `peak_stroke_ft` (the efficiency's denominator),
    `time_of_max_stroke_s`; `n_z` (n,): the CG load factor history sum F / W; `peak_n_z`."""

    energy_absorbed_ft_lb: Float[Array, " G"]
    efficiency: Float[Array, " G"]
    peak_strut_force_lb: Float[Array, " G"]
    peak_stroke_ft: Float[Array, " G"]
    time_of_max_stroke_s: Float[Array, " G"]
    n_z: Float[Array, " n"]
    peak_n_z: Float[Array, ""]


def strut_energy(traj) -> StrutEnergy:
    """Energy absorbed by each strut up to its maximum stroke, its efficiency, and n_z(t), from
    `traj.time_s`, `strut_force_lb`, `stroke_ft`, `stroke_rate_ft_s` and `load_factor`."""
    t = jnp.asarray(traj.time_s)
    force = jnp.asarray(traj.strut_force_lb)
    stroke = jnp.asarray(traj.stroke_ft)
    power = force * jnp.asarray(traj.stroke_rate_ft_s)  # (n, G), ft lbf / s
    k = jnp.argmax(stroke, axis=0)  # (G,): grid index of the largest stroke
    idx = jnp.arange(t.shape[0])[:, None]
    dt = jnp.diff(t)[:, None]
    segments = 0.5 * (power[1:] + power[:-1]) * dt  # (n - 1, G)
    energy = jnp.sum(jnp.where(idx[1:] <= k, segments, 0.0), axis=0)
    f_peak = jnp.max(jnp.where(idx <= k, force, -jnp.inf), axis=0)
    s_peak = jnp.take_along_axis(stroke, k[None, :], axis=0)[0]
    compressed = s_peak > 0
    denom = jnp.where(compressed, f_peak * s_peak, 1.0)
    n_z = jnp.asarray(traj.load_factor)
    return StrutEnergy(
        energy_absorbed_ft_lb=jnp.where(compressed, energy, 0.0),
        efficiency=jnp.where(compressed & (denom > 0), energy / denom, jnp.nan),
        peak_strut_force_lb=jnp.where(compressed, f_peak, 0.0),
        peak_stroke_ft=jnp.where(compressed, s_peak, 0.0),
        time_of_max_stroke_s=jnp.where(compressed, t[k], jnp.nan),
        n_z=n_z,
        peak_n_z=jnp.max(n_z),
    )
