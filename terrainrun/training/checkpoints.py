"""Atomic checkpoints (model + VecNormalize statistics + timestep count) and safe loading.

Each checkpoint ``checkpoint_<N>`` is ``<tag>.zip`` (the model), ``<tag>_vecnormalize.pkl`` (when
observations are normalized) and ``<tag>.json`` (timesteps, wall clock, file names), each written
to a temp file and renamed; ``latest_checkpoint.json`` then points at the newest one. Resuming uses
the newest checkpoint whose files are complete, so a broken newest checkpoint falls back to an
older valid one instead of failing.

Each checkpoint's metadata records the sha256 of its model and statistics files (``sha256``),
written by the run that made them. Before anything in a checkpoint is unpickled, ``check_checkpoint``
checks the files' structure (a truncated or corrupt checkpoint is skipped, as above), reads them
with the restricted unpickler of ``training.safeload`` and compares their hashes: a complete file
whose hash differs, or a pickle naming code (``__reduce__``), is an ``IntegrityError`` that stops
the resume with one line naming the file; it is not skipped.

The errors, the file hashes and the write-then-rename writes are ``training.files``'s, which
``training.safeload`` uses too (it imports nothing from here).
"""
from __future__ import annotations

import hashlib
import json
import os
import pickle
import re
from pathlib import Path

from terrainrun.training.files import (
    CheckpointError,
    IntegrityError,
    atomic_write_bytes,
    atomic_write_json,
    sha256_file,
    tmp_name,
)

LATEST = "latest_checkpoint.json"
TAG = re.compile(r"^checkpoint_(\d+)\.zip$")
TEMP = re.compile(r"^\..+\.tmp\d+(\.zip|\.npz)?$")      # what files.atomic_write_* leave behind when killed


def file_hashes(*paths) -> dict[str, str]:
    """``{file name: sha256}`` of the given files (None entries skipped)."""
    return {Path(p).name: sha256_file(p) for p in paths if p is not None}


def verify_recorded(paths, recorded, record: Path) -> bool:
    """Compare each file of ``paths`` with its sha256 in ``recorded`` (``{file name: sha256}``,
    the ``sha256`` of ``record``, a JSON file its run wrote). True if every file is listed and
    matches; False if ``recorded`` is not a mapping (written before runs recorded hashes);
    IntegrityError naming the file if one differs or is not listed."""
    if not isinstance(recorded, dict):
        return False
    for p in paths:
        if p is None:
            continue
        p = Path(p)
        expected = recorded.get(p.name)
        if not isinstance(expected, str):
            raise IntegrityError(f"{str(p)!r} is not listed in the sha256 of {record} (it lists"
                                 f" {sorted(map(str, recorded))}): the file was not written with it; restore the"
                                 " run's files or use another checkpoint")
        actual = sha256_file(p)
        if actual != expected:
            raise IntegrityError(f"{str(p)!r} has sha256 {actual[:16]}..., {record} (written by the run) records"
                                 f" {expected[:16]}...: the file was changed after the run wrote it; nothing in it"
                                 " was loaded (restore the file, or use another checkpoint: ship --which another,"
                                 " or delete this one's files to resume from an older one)")
    return True


def no_hash_notice(record: Path, log=None) -> None:
    """One line, once per record and process, for run files written before hashes were recorded."""
    from terrainrun.common import notice_once

    notice_once("no-hash", record,
        f"terrainrun: notice: {record} records no sha256 of its files (written before runs recorded them): they"
        " are read as data only (no code in them runs), not checked for changes", log)


def atomic_save_model(model, path: Path) -> None:
    """``model.save`` to a temp zip, then rename: a crash leaves the previous file intact."""
    path = Path(path)
    tmp = tmp_name(path, ".zip")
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


def save_model_and_stats(model, vecnorm, model_path: Path, vn_path: Path | None) -> dict[str, str]:
    """``model.save`` to ``model_path`` and the pickled ``vecnorm`` (when not None) to ``vn_path``,
    each write-then-rename; returns ``{file name: sha256}`` of what was written, for the JSON
    record the run writes beside them (``sha256``: checkpoint metadata, best.json, status.json)."""
    atomic_save_model(model, model_path)
    hashes = {Path(model_path).name: sha256_file(model_path)}
    if vecnorm is not None:
        data = pickle.dumps(vecnorm)
        atomic_write_bytes(vn_path, data)
        hashes[Path(vn_path).name] = hashlib.sha256(data).hexdigest()
    return hashes


def save_checkpoint(model, vecnorm, directory: Path, tag: str, extra: dict | None = None) -> Path:
    """Write ``<tag>.zip``, ``<tag>_vecnormalize.pkl`` and ``<tag>.json`` (each write-then-rename),
    then point ``latest_checkpoint.json`` at them. A crash at any moment leaves the previous
    checkpoint valid. The metadata records the files' sha256 and ``extra`` (e.g. ``wall_clock_s``)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    zip_path = directory / f"{tag}.zip"
    vn_path = directory / f"{tag}_vecnormalize.pkl" if vecnorm is not None else None
    hashes = save_model_and_stats(model, vecnorm, zip_path, vn_path)
    meta = {"model": zip_path.name, "vecnormalize": vn_path.name if vn_path else None,
            "num_timesteps": int(model.num_timesteps), "sha256": hashes, **(extra or {})}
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


def checkpoint_record(meta: dict) -> Path:
    """The JSON file that records a checkpoint's hashes: its ``<tag>.json``."""
    return Path(meta["model"]).with_suffix(".json")


def check_checkpoint(meta: dict, need_vecnormalize: bool, log=None) -> None:
    """Raise CheckpointError unless the checkpoint's files are complete (resume skips it then), and
    IntegrityError if a complete file differs from the sha256 its metadata records or a pickle in
    it names code (resume stops then). The files are read only by the restricted unpickler here,
    so a resume that goes on to ``PPO.load`` them loads checked bytes."""
    from terrainrun.training.safeload import check_sb3_zip

    check_sb3_zip(meta["model"])
    files = [meta["model"]]
    if need_vecnormalize:
        if not meta.get("vecnormalize"):
            raise CheckpointError(f"checkpoint {meta['model']!r} has no VecNormalize statistics"
                                  " but the run normalizes observations")
        load_vecnormalize_stats(meta["vecnormalize"])
        files.append(meta["vecnormalize"])
    if not verify_recorded(files, meta.get("sha256"), checkpoint_record(meta)):
        no_hash_notice(checkpoint_record(meta), log)


def load_vecnormalize_stats(path: str | Path):
    """A VecNormalize object from ``path``, unpickled by the restricted unpickler of
    ``training.safeload`` (no code from the file runs: a pickle naming anything but the data
    types such a file holds is an IntegrityError; a truncated or corrupt one a CheckpointError)."""
    from terrainrun.training.safeload import load_vecnormalize

    return load_vecnormalize(path)
