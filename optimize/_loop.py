"""The optimisation loop: one jitted augmented-Lagrangian step with optax, a resumable driver.

    problem = Problem(aircraft, space, cases, reference_lb, stroke_ft, ...)
    result = run(problem, LoopSpec(max_iter=200), checkpoint_path="ckpt.npz")

Step k (`step`, jitted once per problem structure): evaluate the batch at the design u_k, take
the gradient of the augmented Lagrangian L(u) = J(u) + sum psi(g(u), lam_k, mu_k) (see
`_constraints.py`), apply the optax update, and every `multiplier_every` steps update
lam <- max(0, lam + mu g(u_k)) and mu <- min(mu * growth, mu_max). The step's report (objective,
exact values, constraint violations, design) is of u_k, before the update.

The driver returns the best iterate that meets every constraint to `constraint_tol` on the
training cases (lowest exact objective), stops when that best has improved by less than a
relative `tol` over `patience` steps or at `max_iter`, and checkpoints the full state and history
every `checkpoint_every` steps, so that a run resumed from a checkpoint is bitwise the run that
was not interrupted.

Every training case must solve: the run stops with `FailedCasesError` (naming how many cases
failed, with which status, and at which step) at the first iterate where any case fails, before
that step's update is kept or checkpointed.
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

OPTIMIZERS = ("adam", "adamw", "sgd", "rmsprop", "adabelief")
SCHEDULES = ("constant", "cosine", "exponential", "warmup_cosine")


@dataclasses.dataclass(frozen=True)
class LoopSpec:
    """Optimiser, schedule, augmented-Lagrangian and stopping settings (static, hashable).

    **Fields:** `optimizer` (one of `OPTIMIZERS`), `learning_rate` (in the unconstrained u),
    `schedule` (one of `SCHEDULES`; decays to `final_lr_factor` x the rate over `max_iter`),
    `warmup_steps`, `max_iter`, `tol` and `patience` (stopping), `penalty` mu_0,
    `penalty_growth`, `penalty_max`, `multiplier_every`, `constraint_tol` (relative violation
    accepted as feasible), `checkpoint_every` (steps; 0: never), `schedule_steps` (the decay
    horizon of the schedule; default `max_iter`, so that a run stopped early with a smaller
    `max_iter` keeps the schedule of the full run).
    """

    optimizer: str = "adam"
    learning_rate: float = 0.05
    schedule: str = "constant"
    final_lr_factor: float = 0.01
    warmup_steps: int = 0
    max_iter: int = 200
    tol: float = 1e-5
    patience: int = 20
    penalty: float = 10.0
    penalty_growth: float = 1.0
    penalty_max: float = 1e4
    multiplier_every: int = 5
    constraint_tol: float = 1e-3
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
        if not self.penalty > 0 or not self.penalty_growth >= 1:
            bad("penalty", (self.penalty, self.penalty_growth), "penalty > 0, growth >= 1")
        if self.multiplier_every < 1:
            bad("multiplier_every", self.multiplier_every, "an integer >= 1")
        if self.checkpoint_every < 0:
            bad("checkpoint_every", self.checkpoint_every, "an integer >= 0")


@functools.cache
def make_optimizer(spec: LoopSpec) -> optax.GradientTransformation:
    """The optax transformation of `spec` (cached: one object per spec, so one compilation)."""
    lr = spec.learning_rate
    n = spec.max_iter if spec.schedule_steps is None else spec.schedule_steps
    if spec.schedule == "constant":
        sched = optax.constant_schedule(lr)
    elif spec.schedule == "cosine":
        sched = optax.cosine_decay_schedule(lr, n, alpha=spec.final_lr_factor)
    elif spec.schedule == "exponential":
        sched = optax.exponential_decay(lr, n, spec.final_lr_factor)
    else:
        sched = optax.warmup_cosine_decay_schedule(
            lr * spec.final_lr_factor, lr, max(spec.warmup_steps, 1), n, lr * spec.final_lr_factor
        )
    make = dict(
        adam=optax.adam,
        adamw=optax.adamw,
        sgd=optax.sgd,
        rmsprop=optax.rmsprop,
        adabelief=optax.adabelief,
    )[spec.optimizer]
    return make(sched)


class Problem(eqx.Module):
    """A gear-sizing problem: the aircraft (layout, mass; its gear is the baseline design), the
    design space, the training cases, each gear's reference load R_i (lbf) and available stroke
    S_i (ft), and the static solver, objective and constraint settings."""

    aircraft: Aircraft
    space: DesignSpace
    cases: CaseBatch
    reference_lb: Array
    stroke_ft: Array
    sink_ref_ft_s: Array
    settings: SolverSettings = eqx.field(static=True)
    objective: ObjectiveSpec = eqx.field(static=True)
    constraints: ConstraintSpec = eqx.field(static=True)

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
    cons = _constraints.constraint_values(
        loads,
        problem.stroke_ft,
        problem.constraints,
        aircraft.weight_lb,
        problem.sink_ref_ft_s,
        traj,
    )
    return dict(
        objective=_objective.objective(loads, ref, problem.objective),
        exact_objective=_objective.exact_objective(loads, ref, problem.objective),
        constraints=cons,
        violation=_constraints.worst_violation(cons),
        worst_peak_force_lb=jnp.max(loads.peak_force_lb, axis=0),
        max_stroke_ft=jnp.max(loads.peak_stroke_ft, axis=0),
        status=loads.status,  # (N,) per case; the driver refuses any failure
        **problem.space.group_values(design),  # each design parameter per group
    )


class OptState(eqx.Module):
    """Everything the loop carries: the design u, the optax state, multipliers (per constraint,
    shapes of the constraint arrays), the penalty mu and the step count."""

    design: Design
    opt_state: optax.OptState
    multipliers: dict
    penalty: Array
    step: Array


def init_state(problem: Problem, loop: LoopSpec, design: Design | None = None) -> OptState:
    design = problem.space.init() if design is None else design
    shapes = jax.eval_shape(evaluate_terms, problem, design)["constraints"]
    mult = {k: jnp.zeros(v.shape, v.dtype) for k, v in shapes.items()}
    return OptState(
        design=design,
        opt_state=make_optimizer(loop).init(design),
        multipliers=mult,
        penalty=jnp.asarray(loop.penalty, float),
        step=jnp.asarray(0, jnp.int32),
    )


def _lagrangian(design, problem, multipliers, mu):
    terms = evaluate_terms(problem, design)
    value = terms["objective"] + _constraints.penalty(terms["constraints"], multipliers, mu)
    return value, terms


@eqx.filter_jit
@eqx.debug.assert_max_traces(max_traces=None)  # counts traces: eqx.debug.get_num_traces(step)
def step(problem: Problem, loop: LoopSpec, state: OptState) -> tuple[OptState, dict]:
    """One augmented-Lagrangian step (pure; see the module docstring). Returns (state, report)."""
    optimizer = make_optimizer(loop)
    (value, terms), grad = jax.value_and_grad(_lagrangian, has_aux=True)(
        state.design, problem, state.multipliers, state.penalty
    )
    # optax mixes Python floats with its int32 step count (b1**count, min(count, steps)): it
    # runs under standard dtype promotion even where the caller's is strict
    with jax.numpy_dtype_promotion("standard"):
        updates, opt_state = optimizer.update(grad, state.opt_state, state.design)
    design = optax.apply_updates(state.design, updates)
    now = (state.step + 1) % loop.multiplier_every == 0
    new_mult = _constraints.update_multipliers(
        terms["constraints"], state.multipliers, state.penalty
    )
    mult = jax.tree.map(lambda a, b: jnp.where(now, a, b), new_mult, state.multipliers)
    mu = jnp.where(
        now, jnp.minimum(state.penalty * loop.penalty_growth, loop.penalty_max), state.penalty
    )
    report = {k: v for k, v in terms.items() if k != "constraints"}
    report["lagrangian"] = value
    report["grad_norm"] = optax.tree.norm(grad)
    report["penalty"] = state.penalty
    report["u"] = {split_parameter(p)[0]: u for p, u in zip(state.design.names, state.design.u)}
    new = OptState(design, opt_state, mult, mu, state.step + 1)
    return new, report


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
    row per evaluated step (host lists), `feasible` whether it meets `constraint_tol`."""

    design: Design
    best_step: int
    feasible: bool
    converged: bool
    n_steps: int
    history: dict
    state: OptState


def max_violation(row: dict) -> float:
    return max(v for k, v in row.items() if k.startswith("violation_"))


def _best(history: list[dict], constraint_tol: float) -> tuple[int, bool]:
    feas = [i for i, r in enumerate(history) if max_violation(r) <= constraint_tol]
    if feas:
        return min(feas, key=lambda i: (history[i]["exact_objective"], i)), True
    return min(range(len(history)), key=lambda i: (max_violation(history[i]), i)), False


def _converged(history: list[dict], loop: LoopSpec) -> bool:
    n = len(history)
    if n <= loop.patience:
        return False

    def best_upto(m):
        vals = [
            r["exact_objective"] for r in history[:m] if max_violation(r) <= loop.constraint_tol
        ]
        return min(vals) if vals else None

    now, before = best_upto(n), best_upto(n - loop.patience)
    return before is not None and before - now <= loop.tol * abs(now)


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
) -> Result:
    """Optimise `problem`; see the module docstring.

    **Arguments:** `checkpoint_path` (written every `loop.checkpoint_every` steps and at the
    end), `resume` (continue from it if it exists), `progress` (tqdm bar), `fingerprint` (a
    string identifying the config; a checkpoint of another is refused), `callback(i, row)`
    after each step (an exception there stops the run: the checkpoint stays).
    """
    state = init_state(problem, loop, design)
    history: list[dict] = []
    if resume and checkpoint_path is not None and Path(checkpoint_path).exists():
        state, history = load_checkpoint(checkpoint_path, state, fingerprint)
    from tqdm.auto import tqdm

    bar = tqdm(
        total=loop.max_iter,
        initial=len(history),
        disable=not progress,
        desc="optimize",
        dynamic_ncols=True,
    )
    converged = _converged(history, loop)
    try:
        while len(history) < loop.max_iter and not converged:
            new_state, report = step(problem, loop, state)
            require_ok(report.pop("status"), f"optimize: the training cases at step {len(history)}")
            state = new_state
            row = _flatten_report(report)
            history.append(row)
            i = len(history)
            converged = _converged(history, loop)
            bar.update(1)
            bar.set_postfix(obj=f"{row['exact_objective']:.4f}", viol=f"{max_violation(row):+.2e}")
            every = loop.checkpoint_every
            if checkpoint_path is not None and every and i % every == 0:
                save_checkpoint(checkpoint_path, state, history, fingerprint)
            if callback is not None:
                callback(i, row)
    finally:
        bar.close()
    if checkpoint_path is not None:
        save_checkpoint(checkpoint_path, state, history, fingerprint)
    best, feasible = _best(history, loop.constraint_tol)
    row = history[best]
    best_design = problem.space.design(
        {p: jnp.asarray(row[f"u_{split_parameter(p)[0]}"]) for p in problem.space.parameters}
    )
    return Result(best_design, best, feasible, converged, len(history), history, state)
