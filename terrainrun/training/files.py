"""What ``training.checkpoints`` and ``training.safeload`` both need, below both of them: their
errors, the sha256 of a file, write-then-rename writes and the structural check of a model zip.

``CheckpointError``: a file is missing, truncated or corrupt (resume skips such a checkpoint);
``IntegrityError``: a complete file differs from the sha256 its run recorded, or a pickle in it
names code (never skipped or loaded). Each ``atomic_write_*`` writes a temp file beside the target
(``.<name>.tmp<pid>``, which ``checkpoints.remove_stale_temp_files`` removes when a killed writer
left it) and renames it over the target, so a crash leaves the previous file intact.
"""
from __future__ import annotations

import hashlib
import json
import os
import zipfile
from pathlib import Path


class CheckpointError(RuntimeError):
    """A checkpoint is missing, truncated or corrupt."""


class IntegrityError(RuntimeError):
    """A complete file differs from the sha256 its run recorded, or a pickle in it names code:
    never skipped or loaded (not a CheckpointError, which resume skips)."""


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def tmp_name(path: Path, suffix: str = "") -> Path:
    return path.with_name(f".{path.stem if suffix else path.name}.tmp{os.getpid()}{suffix}")


def atomic_write_bytes(path: Path, data: bytes) -> None:
    path = Path(path)
    tmp = tmp_name(path)
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def atomic_write_json(path: Path, obj) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=2) + "\n").encode())


def check_model_file(path: str | Path) -> None:
    """Raise CheckpointError unless ``path`` is a complete SB3 zip archive."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"model file {str(path)!r} does not exist")
    try:
        with zipfile.ZipFile(path) as zf:
            bad = zf.testzip()
            names = set(zf.namelist())
    except (zipfile.BadZipFile, OSError, EOFError) as err:
        raise CheckpointError(f"model file {str(path)!r} is truncated or corrupt: {err}") from err
    if bad is not None:
        raise CheckpointError(f"model file {str(path)!r} is corrupt (member {bad!r} fails its CRC)")
    if "data" not in names or "policy.pth" not in names:
        raise CheckpointError(f"model file {str(path)!r} is truncated or corrupt, or not a stable-baselines3"
                              f" model (members {sorted(names)})")
