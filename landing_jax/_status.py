"""Per-case outcome of a solve, like diffrax's `RESULTS`: an integer `Status` per case.

Single-case calls (`simulate`, `landing_loads`) raise an `EquinoxRuntimeError` with the
status's message; batches (`batch_loads`, sweeps, sensitivities) return the status of each
case in `Loads.status` instead, so one failed case does not discard the others. A failed
case's numbers are placeholders, never results: see `Loads`.

The first failure along the pipeline is the one recorded (parameters, then each solve in time
order, then the checks on its result), so a case has exactly one status.
"""

from __future__ import annotations

import enum
import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np


class Status(enum.IntEnum):
    """What became of one case: `ok`, or the first failure.

    - `ok`: solved; its numbers are results.
    - `non_finite_aircraft`, `non_finite_touchdown`, `non_finite_deck`: a NaN or infinite
      parameter (checked before the solve; a bad touchdown or deck is replaced by a harmless
      one, so its solve is cheap and its gradient zero).
    - `max_steps`: the solver ran out of `solver.max_steps` (per contact phase in exact mode).
    - `event_max_steps`: exact mode's event root finder ran out of steps.
    - `solver_error`: any other failure diffrax reports.
    - `missed_contact`: exact mode found a gear through the deck at the end of a phase.
    - `too_many_contact_changes`: exact mode used all `solver.max_contact_changes` events
      before `solver.duration_s`.
    - `non_finite`: the solution went non-finite (a gear force or stroke is NaN or inf).
    - `deck_unresolved`: the deck moves faster than the solve's fit of it resolves
      (`_deck.DeckFit`: a component with a period far below a second); checked before the
      solve, whose numbers would belong to a smoothed deck.
    """

    ok = 0
    non_finite_aircraft = 1
    non_finite_touchdown = 2
    non_finite_deck = 3
    max_steps = 4
    event_max_steps = 5
    solver_error = 6
    missed_contact = 7
    too_many_contact_changes = 8
    non_finite = 9
    deck_unresolved = 10

    @property
    def message(self) -> str:
        """The error a single-case call raises for this status ("" for `ok`)."""
        return _messages()[self]


def _diffrax_results():
    """diffrax's `RESULTS`, imported when first needed: reading a result back
    (`io/saved_programs.py`) needs no solver."""
    import diffrax

    return diffrax.RESULTS


@functools.cache
def _messages() -> dict:
    results = _diffrax_results()
    return {
        Status.ok: "",
        **{
            s: f"landing_jax.simulate: a non-finite (NaN or inf) {what} parameter"
            for s, what in (
                (Status.non_finite_aircraft, "aircraft"),
                (Status.non_finite_touchdown, "touchdown"),
                (Status.non_finite_deck, "deck"),
            )
        },
        Status.max_steps: results[results.max_steps_reached],
        Status.event_max_steps: results[results.nonlinear_max_steps_reached],
        Status.solver_error: "landing_jax.simulate: the ODE solver failed (diffrax reported a "
        "failure other than max_steps)",
        Status.missed_contact: "exact contact: a contact change was missed within one step "
        "(gear through the deck); please report the case, and use contact = 'smooth'",
        Status.too_many_contact_changes: "exact contact: more contact changes than "
        "solver.max_contact_changes before solver.duration_s; raise max_contact_changes",
        Status.non_finite: "landing_jax.simulate: non-finite gear force or stroke "
        "(bad parameters?)",
        Status.deck_unresolved: "landing_jax.simulate: the deck moves faster than its fit over the "
        "simulated window resolves (a deck component with a period far below 1 s; ship motion has "
        "periods of 3-30 s); its loads would belong to a smoothed deck",
    }


def code(status: Status):
    """`status` as a traced int32 scalar."""
    return jnp.asarray(int(status), jnp.int32)


def record(status, bad, failure: Status):
    """`status`, or `failure` where `bad` and nothing failed earlier."""
    return jnp.where((status == Status.ok) & bad, code(failure), status)


def from_diffrax(result):
    """Our status of a diffrax `Solution.result` (an event ending the solve is `ok`)."""
    results = _diffrax_results()
    ok = (result == results.successful) | (result == results.event_occurred)
    root = jnp.where(
        result == results.nonlinear_max_steps_reached,
        code(Status.event_max_steps),
        code(Status.solver_error),
    )
    failed = jnp.where(result == results.max_steps_reached, code(Status.max_steps), root)
    return jnp.where(ok, code(Status.ok), failed)


def first_failure(statuses):
    """The first non-`ok` entry of a sequence of statuses (axis 0), else `ok`."""
    failed = statuses != Status.ok
    return jnp.where(jnp.any(failed), statuses[jnp.argmax(failed)], code(Status.ok))


def raise_if_failed(x, status):
    """`x`, with an `EquinoxRuntimeError` carrying the status's message unless it is `ok`.

    A concrete `status` (a call outside any trace) is checked here, on the host; a traced one
    (inside the caller's jit, vmap or grad) through `eqx.error_if`, which raises when the
    compiled program runs.
    """
    if not isinstance(status, jax.core.Tracer):
        failed = Status(int(status))
        if failed != Status.ok:
            raise eqx.EquinoxRuntimeError(failed.message)
        return x
    for s in Status:
        if s != Status.ok:
            x = eqx.error_if(x, status == s, s.message)
    return x


class FailedCasesError(RuntimeError):
    """Cases of a batch failed where every case is needed (an optimisation's objective)."""


def counts(status) -> dict[str, int]:
    """{status name: number of cases} for every status (host)."""
    s = np.asarray(status).reshape(-1)
    return {st.name: int(np.sum(s == st)) for st in Status}


def names(status) -> np.ndarray:
    """The status name of each case (host, object array)."""
    return np.asarray([Status(int(v)).name for v in np.asarray(status).reshape(-1)], dtype=object)


def summary(status, n_first: int = 5) -> str:
    """'2 of 64 cases failed (max_steps: 1, non_finite_deck: 1; cases 3, 17)'; '' if none."""
    s = np.asarray(status).reshape(-1)
    bad = np.flatnonzero(s != Status.ok)
    if bad.size == 0:
        return ""
    by = ", ".join(f"{k}: {v}" for k, v in counts(s).items() if v and k != Status.ok.name)
    first = ", ".join(map(str, bad[:n_first])) + (", ..." if bad.size > n_first else "")
    return f"{bad.size} of {s.size} cases failed ({by}; cases {first})"


def require_ok(status, what: str) -> None:
    """Raise `FailedCasesError` naming how many of `what` failed, and with which status."""
    text = summary(status)
    if text:
        raise FailedCasesError(
            f"{what}: {text}; every case must solve (Loads.status names each failure; "
            "raise solver.max_steps or fix the cases)"
        )
