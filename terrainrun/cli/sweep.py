"""``terrainrun sweep --config configs/sweep/<name>.yaml``: many jobs on Ray, one result table.

The config and the files the jobs read are checked before Ray starts. Each finished job is
appended to ``<out>/<name>.jsonl`` as it arrives (failed jobs too, with their error); at the end
``<name>.csv`` / ``.json`` / ``.md`` hold the finished jobs, failed jobs are listed, and the exit
status is 1 if any job failed (0 otherwise).

The sweep and its tables are ``terrainrun.experiments.sweep``'s (looked up on the module at each
call: the tests replace ``run_sweep`` and ``check_sweep_inputs``).
"""
from __future__ import annotations

import sys
from pathlib import Path

from terrainrun.experiments import sweep as S
from terrainrun.outputs import check_output_dir

EXIT_JOBS_FAILED = 1


def add_parser(sub) -> None:
    p = sub.add_parser("sweep", help="run an evaluation/training grid on Ray (local, or --address of a cluster)")
    p.add_argument("--config", required=True, help="sweep YAML (see terrainrun.experiments.sweep)")
    p.add_argument("--address", help="address of an existing Ray cluster (default: start Ray locally)")
    p.add_argument("--num-cpus", type=int, help="local Ray: CPUs to use (default: all)")
    p.add_argument("--out", default="sweeps", help="directory for <config name>.jsonl/.csv/.json/.md")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.num_cpus is not None and not 1 <= args.num_cpus <= 4096:
        raise ValueError(f"--num-cpus has value {args.num_cpus!r}; allowed: an integer in [1, 4096]")
    cfg = S.load_sweep(args.config)
    S.check_sweep_inputs(cfg, args.config)
    out = check_output_dir(args.out, "--out")
    name = Path(args.config).stem
    jobs = S.expand_jobs(cfg)
    print(f"{len(jobs)} jobs ({cfg['kind']}) on Ray {'at ' + args.address if args.address else 'locally'};"
          f" results as they arrive: {out / (name + '.jsonl')}")
    out.mkdir(parents=True, exist_ok=True)
    rows, failures = S.run_sweep(cfg, address=args.address, num_cpus=args.num_cpus,
                                 on_result=S.JsonLines(out / f"{name}.jsonl"))
    summary = S.write_tables(out, name, cfg, rows, failures)
    if summary is not None:
        print(summary)
    print(f"results: {out / (name + '.csv')}, {out / (name + '.md')}" if rows else f"results: {out / (name + '.json')}")
    if failures:
        print(f"terrainrun sweep: {len(failures)} of {len(jobs)} jobs failed:", file=sys.stderr)
        for f in failures:
            print(f"  job {f['job']} ({f['terrain']}, individual {f['individual']}, seed {f['seed']}):"
                  f" {f['error']}", file=sys.stderr)
        return EXIT_JOBS_FAILED
    return 0
