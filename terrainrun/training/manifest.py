"""sha256 manifest of shipped agents (``agents/SHA256SUMS``, the ``sha256sum`` format).

SB3's agent files are pickles: ``model.zip`` holds cloudpickled fields that stable-baselines3
unpickles on load, and ``vecnormalize.pkl`` is a pickle, so loading an agent with plain SB3 can run
code from its files (as SB3 documents for ``load``). terrainrun reads them without running code
(``training.safeload``: the policy weights with ``torch.load(weights_only=True)``, the statistics
from ``normalization.json``, any pickle by an unpickler that allows only data types). The
manifest lists the sha256 of each shipped agent's files. ``load_agent`` checks an agent against
the manifest in its parent directory before it reads anything else: a listed file whose hash
differs is an error (corrupted, or changed after shipping); an agent the manifest does not cover
loads with a one-line notice. The manifest detects changed files; it is not a signature:
whoever can write the agent directory can write its manifest too.

``terrainrun manifest agents/`` (or ``write_manifest``) regenerates it; ``evaluate --ship``
replaces the shipped agent's entries together with its directory.
"""
from __future__ import annotations

import re
from pathlib import Path

from terrainrun.common import notice_once
from terrainrun.training.files import CheckpointError, atomic_write_bytes, sha256_file

MANIFEST = "SHA256SUMS"
NORMALIZATION = "normalization.json"
COVERED = ("config.yaml", "model.zip", "vecnormalize.pkl", NORMALIZATION)   # what load_agent reads
PICKLES = ("model.zip", "vecnormalize.pkl")
_LINE = re.compile(r"^([0-9a-f]{64}) [ *](\S.*)$")


def read_manifest(path: Path) -> dict[str, str]:
    """``{"<agent>/<file>": sha256}``; a malformed line is an error naming the line."""
    out = {}
    for k, line in enumerate(Path(path).read_text().splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        m = _LINE.match(line)
        if not m:
            raise CheckpointError(f"{path}:{k}: malformed line {line!r}; allowed: '<sha256 hex>  <agent>/<file>'")
        out[m.group(2)] = m.group(1)
    return out


def _agent_entries(agent_dir: Path, name: str | None = None) -> dict[str, str]:
    """``{"<name>/<file>": sha256}`` of the covered files of ``agent_dir`` (``name``: its name in
    the manifest, by default its own)."""
    name = name or agent_dir.name
    return {f"{name}/{f}": sha256_file(agent_dir / f) for f in COVERED if (agent_dir / f).is_file()}


def manifest_text(agents_dir: Path, replace: dict[str, Path], only: bool = True) -> bytes:
    """The manifest of ``agents_dir`` with the entries of each agent ``name`` of ``replace`` taken
    from the directory it maps to (the other agents' lines kept when ``only``)."""
    path = Path(agents_dir) / MANIFEST
    entries = read_manifest(path) if (only and path.is_file()) else {}
    for name, directory in replace.items():
        entries = {k: v for k, v in entries.items() if not k.startswith(f"{name}/")}
        entries.update(_agent_entries(Path(directory), name))
    return "".join(f"{h}  {rel}\n" for rel, h in sorted(entries.items())).encode()


def write_manifest(agents_dir: str | Path, only: list[str] | None = None) -> Path:
    """(Re)write ``<agents_dir>/SHA256SUMS`` for every agent subdirectory (one holding model.zip;
    not hidden ones, such as a ship in progress), or, with ``only``, update those agents' entries
    and keep the others; returns its path."""
    agents_dir = Path(agents_dir)
    if not agents_dir.is_dir():
        raise FileNotFoundError(f"agents directory {str(agents_dir)!r} does not exist")
    path = agents_dir / MANIFEST
    names = only or sorted(p.name for p in agents_dir.iterdir()
                           if not p.name.startswith(".") and (p / "model.zip").is_file())
    atomic_write_bytes(path, manifest_text(agents_dir, {n: agents_dir / n for n in names}, only=bool(only)))
    return path


def verify_agent(agent_dir: Path) -> bool:
    """True if the manifest beside ``agent_dir`` covers its model, statistics and every listed file
    matches; False if no manifest covers it; CheckpointError if a listed file differs or is missing."""
    agent_dir = Path(agent_dir).resolve()
    path = agent_dir.parent / MANIFEST
    if not path.is_file():
        return False
    listed = {rel.split("/", 1)[1]: h for rel, h in read_manifest(path).items() if rel.startswith(f"{agent_dir.name}/")}
    for name, expected in listed.items():
        f = agent_dir / name
        if not f.is_file():
            raise CheckpointError(f"{str(f)!r} is listed in {path} but missing")
        actual = sha256_file(f)
        if actual != expected:
            raise CheckpointError(f"{str(f)!r} has sha256 {actual[:16]}..., {path} lists {expected[:16]}...: the file"
                                  " was corrupted or changed after shipping (re-ship the agent, or run"
                                  f" 'terrainrun manifest {agent_dir.parent}' if the change is intended)")
    return all(p in listed for p in (*PICKLES, NORMALIZATION) if (agent_dir / p).is_file())


def pickle_notice(agent_dir: Path, log=None) -> None:
    """One line, once per agent directory and process, for agents no manifest covers."""
    notice_once("no-manifest", agent_dir,
        f"terrainrun: notice: {agent_dir} is not covered by a {MANIFEST} manifest, so its files are not checked"
        " for changes; terrainrun reads them without running code from them, but its model.zip and"
        " vecnormalize.pkl are pickles that can run code when loaded with plain stable-baselines3: load only"
        " agents you trust", log)
