"""Atomic checkpoints (model + VecNormalize statistics + timestep count) and safe loading."""
from __future__ import annotations

import json
import os
import pickle
import zipfile
from pathlib import Path

LATEST = "latest_checkpoint.json"


class CheckpointError(RuntimeError):
    """A checkpoint is missing, truncated or corrupt."""


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def save_checkpoint(model, vecnorm, directory: Path, tag: str) -> Path:
    """Write ``<tag>.zip`` and ``<tag>_vecnormalize.pkl`` (each write-then-rename), then point
    ``latest_checkpoint.json`` at them. A crash at any moment leaves the previous checkpoint valid."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    zip_path = directory / f"{tag}.zip"
    tmp_zip = directory / f".{tag}.tmp{os.getpid()}.zip"
    model.save(tmp_zip)
    os.replace(tmp_zip, zip_path)
    vn_path = None
    if vecnorm is not None:
        vn_path = directory / f"{tag}_vecnormalize.pkl"
        _atomic_write_bytes(vn_path, pickle.dumps(vecnorm))
    meta = {"model": zip_path.name, "vecnormalize": vn_path.name if vn_path else None,
            "num_timesteps": int(model.num_timesteps)}
    _atomic_write_bytes(directory / LATEST, json.dumps(meta, indent=2).encode())
    return zip_path


def latest_checkpoint(directory: Path) -> dict:
    path = Path(directory) / LATEST
    if not path.is_file():
        raise CheckpointError(f"no checkpoint in {str(directory)!r} ({LATEST} missing)")
    try:
        meta = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise CheckpointError(f"{path} is corrupt: {err}") from err
    meta["model"] = str(Path(directory) / meta["model"])
    if meta.get("vecnormalize"):
        meta["vecnormalize"] = str(Path(directory) / meta["vecnormalize"])
    return meta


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
        raise CheckpointError(f"model file {str(path)!r} is truncated or corrupt, or not a stable-baselines3 model (members {sorted(names)})")


def load_vecnormalize_stats(path: str | Path):
    try:
        with open(path, "rb") as fh:
            return pickle.load(fh)
    except FileNotFoundError as err:
        raise CheckpointError(f"VecNormalize statistics {str(path)!r} do not exist") from err
    except (pickle.UnpicklingError, EOFError, AttributeError, ValueError) as err:
        raise CheckpointError(f"VecNormalize statistics {str(path)!r} are truncated or corrupt: {err}") from err
