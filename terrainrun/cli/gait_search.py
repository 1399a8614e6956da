"""``terrainrun gait-search``: tune the oscillator prior of ``cpg_residual`` (open-loop CMA-ES)."""
from __future__ import annotations

import json
from pathlib import Path

from terrainrun.cli import checks
from terrainrun.config import ConfigError
from terrainrun.envs import cpg
from terrainrun.envs.registration import ENV_IDS, TASK_REWARD_AND_PRIOR, course_kwargs, task_kwargs
from terrainrun.envs.task import TaskConfig
from terrainrun.outputs import check_output_file
from terrainrun.training import gait_search as gs
from terrainrun.training.config import parse_env_kwargs


def add_parser(sub) -> None:
    p = sub.add_parser("gait-search", help="tune the open-loop oscillator gait (CMA-ES) for a terrain")
    p.add_argument("--terrain", choices=["solid", "granular"], help="terrain to tune the gait on (speed search)")
    p.add_argument("--refine", action="store_true",
                   help="instead of the speed search: refine --start (e.g. 'animal') on the registered tasks'"
                        " reward on both terrains, frequency and duty factor kept (gait_search.refine)")
    p.add_argument("--generations", type=int, default=60, help="CMA-ES generations")
    p.add_argument("--popsize", type=int, help="CMA-ES population (default 4 + 3 ln 23 = 13)")
    p.add_argument("--sigma0", type=float, default=0.25, help="initial step in normalized units")
    p.add_argument("--seed", type=int, default=0, help="seed of CMA-ES and of the individuals")
    p.add_argument("--start", default="handset",
                   help="start gait: 'handset', a preset name, or a gait JSON file")
    p.add_argument("--episodes", type=int, default=4,
                   help="fresh individuals per generation (half noise-free, half with noise)")
    p.add_argument("--duration-s", type=float, default=2.0, help="simulated time per episode, s")
    p.add_argument("--action-noise-std", type=float, default=0.2,
                   help="std of the Gaussian residual actions during evaluation (robustness)")
    p.add_argument("--diagonal-penalty", type=float, default=0.0,
                   help="m/s per unit of diagonal deficit (fore feet not diagonal with the right hind; 0: off)")
    p.add_argument("--min-swing-clearance", type=float, default=0.0, metavar="SHARE",
                   help="--refine only: keep at least SHARE (0..1) of the start's swing clearance of the whole"
                        " hind foot (animal_gait.swing_clearance_m; default 0: no constraint)")
    p.add_argument("--env", choices=list(ENV_IDS), default=None,
                   help="--refine only: the task whose keywords (actuation, muscle cost, ...; not its terrain or"
                        " gait) the refinement runs on (default: LizardEnv's defaults, the v5 task)")
    p.add_argument("--env-kwargs", nargs="*", action="extend", metavar="KEY=VALUE",
                   help="--refine only: override those keywords (repeatable; each key once)")
    p.add_argument("--touchdown-penalty", type=float, default=0.0,
                   help="--refine only: reward per step per unit of |right-hind touchdowns per oscillator cycle - 1|"
                        " (a second landing in a cycle; default 0: off)")
    p.add_argument("--out", required=True, help="gait JSON to write (history beside it)")
    p.set_defaults(func=run)


def run(args) -> int:
    checks.numbers(args, {"generations": ("integer", 1, 10000), "popsize": ("integer", 2, 10000),
                          "sigma0": ("number", 0, 10, {"lo_open": True}), "seed": ("seed",),
                          "episodes": ("integer", 1, 1000), "duration_s": ("number", 0.05, 600, {"unit": "s"}),
                          "action_noise_std": ("number", 0, 10), "diagonal_penalty": ("number", 0, 1000),
                          "min_swing_clearance": ("number", 0, 1), "touchdown_penalty": ("number", 0, 1000)})
    check_output_file(args.out, "--out", (".json",))      # the history and the plot go beside it
    if args.refine:
        return _refine(args)
    for flag, value in (("--min-swing-clearance", args.min_swing_clearance), ("--env", args.env),
                        ("--env-kwargs", args.env_kwargs), ("--touchdown-penalty", args.touchdown_penalty)):
        if value:
            raise ValueError(f"{flag} has value {value!r}; allowed only with --refine")
    if args.terrain is None:
        raise ValueError("--terrain is required for the speed search (allowed: solid, granular); or give --refine")
    start = _load_start(args.start)
    result = gs.search(args.terrain, generations=args.generations, popsize=args.popsize,
                       sigma0=args.sigma0, seed=args.seed, start=start,
                       episodes=args.episodes, duration_s=args.duration_s,
                       action_noise_std=args.action_noise_std, log=lambda s: print(s, flush=True),
                       diagonal_penalty_m_per_s=args.diagonal_penalty)
    path = gs.save_gait(result, args.out)
    gs.plot_history({args.terrain: result["history"]}, path.with_suffix(".png"))
    s = result["gait"]["search"]
    print(f"selected (generation {s['selected_generation']}): held-out {s['holdout_speed_quiet_m_per_s']:.3f} m/s"
          f" noise-free, {s['holdout_speed_noisy_m_per_s']:.3f} m/s noisy, flips {s['holdout_flips']},"
          f" fitness {s['holdout_fitness_m_per_s']:+.3f} -> {path}")
    return 0


def _refine(args) -> int:
    """``--refine``: CMA-ES on the task reward (both terrains) around the --start gait."""
    base = _load_start(args.start)
    task = refine_task(args.env, parse_env_kwargs(args.env_kwargs))
    gait = gs.refine(base, task, generations=args.generations, popsize=args.popsize or 10, seed=args.seed,
                     episodes=args.episodes, min_clearance_share=args.min_swing_clearance,
                     log=lambda s: print(s, flush=True), touchdown_penalty=args.touchdown_penalty,
                     duration_s=args.duration_s)
    history = gait["refine"].pop("history")
    gait["refine"]["history_holdout"] = [round(r["holdout"], 4) for r in history]
    Path(args.out).write_text(json.dumps(gait, indent=1))
    r = gait["refine"]
    print(f"selected generation {r['selected_generation']}: held-out reward per step"
          f" {r['start_holdout_reward_per_step']:+.4f} -> {r['holdout_reward_per_step']:+.4f} -> {args.out}")
    return 0


def refine_task(env_id: str | None, overrides: dict) -> dict:
    """The keywords the refinement runs the gait with: the task's prior and reward keywords, then
    ``env_id``'s (less its terrain's and its gait), then ``overrides``; checked before any run."""
    task = {k: v for k, v in TASK_REWARD_AND_PRIOR.items() if k != "cpg_gait"}
    if env_id is not None:
        task.update(course_kwargs(task_kwargs(env_id), "solid"))
        task.pop("terrain")
        task.pop("cpg_gait", None)
    for key in ("terrain", "cpg_gait", "randomize_morphology", "morphology"):
        if key in overrides:
            raise ConfigError(f"--env-kwargs key {key!r} has value {overrides[key]!r}; allowed: any LizardEnv keyword"
                              " but terrain, cpg_gait, morphology and randomize_morphology (the refinement sets them)")
    task.update(overrides)
    TaskConfig.from_kwargs("gait-search --refine", terrain="solid", **task)
    return task


def _load_start(spec: str) -> dict:
    """--start: 'handset' (as a Fourier gait), a gait JSON file, or a preset name."""
    if spec == "handset":
        return gs.handset_as_fourier()
    if Path(spec).is_file():
        return cpg.load_gait(json.loads(Path(spec).read_text()))
    return cpg.load_gait(spec)
