"""`[optimize]` and `[design]` config sections: schemas (registered in `landing_jax._config.
SECTIONS`) and their translation into the static specs and the design space.

    [optimize]                       # objective, constraints, loop, evaluation
    objective = "max"                # "max" | "mean" | "cvar"
    temperature = 0.02               # of the smooth worst case, in units of load / reference
    heldout_seed = 1001              # the held-out batch: [cases] drawn with this seed
    [optimize.allowable_lb]          # with reference = "allowable": gear name = lbf

    [design]                         # bounds for every group, overridden per group
    stiffness_min_lb_ft = 2.0e4
    [design.groups]                  # default: main = [left_main, right_main], nose = [nose]
    main = ["left_main", "right_main"]
    [design.group.nose]
    damping = "fixed"                # "free" (default) | "fixed"
"""

from __future__ import annotations

from landing_jax._config import SECTIONS
from landing_jax._schema import ConfigError, Key, choice, number, positive, validate, where

from ._constraints import ConstraintSpec
from ._design import default_groups, design_space
from ._loop import OPTIMIZERS, SCHEDULES, LoopSpec
from ._objective import OBJECTIVES, PEAKS, ObjectiveSpec

_pos_int = lambda d, what="a positive integer": Key(int, d, lambda v: v >= 1, what)  # noqa: E731

OPTIMIZE_SCHEMA: dict[str, Key] = {
    # objective
    "objective": choice("max", OBJECTIVES),
    "temperature": positive(0.02, " (units of peak load / reference load)"),
    "cvar_alpha": number(0.9, lambda v: 0 <= v < 1, "a level in [0, 1)"),
    "peak": choice("smooth", PEAKS),
    "reference": choice("static", ("static", "allowable")),
    "allowable_lb": Key(dict, {}, None, "a table of gear name = allowable load (lbf)"),
    # constraints
    "max_load_factor": positive(None),
    "max_rebound_ft_s": number(None, lambda v: v >= 0, "a number >= 0 (ft/s, upward)"),
    "rebound_samples": Key(int, 64, lambda v: v >= 2, "an integer >= 2"),
    "constraint_tol": positive(1e-3, " (relative violation accepted as feasible)"),
    # loop
    "optimizer": choice("adam", OPTIMIZERS),
    "learning_rate": positive(0.05),
    "schedule": choice("constant", SCHEDULES),
    "final_lr_factor": number(0.01, lambda v: 0 < v <= 1, "a factor in (0, 1]"),
    "warmup_steps": Key(int, 0, lambda v: v >= 0, "an integer >= 0"),
    "max_iter": _pos_int(200),
    "tol": number(1e-5, lambda v: v >= 0, "a relative tolerance >= 0"),
    "patience": _pos_int(20),
    "penalty": positive(10.0),
    "penalty_growth": number(1.0, lambda v: v >= 1, "a factor >= 1"),
    "penalty_max": positive(1e4),
    "multiplier_every": _pos_int(5),
    "checkpoint_every": Key(int, 10, lambda v: v >= 0, "an integer >= 0 (0: never)"),
    # evaluation
    "heldout_seed": Key(int, None, lambda v: v >= 0, "an integer >= 0", required=True),
    "heldout_count": _pos_int(None),
    "eval_contact": choice("smooth", ("smooth", "exact")),
    "eval_samples": Key(int, 2001, lambda v: v >= 11, "an integer >= 11 (output points)"),
}
"""`[optimize]`: objective, constraints, loop and held-out evaluation."""

_PARAM = choice("free", ("free", "fixed"))
DESIGN_SCHEMA: dict[str, Key] = {
    "groups": Key(dict, None, None, "a table of group name = [gear names]"),
    "group": Key(dict, {}, None, "a table of [design.group.NAME] tables"),
    "stiffness_min_lb_ft": positive(1e4, " (lbf/ft)"),
    "stiffness_max_lb_ft": positive(1e7, " (lbf/ft)"),
    "damping_min_lb_s_ft": positive(10.0, " (lbf s/ft)"),
    "damping_max_lb_s_ft": positive(1e6, " (lbf s/ft)"),
}
"""`[design]`: groups (tying) and default bounds; `[design.group.NAME]` per group."""

GROUP_SCHEMA: dict[str, Key] = {
    "stiffness": _PARAM,
    "damping": _PARAM,
    "stiffness_min_lb_ft": positive(None, " (lbf/ft)"),
    "stiffness_max_lb_ft": positive(None, " (lbf/ft)"),
    "damping_min_lb_s_ft": positive(None, " (lbf s/ft)"),
    "damping_max_lb_s_ft": positive(None, " (lbf s/ft)"),
    "stiffness_lb_ft": positive(None, " (lbf/ft, start; default the gear's)"),
    "damping_lb_s_ft": number(None, lambda v: v >= 0, "a number >= 0 (lbf s/ft, start)"),
}

SECTIONS.setdefault("optimize", OPTIMIZE_SCHEMA)
SECTIONS.setdefault("design", DESIGN_SCHEMA)


def optimize_options(raw: dict, source: str) -> dict:
    return validate(raw.get("optimize", {}), OPTIMIZE_SCHEMA, source, "optimize")


def specs_from_options(o: dict, source: str):
    """(ObjectiveSpec, ConstraintSpec, LoopSpec) of a validated [optimize] table."""
    try:
        obj = ObjectiveSpec(o["objective"], o["temperature"], o["cvar_alpha"], o["peak"])
        cons = ConstraintSpec(o["max_load_factor"], o["max_rebound_ft_s"], o["rebound_samples"])
        loop = LoopSpec(
            optimizer=o["optimizer"], learning_rate=o["learning_rate"], schedule=o["schedule"],
            final_lr_factor=o["final_lr_factor"], warmup_steps=o["warmup_steps"],
            max_iter=o["max_iter"], tol=o["tol"], patience=o["patience"], penalty=o["penalty"],
            penalty_growth=o["penalty_growth"], penalty_max=o["penalty_max"],
            multiplier_every=o["multiplier_every"], constraint_tol=o["constraint_tol"],
            checkpoint_every=o["checkpoint_every"],
        )  # fmt: skip
    except ValueError as e:
        raise ConfigError(f"{source}: {e}") from None
    return obj, cons, loop


def design_from_config(raw: dict, source: str, aircraft):
    """The `DesignSpace` of `[design]` for `aircraft`, and the resolved table."""
    d = validate(raw.get("design", {}), DESIGN_SCHEMA, source, "design")
    names = aircraft.gear_names
    groups = d["groups"]
    if groups is None:
        groups = default_groups(names)
    seen = {}
    for g, members in groups.items():
        key = f"groups.{g}"
        if not (isinstance(members, list) and members and all(isinstance(m, str) for m in members)):
            raise ConfigError(f"{where(source, 'design', key)} = {members!r}: expected a list of "
                              "gear names")  # fmt: skip
        for m in members:
            if m not in names:
                raise ConfigError(f"{where(source, 'design', key)}: no gear named {m!r}; gears "
                                  f"are {', '.join(names)}")  # fmt: skip
            if m in seen:
                raise ConfigError(f"{where(source, 'design', key)}: gear {m!r} is already in "
                                  f"group {seen[m]!r}")  # fmt: skip
            seen[m] = g
    missing = [n for n in names if n not in seen]
    if missing:
        raise ConfigError(f"{where(source, 'design', 'groups')}: gears {missing} are in no group")
    tables = {}
    for g, t in d["group"].items():
        if g not in groups:
            from landing_jax._schema import unknown_key_error

            raise unknown_key_error(source, "design.group", g, groups)
        tables[g] = validate(t, GROUP_SCHEMA, source, f"design.group.{g}")
    kb, cb, free, start = {}, {}, {}, {}
    resolved_groups = {}
    for g in groups:
        t = tables.get(g) or validate({}, GROUP_SCHEMA, source, f"design.group.{g}")
        pick = lambda k: t[k] if t[k] is not None else d[k]  # noqa: E731
        kb[g] = (pick("stiffness_min_lb_ft"), pick("stiffness_max_lb_ft"))
        cb[g] = (pick("damping_min_lb_s_ft"), pick("damping_max_lb_s_ft"))
        for what, (lo, hi) in (("stiffness", kb[g]), ("damping", cb[g])):
            if not lo < hi:
                unit = "lb_ft" if what == "stiffness" else "lb_s_ft"
                raise ConfigError(f"{where(source, f'design.group.{g}', f'{what}_min_{unit}')}: "
                                  f"min {lo} must be below max {hi}")  # fmt: skip
        free[g] = {"stiffness": t["stiffness"] == "free", "damping": t["damping"] == "free"}
        start[g] = {"stiffness_lb_ft": t["stiffness_lb_ft"], "damping_lb_s_ft": t["damping_lb_s_ft"]}
        resolved_groups[g] = dict(t, members=list(groups[g]), stiffness_bounds_lb_ft=list(kb[g]),
                                  damping_bounds_lb_s_ft=list(cb[g]))  # fmt: skip
    space = design_space(aircraft, dict(groups), kb, cb, free, start)
    return space, {"groups": {g: list(m) for g, m in groups.items()}, "group": resolved_groups}
