"""Writing validation results: JSON-safe conversion, CSV of the raw series, PNG plots (Agg)."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

SERIES_KEY = "series"   # raw time series of a result: {table: {column: array}}; not in --json


def public(result: dict) -> dict:
    """The result without its raw series (what ``--json`` prints), JSON-safe."""
    return to_jsonable({k: v for k, v in result.items() if k != SERIES_KEY})


def to_jsonable(obj):
    """numpy scalars/arrays -> Python floats/lists; NaN/inf -> None (strict JSON)."""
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
    return obj


def write_series_csv(name: str, result: dict, out_dir: Path) -> list[Path]:
    """One CSV per table of ``result['series']``: ``<name>.csv`` (or ``<name>_<table>.csv``)."""
    tables = result.get(SERIES_KEY) or {}
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for table, cols in tables.items():
        path = out_dir / (f"{name}.csv" if len(tables) == 1 else f"{name}_{table}.csv")
        keys = list(cols)
        n = len(next(iter(cols.values()))) if cols else 0
        with path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(keys)
            for i in range(n):
                w.writerow([_cell(cols[k][i]) for k in keys])
        paths.append(path)
    return paths


def _cell(v):
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return v


def new_figure(ncols: int = 1, width_in: float = 5.5, height_in: float = 4.0):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=(width_in * ncols, height_in), squeeze=False)
    return fig, axes[0]


def save_figure(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
