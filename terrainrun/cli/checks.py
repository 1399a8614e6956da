"""Range checks for numeric command-line options: finite, in a stated range, checked before any
work; each error names the flag, the value and what is allowed (a ConfigError: exit status 2)."""
from __future__ import annotations

import math

from terrainrun.config import ConfigError

MAX_SEED = 2**31 - 1        # numpy seeds must stay < 2**32 after the commands add their offsets


def number(flag: str, value, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False,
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


def integer(flag: str, value, lo: int, hi: int) -> int | None:
    if value is None:
        return None
    if not (isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi):
        raise ConfigError(f"{flag} has value {value!r}; allowed: an integer in [{lo}, {hi}]")
    return value


def seed(flag: str, value) -> int | None:
    return integer(flag, value, 0, MAX_SEED)


def numbers(args, spec: dict) -> None:
    """Check several options of ``args`` at once: ``{"seconds": ("number", lo, hi, kw), "seed": ("seed",)}``."""
    for dest, (kind, *rest) in spec.items():
        flag = "--" + dest.replace("_", "-")
        value = getattr(args, dest)
        if kind == "seed":
            seed(flag, value)
        elif kind == "integer":
            integer(flag, value, *rest)
        else:
            lo, hi, *kw = rest
            number(flag, value, lo, hi, **(kw[0] if kw else {}))
