"""``terrainrun experiment foot-area|tendon-stiffness``: morphology sweeps (prescribed model and agent).

The sweeps are ``terrainrun.experiments.morphology``'s (``ExperimentOptions``); tqdm's progress
bar is the command's. ``training.agents.load_agent`` is looked up on its module at each call.
"""
from __future__ import annotations

from pathlib import Path

from tqdm import tqdm

from terrainrun.cli.checks import options_from_args
from terrainrun.experiments import morphology as M
from terrainrun.outputs import check_output_dir
from terrainrun.training import agents as training_agents


def add_parser(sub) -> None:
    p = sub.add_parser("experiment", help="morphology sweeps: foot area (sand) and tendon stiffness (board)")
    p.add_argument("name", choices=list(M.EXPERIMENTS), help="which morphology sweep")
    p.add_argument("--factors", type=float, nargs="+",
                   help="multiples of the paper's value (default 0.5..2 for foot area, 0.25..4 for stiffness)")
    p.add_argument("--agent", help="agent directory (default: the shipped granular agent for foot-area,"
                                   " the solid agent for tendon-stiffness); 'none' = prescribed model only")
    p.add_argument("--terrain", choices=list(M.AGENT_TERRAINS), help="terrain for the agent runs")
    p.add_argument("--individuals", type=int, default=3, help="individuals sampled from Table 1")
    p.add_argument("--seconds", type=float, default=3.0, help="simulated time per run, s")
    p.add_argument("--seed", type=int, default=0, help="seed of the individuals and episodes")
    p.add_argument("--out", help="directory for <name>.json and <name>.png")
    p.set_defaults(func=run)


def run(args) -> int:
    options = options_from_args(M.ExperimentOptions, args)
    if options.out:
        check_output_dir(options.out, "--out")
    name, factors = options.name, options.factor_values
    result = M.prescribed_result(name, factors)
    pre = result["prescribed"]
    print(f"{name}, prescribed model: log-log slope {pre['loglog_slope']:+.3f}"
          f" (predicted -1: {pre['prediction']})")
    agent_dir = options.agent_dir
    if agent_dir is not None:
        agent = training_agents.load_agent(agent_dir)
        with tqdm(total=len(factors) * options.individuals, desc=f"{name} with {agent_dir}", unit="run") as bar:
            result["agent"] = M.agent_sweep(name, agent, factors, options.agent_terrain, options.individuals,
                                            options.seconds, seed=options.seed, progress=bar.update)
        for r in result["agent"]["rows"]:
            print(f"  x{r['factor']:<5g} speed {_fmt(r['mean_forward_speed_m_per_s'])} m/s"
                  f"  E_substrate {_fmt(r['E_substrate'])}"
                  f"  E_storage {_fmt(r['E_storage'])}  W_muscle {_fmt(r['W_muscle'])}  falls {r['falls']}")
    if options.out:
        json_path, png_path = M.write_result(result, Path(options.out))
        print(f"wrote {json_path} and {png_path}")
    return 0


def _fmt(v):
    return "  n/a" if v is None else f"{v:.3f}"
