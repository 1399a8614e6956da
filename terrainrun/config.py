"""Validation of user-supplied settings: every error names the key, the value and what is allowed.

Used by the environment constructor (every keyword), the training YAML loader and the CLIs,
so a misspelled key or a non-physical value fails at once instead of silently defaulting.
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass
from typing import Any, Callable

from terrainrun.common import is_finite_number


class ConfigError(ValueError):
    """A setting is unknown, of the wrong type, or out of its allowed range."""


@dataclass(frozen=True)
class Setting:
    type: type | tuple
    allowed: str                              # human-readable description of allowed values
    check: Callable[[Any], bool] = lambda v: True


def positive() -> Setting:
    return Setting((int, float), "a finite number > 0", lambda v: is_finite_number(v) and v > 0)


def non_negative() -> Setting:
    return Setting((int, float), "a finite number >= 0", lambda v: is_finite_number(v) and v >= 0)


def one_of(*choices) -> Setting:
    return Setting(str, "one of " + ", ".join(repr(c) for c in choices), lambda v: v in choices)


def boolean() -> Setting:
    return Setting(bool, "true or false")


def positive_int() -> Setting:
    return Setting(int, "an integer >= 1", lambda v: not isinstance(v, bool) and v >= 1)


def _interval(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def number_in(lo: float, hi: float, unit: str = "", *, lo_open: bool = False, hi_open: bool = False,
              optional: str | None = None) -> Setting:
    """A finite number in the interval (``lo_open`` / ``hi_open`` exclude the bound); with
    ``optional`` (what None means), None is allowed too."""
    def check(v) -> bool:
        if v is None:
            return optional is not None
        return (is_finite_number(v) and (lo < v if lo_open else lo <= v) and (v < hi if hi_open else v <= hi))
    text = f"a finite number in {_interval(lo, hi, lo_open, hi_open)}" + (f" {unit}" if unit else "")
    if optional is not None:
        return Setting((int, float, type(None)), f"None ({optional}) or {text}", check)
    return Setting((int, float), text, check)


def int_in(lo: int, hi: int, unit: str = "") -> Setting:
    return Setting(int, f"an integer in [{lo}, {hi}]" + (f" {unit}" if unit else ""),
                   lambda v: not isinstance(v, bool) and lo <= v <= hi)


def check_settings(values: dict, schema: dict[str, Setting], where: str) -> dict:
    """Validate ``values`` against ``schema``; return them unchanged or raise ConfigError."""
    for key, value in values.items():
        if key not in schema:
            close = difflib.get_close_matches(key, schema, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(f"{where}: unknown key {key!r} with value {value!r}{hint};"
                              f" allowed keys: {', '.join(sorted(schema))}")
        s = schema[key]
        if value is None and s.type is type(None):
            continue
        types = s.type if isinstance(s.type, tuple) else (s.type,)
        if float in types and isinstance(value, int) and not isinstance(value, bool):
            pass
        elif not isinstance(value, types) or (isinstance(value, bool) and bool not in types):
            raise ConfigError(f"{where}: key {key!r} has value {value!r} of type"
                              f" {type(value).__name__}; allowed: {s.allowed}")
        if not s.check(value):
            raise ConfigError(f"{where}: key {key!r} has value {value!r}; allowed: {s.allowed}")
    return values
