"""``terrainrun bench``: environment and training speed against MuJoCo's own stepping.

``terrainrun bench --time-to-speed ENV_ID [--seed N] [--max-timesteps N] [--speed 0.8] [--out DIR]``
trains ENV_ID with its block of configs/ppo/lizard.yaml (as ``terrainrun train --env ENV_ID``),
stopping at the first evaluation at >= the speed, and prints the training's clock and timesteps
at that evaluation against the target (<= 600 s); ``--time-to-speed-of RUN_DIR [RUN_DIR ...]``
reads runs trained before (or elsewhere) and adds the median over them.
"""
from __future__ import annotations

import json

FOR_NEW_RUN = ("seed", "max_timesteps", "out")


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="speed: raw mj_step vs env step (overhead ratio), HalfCheetah, PPO;"
                       " --time-to-speed: training time to a forward speed", description=__doc__)
    p.add_argument("--rounds", type=int, default=5, help="interleaved measurement rounds (median)")
    p.add_argument("--no-ppo", action="store_true", help="skip the PPO throughput runs")
    p.add_argument("--ppo-timesteps", type=int, default=2048,
                   help="timed PPO env steps per configuration and round, rounded up to whole PPO iterations (>= 512)")
    p.add_argument("--ppo-rounds", type=int, default=3, help="interleaved PPO rounds (median; one warm-up round more)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    ttl = p.add_mutually_exclusive_group()
    ttl.add_argument("--time-to-speed", metavar="ENV_ID",
                     help="train ENV_ID with the shipped config until its first evaluation at >= --speed and print"
                          " the training's clock and timesteps at it (target <= 600 s)")
    ttl.add_argument("--time-to-speed-of", nargs="+", metavar="RUN_DIR",
                     help="the same line for runs trained before (their evaluations.csv), and the median over them")
    p.add_argument("--speed", type=float, help="forward speed to reach, m/s (default 0.8)")
    p.add_argument("--seed", type=int, help="with --time-to-speed: the training's seed (default 0)")
    p.add_argument("--max-timesteps", type=float,
                   help="with --time-to-speed: the total timesteps if the speed is not reached (default: the"
                        " block's n_timesteps)")
    p.add_argument("--out", help="with --time-to-speed: keep the run under DIR/ppo/ (default: a temporary directory,"
                                 " deleted afterwards)")
    p.set_defaults(func=run)


def run(args) -> int:
    from terrainrun.bench import machine_line, overhead_target_lines, ppo_report_lines, run_bench
    from terrainrun.cli import checks
    if args.time_to_speed is not None or args.time_to_speed_of:
        return _time_to_speed(args)
    given = [f"--{k.replace('_', '-')}" for k in (*FOR_NEW_RUN, "speed") if getattr(args, k) is not None]
    if given:
        raise ValueError(f"{', '.join(given)} only go with --time-to-speed ENV_ID (--speed also with"
                         " --time-to-speed-of)")
    checks.numbers(args, {"rounds": ("integer", 1, 1000),
                          "ppo_timesteps": ("integer", 512, 10**7), "ppo_rounds": ("integer", 1, 100)})
    res = run_bench(rounds=args.rounds, ppo=not args.no_ppo, ppo_timesteps=args.ppo_timesteps,
                    ppo_rounds=args.ppo_rounds)
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(machine_line(res["machine"]))
    print(f"{'env':32s}{'raw mj_step/s':>15s}{'env steps/s':>13s}{'overhead':>10s}{'realtime x':>12s}"
          f"{'compiled step alone':>21s}")
    for k in res["raw_steps_per_s"]:
        print(f"{k:32s}{res['raw_steps_per_s'][k]:15.0f}{res['env_steps_per_s'][k]:13.0f}"
              f"{res['overhead_ratio'][k]:10.2f}{res['realtime_factor'][k]:12.2f}"
              f"{res['compiled_physics'][k]['ratio']:21.2f}")
    for k, g in res["gymnasium"].items():        # Gymnasium's own envs, measured the same way
        print(f"{k + ' (Gymnasium)':32s}{g['raw_steps_per_s']:15.0f}{g['env_steps_per_s']:13.0f}"
              f"{g['overhead_ratio']:10.2f}{'':>12s}")
    for line in overhead_target_lines(res):
        print(line)
    if not res["gymnasium"]:
        print(f"Gymnasium's MuJoCo envs not measured: {res.get('halfcheetah_error')}")
    for line in ppo_report_lines(res) if "ppo" in res else ():
        print(line)
    return 0


def _time_to_speed(args) -> int:
    from terrainrun import time_to_speed as tts

    speed = tts.TIME_TO_SPEED_M_PER_S if args.speed is None else args.speed
    if args.time_to_speed_of:
        given = [f"--{k.replace('_', '-')}" for k in FOR_NEW_RUN if getattr(args, k) is not None]
        if given:
            raise ValueError(f"{', '.join(given)} cannot be combined with --time-to-speed-of (it reads runs"
                             " trained before; only --speed and --json go with it)")
        res = tts.runs_time_to_speed(args.time_to_speed_of, speed)
        lines = [*map(tts.time_to_speed_line, res["runs"]), tts.median_line(res)]
    else:
        res = tts.time_to_speed(args.time_to_speed, seed=0 if args.seed is None else args.seed,
                                max_timesteps=args.max_timesteps, speed=speed, out=args.out)
        lines = [tts.time_to_speed_line(res)]
    print(json.dumps(res, indent=2) if args.json else "\n".join(lines))
    return 130 if res.get("interrupted_by_signal") is not None else 0
