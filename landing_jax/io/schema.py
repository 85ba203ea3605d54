"""Validating TOML tables against a schema, with messages that name the file, key and expectation.

Configs are read once, at the edge (CLI, experiment runner); nothing here is traced.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Callable
from typing import Any


class ConfigError(ValueError):
    """A configuration mistake; the message names the file, the key and what was expected."""


class ConfigWarning(UserWarning):
    """A config value that runs but that the model cannot vouch for; the message names the key
    and says why."""


_NUMBER = "number"
MAX_SEED = 2**32 - 1
"""Largest seed: JAX keeps 32 bits of a seed when float64 is off, so larger seeds would give
the same keys as smaller ones there."""
MAX_INT = 2**63 - 1
"""Largest integer any key takes (int64; XLA and NumPy take no more)."""


@dataclasses.dataclass(frozen=True)
class Key:
    """One config key: its type (`"number"`, `int`, `str`, `bool`, `list`), default, and an
    optional check with the words for what it expects."""

    kind: Any
    default: Any = None
    check: Callable[[Any], bool] | None = None
    expected: str = ""
    required: bool = False
    why: str = ""  # the reason for the check's limits, added to the error message


def is_number(x) -> bool:
    """True for an int or a float, not a bool (TOML's true/false are no numbers)."""
    return isinstance(x, int | float) and not isinstance(x, bool)


def is_finite_number(x) -> bool:
    """True for a number (`is_number`) that is neither NaN nor +-inf: the one test of a config
    number, whether a key's value, a list's entry or a range's endpoint."""
    return is_number(x) and math.isfinite(x)


def is_range(v) -> bool:
    """True for a list [lo, hi] of two finite numbers with lo <= hi."""
    return isinstance(v, list) and len(v) == 2 and all(map(is_finite_number, v)) and v[0] <= v[1]


def number(default=None, check=None, expected="a number", required=False, why="") -> Key:
    return Key(_NUMBER, default, check, expected, required, why)


def positive(default=None, unit="", required=False) -> Key:
    return number(default, lambda v: v > 0, f"a positive number{unit}", required)


def non_negative(default=None, unit="") -> Key:
    return number(default, lambda v: v >= 0, f"a number >= 0{unit}")


def choice(default, options) -> Key:
    return Key(str, default, lambda v: v in options, "one of " + ", ".join(map(repr, options)))


MIN_PERIOD_S = 1.0
"""Shortest period (s) of any deck or sea motion a config may give."""


def period(default=None, unit="") -> Key:
    """A period of ship or sea motion (s), at least `MIN_PERIOD_S`."""
    why = (
        "ships heave, pitch and roll with periods of 3-30 s; a shorter period is not ship "
        "motion, and near the solver's step the deck moves through the gear within one step "
        "(a 1e-6 s period let the aircraft tunnel through it)"
    )
    return number(
        default, lambda v: v >= MIN_PERIOD_S, f"a period >= {MIN_PERIOD_S:g} s{unit}", why=why
    )


def seed(default=None, what="", required=False) -> Key:
    """An integer seed in [0, MAX_SEED]."""
    return Key(
        int,
        default,
        lambda v: 0 <= v <= MAX_SEED,
        f"an integer seed in [0, 2**32 - 1 = {MAX_SEED}]{what}",
        required,
    )


def bounded(default, lo, hi, unit="", why="", lo_open=False) -> Key:
    """A number in [lo, hi] (or (lo, hi] with `lo_open`), `why` saying where the limits come
    from."""
    ok = (lambda v: lo < v <= hi) if lo_open else (lambda v: lo <= v <= hi)
    return number(
        default, ok, f"a number in {'(' if lo_open else '['}{lo:g}, {hi:g}]{unit}", why=why
    )


def _type_ok(kind, value) -> bool:
    if kind == _NUMBER:
        return is_number(value)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, kind)


def _type_words(kind) -> str:
    return {
        _NUMBER: "a number",
        int: "an integer",
        str: "a string",
        bool: "true or false",
        list: "a list",
        dict: "a table",
    }.get(kind, str(kind))


def where(source: str, section: str | None, key: str | None = None) -> str:
    """`source: [section] key`; a top-level key (section None) is `source: key`."""
    if not section:
        return f"{source}: {key}" if key else source
    return f"{source}: [{section}]" + (f" {key}" if key else "")


def unknown_key_error(source, section, key, known) -> ConfigError:
    near = difflib.get_close_matches(key, list(known), n=1)
    hint = f" (did you mean {near[0]!r}?)" if near else ""
    return ConfigError(
        f"{where(source, section)}: unknown key {key!r}{hint}; "
        f"known keys: {', '.join(sorted(known))}"
    )


def _show(value) -> str:
    """repr of a value, cut to 80 characters (configs may hold anything)."""
    try:
        r = repr(value)
    except RecursionError:
        return "<a value nested too deeply>"
    return r if len(r) <= 80 else r[:60] + f"... ({len(r)} characters)"


def check_value(spec: Key, value: Any, source: str, section: str, key: str):
    """`value` checked against `spec` (type, finiteness, range); returns it (numbers as float).
    The one rule for a key, whether it comes as a scalar or as a range endpoint."""
    at = where(source, section, key)
    if not _type_ok(spec.kind, value):
        hint = ""
        if spec.kind is int and isinstance(value, float) and value.is_integer():
            hint = f"; TOML reads {value!r} as a float: write it as an integer (1_000_000)"
        raise ConfigError(
            f"{at} = {_show(value)}: expected {_type_words(spec.kind)}"
            + (f" ({spec.expected})" if spec.expected else "")
            + hint
        )
    if spec.kind == _NUMBER:
        if not is_finite_number(value):
            raise ConfigError(f"{at} = {_show(value)}: expected a finite number")
        value = float(value)
    if spec.kind is int and not -MAX_INT - 1 <= value <= MAX_INT:
        raise ConfigError(
            f"{at} = {_show(value)}: expected {spec.expected or 'an integer'}; "
            "larger than any 64-bit integer"
        )
    if spec.check is not None and not spec.check(value):
        why = f": {spec.why}" if spec.why else ""
        raise ConfigError(f"{at} = {_show(value)}: expected {spec.expected}{why}")
    return value


def validate(table: Any, schema: dict[str, Key], source: str, section: str) -> dict:
    """Check `table` against `schema`; return a new dict with defaults filled in."""
    if not isinstance(table, dict):
        raise ConfigError(f"{where(source, section)}: expected a table, got {_show(table)}")
    for key in table:
        if key not in schema:
            raise unknown_key_error(source, section, key, schema)
    out = {}
    for key, spec in schema.items():
        if key not in table:
            if spec.required:
                raise ConfigError(
                    f"{where(source, section, key)}: missing; "
                    f"expected {spec.expected or _type_words(spec.kind)}"
                )
            out[key] = spec.default
            continue
        out[key] = check_value(spec, table[key], source, section, key)
    return out
