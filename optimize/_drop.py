"""The drop-test constraint: the sized strut's efficiency on the rig at its design sink rate.

A strut sized on the aircraft's landings alone need not be a good shock absorber: the worst
SS5 load may be least with a strut whose air spring peaks at the end of the stroke, which on
the drop rig (one gear under the dropped weight, lift = weight, a still platform: FAR 25.723
and `landing_jax.experiments.drop_test`) wastes stroke. `[optimize.drop_test]` adds that drop
to the sizing, as two constraints beside the landings' (`_constraints.py`, g <= 0, relative):

- `drop_efficiency`:  g = 1 - eta_s / eta_min   (eta_min = `min_strut_efficiency`)
- `drop_stroke`:      g = s_max / (S (1 - m)) - 1   (S the strut's stroke, m `stroke_margin`)

with the strut efficiency of the drop test (Currey 1988, ch. 5), from first contact to the
sample of maximum stroke i_m on the drop's output grid,

    eta_s = W_s / (F_s,max s_max),   W_s = sum_{k < i_m} (F_k + F_k+1) / 2 (s_k+1 - s_k),

F_s the strut force on the airframe, s the strut stroke, F_s,max the largest F_s up to i_m and
s_max = s_{i_m}: the same trapezoids on the same grid as `drop_test`'s `strut_efficiency`, so
the sizing's constraint is the number the drop test of the sized strut reports (with the same
rig, solver settings and grid). Its gradient holds i_m and the sample of the peak fixed: at
the maximum stroke s_dot = 0, so the moving upper limit adds nothing to dW_s (first order), and
the maxima are differentiated as the envelope theorem says.

The rig is the aircraft's gear `gear` (its tyre, unsprung weight, stroke, pin), moved under the
CG and vertical, carrying `weight_lb` (sprung + unsprung; default the gear's static share of
the aircraft's weight) with `lift_ratio` (default 1, FAR 25.473(d)); its design parameters are
those of the gear's design group, so one `Design` sizes both.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from landing_jax import Aircraft, FailedCasesError, SolverSettings, Touchdown, require_ok, simulate

from ._design import DesignSpace


@dataclasses.dataclass(frozen=True)
class DropTestSpec:
    """Static description of the drop-test constraint (hashable).

    **Fields:** `gear` (the aircraft's gear dropped), `min_strut_efficiency` eta_min in (0, 1),
    `stroke_margin` m in [0, 1) (the drop's stroke constraint, the landings' by default).
    """

    gear: str
    min_strut_efficiency: float
    stroke_margin: float = 0.0

    def __post_init__(self):
        if not 0 < self.min_strut_efficiency < 1:
            raise ValueError(
                f"optimize.drop_test.min_strut_efficiency = {self.min_strut_efficiency!r}: "
                "expected a number in (0, 1)"
            )
        if not 0 <= self.stroke_margin < 1:
            raise ValueError(
                f"optimize.drop_test stroke_margin = {self.stroke_margin!r}: expected a "
                "fraction in [0, 1)"
            )


class DropTest(eqx.Module):
    """The rig (one gear under the CG), its design space, drop and solver settings, and spec."""

    aircraft: Aircraft
    space: DesignSpace
    touchdown: Touchdown
    settings: SolverSettings = eqx.field(static=True)
    spec: DropTestSpec = eqx.field(static=True)

    def __check_init__(self):
        if self.aircraft.n_gears != 1 or not type(self.aircraft.gear).two_mass:
            raise ValueError("DropTest: the rig drops one oleo (two-mass) gear")


def rig_aircraft(aircraft: Aircraft, gear: str, weight_lb: float, lift_ratio: float = 1.0):
    """The drop rig of `aircraft`'s gear `gear`: that gear alone (every per-gear field sliced),
    under the CG (x = y = 0), vertical (no rake or cant, no height), carrying `weight_lb`."""
    i = aircraft.gear_index(gear)
    g = aircraft.n_gears

    def one(x):
        if eqx.is_array(x) and x.ndim >= 1 and x.shape[0] == g:
            return x[i : i + 1]
        return x

    f = lambda v: jnp.asarray(v, dtype=float)
    return Aircraft(
        weight_lb=f(weight_lb),
        iyy_slug_ft2=f(1000.0),  # under the CG: no rotation is excited (any positive value)
        ixx_slug_ft2=f(1000.0),
        lift_ratio=f(lift_ratio),
        gear_x_ft=f([0.0]),
        gear_y_ft=f([0.0]),
        gear=jax.tree.map(one, aircraft.gear),
        gear_names=(gear,),
    )


def rig_space(space: DesignSpace, aircraft: Aircraft, gear: str) -> DesignSpace:
    """`space` for the rig: the same parameters and groups, its one gear in `gear`'s group."""
    return DesignSpace(
        bounds=space.bounds,
        free=space.free,
        start=space.start,
        parameters=space.parameters,
        group_names=space.group_names,
        gear_group=(space.gear_group[aircraft.gear_index(gear)],),
        pin_stations=space.pin_stations,
    )


def strut_efficiency(traj) -> tuple[Array, Array, Array]:
    """(eta_s, s_max, truncated) of a one-gear drop's `Trajectory` (the module's trapezoids;
    pure; eta_s = 0 for a strut that never leaves top-out, s_max = 0). `truncated` (bool): the
    stroke is largest at the last sample, so the run ended before the compression did and
    eta_s is not the drop's; the host refuses it (`check_drop`: a flag, not `eqx.error_if`,
    whose host callback would keep the program out of JAX's persistent compilation cache)."""
    s = traj.stroke_ft[:, 0]
    f = traj.strut_force_lb[:, 0]
    i_m = jax.lax.stop_gradient(jnp.argmax(s))
    k = jnp.arange(s.shape[0])
    work = jnp.sum(jnp.where(k[:-1] < i_m, 0.5 * (f[1:] + f[:-1]) * jnp.diff(s), 0.0))
    f_max = jnp.max(jnp.where(k <= i_m, f, -jnp.inf))
    s_max = s[i_m]
    used = s_max > 0  # a strut that never leaves top-out: eta 0, not 0 / 0 (no NaN, no NaN grad)
    eta = jnp.where(used, work / jnp.where(used, f_max * s_max, 1.0), 0.0)
    return eta, s_max, i_m >= s.shape[0] - 1


def drop_terms(drop: DropTest, design) -> dict:
    """The drop of `design`'s strut: constraint values (`drop_efficiency`, `drop_stroke`; each
    shape (1,)), its efficiency, maximum stroke (ft) and solver status (pure)."""
    return rig_terms(drop, drop.space.apply(drop.aircraft, design))


def rig_terms(drop: DropTest, rig: Aircraft) -> dict:
    """`drop_terms` of a rig aircraft as it is (`drop.aircraft`: the baseline strut)."""
    traj = simulate(rig, drop.touchdown, None, drop.settings, throw=False)
    eta, s_max, truncated = strut_efficiency(traj)
    stroke = rig.gear.stroke_ft[0]
    limit = stroke * (1.0 - drop.spec.stroke_margin)
    return dict(
        constraints={
            "drop_efficiency": jnp.reshape(1.0 - eta / drop.spec.min_strut_efficiency, (1,)),
            "drop_stroke": jnp.reshape(s_max / limit - 1.0, (1,)),
        },
        drop_strut_efficiency=eta,
        drop_max_stroke_ft=s_max,
        drop_status=traj.loads.status,
        drop_truncated=truncated,
    )


TRUNCATED = (
    "the strut still compresses at the end of the drop's run ([optimize.drop_test] duration_s "
    "= {:g} s): its efficiency is not the drop's; raise duration_s"
)


def check_drop(terms: dict, duration_s: float, where: str) -> None:
    """Raise (`FailedCasesError`) if the drop of an evaluation's terms (or report) failed to
    solve or ended before its compression did (host)."""
    require_ok(jnp.reshape(terms["drop_status"], (1,)), f"optimize: the drop test {where}")
    if bool(terms["drop_truncated"]):
        raise FailedCasesError(f"optimize: the drop test {where}: " + TRUNCATED.format(duration_s))


_rig_terms_jit = eqx.filter_jit(rig_terms)


def drop_report(drop: DropTest, designs: dict) -> dict:
    """metrics.json's `drop_test`: the rig, the bound and, per design (name -> the sized
    aircraft, whose gear `drop.spec.gear` is dropped), the strut efficiency, maximum stroke
    and its fraction of the stroke (host floats; a failed drop raises)."""
    spec = drop.spec
    out = {
        "gear": spec.gear,
        "sink_rate_ft_s": float(drop.touchdown.sink_rate_ft_s),
        "dropped_weight_lb": float(drop.aircraft.weight_lb),
        "lift_ratio": float(drop.aircraft.lift_ratio),
        "min_strut_efficiency": spec.min_strut_efficiency,
        "stroke_margin": spec.stroke_margin,
    }
    for name, aircraft in designs.items():
        rig = rig_aircraft(
            aircraft, spec.gear, float(drop.aircraft.weight_lb), float(drop.aircraft.lift_ratio)
        )
        r = _rig_terms_jit(drop, rig)
        check_drop(r, drop.settings.duration_s, f"of the {name} design")
        stroke = float(rig.gear.stroke_ft[0])
        eta = float(r["drop_strut_efficiency"])
        out[name] = {
            "strut_efficiency": eta,
            "max_stroke_ft": float(r["drop_max_stroke_ft"]),
            "stroke_used_fraction": float(r["drop_max_stroke_ft"]) / stroke,
            "meets_min_strut_efficiency": bool(eta >= spec.min_strut_efficiency),
        }
    return out
