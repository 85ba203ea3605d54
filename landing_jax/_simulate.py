"""Integrate a touchdown with diffrax; the pure, jit/vmap/grad-able core.

`simulate` returns the full `Trajectory` (regular output grid plus peaks); `landing_loads`
returns only the `Loads` (peaks, first contacts), which is what batches and objectives need.

Smooth contact: one integration over [-tau, T]. The pre-roll tau (free flight, propagated back
in closed form from the touchdown state) lets a gear that touches at t = 0 pass through the
whole width of its contact switch, so the switch stays centred on the contact instant. The
pre-roll is not part of the answer: its rows are dropped, and peaks, their times, strokes and
first contacts are taken over t >= 0 (from the solution at t = 0 on).

Exact contact: a `lax.scan` over contact phases. In each phase the set of pushing gears is fixed
(linear, smooth dynamics), and an event c_i = min(delta_i, f_i / k_i) = 0 ends it; the next set
is read off the state at the event.

Failures (a non-finite parameter, the solver out of steps, ...) are recorded as a `Status` per
case, not raised, inside the solve; `simulate` and `landing_loads` raise on them at the end, the
batch functions return them.
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx

from . import _peaks, _status
from ._aircraft import Aircraft
from ._contact import ExactContact, SmoothContact, contact_indicator
from ._deck import FIT_TOLERANCE, Deck
from ._dynamics import PRE_ROLL_MAX_S, Landing
from ._results import Loads, Trajectory
from ._settings import SolverSettings
from ._smooth_solve import TERM, controller, smooth_solve
from ._solve_inputs import solve_inputs as _inputs
from ._status import Status
from ._touchdown import Touchdown

_LOOKAHEAD_S = 1e-8  # decides the contact state of a gear sitting exactly at c = 0


def _channels(t, y, landing: Landing):
    """SaveAt fn: per-gear stroke, stroke rate, force and force rate at a saved step (a
    two-mass gear adds the tyre deflection and rate, `contact`)."""
    y_dot = landing.vector_field(t, y)
    force, force_rate = jax.jvp(landing.gear_forces, (t, y), (jnp.ones_like(t), y_dot))
    st = landing.gear_state(t, y)
    out = dict(
        stroke=st.stroke_ft, stroke_rate=st.stroke_rate_ft_s, force=force, force_rate=force_rate
    )
    if landing.n_positions > 3:  # unsprung masses: a tyre, not the strut, touches the deck
        out.update(contact=st.contact_ft, contact_rate=st.contact_rate_ft_s)
    return out


_EVENT_HYSTERESIS_FT = 1e-10
"""The signed margin is offset by this (ft), so that every phase starts with a positive margin
even when the event that began it was located a rounding error early (c = +4e-16 on a gear that
just stopped pushing); without it a new touchdown within the phase's first step went unseen.
Each event moves by ~1e-10 ft / |c'|, about 1e-11 s."""
_MISSED_CONTACT_FT = 1e-6


class _EventBisection(optx.Bisection):
    """Bisection that also stops once its bracket is down to the resolution of time.

    optx.Bisection stops when the bracket is narrower than atol + rtol |t| *and* the margin is
    within atol (ft) of zero. The margin is only as smooth as its evaluation: a deck's sines are
    taken at t + time_offset_s, which rounds t to ulp(time_offset_s) (1.1e-13 s at 600 s), so
    the margin is a staircase whose stairs (~2e-13 ft at a few ft/s) can jump over the atol
    band; bisection then shrank its bracket onto the stair's edge and went on to its step cap
    ("maximum number of steps ... in the nonlinear solver"). Here it also stops when the bracket
    is within 4 ulps of t (floor: those of 1 s, 9e-16 s), where no evaluation can narrow it:
    at most ~50 halvings of a 1 s step; the root is then a sign change of the margin as
    evaluated, within one stair (1e-13 s, 1e-12 ft) of the exact event, far inside
    `_EVENT_HYSTERESIS_FT`. A margin that reaches the atol band stops exactly as
    optx.Bisection would (same iterates, same root).
    """

    def terminate(self, fn, y, args, options, state, tags):
        done, result = super().terminate(fn, y, args, options, state, tags)
        width = jnp.abs(state.upper - state.lower)
        floor = jnp.maximum(jnp.maximum(jnp.abs(state.lower), jnp.abs(state.upper)), 1.0)
        return done | (width <= 4 * jnp.finfo(width.dtype).eps * floor), result


def _pushing_set(landing: Landing, t, y):
    """Which gears push just after (t, y): c_i + tau c_i' > 0 (tau = 1e-8 s), `landing`'s
    exact contact having the set before."""
    y_dot = landing.vector_field(t, y)
    c, c_dot = jax.jvp(landing.contact_indicators, (t, y), (jnp.ones_like(t), y_dot))
    return c + _LOOKAHEAD_S * c_dot > 0


def _locked_set(landing: Landing, t, y):
    """Which two-mass struts stay rigid at top-out from (t, y) on: those whose top-out pull is
    still a pull (lambda_i < 0) with `landing`'s locked set; none for a single-mass gear.

    At a break-out event the margin has crossed zero, lambda_i >= k_i 1e-10 ft > 0: that strut
    is free from there; a strut that later comes back to top-out meets the damped stop."""
    if not landing.aircraft.gear.two_mass:
        return jnp.zeros(landing.aircraft.n_gears, bool)
    return landing.top_out_pull_lb(t, y) < 0


def _pre_roll_s(landing, y0, eps):
    """Length tau (s) of the smooth solve's free-flight pre-roll.

    Long enough for the lowest gear, if it closes on the deck, to cross the whole switch
    [-eps, eps] by t = 0 (capped at PRE_ROLL_MAX_S, 10 ms). A gear moving away from the deck
    at t = 0 was deeper before it, so the pre-roll also ends before any such gear would have
    been inside its switch: it would push during the pre-roll (a load before touchdown, and an
    impulse that changes the state at t = 0). 0 for a touchdown with a gap over 2 eps, or with
    a receding gear already inside its switch."""
    stroke0, rate0 = landing.contact_deflections(0.0, y0)
    lowest = jnp.argmax(stroke0)
    closing = jnp.maximum(rate0[lowest], 1e-6)
    near = stroke0[lowest] > -2 * eps
    tau = jnp.where(near, jnp.minimum((2 * eps + stroke0[lowest]) / closing, PRE_ROLL_MAX_S), 0.0)
    receding = rate0 < 0
    clear = jnp.where(receding, (-eps - stroke0) / jnp.where(receding, -rate0, 1.0), jnp.inf)
    return jax.lax.stop_gradient(jnp.clip(jnp.minimum(tau, jnp.min(clear)), 0.0, None))


def _smooth_solve(landing, touchdown, settings, grid):
    """The smooth solve (`_smooth_solve.smooth_solve`) from the pre-roll's start: the
    touchdown state propagated back by tau in free flight (closed form)."""
    eps = landing.contact.width_ft
    y0 = landing.initial_state(touchdown)
    tau = _pre_roll_s(landing, y0, eps)
    acc = landing.free_flight_acceleration(y0)
    pos, vel = landing.positions_and_rates(y0)
    y_start = landing.from_positions_and_rates(
        pos - vel * tau + 0.5 * acc * tau**2, vel - acc * tau
    )
    reduced, grid_y, n_steps, status = smooth_solve(landing, -tau, y_start, settings, grid)
    return reduced, grid_y, None, n_steps, status


def _exact_solve(landing, touchdown, settings, grid):
    """`landing` has exact contact (no gear pushing); each phase solves it with its set."""
    duration = settings.duration_s
    y0 = landing.initial_state(touchdown)
    t0 = jnp.asarray(0.0)
    active0 = _pushing_set(landing, t0, y0)
    locked0 = _locked_set(landing.with_active(active0, jnp.ones_like(active0)), t0, y0)

    def signed_margin(t, y, args, **kwargs):
        """min_i s_i c_i, s_i = +1 for pushing gears, -1 for the others, and -lambda_i / k_i
        of the struts locked at top-out: it falls through zero when any gear starts or stops
        pushing or a strut breaks out (one scalar, so any root finder applies); `args` is the
        phase's landing."""
        st = args.gear_state(t, y)
        c = contact_indicator(st.contact_ft, st.contact_force_lb, st.scale_lb_ft)
        margin = jnp.min(jnp.where(args.contact.active, c, -c))
        if args.aircraft.gear.two_mass:
            pull = args.top_out_pull_lb(t, y, st) / st.scale_lb_ft
            margin = jnp.minimum(margin, jnp.min(jnp.where(args.contact.locked, -pull, jnp.inf)))
        return margin + _EVENT_HYSTERESIS_FT

    event = diffrax.Event(
        signed_margin,
        # bisection, not Newton: the margin is a min over gears, with a kink wherever two gears'
        # margins cross; when two gears separate microseconds apart (benchmark case 833: 4e-6 s)
        # the kink sits at the root and Newton cycled until its step cap. The sign pattern is
        # fixed (flip=True: margin > 0 at the step's start, <= 0 at its end, the only crossing
        # direction=False reports; diffrax hands non-event batch elements t_next - t, which
        # falls to 0 the same way), so no "detect" check runs and vmap is safe.
        root_finder=_EventBisection(rtol=1e-13, atol=1e-13, flip=True),
        direction=False,
    )

    def phase(carry, _):
        t_start, y_start, active, locked = carry
        phase_landing = landing.with_active(active, locked)
        subs = [
            diffrax.SubSaveAt(t0=True, steps=True, fn=_channels),
            diffrax.SubSaveAt(t1=True),
        ]
        sol = diffrax.diffeqsolve(
            TERM,
            diffrax.Tsit5(),
            t_start,
            duration,
            None,
            y_start,
            args=phase_landing,
            # the output grid from the steps' dense output, not `SubSaveAt(ts=...)`: diffrax
            # checks saved times with `eqx.error_if`, a host callback, and JAX's persistent
            # cache does not store a program holding one (the same Tsit5 interpolant either way)
            saveat=diffrax.SaveAt(subs=subs, dense=grid is not None),
            event=event,
            stepsize_controller=controller(settings),
            max_steps=settings.max_steps,
            adjoint=(
                diffrax.RecursiveCheckpointAdjoint(checkpoints=settings.checkpoints)
                if settings.derivatives == "reverse"
                else diffrax.ForwardMode()
            ),
            throw=False,
        )
        t_end, y_end = sol.ts[1][0], sol.ys[1][0]
        # guard: a gear on the wrong side of the deck by more than the tolerance means a
        # contact change went unseen (the solve would otherwise return a tunnelled aircraft)
        c_end = phase_landing.contact_indicators(t_end, y_end)
        missed = jnp.any(jnp.where(active, c_end < -_MISSED_CONTACT_FT, c_end > _MISSED_CONTACT_FT))
        status = _status.record(_status.from_diffrax(sol.result), missed, Status.missed_contact)
        new_active = _pushing_set(phase_landing, t_end, y_end)
        # the next phase's locked set under its own pushing set: a tyre that touches pushes at
        # once (its damping times the closing speed), and a strut whose pull that turns into a
        # push must start the phase free, since the phase's event only sees a pull fall through
        # zero (judged under the old set, such a strut stayed rigid for the whole phase)
        new_locked = locked & _locked_set(landing.with_active(new_active, locked), t_end, y_end)
        out = dict(
            rows_t=sol.ts[0],
            rows=sol.ys[0],
            t_start=t_start,
            active=active,
            locked=locked,
            t_end=t_end,
            y_end=y_end,
            new_active=new_active,
            new_locked=new_locked,
            steps=sol.stats["num_steps"],
            status=status,
        )
        if grid is not None:
            # this phase's part of the grid: [t_start, t_end] of a phase that took a step
            out["grid_ok"] = (grid >= t_start) & (grid <= t_end) & (t_end > t_start)
            out["grid_y"] = jax.vmap(sol.evaluate)(jnp.clip(grid, t_start, t_end))
        return (t_end, y_end, new_active, new_locked), out

    (t_final, _, _, _), ph = jax.lax.scan(
        phase, (t0, y0, active0, locked0), None, length=settings.max_contact_changes + 1
    )
    status = _status.record(
        _status.first_failure(ph["status"]), t_final < duration, Status.too_many_contact_changes
    )
    rows_t = ph["rows_t"].reshape(-1)
    rows = jax.tree.map(lambda a: a.reshape((-1,) + a.shape[2:]), ph["rows"])
    grid_y = grid_active = grid_locked = None
    if grid is not None:
        ok = ph["grid_ok"]
        n_phase = ok.shape[0]
        which = jnp.max(jnp.where(ok, jnp.arange(n_phase)[:, None], -1), axis=0)
        which = jnp.maximum(which, 0)
        grid_y = ph["grid_y"][which, jnp.arange(grid.shape[0])]
        # grid points no phase reached (the solve stopped early): inf, as diffrax saves them
        reached = jnp.any(ok, axis=0)
        grid_y = jnp.where(reached[:, None], grid_y, jnp.inf)
        grid_active = ph["active"][which]
        grid_locked = ph["locked"][which]
    # the first phase's start is t = 0, not an event; events end phases that did not reach T
    happened = ph["t_end"] < duration
    events = dict(
        t=jnp.where(happened, ph["t_end"], jnp.inf),
        y=ph["y_end"],
        active=ph["new_active"],
        locked=ph["new_locked"],
        grid_active=grid_active,
        grid_locked=grid_locked,
    )
    reduced = _reduce_rows(landing, rows_t, rows, settings)
    return reduced, grid_y, events, jnp.sum(ph["steps"]), status


def _reduce_rows(landing, rows_t, rows, settings):
    """Peaks and first contacts of per-step rows (all at t >= 0), as `smooth_solve` carries
    them."""
    valid = jnp.isfinite(rows_t)
    force, force_rate = rows["force"], rows["force_rate"]
    stroke, rate = rows["stroke"], rows["stroke_rate"]
    peak_force, t_peak = _peaks.peak(rows_t, force, force_rate, valid)
    smooth = _peaks.smooth_peak(rows_t, force, force_rate, valid, settings.smooth_peak_temperature)
    peak_stroke, _ = _peaks.peak(rows_t, stroke, rate, valid)
    contact, contact_rate = rows.get("contact", stroke), rows.get("contact_rate", rate)
    first = _peaks.first_upcrossing(rows_t, contact, contact_rate, valid)
    weight = landing.aircraft.weight_lb
    total, _ = _peaks.peak(
        rows_t, jnp.sum(force, -1) / weight, jnp.sum(force_rate, -1) / weight, valid
    )
    return dict(
        peak_force=peak_force,
        time_of_peak=t_peak,
        smooth_peak=smooth,
        peak_stroke=peak_stroke,
        first_contact=first,
        peak_load_factor=total,
    )


def _loads(landing, reduced, n_steps, status) -> Loads:
    """`Loads` from the reduced peaks, with the placeholders of `Loads` for gears that never
    touch and for failed cases."""
    peak_force, t_peak = reduced["peak_force"], reduced["time_of_peak"]
    smooth, peak_stroke = reduced["smooth_peak"], reduced["peak_stroke"]
    first, total = reduced["first_contact"], reduced["peak_load_factor"]
    status = _status.record(status, ~_finite((peak_force, peak_stroke)), Status.non_finite)
    ok = status == Status.ok
    keep = ok & ((peak_force > 0) | jnp.isfinite(first))  # the gear touched
    value = lambda x, keep: jnp.where(keep & (x != 0), x, 0.0)  # (no -0.0)
    return Loads(
        peak_force_lb=value(peak_force, keep),
        time_of_peak_force_s=jnp.where(keep, t_peak, jnp.inf),
        smooth_peak_force_lb=value(smooth, keep),
        peak_stroke_ft=value(peak_stroke, keep),
        first_contact_s=jnp.where(ok, first, jnp.inf),
        peak_load_factor=value(total, ok),
        n_steps=n_steps,
        status=status,
        gear_names=landing.aircraft.gear_names,
    )


def _finite(tree):
    """True if every number of `tree` is finite."""
    leaves = [x for x in jax.tree.leaves(tree) if eqx.is_inexact_array(x)]
    return jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in leaves] or [jnp.asarray(True)]))


def _harmless(touchdown, deck):
    """A touchdown at rest on a still deck, of the same shapes: what a case with a non-finite
    touchdown or deck solves instead (cheaply, and with no NaN in its gradient)."""
    deck = eqx.tree_at(
        lambda d: (d.heave_period_s, d.pitch_period_s, d.roll_period_s),
        jax.tree.map(jnp.zeros_like, deck),
        replace_fn=jnp.ones_like,
    )
    return jax.tree.map(jnp.zeros_like, touchdown), deck


def _solve(aircraft, touchdown, deck, settings, grid):
    if not isinstance(settings, SolverSettings):
        raise TypeError(f"settings must be a SolverSettings, got {type(settings).__name__}")
    if settings.contact == "exact" and not jax.config.jax_enable_x64:  # before any arithmetic
        raise ValueError(
            "contact = 'exact' needs float64: its event root finder works to 1e-13 "
            "(call jax.config.update('jax_enable_x64', True); the CLI does). float32 is "
            "supported in smooth mode only (peak loads ~2e-5 relative off float64; "
            "docs/accuracy.md)."
        )
    deck = Deck.still() if deck is None else deck
    status = _status.code(Status.ok)
    for tree, failure in (
        (aircraft, Status.non_finite_aircraft),
        (touchdown, Status.non_finite_touchdown),
        (deck, Status.non_finite_deck),
    ):
        status = _status.record(status, ~_finite(tree), failure)
    bad = (status == Status.non_finite_touchdown) | (status == Status.non_finite_deck)
    touchdown, deck = jax.tree.map(
        lambda x, safe: jnp.where(bad, safe, x), (touchdown, deck), _harmless(touchdown, deck)
    )
    landing = Landing.build(aircraft, touchdown, deck, settings)
    fit_error = landing.deck.relative_error  # the fit's own check, against its dtype's floor
    unresolved = fit_error > max(FIT_TOLERANCE, 100 * float(jnp.finfo(fit_error.dtype).eps))
    status = _status.record(status, unresolved, Status.deck_unresolved)
    solve = {SmoothContact: _smooth_solve, ExactContact: _exact_solve}[type(landing.contact)]
    reduced, grid_y, events, n_steps, solved = solve(landing, touchdown, settings, grid)
    status = _status.first_failure(jnp.stack([status, solved]))
    return landing, _loads(landing, reduced, n_steps, status), grid_y, events


@eqx.filter_jit
def _landing_loads(aircraft, touchdown, deck, settings) -> Loads:
    """The compiled solve, with no host callback in it (so JAX's persistent compilation cache
    can store it): failures are in `Loads.status`, raised by the caller."""
    return _solve(aircraft, touchdown, deck, settings, None)[1]


def landing_loads(
    aircraft: Aircraft,
    touchdown: Touchdown,
    deck: Deck | None = None,
    settings: SolverSettings = SolverSettings(),
    *,
    throw: bool = True,
) -> Loads:
    """Peak loads and strokes of one touchdown (pure; jit, vmap and grad through it).

    **Arguments:** `aircraft` ([`kolar2003`][] or built from a config), `touchdown`, `deck`
    (default still), `settings` (static), `throw` (static: raise on a failed solve, as diffrax's
    `throw`; False returns the case's [`Status`][] in `Loads.status` with placeholders).

    **Returns:** [`Loads`][]. With `throw`, a failed solve raises an `EquinoxRuntimeError` with
    its [`Status`][]'s message (`batch_loads` uses `throw=False`: a status per case).
    """
    loads = _landing_loads(*_inputs(aircraft, touchdown, deck), settings)
    return _status.raise_if_failed(loads, loads.status) if throw else loads


def simulate(
    aircraft: Aircraft,
    touchdown: Touchdown,
    deck: Deck | None = None,
    settings: SolverSettings = SolverSettings(),
    *,
    throw: bool = True,
) -> Trajectory:
    """Simulate a touchdown; see [`landing_loads`][] for the arguments.

    **Returns:** [`Trajectory`][] on `settings.n_output` points over [0, duration_s]. A failed
    solve raises, as `landing_loads` does; with `throw=False` its `loads.status` says so (its
    histories are whatever the solver reached, not results).
    """
    traj = _trajectory(*_inputs(aircraft, touchdown, deck), settings)
    return _status.raise_if_failed(traj, traj.loads.status) if throw else traj


@eqx.filter_jit
def _trajectory(aircraft, touchdown, deck, settings) -> Trajectory:
    """The compiled `simulate`, with no host callback (as `_landing_loads`)."""
    grid = jnp.linspace(0.0, settings.duration_s, settings.n_output)
    landing, loads, grid_y, events = _solve(aircraft, touchdown, deck, settings, grid)
    if events is None:
        active = None
        n_gears = aircraft.n_gears
        events = dict(
            t=jnp.full((0,), jnp.inf),
            y=jnp.zeros((0, grid_y.shape[-1])),
            active=jnp.zeros((0, n_gears), bool),
            locked=jnp.zeros((0, n_gears), bool),
        )
    else:
        active, locked = events["grid_active"], events["grid_locked"]

    def at(t, y, lnd):
        st = lnd.gear_state(t, y)
        force = lnd.gear_forces(t, y)
        strut = lnd.strut_forces_lb(t, y)
        return st.stroke_ft, st.stroke_rate_ft_s, force, strut, st.contact_ft

    if active is None:
        stroke, rate, force, strut, tyre = jax.vmap(lambda t, y: at(t, y, landing))(grid, grid_y)
    else:
        stroke, rate, force, strut, tyre = jax.vmap(
            lambda t, y, a, lk: at(t, y, landing.with_active(a, lk))
        )(grid, grid_y, active, locked)
    traj = Trajectory(
        time_s=grid,
        q=grid_y[:, :3],
        q_dot=grid_y[:, 3:6],
        stroke_ft=stroke,
        stroke_rate_ft_s=rate,
        force_lb=force,
        in_contact=force > 0,
        strut_force_lb=strut,
        tyre_deflection_ft=tyre,
        load_factor=jnp.sum(force, -1) / aircraft.weight_lb,
        contact_change_s=events["t"],
        contact_change_state=events["y"],
        contact_change_active=events["active"],
        contact_change_locked=events["locked"],
        loads=loads,
        gear_names=aircraft.gear_names,
    )
    return traj
