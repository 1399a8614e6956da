"""``terrainrun rollout``: run a policy (random by default) on each terrain and print the energetics."""
from __future__ import annotations

import json

from terrainrun.analysis.rollout import rollout_energetics
from terrainrun.cli import checks
from terrainrun.envs.registration import ENV_IDS


def add_parser(sub) -> None:
    p = sub.add_parser("rollout", help="short rollout with random actions on each terrain, printing energetics")
    p.add_argument("--env", action="append", choices=list(ENV_IDS), help="env id (default: all)")
    p.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per env (default 2)")
    p.add_argument("--seed", type=int, default=0, help="seed of the episodes and the random actions")
    p.add_argument("--policy", choices=["random", "zero"], default="random",
                   help="random: uniform actions; zero: the oscillator's reference gait alone")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(func=run)


def run(args) -> int:
    checks.numbers(args, {"seconds": ("number", 0, 3600, {"lo_open": True, "unit": "s"}), "seed": ("seed",)})
    ids = args.env or list(ENV_IDS)
    results = [rollout_energetics(e, args.seconds, args.seed, args.policy) for e in ids]
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    keys = [k for k in results[0] if k != "env_id"]
    print(f"{'quantity':34s}" + "".join(f"{r['env_id'].split('/')[-1]:>24s}" for r in results))
    for k in keys:
        print(f"{k:34s}" + "".join(f"{r[k]:>24.6g}" for r in results))
    return 0
