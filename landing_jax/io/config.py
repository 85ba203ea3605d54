"""Experiment configs (TOML): reading, `extends`, validation, and building the model pytrees.

    raw = read_config(path)            # dict, `extends` resolved, unknown files rejected
    sim = simulation_from_config(raw, source=path)   # Aircraft, Touchdown, Deck, SolverSettings

`sim.resolved` is the config with every default filled in (written to resolved.json).
A command's own sections (cases, optimize, ...) are named by that command: `sections=`.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

import jax.numpy as jnp

from .._aircraft import (
    KOLAR2003_LAYOUT_FT,
    TRICYCLE,
    Aircraft,
    kolar2003,
    perpendicular_axis_izz,
    tricycle_layout,
)
from .._deck import Deck
from .._gear import LinearGear
from .._oleo import ATMOSPHERE_PSI, OIL_DENSITY_SLUG_FT3, OleoGear, kolar2003_oleo
from .._settings import FIELD_RULES, SolverSettings
from .._touchdown import Touchdown
from .._tyre import LinearTyre, TableTyre
from .deck_config import SPECTRAL_DECK_SCHEMA, deck_from_config
from .schema import (
    ConfigError,
    ConfigWarning,
    Key,
    bounded,
    check_value,
    choice,
    is_finite_number,
    non_negative,
    number,
    period,
    positive,
    seed,
    validate,
    where,
)

PRESETS = {"kolar2003": kolar2003, "kolar2003_oleo": kolar2003_oleo}

AIRCRAFT_SCHEMA = {
    "preset": Key(str, None, lambda v: v in PRESETS, "one of " + ", ".join(map(repr, PRESETS))),
    "weight_lb": positive(unit=" (lbf)"),
    "ixx_slug_ft2": positive(unit=" (slug ft^2)"),
    "iyy_slug_ft2": positive(unit=" (slug ft^2)"),
    "nose_arm_ft": positive(unit=" (ft, CG to nose gear)"),
    "main_arm_ft": number(expected="a number (ft, CG to main gear line, aft)"),
    "track_ft": positive(unit=" (ft, between the main gears)"),
    "lift_ratio": number(1.0, lambda v: 0 <= v <= 2, "a lift/weight ratio in [0, 2]"),
    # rigid kinematics only (solver.kinematics = "rigid"); default: preset, else I_xx + I_yy, 0
    "izz_slug_ft2": positive(unit=" (slug ft^2)"),
    "ixz_slug_ft2": number(expected="a number (slug ft^2, product of inertia, body x fwd z down)"),
}
GEAR_MODELS: dict[str, type] = {"linear": LinearGear, "oleo": OleoGear}
"""Config name (`[gear.X] model`) of each gear law."""


def gear_model(gear) -> str:
    """The config name of a gear law (`"linear"`, `"oleo"`; else the class name)."""
    for name, cls in GEAR_MODELS.items():
        if type(gear) is cls:
            return name
    return type(gear).__name__


_num_list = lambda what: Key(
    list,
    None,
    lambda v: len(v) >= 2 and all(map(is_finite_number, v)),
    f"a list of at least 2 numbers ({what})",
)
LINEAR_GEAR_SCHEMA = {
    "stiffness_lb_ft": positive(unit=" (lbf/ft)"),
    "damping_lb_s_ft": non_negative(unit=" (lbf s/ft)"),
}
OLEO_GEAR_SCHEMA = {  # model = "oleo" (landing_jax/_oleo.py); the preset kolar2003_oleo fills them
    "air_precharge_psi": number(
        None,
        lambda v: v > ATMOSPHERE_PSI,
        f"an absolute pressure above atmospheric, {ATMOSPHERE_PSI} psia",
    ),
    "air_volume_in3": positive(unit=" (in^3, air at full extension)"),
    "piston_area_in2": positive(unit=" (in^2)"),
    "orifice_diameter_in": positive(unit=" (in, compression orifice)"),
    "rebound_orifice_diameter_in": positive(unit=" (in; default the compression orifice's)"),
    "discharge_coefficient": number(None, lambda v: 0 < v <= 1, "a coefficient in (0, 1]"),
    "polytropic_exponent": number(
        None, lambda v: 1 <= v <= 1.4, "an exponent in [1, 1.4] (1 isothermal, 1.4 adiabatic)"
    ),
    "oil_density_slug_ft3": positive(unit=" (slug/ft^3)"),
    "seal_friction_lb": non_negative(unit=" (lbf)"),
    "unsprung_weight_lb": positive(unit=" (lbf; wheel, axle, piston)"),
    "tyre_stiffness_lb_ft": positive(unit=" (lbf/ft)"),
    "tyre_damping_lb_s_ft": non_negative(unit=" (lbf s/ft, the tyre's hysteresis damping)"),
    "tyre_deflection_ft": _num_list("ft, from 0, increasing"),
    "tyre_force_lb": _num_list("lbf, from 0, increasing"),
    "pin_stroke_ft": _num_list("ft, increasing"),
    "pin_diameter_in": _num_list("in, metering pin diameter at each stroke"),
    "stop_stiffness_lb_ft": positive(unit=" (lbf/ft, the bottoming stop: docs/oleo.md)"),
    "air_spring": choice(None, ("polytropic", "linear")),
}
OLEO_DEFAULTS = dict(
    discharge_coefficient=0.8,
    polytropic_exponent=1.1,
    oil_density_slug_ft3=OIL_DENSITY_SLUG_FT3,
    seal_friction_lb=0.0,
    stop_stiffness_lb_ft=2.0e6,
    air_spring="polytropic",
    tyre_damping_lb_s_ft=0.0,
)
GEAR_SCHEMA = {
    "model": choice(None, GEAR_MODELS),
    **LINEAR_GEAR_SCHEMA,
    **OLEO_GEAR_SCHEMA,
    "x_ft": number(expected="a number (ft forward of the CG)"),
    "y_ft": number(expected="a number (ft to starboard of the CG)"),
    "stroke_ft": positive(unit=" (ft, available stroke)"),
    # rigid kinematics only: contact point below the CG, strut axis tilt from body z
    "height_ft": non_negative(unit=" (ft, contact point below the CG)"),
    "strut_rake_deg": number(0.0, lambda v: abs(v) < 60, "an angle in degrees, |rake| < 60"),
    "strut_cant_deg": number(0.0, lambda v: abs(v) < 60, "an angle in degrees, |cant| < 60"),
}
MAX_SINK_RATE_FT_S = 50.0
SMALL_ANGLE_DEG = 15.0
"""Largest touchdown |pitch|, |roll| the linear (small-angle) kinematics is trusted with: there
1 - cos 15 deg = 3.4% and 1 - sin(15 deg)/(15 deg) = 1.1%."""
_RATE = dict(
    check=lambda v: abs(v) <= 90,
    expected="a rate in deg/s, |rate| <= 90",
    why="an aircraft touches down rotating at a few deg/s",
)
TOUCHDOWN_SCHEMA = {
    "sink_rate_ft_s": bounded(
        24.6,
        0.0,
        MAX_SINK_RATE_FT_S,
        " (ft/s, down)",
        why="beyond any aircraft: carrier landings reach ~25 ft/s, the "
        "crash-impact case of MIL-STD-1290 is 42 ft/s",
    ),
    "pitch_deg": number(0.0, lambda v: abs(v) < 45, "a pitch in degrees, |pitch| < 45"),
    "roll_deg": number(0.0, lambda v: abs(v) < 45, "a roll in degrees, |roll| < 45"),
    "pitch_rate_deg_s": number(0.0, **_RATE),
    "roll_rate_deg_s": number(0.0, **_RATE),
    "gap_ft": non_negative(0.0, " (ft)"),
}
_DECK_AXES = (("heave", "ft"), ("pitch", "deg"), ("roll", "deg"))
DECK_SCHEMA: dict[str, Key] = {"model": choice("still", ("still", "sinusoidal", "spectral"))}
for _axis, _unit in _DECK_AXES:
    DECK_SCHEMA[f"{_axis}_amplitude_{_unit}"] = non_negative(0.0, f" ({_unit})")
    DECK_SCHEMA[f"{_axis}_period_s"] = period(10.0)
    DECK_SCHEMA[f"{_axis}_phase_deg"] = number(0.0)
DECK_SCHEMA.update(
    touchdown_aft_ft=number(0.0, expected="a number (ft aft of the ship's motion centre)"),
    touchdown_starboard_ft=number(0.0),
    time_offset_s=number(
        0.0,
        lambda v: abs(v) <= 1e6,
        "a time in s into the ship's motion at touchdown, |time| <= 1e6",
        why="beyond it float64 time is coarser than the solver's steps",
    ),
)
_SINUSOIDAL_KEYS = tuple(k for k in DECK_SCHEMA if k.startswith(("heave_", "pitch_", "roll_")))
DECK_SCHEMA.update(SPECTRAL_DECK_SCHEMA)  # model = "spectral" (deck_config.py)
_LOOSE = (
    "looser tolerances make the answer meaningless (rtol = atol = 0.9 gave a 2.77 Mlbf "
    "peak against 172,631 lbf)"
)
_SOLVER_DEFAULTS = SolverSettings()


def _solver_key(field: str, kind, expected: str = "") -> Key:
    """The `[solver]` key of a `SolverSettings` field: its default and its rule
    (`FIELD_RULES`), in the config's words where `expected` is given."""
    check, words = FIELD_RULES[field]
    return Key(kind, getattr(_SOLVER_DEFAULTS, field), check, expected or words)


SOLVER_SCHEMA = {  # the settings' rules; duration, tolerances and temperature narrowed for configs
    "duration_s": bounded(
        _SOLVER_DEFAULTS.duration_s,
        1e-3,
        60.0,
        " (s)",
        why="a gear's first compression lasts 10-200 ms and a landing is over "
        "within seconds; the model has no rollout (no friction or lateral "
        "tyre forces)",
    ),
    "contact": _solver_key("contact", str),
    "contact_width_ft": _solver_key("contact_width_ft", "number", "a positive number (ft)"),
    "rtol": number(
        _SOLVER_DEFAULTS.rtol,
        lambda v: 1e-14 <= v <= 1e-3,
        "a tolerance in [1e-14, 1e-3]",
        why=_LOOSE + "; tighter than 1e-14 is below float64 round-off",
    ),
    "atol": bounded(_SOLVER_DEFAULTS.atol, 0.0, 1e-3, lo_open=True, why=_LOOSE),
    "max_steps": _solver_key("max_steps", int),
    "max_contact_changes": _solver_key("max_contact_changes", int),
    "n_output": _solver_key("n_output", int),
    "smooth_peak_temperature": bounded(
        _SOLVER_DEFAULTS.smooth_peak_temperature,
        0.0,
        0.1,
        lo_open=True,
        why="the smooth peak lies within T/2 of the peak: a larger "
        "T averages the load curve instead",
    ),
    "kinematics": _solver_key("kinematics", str),
    "checkpoints": _solver_key(
        "checkpoints",
        int,
        "an integer >= 1 (reverse-mode checkpoints; fewer than max_steps saves memory, recomputes)",
    ),
}
PYTHON_ONLY_SETTINGS = ("derivatives",)
"""SolverSettings fields with no [solver] key: the mode of autodiff is the library's choice
(`batch_sensitivities` takes forward mode, the optimiser picks by the design's size) and no
result depends on it."""

TOP_LEVEL = {"extends", "kind", "name", "description", "seed", "gear"}
TOP_LEVEL_SCHEMA = {  # kind and name: checked by the experiment runner
    "seed": seed(0, " (the cases' draws, a spectral deck's phases)"),
    "description": Key(str, None, None, "a string"),
}
SECTIONS: dict[str, dict[str, Key]] = {
    "aircraft": AIRCRAFT_SCHEMA,
    "touchdown": TOUCHDOWN_SCHEMA,
    "deck": DECK_SCHEMA,
    "solver": SOLVER_SCHEMA,
}
"""Schemas of the model sections every config may have. Nothing adds to it: a command that reads
more sections (`[cases]`, `[optimize]`, ...) names them in `simulation_from_config(sections=)`."""


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


MAX_CONFIG_BYTES = 1 << 20
"""Largest config file read (1 MiB; the experiments' are below 10 kB)."""
MAX_EXTENDS = 32
"""Longest `extends` chain (a file, its parent, ...)."""


def _shown(path) -> str:
    """A path as text, escaped if it holds control characters."""
    text = str(path)
    return text if text.isprintable() else repr(text)


def _read_toml(path: Path) -> dict:
    """One TOML file as a dict; every way it can fail is a ConfigError naming the file."""
    try:
        if path.is_dir():
            raise ConfigError(f"{path}: a directory, not a config file")
        if not path.is_file():
            raise ConfigError(f"{path}: config file not found")
        size = path.stat().st_size
        if size > MAX_CONFIG_BYTES:
            raise ConfigError(
                f"{path}: {size} bytes; a config is a small text file (at most "
                f"{MAX_CONFIG_BYTES} bytes)"
            )
        data = path.read_bytes()
    except ConfigError:
        raise
    except (OSError, ValueError) as e:  # ValueError: a NUL byte in the path
        why = getattr(e, "strerror", None) or e
        raise ConfigError(f"{_shown(path)}: cannot be read ({why})") from None
    if b"\0" in data:
        raise ConfigError(f"{path}: a binary file (it holds NUL bytes), not TOML text")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte 0x{data[e.start]:02x} at offset "
            f"{e.start}); TOML files are UTF-8: save it as UTF-8"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML: {e}") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid TOML: arrays or tables nested too deeply") from None


class Config(dict):
    """A config as `read_config` returns it: the merged tables (a plain dict to every reader),
    which also knows which file of its `extends` chain gave each value.

    `files`: the file, its parent, its parent's parent, ...; `origin(*path)`: the index in
    `files` of the file that gave the value at `path` (`origin("optimize", "learning_rate")`),
    None where no file did. A dict built any other way has no origins: `config_origin` says 0
    (the config itself) for all of its keys.
    """

    def __init__(self, tables: dict, files: tuple[Path, ...], depth: dict[tuple[str, ...], int]):
        super().__init__(tables)
        self.files = files
        self.depth = depth

    def origin(self, *path: str) -> int | None:
        return self.depth.get(tuple(path))


def config_origin(raw: dict, *path: str) -> tuple[int, Path | None]:
    """(depth, file) of the value at `path`: depth 0 is the config itself, 1 its `extends`
    parent, ...; a plain dict (built in code) gives (0, None) for every key."""
    if not isinstance(raw, Config):
        return 0, None
    d = raw.origin(*path)
    return (0, None) if d is None else (d, raw.files[d])


def _leaf_paths(table: dict, prefix: tuple = ()):
    for k, v in table.items():
        if isinstance(v, dict):
            yield from _leaf_paths(v, (*prefix, k))
        else:
            yield (*prefix, k)


def _has_path(table, path) -> bool:
    for k in path:
        if not isinstance(table, dict) or k not in table:
            return False
        table = table[k]
    return True


def read_config(path: str | Path) -> Config:
    """Read a TOML config; `extends = "other.toml"` (relative to this file) is merged under it,
    and so on up a chain of at most `MAX_EXTENDS` files (no cycles). The result records which
    file gave each value (`Config.origin`)."""
    path = Path(path)
    chain = [_read_toml(path)]
    seen, here = [path.resolve()], path  # resolves: _read_toml read it
    while True:
        parent = chain[-1].pop("extends", None)
        if parent is None:
            break
        at = f"{here}: extends = {parent!r}" if len(repr(parent)) < 200 else f"{here}: extends"
        if not isinstance(parent, str) or not parent or not parent.isprintable():
            raise ConfigError(f"{at}: expected a file name (string)")
        try:
            target = (here.parent / parent).resolve()
            exists = target.exists()
        except (OSError, ValueError, RuntimeError) as e:
            raise ConfigError(f"{at}: not a usable path ({e})") from None
        if target in seen:
            raise ConfigError(
                f"{at} makes a cycle ({' -> '.join(p.name for p in seen)} -> {target.name})"
            )
        if len(seen) >= MAX_EXTENDS:
            raise ConfigError(f"{at}: the extends chain is longer than {MAX_EXTENDS} files")
        if not exists:
            raise ConfigError(f"{at}: no such file {target}")
        try:
            chain.append(_read_toml(target))
        except ConfigError as e:
            raise ConfigError(f"{at}: {e}") from None
        seen.append(target)
        here = target
    layers = list(chain)
    raw = chain.pop()
    try:
        while chain:
            raw = _merge(raw, chain.pop())
        out = Config(
            raw,
            tuple(seen),
            {
                p: next(i for i, layer in enumerate(layers) if _has_path(layer, p))
                for p in _leaf_paths(raw)
            },
        )
    except RecursionError:
        raise ConfigError(f"{path}: tables nested too deeply to merge with extends") from None
    return out


def config_seed(raw: dict, source: str) -> int:
    """The config's top-level `seed` (default 0), checked."""
    return check_value(TOP_LEVEL_SCHEMA["seed"], raw.get("seed", 0), source, None, "seed")


def check_sections(raw: dict, source: str, allowed: set[str]) -> None:
    """Reject unknown top-level keys or sections."""
    for key in raw:
        if key not in allowed:
            from .schema import unknown_key_error

            err = unknown_key_error(source, "top level", key, allowed)
            raise ConfigError(str(err).replace(f"{source}: [top level]: ", f"{source}: "))


@dataclasses.dataclass(frozen=True)
class Simulation:
    """A validated single-landing config: the model pytrees plus the resolved dict."""

    aircraft: Aircraft
    touchdown: Touchdown
    deck: Deck
    settings: SolverSettings
    resolved: dict[str, Any]
    gear_extra: dict[str, dict]  # per-gear keys the model does not use (stroke_ft, ...)

    @property
    def stroke_ft(self) -> list:
        """Each gear's available stroke (ft): `[gear.X] stroke_ft` (an oleo strut's own), or
        None where the config gives none."""
        return [self.gear_extra.get(n, {}).get("stroke_ft") for n in self.aircraft.gear_names]


def _aircraft(raw: dict, source: str) -> tuple[Aircraft, dict, dict]:
    """(Aircraft, resolved [aircraft] table, resolved [gear.NAME] tables) of a config."""
    ac = validate(raw.get("aircraft", {}), AIRCRAFT_SCHEMA, source, "aircraft")
    gear_tables = raw.get("gear", {})
    if not isinstance(gear_tables, dict):
        raise ConfigError(f"{source}: gear: expected [gear.NAME] tables")
    base = _mass_properties(ac, source)
    names = list(base.gear_names) if base is not None else []
    names += [n for n in gear_tables if n not in names]
    if not names:
        raise ConfigError(f"{source}: no gear: give [aircraft] preset or [gear.NAME] tables")
    layout = _tricycle_positions(ac)
    preset_model = None if base is None else gear_model(base.gear)
    gears, model, model_from = {}, None, None
    for name in names:
        section = f"gear.{name}"
        table = gear_tables.get(name, {})
        g = validate(table, GEAR_SCHEMA, source, section)
        g["model"] = g["model"] or preset_model or "linear"
        if model is None:
            model, model_from = g["model"], section
        elif g["model"] != model:
            raise ConfigError(
                f"{where(source, section, 'model')}: {g['model']!r}, but [{model_from}] is "
                f"{model!r}; every gear of an aircraft has the same model"
            )
        gears[name] = _gear_keys(name, g, table, base, preset_model, layout, source)
    aircraft = _build_aircraft(ac, gears, names, model, source)
    return aircraft, ac, gears


def _mass_properties(ac: dict, source: str) -> Aircraft | None:
    """Fill the validated [aircraft] table's mass properties and layout in place: from the
    preset, else I_zz by `perpendicular_axis_izz` and I_xz = 0. Returns the preset's aircraft
    (None without a preset)."""
    base = PRESETS[ac["preset"]]() if ac["preset"] else None
    if base is not None:
        defaults = dict(
            weight_lb=float(base.weight_lb),
            ixx_slug_ft2=float(base.ixx_slug_ft2),
            iyy_slug_ft2=float(base.iyy_slug_ft2),
            **KOLAR2003_LAYOUT_FT,  # the presets' layout (both are the paper's aircraft)
            izz_slug_ft2=float(base.izz_slug_ft2),
            ixz_slug_ft2=float(base.ixz_slug_ft2),
        )
        for k, v in defaults.items():
            if ac[k] is None:
                ac[k] = v
    for k in ("weight_lb", "ixx_slug_ft2", "iyy_slug_ft2"):
        if ac[k] is None:
            raise ConfigError(
                f"{where(source, 'aircraft', k)}: missing (no preset to take it from)"
            )
    if ac["izz_slug_ft2"] is None:
        ac["izz_slug_ft2"] = perpendicular_axis_izz(ac["ixx_slug_ft2"], ac["iyy_slug_ft2"])
    if ac["ixz_slug_ft2"] is None:
        ac["ixz_slug_ft2"] = 0.0
    return base


def _tricycle_positions(ac: dict) -> dict[str, tuple[float, float]] | None:
    """{tricycle gear name: (x_ft, y_ft)} from [aircraft] nose_arm_ft, main_arm_ft, track_ft;
    None unless all three are given."""
    if not all(ac[k] is not None for k in ("nose_arm_ft", "main_arm_ft", "track_ft")):
        return None
    x3, y3 = tricycle_layout(ac["nose_arm_ft"], ac["main_arm_ft"], ac["track_ft"])
    return {n: (float(x), float(y)) for n, x, y in zip(TRICYCLE, x3, y3)}


def _gear_keys(name, g, table, base, preset_model, layout, source) -> dict:
    """A validated [gear.NAME] table `g` (its `model` resolved) with every key of its model
    filled in: from the preset where the gear is one of the preset's, else the defaults; the
    position from the tricycle layout where not given. A key of the other model (in the raw
    `table`) is an error."""
    section = f"gear.{name}"
    g_model = g["model"]
    own, other = (
        (LINEAR_GEAR_SCHEMA, OLEO_GEAR_SCHEMA)
        if g_model == "linear"
        else (OLEO_GEAR_SCHEMA, LINEAR_GEAR_SCHEMA)
    )
    for key in other:
        if key in table:
            theirs = "oleo" if g_model == "linear" else "linear"
            raise ConfigError(
                f"{where(source, section, key)}: a key of {theirs} gear; this gear's model "
                f'is {g_model!r} (set model = "{theirs}" to use it)'
            )
    g = {k: v for k, v in g.items() if k not in other}
    in_base = base is not None and name in base.gear_names
    j = base.gear_index(name) if in_base else None
    if in_base and g["height_ft"] is None:
        g["height_ft"] = float(base.gear_height_ft[j])
    if g["height_ft"] is None:
        g["height_ft"] = 0.0
    if g_model == "linear":
        _linear_gear_keys(
            g, base if in_base and preset_model == "linear" else None, j, source, section
        )
    else:
        _oleo_gear_keys(
            g, table, base if in_base and preset_model == "oleo" else None, j, source, section
        )
    for axis, idx in (("x_ft", 0), ("y_ft", 1)):
        if g[axis] is None:
            if layout is None or name not in layout:
                raise ConfigError(
                    f"{where(source, section, axis)}: missing; gear {name!r} needs its "
                    "position (x_ft, y_ft), or a tricycle name (left_main, right_main, nose) "
                    "with [aircraft] nose_arm_ft, main_arm_ft, track_ft"
                )
            g[axis] = layout[name][idx]
    return g


def _build_aircraft(ac: dict, gears: dict, names: list, model: str, source: str) -> Aircraft:
    """The Aircraft of the resolved tables (gear arrays in `names` order); an oleo aircraft
    must outweigh its gears' unsprung weights."""
    arr = lambda key: jnp.asarray([gears[n][key] for n in names], float)
    if model == "linear":
        gear = LinearGear(arr("stiffness_lb_ft"), arr("damping_lb_s_ft"))
    else:
        gear = _oleo_gear(gears, names, source)
    aircraft = Aircraft(
        weight_lb=jnp.asarray(ac["weight_lb"]),
        iyy_slug_ft2=jnp.asarray(ac["iyy_slug_ft2"]),
        ixx_slug_ft2=jnp.asarray(ac["ixx_slug_ft2"]),
        lift_ratio=jnp.asarray(ac["lift_ratio"]),
        gear_x_ft=arr("x_ft"),
        gear_y_ft=arr("y_ft"),
        gear=gear,
        gear_names=tuple(names),
        gear_height_ft=arr("height_ft"),
        strut_rake_rad=jnp.deg2rad(arr("strut_rake_deg")),
        strut_cant_rad=jnp.deg2rad(arr("strut_cant_deg")),
        izz_slug_ft2=jnp.asarray(ac["izz_slug_ft2"], float),
        ixz_slug_ft2=jnp.asarray(ac["ixz_slug_ft2"], float),
    )
    if model == "oleo":
        weight = sum(g["unsprung_weight_lb"] for g in gears.values())
        if not weight < ac["weight_lb"]:
            raise ConfigError(
                f"{where(source, 'aircraft', 'weight_lb')} = {ac['weight_lb']}: must exceed the "
                f"gears' unsprung weights ([gear.*] unsprung_weight_lb), {weight} lbf in all"
            )
    return aircraft


def _linear_gear_keys(g, base, j, source, section):
    """Fill a linear gear's stiffness and damping from the preset, else defaults."""
    if base is not None:
        if g["stiffness_lb_ft"] is None:
            g["stiffness_lb_ft"] = float(base.gear.stiffness_lb_ft[j])
        if g["damping_lb_s_ft"] is None:
            g["damping_lb_s_ft"] = float(base.gear.damping_lb_s_ft[j])
    if g["damping_lb_s_ft"] is None:
        g["damping_lb_s_ft"] = 0.0
    if g["stiffness_lb_ft"] is None:
        raise ConfigError(
            f"{where(source, section, 'stiffness_lb_ft')}: missing; every gear needs a "
            "positive stiffness (lbf/ft), from the config or a preset"
        )


_OLEO_ARRAYS = (
    "air_precharge_psi",
    "air_volume_in3",
    "piston_area_in2",
    "orifice_diameter_in",
    "rebound_orifice_diameter_in",
    "discharge_coefficient",
    "polytropic_exponent",
    "oil_density_slug_ft3",
    "seal_friction_lb",
    "stroke_ft",
    "unsprung_weight_lb",
    "stop_stiffness_lb_ft",
)
"""The (G,) fields of `OleoGear` that are config keys of the same name."""
_OLEO_REQUIRED = (
    "air_precharge_psi",
    "air_volume_in3",
    "piston_area_in2",
    "orifice_diameter_in",
    "unsprung_weight_lb",
    "stroke_ft",
)


def _oleo_gear_keys(g, table, base, j, source, section):
    """Fill an oleo gear's keys (preset, then defaults) and check that they make a strut."""
    if base is not None:
        og = base.gear
        for key in _OLEO_ARRAYS:
            if g.get(key) is None:
                g[key] = float(getattr(og, key)[j])
        has_table = "tyre_deflection_ft" in table or "tyre_force_lb" in table
        if g["tyre_stiffness_lb_ft"] is None and not has_table:
            g["tyre_stiffness_lb_ft"] = float(og.tyre.stiffness_scale_lb_ft()[j])
        if g["tyre_damping_lb_s_ft"] is None:
            g["tyre_damping_lb_s_ft"] = float(
                jnp.broadcast_to(og.tyre.damping_lb_s_ft, og.stroke_ft.shape)[j]
            )
        g["air_spring"] = g["air_spring"] or og.air_spring
    for key, value in OLEO_DEFAULTS.items():
        if g[key] is None:
            g[key] = value
    for key in _OLEO_REQUIRED:
        if g[key] is None:
            raise ConfigError(
                f"{where(source, section, key)}: missing; an oleo gear needs "
                + ", ".join(_OLEO_REQUIRED)
            )
    if g["rebound_orifice_diameter_in"] is None:
        g["rebound_orifice_diameter_in"] = g["orifice_diameter_in"]
    swept = g["piston_area_in2"] * g["stroke_ft"] * 12.0
    if not g["air_volume_in3"] > swept:
        raise ConfigError(
            f"{where(source, section, 'air_volume_in3')} = {g['air_volume_in3']}: must exceed the "
            f"volume the piston sweeps over the stroke, piston_area_in2 x stroke_ft = {swept:.4g} "
            "in^3 (the air would be compressed to nothing before bottoming)"
        )
    tab = _both(g, source, section, "tyre_deflection_ft", "tyre_force_lb", "a tyre table")
    if tab[0] is not None:
        if g["tyre_stiffness_lb_ft"] is not None and "tyre_stiffness_lb_ft" in table:
            raise ConfigError(
                f"{where(source, section, 'tyre_stiffness_lb_ft')}: give a tyre "
                "stiffness or a table (tyre_deflection_ft, tyre_force_lb), not both"
            )
        g["tyre_stiffness_lb_ft"] = None
        _check_table(
            source, section, "tyre_deflection_ft", tab[0], "tyre_force_lb", tab[1], from_zero=True
        )
    elif g["tyre_stiffness_lb_ft"] is None:
        raise ConfigError(
            f"{where(source, section, 'tyre_stiffness_lb_ft')}: missing; an oleo "
            "gear needs a tyre: tyre_stiffness_lb_ft, or tyre_deflection_ft and "
            "tyre_force_lb"
        )
    pin = _both(g, source, section, "pin_stroke_ft", "pin_diameter_in", "a metering pin")
    if pin[0] is not None:
        _check_table(source, section, "pin_stroke_ft", pin[0], "pin_diameter_in", pin[1])
        if not max(pin[1]) < g["orifice_diameter_in"] or min(pin[1]) < 0:
            raise ConfigError(
                f"{where(source, section, 'pin_diameter_in')} = {pin[1]}: every pin diameter must "
                f"be >= 0 and below orifice_diameter_in = {g['orifice_diameter_in']} (the "
                "orifice would close)"
            )


def _both(g, source, section, xkey, ykey, what):
    """(g[xkey], g[ykey]), both given or both None, else a ConfigError naming the missing one."""
    x, y = g[xkey], g[ykey]
    if (x is None) != (y is None):
        raise ConfigError(
            f"{where(source, section, ykey if y is None else xkey)}: missing; "
            f"{what} needs both {xkey} and {ykey}"
        )
    return x, y


def _check_table(source, section, xkey, x, ykey, y, from_zero=False):
    if len(x) != len(y):
        raise ConfigError(
            f"{where(source, section, ykey)}: {len(y)} values for {len(x)} {xkey} points"
        )
    if any(b <= a for a, b in zip(x, x[1:])):
        raise ConfigError(f"{where(source, section, xkey)} = {x}: expected increasing values")
    if from_zero:
        if x[0] != 0 or y[0] != 0:
            raise ConfigError(
                f"{where(source, section, xkey)}: the table must start at "
                f"deflection 0 with force 0 (got {x[0]}, {y[0]})"
            )
        if any(b <= a for a, b in zip(y, y[1:])):
            raise ConfigError(f"{where(source, section, ykey)} = {y}: expected increasing forces")


def _oleo_gear(gears: dict, names, source) -> OleoGear:
    """The `OleoGear` of resolved oleo gear tables (tables padded to a common form)."""
    f = lambda v: jnp.asarray(v, dtype=float)
    arr = lambda key: f([gears[n][key] for n in names])
    tables = [gears[n]["tyre_deflection_ft"] for n in names]
    if any(t is not None for t in tables):
        lengths = {len(t) for t in tables if t is not None}
        if len(lengths) > 1:
            first = next(n for n in names if gears[n]["tyre_deflection_ft"] is not None)
            raise ConfigError(
                f"{where(source, f'gear.{first}', 'tyre_deflection_ft')}: every gear's tyre "
                f"table needs the same number of points (got {sorted(lengths)})"
            )
        k = lengths.pop()
        rows = []
        for n in names:
            g = gears[n]
            if g["tyre_deflection_ft"] is None:  # a linear tyre as a k-point table over 1 ft
                x = [i / (k - 1) for i in range(k)]
                rows.append((x, [g["tyre_stiffness_lb_ft"] * v for v in x]))
            else:
                rows.append((g["tyre_deflection_ft"], g["tyre_force_lb"]))
        tyre = TableTyre(
            f([r[0] for r in rows]), f([r[1] for r in rows]), arr("tyre_damping_lb_s_ft")
        )
    else:
        tyre = LinearTyre(arr("tyre_stiffness_lb_ft"), arr("tyre_damping_lb_s_ft"))
    pins = [gears[n]["pin_stroke_ft"] for n in names]
    pin_s = pin_d = None
    if any(p is not None for p in pins):
        lengths = {len(p) for p in pins if p is not None}
        if len(lengths) > 1:
            raise ConfigError(
                f"{source}: every gear's metering pin table (pin_stroke_ft) needs "
                "the same number of points"
            )
        k = lengths.pop()
        pin_s = f(
            [
                gears[n]["pin_stroke_ft"] or [gears[n]["stroke_ft"] * i / (k - 1) for i in range(k)]
                for n in names
            ]
        )
        pin_d = f([gears[n]["pin_diameter_in"] or [0.0] * k for n in names])
    kinds = {gears[n]["air_spring"] for n in names}
    if len(kinds) > 1:
        raise ConfigError(
            f"{source}: [gear.*] air_spring: every gear needs the same air spring "
            f"law, got {sorted(kinds)}"
        )
    return OleoGear(
        **{k: arr(k) for k in _OLEO_ARRAYS},
        tyre=tyre,
        pin_stroke_ft=pin_s,
        pin_diameter_in=pin_d,
        air_spring=kinds.pop(),
    )


def _deck(raw: dict, source: str) -> tuple[Deck, dict]:
    table = raw.get("deck", {})
    d = validate(table, DECK_SCHEMA, source, "deck")
    own = SPECTRAL_DECK_SCHEMA if d["model"] == "spectral" else _SINUSOIDAL_KEYS
    other = _SINUSOIDAL_KEYS if d["model"] == "spectral" else SPECTRAL_DECK_SCHEMA
    for key in other:
        if key in table and key not in own:
            raise ConfigError(
                f"{where(source, 'deck', key)}: not a key of a {d['model']} deck (model = "
                f"{d['model']!r})"
            )
    d = {k: v for k, v in d.items() if k not in other or k in own}
    if d["model"] == "spectral":
        return deck_from_config(d, config_seed(raw, source), source), d
    if d["model"] == "still":
        for axis, unit in _DECK_AXES:
            key = f"{axis}_amplitude_{unit}"
            if d[key] != 0:
                raise ConfigError(
                    f"{where(source, 'deck', key)} = {d[key]!r}: a still deck has no motion; "
                    'set model = "sinusoidal"'
                )
    return sinusoidal_deck_from_table(d), d


def sinusoidal_deck_from_table(d: dict, time_offset_s=None) -> Deck:
    """The `Deck` of a resolved sinusoidal table (`heave_amplitude_ft`, `*_period_s`,
    `*_phase_deg`, `pitch/roll_amplitude_deg`, spot offsets; angles from deg to rad).
    `time_offset_s` overrides the table's (which is then optional)."""
    rad = math.radians
    return Deck.sinusoidal(
        heave_amplitude_ft=d["heave_amplitude_ft"],
        heave_period_s=d["heave_period_s"],
        heave_phase_rad=rad(d["heave_phase_deg"]),
        pitch_amplitude_rad=rad(d["pitch_amplitude_deg"]),
        pitch_period_s=d["pitch_period_s"],
        pitch_phase_rad=rad(d["pitch_phase_deg"]),
        roll_amplitude_rad=rad(d["roll_amplitude_deg"]),
        roll_period_s=d["roll_period_s"],
        roll_phase_rad=rad(d["roll_phase_deg"]),
        touchdown_aft_ft=d["touchdown_aft_ft"],
        touchdown_starboard_ft=d["touchdown_starboard_ft"],
        time_offset_s=d["time_offset_s"] if time_offset_s is None else time_offset_s,
    )


def settings_from_config(raw: dict, source: str) -> tuple[SolverSettings, dict]:
    s = validate(raw.get("solver", {}), SOLVER_SCHEMA, source, "solver")
    if s["checkpoints"] is not None and s["checkpoints"] > s["max_steps"]:
        raise ConfigError(
            f"{where(source, 'solver', 'checkpoints')} = {s['checkpoints']}: "
            f"expected at most max_steps = {s['max_steps']} (more checkpoints "
            "than steps only cost memory)"
        )
    try:
        return SolverSettings(**s), s
    except ValueError as e:
        raise ConfigError(f"{source}: {e}") from None


MEMORY_LIMIT_BYTES = 8 * 2**30
"""Most memory (bytes) a config may ask one landing, or one chunk of cases, to hold (8 GiB)."""


def _gib(n_bytes: float) -> str:
    """A size in bytes as text (B, KiB, MiB or GiB)."""
    for unit, scale in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.3g} {unit}"
    return f"{n_bytes:.0f} B"


def landing_floats(
    settings: SolverSettings, n_gears: int, two_mass: bool, n_components: int, grid: bool = True
) -> dict[str, int]:
    """Floats one landing holds on the device, by the key that sets them (an estimate): the
    rows kept for peak finding, (max_steps + 1) x (t + 4 channels per gear, 6 for two-mass
    gear) per contact phase (max_contact_changes + 1 in exact mode); with `grid` (`simulate`),
    the state at n_output points per phase, and the trajectory, n_output x (t, state, load
    factor, 6 outputs per gear); the reverse-mode checkpoints, 8 states each (Tsit5's stages);
    the deck, 9 per component."""
    phases = settings.max_contact_changes + 1 if settings.contact == "exact" else 1
    state = 6 + (2 * n_gears if two_mass else 0)
    return {
        "max_steps": phases * (settings.max_steps + 1) * (1 + (6 if two_mass else 4) * n_gears),
        "n_output": settings.n_output * (phases * state + 2 + state + 6 * n_gears) if grid else 0,
        "checkpoints": 8 * state * (settings.checkpoints or 0),
        "n_components": 9 * n_components,
    }


def check_memory(
    floats: dict[str, int],
    n_cases: int,
    source: str,
    cases_at: tuple | None = None,
    values: dict | None = None,
    blame: tuple | None = None,
):
    """Refuse a config whose landings (`floats` per case, from `landing_floats`, times
    `n_cases`) would need more than `MEMORY_LIMIT_BYTES`. The error names the key that asks for
    the most (its value from `values`), or `blame` = (section, key, value); `cases_at` =
    (section, key, value) when it is the number of cases."""
    per_case = 8 * sum(floats.values())
    if per_case * n_cases <= MEMORY_LIMIT_BYTES:
        return
    if cases_at is not None and per_case * 8 <= MEMORY_LIMIT_BYTES:
        section, key, value = cases_at
        raise ConfigError(
            f"{where(source, section, key)} = {value}: {n_cases} cases x {_gib(per_case)} per "
            f"case would need ~{_gib(per_case * n_cases)} of memory, above the "
            f"{_gib(MEMORY_LIMIT_BYTES)} limit; use fewer cases"
        )
    term = max(floats, key=floats.get)  # the key that asks for the most
    section, key = ("deck" if term == "n_components" else "solver"), term
    at = where(source, section, key) + (f" = {values[key]}" if key in (values or {}) else "")
    if blame is not None:
        section, key, value = blame
        at = f"{where(source, section, key)} = {value}"
    cases = f"; {_gib(per_case * n_cases)} for {n_cases} cases" if n_cases > 1 else ""
    raise ConfigError(
        f"{at}: one landing would hold ~{_gib(per_case)} (of which {term}: {floats[term]:.3g} "
        f"floats of 8 bytes){cases}, above the {_gib(MEMORY_LIMIT_BYTES)} limit; lower {key}"
    )


def static_deflection_ft(aircraft: Aircraft) -> float:
    """A typical static deflection of the contact (ft): the weight over the sum of the contact
    stiffnesses (the gear's, or an oleo gear's tyres')."""
    gear = aircraft.gear
    k = gear.tyre.stiffness_scale_lb_ft() if gear.two_mass else gear.stiffness_lb_ft
    return float(aircraft.weight_lb) / float(jnp.sum(k))


def _check_contact_width(sim_settings, aircraft, strokes, source):
    """Refuse a smooth switch wider than half the static deflection or a tenth of a stroke."""
    width = sim_settings.contact_width_ft
    deflection = static_deflection_ft(aircraft)
    given = [s for s in strokes if s is not None]
    limit = min([0.5 * deflection] + [0.1 * s for s in given])
    if sim_settings.contact == "smooth" and width > limit:
        stroke = " and a tenth of the smallest stroke_ft" if given else ""
        stiffness = (
            "tyre_stiffness_lb_ft (or tyre table) sum"
            if aircraft.gear.two_mass
            else "stiffness_lb_ft sum"
        )
        raise ConfigError(
            f"{where(source, 'solver', 'contact_width_ft')} = {width!r}: expected at most "
            f"{limit:.3g} ft, half the static deflection ({deflection:.3g} ft: [aircraft] "
            f"weight_lb / the gears' {stiffness}){stroke}: the smooth switch's peak-load error "
            "grows as width^2 (1.7e-3 at 0.01 ft on the paper's gear, -48% at 100 ft)"
        )


def check_attitude(value_deg: float, kinematics: str, source: str, section: str, key: str):
    """Warn (`ConfigWarning`) of a touchdown pitch or roll beyond `SMALL_ANGLE_DEG` under the
    linear kinematics."""
    if kinematics == "linear" and abs(value_deg) > SMALL_ANGLE_DEG:
        import warnings

        warnings.warn(
            f"{where(source, section, key)} = {value_deg!r}: beyond the {SMALL_ANGLE_DEG:g} deg "
            "the small-angle (linear) kinematics can claim (its error is 1 - cos: 3.4% at 15 deg, "
            f"{100 * (1 - math.cos(math.radians(value_deg))):.2g}% here); set [solver] "
            'kinematics = "rigid"',
            ConfigWarning,
            stacklevel=3,
        )


def simulation_from_config(raw: dict, source: str = "<config>", sections=None) -> Simulation:
    """Validate the model sections of `raw` and build the pytrees.

    `sections`: the top-level sections allowed besides the model's (default: none more).
    """
    allowed = (
        TOP_LEVEL | set(SECTIONS) if sections is None else TOP_LEVEL | set(SECTIONS) | set(sections)
    )
    check_sections(raw, source, allowed)
    for key, spec in TOP_LEVEL_SCHEMA.items():
        if key in raw:
            check_value(spec, raw[key], source, None, key)
    aircraft, ac, gears = _aircraft(raw, source)
    td = validate(raw.get("touchdown", {}), TOUCHDOWN_SCHEMA, source, "touchdown")
    touchdown = Touchdown.from_degrees(
        td["sink_rate_ft_s"],
        td["pitch_deg"],
        td["roll_deg"],
        td["pitch_rate_deg_s"],
        td["roll_rate_deg_s"],
        td["gap_ft"],
    )
    deck, dk = _deck(raw, source)
    settings, sv = settings_from_config(raw, source)
    for key in ("pitch_deg", "roll_deg"):
        check_attitude(td[key], settings.kinematics, source, "touchdown", key)
    strokes = [g["stroke_ft"] for g in gears.values()]
    _check_contact_width(settings, aircraft, strokes, source)
    n_comp = dk["n_components"] if dk["model"] == "spectral" else 1
    check_memory(
        landing_floats(settings, aircraft.n_gears, aircraft.gear.two_mass, n_comp),
        1,
        source,
        values=dict(sv, n_components=n_comp),
    )
    resolved = {k: raw[k] for k in ("kind", "name", "description", "seed") if k in raw}
    resolved.update(aircraft=ac, gear=gears, touchdown=td, deck=dk, solver=sv)
    extra = {n: {"stroke_ft": g["stroke_ft"]} for n, g in gears.items()}
    return Simulation(aircraft, touchdown, deck, settings, resolved, extra)
