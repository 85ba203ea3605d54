"""What the loop carries from step to step: `OptState` (design, optimizer state, multipliers,
penalty, counters) and the L-BFGS `Memory`; the multiplier and penalty update that both kinds
of optimizer make; the design as one flat vector of u (the host's view, for L-BFGS)."""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import optax
from jaxtyping import Array

from . import _constraints
from ._design import Design
from ._spec import LoopSpec


class Memory(eqx.Module):
    """The L-BFGS memory: the last `count` step and gradient-change pairs, of s = sigmoid(u) and
    of dL_A/ds (`_lbfgs.py`), oldest first, in the rows `memory_size - count ..` of `s` and `y`
    (flat, the design's order)."""

    s: Array
    y: Array
    count: Array


class OptState(eqx.Module):
    """Everything the loop carries: the design u, the optimizer's state (optax's, or the L-BFGS
    `Memory`), multipliers (per constraint, shapes of the constraint arrays), the penalty mu,
    the step count, `feasibility` at the last multiplier update (inf before the first), the last
    step size, the count of evaluations and, of those, `unsolved_trials`: L-BFGS line-search
    trials rejected because a training case (or the drop test) failed to solve."""

    design: Design
    opt_state: optax.OptState | Memory
    multipliers: dict
    penalty: Array
    step: Array
    feasibility: Array
    step_size: Array
    evaluations: Array
    unsolved_trials: Array = eqx.field(default_factory=lambda: jnp.asarray(0, jnp.int32))


FEASIBILITY_DECREASE = 0.25
"""mu grows at a multiplier update unless `feasibility` fell below this fraction of its value at
the previous update."""


def update_multipliers(
    loop: LoopSpec, state: OptState, cons: dict, feas, may_grow: bool = True
) -> OptState:
    """lam <- max(0, lam + mu g); mu grows unless `feas` fell below FEASIBILITY_DECREASE x its
    value at the previous update, or `may_grow` is False (host arithmetic: deterministic)."""
    mult = _constraints.update_multipliers(cons, state.multipliers, state.penalty)
    grow = may_grow and not float(feas) <= FEASIBILITY_DECREASE * float(state.feasibility)
    mu = min(float(state.penalty) * loop.penalty_growth, loop.penalty_max) if grow else None
    new = dataclasses.replace(
        state,
        multipliers=mult,
        feasibility=jnp.asarray(float(feas)),
    )
    if mu is not None and mu != float(state.penalty):
        new = dataclasses.replace(new, penalty=jnp.asarray(mu))
        if isinstance(new.opt_state, Memory):  # the Hessian of L_A changed: restart the memory
            new = dataclasses.replace(new, opt_state=empty_memory(new.opt_state))
    return new


def flat(design_like: Design) -> np.ndarray:
    return np.concatenate([np.atleast_1d(np.asarray(u, float)) for u in design_like.u])


def unflat(like: Design, x: np.ndarray) -> Design:
    out, i = {}, 0
    for name, u in zip(like.names, like.u):
        n = int(np.size(u))
        out[name] = jnp.asarray(x[i : i + n].reshape(np.shape(u)))
        i += n
    return Design(out)


def empty_memory(mem: Memory) -> Memory:
    return Memory(jnp.zeros_like(mem.s), jnp.zeros_like(mem.y), jnp.asarray(0, jnp.int32))
