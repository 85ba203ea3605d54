"""Peaks and crossings of the continuous solution from per-step samples.

The solver saves every accepted step (t_j, value v_j, time derivative v'_j). On each step the
cubic Hermite interpolant of (v, v') has error O(h^4 v'''') -- about 1e-9 relative at the step
sizes tight tolerances give -- so its maximum on the step, found in closed form, is the true
maximum of the continuous solution, not the largest sample (which can be off by ~1e-3).
Everything is NaN-safe and differentiable (envelope theorem: the gradient of a peak is the
gradient of the value at the peak's time).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp


def _hermite(s, h, va, vb, da, db):
    """Cubic Hermite p(s), s in [0, 1], through (va, h da) at 0 and (vb, h db) at 1."""
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * va
        + (s3 - 2 * s2 + s) * h * da
        + (-2 * s3 + 3 * s2) * vb
        + (s3 - s2) * h * db
    )


def _hermite_slope(s, h, va, vb, da, db):
    """dp/ds."""
    s2 = s * s
    return (6 * s2 - 6 * s) * (va - vb) + (3 * s2 - 4 * s + 1) * h * da + (3 * s2 - 2 * s) * h * db


def interval_maxima(t, v, dv, valid):
    """Maximum of the Hermite interpolant on each interval [t_j, t_{j+1}].

    **Arguments:** `t` (n,), `v`, `dv` (n, ...) values and time derivatives, `valid` (n,) rows
    that hold real samples. **Returns:** `(max_value, time_of_max, interval_valid)`, shapes
    (n-1, ...), (n-1, ...), (n-1,).
    """
    t = jnp.where(valid, t, 0.0)
    expand = (slice(None),) + (None,) * (v.ndim - 1)
    v = jnp.where(valid[expand], v, 0.0)
    dv = jnp.where(valid[expand], dv, 0.0)
    h = t[1:] - t[:-1]
    ok = valid[1:] & valid[:-1] & (h > 0)
    h = jnp.where(ok, h, 1.0)[expand]
    va, vb, da, db = v[:-1], v[1:], dv[:-1], dv[1:]
    # dp/ds = A s^2 + B s + C
    a = 6 * (va - vb) + 3 * h * (da + db)
    b = -6 * (va - vb) - 4 * h * da - 2 * h * db
    c = h * da
    disc = b * b - 4 * a * c
    has_roots = disc > 0
    sq = jnp.sqrt(jnp.where(has_roots, disc, 1.0))
    qq = -0.5 * (b + jnp.where(b >= 0, sq, -sq))
    qq_ok = has_roots & (jnp.abs(qq) > 0)
    a_ok = qq_ok & (jnp.abs(a) > 1e-300)
    s1 = jnp.where(a_ok, qq / jnp.where(a_ok, a, 1.0), 0.0)
    s2 = jnp.where(qq_ok, c / jnp.where(qq_ok, qq, 1.0), 0.0)
    linear = (~has_roots | ~a_ok) & (jnp.abs(b) > 0)
    s3 = jnp.where(linear, -c / jnp.where(linear, b, 1.0), 0.0)
    cands = jnp.stack([jnp.zeros_like(va), jnp.ones_like(va), s1, s2, s3], axis=0)
    cands = jnp.clip(cands, 0.0, 1.0)
    vals = _hermite(cands, h, va, vb, da, db)
    best = jnp.argmax(vals, axis=0)
    vmax = jnp.take_along_axis(vals, best[None], axis=0)[0]
    smax = jnp.take_along_axis(cands, best[None], axis=0)[0]
    tmax = t[:-1][expand] + smax * h
    return vmax, tmax, ok


def peak(t, v, dv, valid):
    """(max over time, time of max) of each column of `v`, using the Hermite interpolant."""
    vmax, tmax, ok = interval_maxima(t, v, dv, valid)
    expand = (slice(None),) + (None,) * (v.ndim - 1)
    vmax = jnp.where(ok[expand], vmax, -jnp.inf)
    # rows too (a segment may be a single row)
    rows = jnp.where(valid[expand], v, -jnp.inf)
    all_v = jnp.concatenate([vmax, rows], axis=0)
    all_t = jnp.concatenate([tmax, jnp.broadcast_to(jnp.where(valid, t, 0.0)[expand], v.shape)])
    i = jnp.argmax(all_v, axis=0)
    return jnp.take_along_axis(all_v, i[None], 0)[0], jnp.take_along_axis(all_t, i[None], 0)[0]


_GL_NODES = (
    0.5 - 0.5 * 0.9061798459386640,
    0.5 - 0.5 * 0.5384693101056831,
    0.5,
    0.5 + 0.5 * 0.5384693101056831,
    0.5 + 0.5 * 0.9061798459386640,
)
_GL_WEIGHTS = (
    0.5 * 0.2369268850561891,
    0.5 * 0.4786286704993665,
    0.5 * 0.5688888888888889,
    0.5 * 0.4786286704993665,
    0.5 * 0.2369268850561891,
)


SMOOTH_PEAK_SUBINTERVALS = 3
"""Each step is split in this many pieces, each with 5-point Gauss-Legendre."""
FLOOR = 0.6
"""v / v_ref below this weighs nothing in the smooth peak: (0.6)^p <= 1e-222 for p >= 1000,
and the powers stay clear of subnormal numbers (slow on CPUs)."""


def power_exponent(temperature: float) -> int:
    """p = round(1 / tau) >= 1 (static): the smooth peak's weight (v / v*)^p is an integer
    power, p multiplications by repeated squaring, not a log and an exp per node."""
    return max(1, round(1.0 / temperature))


@functools.partial(jax.custom_jvp, nondiff_argnums=(1,))
def power_weight(ratio, exponent: int):
    """The smooth peak's weight w = ratio^p (p = `exponent`, an integer: repeated squaring)
    where ratio > `FLOOR`, else 0. Its derivative is taken from w itself, dw = p w / ratio
    dratio (ratio > FLOOR > 0), not from a second power p ratio^(p-1): half the
    multiplications in the tangent and its transpose."""
    above = ratio > FLOOR
    return jnp.where(above, jnp.where(above, ratio, 1.0) ** exponent, 0.0)


@power_weight.defjvp
def _power_weight_jvp(exponent, primals, tangents):
    (ratio,), (d_ratio,) = primals, tangents
    w = power_weight(ratio, exponent)
    safe = jnp.where(ratio > FLOOR, ratio, 1.0)
    return w, w * (exponent / safe) * d_ratio


def power_sums(h, va, vb, da, db, use, ref, exponent: int):
    """The smooth peak's integrals over steps, relative to a reference level v_ref = `ref`:

        S0 = sum_steps integral (v / v_ref)^p dt,   S1 = sum_steps integral v (v / v_ref)^p dt

    of each step's Hermite cubic (3 x 5 Gauss-Legendre nodes per step), with p = `exponent`
    and v_ref >= v on the steps (v / v_ref is clipped at 1; values below `FLOOR` v_ref weigh
    nothing). **Arguments:** `h` (step lengths), `va`, `vb`, `da`, `db` (values and time
    derivatives at the steps' ends), `use` (the steps that count), `ref` (> 0): arrays that
    broadcast together, e.g. (steps, C), or (C,) for one step. **Returns:** `(S0, S1)`, each of
    the broadcast shape, per step: the caller sums over steps.
    """
    hk = jnp.where(use, h, 0.0)
    inv = 1.0 / ref
    s0 = jnp.zeros_like(va)
    s1 = jnp.zeros_like(va)
    m = SMOOTH_PEAK_SUBINTERVALS
    for j in range(m):
        for s, wq in zip(_GL_NODES, _GL_WEIGHTS):
            val = _hermite((j + s) / m, hk, va, vb, da, db)
            w = jnp.where(use, power_weight(jnp.minimum(val * inv, 1.0), exponent), 0.0)
            w = w * hk * (wq / m)
            s0 = s0 + w
            s1 = s1 + w * val
    return s0, s1


def reference_level(level):
    """v_ref of `power_sums` from a running or final peak: max(level, tiny), no gradient (the
    ratio S1 / S0 does not depend on it)."""
    return jax.lax.stop_gradient(jnp.maximum(level, 1e-300))


def smooth_from_sums(s0, s1, exact, temperature):
    """P_T = (1 + 1 / (2 p)) S1 / S0 (p = `power_exponent(temperature)`); the exact peak itself
    where nothing carried weight (a gear that never touched). The factor is the T/2 of
    `smooth_peak` taken on the weighted mean instead of the exact peak v*: the same to O(T^2),
    and differentiable as it is (an offset T/2 = v* / (2 p) would need v*'s gradient, which
    jumps where the argmax does, or would be wrong by dv*/(2 p) without it)."""
    safe = (s0 > 0) & (exact > 0)
    out = s1 / jnp.where(safe, s0, 1.0) * (1.0 + 0.5 / power_exponent(temperature))
    return jnp.where(safe, out, exact)


def smooth_peak(t, v, dv, valid, temperature):
    """Differentiable peak: the power-weighted mean of v(t) over the whole solution, x (1 + tau/2),

        P_T = (1 + 1 / (2 p)) integral v w dt / integral w dt,   w = (v / v*)^p

    (p = round(1 / tau), tau = `temperature`, relative: 1000 for the default 1e-3; v* the exact
    peak; v < 0.6 v* weighs nothing, (0.6)^p < 1e-222; T = v* / p). Near the peak
    w = exp(p log(v / v*)) ~ exp((v - v*) / T): a Boltzmann weight of temperature T. Its
    gradient is the weighted mean of dv/dp over the neighbourhood of the peak, so it varies
    smoothly even where the argmax jumps between two local maxima. Gap to the exact peak:
    O(T^2) at an interior (quadratic) peak (mean v* (1 - tau / 2 + 5 tau^2 / 8): +3 T^2 / 8),
    -T/2 at a corner or on an ideal force jump (a damper touching down), and down to -T
    measured where the peak sits on the smooth contact switch's steep rise
    (`test_history_is_consistent`).

    The integrals run over every step (`power_sums`: each step's Hermite cubic, the continuous
    solution, at 3 x 5 Gauss nodes), and the weight is a power of v so that the batch paths can
    sum them step by step against the running peak and rescale exactly when it rises
    (`_smooth_solve`): (v / v*)^p = (v / m)^p (m / v*)^p, an integer power (p's repeated
    squaring, ~14 multiplications; a log and an exp per node made batches 3.7-7.7x slower). A
    flat-topped force -- an efficient oleo strut's, flat to 0.1 % over tens of milliseconds --
    spreads the weight over many steps; summing only the few steps with the highest maxima
    (this function before 2026-12-21: the top 12) made P_T depend on the step sizes (by
    1.3e-4 relative between rtol 1e-6 and 1e-11 on an SS5 oleo landing) and its gradient on
    which steps were kept.
    """
    exact, _ = peak(t, v, dv, valid)
    shape = v.shape[1:]
    n = v.shape[0]
    v2, dv2 = v.reshape(n, -1), dv.reshape(n, -1)
    tt = jnp.where(valid, t, 0.0)
    vv = jnp.where(valid[:, None], v2, 0.0)
    dd = jnp.where(valid[:, None], dv2, 0.0)
    h = (tt[1:] - tt[:-1])[:, None]
    use = (valid[1:] & valid[:-1])[:, None] & (h > 0)
    star = exact.reshape(-1)
    s0, s1 = power_sums(
        h, vv[:-1], vv[1:], dd[:-1], dd[1:], use, reference_level(star), power_exponent(temperature)
    )
    out = smooth_from_sums(jnp.sum(s0, axis=0), jnp.sum(s1, axis=0), star, temperature)
    return out.reshape(shape)


def first_upcrossing(t, v, dv, valid, n_bisect: int = 60):
    """Time of the first crossing of each column of `v` from <= 0 to > 0; +inf if none. A
    column already > 0 at the first valid row crosses at that row's time.

    Bisection on the Hermite interpolant, then one Newton step so the result carries the
    implicit-function gradient dt*/dp = -(dv/dp) / v' (kept within the step).
    """
    first_row = jnp.argmax(valid)
    t = jnp.where(valid, t, 0.0)
    v = jnp.where(valid[:, None], v, 0.0)
    dv = jnp.where(valid[:, None], dv, 0.0)
    h = t[1:] - t[:-1]
    ok = valid[1:] & valid[:-1] & (h >= 0)
    cross = ok[:, None] & (v[:-1] <= 0) & (v[1:] > 0)
    found = jnp.any(cross, axis=0)
    j = jnp.argmax(cross, axis=0)  # first crossing interval, per column
    cols = jnp.arange(v.shape[1])
    ta, hj = t[j], h[j]
    va, vb, da, db = v[j, cols], v[j + 1, cols], dv[j, cols], dv[j + 1, cols]
    hs = jnp.where(hj > 0, hj, 1.0)
    s = crossing_in_step(hs, va, vb, da, db, n_bisect)
    at_start = valid[first_row] & (v[first_row] > 0)
    return jnp.where(at_start, t[first_row], jnp.where(found, ta + s * hj, jnp.inf))


def crossing_in_step(h, va, vb, da, db, n_bisect: int = 60):
    """Where, as a fraction s in [0, 1] of a step of length h, the Hermite cubic through
    (va, h da) and (vb, h db) first crosses zero upwards (va <= 0 < vb): bisection, then one
    Newton step so the result carries the implicit-function gradient ds/dp = -(dv/dp) / v'."""

    def body(_, lohi):
        lo, hi = lohi
        mid = 0.5 * (lo + hi)
        pos = _hermite(mid, h, va, vb, da, db) > 0
        return jnp.where(pos, lo, mid), jnp.where(pos, mid, hi)

    lo, hi = jax.lax.fori_loop(0, n_bisect, body, (jnp.zeros_like(va), jnp.ones_like(va)))
    s = jax.lax.stop_gradient(0.5 * (lo + hi))
    slope = _hermite_slope(s, h, va, vb, da, db)
    slope_ok = jnp.abs(slope) > 0
    s = s - jnp.where(
        slope_ok, _hermite(s, h, va, vb, da, db) / jnp.where(slope_ok, slope, 1.0), 0.0
    )
    return jnp.clip(s, 0.0, 1.0)
