"""``terrainrun manifest [AGENTS_DIR]``: write (or ``--check``) the sha256 manifest of shipped agents.

``AGENTS_DIR/SHA256SUMS`` lists the sha256 of each agent's config.yaml, model.zip,
vecnormalize.pkl and normalization.json (``sha256sum -c`` format); ``load_agent`` checks it before
it reads anything else (see ``terrainrun.training.manifest``).
"""
from __future__ import annotations

from pathlib import Path

from terrainrun.outputs import check_output_dir
from terrainrun.training.manifest import MANIFEST, read_manifest, verify_agent, write_manifest


def add_parser(sub) -> None:
    p = sub.add_parser("manifest", help="write or check AGENTS_DIR/SHA256SUMS (sha256 of the shipped agents' files)")
    p.add_argument("agents", nargs="?", default="agents",
                   help="directory holding the agent directories (default agents/)")
    p.add_argument("--agent", action="append", metavar="NAME",
                   help="only this agent subdirectory (repeatable; the other agents' lines are kept)")
    p.add_argument("--check", action="store_true", help="verify every agent against the manifest instead of writing it")
    p.set_defaults(func=run)


def run(args) -> int:
    agents = Path(args.agents)
    if not agents.is_dir():
        raise FileNotFoundError(f"agents directory {str(agents)!r} does not exist")
    if args.check:
        names = sorted({rel.split("/", 1)[0] for rel in read_manifest(agents / MANIFEST)}) \
            if (agents / MANIFEST).is_file() else []
        if not names:
            raise ValueError(f"{agents / MANIFEST} does not exist or lists no agent")
        for name in names:
            verdict = "ok" if verify_agent(agents / name) else "ok (listed files match; a pickle file is not listed)"
            print(f"{name}: {verdict}")
        return 0
    for name in args.agent or []:
        if not (agents / name / "model.zip").is_file():
            raise FileNotFoundError(f"--agent {name!r}: {str(agents / name / 'model.zip')!r} does not exist")
    check_output_dir(agents, "AGENTS_DIR")
    path = write_manifest(agents, only=args.agent)
    print(f"wrote {path} ({len(path.read_text().splitlines())} files)")
    return 0
