"""The `[cases]` config section: its schema, the case ranges a config gives, and the case batch
it builds (`case_study_from_config`); the generators themselves are `landing_jax._cases`."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from .._batch import CaseBatch
from .._cases import (
    DECK_COMMON_PARAMETERS,
    DECK_PARAMETERS,
    GENERATORS,
    SINUSOIDAL_PARAMETERS,
    TOUCHDOWN_PARAMETERS,
    generate_cases,
)
from .._spectral import DEFAULT_COMPONENTS, ShipRAO, sea_state_preset
from .schema import (
    ConfigError,
    Key,
    check_value,
    choice,
    is_finite_number,
    is_range,
    seed,
    validate,
    where,
)

CASES_SCHEMA: dict[str, Key] = {
    "generator": choice("monte_carlo", GENERATORS),
    "count": Key(int, None, lambda v: v >= 1, "a positive number of cases"),
    "seed": seed(None, " (default: the top-level seed, or 0)"),
    "sea_state": Key(int, None, lambda v: 3 <= v <= 6, "a sea state 3, 4, 5 or 6"),
    "chunk_size": Key(int, 256, lambda v: v >= 1, "a positive number of cases per chunk"),
    "ranges": Key(dict, {}, None, "a table of name = [lo, hi] or name = value"),
    "levels": Key(dict, {}, None, "a table of name = number of grid levels"),
}
"""`[cases]`: generator, count, seed, sea_state (spectral decks: default H_s/T_p ranges),
chunk_size, and the tables `[cases.ranges]` (name = [lo, hi] or a fixed number) and
`[cases.levels]` (grid only: name = levels)."""


def _parameter_schema(name: str) -> Key:
    """The `[touchdown]` or `[deck]` key of a case parameter's name, so that a range's
    endpoints pass the scalar key's checks."""
    from .config import DECK_SCHEMA, TOUCHDOWN_SCHEMA

    return TOUCHDOWN_SCHEMA[name] if name in TOUCHDOWN_SCHEMA else DECK_SCHEMA[name]


def _ranges_from_config(c, td, dk, source):
    model = dk["model"]
    allowed = TOUCHDOWN_PARAMETERS + DECK_PARAMETERS[model]
    ranges: dict[str, Any] = {k: td[k] for k in TOUCHDOWN_PARAMETERS}
    for k in DECK_COMMON_PARAMETERS:
        ranges[k] = dk[k]
    if model == "sinusoidal":
        for k in SINUSOIDAL_PARAMETERS:
            ranges[k] = dk[k]
    if model == "spectral":
        sea_state = c["sea_state"] if c["sea_state"] is not None else dk["sea_state"]
        preset = sea_state_preset(sea_state) if sea_state is not None else None
        if c["sea_state"] is not None and preset is not None:  # [cases] sea_state: ranges
            ranges["hs_ft"] = preset.hs_range_ft
            ranges["modal_period_s"] = preset.modal_period_range_s
        for k in ("hs_ft", "modal_period_s"):
            if k not in ranges:
                if dk[k] is not None:
                    ranges[k] = dk[k]
                elif preset is not None:
                    ranges[k] = preset.hs_ft if k == "hs_ft" else preset.modal_period_s
        ranges["heading_deg"] = dk["heading_deg"]
    for name, spec in c["ranges"].items():
        key = f"ranges.{name}"
        if name not in allowed:
            from .schema import unknown_key_error

            raise unknown_key_error(source, "cases.ranges", name, allowed)
        ok_pair = is_range(spec)
        ok_num = is_finite_number(spec)
        if not (ok_pair or ok_num):
            shown = repr(spec) if len(repr(spec)) <= 80 else repr(spec)[:60] + "..."
            raise ConfigError(
                f"{where(source, 'cases', key)} = {shown}: expected [lo, hi] with lo <= hi, "
                "or a number"
            )
        for x in spec if ok_pair else (spec,):  # the scalar key's rule, on each endpoint
            check_value(_parameter_schema(name), x, source, "cases", key)
        ranges[name] = tuple(float(x) for x in spec) if ok_pair else float(spec)
    for name in ("hs_ft", "modal_period_s") if model == "spectral" else ():
        if ranges.get(name) is None:
            raise ConfigError(
                f"{where(source, 'deck', name)}: missing; a spectral deck needs {name} (in [deck] "
                "or [cases.ranges]) or a sea_state"
            )
    for name, lv in c["levels"].items():
        if name not in allowed:
            from .schema import unknown_key_error

            raise unknown_key_error(source, "cases.levels", name, allowed)
        if not (isinstance(lv, int) and not isinstance(lv, bool) and lv >= 1):
            raise ConfigError(
                f"{where(source, 'cases', f'levels.{name}')} = {lv!r}: expected an integer >= 1"
            )
        if not isinstance(ranges.get(name), tuple):
            raise ConfigError(
                f"{where(source, 'cases', f'levels.{name}')}: {name} has no range in [cases.ranges]"
            )
    return ranges


@dataclasses.dataclass(frozen=True)
class CaseStudy:
    """A validated case-batch config: the model (`simulation`), the `cases`, the chunk size
    and the resolved `[cases]` table."""

    simulation: Any
    cases: CaseBatch
    chunk_size: int
    resolved: dict


def case_study_from_config(raw: dict, source: str = "<config>", sections=()) -> CaseStudy:
    """Validate `[cases]` with the model sections and build the batch (`sections`: other
    top-level sections the caller allows)."""
    from .config import check_attitude, simulation_from_config

    sim = simulation_from_config(raw, source, sections={"cases", *sections})
    c = validate(raw.get("cases", {}), CASES_SCHEMA, source, "cases")
    td, dk = sim.resolved["touchdown"], sim.resolved["deck"]
    if c["sea_state"] is not None and dk["model"] != "spectral":
        raise ConfigError(f'{where(source, "cases", "sea_state")}: needs [deck] model = "spectral"')
    ranges = _ranges_from_config(c, td, dk, source)
    if c["seed"] is None:
        from .config import config_seed

        c["seed"] = config_seed(raw, source)
    if c["generator"] != "grid" and c["count"] is None:
        raise ConfigError(
            f"{where(source, 'cases', 'count')}: missing; expected a positive number of cases"
        )
    ship, n_comp = ShipRAO(), DEFAULT_COMPONENTS
    if dk["model"] == "spectral":
        from .deck_config import ship_from_config

        ship, n_comp = ship_from_config(dk), dk["n_components"]
    for name in ("pitch_deg", "roll_deg"):
        if name in c["ranges"]:
            r = ranges[name]
            worst = max(r, key=abs) if isinstance(r, tuple) else r
            check_attitude(worst, sim.settings.kinematics, source, "cases", f"ranges.{name}")
    check_case_count(sim, ranges, c, source)
    try:
        cases = generate_cases(
            ranges, c["count"], c["seed"], c["generator"], dk["model"], c["levels"], ship, n_comp
        )
    except ValueError as e:
        raise ConfigError(f"{where(source, 'cases')}: {e}") from None
    resolved = dict(
        c,
        count=cases.n_cases,
        ranges={k: list(v) if isinstance(v, tuple) else v for k, v in ranges.items()},
    )
    return CaseStudy(sim, cases, c["chunk_size"], resolved)


def case_floats(sim, n_components: int) -> int:
    """Floats a case holds in a batch besides its solve: its deck (9 per component), touchdown
    and parameters (~20), and its outputs (~8 per gear)."""
    return 9 * n_components + 20 + 8 * sim.aircraft.n_gears


def check_case_count(sim, ranges: dict, c: dict, source: str, count_at=("cases", "count")):
    """Refuse a `[cases]` batch too large for memory (`MEMORY_LIMIT_BYTES`), before it is drawn:
    all its cases (count, or the grid's product of levels) and one chunk of solves."""
    from .config import check_memory, landing_floats

    ac = sim.aircraft
    dk = sim.resolved["deck"]
    n_comp = dk["n_components"] if dk["model"] == "spectral" else 1
    if c["generator"] == "grid":
        ranged = [k for k, v in ranges.items() if isinstance(v, tuple)]
        levels = tuple(int(c["levels"].get(k, 5)) for k in ranged)
        n = math.prod(levels)
        at = ("cases", "levels", c["levels"])
        if c["count"] is not None and c["count"] != n:
            raise ConfigError(
                f"{where(source, 'cases', 'count')} = {c['count']}: a grid of "
                f"{levels} levels has {n} cases, not count = {c['count']}"
            )
    else:
        n = c["count"]
        at = (*count_at, n)
    check_memory({"cases": case_floats(sim, n_comp)}, n, source, at)
    floats = landing_floats(sim.settings, ac.n_gears, ac.gear.two_mass, n_comp, grid=False)
    chunk = min(c["chunk_size"], n)
    check_memory(
        floats,
        chunk,
        source,
        ("cases", "chunk_size", c["chunk_size"]),
        dict(sim.resolved["solver"], n_components=n_comp),
    )


def cases_from_config(raw: dict, source: str = "<config>") -> CaseBatch:
    """The `CaseBatch` of a config's `[cases]` + `[deck]` (+ `[touchdown]` fixed values)."""
    return case_study_from_config(raw, source, sections=("sensitivity", "sweep")).cases
