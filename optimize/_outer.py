"""The outer loop: grow the training batch with the pool cases the design handles worst.

    result, rounds = run_outer(problem, loop, OuterSpec(rounds=3, add_per_round=8), pool, judge)

A design sized on N training cases meets its stroke limit on those, not on unseen ones. The
outer loop draws a candidate pool (`[optimize.outer]`: `pool_count` cases from `[cases]` with
`pool_seed`, another seed than the training and the held-out ones; the held-out cases stay
unseen) and alternates:

1. run the inner loop (`_loop.run`) on the training cases in use;
2. judge its selected design on the whole pool (`judge`: each case's peak stroke per gear, as the
   final evaluation computes it); a pool case is over when its stroke utilisation
   u_n = max_i delta_max,ni / S_i (the unmargined limit) exceeds 1 + `constraint_tol`;
3. stop if no pool case is over, or after `rounds` re-optimisations; else add the
   `add_per_round` pool cases not yet in training with the largest u_n, and go to 1, warm-started
   from the selected design (the multipliers of the last state carried; the optimizer's state,
   the penalty and the step count start afresh).

**Fixed shapes.** The training batch is padded from the start to its final size,
N + rounds x add_per_round, the unused slots holding pool cases with weight 0 (`Problem.
case_weight`: no part in the objective, the constraints or the report). A round writes its
added cases into the next slots and sets their weight to 1: the arrays keep their shapes, so
the compiled evaluation serves every round (the padded slots cost their solves from the
first round on). With `rounds = 0` none of this happens: the problem is the plain one.

**Resume.** Round r checkpoints into `checkpoint.npz` (round 0, as a run without the outer loop)
or `checkpoint_round<r>.npz`, with a fingerprint that names the round and the cases added. A
resumed run repeats the finished rounds from their final checkpoints (each stops at once; the
pool is judged again, deterministically) and continues the interrupted one: bitwise the run that
was not interrupted.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from ._loop import Result, init_state, run
from ._problem import Problem


@dataclasses.dataclass(frozen=True)
class OuterSpec:
    """`rounds` (re-optimisations at most; 0: no outer loop) and `add_per_round` (pool cases
    added to training per round)."""

    rounds: int = 0
    add_per_round: int = 8

    def __post_init__(self):
        if self.rounds < 0:
            raise ValueError(f"optimize.outer.rounds = {self.rounds!r}: expected an integer >= 0")
        if self.add_per_round < 1:
            raise ValueError(
                f"optimize.outer.add_per_round = {self.add_per_round!r}: expected an integer >= 1"
            )

    @property
    def slots(self) -> int:
        return self.rounds * self.add_per_round


def _take(cases, idx):
    idx = np.asarray(idx, int)
    return jax.tree.map(lambda x: x[idx], dataclasses.replace(cases, parameters=None))


def padded(problem: Problem, pool, slots: int) -> Problem:
    """`problem` with `slots` unused training slots (weight 0) after its cases, holding the
    pool's first cases (any solvable cases would do)."""
    if slots > pool.n_cases:
        raise ValueError(f"the pool has {pool.n_cases} cases, fewer than {slots} slots")
    train = dataclasses.replace(problem.cases, parameters=None)
    fill = _take(pool, np.arange(slots))
    cases = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), train, fill)
    n = train.n_cases
    weight = jnp.concatenate([jnp.ones(n), jnp.zeros(slots)])
    return dataclasses.replace(problem, cases=cases, case_weight=weight)


def with_added(base: Problem, pool, n_train: int, added) -> Problem:
    """`base` (a `padded` problem) with the pool cases `added` in the slots after the `n_train`
    training cases, in order, at weight 1 (same shapes)."""
    if not added:
        return base
    slots = np.arange(n_train, n_train + len(added))
    new = _take(pool, added)
    cases = jax.tree.map(lambda a, b: a.at[slots].set(b), base.cases, new)
    weight = base.case_weight.at[slots].set(1.0)
    return dataclasses.replace(base, cases=cases, case_weight=weight)


def active(problem: Problem) -> Problem:
    """The cases in use of a padded problem, without weights (for the final evaluation)."""
    if problem.case_weight is None:
        return problem
    idx = np.flatnonzero(np.asarray(problem.case_weight) > 0)
    return dataclasses.replace(problem, cases=_take(problem.cases, idx), case_weight=None)


def round_checkpoint(path: Path | None, r: int) -> Path | None:
    if path is None or r == 0:
        return path
    path = Path(path)
    return path.with_name(f"{path.stem}_round{r}{path.suffix}")


def _combined(results: list[Result]) -> Result:
    """One Result of the rounds: the last round's design and state, every round's history
    (each row with its `round`; `evaluations` and `unsolved_trials` counted on from the rounds
    before), steps counted over all rounds."""
    history, offset, evals, unsolved = [], 0, 0, 0
    for r, res in enumerate(results):
        history += [
            dict(
                row,
                round=r,
                evaluations=row["evaluations"] + evals,
                unsolved_trials=row.get("unsolved_trials", 0) + unsolved,
            )
            for row in res.history
        ]
        offset += res.n_steps
        evals += res.history[-1]["evaluations"]
        unsolved += res.history[-1].get("unsolved_trials", 0)
    last = results[-1]
    return dataclasses.replace(
        last,
        best_step=offset - last.n_steps + last.best_step,
        n_steps=offset,
        history=history,
    )


def run_outer(
    problem: Problem,
    loop,
    outer: OuterSpec,
    pool,
    judge,
    *,
    checkpoint_path=None,
    resume: bool = False,
    progress: bool = True,
    fingerprint: str = "",
    callback=None,
) -> tuple[Result, list[dict], Problem]:
    """The outer loop (see the module). `judge(design) -> (P, G)` peak strokes (ft) of the pool
    for a `Design`. Returns (the combined `Result`, one record per round, the final training
    problem with its cases in use). With `outer.rounds = 0`: the plain `run`, and no records."""
    if outer.rounds == 0:
        kw = dict(checkpoint_path=checkpoint_path, resume=resume, progress=progress)
        return run(problem, loop, fingerprint=fingerprint, callback=callback, **kw), [], problem
    n_train = problem.cases.n_cases
    base = padded(problem, pool, outer.slots)
    stroke = np.asarray(problem.stroke_ft)
    added: list[int] = []
    results, records, start, offset = [], [], None, 0
    for r in range(outer.rounds + 1):
        prob = with_added(base, pool, n_train, added)

        def cb(i, row, offset=offset):
            if callback is not None:
                callback(offset + i, row)

        res = run(
            prob,
            loop,
            checkpoint_path=round_checkpoint(checkpoint_path, r),
            resume=resume,
            progress=progress,
            fingerprint=f"{fingerprint}|round {r} adds {added}",
            callback=cb,
            start=start,
        )
        results.append(res)
        offset += res.n_steps
        util = np.max(np.asarray(judge(res.design)) / stroke, axis=1)  # (P,)
        over = util - 1.0 > loop.constraint_tol
        rec = {
            "round": r,
            "training_cases": n_train + len(added),
            "steps": res.n_steps,
            "selected_step": res.best_step,
            "stop_reason": res.stop_reason,
            "feasible_on_train": res.feasible,
            "pool_worst_stroke_utilisation": float(util.max()),
            "pool_cases_over_stroke": int(over.sum()),
            "added_pool_cases": [],
        }
        records.append(rec)
        if not over.any() or r == outer.rounds:
            break
        order = [int(i) for i in np.argsort(-util, kind="stable") if int(i) not in added]
        new = order[: outer.add_per_round]
        rec["added_pool_cases"] = new
        added = added + new
        start = dataclasses.replace(
            init_state(prob, loop, res.design), multipliers=res.state.multipliers
        )
    return _combined(results), records, active(with_added(base, pool, n_train, added))
