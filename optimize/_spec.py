"""`LoopSpec`: the optimisation loop's settings (optimizer, augmented Lagrangian, stopping,
checkpoints), checked before anything is traced; the names of the optimizers and schedules."""

from __future__ import annotations

import dataclasses

OPTIMIZERS = ("lbfgs", "adam", "adamw", "sgd", "rmsprop", "adabelief")
FIRST_ORDER = OPTIMIZERS[1:]
SCHEDULES = ("constant", "cosine", "exponential", "warmup_cosine")


@dataclasses.dataclass(frozen=True)
class LoopSpec:
    """Optimiser, augmented-Lagrangian and stopping settings (static, hashable).

    **Fields:** `optimizer` (one of `OPTIMIZERS`; "lbfgs" the default), `kkt_tol` (the
    projected-gradient residual accepted as stationary), `constraint_tol` (the relative
    violation, and complementarity, accepted as feasible), `max_iter` (steps), `penalty` mu_0,
    `penalty_growth`, `penalty_max`; L-BFGS: `memory_size`, `max_step` (the largest move of any
    s, a parameter's position in its log range from 0 to 1, in the first trial step),
    `max_linesearch` (halvings), `max_inner` (inner steps between multiplier updates at most);
    first-order: `learning_rate` (in u), `schedule` (one of
    `SCHEDULES`; decays to `final_lr_factor` x the rate over `max_iter`),
    `warmup_steps`, `multiplier_every`, `schedule_steps` (the decay horizon of the schedule;
    default `max_iter`, so that a run stopped early with a smaller `max_iter` keeps the
    schedule of the full run); `patience` (None: off) and `tol` (an opt-in stop when the best
    feasible objective stalls); `checkpoint_every` (steps; 0: never).
    """

    optimizer: str = "lbfgs"
    kkt_tol: float = 1e-4
    constraint_tol: float = 1e-3
    max_iter: int = 200
    penalty: float = 10.0
    penalty_growth: float = 10.0
    penalty_max: float = 1e6
    memory_size: int = 10
    max_step: float = 0.1
    max_linesearch: int = 10
    max_inner: int = 20
    learning_rate: float = 0.05
    schedule: str = "constant"
    final_lr_factor: float = 0.01
    warmup_steps: int = 0
    multiplier_every: int = 5
    patience: int | None = None
    tol: float = 1e-5
    checkpoint_every: int = 10
    schedule_steps: int | None = None

    def __post_init__(self):
        def bad(key, value, expected):
            raise ValueError(f"optimize.{key} = {value!r}: expected {expected}")

        if self.optimizer not in OPTIMIZERS:
            bad("optimizer", self.optimizer, f"one of {OPTIMIZERS}")
        if self.schedule not in SCHEDULES:
            bad("schedule", self.schedule, f"one of {SCHEDULES}")
        if not self.learning_rate > 0:
            bad("learning_rate", self.learning_rate, "> 0")
        if not 0 < self.final_lr_factor <= 1:
            bad("final_lr_factor", self.final_lr_factor, "in (0, 1]")
        if self.max_iter < 1:
            bad("max_iter", self.max_iter, "an integer >= 1")
        if not self.kkt_tol > 0:
            bad("kkt_tol", self.kkt_tol, "> 0")
        if not self.constraint_tol > 0:
            bad("constraint_tol", self.constraint_tol, "> 0")
        if not self.penalty > 0 or not self.penalty_growth >= 1:
            bad("penalty", (self.penalty, self.penalty_growth), "penalty > 0, growth >= 1")
        if self.memory_size < 1:
            bad("memory_size", self.memory_size, "an integer >= 1")
        if not self.max_step > 0:
            bad("max_step", self.max_step, "> 0")
        if self.max_inner < 1:
            bad("max_inner", self.max_inner, "an integer >= 1")
        if self.max_linesearch < 1:
            bad("max_linesearch", self.max_linesearch, "an integer >= 1")
        if self.multiplier_every < 1:
            bad("multiplier_every", self.multiplier_every, "an integer >= 1")
        if self.patience is not None and self.patience < 1:
            bad("patience", self.patience, "an integer >= 1 (or none)")
        if self.checkpoint_every < 0:
            bad("checkpoint_every", self.checkpoint_every, "an integer >= 0")
