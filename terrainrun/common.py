"""Small helpers every package uses: the gravity constant, finite-number checks, a power law's
log-log slope, JSON cleaning and matplotlib figures (Agg, headless). One place, so that the
model, the reward, the validation and the analysis agree on g and write the same strict JSON.

matplotlib is imported inside ``new_figure`` / ``save_figure`` (about half a second): every
package imports this module, most never draw.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

# Standard gravity, m/s^2: the model's gravity (``model.builder``), body weight in the reward,
# the observation's foot forces and the validation rigs all use this one value.
GRAVITY_M_PER_S2 = 9.81


_FLOAT_MAX = 1.7976931348623157e308


def is_finite_number(v) -> bool:
    """True for a finite int or float; False for booleans (a bool is an int in Python, but
    ``True`` given for a number is a mistake), NaN, inf, strings, None and integers too large
    for a float (``10**400``: ``math.isfinite`` would raise OverflowError)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    if isinstance(v, int):
        return -_FLOAT_MAX <= v <= _FLOAT_MAX       # exact int/float comparison: never overflows
    return math.isfinite(v)


def finite_mean(values) -> float:
    """Mean of the finite entries of ``values`` (None, NaN and inf skipped); NaN if there are none."""
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    return float(np.mean(v)) if v else float("nan")


def loglog_slope(x, y) -> float:
    """Least-squares slope of log y against log x (the power of a power law); NaN for < 2 points."""
    if len(set(np.asarray(x, float).tolist())) < 2:
        return float("nan")
    return float(np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)[0])


def to_jsonable(obj):
    """Strict-JSON form of ``obj``: numpy scalars/arrays -> Python numbers/lists, NaN/inf -> None
    (JSON has no NaN), tuples -> lists, mapping keys -> str, objects with ``to_dict`` (e.g. a
    ``Morphology``) -> their mapping."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if hasattr(obj, "to_dict"):
        return to_jsonable(obj.to_dict())
    return obj


def new_figure(ncols: int = 1, width_in: float = 5.5, height_in: float = 4.0):
    """A figure with ``ncols`` axes in one row on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=(width_in * ncols, height_in), squeeze=False)
    return fig, axes[0]


def save_figure(fig, path: Path, dpi: int = 110) -> Path:
    """Lay out, write ``fig`` to ``path`` (directories created) and close it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


_NOTICED: set[tuple[str, str]] = set()


def notice_once(kind: str, path, line: str, log=None) -> bool:
    """Say ``line`` (to stderr, or through ``log``) once per (``kind``, resolved ``path``) and
    process; True when it was said now."""
    key = (kind, str(Path(path).resolve()))
    if key in _NOTICED:
        return False
    _NOTICED.add(key)
    (log or (lambda s: print(s, file=sys.stderr)))(line)
    return True
