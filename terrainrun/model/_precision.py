"""Numbers as the model's MJCF text carried them.

The builder wrote the model as MJCF text, each number printed to a fixed count of significant
digits (7 for sizes, positions, masses and axes, fewer for some gains and ranges); the models saved
in tests/data/builder, and the env trajectories recorded from them (tests/data/trajectories), hold
those numbers. The ``mujoco.MjSpec`` builder sets each value rounded the same way, so that its
compiled model is that one. Dropping a rounding changes the model in the last printed digit: a
deliberate model change (regenerate both reference sets and say so in CHANGELOG.md).
"""
from __future__ import annotations


def sig(x: float, digits: int = 7) -> float:
    """``x`` rounded to ``digits`` significant digits (as ``f"{x:.{digits}g}"`` wrote it)."""
    return float(f"{float(x):.{digits}g}")


def sigs(xs, digits: int = 7) -> list[float]:
    """Each of ``xs`` rounded to ``digits`` significant digits."""
    return [sig(x, digits) for x in xs]
