"""Writing validation results: the public (JSON) part of a result and CSV of its raw series;
JSON cleaning and figures are ``terrainrun.common``'s."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from terrainrun.common import to_jsonable

SERIES_KEY = "series"   # raw time series of a result: {table: {column: array}}; not in --json


def public(result: dict) -> dict:
    """The result without its raw series (what ``--json`` prints), JSON-safe."""
    return to_jsonable({k: v for k, v in result.items() if k != SERIES_KEY})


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
