"""``terrainrun sweep --config configs/sweep/<name>.yaml``: many jobs on Ray, one result table."""
from __future__ import annotations

import json
from pathlib import Path


def add_parser(sub) -> None:
    p = sub.add_parser("sweep", help="run an evaluation/training grid on Ray (local, or --address of a cluster)")
    p.add_argument("--config", required=True, help="sweep YAML (see terrainrun.experiments.sweep)")
    p.add_argument("--address", help="address of an existing Ray cluster (default: start Ray locally)")
    p.add_argument("--num-cpus", type=int, help="local Ray: CPUs to use (default: all)")
    p.add_argument("--out", default="sweeps", help="directory for <config name>.csv/.json/.md")
    p.set_defaults(func=run)


def _markdown(df) -> str:
    def cell(v):
        return f"{v:.3f}" if isinstance(v, float) else str(v)
    lines = ["| " + " | ".join(map(str, df.columns)) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(lines)


def run(args) -> int:
    import pandas as pd

    from terrainrun.experiments.sweep import expand_jobs, load_sweep, run_sweep

    cfg = load_sweep(args.config)
    jobs = expand_jobs(cfg)
    print(f"{len(jobs)} jobs ({cfg['kind']}) on Ray {'at ' + args.address if args.address else 'locally'}")
    rows = run_sweep(cfg, address=args.address, num_cpus=args.num_cpus)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    name = Path(args.config).stem
    df = pd.DataFrame(rows)
    df.to_csv(out / f"{name}.csv", index=False)
    (out / f"{name}.json").write_text(json.dumps({"config": cfg, "rows": rows}, indent=1, default=str) + "\n")
    factors = [c for c in df.columns if c.startswith("x_")]
    value = "forward_speed_m_per_s" if cfg["kind"] == "evaluate" else "final_eval_speed_m_per_s"
    summary = df.groupby(["terrain", *factors])[value].agg(["mean", "std", "count"]).reset_index()
    (out / f"{name}.md").write_text(f"# Sweep {name} ({cfg['kind']}, {len(rows)} jobs)\n\n"
                                    f"{value}, mean over individuals and seeds:\n\n"
                                    + _markdown(summary) + "\n")
    print(summary.to_string(index=False))
    print(f"results: {out / (name + '.csv')}, {out / (name + '.md')}")
    return 0
