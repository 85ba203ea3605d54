"""The L-BFGS step of the loop, on the host (2-6 variables).

`optimizer = "lbfgs"` (inner/outer augmented Lagrangian, N&W algorithm 17.4): the inner
iterations minimise L_A at fixed (lam, mu) by L-BFGS (N&W algorithm 7.4, `memory_size` pairs)
with the weak Wolfe line search of Lewis & Overton (2013), which copes with the kinks of a worst
case over many cases (first trial step 1, shortened so that no u moves by more than `max_step`;
at most `max_linesearch` evaluations, then once more from steepest descent; a trial where a case
fails to solve is rejected like one that does not decrease L_A). When `kkt_residual` falls below
the inner tolerance max(kkt_tol, min(feasibility, 0.1)) (or no decrease is found) the outer
iteration updates lam <- max(0, lam + mu g), and mu <- min(mu * penalty_growth, penalty_max) if
`feasibility` did not fall below a quarter of its value at the previous update (then the L-BFGS
memory restarts: the Hessian changed); the point is evaluated again under the new multipliers.
One step = one accepted point (a line-search step or a multiplier update). A point where no
decrease is found and the multipliers no longer change ends the run (`no_decrease`).

`ev`, below, is the driver's evaluator: `ev(state, design=None)` evaluates `design` (default the
state's) under the state's multipliers and penalty and returns (L_A, its gradient as a flat
vector, the gradient as a `Design`, the constraint values, the report).
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from ._spec import LoopSpec
from ._state import Memory, OptState, empty_memory, flat, unflat, update_multipliers

ARMIJO = 1e-4
"""Sufficient decrease of the L-BFGS line search: L_A(u + t d) <= L_A(u) + ARMIJO t grad . d."""
WOLFE = 0.9
"""Weak Wolfe curvature condition of the line search: grad(u + t d) . d >= WOLFE grad(u) . d."""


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


def _push(mem: Memory, s_new: np.ndarray, y_new: np.ndarray) -> Memory:
    """Append a pair (dropping the oldest) if its curvature s.y is positive, else keep."""
    if not float(s_new @ y_new) > 1e-12 * float(np.linalg.norm(s_new) * np.linalg.norm(y_new)):
        return mem
    s = np.concatenate([np.asarray(mem.s)[1:], s_new[None]])
    y = np.concatenate([np.asarray(mem.y)[1:], y_new[None]])
    count = min(int(mem.count) + 1, s.shape[0])
    return Memory(jnp.asarray(s), jnp.asarray(y), jnp.asarray(count, jnp.int32))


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
        trial = unflat(state.design, x + t * d)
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


def lbfgs_advance(loop: LoopSpec, ev, state: OptState, cur):
    """One L-BFGS step: an inner line-search step, or (inner converged, or no decrease found)
    the outer multiplier update at the same point. Returns (state, evaluation), or (state, None)
    when no decrease was found and the outer iteration has nothing to change."""
    value, g, grad, cons, report = cur
    n_eval = int(state.evaluations)
    if float(report["kkt_residual"]) > inner_tol(loop, float(report["feasibility"])):
        mem = state.opt_state
        x = flat(state.design)
        for restart in (False, True):  # no decrease along the L-BFGS direction: steepest descent
            if restart and int(mem.count) == 0:
                break
            if restart:
                mem = empty_memory(mem)
            d = lbfgs_direction(g, np.asarray(mem.s), np.asarray(mem.y), int(mem.count))
            slope = float(g @ d)
            if not slope < 0:  # not a descent direction: restart from steepest descent
                mem = empty_memory(mem)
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
    new = update_multipliers(loop, state, cons, report["feasibility"])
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
