"""The loop's history: one row per step (host floats and lists, the report of the accepted
point with its step size, evaluation count and `multiplier_update` flag), and what is read
back from rows (the worst violation, the steps of multiplier updates)."""

from __future__ import annotations

import numpy as np

from ._spec import LoopSpec
from ._state import OptState


def _flatten_report(report: dict) -> dict:
    """Host copy of a step report, flat: name -> float or list of floats."""
    out = {}
    for k, v in report.items():
        if isinstance(v, dict):
            for kk, vv in v.items():
                out[f"{k}_{kk}"] = np.asarray(vv).tolist()
        else:
            out[k] = np.asarray(v).tolist()
    return out


def history_row(report: dict, state: OptState, multiplier_update: bool = False) -> dict:
    """The row of an accepted point: its report (flat, host floats; the per-case status and
    the drop test's left out), the state's step size, evaluation count and unsolved trials
    (cumulative), and whether its multipliers were just updated."""
    rep = dict(report)
    rep.pop("status", None)
    rep.pop("drop_status", None)
    rep.pop("drop_truncated", None)
    row = _flatten_report(rep)
    row["step_size"] = float(state.step_size)
    row["evaluations"] = int(state.evaluations)
    row["unsolved_trials"] = int(state.unsolved_trials)
    row["multiplier_update"] = int(multiplier_update)
    return row


def multiplier_update_steps(history: list[dict], loop: LoopSpec) -> np.ndarray:
    """The steps whose point was evaluated under multipliers (and penalty) just updated: the
    rows with `multiplier_update` = 1, or, for a history written before that column existed,
    the rule that made them (L-BFGS: a step of size 0 after the first; first-order: every
    `multiplier_every`-th step)."""
    steps = np.arange(len(history))
    if history and all("multiplier_update" in r for r in history):
        return steps[np.asarray([r["multiplier_update"] for r in history], bool)]
    if loop.optimizer == "lbfgs":
        size = np.asarray([r["step_size"] for r in history], float)
        return steps[(size == 0) & (steps > 0)]
    return steps[(steps > 0) & (steps % loop.multiplier_every == 0)]


def max_violation(row: dict) -> float:
    """The worst relative constraint violation of a row (negative: every constraint met with
    room)."""
    return max(v for k, v in row.items() if k.startswith("violation_"))
