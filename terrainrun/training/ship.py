"""Shipping a run's model as an agent directory, as one transaction (``terrainrun evaluate --ship``).

:func:`ship` builds the candidate in a hidden directory beside the agent it replaces, checks its
files against the sha256 the run recorded and reads them as data only, hands it to a ``check``
(the command's evaluation, which may write the card there), and only then swaps it in with its
SHA256SUMS lines; a failure leaves the old agent and the manifest as they were.

``terrainrun.training.train`` (torch and stable-baselines3, seconds) is imported inside
:func:`ship`: the command line imports this module for ``check_which``.
``files.atomic_write_bytes`` is looked up on its module at each call (the tests replace it).
"""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import sys
import threading
from pathlib import Path

from terrainrun.training import files
from terrainrun.training.agents import load_agent, version_notice
from terrainrun.training.checkpoints import (
    checkpoint_candidates,
    checkpoint_record,
    file_hashes,
    load_vecnormalize_stats,
    no_hash_notice,
    verify_recorded,
)
from terrainrun.training.files import IntegrityError, sha256_file
from terrainrun.training.manifest import MANIFEST, manifest_text
from terrainrun.training.safeload import check_sb3_zip, load_state_dict, write_normalization


def check_which(which: str) -> None:
    """``--which``: best, final or checkpoint_<timesteps>."""
    if which not in ("best", "final") and not re.fullmatch(r"checkpoint_[0-9]+", str(which)):
        raise ValueError(f"--which has value {which!r}; allowed: best, final or checkpoint_<timesteps>")


def _shipped(run_dir: Path, which: str) -> tuple[Path, Path | None, Path, dict | None]:
    """(model, VecNormalize statistics or None) of ``which`` in ``run_dir`` (its best model, its
    final one or one of its checkpoints, ``checkpoint_<timesteps>``, as
    ``training.checkpoints.checkpoint_candidates`` finds them), the JSON record the run wrote
    beside them with their sha256 (best.json, status.json or the checkpoint's metadata), and those
    hashes (None where it records none)."""
    if which == "best":
        record = run_dir / "best" / "best.json"
        return run_dir / "best" / "best_model.zip", run_dir / "best" / "best_vecnormalize.pkl", record, \
            _read_hashes(record)
    if which == "final":
        record = run_dir / "status.json"
        return run_dir / "model.zip", run_dir / "vecnormalize.pkl", record, _read_hashes(record)
    check_which(which)
    candidates, _ = checkpoint_candidates(run_dir / "checkpoints")
    found = [c for c in candidates if Path(c["model"]).name == f"{which}.zip"]
    if not found:
        have = [Path(c["model"]).stem for c in sorted(candidates, key=lambda c: c["num_timesteps"])]
        raise FileNotFoundError(f"--which has value {which!r}: {str(run_dir / 'checkpoints' / which)!r}.zip does "
                                "not exist; the run's checkpoints: " + (", ".join(have) or "none"))
    meta = found[0]
    hashes = meta.get("sha256")
    return Path(meta["model"]), (Path(meta["vecnormalize"]) if meta["vecnormalize"] else None), \
        checkpoint_record(meta), (hashes if isinstance(hashes, dict) else None)


def _read_hashes(record: Path) -> dict | None:
    """``sha256`` of a JSON record of the run ({file name: hex}), or None if it has none."""
    try:
        hashes = json.loads(record.read_text()).get("sha256")
    except (OSError, ValueError, AttributeError):
        return None
    return hashes if isinstance(hashes, dict) else None


CARRIED = ("meta.json", "evaluations.csv", "status.json", "distill.json")   # -> training_<name>


def _stage(run_dir: Path, staged: Path, which: str, model: Path, vn: Path | None, normalize: bool) -> None:
    """The candidate agent's files in ``staged``: model, statistics (the run's pickle and its
    normalization.json), config and the training records. Nothing from the old agent (its card,
    its GIFs) is carried over."""
    staged.mkdir()
    shutil.copyfile(model, staged / "model.zip")
    if normalize:
        shutil.copyfile(vn, staged / "vecnormalize.pkl")
    shutil.copyfile(run_dir / "config.yaml", staged / "config.yaml")
    for extra in CARRIED:
        if (run_dir / extra).is_file():
            shutil.copyfile(run_dir / extra, staged / f"training_{extra}")
    (staged / "shipped.json").write_text(json.dumps({"run_dir": str(run_dir), "which": which,
                                                     "model": str(model)}, indent=2) + "\n")
    if normalize:
        write_normalization(staged)        # by the restricted unpickler: no code from the pickle runs


class _DeferredSignals:
    """SIGINT, SIGTERM and SIGHUP held back while the agent directories and the manifest are
    swapped (in the main thread), then delivered: an interrupt cannot land between two renames."""
    SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP")

    def __enter__(self):
        self.caught, self.saved = [], {}
        if threading.current_thread() is threading.main_thread():
            for name in self.SIGNALS:
                if hasattr(signal, name):
                    num = getattr(signal, name)
                    self.saved[num] = signal.signal(num, lambda n, frame: self.caught.append(n))
        return self

    def __exit__(self, *exc):
        for num, handler in self.saved.items():
            signal.signal(num, handler)
        for num in dict.fromkeys(self.caught):
            signal.raise_signal(num)          # what it would have done during the swap, now
        return False


def _swap_in(staged: Path, dest: Path) -> None:
    """Replace ``dest`` (if any) by ``staged`` and update ``<dest.parent>/SHA256SUMS`` with it: the
    old directory is renamed aside, the new one renamed in, the manifest rewritten (write-then-
    rename) and only then the old directory deleted (a symlinked agent directory: the link, not
    what it points at). A failure on the way puts the old directory and manifest back, deciding
    from what is on disk what to undo (run it inside ``_DeferredSignals``: no signal lands in it)."""
    manifest = dest.parent / MANIFEST
    text = manifest_text(dest.parent, {dest.name: staged})       # before anything moves: a bad manifest fails here
    old_text = manifest.read_bytes() if manifest.is_file() else None
    backup = dest.with_name(f".{dest.name}.old-{os.getpid()}")
    had_old = os.path.lexists(dest)
    if had_old and os.path.lexists(backup):
        _remove(backup)
    try:
        if had_old:
            os.rename(dest, backup)
        os.rename(staged, dest)
        files.atomic_write_bytes(manifest, text)
    except BaseException:
        if not os.path.lexists(staged) and os.path.lexists(dest):      # the new agent was moved in
            os.rename(dest, staged)
        if had_old and os.path.lexists(backup) and not os.path.lexists(dest):
            os.rename(backup, dest)
        if (manifest.read_bytes() if manifest.is_file() else None) != old_text:
            if old_text is None:
                manifest.unlink()
            else:
                files.atomic_write_bytes(manifest, old_text)
        raise
    if had_old:
        _remove(backup, dest.parent)


def _remove(path: Path, agents_dir: Path | None = None) -> None:
    """Delete the old agent ``path`` (a link: the link only); one line if it cannot be deleted."""
    try:
        if os.path.islink(path):
            os.unlink(path)
        else:
            shutil.rmtree(path)
    except OSError as err:
        if agents_dir is None:
            raise
        print(f"terrainrun evaluate: notice: shipped, but the replaced agent could not be deleted ({err}):"
              f" remove {str(path)!r} (a hidden directory in {agents_dir})", file=sys.stderr)


def ship(run_dir: Path, out: Path, which: str, check=None, log=None) -> Path:
    """Ship ``which`` of ``run_dir`` as ``<out>/<EnvName>/``, as one transaction: the candidate is
    built in a hidden directory beside the destination, its files checked against the sha256 the
    run recorded (a mismatch is an error; a run that recorded none gets a notice) and read without
    running code from them (``training.safeload``), loaded as an agent, and passed to
    ``check(staged_dir, agent, dest)`` (the CLI's evaluation, which may write the card there); only then
    does it replace the old agent directory, with every file beside it (card, GIFs) and its
    SHA256SUMS entries, at once. On any failure the old agent and the manifest are unchanged."""
    from terrainrun.training.train import read_run_config

    run_dir = Path(run_dir)
    env_id, cfg, _ = read_run_config(run_dir)
    model, vn, record, hashes = _shipped(run_dir, which)
    if cfg["normalize"] and vn is None:
        raise FileNotFoundError(f"{str(model)!r} has no VecNormalize statistics beside it, but the run normalizes")
    sources = (model, vn) if cfg["normalize"] else (model,)
    for src in sources:
        if not src.is_file():
            raise FileNotFoundError(f"{str(src)!r} does not exist (is the run finished? try --which)")
    dest = Path(out) / env_id.split("/")[-1]
    if dest.exists() and not dest.is_dir():
        raise FileExistsError(f"{str(dest)!r} exists and is not a directory; allowed: an agent directory to replace")
    if verify_recorded(sources, hashes, record):           # before anything is copied or unpickled
        checked = {src.name: hashes[src.name] for src in sources}     # each file matched its recorded hash
    else:
        no_hash_notice(record, log)
        checked = file_hashes(*sources)
    check_sb3_zip(model)                                   # read as data only: errors name the run's file
    load_state_dict(model)
    if cfg["normalize"]:
        load_vecnormalize_stats(vn)
    dest.parent.mkdir(parents=True, exist_ok=True)
    staged = dest.with_name(f".{dest.name}.ship-{os.getpid()}")
    swapped = False
    if staged.exists():
        shutil.rmtree(staged)
    try:
        _stage(run_dir, staged, which, model, vn, bool(cfg["normalize"]))
        for src, copy in zip(sources, ("model.zip", "vecnormalize.pkl")):   # the copies are the files checked
            if sha256_file(staged / copy) != checked[src.name]:
                raise IntegrityError(f"{str(src)!r} changed while it was shipped; nothing was shipped (try again"
                                     " once the run has stopped writing it)")
        agent = load_agent(staged, log=log, check_manifest=False)
        if check is not None:
            check(staged, agent, dest)
        with _DeferredSignals():               # a signal now is delivered once the swap is done
            _swap_in(staged, dest)
            swapped = True
    except BaseException:
        if swapped:                            # a signal held back during the swap, delivered now
            raise
        (log or (lambda s: print(s, file=sys.stderr)))(
            f"terrainrun evaluate: not shipped: {dest} and {dest.parent / 'SHA256SUMS'} are unchanged")
        raise
    finally:
        if staged.exists():
            shutil.rmtree(staged, ignore_errors=True)
    version_notice(dest, log)
    return dest
