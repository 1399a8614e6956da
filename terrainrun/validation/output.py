"""Writing validation results: the public (JSON) part of a result, its console text and CSV of its
raw series; JSON cleaning and figures are ``terrainrun.common``'s."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from terrainrun.common import to_jsonable

SERIES_KEY = "series"   # raw time series of a result: {table: {column: array}}; not in --json


def public(result: dict) -> dict:
    """The result without its raw series (what ``--json`` prints), JSON-safe."""
    return to_jsonable({k: v for k, v in result.items() if k != SERIES_KEY})


def public_lines(doc: dict) -> list[str]:
    """The console text of a public result (``terrainrun validate <experiment>``): one line per
    scalar, then a table per list of records (its scalar columns, at least 11 wide)."""
    lines = [f"{k:42s} {_num(v)}" for k, v in doc.items() if not isinstance(v, (list, dict))]
    for k, v in doc.items():
        if isinstance(v, list) and v and isinstance(v[0], dict):
            lines += ["", f"{k}:"]
            keys = [c for c in v[0] if not isinstance(v[0][c], (list, dict))]
            width = {c: max(len(c), 11) for c in keys}
            lines.append("  ".join(f"{c:>{width[c]}s}" for c in keys))
            lines += ["  ".join(f"{_num(item[c]):>{width[c]}s}" for c in keys) for item in v]
    return lines


def _num(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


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
