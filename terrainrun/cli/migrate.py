"""``terrainrun migrate AGENT --out DIR``: carry an agent to the env version that only appended
observations (v4 -> v5: the feet's ground-force channels), with zero weights on the new inputs,
so it acts exactly as it was trained to (``terrainrun.training.migrate``)."""
from __future__ import annotations

from pathlib import Path


def add_parser(sub) -> None:
    p = sub.add_parser("migrate", help="carry an agent to the newer env version that only appended observations")
    p.add_argument("agent", help="agent directory (config.yaml, model.zip, vecnormalize.pkl)")
    p.add_argument("--out", required=True, help="directory for the migrated agent (must not exist or be empty)")
    p.add_argument("--steps", type=int, default=4000,
                   help="control steps of the agent's rollout that set the new inputs' statistics (default 4000)")
    p.add_argument("--seed", type=int, default=0, help="seed of that rollout's episodes (default 0)")
    p.set_defaults(func=run)


def run(args) -> int:
    from terrainrun.cli import checks
    from terrainrun.outputs import check_output_dir
    from terrainrun.training.migrate import migrate_agent

    checks.numbers(args, {"steps": ("integer", 1, 1_000_000), "seed": ("seed",)})
    src = Path(args.agent)
    if not (src / "model.zip").is_file():
        raise FileNotFoundError(f"agent directory {str(src)!r} has no model.zip")
    check_output_dir(args.out, "--out")
    if Path(args.out).is_dir() and any(Path(args.out).iterdir()):
        raise ValueError(f"--out {args.out!r} is not empty; allowed: a new or empty directory (an agent there"
                         " would be overwritten)")
    out = migrate_agent(src, Path(args.out), steps=args.steps, seed=args.seed)
    print(f"wrote {out} (run `terrainrun manifest` on its parent to cover it by SHA256SUMS)")
    return 0
