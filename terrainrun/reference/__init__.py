"""The numbers of Li, Hsieh & Goldman (2012), J. Exp. Biol., in machine-readable form.

``li2012.json`` is copied verbatim from ``shared/reference``; its key names are the
names that reports and tests use. Units are SI unless a key says otherwise, and
``[mean, sd]`` pairs are used throughout.
"""
from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources


@lru_cache(maxsize=1)
def load_li2012() -> dict:
    """Return the paper's reference values (a fresh dict is not made: do not mutate)."""
    with resources.files(__package__).joinpath("li2012.json").open("r", encoding="utf-8") as fh:
        return json.load(fh)
