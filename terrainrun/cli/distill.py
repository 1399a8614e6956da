"""``terrainrun distill``: one policy from the terrain specialists (DAgger), to fine-tune with PPO.

    terrainrun distill --out runs
    terrainrun train --env terrainrun/LizardMultiTerrain-v5 --init-from runs/distill/LizardMultiTerrain-v5_1

Method and why: ``terrainrun.training.distill``.

``terrainrun.training.distill`` and ``terrainrun.training.train`` (torch and stable-baselines3,
seconds) are imported inside ``run``: ``terrainrun --help`` imports this module.
"""
from __future__ import annotations

from pathlib import Path

from terrainrun.cli import checks
from terrainrun.envs.registration import TERRAIN_ENV_ID, registered_versions, terrain_env_id
from terrainrun.outputs import check_output_dir
from terrainrun.training.agents import inspect_agent
from terrainrun.training.config import load_config
from terrainrun.training.stages import DEFAULT_TEACHERS, wrong_teacher

# the ids a student can run on: the multi-terrain course and the transition track, every version
STUDENT_ENV_IDS = [terrain_env_id(t, v) for v in registered_versions() for t in ("multi", "transition")]


def add_parser(sub) -> None:
    p = sub.add_parser("distill", help="distil the solid and granular agents into one multi-terrain policy (DAgger)")
    p.add_argument("--env", default=TERRAIN_ENV_ID["multi"], choices=STUDENT_ENV_IDS,
                   help="env id the student runs on: the multi-terrain id or the transition track, at any"
                        " version; the teachers are agents of that version's solid and granular ids"
                        " (default: %(default)s)")
    p.add_argument("--config", default="configs/ppo/lizard.yaml", help="training config (default: %(default)s)")
    p.add_argument("--solid", default=DEFAULT_TEACHERS["solid"],
                   help="solid teacher, an agent of --env's version (default: %(default)s, the shipped v5 one)")
    p.add_argument("--granular", default=DEFAULT_TEACHERS["granular"],
                   help="granular teacher, an agent of --env's version (default: %(default)s, the shipped v5 one)")
    p.add_argument("--crossing", metavar="AGENT_DIR",
                   help="teacher near a sand-to-board boundary (an agent of any id of --env's version: they"
                        " share observation, action and reward); default: none, the surfaces' teachers")
    p.add_argument("--crossing-window", type=float, nargs=2, metavar=("LO_M", "HI_M"), default=None,
                   help="CoM positions relative to the sand-to-board boundary, m, where --crossing labels"
                        " (default: training.distill.CROSSING_WINDOW_M)")
    p.add_argument("--iterations", type=int, default=5, help="DAgger iterations (default: %(default)s)")
    p.add_argument("--episodes", type=int, default=24, help="episodes per iteration (default: %(default)s)")
    p.add_argument("--epochs", type=int, default=30, help="fitting epochs per iteration (default: %(default)s)")
    p.add_argument("--action-noise-std", type=float, default=0.1,
                   help="Gaussian noise on the executed action while collecting (DART) (default: %(default)s)")
    p.add_argument("--crossing-repeat", type=int, default=5,
                   help="times each crossing-teacher step counts in the fit (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="seed (default: %(default)s)")
    p.add_argument("--out", default="runs", help="output root: <out>/distill/<EnvName>_<n>/ (default: %(default)s)")
    p.set_defaults(func=run)


def _check_teacher(args, surface: str, agent_dir: Path) -> None:
    """The teacher agent of ``surface`` has the student's version (``stages.wrong_teacher``): its
    dynamics, observation and cost."""
    env_id = inspect_agent(agent_dir).env_id
    allowed = wrong_teacher(args.env, surface, env_id)
    if allowed is not None:
        raise ValueError(f"--{surface} {str(agent_dir)!r} is an agent of {env_id}; allowed: an agent of"
                         f" {allowed} (the version of --env {args.env})")


def run(args) -> int:
    from terrainrun.training.distill import CROSSING_WINDOW_M, distill
    from terrainrun.training.train import new_run_dir

    checks.numbers(args, {"iterations": ("integer", 1, 100), "episodes": ("integer", 1, 10_000),
                          "epochs": ("integer", 1, 10_000), "crossing_repeat": ("integer", 1, 1000),
                          "action_noise_std": ("number", 0, 2), "seed": ("seed",)})
    cfg = load_config(args.config, args.env)
    teachers = {"solid": Path(args.solid), "granular": Path(args.granular)}
    for surface, d in teachers.items():
        _check_teacher(args, surface, d)  # a missing or unreadable teacher fails here, before any work
    window = tuple(args.crossing_window) if args.crossing_window is not None else CROSSING_WINDOW_M
    for v in window:
        checks.number("--crossing-window", v, -1.0, 1.0, unit="m")
    if not window[0] < window[1]:
        raise ValueError(f"--crossing-window has value {list(window)}; allowed: LO_M < HI_M")
    if args.crossing is not None:
        teachers["crossing"] = Path(args.crossing)
        _check_teacher(args, "crossing", teachers["crossing"])
    check_output_dir(args.out, "--out")
    out = new_run_dir(Path(args.out), args.env, kind="distill")
    distill(args.env, cfg, teachers, args.seed, out, args.iterations, args.episodes, args.epochs,
            action_noise_std=args.action_noise_std, crossing_repeat=args.crossing_repeat, crossing_window_m=window)
    print(f"wrote {out}; fine-tune it: terrainrun train --env {args.env} --init-from {out}")
    return 0
