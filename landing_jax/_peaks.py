"""Peaks and crossings of the continuous solution from per-step samples.

The solver saves every accepted step (t_j, value v_j, time derivative v'_j). On each step the
cubic Hermite interpolant of (v, v') has error O(h^4 v'''') -- about 1e-9 relative at the step
sizes tight tolerances give -- so its maximum on the step, found in closed form, is the true
maximum of the continuous solution, not the largest sample (which can be off by ~1e-3).
Everything is NaN-safe and differentiable (envelope theorem: the gradient of a peak is the
gradient of the value at the peak's time).
"""

from __future__ import annotations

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


SMOOTH_PEAK_STEPS = 12
"""The Boltzmann integral runs over the steps with the largest interpolant maxima (per column)."""
SMOOTH_PEAK_SUBINTERVALS = 8
"""Each of those steps is split in this many pieces, each with 5-point Gauss-Legendre."""


def smooth_peak(t, v, dv, valid, temperature):
    """Differentiable peak: the Boltzmann-weighted mean of v(t) plus T/2,

        P_T = integral v w dt / integral w dt + T / 2,   w = exp((v - v*) / T),  T = temperature v*

    (v* the exact peak, held constant under differentiation). Its gradient is the weighted mean
    of dv/dp over the neighbourhood of the peak, so it varies smoothly even where the argmax
    jumps between two local maxima. Gap to the exact peak: O(T^2) at an interior (quadratic)
    peak, -T/2 at a peak on an ideal force jump (a damper touching down), and down to -T
    measured where the peak sits on the smooth contact switch's steep rise
    (`test_history_is_consistent`); `temperature` is relative.

    The integrals are of each step's Hermite cubic (the continuous solution, not a sum over
    samples). The weight window is narrow -- its width sqrt(2 T / |v''|) is ~1 ms for a gear
    load peak, shorter than a step at loose tolerances -- so it is resolved by 8 x 5 nodes per
    step, on the `SMOOTH_PEAK_STEPS` steps whose maxima are highest (weights elsewhere are
    below exp(-30) in any landing we have seen). With 5 nodes per step and steps of ~5 ms
    (rtol 1e-6) the gap was measured at -7.5e-4 relative; with this, -4e-7.
    """
    vmax, _, ok_steps = interval_maxima(t, v, dv, valid)
    exact, _ = peak(t, v, dv, valid)
    shape = v.shape[1:]
    n = v.shape[0]
    v2, dv2 = v.reshape(n, -1), dv.reshape(n, -1)
    tt = jnp.where(valid, t, 0.0)
    vv = jnp.where(valid[:, None], v2, 0.0)
    dd = jnp.where(valid[:, None], dv2, 0.0)
    h = (tt[1:] - tt[:-1])[:, None] * jnp.ones_like(vv[:1])
    ranked = jnp.where(ok_steps[:, None], jax.lax.stop_gradient(vmax.reshape(n - 1, -1)), -jnp.inf)
    k = min(SMOOTH_PEAK_STEPS, n - 1)
    _, idx = jax.lax.top_k(ranked.T, k)  # (columns, k)
    idx = idx.T  # (k, columns)
    pick = lambda x: jnp.take_along_axis(x, idx, axis=0)
    use = pick(jnp.broadcast_to(ok_steps[:, None], ranked.shape))
    steps = (pick(h), pick(vv[:-1]), pick(vv[1:]), pick(dd[:-1]), pick(dd[1:]))
    out = boltzmann_peak(steps, use, exact.reshape(-1), temperature)
    return out.reshape(shape)


def boltzmann_peak(steps, use, exact, temperature):
    """The smooth peak P_T of `smooth_peak` from the steps that carry its weight.

    **Arguments:** `steps` = (h, va, vb, da, db), each (K, C): the length of each of K steps
    and the values and time derivatives at its ends, per column; `use` (K, C) bool, the steps
    that are real; `exact` (C,) the exact peak v*; `temperature` relative. **Returns:** (C,).
    """
    h, va, vb, da, db = steps
    scale = jax.lax.stop_gradient(jnp.maximum(jnp.abs(exact), 1e-30)) * temperature
    star = jax.lax.stop_gradient(exact)
    hk = jnp.where(use, h, 0.0)
    num = jnp.zeros_like(star)
    den = jnp.zeros_like(star)
    m = SMOOTH_PEAK_SUBINTERVALS
    for j in range(m):
        for s, wq in zip(_GL_NODES, _GL_WEIGHTS):
            val = _hermite((j + s) / m, hk, va, vb, da, db)
            w = jnp.where(use, jnp.exp(jnp.minimum((val - star) / scale, 0.0)), 0.0) * hk * (wq / m)
            num = num + jnp.sum(w * val, axis=0)
            den = den + jnp.sum(w, axis=0)
    safe = den > 0
    out = jnp.where(safe, num / jnp.where(safe, den, 1.0), star) + 0.5 * scale
    return jnp.where(safe, out, exact)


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
