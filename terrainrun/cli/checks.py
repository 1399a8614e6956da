"""Range checks for numeric command-line options: finite, in a stated range, checked before any
work; each error names the flag, the value and what is allowed (a ConfigError: exit status 2).

The checks are :mod:`terrainrun.config`'s (``check_number``, ...: the library's options
dataclasses use them too); here under the names the commands use, and ``options_from_args``,
which builds a command's options dataclass from its parsed arguments.
"""
from __future__ import annotations

import dataclasses

from terrainrun.config import MAX_SEED
from terrainrun.config import check_integer as integer
from terrainrun.config import check_number as number
from terrainrun.config import check_options as numbers
from terrainrun.config import check_seed as seed

__all__ = ["MAX_SEED", "integer", "number", "numbers", "options_from_args", "seed"]


def options_from_args(cls, args, **given):
    """An options dataclass ``cls`` from the argparse namespace ``args``: each field from the
    attribute of the same name (``given`` overrides); constructing it validates it."""
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(cls) if f.init and hasattr(args, f.name)}
    return cls(**{**values, **given})
