"""`[optimize]` and `[design]` config sections: schemas (`optimize.cli` names them, with
`[compare]`, in `OPTIMIZE_SECTIONS`) and their translation into the static specs and the design
space.

    [optimize]                       # objective, constraints, loop, evaluation
    objective = "max"                # "max" | "mean" | "cvar"
    temperature = 0.02               # of the smooth worst case, in units of load / reference
    heldout_seed = 1001              # the held-out batch: [cases] drawn with this seed
    stroke_margin = 0.0              # the constraint: stroke <= (1 - stroke_margin) limit
    [optimize.allowable_lb]          # with reference = "allowable": gear name = lbf
    [optimize.outer]                 # the outer loop (_outer.py); rounds = 0: off
    rounds = 3
    pool_seed = 2001

    [design]                         # bounds for every group, overridden per group
    stiffness_min_lb_ft = 2.0e4
    [design.groups]                  # default: main = [left_main, right_main], nose = [nose]
    main = ["left_main", "right_main"]
    [design.group.nose]
    damping = "fixed"                # "free" (default) | "fixed"

The parameters are the gear's `DESIGN_PARAMETERS`; a parameter field `<base>_<unit>` has the
keys `<base>_min_<unit>`, `<base>_max_<unit>` (bounds; in [design] for every group, in
[design.group.NAME] for one), `<base> = "free" | "fixed"` and the start `<base>_<unit>` (per
group). Linear gear: `stiffness_*_lb_ft`, `damping_*_lb_s_ft`; oleo gear: `air_precharge_*_psi`
(absolute, above 14.696), `air_volume_*_in3`, `orifice_diameter_*_in`. A key of the other gear
model is an error.

The metering pin (oleo gear): `[design] pin_stations = K` (an integer >= 2) adds its diameter
at K stations, equally spaced from s = 0 to the full stroke, as a fraction of the orifice's
(`pin_diameter_ratio`, `optimize._design`): bounds `pin_diameter_min_ratio`,
`pin_diameter_max_ratio` (a number in (0, 1) for every station, or a list of K), `pin_diameter =
"free" | "fixed"` and the start `pin_diameter_ratio` (a number or K numbers) per group. Pin keys
without `pin_stations` are an error naming the key.
"""

from __future__ import annotations

import numpy as np

from landing_jax.io.schema import (
    ConfigError,
    Key,
    choice,
    is_finite_number,
    number,
    positive,
    seed,
    validate,
    where,
)

from ._compare import COMPARE_SCHEMA
from ._constraints import ConstraintSpec
from ._design import (
    DEFAULT_BOUNDS,
    FLOORS,
    GEAR_MODELS,
    OPTIONAL_PARAMETERS,
    PIN,
    UNIT_LABELS,
    default_groups,
    design_space,
    gear_model,
    split_parameter,
)
from ._objective import OBJECTIVES, PEAKS, ObjectiveSpec
from ._spec import FIRST_ORDER, OPTIMIZERS, SCHEDULES, LoopSpec

_pos_int = lambda d, what="a positive integer": Key(int, d, lambda v: v >= 1, what)

OPTIMIZE_SCHEMA: dict[str, Key] = {
    # objective
    "objective": choice("max", OBJECTIVES),
    "temperature": positive(0.02, " (units of peak load / reference load)"),
    "cvar_alpha": number(0.9, lambda v: 0 <= v < 1, "a level in [0, 1)"),
    "peak": choice("smooth", PEAKS),
    "reference": choice("static", ("static", "allowable")),
    "allowable_lb": Key(dict, {}, None, "a table of gear name = allowable load (lbf)"),
    # constraints
    "stroke_margin": number(
        0.0,
        lambda v: 0 <= v < 1,
        "a fraction in [0, 1) (the training constraint: stroke <= (1 - stroke_margin) x stroke_ft)",
    ),
    "max_load_factor": positive(None),
    "max_rebound_ft_s": number(None, lambda v: v >= 0, "a number >= 0 (ft/s, upward)"),
    "rebound_samples": Key(int, 64, lambda v: v >= 2, "an integer >= 2"),
    "constraint_tol": positive(
        1e-3, " (relative violation, and complementarity, accepted as feasible)"
    ),
    # loop
    "optimizer": choice("lbfgs", OPTIMIZERS),
    "kkt_tol": positive(1e-4, " (projected gradient of the augmented Lagrangian: the stop)"),
    "max_iter": _pos_int(200),
    "penalty": positive(10.0),
    "penalty_growth": number(10.0, lambda v: v >= 1, "a factor >= 1"),
    "penalty_max": positive(1e6),
    "checkpoint_every": Key(int, 10, lambda v: v >= 0, "an integer >= 0 (0: never)"),
    # L-BFGS only
    "memory_size": _pos_int(10, "a positive integer (L-BFGS: (s, y) pairs kept)"),
    "max_step": positive(
        0.1,
        " (L-BFGS: the largest move of any s, a position in its log range, in the first trial)",
    ),
    "max_linesearch": _pos_int(10, "a positive integer (L-BFGS: evaluations per line search)"),
    "max_inner": _pos_int(
        20, "a positive integer (L-BFGS: inner steps between multiplier updates)"
    ),
    # first-order only
    "learning_rate": positive(0.05, " (first-order optimizers; a step in u)"),
    "schedule": choice("constant", SCHEDULES),
    "final_lr_factor": number(0.01, lambda v: 0 < v <= 1, "a factor in (0, 1]"),
    "warmup_steps": Key(int, 0, lambda v: v >= 0, "an integer >= 0"),
    "multiplier_every": _pos_int(5, "a positive integer (first-order: steps between updates)"),
    # opt-in stop on a stalled objective
    "patience": _pos_int(None, "a positive integer (steps; default: off)"),
    "tol": number(1e-5, lambda v: v >= 0, "a relative tolerance >= 0 (with patience)"),
    # evaluation
    "heldout_seed": seed(None, required=True),
    "heldout_count": _pos_int(None),
    "eval_contact": choice("smooth", ("smooth", "exact")),
    "eval_samples": Key(int, 2001, lambda v: v >= 11, "an integer >= 11 (output points)"),
    "outer": Key(dict, {}, None, "a table [optimize.outer] (the outer loop)"),
    "drop_test": Key(dict, {}, None, "a table [optimize.drop_test] (the drop-test constraint)"),
}
"""`[optimize]`: objective, constraints, loop and held-out evaluation."""

OUTER_SCHEMA: dict[str, Key] = {
    "rounds": Key(int, 0, lambda v: v >= 0, "an integer >= 0 (re-optimisations; 0: off)"),
    "pool_seed": seed(None, " (the candidate pool: [cases] drawn with this seed)"),
    "pool_count": _pos_int(None, "a positive integer (candidate pool cases)"),
    "add_per_round": _pos_int(8, "a positive integer (pool cases added to training per round)"),
}
"""`[optimize.outer]`: the outer loop that adds the pool cases the design handles worst
(`_outer.py`)."""

DROP_TEST_SCHEMA: dict[str, Key] = {
    "gear": Key(str, None, None, "the name of the aircraft's (oleo) gear dropped on the rig"),
    "min_strut_efficiency": number(
        None, lambda v: 0 < v < 1, "a number in (0, 1) (the rig's strut efficiency, at least)"
    ),
    "sink_rate_ft_s": positive(None, " (ft/s; default the training cases' largest)"),
    "weight_lb": positive(None, " (lbf, sprung + unsprung; default the gear's static share)"),
    "lift_ratio": number(1.0, lambda v: 0 <= v <= 1, "a number in [0, 1] (lift / weight)"),
    "stroke_margin": number(
        None, lambda v: 0 <= v < 1, "a fraction in [0, 1) (default [optimize] stroke_margin)"
    ),
    "duration_s": positive(0.2, " (s; the compression must end before it)"),
    "n_output": Key(int, 1601, lambda v: v >= 11, "an integer >= 11 (output points)"),
    "rtol": positive(1e-7),
    "atol": positive(1e-9),
    "max_steps": _pos_int(4096),
}
"""`[optimize.drop_test]`: the drop test of one gear's strut as a constraint (`_drop.py`). The
defaults are drop_test_oleo.toml's solver (rtol 1e-7, atol 1e-9) and grid (1.25e-4 s), over
the compression only, so that the constraint is the efficiency its drop test reports."""

LBFGS_KEYS = ("memory_size", "max_step", "max_linesearch", "max_inner")
FIRST_ORDER_KEYS = (
    "learning_rate",
    "schedule",
    "final_lr_factor",
    "warmup_steps",
    "multiplier_every",
)
"""Keys that only one kind of optimizer reads: given with the other, an error naming the key."""

_PARAM = choice("free", ("free", "fixed"))

_START_MAY_BE_ZERO = ("damping_lb_s_ft",)  # a fixed undamped gear


def bound_keys(field: str) -> tuple[str, str]:
    """The `[design]` keys of a parameter's bounds: `stiffness_lb_ft` -> (`stiffness_min_lb_ft`,
    `stiffness_max_lb_ft`)."""
    base, unit = split_parameter(field)
    return f"{base}_min_{unit}", f"{base}_max_{unit}"


def _label(field):
    return f" ({UNIT_LABELS.get(split_parameter(field)[1], split_parameter(field)[1])})"


def _is_ratio(v) -> bool:
    return is_finite_number(v) and 0 < v < 1


def _ratio_or_list(what: str) -> Key:
    """A pin key: one ratio in (0, 1) for every station, or a list of them, one per station."""
    return Key(
        object,
        None,
        lambda v: _is_ratio(v) or (isinstance(v, list) and len(v) >= 2 and all(map(_is_ratio, v))),
        f"a number in (0, 1) or a list of them, one per pin station ({what})",
    )


def _top_schema(fields) -> dict[str, Key]:
    out = {}
    for f in fields:
        lo, hi = bound_keys(f)
        if f == PIN:
            out[lo] = out[hi] = _ratio_or_list("d_pin/d_o")
            continue
        out[lo] = positive(None, _label(f))
        out[hi] = positive(None, _label(f))
    return out


def _group_schema(fields) -> dict[str, Key]:
    out = {split_parameter(f)[0]: _PARAM for f in fields}
    out.update(_top_schema(fields))
    for f in fields:
        unit = _label(f)[2:-1]
        if f == PIN:
            out[f] = _ratio_or_list("d_pin/d_o, start; default the gear's pin, else u = 0")
            continue
        out[f] = (
            number(None, lambda v: v >= 0, f"a number >= 0 ({unit}, start)")
            if f in _START_MAY_BE_ZERO
            else positive(None, f" ({unit}, start; default the gear's)")
        )
    return out


def _model_fields() -> dict[str, tuple[str, ...]]:
    return {
        m: (*cls.DESIGN_PARAMETERS, *OPTIONAL_PARAMETERS.get(m, ()))
        for m, cls in GEAR_MODELS.items()
    }


_ALL_FIELDS = tuple(dict.fromkeys(f for fs in _model_fields().values() for f in fs))

DESIGN_SCHEMA: dict[str, Key] = {
    "groups": Key(dict, None, None, "a table of group name = [gear names]"),
    "group": Key(dict, {}, None, "a table of [design.group.NAME] tables"),
    "pin_stations": Key(
        int,
        0,
        lambda v: v == 0 or v >= 2,
        "0 or an integer >= 2 (oleo gear: metering-pin stations, equally spaced from s = 0 to "
        "the full stroke, whose d_pin/d_o are design variables; 0: no pin design)",
    ),
    **_top_schema(_ALL_FIELDS),
}
"""`[design]`: groups (tying) and default bounds of every gear model's parameters (a model's
keys only for an aircraft on that gear); `[design.group.NAME]` per group."""

GROUP_SCHEMA: dict[str, Key] = _group_schema(_ALL_FIELDS)
"""`[design.group.NAME]`: per parameter `<base> = "free" | "fixed"`, bounds and start value."""

OPTIMIZE_SECTIONS: dict[str, dict[str, Key]] = {
    "optimize": OPTIMIZE_SCHEMA,
    "design": DESIGN_SCHEMA,
    "compare": COMPARE_SCHEMA,  # _compare.py
}
"""The sections an optimize config has besides the model's and `[cases]`."""


def optimize_options(raw: dict, source: str, sim=None) -> dict:
    """The validated `[optimize]` table; with `sim` (the config's `Simulation`) the held-out
    batch's size is checked against the memory limit too. Keys of the other kind of optimizer
    that a `read_config` result inherits from a parent further up than its `optimizer` choice
    are left out and listed under `"dropped"` (key: note)."""
    table = raw.get("optimize", {})
    o = validate(table, OPTIMIZE_SCHEMA, source, "optimize")
    dropped = _other_optimizers_keys(raw, table, o["optimizer"], source)
    if dropped:
        o = validate(
            {k: v for k, v in table.items() if k not in dropped},
            OPTIMIZE_SCHEMA,
            source,
            "optimize",
        )
        o["dropped"] = dropped
    o["outer"] = _outer_options(o["outer"], raw, source)
    o["drop_test"] = _drop_test_options(o["drop_test"], o, source)
    if sim is None:
        return o
    from landing_jax.io.cases_config import case_floats
    from landing_jax.io.config import check_memory, landing_floats

    dk = sim.resolved["deck"]
    n_comp = dk["n_components"] if dk["model"] == "spectral" else 1
    if o["heldout_count"] is not None:
        check_memory(
            {"cases": case_floats(sim, n_comp)},
            o["heldout_count"],
            source,
            ("optimize", "heldout_count", o["heldout_count"]),
        )
    if o["outer"]["rounds"]:
        n = o["outer"]["pool_count"]
        check_memory(
            {"cases": case_floats(sim, n_comp)}, n, source, ("optimize.outer", "pool_count", n)
        )
    cases = raw.get("cases", {})
    chunk = cases.get("chunk_size", 256) if isinstance(cases, dict) else 1
    count = cases.get("count") if isinstance(cases, dict) else None
    chunk = chunk if isinstance(chunk, int) and chunk >= 1 else 1  # checked with [cases]
    chunk = min(chunk, count) if isinstance(count, int) and count >= 1 else chunk
    ac = sim.aircraft
    for key, contact in (("eval_samples", o["eval_contact"]), ("rebound_samples", None)):
        settings = sim.settings.replace(n_output=o[key], contact=contact or sim.settings.contact)
        floats = landing_floats(settings, ac.n_gears, ac.gear.two_mass, n_comp)
        check_memory(floats, chunk, source, blame=("optimize", key, o[key]))
    return o


def _outer_options(table, raw: dict, source: str) -> dict:
    """The validated `[optimize.outer]` table; with `rounds` >= 1 `pool_seed` is required,
    `pool_count` defaults to 4 x the [cases] count and must hold every slot (rounds x
    add_per_round). The seeds' distinctness is checked where the training seed is known."""
    sec = "optimize.outer"
    t = validate(table, OUTER_SCHEMA, source, sec)
    if not t["rounds"]:
        return t
    if t["pool_seed"] is None:
        raise ConfigError(
            f"{where(source, sec, 'pool_seed')}: missing; the outer loop (rounds = "
            f"{t['rounds']}) draws its pool with it"
        )
    if t["pool_count"] is None:
        cases = raw.get("cases", {})
        count = cases.get("count") if isinstance(cases, dict) else None
        t["pool_count"] = 4 * count if isinstance(count, int) and count >= 1 else None
        if t["pool_count"] is None:
            raise ConfigError(f"{where(source, sec, 'pool_count')}: missing; [cases] has no count")
    slots = t["rounds"] * t["add_per_round"]
    if t["pool_count"] < slots:
        raise ConfigError(
            f"{where(source, sec, 'pool_count')} = {t['pool_count']}: fewer than rounds x "
            f"add_per_round = {slots} cases the rounds may add"
        )
    return t


def _drop_test_options(table, o: dict, source: str) -> dict:
    """The validated `[optimize.drop_test]` table ({} when not given); `gear` and
    `min_strut_efficiency` are required, `stroke_margin` defaults to [optimize]'s. The gear
    is checked where the aircraft is known (`drop_test_from_options`)."""
    if not table:
        return {}
    sec = "optimize.drop_test"
    t = validate(table, DROP_TEST_SCHEMA, source, sec)
    for key in ("gear", "min_strut_efficiency"):
        if t[key] is None:
            raise ConfigError(f"{where(source, sec, key)}: missing; the drop test needs it")
    if t["stroke_margin"] is None:
        t["stroke_margin"] = o["stroke_margin"]
    return t


def drop_test_from_options(t: dict, source: str, aircraft, space, sink_ref_ft_s: float):
    """The `DropTest` of a validated `[optimize.drop_test]` table, or None when not given."""
    if not t:
        return None
    import jax.numpy as jnp

    from landing_jax import SolverSettings, Touchdown

    from ._drop import DropTest, DropTestSpec, rig_aircraft, rig_space
    from ._objective import static_load_lb

    sec = "optimize.drop_test"
    names = aircraft.gear_names
    if t["gear"] not in names:
        raise ConfigError(
            f"{where(source, sec, 'gear')} = {t['gear']!r}: no such gear; gears are "
            f"{', '.join(names)}"
        )
    if not type(aircraft.gear).two_mass:
        raise ConfigError(
            f"{where(source, sec, 'gear')} = {t['gear']!r}: the drop test needs oleo gear "
            "(its strut efficiency is the strut's force over its stroke)"
        )
    i = aircraft.gear_index(t["gear"])
    if t["weight_lb"] is None:
        t["weight_lb"] = float(static_load_lb(aircraft)[i])
    if t["sink_rate_ft_s"] is None:
        t["sink_rate_ft_s"] = float(sink_ref_ft_s)
    settings = SolverSettings(
        duration_s=t["duration_s"],
        contact="smooth",
        rtol=t["rtol"],
        atol=t["atol"],
        max_steps=t["max_steps"],
        n_output=t["n_output"],
        checkpoints=t["max_steps"],  # every step kept: reverse mode recomputes none
    )
    return DropTest(
        aircraft=rig_aircraft(aircraft, t["gear"], t["weight_lb"], t["lift_ratio"]),
        space=rig_space(space, aircraft, t["gear"]),
        touchdown=Touchdown(jnp.asarray(t["sink_rate_ft_s"], float)),
        settings=settings,
        spec=DropTestSpec(t["gear"], t["min_strut_efficiency"], t["stroke_margin"]),
    )


def _other_optimizers_keys(raw: dict, table: dict, optimizer: str, source: str) -> dict:
    """The keys of `[optimize]` that belong to the other kind of optimizer and come only from an
    `extends` parent further up than the `optimizer` choice: {key: note}, dropped (a child that
    switches the optimizer does not inherit them). Such a key given in the file that makes the
    choice, or in a file below it, is an error naming the key."""
    from landing_jax.io.config import config_origin

    here, _ = config_origin(raw, "optimize", "optimizer") if "optimizer" in table else (-1, None)
    dropped = {}
    for key in LBFGS_KEYS if optimizer in FIRST_ORDER else FIRST_ORDER_KEYS:
        if key not in table:
            continue
        kind = "L-BFGS" if key in LBFGS_KEYS else "first-order optimizers"
        depth, parent = config_origin(raw, "optimize", key)
        if here < 0 or depth <= here:
            raise ConfigError(
                f"{where(source, 'optimize', key)}: a setting of {kind}; this run's optimizer "
                f'is "{optimizer}"'
                + (" (L-BFGS takes its step from its line search)" if kind != "L-BFGS" else "")
            )
        dropped[key] = (
            f"{key} = {table[key]!r} from {parent.name} (extends) dropped: a setting of {kind}, "
            f'and this config chose optimizer = "{optimizer}"'
        )
    return dropped


def specs_from_options(o: dict, source: str):
    """(ObjectiveSpec, ConstraintSpec, LoopSpec) of a validated [optimize] table."""
    try:
        obj = ObjectiveSpec(o["objective"], o["temperature"], o["cvar_alpha"], o["peak"])
        cons = ConstraintSpec(
            o["max_load_factor"], o["max_rebound_ft_s"], o["rebound_samples"], o["stroke_margin"]
        )
        loop = LoopSpec(
            optimizer=o["optimizer"],
            kkt_tol=o["kkt_tol"],
            memory_size=o["memory_size"],
            max_step=o["max_step"],
            max_linesearch=o["max_linesearch"],
            max_inner=o["max_inner"],
            learning_rate=o["learning_rate"],
            schedule=o["schedule"],
            final_lr_factor=o["final_lr_factor"],
            warmup_steps=o["warmup_steps"],
            max_iter=o["max_iter"],
            tol=o["tol"],
            patience=o["patience"],
            penalty=o["penalty"],
            penalty_growth=o["penalty_growth"],
            penalty_max=o["penalty_max"],
            multiplier_every=o["multiplier_every"],
            constraint_tol=o["constraint_tol"],
            checkpoint_every=o["checkpoint_every"],
        )
    except ValueError as e:
        raise ConfigError(f"{source}: {e}") from None
    return obj, cons, loop


def _foreign_key(key, fields, source, section, model):
    """A ConfigError if `key` belongs to another gear model's parameters, else None."""
    for other, ofields in _model_fields().items():
        if other == model:
            continue
        for f in ofields:
            if f in fields:
                continue
            if key in (*bound_keys(f), split_parameter(f)[0], f):
                return ConfigError(
                    f"{where(source, section, key)}: a key of {other} gear; this aircraft's "
                    f'gear is {model} (model = "{model}")'
                )
    return None


def design_from_config(raw: dict, source: str, aircraft):
    """The `DesignSpace` of `[design]` for `aircraft`, and the resolved table.

    The parameters are the aircraft's gear's `DESIGN_PARAMETERS`; a key of another gear
    model's parameters is an error naming it. The resolved table lists, at the top, the
    default bounds used and, per group, its table with the bounds used (`<base>_bounds_<unit>`).
    """
    fields = tuple(type(aircraft.gear).DESIGN_PARAMETERS)
    model = gear_model(aircraft.gear)
    extra = tuple(f for f in fields if f not in _ALL_FIELDS)  # a law outside GEAR_MODELS
    top_schema = dict(DESIGN_SCHEMA, **_top_schema(extra))
    group_schema = dict(GROUP_SCHEMA, **_group_schema(extra))
    table = raw.get("design", {})
    d = validate(table, top_schema, source, "design")
    n_pin = d["pin_stations"]
    if n_pin and PIN not in OPTIONAL_PARAMETERS.get(model, ()):
        raise ConfigError(
            f"{where(source, 'design', 'pin_stations')} = {n_pin}: a metering pin is a design "
            f'of oleo gear; this aircraft\'s gear is {model} (model = "{model}")'
        )
    if n_pin:
        fields = (*fields, PIN)
    for key in table:
        err = _foreign_key(key, fields, source, "design", model)
        if err is not None:
            raise err
        _pin_key_needs_stations(key, fields, source, "design", model)
    defaults = {}
    for f in fields:
        lo_key, hi_key = bound_keys(f)
        dlo, dhi = DEFAULT_BOUNDS.get(f, (None, None))
        lo = d[lo_key] if d[lo_key] is not None else dlo
        hi = d[hi_key] if d[hi_key] is not None else dhi
        if lo is None or hi is None:
            raise ConfigError(
                f"{where(source, 'design', lo_key if lo is None else hi_key)}: "
                f"missing; {f} has no default bounds"
            )
        defaults[lo_key], defaults[hi_key] = lo, hi
    names = aircraft.gear_names
    groups = d["groups"]
    if groups is None:
        groups = default_groups(names)
    seen = {}
    for g, members in groups.items():
        key = f"groups.{g}"
        if not (isinstance(members, list) and members and all(isinstance(m, str) for m in members)):
            raise ConfigError(
                f"{where(source, 'design', key)} = {members!r}: expected a list of gear names"
            )
        for m in members:
            if m not in names:
                raise ConfigError(
                    f"{where(source, 'design', key)}: no gear named {m!r}; gears "
                    f"are {', '.join(names)}"
                )
            if m in seen:
                raise ConfigError(
                    f"{where(source, 'design', key)}: gear {m!r} is already in group {seen[m]!r}"
                )
            seen[m] = g
    missing = [n for n in names if n not in seen]
    if missing:
        raise ConfigError(f"{where(source, 'design', 'groups')}: gears {missing} are in no group")
    tables = {}
    for g, t in d["group"].items():
        if g not in groups:
            from landing_jax.io.schema import unknown_key_error

            raise unknown_key_error(source, "design.group", g, groups)
        section = f"design.group.{g}"
        tables[g] = validate(t, group_schema, source, section)
        for key in t:
            err = _foreign_key(key, fields, source, section, model)
            if err is not None:
                raise err
            _pin_key_needs_stations(key, fields, source, section, model)
    own = set(_group_schema(fields))
    bounds = {f: {} for f in fields}
    free, start = {}, {}
    resolved_groups = {}
    for g in groups:
        section = f"design.group.{g}"
        t = tables.get(g) or validate({}, group_schema, source, section)
        t = {k: v for k, v in t.items() if k in own}
        free[g], start[g], used = {}, {}, {}
        for f in fields:
            base, unit = split_parameter(f)
            lo_key, hi_key = bound_keys(f)
            lo = t[lo_key] if t[lo_key] is not None else defaults[lo_key]
            hi = t[hi_key] if t[hi_key] is not None else defaults[hi_key]
            if f == PIN:
                for key, v in ((lo_key, lo), (hi_key, hi), (f, t[f])):
                    if isinstance(v, list) and len(v) != n_pin:
                        sec = section if t[key] is not None else "design"
                        raise ConfigError(
                            f"{where(source, sec, key)} = {v}: {len(v)} values; "
                            f"pin_stations = {n_pin} needs one per station"
                        )
                lo_ok = lambda a, b: bool(np.all(np.asarray(a, float) < np.asarray(b, float)))
            else:
                lo_ok = lambda a, b: a < b
            if not lo_ok(lo, hi):
                raise ConfigError(
                    f"{where(source, section, lo_key)}: min {lo} must be below max {hi} ({hi_key})"
                )
            floor = FLOORS.get(f)
            if floor is not None and not lo > floor[0]:
                sec = section if t[lo_key] is not None else "design"
                raise ConfigError(f"{where(source, sec, lo_key)} = {lo}: must be {floor[1]}")
            bounds[f][g] = np.stack(np.broadcast_arrays(lo, hi), -1) if f == PIN else (lo, hi)
            free[g][f] = t[base] == "free"
            start[g][f] = t[f]
            used[f"{base}_bounds_{unit}"] = [lo, hi]
        resolved_groups[g] = dict(t, members=list(groups[g]), **used)
    try:
        space = design_space(aircraft, dict(groups), bounds, free, start, n_pin or None)
    except ValueError as e:
        raise ConfigError(f"{where(source, 'design')}: {e}") from None
    if n_pin:
        defaults["pin_stations"] = n_pin
        defaults["pin_stations_stroke_fraction"] = list(space.pin_stations)
    resolved = dict(defaults, groups={g: list(m) for g, m in groups.items()}, group=resolved_groups)
    return space, resolved


def _pin_key_needs_stations(key, fields, source, section, model):
    """A metering-pin key of this gear model given without `[design] pin_stations`: an error."""
    if PIN in fields or PIN not in OPTIONAL_PARAMETERS.get(model, ()):
        return
    if key in (*bound_keys(PIN), split_parameter(PIN)[0], PIN):
        raise ConfigError(
            f"{where(source, section, key)}: a key of the metering-pin design; set "
            "[design] pin_stations (the number of pin stations) to size the pin"
        )
