"""``terrainrun play``: run a trained agent on a terrain, write a video and print a summary."""
from __future__ import annotations

from pathlib import Path

from terrainrun.cli import checks
from terrainrun.cli.help import HelpFormatter
from terrainrun.envs.registration import TASK_KWARGS, same_version_env_id
from terrainrun.outputs import check_output_file
from terrainrun.rendering import ensure_gl_backend
from terrainrun.training.agents import load_agent, run_episode
from terrainrun.video import SUFFIXES, check_writer, write_video


def add_parser(sub) -> None:
    p = sub.add_parser("play", help="run an agent, write a GIF/MP4 and print speed, stride frequency, work",
                       formatter_class=HelpFormatter)
    p.add_argument("agent", help="agent directory (model.zip, vecnormalize.pkl, config.yaml)")
    p.add_argument("--terrain", choices=["solid", "granular", "transition"], help="terrain (default: the agent's own)")
    p.add_argument("--seconds", type=float, default=2.0, help="simulated seconds")
    p.add_argument("--seed", type=int, default=0, help="seed of the episode (start pose, oscillator phase)")
    p.add_argument("--out", "--video", dest="video", default=None, metavar="FILE",
                   help="video file, .gif or .mp4 (default: play/<agent>_<terrain>.gif in the current directory;"
                        " files in agents/ are written only when named here)")
    p.add_argument("--slow-motion", type=float, default=1.0, metavar="FACTOR",
                   help="play the video this many times slower than real time (1 = real time; stated in the GIF)")
    p.add_argument("--no-video", action="store_true", help="print the summary only")
    p.set_defaults(func=run)


def default_video_path(agent_dir: str | Path, terrain: str) -> Path:
    """``play/<AgentName>_<terrain>.gif`` under the current directory (never inside the agent)."""
    return Path("play") / f"{Path(agent_dir).resolve().name}_{terrain}.gif"


def run(args) -> int:
    checks.numbers(args, {"seconds": ("number", 0, 600, {"lo_open": True, "unit": "s"}), "seed": ("seed",),
                          "slow_motion": ("number", 0, 1000, {"lo_open": True})})
    if not args.no_video:
        ensure_gl_backend()                 # before anything loads a GL context
    agent = load_agent(args.agent)
    overrides = {"terrain": args.terrain} if args.terrain else {}
    env_id = None
    if args.terrain:
        env_id = same_version_env_id(agent.env_id, args.terrain)     # the course at the agent's version
    own = TASK_KWARGS[agent.env_id]["terrain"]
    terrain = args.terrain or agent.env_kwargs.get("terrain") or own
    path = Path(args.video) if args.video else default_video_path(args.agent, terrain)
    if not args.no_video:
        check_output_file(path, "--out", SUFFIXES)
        check_writer(path)
    res = run_episode(agent, args.seconds, args.seed, env_id, overrides, render=not args.no_video)
    print(f"agent {agent.path} on {terrain}: {res['seconds']:.2f} s simulated, "
          f"{'FELL' if res['fell'] else 'no fall'}")
    print(f"  mean forward CoM speed   {res['mean_forward_speed_m_per_s']:.3f} m/s")
    print(f"  lateral drift            {res['lateral_drift_m'] * 100:.1f} cm")
    print(f"  stride frequency         {res['stride_frequency_Hz']:.2f} Hz (right hind touchdowns)")
    print(f"  muscle positive power    {res['muscle_positive_power_W'] * 1e3:.2f} mW")
    print(f"  muscle work per stride   {res['muscle_work_per_stride_J'] * 1e3:.3f} mJ")
    if not args.no_video:
        written = write_video(path, res["frames"], res["fps"], args.slow_motion)
        print(f"  video                    {path} ({written['frames']} frames, {written['timing']})")
    return 0
