"""The optimisation loop's driver: an augmented Lagrangian minimised by L-BFGS (default) or an
optax first-order method, stopped on first-order optimality, resumable bitwise.

    problem = Problem(aircraft, space, cases, reference_lb, stroke_ft, ...)
    result = run(problem, LoopSpec(), checkpoint_path="ckpt.npz")

The parts: `_spec.py` (`LoopSpec`, the settings), `_problem.py` (`Problem` and `evaluate`, the
one compiled function: L_A, its gradient and the report with the optimality measures),
`_state.py` (`OptState`, the L-BFGS `Memory`, the multiplier update), `_lbfgs.py` (the L-BFGS
step and its line search), `_first_order.py` (the optax step), `_history.py` (the rows of the
history), `_checkpoint.py` (checkpoints). This module starts the state, takes the steps, keeps
the rows, applies the stopping rule and selects the iterate.

**Stopping rule.** The run stops (`converged`) at the first evaluation with `kkt_residual <=
kkt_tol` and `feasibility <= constraint_tol` (the measures of `_problem.py`), or at `max_iter`
evaluations of accepted points (steps); with `patience` set, also when the best feasible
objective has improved by less than a relative `tol` over `patience` steps (opt-in, off by
default); L-BFGS also stops where it finds no decrease and its multipliers no longer change
(`no_decrease`). One step = one accepted point (an L-BFGS line-search step or multiplier update,
or one first-order update); `evaluations` counts every solve of the batch, line-search trials
included.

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
import warnings
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import NamedSharding, PartitionSpec

from landing_jax import FailedCasesError, require_ok

from ._checkpoint import load_checkpoint, save_checkpoint
from ._design import Design, split_parameter
from ._first_order import first_order_advance, make_optimizer
from ._history import history_row, max_violation
from ._lbfgs import lbfgs_advance
from ._problem import Problem, evaluate, evaluate_terms, require_solved, solved
from ._spec import LoopSpec
from ._state import Memory, OptState, flat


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


# ---------------------------------------------------------------------------------------------
# the stopping rule and the selected iterate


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


# ---------------------------------------------------------------------------------------------
# the driver


def _n_u(design: Design) -> int:
    return sum(int(np.size(u)) for u in design.u)


def init_state(problem: Problem, loop: LoopSpec, design: Design | None = None) -> OptState:
    """The state at `design` (default the space's start): multipliers 0, penalty mu_0, an empty
    L-BFGS memory or the optax state, no step taken."""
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


class _Evaluator:
    """`evaluate` at a state's multipliers and penalty, with host copies: (L_A, the flat
    gradient, the gradient, the constraint values, the report). The caller counts the
    evaluation in the state's `evaluations`. `failure` says how the last evaluation that did
    not solve failed ('' before any)."""

    def __init__(self, problem: Problem):
        self.problem = problem
        self.failure = ""
        # with cases split over a mesh, every call's design, multipliers and penalty are put
        # replicated on it: the state the last call's outputs made is, and a first call with
        # arrays on one device would be another input sharding, another compilation
        mesh = problem.mesh
        self.placement = None if mesh is None else NamedSharding(mesh, PartitionSpec())

    def __call__(self, state: OptState, design: Design | None = None):
        d = state.design if design is None else design
        args = (d, state.multipliers, state.penalty)
        if self.placement is not None:
            args = jax.device_put(args, self.placement)
        value, grad, cons, report = evaluate(self.problem, *args)
        if not solved(report):
            self.failure = "the drop test failed to solve"
            try:
                require_ok(report["status"], "the training cases")
            except FailedCasesError as e:
                self.failure = str(e)
        return float(value), flat(grad), grad, cons, report


UNSOLVED = (
    "optimize: {n} line-search trial(s) up to step {step} rejected because they did not solve "
    "(the last: {failure}); they count as no decrease, so a cap met on the way (max_steps: "
    "raise [solver] max_steps and checkpoints) stalls the search. history.csv's "
    "unsolved_trials counts them."
)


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
        require_solved(cur[4], f"at step {len(history)}", problem)
        row = history_row(cur[4], state, multiplier_update)
        if row["unsolved_trials"] > (history[-1].get("unsolved_trials", 0) if history else 0):
            n = row["unsolved_trials"]
            warnings.warn(UNSOLVED.format(n=n, step=len(history), failure=ev.failure), stacklevel=2)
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
                    since = next(
                        (j for j, r in enumerate(reversed(history)) if r["multiplier_update"]),
                        len(history) - 1,
                    )  # inner steps since the last multiplier update (or the start)
                    rtol = problem.settings.tolerances[0]  # the noise of L_A
                    state, cur = lbfgs_advance(loop, ev, state, cur, since, rtol)
                    if cur is None:
                        reason = "no_decrease"
                        break
                    updated = float(state.step_size) == 0.0  # the outer iteration's step
                else:
                    updated = (int(state.step) + 1) % loop.multiplier_every == 0
                    state = first_order_advance(loop, state, cur[2], cur[3], cur[4])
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
