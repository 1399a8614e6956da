"""Checks of physical parameter values. Each raises ``ValueError`` naming the parameter
(the CLI passes its option name, e.g. ``--length-cm``), the value and what is allowed."""
from __future__ import annotations

import math
from collections.abc import Iterable


def _number(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} has value {value!r}; allowed: a finite number")
    return float(value)


def positive(name: str, value, unit: str = "") -> float:
    """``value`` > 0 (a length, speed, area, mass, stiffness ...)."""
    v = _number(name, value)
    if not v > 0:
        raise ValueError(f"{name} has value {value!r}; allowed: a positive number{unit and ' (' + unit + ')'}")
    return v


def nonnegative(name: str, value, unit: str = "") -> float:
    v = _number(name, value)
    if v < 0:
        raise ValueError(f"{name} has value {value!r}; allowed: a number >= 0{unit and ' (' + unit + ')'}")
    return v


def open_interval(name: str, value, lo: float, hi: float, what: str = "") -> float:
    """lo < value < hi."""
    v = _number(name, value)
    if not lo < v < hi:
        raise ValueError(f"{name} has value {value!r}; allowed: {lo:g} < value < {hi:g}{what and ' ' + what}")
    return v


def count(name: str, value, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{name} has value {value!r}; allowed: an integer >= {minimum}")
    return value


def positive_list(name: str, values: Iterable, unit: str = "") -> tuple[float, ...]:
    """A non-empty list of positive numbers."""
    vals = tuple(values) if not isinstance(values, (int, float)) else (values,)
    if not vals:
        raise ValueError(f"{name} has no value; allowed: one or more positive numbers")
    return tuple(positive(name, v, unit) for v in vals)
