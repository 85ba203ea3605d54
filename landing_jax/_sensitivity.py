"""Sensitivities of each gear's peak load and peak stroke to the design, for every case.

The design vector p (P = D G + 3) is each of the gear law's D design parameters for every gear
(`DESIGN_PARAMETERS`: for the linear gear the stiffness k_i, lbf/ft, and damping c_i, lbf s/ft;
for the oleo gear the pre-charge p0, psia, the air volume V0, in^3, and the orifice diameter
d_o, in), then the mass properties W (lbf), I_xx, I_yy (slug ft^2). For each case,

    J_F[i, j] = d F_peak,i / d p_j,     J_S[i, j] = d S_peak,i / d p_j,

by forward mode through the smooth-contact solver (the exact peak of the continuous solution
is differentiable by the envelope theorem: its gradient is the gradient of the force at the
peak's time): `jax.vmap(jax.jacfwd(...))` over the cases, P tangents carried with each solve
(`SolverSettings(derivatives="forward")`), for every gear law.

Forward, not reverse, mode, measured on 64 sinusoidal-deck cases of `experiments.speed`
(linear gear, default smooth tolerances, this 2-core CPU; docs/batches.md):
- **Speed.** The linear gear (P = 9): 2.1 ms per case, against 4.1-4.4 for `vmap(jacrev)`
  (6 reverse passes, each step recomputed from its checkpoint); compilation 15 s against 23 s.
- **Two-mass gear, vectorised.** XLA took over 10 minutes to compile `vmap(jacrev)` of the
  oleo solve (why was not isolated), so it ran one reverse pass per output row, case after
  case (`lax.map`): 2.3 s per case. `vmap(jacfwd)` compiles in ~55 s and runs 0.14 s per
  case (P = 12), 16x.
- **Accuracy** is the same where the solve is quiet (`tests/test_sensitivity.py`: the two
  modes within 4.6e-7 in elasticity at rtol 1e-10). At the default tolerances the nose's
  peak derivatives are path-sensitive in both: against central differences at rtol 1e-10,
  13 of the 64 cases (forward) and 17 (reverse) have a nose elasticity more than 1 % off
  (the worst 50 % in both; the mains' at most 4 %, the same in both). Sensitivities of a
  light nose load want a tight rtol.

The normalised (elasticity) form is

    E_F[i, j] = d ln F_peak,i / d ln p_j = J_F[i, j] p_j / F_peak,i,

the percentage change of the load per percent change of the parameter. It is undefined (NaN)
for a gear that never touches (F_peak = 0) and for a stroke that is not positive.

A case that fails to solve does not raise: `Sensitivities.status` holds its [`Status`][], and
its peaks and Jacobians are 0 (so its elasticities are NaN, undefined), not results.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._aircraft import Aircraft
from ._batch import CaseBatch, map_chunks, strong_floats
from ._settings import SolverSettings
from ._sharding import split_cases
from ._simulate import landing_loads


def _gear_parameters(aircraft: Aircraft) -> tuple[str, ...]:
    names = type(aircraft.gear).DESIGN_PARAMETERS
    if not names:
        raise TypeError(f"{type(aircraft.gear).__name__} declares no DESIGN_PARAMETERS")
    return names


def parameter_names(aircraft: Aircraft) -> tuple[str, ...]:
    """`<parameter>.<gear>` for each design parameter and gear (linear gear:
    `stiffness_lb_ft.<gear>` x G, `damping_lb_s_ft.<gear>` x G), then `weight_lb`,
    `ixx_slug_ft2`, `iyy_slug_ft2`."""
    g = aircraft.gear_names
    per_gear = tuple(f"{p}.{n}" for p in _gear_parameters(aircraft) for n in g)
    return per_gear + ("weight_lb", "ixx_slug_ft2", "iyy_slug_ft2")


def design_vector(aircraft: Aircraft) -> Float[Array, " P"]:
    """p = (each design parameter of every gear, W, I_xx, I_yy)."""
    gear = aircraft.gear
    return jnp.concatenate(
        [getattr(gear, p) for p in _gear_parameters(aircraft)]
        + [jnp.stack([aircraft.weight_lb, aircraft.ixx_slug_ft2, aircraft.iyy_slug_ft2])]
    )


def with_design(aircraft: Aircraft, p) -> Aircraft:
    """`aircraft` with the design vector `p` (inverse of `design_vector`)."""
    g, names = aircraft.n_gears, _gear_parameters(aircraft)
    d = len(names)
    values = tuple(p[i * g : (i + 1) * g] for i in range(d)) + (
        p[d * g],
        p[d * g + 1],
        p[d * g + 2],
    )
    return eqx.tree_at(
        lambda a: (
            tuple(getattr(a.gear, n) for n in names) + (a.weight_lb, a.ixx_slug_ft2, a.iyy_slug_ft2)
        ),
        aircraft,
        values,
    )


class Sensitivities(eqx.Module):
    """Jacobians of peak loads and strokes over a batch.

    **Fields:** `parameter_values` (P,), `peak_force_lb`, `peak_stroke_ft` (n, G),
    `d_force_d_param` (n, G, P) in lbf per unit of p_j, `d_stroke_d_param` (n, G, P) in ft per
    unit of p_j, `status` (n,) int32 [`Status`][] codes (0 = ok; a failed case's peaks and
    Jacobians are 0); static `parameter_names`, `gear_names`. Properties `force_elasticity`,
    `stroke_elasticity` (n, G, P): d ln F / d ln p.
    """

    parameter_values: Float[Array, " P"]
    peak_force_lb: Float[Array, "n G"]
    peak_stroke_ft: Float[Array, "n G"]
    d_force_d_param: Float[Array, "n G P"]
    d_stroke_d_param: Float[Array, "n G P"]
    parameter_names: tuple[str, ...] = eqx.field(static=True)
    gear_names: tuple[str, ...] = eqx.field(static=True)
    status: Array | None = None

    @staticmethod
    def _elasticity(jac, value, p):
        ok = value > 0
        return jnp.where(ok[..., None], jac * p / jnp.where(ok, value, 1.0)[..., None], jnp.nan)

    @property
    def force_elasticity(self):
        return self._elasticity(self.d_force_d_param, self.peak_force_lb, self.parameter_values)

    @property
    def stroke_elasticity(self):
        return self._elasticity(self.d_stroke_d_param, self.peak_stroke_ft, self.parameter_values)


def _peaks(p, aircraft, touchdown, deck, settings):
    loads = landing_loads(with_design(aircraft, p), touchdown, deck, settings, throw=False)
    out = jnp.stack([loads.peak_force_lb, loads.peak_stroke_ft])
    return out, (out, loads.status)


def _jacobians(aircraft, cases, settings, mesh=None):
    cases = split_cases(cases, mesh)
    p = design_vector(aircraft)
    forward = settings.replace(derivatives="forward")
    jac, (val, status) = jax.vmap(
        jax.jacfwd(_peaks, has_aux=True), in_axes=(None, None, 0, 0, None)
    )(p, aircraft, cases.touchdown, cases.deck, forward)  # (n, 2, G, P), (n, 2, G)
    ok = (status == 0)[:, None, None, None]
    return dict(jac=jnp.where(ok, jac, 0.0), val=val, status=status)


_jacobians_jit = eqx.filter_jit(_jacobians)


def batch_sensitivities(
    aircraft: Aircraft,
    cases: CaseBatch,
    settings: SolverSettings = SolverSettings(),
    chunk_size: int | None = None,
    progress: bool | str = False,
    mesh=None,
) -> Sensitivities:
    """d(peak force, peak stroke)/d(design) for every case, by forward mode through the
    smooth-contact solve (module docstring).

    **Arguments:** as [`batch_loads`][] (`mesh`: each chunk's cases split over its devices,
    `_sharding.split_cases`); `settings.contact` must be "smooth" (the exact mode's event
    times are not differentiated). **Returns:** [`Sensitivities`][].
    """
    if settings.contact != "smooth":
        raise ValueError("batch_sensitivities needs settings.contact = 'smooth'")
    aircraft = strong_floats(aircraft)
    p = design_vector(aircraft)
    cases = strong_floats(CaseBatch(cases.touchdown, cases.deck))
    if chunk_size is None:
        out = _jacobians_jit(aircraft, cases, settings, mesh)
    else:
        out = map_chunks(
            lambda c: _jacobians_jit(aircraft, c, settings, mesh), cases, chunk_size, progress
        )
    jac, val = out["jac"], out["val"]
    return Sensitivities(
        parameter_values=p,
        peak_force_lb=val[:, 0],
        peak_stroke_ft=val[:, 1],
        d_force_d_param=jac[:, 0],
        d_stroke_d_param=jac[:, 1],
        status=out["status"],
        parameter_names=parameter_names(aircraft),
        gear_names=aircraft.gear_names,
    )
