"""``terrainrun sweep --config configs/sweep/<name>.yaml``: many jobs on Ray, one result table.

The config and the files the jobs read are checked before Ray starts. Each finished job is
appended to ``<out>/<name>.jsonl`` as it arrives (failed jobs too, with their error); at the end
``<name>.csv`` / ``.json`` / ``.md`` hold the finished jobs, failed jobs are listed, and the exit
status is 1 if any job failed (0 otherwise).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

EXIT_JOBS_FAILED = 1


def add_parser(sub) -> None:
    p = sub.add_parser("sweep", help="run an evaluation/training grid on Ray (local, or --address of a cluster)")
    p.add_argument("--config", required=True, help="sweep YAML (see terrainrun.experiments.sweep)")
    p.add_argument("--address", help="address of an existing Ray cluster (default: start Ray locally)")
    p.add_argument("--num-cpus", type=int, help="local Ray: CPUs to use (default: all)")
    p.add_argument("--out", default="sweeps", help="directory for <config name>.jsonl/.csv/.json/.md")
    p.set_defaults(func=run)


def _markdown(df) -> str:
    def cell(v):
        return f"{v:.3f}" if isinstance(v, float) else str(v)
    lines = ["| " + " | ".join(map(str, df.columns)) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(lines)


class _JsonLines:
    """Append one JSON object per finished job, flushed at once (survives a crash of the driver)."""

    def __init__(self, path: Path):
        self.path = path
        path.write_text("")

    def __call__(self, record: dict, ok: bool) -> None:
        with open(self.path, "a") as fh:
            fh.write(json.dumps({"status": "ok" if ok else "failed", **record}, default=str) + "\n")


def _write_tables(out: Path, name: str, cfg: dict, rows: list, failures: list) -> None:
    import pandas as pd

    (out / f"{name}.json").write_text(json.dumps({"config": cfg, "rows": rows, "failures": failures},
                                                 indent=1, default=str) + "\n")
    if not rows:
        return
    df = pd.DataFrame(rows)
    df.to_csv(out / f"{name}.csv", index=False)
    factors = [c for c in df.columns if c.startswith("x_")]
    value = "forward_speed_m_per_s" if cfg["kind"] == "evaluate" else "final_eval_speed_m_per_s"
    summary = df.groupby(["terrain", *factors])[value].agg(["mean", "std", "count"]).reset_index()
    failed = f"; {len(failures)} failed (see {name}.json)" if failures else ""
    (out / f"{name}.md").write_text(f"# Sweep {name} ({cfg['kind']}, {len(rows)} jobs{failed})\n\n"
                                    f"{value}, mean over individuals and seeds:\n\n" + _markdown(summary) + "\n")
    print(summary.to_string(index=False))


def run(args) -> int:
    from terrainrun.experiments.sweep import check_sweep_inputs, expand_jobs, load_sweep, run_sweep
    from terrainrun.outputs import check_output_dir

    if args.num_cpus is not None and not 1 <= args.num_cpus <= 4096:
        raise ValueError(f"--num-cpus has value {args.num_cpus!r}; allowed: an integer in [1, 4096]")
    cfg = load_sweep(args.config)
    check_sweep_inputs(cfg, args.config)
    out = check_output_dir(args.out, "--out")
    name = Path(args.config).stem
    jobs = expand_jobs(cfg)
    print(f"{len(jobs)} jobs ({cfg['kind']}) on Ray {'at ' + args.address if args.address else 'locally'};"
          f" results as they arrive: {out / (name + '.jsonl')}")
    out.mkdir(parents=True, exist_ok=True)
    rows, failures = run_sweep(cfg, address=args.address, num_cpus=args.num_cpus,
                               on_result=_JsonLines(out / f"{name}.jsonl"))
    _write_tables(out, name, cfg, rows, failures)
    print(f"results: {out / (name + '.csv')}, {out / (name + '.md')}" if rows else f"results: {out / (name + '.json')}")
    if failures:
        print(f"terrainrun sweep: {len(failures)} of {len(jobs)} jobs failed:", file=sys.stderr)
        for f in failures:
            print(f"  job {f['job']} ({f['terrain']}, individual {f['individual']}, seed {f['seed']}):"
                  f" {f['error']}", file=sys.stderr)
        return EXIT_JOBS_FAILED
    return 0
