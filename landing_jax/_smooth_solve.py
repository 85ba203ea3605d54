"""The smooth-contact solve: an adaptive Tsit5 loop that carries the loads, not the rows.

One integration over [-tau, T] (tau: the free-flight pre-roll, `_simulate._pre_roll_s`) with
diffrax's own `Tsit5.step` and `PIDController` (the same solver, controller and max-norm a
`diffeqsolve` would use), driven by a loop of our own so that what the loads need is reduced
step by step in the loop's state instead of saved per step and reduced afterwards:

- the pre-roll ends on a step boundary at t = 0 exactly (the step that would cross it is
  shortened), so every reduction is over whole steps of t >= 0;
- at each accepted step end, the per-gear force F, stroke s and the load factor n = sum F / W,
  with their time derivatives (F' by a JVP along the FSAL vector field), give each step's cubic
  Hermite interpolant: its maximum on the step (closed form, `_peaks.interval_maxima`) updates
  the running peak and its time;
- the smooth peak's two integrals (`_peaks.power_sums`: the power-weighted integral of each
  gear's force over the step, and of its force times the weight) are added to sums kept
  relative to the running peak m, and rescaled by (m_old / m_new)^p when it rises: exact, so
  the smooth peak is the integral over the whole solution (`_peaks.smooth_peak`);
- the first step on which a gear's contact deflection crosses zero upwards is kept, and its
  crossing located on the Hermite cubic after the loop (`_peaks.crossing_in_step`).

Each step is reduced one iteration late (`_reduce`, and once more after the loop for the
last): from the two samples the loop's state holds, never from the values the step has just
computed. XLA's CPU backend fuses a value's arithmetic into every kernel that reads it, and
did so for the force, computed again in the peak's, each power sum's and the load factor's
kernels; reading it back from the state made the speed benchmark's sinusoidal batch 2.3x
faster (0.745 to 0.318 ms per case, 1,024 cases; docs/benchmark.md), with the same steps and
loads to 1e-15.

Memory per case is O(G), not O(max_steps G): the batch paths (batch_loads, sweeps,
sensitivities, optimisation) carry no row buffer. Reverse mode goes through
`equinox.internal.while_loop(kind="checkpointed")` (as diffrax's RecursiveCheckpointAdjoint),
keeping every step's state (`settings.checkpoints`: None) or as many as `checkpoints` says.
`simulate` asks for a history: each accepted step's dense output
(Tsit5's 4th-order interpolant) is then kept, and the regular grid evaluated from it. Its rows
are the loop's buffers (`while_loop(buffers=...)`, as diffrax keeps its saved steps), written
in place: as a plain part of the loop state, a vmapped loop would select every case's whole
history between old and new at every iteration (vmapped oleo trajectories were 26x their
loads; now 1.3x).

No host callback is in the program (no `eqx.error_if`, no `SaveAt(ts=...)`), so JAX's
persistent compilation cache can store it.
"""

from __future__ import annotations

from typing import NamedTuple

import diffrax
import equinox as eqx
import equinox.internal as eqxi
import jax
import jax.numpy as jnp
import optimistix as optx

from . import _peaks, _status
from ._status import Status

_SOLVER = diffrax.Tsit5()
_ERROR_ORDER = 5  # Tsit5's (diffrax: solver.error_order)
_TABLEAU = diffrax.Tsit5.tableau
_C = tuple(float(c) for c in _TABLEAU.c)
_A = tuple(tuple(float(a) for a in row) for row in _TABLEAU.a_lower)
_B = tuple(float(b) for b in _TABLEAU.b_sol)
_E = tuple(float(e) for e in _TABLEAU.b_error)


def _vector_field(t, y, landing):
    return landing.vector_field(t, y)


@eqx.filter_jit
def _stage(landing, t, y):
    """The vector field as a nested compiled call: traced once for all six stages of a step
    (and their derivatives), where written out it is traced, differentiated and transposed six
    times over. XLA inlines the calls: the same arithmetic, rounded a little differently (the
    smooth golden values moved by at most 4.8e-9 relative when this came in)."""
    return landing.vector_field(t, y)


def tsit5_step(landing, t0, t1, y0, f0):
    """One Tsit5 step [t0, t1] from y0 with f0 = f(t0, y0), written out stage by stage.

    The same tableau as `diffrax.Tsit5` (Tsitouras 2011, 5th order with an embedded 4th,
    FSAL), but straight-line code: diffrax runs the stages in an inner while loop, which XLA
    cannot fuse across and which costs a loop per step (and a nested checkpointed loop in
    reverse mode). **Returns:** (y1, y_error, k, f1): k (7, n) the stage increments h f_i
    (what `diffrax.Tsit5.interpolation_cls` takes for dense output), f1 = f(t1, y1).
    """
    h = t1 - t0
    fs = [f0]
    y_stage = y0
    for c, row in zip(_C, _A):
        y_stage = y0 + h * sum(a * f for a, f in zip(row, fs))
        fs.append(_stage(landing, t0 + c * h, y_stage))
    y1 = y_stage  # the last row of the tableau is b: the 7th stage is at (t1, y1)
    y_error = h * sum(e * f for e, f in zip(_E, fs))
    return y1, y_error, h * jnp.stack(fs), fs[-1]


TERM = diffrax.ODETerm(_vector_field)


class _Sample(NamedTuple):
    """What the loads read at one step end, per gear (G,): the force `force` (lbf), stroke
    `stroke` (ft) and contact deflection `c` (ft) with their time derivatives; each gear's
    damping rate `rate` (1/s, `AbstractTwoMassGear.damping_rate_per_s`; None for gear with no
    mass of its own, whose damper acts on the airframe, c / m ~ 10 1/s: their programs hold no
    stability cap). Kept as separate arrays, not one concatenated vector: XLA's CPU backend
    computes a concatenation's elements one operand at a time, and fused the whole force
    chain into it once per element kind (the load factor's sum over gears recomputed every
    gear's force)."""

    force: jax.Array
    force_rate: jax.Array
    stroke: jax.Array
    stroke_rate: jax.Array
    c: jax.Array
    dc: jax.Array
    rate: jax.Array | None

    def values(self, weight_lb):
        """v = (F_1..F_G, s_1..s_G, n) and its time derivative (2G + 1,), n = sum F / W."""
        v = jnp.concatenate(
            [self.force, self.stroke, jnp.sum(self.force, keepdims=True) / weight_lb]
        )
        dv = jnp.concatenate(
            [self.force_rate, self.stroke_rate, jnp.sum(self.force_rate, keepdims=True) / weight_lb]
        )
        return v, dv


def _sample(landing, t, y, y_dot) -> _Sample:
    force, force_rate = jax.jvp(landing.gear_forces, (t, y), (jnp.ones_like(t), y_dot))
    st = landing.gear_state(t, y)
    gear = landing.aircraft.gear
    rate = gear.damping_rate_per_s(st) if gear.two_mass else None
    return _Sample(
        force,
        force_rate,
        st.stroke_ft,
        st.stroke_rate_ft_s,
        st.contact_ft,
        st.contact_rate_ft_s,
        rate,
    )


class _Power(NamedTuple):
    """The smooth peak's sums per gear (G,) (`_peaks.power_sums`), relative to the running
    peak m = `ref`: `s0` = integral (F / m)^p dt, `s1` = integral F (F / m)^p dt."""

    ref: jax.Array
    s0: jax.Array
    s1: jax.Array


class _First(NamedTuple):
    """The first step on which each gear's contact deflection crosses zero upwards (G,);
    `at_start`: already > 0 at t = 0."""

    found: jax.Array
    at_start: jax.Array
    ta: jax.Array
    h: jax.Array
    va: jax.Array
    vb: jax.Array
    da: jax.Array
    db: jax.Array


class _Pending(NamedTuple):
    """The last accepted step [t_a, t_b], from `sample` to the state's sample, not yet
    reduced into the loads: `use` (kept, and at t >= 0), `arrived` (the pre-roll's last step,
    ending at t = 0)."""

    use: jax.Array
    arrived: jax.Array
    t_a: jax.Array
    t_b: jax.Array
    sample: _Sample


class _Loads(NamedTuple):
    """The loads reduced so far: `peak` (2G + 1,) the running maximum of v (F, s, n) and
    `peak_t` its time, the smooth peak's sums, the first contacts."""

    peak: jax.Array
    peak_t: jax.Array
    power: _Power
    first: _First


class _State(NamedTuple):
    t: jax.Array
    t_next: jax.Array
    y: jax.Array
    f: jax.Array  # f(t, y), first same as last
    controller_state: object
    n_steps: jax.Array
    sample: _Sample  # at (t, y)
    pending: _Pending
    loads: _Loads
    history: object  # (t0s, t1s, y0s, ks) of accepted steps (loop buffers), or None
    n_accepted: jax.Array  # rows of `history` written


def _reduce(loads: _Loads, step: _Pending, end: _Sample, weight_lb, exponent: int) -> _Loads:
    """`loads` with the step [t_a, t_b] from `step.sample` to `end` added, if `step.use`.

    Called one iteration after the step was taken, on samples read from the loop's state:
    every input is then a buffer the step wrote, so XLA's CPU backend cannot fuse the force's
    arithmetic into each reduction that reads it (it did: the force chain was computed again
    in the peak's, each power sum's and the load factor's kernels).

    - the step's cubic Hermite maximum (closed form, `_peaks.interval_maxima`) updates the
      running peak and its time;
    - the smooth peak's integrals over the step (`_peaks.power_sums`) are added to sums kept
      relative to the running peak m, rescaled by (m_old / m_new)^p when it rises;
    - the first step on which a gear's contact deflection crosses zero upwards is kept.
    """
    a, b = step.sample, end
    g = a.force.shape[0]
    h = step.t_b - step.t_a
    va, dva = a.values(weight_lb)
    vb, dvb = b.values(weight_lb)
    vmax, tmax, ok = _peaks.interval_maxima(
        jnp.stack([step.t_a, step.t_b]),
        jnp.stack([va, vb]),
        jnp.stack([dva, dvb]),
        jnp.ones(2, bool),
    )
    vmax, tmax = vmax[0], tmax[0]
    use = step.use
    higher = use & ok[0] & (vmax > loads.peak)
    peak = jnp.where(higher, vmax, loads.peak)
    peak_t = jnp.where(higher, tmax, loads.peak_t)
    ref = _peaks.reference_level(peak[:g])  # the running peak, this step included
    ratio = jnp.minimum(loads.power.ref / ref, 1.0)
    rescale = _peaks.power_weight(ratio, exponent)
    d0, d1 = _peaks.power_sums(
        h, a.force, b.force, a.force_rate, b.force_rate, use & ok[0], ref, exponent
    )
    power = _Power(ref, loads.power.s0 * rescale + d0, loads.power.s1 * rescale + d1)
    f = loads.first
    crosses = use & ~f.found & ~f.at_start & (a.c <= 0) & (b.c > 0)
    pick = lambda new, old: jnp.where(crosses, new, old)
    first = _First(
        f.found | crosses,
        f.at_start | (step.arrived & (b.c > 0)),
        pick(step.t_a, f.ta),
        pick(h, f.h),
        pick(a.c, f.va),
        pick(b.c, f.vb),
        pick(a.dc, f.da),
        pick(b.dc, f.db),
    )
    return _Loads(peak, peak_t, power, first)


def controller(settings):
    """The PI step-size controller of `settings`' tolerances, in the max norm."""
    rtol, atol = settings.tolerances
    return diffrax.PIDController(rtol=rtol, atol=atol, norm=optx.max_norm)


def _clip(t_prev, t_next, target, keep):
    """diffrax's clip to the end of the integration, with `target` the end of this stretch (0
    while in the pre-roll, then T): a proposal within 100 ulps of it, or past it, ends there
    when the step was kept, else halves the remaining distance."""
    ulp = jnp.finfo(t_next.dtype).eps * jnp.maximum(jnp.abs(target), jnp.abs(t_prev))
    clip = t_next > target - 100 * ulp
    return jnp.where(clip, jnp.where(keep, target, t_prev + 0.5 * (target - t_prev)), t_next)


def _switch_edge_cap(sample: _Sample, width):
    """Longest next step (s) for a closing gear (c' > 0): one that ends at an edge of its
    contact switch [-eps, eps], linearly in c, or eps / 4 past it if the edge is nearer:

    - above the switch (c < -eps): h <= max(-eps - c, eps / 4) / c';
    - inside it (-eps <= c < eps): h <= max(eps - c, eps / 4) / c'.

    The switch is a quintic smoothstep, C2 at its edges: its third derivative jumps there, and
    it gates the damper's c v as well as k delta, a rise of tens of thousands of lbf within
    2 eps / v ~ 0.1 ms. A step that straddles an edge, its force zero for most of the step
    and then rising steeply, is one the error estimate misjudges; between the edges the
    switch is a polynomial, left to the error control. When the cap took steps to the
    switch's centre, the benchmark's case 77 (a nose touchdown 19 ms after the first) came out
    with its nose peak 3.5e-4 off exact at the default tolerances, against the smooth law's
    own 1e-6 there (a later grazing touchdown, with no cap, 7e-4). Steps that meet the edges
    bring it to 4e-8 (`test_smooth_solve.py -k edge`) and, with fewer rejected steps, cut the
    mean steps of the speed benchmark's sinusoidal and spectral batches from 172 and 168 to
    138 and 136 (max 288, 266 to 216, 214). Two variants tried were as accurate against exact
    but less consistent between a batch and a single solve (`test_vmap_and_errors.py`): at
    most eps per step inside the switch (a light late nose's smooth peak 8e-5 apart), and
    that capped at the upper edge too (a slow nose's first contact 1.6e-6 apart; 1.5e-8 now).
    +inf when no gear closes."""
    closing = sample.dc > 0
    rate = jnp.where(closing, sample.dc, 1.0)
    above = closing & (sample.c < -width)
    inside = closing & (sample.c >= -width) & (sample.c < width)
    edge = jnp.where(above, -width, width)  # the next edge of the switch
    cap = jnp.maximum(edge - sample.c, 0.25 * width) / rate
    return jax.lax.stop_gradient(jnp.min(jnp.where(above | inside, cap, jnp.inf)))


STABLE_STEP = 2.5
"""h |lambda| at most this on each gear's damping rate: Tsit5 is stable on the negative real
axis up to h |lambda| = 3.51 (|R| = 1), and at 2.5 its amplification is |R| = 0.18."""


def _stability_cap(sample: _Sample):
    """Longest next step (s) that keeps the fastest damped mode inside Tsit5's stability
    region: STABLE_STEP / max_i rate_i (gear with unsprung masses; the others have none).

    The error control alone does not: on a mode whose amplitude is below the tolerance it
    accepts steps with h |lambda| > 3.5, where the mode grows until a step is rejected. The
    forward solution stays within tolerance that way, but its derivative does not -- the
    tangent of that mode grows by |R| per step with nothing to reject it -- and reverse-mode
    gradients came out 1e2-1e5 too large (an oleo nose orifice of 0.15 in, docs/sizing.md)."""
    rate = jnp.max(sample.rate)
    cap = jnp.where(rate > 0, STABLE_STEP / jnp.where(rate > 0, rate, 1.0), jnp.inf)
    return jax.lax.stop_gradient(cap)


def smooth_solve(landing, t0, y0, settings, grid=None):
    """Integrate `landing` (smooth contact) from (t0 <= 0, y0) to `settings.duration_s`.

    **Returns:** `(reduced, grid_y, n_steps, status)`: `reduced` a dict of the loads over
    t >= 0, each (G,) (`peak_force`, `time_of_peak`, `smooth_peak`, `peak_stroke`,
    `first_contact`; +inf where never crossed) and the scalar `peak_load_factor`; `grid_y` the
    state on `grid` (or None); `n_steps` the solver's steps (accepted and rejected); `status` a
    `Status` code (max_steps when the cap ended the solve).
    """
    duration = settings.duration_s
    n_gears = landing.aircraft.n_gears
    width = landing.contact.width_ft
    step_control = controller(settings)
    t0 = jnp.asarray(t0, y0.dtype)
    end0 = jnp.where(t0 < 0, 0.0, duration)
    t_next, controller_state = step_control.init(
        TERM, t0, end0, y0, None, landing, _SOLVER.func, _ERROR_ORDER
    )
    t_next = jnp.minimum(t_next, end0)
    f0 = landing.vector_field(t0, y0)
    sample0 = _sample(landing, t0, y0, f0)
    zeros = jnp.zeros(n_gears, y0.dtype)
    exponent = _peaks.power_exponent(settings.smooth_peak_temperature)
    weight = landing.aircraft.weight_lb
    history = None
    if grid is not None:
        n = settings.max_steps
        history = (
            jnp.full(n, jnp.inf, y0.dtype),
            jnp.full(n, jnp.inf, y0.dtype),
            jnp.zeros((n,) + y0.shape, y0.dtype),
            jnp.zeros((n, len(_C) + 1) + y0.shape, y0.dtype),
        )
    no = jnp.asarray(False)
    n_values = 2 * n_gears + 1  # v = (F, s, n)
    state = _State(
        t=t0,
        t_next=t_next,
        y=y0,
        f=f0,
        controller_state=controller_state,
        n_steps=jnp.asarray(0),
        sample=sample0,
        pending=_Pending(no, no, t0, t0, sample0),
        loads=_Loads(
            peak=jnp.full(n_values, -jnp.inf, y0.dtype),  # each step's maximum includes its ends
            peak_t=jnp.zeros(n_values, y0.dtype),
            power=_Power(_peaks.reference_level(zeros), zeros, zeros),
            first=_First(jnp.zeros(n_gears, bool), (t0 >= 0) & (sample0.c > 0), *([zeros] * 6)),
        ),
        history=history,
        n_accepted=jnp.asarray(0),
    )

    def body(s: _State) -> _State:
        loads = _reduce(s.loads, s.pending, s.sample, weight, exponent)
        y1, y_error, k, f1 = tsit5_step(landing, s.t, s.t_next, s.y, s.f)
        y_error = jnp.where(jnp.isnan(y_error), jnp.inf, y_error)
        keep, t_prev, t_next, _, controller_state, _ = step_control.adapt_step_size(
            s.t, s.t_next, s.y, y1, landing, y_error, _ERROR_ORDER, s.controller_state
        )
        t_prev = jnp.minimum(t_prev, duration)
        t_next = _clip(t_prev, t_next, jnp.where(t_prev < 0, 0.0, duration), keep)
        sel = lambda a, b: jax.tree.map(lambda x, z: jnp.where(keep, x, z), a, b)
        at = sel(_sample(landing, s.t_next, y1, f1), s.sample)
        cap = _switch_edge_cap(at, width)
        if at.rate is not None:  # static: gear with unsprung masses
            cap = jnp.minimum(cap, _stability_cap(at))
        t_next = jnp.minimum(t_next, t_prev + cap)
        # the step [s.t, s.t_next], reduced at the next iteration (or after the loop)
        pending = _Pending(
            use=keep & (s.t >= 0),
            arrived=keep & (s.t < 0) & (s.t_next >= 0),  # the pre-roll's last step ends at 0
            t_a=s.t,
            t_b=s.t_next,
            sample=s.sample,
        )
        history = s.history
        if history is not None:  # buffers (see the loop): written in place, row i once
            t0s, t1s, y0s, ks = history
            i = jnp.minimum(s.n_accepted, t0s.shape[0] - 1)
            history = (
                t0s.at[i].set(s.t, pred=keep),
                t1s.at[i].set(s.t_next, pred=keep),
                y0s.at[i].set(s.y, pred=keep),
                ks.at[i].set(k, pred=keep),
            )
        return _State(
            t=t_prev,
            t_next=t_next,
            y=sel(y1, s.y),
            f=sel(f1, s.f),
            controller_state=controller_state,
            n_steps=s.n_steps + 1,
            sample=at,
            pending=pending,
            loads=loads,
            history=history,
            n_accepted=jnp.where(keep, s.n_accepted + 1, s.n_accepted),
        )

    # Reverse mode keeps every step's state unless `settings.checkpoints` says fewer: a step
    # recomputed from a checkpoint is compiled apart from the forward pass and rounds
    # differently in the last bit, which the contact's many near-marginal step decisions turn
    # into a slightly different path (gradients then off finite differences by up to ~1e-2).
    # Forward mode (`settings.derivatives`) carries the tangents with the loop, on the forward
    # pass's own path: a plain while loop, nothing stored.
    checkpoints = settings.max_steps if settings.checkpoints is None else settings.checkpoints
    reverse = settings.derivatives == "reverse"
    # The history rows are the loop's buffers: written in place. A plain carry would be
    # selected whole, old against new, at every iteration of a vmapped loop (each case its
    # `max_steps` rows of dense output), which made vmapped trajectories ~26x their loads.
    final = eqxi.while_loop(
        lambda s: s.t < duration,
        body,
        state,
        max_steps=settings.max_steps,
        buffers=None if grid is None else (lambda s: s.history),
        kind="checkpointed" if reverse else "lax",
        checkpoints=checkpoints if reverse else None,
    )
    status = _status.record(_status.code(Status.ok), final.t < duration, Status.max_steps)
    loads = _reduce(final.loads, final.pending, final.sample, weight, exponent)
    g = n_gears
    exact = loads.peak[:g]
    power = loads.power
    smooth = _peaks.smooth_from_sums(power.s0, power.s1, exact, settings.smooth_peak_temperature)
    f = loads.first
    hs = jnp.where(f.h > 0, f.h, 1.0)
    s = _peaks.crossing_in_step(hs, f.va, f.vb, f.da, f.db)
    first_contact = jnp.where(f.at_start, 0.0, jnp.where(f.found, f.ta + s * f.h, jnp.inf))
    reduced = dict(
        peak_force=exact,
        time_of_peak=loads.peak_t[:g],
        smooth_peak=smooth,
        peak_stroke=loads.peak[g : 2 * g],
        first_contact=first_contact,
        peak_load_factor=loads.peak[2 * g],
    )
    grid_y = None if grid is None else _on_grid(final.history, grid)
    return reduced, grid_y, final.n_steps, status


def _on_grid(history, grid):
    """The state at each time of `grid` from the accepted steps' dense outputs."""
    t0s, t1s, y0s, ks = history
    i = jnp.clip(jnp.searchsorted(t1s, grid, side="left"), 0, t1s.shape[0] - 1)

    def at(j, t):
        interp = _SOLVER.interpolation_cls(t0=t0s[j], t1=t1s[j], y0=y0s[j], y1=y0s[j], k=ks[j])
        return interp.evaluate(t)

    return jax.vmap(at)(i, grid)
