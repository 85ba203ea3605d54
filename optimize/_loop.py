"""The optimisation loop: an augmented Lagrangian minimised by L-BFGS (default) or an optax
first-order method, stopped on first-order optimality, resumable bitwise.

    problem = Problem(aircraft, space, cases, reference_lb, stroke_ft, ...)
    result = run(problem, LoopSpec(), checkpoint_path="ckpt.npz")

The problem: minimise J(u) subject to g_j(u) <= 0 (`_constraints.py`), u the unconstrained design
(`_design.py`: p = exp(log lo + (log hi - log lo) s), s = sigmoid(u) in [0, 1]). One compiled
function, `evaluate` (jitted once per problem structure, shared by every optimizer), returns the
augmented Lagrangian L_A(u; lam, mu) = J(u) + sum psi(g(u), lam, mu), its gradient and a report;
every other operation of the loop is a few host (numpy) operations on the 2-6 design variables.

**First-order optimality** (Nocedal & Wright 2006, sec. 17.4; the measures of ALGENCAN,
Birgin & Martinez 2014): the gradient of L_A is that of the Lagrangian J + sum lam~_j g_j at the
multiplier estimate lam~ = max(0, lam + mu g). Each evaluation reports

- `kkt_residual` = || s - clip(s - dL_A/ds, 0, 1) ||_inf: the projected gradient in the design's
  bounded variables s (each parameter's position in its log range); a component pushing against
  an active bound counts zero, a fixed parameter never counts;
- `feasibility` = max_j | max(g_j, -lam_j / mu) |: the worst violation and, for a constraint with
  a multiplier, how far it is from active (complementarity);
- `worst_violation` = max(0, max_j g_j), the worst relative constraint violation.

The run stops (`converged`) at the first evaluation with `kkt_residual <= kkt_tol` and
`feasibility <= constraint_tol`, or at `max_iter` evaluations of accepted points (steps); with
`patience` set, also when the best feasible objective has improved by less than a relative `tol`
over `patience` steps (opt-in, off by default).

**L-BFGS** (`optimizer = "lbfgs"`, inner/outer augmented Lagrangian, N&W algorithm 17.4): the
inner iterations minimise L_A at fixed (lam, mu) by L-BFGS (N&W algorithm 7.4, `memory_size`
pairs) with the weak Wolfe line search of Lewis & Overton (2013), which copes with the kinks of
a worst case over many cases (first trial step 1, shortened so that no u moves by more than
`max_step`; at most `max_linesearch` evaluations, then once more from steepest descent; a trial
where a case fails to solve is rejected like one that does not decrease L_A). When
`kkt_residual` falls below the inner tolerance max(kkt_tol, min(feasibility, 0.1)) (or no
decrease is found) the outer iteration updates lam <- max(0, lam + mu g), and
mu <- min(mu * penalty_growth, penalty_max) if `feasibility` did not fall below a quarter of its
value at the previous update (then the L-BFGS memory restarts: the Hessian changed); the point
is evaluated again under the new multipliers. One step = one accepted point (a line-search step
or a multiplier update); `evaluations` counts every solve of the batch, line-search trials
included. A point where no decrease is found and the multipliers no longer change ends the run
(`no_decrease`).

**First-order** (`adam`, `adamw`, `sgd`, `rmsprop`, `adabelief`): one optax update per step at
the rate of `schedule`, and every `multiplier_every` steps the same multiplier and penalty update.

Each step's report (objective, exact values, constraint violations, residuals, step size, design)
is of the accepted point u_k; `multiplier_update` is 1 where that point was evaluated under
multipliers just updated (L-BFGS: the outer iteration's step, of size 0; first-order: every
`multiplier_every`-th step, the update made at the step before). The driver returns the best
iterate that meets every constraint to `constraint_tol` on the training cases (lowest exact
objective) and checkpoints the full state (design, optimizer state or L-BFGS memory,
multipliers, penalty) and history every `checkpoint_every` steps, so that a run resumed from a
checkpoint is bitwise the run that was not interrupted (the resumed run evaluates its
checkpoint's point once more: deterministic).

Every training case must solve: the run stops with `FailedCasesError` (naming how many cases
failed, with which status, and at which step) at the first accepted iterate where any case fails,
before it is kept or checkpointed.
"""

from __future__ import annotations

import dataclasses
import functools
import io
import json
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jaxtyping import Array

from landing_jax import Aircraft, CaseBatch, SolverSettings, batch_loads, require_ok, simulate
from landing_jax.io.files import write_atomic

from . import _constraints, _objective
from ._constraints import ConstraintSpec
from ._design import Design, DesignSpace, split_parameter
from ._objective import ObjectiveSpec

OPTIMIZERS = ("lbfgs", "adam", "adamw", "sgd", "rmsprop", "adabelief")
FIRST_ORDER = OPTIMIZERS[1:]
SCHEDULES = ("constant", "cosine", "exponential", "warmup_cosine")
FEASIBILITY_DECREASE = 0.25
"""mu grows at a multiplier update unless `feasibility` fell below this fraction of its value at
the previous update."""
ARMIJO = 1e-4
"""Sufficient decrease of the L-BFGS line search: L_A(u + t d) <= L_A(u) + ARMIJO t grad . d."""
WOLFE = 0.9
"""Weak Wolfe curvature condition of the line search: grad(u + t d) . d >= WOLFE grad(u) . d."""


@dataclasses.dataclass(frozen=True)
class LoopSpec:
    """Optimiser, augmented-Lagrangian and stopping settings (static, hashable).

    **Fields:** `optimizer` (one of `OPTIMIZERS`; "lbfgs" the default), `kkt_tol` (the
    projected-gradient residual accepted as stationary), `constraint_tol` (the relative
    violation, and complementarity, accepted as feasible), `max_iter` (steps), `penalty` mu_0,
    `penalty_growth`, `penalty_max`; L-BFGS: `memory_size`, `max_step` (the largest move of any
    u in one trial step), `max_linesearch` (halvings); first-order: `learning_rate` (in u),
    `schedule` (one of `SCHEDULES`; decays to `final_lr_factor` x the rate over `max_iter`),
    `warmup_steps`, `multiplier_every`, `schedule_steps` (the decay horizon of the schedule;
    default `max_iter`, so that a run stopped early with a smaller `max_iter` keeps the
    schedule of the full run); `patience` (None: off) and `tol` (an opt-in stop when the best
    feasible objective stalls); `checkpoint_every` (steps; 0: never).
    """

    optimizer: str = "lbfgs"
    kkt_tol: float = 1e-4
    constraint_tol: float = 1e-3
    max_iter: int = 200
    penalty: float = 10.0
    penalty_growth: float = 10.0
    penalty_max: float = 1e6
    memory_size: int = 10
    max_step: float = 1.0
    max_linesearch: int = 10
    learning_rate: float = 0.05
    schedule: str = "constant"
    final_lr_factor: float = 0.01
    warmup_steps: int = 0
    multiplier_every: int = 5
    patience: int | None = None
    tol: float = 1e-5
    checkpoint_every: int = 10
    schedule_steps: int | None = None

    def __post_init__(self):
        def bad(key, value, expected):
            raise ValueError(f"optimize.{key} = {value!r}: expected {expected}")

        if self.optimizer not in OPTIMIZERS:
            bad("optimizer", self.optimizer, f"one of {OPTIMIZERS}")
        if self.schedule not in SCHEDULES:
            bad("schedule", self.schedule, f"one of {SCHEDULES}")
        if not self.learning_rate > 0:
            bad("learning_rate", self.learning_rate, "> 0")
        if not 0 < self.final_lr_factor <= 1:
            bad("final_lr_factor", self.final_lr_factor, "in (0, 1]")
        if self.max_iter < 1:
            bad("max_iter", self.max_iter, "an integer >= 1")
        if not self.kkt_tol > 0:
            bad("kkt_tol", self.kkt_tol, "> 0")
        if not self.constraint_tol > 0:
            bad("constraint_tol", self.constraint_tol, "> 0")
        if not self.penalty > 0 or not self.penalty_growth >= 1:
            bad("penalty", (self.penalty, self.penalty_growth), "penalty > 0, growth >= 1")
        if self.memory_size < 1:
            bad("memory_size", self.memory_size, "an integer >= 1")
        if not self.max_step > 0:
            bad("max_step", self.max_step, "> 0")
        if self.max_linesearch < 1:
            bad("max_linesearch", self.max_linesearch, "an integer >= 1")
        if self.multiplier_every < 1:
            bad("multiplier_every", self.multiplier_every, "an integer >= 1")
        if self.patience is not None and self.patience < 1:
            bad("patience", self.patience, "an integer >= 1 (or none)")
        if self.checkpoint_every < 0:
            bad("checkpoint_every", self.checkpoint_every, "an integer >= 0")


def learning_rate_at(spec: LoopSpec, step: int) -> float:
    """The first-order rate of `spec`'s schedule at `step` (0 for L-BFGS: its step is the line
    search's)."""
    if spec.optimizer == "lbfgs":
        return 0.0
    return float(_schedule(spec)(step))


@functools.cache
def _schedule(spec: LoopSpec):
    lr = spec.learning_rate
    n = spec.max_iter if spec.schedule_steps is None else spec.schedule_steps
    if spec.schedule == "constant":
        return optax.constant_schedule(lr)
    if spec.schedule == "cosine":
        return optax.cosine_decay_schedule(lr, n, alpha=spec.final_lr_factor)
    if spec.schedule == "exponential":
        return optax.exponential_decay(lr, n, spec.final_lr_factor)
    return optax.warmup_cosine_decay_schedule(
        lr * spec.final_lr_factor, lr, max(spec.warmup_steps, 1), n, lr * spec.final_lr_factor
    )


@functools.cache
def make_optimizer(spec: LoopSpec) -> optax.GradientTransformation:
    """The optax transformation of a first-order `spec` (cached: one object per spec, so one
    compilation)."""
    if spec.optimizer not in FIRST_ORDER:
        raise ValueError(f"make_optimizer: {spec.optimizer!r} is not a first-order optimizer")
    make = dict(
        adam=optax.adam,
        adamw=optax.adamw,
        sgd=optax.sgd,
        rmsprop=optax.rmsprop,
        adabelief=optax.adabelief,
    )[spec.optimizer]
    return make(_schedule(spec))


class Problem(eqx.Module):
    """A gear-sizing problem: the aircraft (layout, mass; its gear is the baseline design), the
    design space, the training cases, each gear's reference load R_i (lbf) and available stroke
    S_i (ft), and the static solver, objective and constraint settings. `case_weight` (N,),
    None by default: 1 for a training case in use, 0 for an unused slot of the outer loop's
    padded batch (`_outer.py`), which takes no part in the objective, constraints or report."""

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

    def __check_init__(self):
        if self.settings.contact != "smooth":
            raise ValueError("gradients need solver.contact = 'smooth'")


def batch_trajectories(aircraft, cases: CaseBatch, settings: SolverSettings):
    """`simulate` for every case (vmapped; pure): a failed case does not raise, its
    `loads.status` says so."""
    return jax.vmap(lambda td, dk: simulate(aircraft, td, dk, settings, throw=False))(
        cases.touchdown, cases.deck
    )


def evaluate_terms(problem: Problem, design: Design) -> dict:
    """Objective (smooth and exact), constraint values and summaries of `design` (pure)."""
    aircraft = problem.space.apply(problem.aircraft, design)
    if problem.constraints.needs_trajectory:
        settings = problem.settings.replace(n_output=problem.constraints.rebound_samples)
        traj = batch_trajectories(aircraft, problem.cases, settings)
        loads = traj.loads
    else:
        traj = None
        loads = batch_loads(aircraft, problem.cases, problem.settings)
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
    return dict(
        objective=_objective.objective(loads, ref, problem.objective, w),
        exact_objective=_objective.exact_objective(loads, ref, problem.objective, w),
        constraints=cons,
        violation=_constraints.worst_violation(cons),
        worst_peak_force_lb=jnp.max(peak, axis=0),
        max_stroke_ft=jnp.max(stroke, axis=0),
        status=status,  # (N,) per case; the driver refuses any failure
        **problem.space.group_values(design),  # each design parameter per group
    )


class Memory(eqx.Module):
    """The L-BFGS memory: the last `count` step and gradient-change pairs (s, y) of u, oldest
    first, in the rows `memory_size - count ..` of `s` and `y` (flat u, the design's order)."""

    s: Array
    y: Array
    count: Array


class OptState(eqx.Module):
    """Everything the loop carries: the design u, the optimizer's state (optax's, or the L-BFGS
    `Memory`), multipliers (per constraint, shapes of the constraint arrays), the penalty mu,
    the step count, `feasibility` at the last multiplier update (inf before the first), the last
    step size and the count of evaluations."""

    design: Design
    opt_state: optax.OptState | Memory
    multipliers: dict
    penalty: Array
    step: Array
    feasibility: Array
    step_size: Array
    evaluations: Array


def _n_u(design: Design) -> int:
    return sum(int(np.size(u)) for u in design.u)


def init_state(problem: Problem, loop: LoopSpec, design: Design | None = None) -> OptState:
    design = problem.space.init() if design is None else design
    shapes = jax.eval_shape(evaluate_terms, problem, design)["constraints"]
    mult = {k: jnp.zeros(v.shape, v.dtype) for k, v in shapes.items()}
    if loop.optimizer == "lbfgs":
        n = _n_u(design)
        opt_state = Memory(
            s=jnp.zeros((loop.memory_size, n)),
            y=jnp.zeros((loop.memory_size, n)),
            count=jnp.asarray(0, jnp.int32),
        )
    else:
        opt_state = make_optimizer(loop).init(design)
    return OptState(
        design=design,
        opt_state=opt_state,
        multipliers=mult,
        penalty=jnp.asarray(loop.penalty, float),
        step=jnp.asarray(0, jnp.int32),
        feasibility=jnp.asarray(np.inf),
        step_size=jnp.asarray(0.0),
        evaluations=jnp.asarray(0, jnp.int32),
    )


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


@eqx.filter_jit
@eqx.debug.assert_max_traces(max_traces=None)  # counts traces: eqx.debug.get_num_traces(evaluate)
def evaluate(problem: Problem, design: Design, multipliers: dict, penalty):
    """L_A, its gradient in u, the constraint values and the report of `design` (pure; the one
    compiled function of the loop). Returns (value, grad, constraints, report)."""
    (value, terms), grad = jax.value_and_grad(_lagrangian, has_aux=True)(
        design, problem, multipliers, penalty
    )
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


def _update_multipliers(loop: LoopSpec, state: OptState, cons: dict, feas) -> OptState:
    """lam <- max(0, lam + mu g); mu grows unless `feas` fell below FEASIBILITY_DECREASE x its
    value at the previous update (host arithmetic: deterministic)."""
    mult = _constraints.update_multipliers(cons, state.multipliers, state.penalty)
    grow = not float(feas) <= FEASIBILITY_DECREASE * float(state.feasibility)
    mu = min(float(state.penalty) * loop.penalty_growth, loop.penalty_max) if grow else None
    new = dataclasses.replace(
        state,
        multipliers=mult,
        feasibility=jnp.asarray(float(feas)),
    )
    if mu is not None and mu != float(state.penalty):
        new = dataclasses.replace(new, penalty=jnp.asarray(mu))
        if isinstance(new.opt_state, Memory):  # the Hessian of L_A changed: restart the memory
            new = dataclasses.replace(new, opt_state=_empty(new.opt_state))
    return new


@eqx.filter_jit
def _optax_update(loop: LoopSpec, grad: Design, opt_state, design: Design):
    # optax mixes Python floats with its int32 step count (b1**count, min(count, steps)): it
    # runs under standard dtype promotion even where the caller's is strict
    with jax.numpy_dtype_promotion("standard"):
        updates, opt_state = make_optimizer(loop).update(grad, opt_state, design)
    return optax.apply_updates(design, updates), opt_state


def _first_order_advance(loop, state: OptState, grad, cons, report) -> OptState:
    """One optax update from `state` (whose evaluation gave `grad`, `cons`, `report`) and, every
    `multiplier_every` steps, the multiplier update at its point."""
    lr = learning_rate_at(loop, int(state.step))
    design, opt_state = _optax_update(loop, grad, state.opt_state, state.design)
    new = state
    if (int(state.step) + 1) % loop.multiplier_every == 0:
        new = _update_multipliers(loop, state, cons, report["feasibility"])
    return dataclasses.replace(
        new,
        design=design,
        opt_state=opt_state,
        step=state.step + 1,
        step_size=jnp.asarray(lr),
    )


def step(problem: Problem, loop: LoopSpec, state: OptState) -> tuple[OptState, dict]:
    """One first-order step (see the module docstring): evaluate `state`'s design, update.
    Returns (state, report of the evaluated point)."""
    if loop.optimizer not in FIRST_ORDER:
        raise ValueError("step: a first-order optimizer; L-BFGS steps are taken by `run`")
    _, grad, cons, report = evaluate(problem, state.design, state.multipliers, state.penalty)
    return _first_order_advance(loop, state, grad, cons, report), report


# ---------------------------------------------------------------------------------------------
# L-BFGS on the host (2-6 variables)


def _flat(design_like: Design) -> np.ndarray:
    return np.concatenate([np.atleast_1d(np.asarray(u, float)) for u in design_like.u])


def _unflat(like: Design, x: np.ndarray) -> Design:
    out, i = {}, 0
    for name, u in zip(like.names, like.u):
        n = int(np.size(u))
        out[name] = jnp.asarray(x[i : i + n].reshape(np.shape(u)))
        i += n
    return Design(out)


def lbfgs_direction(grad: np.ndarray, s: np.ndarray, y: np.ndarray, count: int) -> np.ndarray:
    """-H grad by the two-loop recursion (Nocedal & Wright 2006, algorithm 7.4), H0 = gamma I
    with gamma = s.y / y.y of the newest pair (1 without pairs)."""
    m = s.shape[0]
    rows = range(m - count, m)
    q = grad.copy()
    alpha = {}
    for i in reversed(rows):
        rho = 1.0 / float(y[i] @ s[i])
        alpha[i] = rho * float(s[i] @ q)
        q = q - alpha[i] * y[i]
    gamma = float(s[-1] @ y[-1]) / float(y[-1] @ y[-1]) if count else 1.0
    r = gamma * q
    for i in rows:
        rho = 1.0 / float(y[i] @ s[i])
        beta = rho * float(y[i] @ r)
        r = r + s[i] * (alpha[i] - beta)
    return -r


def _empty(mem: Memory) -> Memory:
    return Memory(jnp.zeros_like(mem.s), jnp.zeros_like(mem.y), jnp.asarray(0, jnp.int32))


def _push(mem: Memory, s_new: np.ndarray, y_new: np.ndarray) -> Memory:
    """Append a pair (dropping the oldest) if its curvature s.y is positive, else keep."""
    if not float(s_new @ y_new) > 1e-12 * float(np.linalg.norm(s_new) * np.linalg.norm(y_new)):
        return mem
    s = np.concatenate([np.asarray(mem.s)[1:], s_new[None]])
    y = np.concatenate([np.asarray(mem.y)[1:], y_new[None]])
    count = min(int(mem.count) + 1, s.shape[0])
    return Memory(jnp.asarray(s), jnp.asarray(y), jnp.asarray(count, jnp.int32))


# ---------------------------------------------------------------------------------------------
# the driver


def _flatten_report(report: dict) -> dict:
    """Host copy of a step report, flat: name -> float or list of floats."""
    out = {}
    for k, v in report.items():
        if isinstance(v, dict):
            for kk, vv in v.items():
                out[f"{k}_{kk}"] = np.asarray(vv).tolist()
        else:
            out[k] = np.asarray(v).tolist()
    return out


@dataclasses.dataclass
class Result:
    """What `run` returns. `design` is the selected iterate (see `best_step`), `history` one
    row per step (host lists), `feasible` whether it meets `constraint_tol`, `converged`
    whether the first-order optimality test stopped the run, `stop_reason` ("kkt",
    "patience", "max_iter", or "no_decrease": L-BFGS found no decrease, steepest descent
    included, with its multipliers already at their update)."""

    design: Design
    best_step: int
    feasible: bool
    converged: bool
    n_steps: int
    history: list
    state: OptState
    stop_reason: str = "max_iter"


def max_violation(row: dict) -> float:
    return max(v for k, v in row.items() if k.startswith("violation_"))


def _best(history: list[dict], constraint_tol: float) -> tuple[int, bool]:
    feas = [i for i, r in enumerate(history) if max_violation(r) <= constraint_tol]
    if feas:
        return min(feas, key=lambda i: (history[i]["exact_objective"], i)), True
    return min(range(len(history)), key=lambda i: (max_violation(history[i]), i)), False


def _stalled(history: list[dict], loop: LoopSpec) -> bool:
    """The opt-in patience stop: the best feasible exact objective improved by less than a
    relative `tol` over the last `patience` steps."""
    n = len(history)
    if loop.patience is None or n <= loop.patience:
        return False

    def best_upto(m):
        vals = [
            r["exact_objective"] for r in history[:m] if max_violation(r) <= loop.constraint_tol
        ]
        return min(vals) if vals else None

    now, before = best_upto(n), best_upto(n - loop.patience)
    return before is not None and before - now <= loop.tol * abs(now)


def _optimal(row: dict, loop: LoopSpec) -> bool:
    return row["kkt_residual"] <= loop.kkt_tol and row["feasibility"] <= loop.constraint_tol


def save_checkpoint(path, state: OptState, history: list[dict], fingerprint: str) -> None:
    """State leaves (exact dtypes) and history (JSON; floats round-trip exactly), atomically."""
    leaves = jax.tree.leaves(state)
    arrays = {f"leaf_{i:03d}": np.asarray(x) for i, x in enumerate(leaves)}
    meta = json.dumps({"fingerprint": fingerprint, "history": history})
    buf = io.BytesIO()
    np.savez(buf, meta=np.asarray(meta), **arrays)
    write_atomic(path, buf.getvalue())


def load_checkpoint(path, like: OptState, fingerprint: str) -> tuple[OptState, list[dict]]:
    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
        if meta["fingerprint"] != fingerprint:
            raise ValueError(
                f"{path}: checkpoint is of another problem or config; delete it or drop --resume"
            )
        leaves, treedef = jax.tree.flatten(like)
        new = []
        for i, ref in enumerate(leaves):
            a = z[f"leaf_{i:03d}"]
            if a.shape != np.shape(ref) or a.dtype != np.asarray(ref).dtype:
                raise ValueError(f"{path}: checkpoint leaf {i} has shape/dtype {a.shape} {a.dtype}")
            new.append(jnp.asarray(a))
    return jax.tree.unflatten(treedef, new), meta["history"]


class _Evaluator:
    """`evaluate` at a state's multipliers, with host copies; counts evaluations."""

    def __init__(self, problem: Problem):
        self.problem = problem

    def __call__(self, state: OptState, design: Design | None = None):
        d = state.design if design is None else design
        value, grad, cons, report = evaluate(self.problem, d, state.multipliers, state.penalty)
        return float(value), _flat(grad), grad, cons, report


def _row(report: dict, state: OptState, multiplier_update: bool = False) -> dict:
    rep = dict(report)
    rep.pop("status", None)
    row = _flatten_report(rep)
    row["step_size"] = float(state.step_size)
    row["evaluations"] = int(state.evaluations)
    row["multiplier_update"] = int(multiplier_update)
    return row


def multiplier_update_steps(history: list[dict], loop: LoopSpec) -> np.ndarray:
    """The steps whose point was evaluated under multipliers (and penalty) just updated: the
    rows with `multiplier_update` = 1, or, for a history written before that column existed,
    the rule that made them (L-BFGS: a step of size 0 after the first; first-order: every
    `multiplier_every`-th step)."""
    steps = np.arange(len(history))
    if history and all("multiplier_update" in r for r in history):
        return steps[np.asarray([r["multiplier_update"] for r in history], bool)]
    if loop.optimizer == "lbfgs":
        size = np.asarray([r["step_size"] for r in history], float)
        return steps[(size == 0) & (steps > 0)]
    return steps[(steps > 0) & (steps % loop.multiplier_every == 0)]


def inner_tol(loop: LoopSpec, feas: float) -> float:
    """The inner iterations' tolerance on the KKT residual: loose while the constraints are far
    from met (no use polishing a minimiser of L_A whose multipliers are still wrong), `kkt_tol`
    once `feasibility` is below it: max(kkt_tol, min(feasibility, 0.1))."""
    return max(loop.kkt_tol, min(feas, 0.1))


def _weak_wolfe(ev, state, x, value, g, d, slope, t, max_evals):
    """The weak Wolfe line search of Lewis & Overton (2013, "Nonsmooth optimization via
    quasi-Newton methods", sec. 4.2), made for kinks like the worst case's: bisect while the
    sufficient decrease fails (or a case fails to solve), double while the slope along d is
    still below WOLFE x the initial one. Returns (evaluations, (t, design, evaluation) or None);
    out of evaluations it takes the last point with sufficient decrease, if any."""
    lo, hi, best = 0.0, np.inf, None
    for j in range(max_evals):
        trial = _unflat(state.design, x + t * d)
        out = ev(state, trial)
        ok = not np.any(np.asarray(out[4]["status"]) != 0) and np.isfinite(out[0])
        if not (ok and out[0] <= value + ARMIJO * t * slope):
            hi = t
        elif float(out[1] @ d) < WOLFE * slope:
            lo, best = t, (t, trial, out)
        else:
            return j + 1, (t, trial, out)
        t = 0.5 * (lo + hi) if np.isfinite(hi) else 2.0 * lo
    return max_evals, best


def _lbfgs_advance(loop: LoopSpec, ev: _Evaluator, state: OptState, cur):
    """One L-BFGS step: an inner line-search step, or (inner converged, or no decrease found)
    the outer multiplier update at the same point. Returns (state, evaluation), or (state, None)
    when no decrease was found and the outer iteration has nothing to change."""
    value, g, grad, cons, report = cur
    n_eval = int(state.evaluations)
    if float(report["kkt_residual"]) > inner_tol(loop, float(report["feasibility"])):
        mem = state.opt_state
        x = _flat(state.design)
        for restart in (False, True):  # no decrease along the L-BFGS direction: steepest descent
            if restart and int(mem.count) == 0:
                break
            if restart:
                mem = _empty(mem)
            d = lbfgs_direction(g, np.asarray(mem.s), np.asarray(mem.y), int(mem.count))
            slope = float(g @ d)
            if not slope < 0:  # not a descent direction: restart from steepest descent
                mem = _empty(mem)
                d, slope = -g, -float(g @ g)
            t = min(1.0, loop.max_step / max(float(np.max(np.abs(d))), 1e-300))
            found = _weak_wolfe(ev, state, x, value, g, d, slope, t, loop.max_linesearch)
            n_eval += found[0]
            if found[1] is not None:
                t, trial, out = found[1]
                new = dataclasses.replace(
                    state,
                    design=trial,
                    opt_state=_push(mem, t * d, out[1] - g),
                    step=state.step + 1,
                    step_size=jnp.asarray(t),
                    evaluations=jnp.asarray(n_eval, jnp.int32),
                )
                return new, out
    # the outer iteration: new multipliers (and maybe penalty) at the same point
    new = _update_multipliers(loop, state, cons, report["feasibility"])
    same = float(new.penalty) == float(state.penalty) and all(
        np.array_equal(np.asarray(new.multipliers[k]), np.asarray(state.multipliers[k]))
        for k in state.multipliers
    )
    if same and float(report["kkt_residual"]) > loop.kkt_tol:
        # no decrease found and nothing for the outer iteration to change: the run is stuck
        # (a kink or the solver's noise at this point); the driver stops ("no_decrease")
        return dataclasses.replace(state, evaluations=jnp.asarray(n_eval, jnp.int32)), None
    new = dataclasses.replace(
        new,
        step=state.step + 1,
        step_size=jnp.asarray(0.0),
        evaluations=jnp.asarray(n_eval + 1, jnp.int32),
    )
    return new, ev(new)


def run(
    problem: Problem,
    loop: LoopSpec = LoopSpec(),
    *,
    checkpoint_path: str | Path | None = None,
    resume: bool = False,
    progress: bool = True,
    fingerprint: str = "",
    callback=None,
    design: Design | None = None,
    start: OptState | None = None,
) -> Result:
    """Run the loop (see the module docstring) from `design` (default the space's start).

    **Arguments:** `checkpoint_path` (written every `loop.checkpoint_every` steps and at the
    end), `resume` (continue from it if it exists), `progress` (tqdm bar), `fingerprint` (a
    string identifying the config; a checkpoint of another is refused), `callback(i, row)`
    after each step (an exception there stops the run: the checkpoint stays), `start` (a whole
    initial state, e.g. a warm start with multipliers; instead of `design`).
    """
    state = init_state(problem, loop, design) if start is None else start
    history: list[dict] = []
    if resume and checkpoint_path is not None and Path(checkpoint_path).exists():
        state, history = load_checkpoint(checkpoint_path, state, fingerprint)
    from tqdm.auto import tqdm

    ev = _Evaluator(problem)
    bar = tqdm(
        total=loop.max_iter,
        initial=len(history),
        disable=not progress,
        desc="optimize",
        dynamic_ncols=True,
    )

    def keep(state, cur, multiplier_update=False):
        require_ok(cur[4]["status"], f"optimize: the training cases at step {len(history)}")
        row = _row(cur[4], state, multiplier_update)
        history.append(row)
        i = len(history)
        bar.update(1)
        bar.set_postfix(
            obj=f"{row['exact_objective']:.4f}",
            kkt=f"{row['kkt_residual']:.1e}",
            feas=f"{row['feasibility']:.1e}",
        )
        every = loop.checkpoint_every
        if checkpoint_path is not None and every and i % every == 0:
            save_checkpoint(checkpoint_path, state, history, fingerprint)
        if callback is not None:
            callback(i, row)

    try:
        cur = ev(state)  # a resumed run evaluates its checkpoint's point again (not counted)
        if not history:
            state = dataclasses.replace(state, evaluations=jnp.asarray(1, jnp.int32))
            keep(state, cur)
        reason = None
        while reason is None:
            if _optimal(history[-1], loop):
                reason = "kkt"
            elif _stalled(history, loop):
                reason = "patience"
            elif len(history) >= loop.max_iter:
                reason = "max_iter"
            else:
                if loop.optimizer == "lbfgs":
                    state, cur = _lbfgs_advance(loop, ev, state, cur)
                    if cur is None:
                        reason = "no_decrease"
                        break
                    updated = float(state.step_size) == 0.0  # the outer iteration's step
                else:
                    updated = (int(state.step) + 1) % loop.multiplier_every == 0
                    state = _first_order_advance(loop, state, cur[2], cur[3], cur[4])
                    state = dataclasses.replace(state, evaluations=state.evaluations + 1)
                    cur = ev(state)
                keep(state, cur, updated)
    finally:
        bar.close()
    if checkpoint_path is not None:
        save_checkpoint(checkpoint_path, state, history, fingerprint)
    if reason == "kkt":  # the optimal point: the last, feasible to constraint_tol
        best, feasible = len(history) - 1, True
    else:
        best, feasible = _best(history, loop.constraint_tol)
    row = history[best]
    best_design = problem.space.design(
        {p: jnp.asarray(row[f"u_{split_parameter(p)[0]}"]) for p in problem.space.parameters}
    )
    return Result(
        best_design, best, feasible, reason == "kkt", len(history), history, state, reason
    )
