"""``terrainrun report``: measure trained agents (or saved rollouts) as Li, Hsieh & Goldman (2012)
measured the animals and write metrics.json, strides.csv, report.md and report.html.

The options become a ``ReportOptions`` and the report is built by
:func:`terrainrun.experiments.agent_report.build_report` (its docstring: which source, which
agents on which course); this module parses the command line and prints the console summary.
"""
from __future__ import annotations

from terrainrun.cli.checks import options_from_args
from terrainrun.envs.registration import registered_versions
from terrainrun.experiments.agent_report import (
    AGENT_DIRS,
    DEFAULT_ORDER,
    FOOT_AREA_FACTORS,
    GRANULAR_MODELS,
    MULTI_DIR,
    SETS,
    SPECIALIST_INDIVIDUALS,
    TRANSITION_DIR,
    TRANSITION_ORDERS,
    ReportOptions,
    build_report,
    comparison_lines,
    summary_lines,
)


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="paper-style gait and energetics report (Table 2, Table 3, figures)")
    p.add_argument("--agent", metavar="AGENT_DIR",
                   help="one agent run on solid, granular and the transition track (a report on one lizard; "
                        f"default: <agents>/{MULTI_DIR} if present, else the specialists)")
    p.add_argument("--agents", default="agents", help="directory of the agents: " + ", ".join(
        f"{d}/" for d in AGENT_DIRS.values()) + f" (the specialists), {MULTI_DIR}/ (one policy)")
    p.add_argument("--env-version", default="v5", choices=list(registered_versions()),
                   help="the version of the agents in --agents: their directories are named as its ids (e.g."
                        " LizardSolid-v6/) and each runs on its own version's courses (default v5, the shipped)")
    p.add_argument("--specialists", action="store_true",
                   help=f"report the specialists, each on its own terrain, even where <agents>/{MULTI_DIR} exists")
    p.add_argument("--specialist-individuals", type=int, default=SPECIALIST_INDIVIDUALS,
                   help="one-agent report: individuals (the report's first ones) each specialist runs on its own "
                        f"terrain for the side-by-side table (default {SPECIALIST_INDIVIDUALS}; 0 skips)")
    p.add_argument("--individuals", type=int, default=7, help="number of sampled individuals (default 7)")
    p.add_argument("--strides", type=int, default=6, help="strides analysed per individual (default 6)")
    p.add_argument("--seed", type=int, default=0, help="seed of the individuals and of the episodes")
    p.add_argument("--sets", type=int, default=None,
                   help=f"sets of --individuals individuals an agent report measures (seeds --seed, --seed + 1000, "
                        f"...): the report is the first set's, with each figure's range and the verdicts that flip "
                        f"over all sets (default {SETS}; 1: no spread; saved rollouts are one set)")
    p.add_argument("--against", metavar="METRICS_JSON",
                   help="compare this report's spread over its sets with another report's metrics.json (e.g. the "
                        "committed docs/report/metrics.json, made on another machine): which headline figures and "
                        "entries agree within the spread")
    p.add_argument("--warmup", type=float, default=1.0, help="seconds discarded at the start (default 1)")
    p.add_argument("--out", default="reports", help="output directory (default reports/)")
    p.add_argument("--rollout", nargs="+", metavar="FILE.npz", help="analyse saved rollouts instead of agents")
    p.add_argument("--save-rollouts", action="store_true", help="also write the recordings to OUT/rollouts/")
    p.add_argument("--granular-model", choices=list(GRANULAR_MODELS),
                   help="run the agents on this granular force law (default: the one each agent trained on)")
    p.add_argument("--transition", metavar="AGENT_DIR",
                   help="agent run on the transition track (default: the report's one agent; for the specialists "
                        f"<agents>/{TRANSITION_DIR} if present, else the solid agent; 'none' to skip)")
    p.add_argument("--transition-order", choices=TRANSITION_ORDERS,
                   help=f"which way the track changes (default: {DEFAULT_ORDER}, or the transition agent's own)")
    p.add_argument("--transition-seconds", type=float, default=2.5, help="recorded time on the transition track, s")
    p.add_argument("--foot-area-factors", type=float, nargs="+", default=list(FOOT_AREA_FACTORS),
                   help="hind-foot area multiples the granular agent (or the one agent) runs on (>= 3 distinct for "
                        "the finding)")
    p.add_argument("--foot-area-individuals", type=int, default=2,
                   help="individuals per foot area (0 skips the foot-area experiment)")
    p.set_defaults(func=run)


def run(args) -> int:
    doc, reference, out = build_report(options_from_args(ReportOptions, args))
    print(f"terrainrun report: source: {doc['info'].get('source')}")
    for t, why in doc["missing"].items():
        print(f"terrainrun report: {t} not reported: {why}")
    if doc.get("specialists_reason"):
        print(f"terrainrun report: no specialist table: {doc['specialists_reason']}")
    for t, e in ((doc.get("specialists") or {}).get("terrains") or {}).items():
        if not e["rows"]:
            print(f"terrainrun report: no {t} specialist beside the agent: {e['reason']}")
    print("\n".join(summary_lines(doc)))
    if reference is not None:
        print("\n".join(comparison_lines(doc["spread"], reference["spread"], args.against)))
    print(f"report written to {out / 'report.html'} (also report.md, metrics.json, strides.csv, figures/)")
    return 0
