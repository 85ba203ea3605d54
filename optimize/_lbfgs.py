"""The L-BFGS step of the loop, on the host (a few to a few tens of variables).

`optimizer = "lbfgs"` (inner/outer augmented Lagrangian, N&W algorithm 17.4): the inner
iterations minimise L_A at fixed (lam, mu) by a projected L-BFGS on the box of the design's
bounds. It works in s = sigmoid(u), each parameter's position in its log range, kept in
[S_MIN, 1 - S_MIN], with the gradient dL_A/ds = dL_A/du / (s (1 - s)). Working in u itself
would let a step carry a parameter to u = -17, where ds/du = 4e-8: its gradient vanishes and it
cannot come back (measured on the pinned oleo sizing: the nose orifice stuck at its lower bound
with a projected gradient of 1). In s a parameter at a bound is *active* when its gradient
pushes it outward; the active components are held (gradient and direction set to 0), the
direction is L-BFGS's two-loop recursion (N&W algorithm 7.4, `memory_size` pairs of s and
gradient changes, from the diagonal H0 of `initial_scaling`) on the others, and the trial
points are projected onto the box (Bertsekas 1982's projected Newton; Kim, Sra & Dhillon
2010's reduced quasi-Newton direction). The line
search is the weak Wolfe search of Lewis & Overton (2013), which copes with the kinks of a worst
case over many cases, along the projected path x(t) = clip(x + t d): sufficient decrease
L_A(x(t)) <= L_A(x) + ARMIJO g . (x(t) - x) + 2 eps_f, curvature g(x(t)) . (x(t) - x) >= WOLFE
g . (x(t) - x), with eps_f the noise of an evaluated L_A (`function_noise`: the adaptive
solve's rtol x max(1, |L_A|); Berahas, Byrd & Nocedal 2019). Without eps_f the search stalls
where the decrease a step can give is below the noise: measured on the pinned oleo sizing with
its drop test, the residual stayed at 1e-3 to 1e-2 for 100 steps; with it, the run stops on
`kkt` (`docs/sizing.md`, "Why the KKT residual stayed up"). (First trial step 1, shortened so
that no s moves by more than `max_step`; backtracking by `_shrink`; at most
`max_linesearch` evaluations, then once more from steepest descent; a trial where a case fails
to solve is rejected like one that does not decrease L_A, and counted in the state's
`unsolved_trials`, of which the driver warns: a cap such as `max_steps` met on the way stalls
the search without being the design's doing). When `kkt_residual` falls below the
inner tolerance max(kkt_tol, min(feasibility, 0.1)) (or no decrease is found) the outer iteration
updates lam <- max(0, lam + mu g), and mu <- min(mu * penalty_growth, penalty_max) if
`feasibility` did not fall below a quarter of its value at the previous update and the inner
iterations converged (then the L-BFGS memory restarts: the Hessian changed); the point is
evaluated again under the new multipliers.
At most `max_inner` inner steps run between outer updates: then the multipliers are updated
anyway (μ unchanged), since on a worst case over many cases the residual need not reach the
inner tolerance. One step = one accepted point (a line-search step or a multiplier update). A
point where no decrease is found and the multipliers no longer change ends the run
(`no_decrease`).

`ev`, below, is the driver's evaluator: `ev(state, design=None)` evaluates `design` (default the
state's) under the state's multipliers and penalty and returns (L_A, its gradient in u as a flat
vector, the gradient as a `Design`, the constraint values, the report). `lbfgs_advance`'s
`rtol`, the training solver's, sets the line search's noise allowance (`function_noise`; 0:
none).
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from ._design import S_MIN, logit
from ._problem import solved
from ._spec import LoopSpec
from ._state import Memory, OptState, empty_memory, flat, unflat, update_multipliers

ARMIJO = 1e-4
"""Sufficient decrease of the L-BFGS line search (see the module)."""
WOLFE = 0.9
"""Weak Wolfe curvature condition of the line search (see the module)."""


def to_s(u: np.ndarray) -> np.ndarray:
    """s = sigmoid(u), elementwise (numpy, both signs without overflow)."""
    e = np.exp(-np.abs(u))
    return np.where(u >= 0, 1.0 / (1.0 + e), e / (1.0 + e))


def grad_s(grad_u: np.ndarray, s: np.ndarray) -> np.ndarray:
    """dL/ds = dL/du / (s (1 - s)) (a fixed parameter's dL/du is 0: so is its dL/ds)."""
    return grad_u / (s * (1.0 - s))


def held(s: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The active components: at a bound of the box with the gradient pushing outward."""
    return ((s <= S_MIN * (1 + 1e-6)) & (g > 0)) | ((s >= 1 - S_MIN * (1 + 1e-6)) & (g < 0))


DIAGONAL_RANGE = 1e4
"""How far the diagonal H0 of `initial_scaling` may stray from gamma, either way."""


def initial_scaling(s: np.ndarray, y: np.ndarray, count: int) -> np.ndarray:
    """The diagonal H0 of the two-loop recursion: per variable i, the secant estimate of its
    inverse curvature over the pairs in memory, D_i = sum_k s_ki^2 / sum_k s_ki y_ki (where
    that sum is positive, else gamma = s.y / y.y of the newest pair), kept within
    [gamma / DIAGONAL_RANGE, gamma DIAGONAL_RANGE]; 1 without pairs. A scalar H0 = gamma I
    (Nocedal & Wright 2006, eq. 7.20) takes the curvature of the stiffest direction seen for
    every variable; on the pinned oleo sizing with its drop test (curvature ~3e3 along the
    main strut's variables, ~1 along the nose's) that held the nose's steps to ~1e-4 and the
    augmented Lagrangian fell by ~1e-6 a step (`docs/sizing.md`, "Why the KKT residual stayed
    up"). A diagonal H0 is Gilbert & Lemarechal's (1989) remedy for badly scaled variables."""
    n = s.shape[1]
    if not count:
        return np.ones(n)
    gamma = float(s[-1] @ y[-1]) / float(y[-1] @ y[-1])
    pairs_s, pairs_y = s[s.shape[0] - count :], y[y.shape[0] - count :]
    num, den = (pairs_s * pairs_s).sum(0), (pairs_s * pairs_y).sum(0)
    d = np.where(den > 0, num / np.where(den > 0, den, 1.0), gamma)
    return np.clip(d, gamma / DIAGONAL_RANGE, gamma * DIAGONAL_RANGE)


def lbfgs_direction(grad: np.ndarray, s: np.ndarray, y: np.ndarray, count: int) -> np.ndarray:
    """-H grad by the two-loop recursion (Nocedal & Wright 2006, algorithm 7.4) from the
    diagonal H0 of `initial_scaling`."""
    m = s.shape[0]
    rows = range(m - count, m)
    q = grad.copy()
    alpha = {}
    for i in reversed(rows):
        rho = 1.0 / float(y[i] @ s[i])
        alpha[i] = rho * float(s[i] @ q)
        q = q - alpha[i] * y[i]
    r = initial_scaling(s, y, count) * q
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


def function_noise(rtol: float, value: float) -> float:
    """epsilon_f, the noise of an evaluated L_A: rtol x max(1, |L_A|), rtol the training solver's
    relative tolerance. An adaptive solve's result jumps by about its tolerance as the design
    moves its step sequence; measured on the pinned oleo sizing with its drop test at rtol 1e-7
    (|L_A| = 0.70): a standard deviation of 1.2e-8, at most 2.8e-8, about a straight line over
    steps of 1e-5 in s, against rtol |L_A| = 7e-8."""
    return float(rtol) * max(1.0, abs(float(value)))


SHRINK = (0.1, 0.5)
"""The backtracking's bounds on a failed trial's next step, as fractions of it (`_shrink`)."""


def _shrink(t: float, value: float, slope: float, trial_value: float) -> float:
    """The next trial after t failed the sufficient decrease, with nothing accepted yet: the
    minimiser of the quadratic through L_A(0), the slope along the path and L_A(t) (Nocedal &
    Wright 2006, eq. 3.58), kept within SHRINK x t. Bisection alone (1/2 a trial) runs out of
    trials where L_A is stiff along d: on the pinned oleo sizing with its drop test the best
    steepest-descent step was ~3e-4 of the first trial (1 / C, C ~ 3e3), further than the
    1e-3 that `max_linesearch` = 10 halvings reach (`docs/sizing.md`, "Why the KKT residual
    stayed up")."""
    lo_f, hi_f = SHRINK
    curvature = trial_value - value - slope  # c t^2 of the model value + slope tau/t + c tau^2
    if not (np.isfinite(trial_value) and curvature > 0):
        return 0.5 * t
    return float(np.clip(-slope * t / (2.0 * curvature), lo_f * t, hi_f * t))


def _weak_wolfe(ev, state, x, value, g, d, t, max_evals, noise=0.0):
    """The weak Wolfe line search of Lewis & Overton (2013, "Nonsmooth optimization via
    quasi-Newton methods", sec. 4.2) along the projected path x(t) = clip(x + t d) in s, made
    for kinks like the worst case's: shorten while the sufficient decrease fails (or a case
    fails to solve; by `_shrink` before any trial is accepted, by bisection of the bracket
    after), double while the slope along the path is still below WOLFE x the initial one.
    The sufficient decrease is relaxed by 2 `noise` (Berahas, Byrd & Nocedal 2019's line
    search for noisy functions): where the decrease a step can give is below the noise of L_A
    itself, the accepted step is the one whose gradients meet the curvature condition.
    Returns (evaluations, (t, x(t), design, evaluation, its gradient in s) or None, unsolved
    trials); out of evaluations it takes the last point with sufficient decrease, if any."""
    lo, hi, best, unsolved = 0.0, np.inf, None, 0
    for j in range(max_evals):
        xt = np.clip(x + t * d, S_MIN, 1.0 - S_MIN)
        step = xt - x
        slope = float(g @ step)
        trial = unflat(state.design, logit(xt))
        out = ev(state, trial)
        ok = solved(out[4]) and np.isfinite(out[0])
        unsolved += not solved(out[4])
        gt = grad_s(out[1], xt)
        if not (ok and slope < 0 and out[0] <= value + ARMIJO * slope + 2.0 * noise):
            hi = t
            if lo == 0.0:  # backtracking: nothing accepted yet
                t = _shrink(t, value, slope, out[0] if ok else np.nan)
                continue
        elif float(gt @ step) < WOLFE * slope:
            lo, best = t, (t, xt, trial, out, gt)
        else:
            return j + 1, (t, xt, trial, out, gt), unsolved
        t = 0.5 * (lo + hi) if np.isfinite(hi) else 2.0 * lo
    return max_evals, best, unsolved


def _same(new: OptState, state: OptState) -> bool:
    return float(new.penalty) == float(state.penalty) and all(
        np.array_equal(np.asarray(new.multipliers[k]), np.asarray(state.multipliers[k]))
        for k in state.multipliers
    )


def _outer_step(new: OptState, ev, n_eval: int):
    new = dataclasses.replace(
        new,
        step=new.step + 1,
        step_size=jnp.asarray(0.0),
        evaluations=jnp.asarray(n_eval + 1, jnp.int32),
    )
    return new, ev(new)


def lbfgs_advance(
    loop: LoopSpec, ev, state: OptState, cur, inner_steps: int = 0, rtol: float = 0.0
):
    """One L-BFGS step: an inner line-search step, or (inner converged, no decrease found, or
    `inner_steps` -- the steps since the last outer update -- reached `loop.max_inner`) the
    outer multiplier update at the same point. Returns (state, evaluation), or (state, None)
    when no decrease was found and the outer iteration has nothing to change. `rtol`: the
    training solver's relative tolerance, for the line search's noise allowance."""
    value, g_u, grad, cons, report = cur
    n_eval = int(state.evaluations)
    n_unsolved = int(state.unsolved_trials)
    inner_done = float(report["kkt_residual"]) <= inner_tol(loop, float(report["feasibility"]))
    if not inner_done and inner_steps >= loop.max_inner:
        # the inner iterations' cap: on a worst case over many cases the residual need not
        # fall below the inner tolerance (kinks), and without an update the multipliers stay
        # where they are, and the violation with them; mu is left as it is (the inner
        # problem was not solved). With nothing to update, the inner iterations go on.
        new = update_multipliers(loop, state, cons, report["feasibility"], may_grow=False)
        if not _same(new, state):
            return _outer_step(new, ev, n_eval)
    if not inner_done:
        mem = state.opt_state
        x = to_s(flat(state.design))
        g = grad_s(g_u, x)
        hold = held(x, g)
        free = np.where(hold, 0.0, g)
        for restart in (False, True):  # no decrease along the L-BFGS direction: steepest descent
            if restart and int(mem.count) == 0:
                break
            if restart:
                mem = empty_memory(mem)
            d = lbfgs_direction(free, np.asarray(mem.s), np.asarray(mem.y), int(mem.count))
            d = np.where(hold, 0.0, d)
            if not float(free @ d) < 0:  # not a descent direction: restart from steepest descent
                mem = empty_memory(mem)
                d = -free
            t = min(1.0, loop.max_step / max(float(np.max(np.abs(d))), 1e-300))
            noise = function_noise(rtol, value)
            found = _weak_wolfe(ev, state, x, value, g, d, t, loop.max_linesearch, noise)
            n_eval += found[0]
            n_unsolved += found[2]
            if found[1] is not None:
                t, xt, trial, out, gt = found[1]
                new = dataclasses.replace(
                    state,
                    design=trial,
                    opt_state=_push(mem, xt - x, gt - g),
                    step=state.step + 1,
                    step_size=jnp.asarray(t),
                    evaluations=jnp.asarray(n_eval, jnp.int32),
                    unsolved_trials=jnp.asarray(n_unsolved, jnp.int32),
                )
                return new, out
    # the outer iteration: new multipliers (and maybe penalty) at the same point
    # mu grows only after inner iterations that converged: an update forced by a line search
    # that found no decrease (a kink, or the solver's noise) says nothing of whether mu is
    # large enough, and growing it there makes L_A ill-conditioned (measured on the SS5
    # sizing: mu 10 -> 1e6 in 22 steps, each search shorter than the last)
    new = update_multipliers(loop, state, cons, report["feasibility"], may_grow=inner_done)
    new = dataclasses.replace(new, unsolved_trials=jnp.asarray(n_unsolved, jnp.int32))
    if _same(new, state) and float(report["kkt_residual"]) > loop.kkt_tol:
        # no decrease found and nothing for the outer iteration to change: the run is stuck
        # (a kink or the solver's noise at this point); the driver stops ("no_decrease")
        return dataclasses.replace(
            state,
            evaluations=jnp.asarray(n_eval, jnp.int32),
            unsolved_trials=jnp.asarray(n_unsolved, jnp.int32),
        ), None
    return _outer_step(new, ev, n_eval)
