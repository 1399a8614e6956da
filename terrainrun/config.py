"""Validation of user-supplied settings: every error names the key, the value and what is allowed.

Used by the environment constructor (every keyword), the training YAML loader, the library's
options dataclasses and the CLIs, so a misspelled key or a non-physical value fails at once
instead of silently defaulting. ``check_number`` / ``check_integer`` / ``check_seed`` /
``check_options`` check one option (or several) named as the command line names it
(``--seconds``), before any work.
"""
from __future__ import annotations

import difflib
import math
import reprlib
from dataclasses import dataclass
from typing import Any, Callable

from terrainrun.common import is_finite_number

# The most characters of a value that an error message echoes (a value from a YAML file or the
# command line may be megabytes; the message stays one short line).
MAX_ECHO_CHARS = 200
# The most digits of an integer that a message writes out (beyond about 1.8e308 no float holds it).
_MAX_ECHO_DIGITS = 40
MAX_SEED = 2**31 - 1        # numpy seeds must stay < 2**32 after the commands add their offsets


def _integer_text(value: int) -> str:
    """An integer as written, or by its number of digits when it is longer than _MAX_ECHO_DIGITS."""
    if value.bit_length() <= 3.33 * _MAX_ECHO_DIGITS:
        return repr(value)
    if value.bit_length() <= 14_000:          # str() works up to Python's 4300-digit limit
        return f"{'-' if value < 0 else ''}<an integer of {len(str(abs(value)))} digits>"
    return f"{'-' if value < 0 else ''}<an integer of about {int(value.bit_length() * 0.30103) + 1} digits>"


class _Repr(reprlib.Repr):
    def repr_int(self, x, level):
        return _integer_text(x)


_REPR = _Repr()
_REPR.maxlevel, _REPR.maxdict, _REPR.maxlist, _REPR.maxtuple, _REPR.maxset = 3, 6, 8, 8, 8
_REPR.maxstring, _REPR.maxother = 80, 80


class ConfigError(ValueError):
    """A setting is unknown, of the wrong type, or out of its allowed range."""


def short_repr(value, limit: int = MAX_ECHO_CHARS) -> str:
    """A one-line repr of ``value`` of at most about ``limit`` characters, for error messages:
    containers are abbreviated without building their whole repr (an alias-expanded YAML list
    of millions of items costs no memory here), a longer text ends in ``... (N chars)``, an
    integer too long to print is described by its digit count."""
    if isinstance(value, int) and not isinstance(value, bool):
        return _integer_text(value)
    if isinstance(value, (str, bytes)):
        text = repr(value[:limit + 1])
        n = len(value)
    else:
        try:
            text = _REPR.repr(value)
        except Exception:  # noqa: BLE001  a repr that raises is still named
            text = f"<{type(value).__name__} object>"
        n = None
    text = " ".join(text.split())
    if len(text) > limit or (n is not None and n > limit):
        total = f" ({n} chars)" if n is not None else ""
        text = text[:limit] + "..." + total
    return text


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


def positive_int(hi: int | None = None, unit: str = "") -> Setting:
    """An integer >= 1 (and <= ``hi`` when given)."""
    if hi is None:
        return Setting(int, "an integer >= 1", lambda v: not isinstance(v, bool) and v >= 1)
    return int_in(1, hi, unit)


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


def _int_text(v: int) -> str:
    """``1000`` as it is, ``10**12`` as ``1e12``, ``2**20`` as ``1048576``."""
    digits = len(str(abs(v))) - 1
    return f"1e{digits}" if v >= 10**6 and v == 10**digits else str(v)


def int_in(lo: int, hi: int, unit: str = "") -> Setting:
    return Setting(int, f"an integer in [{_int_text(lo)}, {_int_text(hi)}]" + (f" {unit}" if unit else ""),
                   lambda v: not isinstance(v, bool) and lo <= v <= hi)


def check_settings(values: dict, schema: dict[str, Setting], where: str) -> dict:
    """Validate ``values`` against ``schema``; return them unchanged or raise ConfigError. Keys
    are text; a value is echoed at most ``MAX_ECHO_CHARS`` long; a check that cannot judge a
    value (e.g. an integer too large for a float) refuses it instead of raising."""
    if not isinstance(values, dict):
        raise ConfigError(f"{where}: has value {short_repr(values)} of type {type(values).__name__};"
                          f" allowed: a mapping with keys from {', '.join(sorted(schema))}")
    for key, value in values.items():
        if not isinstance(key, str):
            raise ConfigError(f"{where}: key {short_repr(key)} of type {type(key).__name__} (with value"
                              f" {short_repr(value)}) is not text; allowed keys: {', '.join(sorted(schema))}")
        if key not in schema:
            close = difflib.get_close_matches(key[:100], schema, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(f"{where}: unknown key {short_repr(key, 80)} with value {short_repr(value)}{hint};"
                              f" allowed keys: {', '.join(sorted(schema))}")
        s = schema[key]
        if value is None and s.type is type(None):
            continue
        types = s.type if isinstance(s.type, tuple) else (s.type,)
        if float in types and isinstance(value, int) and not isinstance(value, bool):
            pass
        elif not isinstance(value, types) or (isinstance(value, bool) and bool not in types):
            raise ConfigError(f"{where}: key {key!r} has value {short_repr(value)} of type"
                              f" {type(value).__name__}; allowed: {s.allowed}")
        try:
            ok = bool(s.check(value))
        except (TypeError, ValueError, OverflowError, ArithmeticError):
            ok = False
        if not ok:
            raise ConfigError(f"{where}: key {key!r} has value {short_repr(value)}; allowed: {s.allowed}")
    return values


# ---------------------------------------------------------------- options named by their flag
def check_number(flag: str, value, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False,
                 unit: str = "") -> float | None:
    """``value`` finite with lo <= value <= hi (lo < value if ``lo_open``, value < hi if
    ``hi_open``); None passes (a default)."""
    if value is None:
        return None
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) \
        and (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)
    if not ok:
        raise ConfigError(f"{flag} has value {value!r}; allowed: a finite number in {'(' if lo_open else '['}"
                          f"{lo:g}, {hi:g}{')' if hi_open else ']'}{' ' + unit if unit else ''}")
    return value


def check_integer(flag: str, value, lo: int, hi: int) -> int | None:
    """``value`` an integer (not a bool) in [lo, hi]; None passes (a default)."""
    if value is None:
        return None
    if not (isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi):
        raise ConfigError(f"{flag} has value {value!r}; allowed: an integer in [{lo}, {hi}]")
    return value


def check_seed(flag: str, value) -> int | None:
    return check_integer(flag, value, 0, MAX_SEED)


def check_options(options, spec: dict) -> None:
    """Check several attributes of ``options`` (an options dataclass or an argparse namespace) at
    once, each named by its flag (``seconds`` -> ``--seconds``):
    ``{"seconds": ("number", lo, hi, kw), "episodes": ("integer", lo, hi), "seed": ("seed",)}``."""
    for dest, (kind, *rest) in spec.items():
        flag = "--" + dest.replace("_", "-")
        value = getattr(options, dest)
        if kind == "seed":
            check_seed(flag, value)
        elif kind == "integer":
            check_integer(flag, value, *rest)
        else:
            lo, hi, *kw = rest
            check_number(flag, value, lo, hi, **(kw[0] if kw else {}))
