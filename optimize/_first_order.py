"""The first-order step of the loop: optax (`adam`, `adamw`, `sgd`, `rmsprop`, `adabelief`).

One optax update per step at the rate of `schedule`, and every `multiplier_every` steps the same
multiplier and penalty update as L-BFGS's outer iteration (`_state.update_multipliers`).
"""

from __future__ import annotations

import dataclasses
import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import optax

from ._design import Design
from ._problem import Problem, evaluate
from ._spec import FIRST_ORDER, LoopSpec
from ._state import OptState, update_multipliers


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


@eqx.filter_jit
def _optax_update(loop: LoopSpec, grad: Design, opt_state, design: Design):
    # optax mixes Python floats with its int32 step count (b1**count, min(count, steps)): it
    # runs under standard dtype promotion even where the caller's is strict
    with jax.numpy_dtype_promotion("standard"):
        updates, opt_state = make_optimizer(loop).update(grad, opt_state, design)
    return optax.apply_updates(design, updates), opt_state


def first_order_advance(loop, state: OptState, grad, cons, report) -> OptState:
    """One optax update from `state` (whose evaluation gave `grad`, `cons`, `report`) and, every
    `multiplier_every` steps, the multiplier update at its point."""
    lr = learning_rate_at(loop, int(state.step))
    design, opt_state = _optax_update(loop, grad, state.opt_state, state.design)
    new = state
    if (int(state.step) + 1) % loop.multiplier_every == 0:
        new = update_multipliers(loop, state, cons, report["feasibility"])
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
    return first_order_advance(loop, state, grad, cons, report), report
