"""``terrainrun train`` / ``terrainrun train --resume RUN_DIR``."""
from __future__ import annotations

import sys
from pathlib import Path

from terrainrun.envs.registration import ENV_IDS


def add_parser(sub) -> None:
    p = sub.add_parser("train", help="train a PPO lizard (RL-Zoo style config, checkpoints, resume)")
    p.add_argument("--env", choices=list(ENV_IDS), default="terrainrun/LizardSolid-v0")
    p.add_argument("--config", default="configs/ppo/lizard.yaml", help="YAML with one block per env id")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-timesteps", type=float, help="override n_timesteps")
    p.add_argument("--n-envs", type=int, help="override n_envs")
    p.add_argument("--env-kwargs", nargs="*", default=[], metavar="KEY=VALUE", help="override env kwargs")
    p.add_argument("--out", default="runs", help="output root (runs/ppo/<Env>_<n>/)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue an interrupted run to its total timesteps")
    p.add_argument("--init-from", metavar="AGENT_DIR", help="fine-tune an existing agent (e.g. the other terrain's)")
    p.set_defaults(func=run)


def run(args) -> int:
    from terrainrun.training.config import load_config, parse_env_kwargs, validate_block
    from terrainrun.training.train import resume, train

    if args.resume:
        path = resume(Path(args.resume))
        print(f"resumed run finished: {path}")
        return 0
    cfg = load_config(args.config, args.env)
    if args.n_timesteps is not None:
        cfg["n_timesteps"] = int(args.n_timesteps)
    if args.n_envs is not None:
        cfg["n_envs"] = args.n_envs
    cfg["env_kwargs"].update(parse_env_kwargs(args.env_kwargs))
    cfg = validate_block(args.env, cfg, "train")
    path = train(args.env, cfg, args.seed, Path(args.out), command=sys.argv,
                 init_from=Path(args.init_from) if args.init_from else None)
    print(f"run directory: {path}")
    return 0
