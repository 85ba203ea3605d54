"""Solver settings: static configuration (changing any field recompiles)."""

from __future__ import annotations

import dataclasses

CONTACT_MODES = ("smooth", "exact")
KINEMATICS = ("linear", "rigid")

DEFAULT_CONTACT_WIDTH_FT = 1e-3
"""Default half-width eps of the smooth contact switch (ft); see README "Accuracy"."""

DEFAULT_RTOL = {"smooth": 1e-7, "exact": 1e-10}
DEFAULT_ATOL = {"smooth": 1e-9, "exact": 1e-12}


@dataclasses.dataclass(frozen=True)
class SolverSettings:
    """How to integrate a landing.

    **Fields:**

    - `duration_s`: simulated time from touchdown (s).
    - `contact`: `"smooth"` (C^2 switch of half-width `contact_width_ft`, one integration,
      differentiable) or `"exact"` (every contact change located as an event; the reference).
    - `rtol`, `atol`: step-size tolerances (default: 1e-7/1e-9 smooth, 1e-10/1e-12 exact).
    - `max_steps`: step cap per integration (per contact phase in exact mode); the rows kept
      for peak finding scale with it.
    - `max_contact_changes`: exact mode's cap on events (touchdowns and separations).
    - `n_output`: points of the regular output grid of `simulate` (>= 2).
    - `smooth_peak_temperature`: relative temperature of the differentiable peak.
    - `kinematics`: `"linear"` (the paper's small-angle kinematics, the default) or `"rigid"`
      (exact rotations, gear heights, strut axes and gyroscopic terms; `_kinematics.py`).
    - `checkpoints`: how many states reverse mode keeps of the step loop (diffrax
      `RecursiveCheckpointAdjoint`): `None`, diffrax's default (~log2 `max_steps`: least memory,
      recomputes); `max_steps`: every step kept, no recomputation (gradients measured 1.3x (linear)
      to 1.5-1.9x (oleo) faster; ~100 floats per step and case more memory). Forward unchanged.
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

    def __post_init__(self):
        def bad(key, value, expected):
            raise ValueError(f"solver.{key} = {value!r}: expected {expected}")

        if self.contact not in CONTACT_MODES:
            bad("contact", self.contact, f"one of {CONTACT_MODES}")
        if self.kinematics not in KINEMATICS:
            bad("kinematics", self.kinematics, f"one of {KINEMATICS}")
        if not self.duration_s > 0:
            bad("duration_s", self.duration_s, "a positive number of seconds")
        if not self.contact_width_ft > 0:
            bad("contact_width_ft", self.contact_width_ft, "a positive width in ft")
        for key in ("rtol", "atol"):
            v = getattr(self, key)
            if v is not None and not (0 < v < 1):
                bad(key, v, "a tolerance in (0, 1)")
        if int(self.max_steps) < 16:
            bad("max_steps", self.max_steps, "an integer >= 16")
        if int(self.max_contact_changes) < 1:
            bad("max_contact_changes", self.max_contact_changes, "an integer >= 1")
        if int(self.n_output) < 2:
            bad("n_output", self.n_output, "an integer >= 2")
        if self.checkpoints is not None and int(self.checkpoints) < 1:
            bad("checkpoints", self.checkpoints, "an integer >= 1, or None")
        if not self.smooth_peak_temperature > 0:
            bad("smooth_peak_temperature", self.smooth_peak_temperature, "a positive number")

    @property
    def tolerances(self) -> tuple[float, float]:
        rtol = DEFAULT_RTOL[self.contact] if self.rtol is None else self.rtol
        atol = DEFAULT_ATOL[self.contact] if self.atol is None else self.atol
        return rtol, atol

    def replace(self, **changes) -> SolverSettings:
        return dataclasses.replace(self, **changes)
