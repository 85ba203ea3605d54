"""Solver settings: static configuration (changing any field recompiles)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

CONTACT_MODES = ("smooth", "exact")
KINEMATICS = ("linear", "rigid")
DERIVATIVES = ("reverse", "forward")

DEFAULT_CONTACT_WIDTH_FT = 1e-3
"""Default half-width eps of the smooth contact switch (ft); see README "Accuracy"."""

DEFAULT_RTOL = {"smooth": 1e-7, "exact": 1e-10}
DEFAULT_ATOL = {"smooth": 1e-9, "exact": 1e-12}

_words = lambda options: "one of " + ", ".join(map(repr, options))
_tolerance = (lambda v: 0 < v < 1, "a tolerance in (0, 1)")

FIELD_RULES: dict[str, tuple[Callable[[Any], bool], str]] = {
    "duration_s": (lambda v: v > 0, "a positive number of seconds"),
    "contact": (lambda v: v in CONTACT_MODES, _words(CONTACT_MODES)),
    "contact_width_ft": (lambda v: v > 0, "a positive width in ft"),
    "rtol": _tolerance,
    "atol": _tolerance,
    "max_steps": (lambda v: int(v) >= 16, "an integer >= 16"),
    "max_contact_changes": (lambda v: int(v) >= 1, "an integer >= 1"),
    "n_output": (lambda v: int(v) >= 2, "an integer >= 2"),
    "smooth_peak_temperature": (lambda v: 0 < v <= 0.5, "a number in (0, 0.5]"),
    "kinematics": (lambda v: v in KINEMATICS, _words(KINEMATICS)),
    "checkpoints": (lambda v: int(v) >= 1, "an integer >= 1, or None"),
    "derivatives": (lambda v: v in DERIVATIVES, _words(DERIVATIVES)),
}
"""Each field's rule, in field order: (test of a value, words for what it expects). A field
whose default is None (`rtol`, `atol`, `checkpoints`) may also be None. `SolverSettings`
checks these; the config's `[solver]` schema (`landing_jax.io.config.SOLVER_SCHEMA`) checks
the same rules, narrowing the ranges of duration, tolerances and temperature for configs."""


@dataclasses.dataclass(frozen=True)
class SolverSettings:
    """How to integrate a landing.

    **Fields:**

    - `duration_s`: simulated time from touchdown (s).
    - `contact`: `"smooth"` (C^2 switch of half-width `contact_width_ft`, one integration,
      differentiable) or `"exact"` (every contact change located as an event; the reference).
    - `rtol`, `atol`: step-size tolerances (default: 1e-7/1e-9 smooth, 1e-10/1e-12 exact).
    - `max_steps`: step cap per integration (per contact phase in exact mode). Exact mode's
      rows kept for peak finding scale with it, and so does the reverse-mode step store of
      smooth mode; a smooth forward pass carries its loads and does not.
    - `max_contact_changes`: exact mode's cap on events (touchdowns, separations and, for
      oleo struts, break-outs from top-out).
    - `n_output`: points of the regular output grid of `simulate` (>= 2).
    - `smooth_peak_temperature`: relative temperature tau of the differentiable peak, whose
      weight is (F / F*)^p with p = round(1 / tau) (`_peaks.smooth_peak`).
    - `kinematics`: `"linear"` (the paper's small-angle kinematics, the default) or `"rigid"`
      (exact rotations, gear heights, strut axes and gyroscopic terms; `_kinematics.py`).
    - `checkpoints`: how many states reverse mode keeps of the step loop. `None` (default):
      smooth mode keeps every step's (max_steps of them per case: 3.1 GB for a 10,000-case
      gradient of the linear gear at max_steps 512; exact gradients of the discrete solve);
      exact mode's diffrax phases keep ~log2 `max_steps`
      (RecursiveCheckpointAdjoint's default). Fewer checkpoints in smooth mode save memory
      but recompute steps, which round differently from the forward pass: on the contact's
      near-marginal step decisions the recomputed path drifts, and gradients were measured
      up to 9e-3 off central differences (against 5e-5 with every step kept). Forward
      results do not depend on it.
    - `derivatives`: which mode of JAX autodiff the step loops support. `"reverse"`
      (default): `jax.grad`, `jax.vjp`, `jax.jacrev` (the loops are checkpointed, as
      `checkpoints` says). `"forward"`: `jax.jvp`, `jax.jacfwd` (plain `lax.while_loop`s,
      diffrax's `ForwardMode` in exact mode): each tangent is carried with the solve, in
      memory independent of the steps, and its path is the forward pass's own; `jax.grad`
      then raises JAX's "Reverse-mode differentiation does not work for lax.while_loop".
      Forward mode costs about 1 + 0.6-0.85 P forward passes for P parameters, reverse mode
      5-6 for any P (docs/benchmark.md); `batch_sensitivities` always uses forward mode, and
      the optimiser chooses by the gear and the design's size. Values do not depend on it.
    """

    duration_s: float = 1.0
    contact: str = "smooth"
    contact_width_ft: float = DEFAULT_CONTACT_WIDTH_FT
    rtol: float | None = None
    atol: float | None = None
    max_steps: int = 2048
    max_contact_changes: int = 8
    n_output: int = 501
    smooth_peak_temperature: float = 1e-3
    kinematics: str = "linear"
    checkpoints: int | None = None
    derivatives: str = "reverse"

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if value is None and field.default is None:
                continue
            ok, expected = FIELD_RULES[field.name]
            if not ok(value):
                raise ValueError(f"solver.{field.name} = {value!r}: expected {expected}")

    @property
    def tolerances(self) -> tuple[float, float]:
        rtol = DEFAULT_RTOL[self.contact] if self.rtol is None else self.rtol
        atol = DEFAULT_ATOL[self.contact] if self.atol is None else self.atol
        return rtol, atol

    def replace(self, **changes) -> SolverSettings:
        return dataclasses.replace(self, **changes)
