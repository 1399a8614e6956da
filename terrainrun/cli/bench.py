"""``terrainrun bench``: environment and training speed against MuJoCo's own stepping."""
from __future__ import annotations

import json


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="speed: raw mj_step vs env step (overhead ratio), HalfCheetah, PPO")
    p.add_argument("--rounds", type=int, default=5, help="interleaved measurement rounds (median)")
    p.add_argument("--no-ppo", action="store_true", help="skip the PPO throughput runs")
    p.add_argument("--ppo-timesteps", type=int, default=2048,
                   help="timed PPO env steps per configuration and round, rounded up to whole PPO iterations (>= 512)")
    p.add_argument("--ppo-rounds", type=int, default=3, help="interleaved PPO rounds (median; one warm-up round more)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from terrainrun.bench import machine_line, ppo_report_lines, run_bench
    from terrainrun.cli import checks
    checks.numbers(args, {"rounds": ("integer", 1, 1000),
                          "ppo_timesteps": ("integer", 512, 10**7), "ppo_rounds": ("integer", 1, 100)})
    res = run_bench(rounds=args.rounds, ppo=not args.no_ppo, ppo_timesteps=args.ppo_timesteps,
                    ppo_rounds=args.ppo_rounds)
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(machine_line(res["machine"]))
    print(f"{'env':32s}{'raw mj_step/s':>15s}{'env steps/s':>13s}{'overhead':>10s}{'realtime x':>12s}")
    for k in res["raw_steps_per_s"]:
        print(f"{k:32s}{res['raw_steps_per_s'][k]:15.0f}{res['env_steps_per_s'][k]:13.0f}"
              f"{res['overhead_ratio'][k]:10.2f}{res['realtime_factor'][k]:12.2f}")
    print(f"HalfCheetah-v5 env steps/s: {res['halfcheetah_env_steps_per_s']}")
    for line in ppo_report_lines(res) if "ppo" in res else ():
        print(line)
    return 0
