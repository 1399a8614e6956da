"""``terrainrun experiment foot-area|tendon-stiffness``: morphology sweeps (prescribed model and agent)."""
from __future__ import annotations

import json
from pathlib import Path

DEFAULT_AGENT = {"foot-area": ("agents/LizardGranular-v5", "granular"),
                 "tendon-stiffness": ("agents/LizardSolid-v5", "solid")}


def add_parser(sub) -> None:
    p = sub.add_parser("experiment", help="morphology sweeps: foot area (sand) and tendon stiffness (board)")
    p.add_argument("name", choices=["foot-area", "tendon-stiffness"], help="which morphology sweep")
    p.add_argument("--factors", type=float, nargs="+",
                   help="multiples of the paper's value (default 0.5..2 for foot area, 0.25..4 for stiffness)")
    p.add_argument("--agent", help="agent directory (default: the shipped granular agent for foot-area,"
                                   " the solid agent for tendon-stiffness); 'none' = prescribed model only")
    p.add_argument("--terrain", choices=["solid", "granular"], help="terrain for the agent runs")
    p.add_argument("--individuals", type=int, default=3, help="individuals sampled from Table 1")
    p.add_argument("--seconds", type=float, default=3.0, help="simulated time per run, s")
    p.add_argument("--seed", type=int, default=0, help="seed of the individuals and episodes")
    p.add_argument("--out", help="directory for <name>.json and <name>.png")
    p.set_defaults(func=run)


def run(args) -> int:
    from tqdm import tqdm

    from terrainrun.cli import checks
    from terrainrun.common import to_jsonable
    from terrainrun.experiments import morphology as M
    from terrainrun.outputs import check_output_dir

    checks.numbers(args, {"individuals": ("integer", 1, 1000), "seed": ("seed",),
                          "seconds": ("number", 1, 3600, {"lo_open": True, "unit": "s (1 s warm-up is discarded)"})})
    for f in args.factors or []:
        checks.number("--factors", f, 0, 1000, lo_open=True)
    if args.out:
        check_output_dir(args.out, "--out")
    default_agent, default_terrain = DEFAULT_AGENT[args.name]
    if args.name == "foot-area":
        factors = args.factors or list(M.FOOT_AREA_FACTORS)
        result = {"experiment": args.name, "prescribed": M.foot_area_prescribed(factors)}
    else:
        factors = args.factors or list(M.TENDON_STIFFNESS_FACTORS)
        result = {"experiment": args.name, "prescribed": M.tendon_stiffness_prescribed(factors)}
    pre = result["prescribed"]
    print(f"{args.name}, prescribed model: log-log slope {pre['loglog_slope']:+.3f}"
          f" (predicted -1: {pre['prediction']})")
    agent_dir = args.agent or default_agent
    if agent_dir.lower() != "none":
        from terrainrun.training.agents import load_agent
        agent = load_agent(agent_dir)
        terrain = args.terrain or default_terrain
        with tqdm(total=len(factors) * args.individuals, desc=f"{args.name} with {agent_dir}", unit="run") as bar:
            result["agent"] = M.agent_sweep(args.name, agent, factors, terrain, args.individuals,
                                            args.seconds, seed=args.seed, progress=bar.update)
        for r in result["agent"]["rows"]:
            print(f"  x{r['factor']:<5g} speed {_fmt(r['mean_forward_speed_m_per_s'])} m/s"
                  f"  E_substrate {_fmt(r['E_substrate'])}"
                  f"  E_storage {_fmt(r['E_storage'])}  W_muscle {_fmt(r['W_muscle'])}  falls {r['falls']}")
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / f"{args.name}.json").write_text(json.dumps(to_jsonable(result), indent=1) + "\n")
        plot(result, out / f"{args.name}.png")
        print(f"wrote {out / (args.name + '.json')} and {out / (args.name + '.png')}")
    return 0


def _fmt(v):
    return "  n/a" if v is None else f"{v:.3f}"


def plot(result: dict, path: Path) -> None:
    import numpy as np

    from terrainrun.common import new_figure, save_figure
    pre = result["prescribed"]["rows"]
    agent = result.get("agent")
    fig, axes = new_figure(2 if agent else 1)
    ax = axes[0]
    f = [r["factor"] for r in pre]
    if result["experiment"] == "foot-area":
        y = [r["E_substrate_J"] * 1e3 for r in pre]
        y0 = pre[f.index(1.0)]["E_substrate_J"] * 1e3 if 1.0 in f else y[0] * f[0]
        ax.set_ylabel("E_substrate per stance, prescribed model (mJ)")
        ax.set_xlabel("foot area / paper's")
    else:
        y = [r["elastic_energy_J"] * 1e3 for r in pre]
        y0 = pre[f.index(1.0)]["elastic_energy_J"] * 1e3 if 1.0 in f else y[0] * f[0]
        ax.set_ylabel("elastic energy at T_max (mJ)")
        ax.set_xlabel("tendon stiffness / paper's")
    fs = np.geomspace(min(f), max(f), 50)
    ax.loglog(f, y, "o", label="model")
    ax.loglog(fs, y0 / fs, "k--", lw=0.8, label="prediction ~ 1/x")
    ax.legend(fontsize=8)
    if agent:
        ax2 = axes[1]
        rows = agent["rows"]
        for key in ("E_substrate", "E_storage", "W_muscle"):
            ax2.plot([r["factor"] for r in rows], [np.nan if r[key] is None else r[key] for r in rows], "o-", label=key)
        ax2.set_xscale("log")
        ax2.set_xlabel("factor")
        ax2.set_ylabel("per stride / E_touchdown (agent)")
        ax2.legend(fontsize=8)
    save_figure(fig, path)

