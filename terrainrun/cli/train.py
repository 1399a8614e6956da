"""``terrainrun train`` / ``terrainrun train --resume RUN_DIR [--n-timesteps TOTAL]``.

Exit status: 0 when the run reached its total, 130 when a signal stopped it (Ctrl-C, also to the
whole process group, SIGTERM, SIGHUP: a checkpoint and status.json are written, and the message,
also in status.json and the run's train.log, says how to resume), 2 for a bad input (nothing
written) or a resume whose config.yaml changed what the run trains.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

from terrainrun.envs.registration import ENV_IDS, TERRAIN_ENV_ID

DEFAULTS = {"env": TERRAIN_ENV_ID["solid"], "config": "configs/ppo/lizard.yaml", "seed": 0, "out": "runs"}
NEW_RUN_ONLY = ("env", "config", "seed", "n_envs", "env_kwargs", "out", "init_from")
MAX_SEED = 2**31 - 1                 # numpy seeds must stay < 2**32 after the run adds its offsets
EXIT_INTERRUPTED = 130


def add_parser(sub) -> None:
    p = sub.add_parser("train", help="train a PPO lizard (RL-Zoo style config, checkpoints, resume)")
    p.add_argument("--env", choices=list(ENV_IDS), help=f"env id (default {DEFAULTS['env']})")
    p.add_argument("--config", help=f"YAML with one block per env id (default {DEFAULTS['config']})")
    p.add_argument("--seed", type=int, help="seed (default 0)")
    p.add_argument("--n-timesteps", type=float,
                   help="total timesteps (overrides the config; with --resume: a new total >= the run's, extends it)")
    p.add_argument("--n-envs", type=int, help="override n_envs")
    p.add_argument("--env-kwargs", nargs="*", action="extend", metavar="KEY=VALUE",
                   help="override env kwargs (repeatable; each key once)")
    p.add_argument("--out", help="output root (default runs/: runs/ppo/<Env>_<n>/)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue a run from its newest valid checkpoint")
    p.add_argument("--init-from", metavar="AGENT_DIR", help="fine-tune an existing agent (e.g. the other terrain's)")
    p.set_defaults(func=run)


def _check_numbers(args) -> None:
    if args.n_timesteps is not None and not (math.isfinite(args.n_timesteps) and 1 <= args.n_timesteps <= 1e12):
        raise ValueError(f"--n-timesteps has value {args.n_timesteps!r}; allowed: a finite number in [1, 1e12]")
    if args.n_envs is not None and not 1 <= args.n_envs <= 256:
        raise ValueError(f"--n-envs has value {args.n_envs!r}; allowed: an integer in [1, 256]")
    if args.seed is not None and not 0 <= args.seed <= MAX_SEED:
        raise ValueError(f"--seed has value {args.seed!r}; allowed: an integer in [0, {MAX_SEED}]")


def _ended(path: Path, status: dict) -> int:
    """Print the run's end line (a terminal that has gone is no error) and give the exit status."""
    from terrainrun.training.signals import say
    from terrainrun.training.train import end_message

    line = end_message(path, status)
    if status.get("interrupted_by_signal") is not None:
        say(line)
        return EXIT_INTERRUPTED
    say(line, sys.stdout)
    return 0


def run(args) -> int:
    # the stop signals are taken before anything else (torch's import takes seconds): a signal
    # from here on stops the command at a safe point, with a checkpoint once the run directory exists
    from terrainrun.training.signals import SignalStop, TrainingInterrupted, say

    with SignalStop() as signals:
        try:
            return _run(args, signals)
        except TrainingInterrupted as err:
            say(err.message)
            return EXIT_INTERRUPTED


def _run(args, signals) -> int:
    from terrainrun.training.config import load_config, parse_env_kwargs, validate_block
    from terrainrun.training.train import read_status, resume, train

    _check_numbers(args)
    if args.resume:
        given = [f"--{k.replace('_', '-')}" for k in NEW_RUN_ONLY if getattr(args, k) is not None]
        if given:
            raise ValueError(f"{', '.join(given)} cannot be combined with --resume (the run keeps its own"
                             " config.yaml; only --n-timesteps TOTAL may be given, to extend it)")
        path = resume(Path(args.resume), n_timesteps=args.n_timesteps, command=sys.argv, signals=signals)
        return _ended(path, read_status(path))
    env_id = args.env or DEFAULTS["env"]
    cfg = load_config(args.config or DEFAULTS["config"], env_id)
    if args.n_timesteps is not None:
        cfg["n_timesteps"] = int(args.n_timesteps)
    if args.n_envs is not None:
        cfg["n_envs"] = args.n_envs
    cfg["env_kwargs"].update(parse_env_kwargs(args.env_kwargs))
    cfg = validate_block(env_id, cfg, "train")
    seed = DEFAULTS["seed"] if args.seed is None else args.seed
    path = train(env_id, cfg, seed, Path(args.out or DEFAULTS["out"]), command=sys.argv,
                 init_from=Path(args.init_from) if args.init_from else None, signals=signals)
    return _ended(path, read_status(path))
