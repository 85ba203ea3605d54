"""The sizing problem and its one compiled function, `evaluate`.

The problem: minimise J(u) subject to g_j(u) <= 0 (`_constraints.py`), u the unconstrained design
(`_design.py`: p = exp(log lo + (log hi - log lo) s), s = sigmoid(u) in [0, 1]). `evaluate`
(jitted once per problem structure, shared by every optimizer) returns the augmented Lagrangian
L_A(u; lam, mu) = J(u) + sum psi(g(u), lam, mu), its gradient and a report; every other
operation of the loop (`_loop.py`) is a few host (numpy) operations on the 2-6 design variables.

**First-order optimality** (Nocedal & Wright 2006, sec. 17.4; the measures of ALGENCAN,
Birgin & Martinez 2014): the gradient of L_A is that of the Lagrangian J + sum lam~_j g_j at the
multiplier estimate lam~ = max(0, lam + mu g). Each evaluation reports

- `kkt_residual` = || s - clip(s - dL_A/ds, 0, 1) ||_inf: the projected gradient in the design's
  bounded variables s (each parameter's position in its log range); a component pushing against
  an active bound counts zero, a fixed parameter never counts;
- `feasibility` = max_j | max(g_j, -lam_j / mu) |: the worst violation and, for a constraint with
  a multiplier, how far it is from active (complementarity);
- `worst_violation` = max(0, max_j g_j), the worst relative constraint violation.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.flatten_util
import jax.numpy as jnp
import numpy as np
import optax
from jaxtyping import Array

from landing_jax import (
    Aircraft,
    CaseBatch,
    SolverSettings,
    batch_loads,
    require_ok,
    simulate,
    split_cases,
)

from . import _constraints, _objective
from ._constraints import ConstraintSpec
from ._design import Design, DesignSpace, split_parameter
from ._drop import DropTest, check_drop, drop_terms
from ._objective import ObjectiveSpec


class Problem(eqx.Module):
    """A gear-sizing problem: the aircraft (layout, mass; its gear is the baseline design), the
    design space, the training cases, each gear's reference load R_i (lbf) and available stroke
    S_i (ft), and the static solver, objective and constraint settings. `case_weight` (N,),
    None by default: 1 for a training case in use, 0 for an unused slot of the outer loop's
    padded batch (`_outer.py`), which takes no part in the objective, constraints or report.
    `drop_test` (None by default): the drop-test constraint of `[optimize.drop_test]`
    (`_drop.py`), the sized strut dropped on the rig beside the landings. `mesh` (static,
    None by default): a `jax.sharding.Mesh` whose devices share the cases
    (`landing_jax._sharding.split_cases`; the command line passes one when the process has
    several CPU devices, `landing_jax.io.devices`)."""

    aircraft: Aircraft
    space: DesignSpace
    cases: CaseBatch
    reference_lb: Array
    stroke_ft: Array
    sink_ref_ft_s: Array
    settings: SolverSettings = eqx.field(static=True)
    objective: ObjectiveSpec = eqx.field(static=True)
    constraints: ConstraintSpec = eqx.field(static=True)
    case_weight: Array | None = None
    drop_test: DropTest | None = None
    mesh: object = eqx.field(static=True, default=None)

    def __check_init__(self):
        if self.settings.contact != "smooth":
            raise ValueError("gradients need solver.contact = 'smooth'")


def batch_trajectories(aircraft, cases: CaseBatch, settings: SolverSettings, mesh=None):
    """`simulate` for every case (vmapped; pure; the cases split over `mesh`'s devices if
    given): a failed case does not raise, its `loads.status` says so."""
    cases = split_cases(CaseBatch(cases.touchdown, cases.deck), mesh)
    return jax.vmap(lambda td, dk: simulate(aircraft, td, dk, settings, throw=False))(
        cases.touchdown, cases.deck
    )


def evaluate_terms(problem: Problem, design: Design) -> dict:
    """Objective (smooth and exact), constraint values and summaries of `design` (pure)."""
    aircraft = problem.space.apply(problem.aircraft, design)
    if problem.constraints.needs_trajectory:
        settings = problem.settings.replace(n_output=problem.constraints.rebound_samples)
        traj = batch_trajectories(aircraft, problem.cases, settings, problem.mesh)
        loads = traj.loads
    else:
        traj = None
        loads = batch_loads(aircraft, problem.cases, problem.settings, mesh=problem.mesh)
    ref = problem.reference_lb
    w = problem.case_weight
    cons = _constraints.constraint_values(
        loads,
        problem.stroke_ft,
        problem.constraints,
        aircraft.weight_lb,
        problem.sink_ref_ft_s,
        traj,
        w,
    )
    peak, stroke, status = loads.peak_force_lb, loads.peak_stroke_ft, loads.status
    if w is not None:  # an unused slot of a padded batch: no load, no stroke, no failure
        used = w > 0
        peak = jnp.where(used[:, None], peak, 0.0)
        stroke = jnp.where(used[:, None], stroke, 0.0)
        status = jnp.where(used, status, 0)
    drop = {}
    if problem.drop_test is not None:
        drop = drop_terms(problem.drop_test, design)
        cons = {**cons, **drop.pop("constraints")}
    return dict(
        objective=_objective.objective(loads, ref, problem.objective, w),
        exact_objective=_objective.exact_objective(loads, ref, problem.objective, w),
        constraints=cons,
        violation=_constraints.worst_violation(cons),
        worst_peak_force_lb=jnp.max(peak, axis=0),
        max_stroke_ft=jnp.max(stroke, axis=0),
        status=status,  # (N,) per case; the driver refuses any failure
        **problem.space.group_values(design),  # each design parameter per group
        **drop,  # the drop test's efficiency, maximum stroke and status
    )


def solved(report) -> bool:
    """Whether every training case (and the drop test, if any: solved and past its
    compression) of an evaluation's report solved (host check)."""
    ok = not np.any(np.asarray(report["status"]) != 0)
    if "drop_status" in report:
        ok = ok and int(report["drop_status"]) == 0 and not bool(report["drop_truncated"])
    return ok


def require_solved(report, where: str, problem: Problem) -> None:
    """`require_ok` on the report's training cases, then `check_drop` on `problem`'s drop
    test (if any); `where` ends the message ("at step 3")."""
    require_ok(report["status"], f"optimize: the training cases {where}")
    if problem.drop_test is not None:
        check_drop(report, problem.drop_test.settings.duration_s, where)


def _lagrangian(design, problem, multipliers, mu):
    terms = evaluate_terms(problem, design)
    value = terms["objective"] + _constraints.penalty(terms["constraints"], multipliers, mu)
    return value, terms


def kkt_residual(space: DesignSpace, design: Design, grad: Design):
    """|| s - clip(s - dL/ds, 0, 1) ||_inf over the free parameters, s = sigmoid(u) each
    parameter's position in its log range (dL/ds = dL/du / (s (1 - s)))."""
    out = jnp.asarray(0.0)
    for u, g, free in zip(design.u, grad.u, space.free):
        s = jax.nn.sigmoid(u)
        # at a bound s(1 - s) rounds to 0: the clip then gives 0 pushing out, |s - 0 or 1| in
        pg = s - jnp.clip(s - g / jnp.maximum(s * (1.0 - s), 1e-300), 0.0, 1.0)
        out = jnp.maximum(out, jnp.max(jnp.where(free, jnp.abs(pg), 0.0)))
    return out


def feasibility(constraints: dict, multipliers: dict, mu):
    """max_j | max(g_j, -lam_j / mu) |: violation and complementarity (see the module)."""
    out = jnp.asarray(0.0)
    for k, g in constraints.items():
        out = jnp.maximum(out, jnp.max(jnp.abs(jnp.maximum(g, -multipliers[k] / mu))))
    return out


FORWARD_MAX_PARAMETERS = 4
"""Designs of a single-mass gear with at most this many entries (all groups' u, free or fixed)
are differentiated in forward mode, the others in reverse. The robust objective's gradient on
SS5 spectral cases, this 2-core CPU, in forward passes (docs/benchmark.md): the linear gear,
4 entries, forward 4.4x, reverse 5-6x; 6 entries, level (4.3-4.7 and 4.8-5.5). The oleo gear
(two-mass), 6 entries, 64 cases, rtol 1e-6: forward 8.6x, reverse 5.3x (each tangent 1.3
forward passes), so a two-mass gear's designs stay in reverse mode."""


def derivatives_mode(problem: Problem, design: Design) -> str:
    """Forward mode ("forward") for a single-mass gear's design of at most
    `FORWARD_MAX_PARAMETERS` entries, else "reverse"."""
    size = sum(int(np.size(u)) for u in design.u)
    small = size <= FORWARD_MAX_PARAMETERS
    return "forward" if small and not problem.aircraft.gear.two_mass else "reverse"


def _with_derivatives(problem: Problem, mode: str) -> Problem:
    """`problem` with every solve's `SolverSettings.derivatives` = mode (the landings' and the
    drop test's)."""
    out = dataclasses.replace(problem, settings=problem.settings.replace(derivatives=mode))
    if out.drop_test is not None:
        drop = out.drop_test
        drop = dataclasses.replace(drop, settings=drop.settings.replace(derivatives=mode))
        out = dataclasses.replace(out, drop_test=drop)
    return out


def value_and_gradient(problem: Problem, design: Design, multipliers: dict, penalty):
    """((L_A, terms), dL_A/du) of `design`, in the mode `derivatives_mode` picks: reverse
    (`jax.value_and_grad`) or forward, one tangent per design entry carried with the solve
    (a vmap of `jax.jvp` over the unit vectors, the value and terms from its primal)."""
    mode = derivatives_mode(problem, design)
    problem = _with_derivatives(problem, mode)
    if mode == "reverse":
        return jax.value_and_grad(_lagrangian, has_aux=True)(design, problem, multipliers, penalty)
    flat, unflatten = jax.flatten_util.ravel_pytree(design)

    def along(tangent):
        return jax.jvp(
            lambda x: _lagrangian(unflatten(x), problem, multipliers, penalty),
            (flat,),
            (tangent,),
            has_aux=True,
        )

    value, slopes, terms = jax.vmap(along, out_axes=(None, 0, None))(
        jnp.eye(flat.size, dtype=flat.dtype)
    )
    return (value, terms), unflatten(slopes)


@eqx.filter_jit
@eqx.debug.assert_max_traces(max_traces=None)  # counts traces: eqx.debug.get_num_traces(evaluate)
def evaluate(problem: Problem, design: Design, multipliers: dict, penalty):
    """L_A, its gradient in u (`value_and_gradient`), the constraint values and the report of
    `design` (pure; the one compiled function of the loop). Returns (value, grad,
    constraints, report)."""
    (value, terms), grad = value_and_gradient(problem, design, multipliers, penalty)
    cons = terms["constraints"]
    report = {k: v for k, v in terms.items() if k != "constraints"}
    report["lagrangian"] = value
    report["grad_norm"] = optax.tree.norm(grad)
    report["kkt_residual"] = kkt_residual(problem.space, design, grad)
    report["feasibility"] = feasibility(cons, multipliers, penalty)
    report["worst_violation"] = jnp.maximum(
        0.0, jnp.max(jnp.stack([jnp.max(g) for g in cons.values()]))
    )
    report["multiplier_max"] = jnp.max(jnp.stack([jnp.max(m) for m in multipliers.values()]))
    report["penalty"] = penalty
    report["u"] = {split_parameter(p)[0]: u for p, u in zip(design.names, design.u)}
    return value, grad, cons, report
