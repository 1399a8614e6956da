"""Atomic checkpoints (model + VecNormalize statistics + timestep count) and safe loading.

Each checkpoint ``checkpoint_<N>`` is ``<tag>.zip`` (the model), ``<tag>_vecnormalize.pkl`` (when
observations are normalized) and ``<tag>.json`` (timesteps, wall clock, file names), each written
to a temp file and renamed; ``latest_checkpoint.json`` then points at the newest one. Resuming uses
the newest checkpoint whose files are complete, so a broken newest checkpoint falls back to an
older valid one instead of failing.
"""
from __future__ import annotations

import json
import os
import pickle
import re
import zipfile
from pathlib import Path

LATEST = "latest_checkpoint.json"
TAG = re.compile(r"^checkpoint_(\d+)\.zip$")
TEMP = re.compile(r"^\..+\.tmp\d+(\.zip|\.npz)?$")      # what _atomic_write_* leave behind when killed


class CheckpointError(RuntimeError):
    """A checkpoint is missing, truncated or corrupt."""


def _tmp_name(path: Path, suffix: str = "") -> Path:
    return path.with_name(f".{path.stem if suffix else path.name}.tmp{os.getpid()}{suffix}")


def atomic_write_bytes(path: Path, data: bytes) -> None:
    path = Path(path)
    tmp = _tmp_name(path)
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


def atomic_save_model(model, path: Path) -> None:
    """``model.save`` to a temp zip, then rename: a crash leaves the previous file intact."""
    path = Path(path)
    tmp = _tmp_name(path, ".zip")
    try:
        model.save(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def remove_stale_temp_files(directory: Path) -> list[Path]:
    """Delete temp files that a killed writer left in ``directory`` (call only while holding the
    run's lock, so no live writer owns them); returns what was removed."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    stale = [p for p in directory.iterdir() if p.is_file() and TEMP.match(p.name)]
    for p in stale:
        p.unlink(missing_ok=True)
    return stale


def save_checkpoint(model, vecnorm, directory: Path, tag: str, extra: dict | None = None) -> Path:
    """Write ``<tag>.zip``, ``<tag>_vecnormalize.pkl`` and ``<tag>.json`` (each write-then-rename),
    then point ``latest_checkpoint.json`` at them. A crash at any moment leaves the previous
    checkpoint valid. ``extra`` (e.g. ``wall_clock_s``) is recorded in the metadata."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    zip_path = directory / f"{tag}.zip"
    atomic_save_model(model, zip_path)
    vn_path = None
    if vecnorm is not None:
        vn_path = directory / f"{tag}_vecnormalize.pkl"
        atomic_write_bytes(vn_path, pickle.dumps(vecnorm))
    meta = {"model": zip_path.name, "vecnormalize": vn_path.name if vn_path else None,
            "num_timesteps": int(model.num_timesteps), **(extra or {})}
    atomic_write_json(directory / f"{tag}.json", meta)
    atomic_write_json(directory / LATEST, meta)
    return zip_path


def _read_meta(path: Path) -> dict:
    try:
        meta = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise CheckpointError(f"{path} is corrupt: {err}") from err
    if not isinstance(meta, dict) or not isinstance(meta.get("model"), str) \
            or not isinstance(meta.get("num_timesteps"), int):
        raise CheckpointError(f"{path} is corrupt: expected {{'model': file, 'num_timesteps': int, ...}},"
                              f" got {meta!r}")
    return meta


def _resolved(directory: Path, meta: dict) -> dict:
    meta = dict(meta)
    meta["model"] = str(Path(directory) / Path(meta["model"]).name)
    if meta.get("vecnormalize"):
        meta["vecnormalize"] = str(Path(directory) / Path(meta["vecnormalize"]).name)
    return meta


def latest_checkpoint(directory: Path) -> dict:
    """The checkpoint ``latest_checkpoint.json`` points at (paths resolved), or CheckpointError."""
    path = Path(directory) / LATEST
    if not path.is_file():
        raise CheckpointError(f"no checkpoint in {str(directory)!r} ({LATEST} missing)")
    return _resolved(directory, _read_meta(path))


def _meta_for_zip(directory: Path, zip_path: Path) -> dict:
    """Metadata of one checkpoint zip: its own ``<tag>.json``, else inferred from the file names."""
    side = zip_path.with_suffix(".json")
    if side.is_file():
        try:
            return _resolved(directory, _read_meta(side))
        except CheckpointError:
            pass
    vn = zip_path.with_name(f"{zip_path.stem}_vecnormalize.pkl")
    return {"model": str(zip_path), "vecnormalize": str(vn) if vn.is_file() else None,
            "num_timesteps": int(TAG.match(zip_path.name).group(1))}


def checkpoint_candidates(directory: Path) -> tuple[list[dict], list[str]]:
    """Checkpoints newest first (the pointer's target, then every ``checkpoint_<N>.zip`` by N), and
    the reasons the pointer itself could not be used."""
    directory = Path(directory)
    problems, out, seen = [], [], set()
    try:
        meta = latest_checkpoint(directory)
        out.append(meta)
        seen.add(Path(meta["model"]).name)
    except CheckpointError as err:
        problems.append(str(err))
    zips = [p for p in directory.glob("checkpoint_*.zip") if TAG.match(p.name)] if directory.is_dir() else []
    for z in sorted(zips, key=lambda p: int(TAG.match(p.name).group(1)), reverse=True):
        if z.name not in seen:
            out.append(_meta_for_zip(directory, z))
    return out, problems


def check_checkpoint(meta: dict, need_vecnormalize: bool) -> None:
    """Raise CheckpointError unless the checkpoint's files are complete."""
    check_model_file(meta["model"])
    if need_vecnormalize:
        if not meta.get("vecnormalize"):
            raise CheckpointError(f"checkpoint {meta['model']!r} has no VecNormalize statistics"
                                  " but the run normalizes observations")
        load_vecnormalize_stats(meta["vecnormalize"])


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


def load_vecnormalize_stats(path: str | Path):
    """Unpickle a VecNormalize object (this runs code from the file: load trusted files only)."""
    from stable_baselines3.common.vec_env import VecNormalize

    path = Path(path)
    if path.is_dir():
        raise CheckpointError(f"VecNormalize statistics {str(path)!r} is a directory, not a file")
    try:
        with open(path, "rb") as fh:
            obj = pickle.load(fh)
    except FileNotFoundError as err:
        raise CheckpointError(f"VecNormalize statistics {str(path)!r} do not exist") from err
    except Exception as err:  # noqa: BLE001  any unpickling failure is a corrupt file
        raise CheckpointError(f"VecNormalize statistics {str(path)!r} are truncated or corrupt:"
                              f" {type(err).__name__}: {err}") from err
    if not isinstance(obj, VecNormalize):
        raise CheckpointError(f"VecNormalize statistics {str(path)!r} hold a {type(obj).__name__},"
                              " not a stable_baselines3 VecNormalize")
    return obj
