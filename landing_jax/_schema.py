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


_NUMBER = "number"


@dataclasses.dataclass(frozen=True)
class Key:
    """One config key: its type (`"number"`, `int`, `str`, `bool`, `list`), default, and an
    optional check with the words for what it expects."""

    kind: Any
    default: Any = None
    check: Callable[[Any], bool] | None = None
    expected: str = ""
    required: bool = False


def number(default=None, check=None, expected="a number", required=False) -> Key:
    return Key(_NUMBER, default, check, expected, required)


def positive(default=None, unit="", required=False) -> Key:
    return number(default, lambda v: v > 0, f"a positive number{unit}", required)


def non_negative(default=None, unit="") -> Key:
    return number(default, lambda v: v >= 0, f"a number >= 0{unit}")


def choice(default, options) -> Key:
    return Key(str, default, lambda v: v in options, "one of " + ", ".join(map(repr, options)))


def _type_ok(kind, value) -> bool:
    if kind == _NUMBER:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, kind)


def _type_words(kind) -> str:
    return {_NUMBER: "a number", int: "an integer", str: "a string", bool: "true or false",
            list: "a list", dict: "a table"}.get(kind, str(kind))  # fmt: skip


def where(source: str, section: str, key: str | None = None) -> str:
    return f"{source}: [{section}]" + (f" {key}" if key else "")


def unknown_key_error(source, section, key, known) -> ConfigError:
    near = difflib.get_close_matches(key, list(known), n=1)
    hint = f" (did you mean {near[0]!r}?)" if near else ""
    return ConfigError(
        f"{where(source, section)}: unknown key {key!r}{hint}; known keys: {', '.join(sorted(known))}"
    )


def validate(table: Any, schema: dict[str, Key], source: str, section: str) -> dict:
    """Check `table` against `schema`; return a new dict with defaults filled in."""
    if not isinstance(table, dict):
        raise ConfigError(f"{where(source, section)}: expected a table, got {table!r}")
    for key in table:
        if key not in schema:
            raise unknown_key_error(source, section, key, schema)
    out = {}
    for key, spec in schema.items():
        if key not in table:
            if spec.required:
                raise ConfigError(f"{where(source, section, key)}: missing; expected {spec.expected or _type_words(spec.kind)}")
            out[key] = spec.default
            continue
        value = table[key]
        if not _type_ok(spec.kind, value):
            raise ConfigError(
                f"{where(source, section, key)} = {value!r}: expected {_type_words(spec.kind)}"
                + (f" ({spec.expected})" if spec.expected else "")
            )
        if spec.kind == _NUMBER:
            if not math.isfinite(value):
                raise ConfigError(f"{where(source, section, key)} = {value!r}: expected a finite number")
            value = float(value)
        if spec.check is not None and not spec.check(value):
            raise ConfigError(f"{where(source, section, key)} = {value!r}: expected {spec.expected}")
        out[key] = value
    return out
