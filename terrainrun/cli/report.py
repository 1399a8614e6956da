"""``terrainrun report``: measure trained agents (or saved rollouts) as Li, Hsieh & Goldman (2012)
measured the animals and write metrics.json, strides.csv, report.md and report.html.

Agents: ``<agents>/<name>/`` for each pure-terrain task (``PURE_TERRAIN_ENV_ID``; the directory is
the id's name, e.g. ``LizardSolid-v2``), each holding model.zip, vecnormalize.pkl, config.yaml.
Each agent runs on its own terrain once per individual of ``sample_individuals(n, seed)`` (the
same individuals on both terrains, as the paper's seven). Two experiments feed the headline
findings: the granular agent on individuals with scaled hind-foot areas (the foot-area finding),
and an agent on the transition track (the transition finding: the transition task's agent, or
the solid agent where there is none). All of it goes into one document that
``analysis.report.write_report`` writes, once, as JSON, Markdown and HTML.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

from terrainrun.envs.registration import PURE_TERRAIN_ENV_ID, TASK_KWARGS, TERRAIN_ENV_ID

AGENT_DIRS = {t: env_id.split("/")[-1] for t, env_id in PURE_TERRAIN_ENV_ID.items()}
TRANSITION_DIR = TERRAIN_ENV_ID["transition"].split("/")[-1]
TRACK_KEYS = ("terrain", "transition_order", "transition_distance_m")   # what makes the transition track
MIN_STRIDE_FREQUENCY_HZ = 5.0     # recording length assumes strides no slower than this
FOOT_AREA_FACTORS = (0.5, 1.0, 2.0)


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="paper-style gait and energetics report (Table 2, Table 3, figures)")
    p.add_argument("--agents", default="agents", help="directory holding " + " and ".join(
        f"{d}/" for d in AGENT_DIRS.values()))
    p.add_argument("--individuals", type=int, default=7, help="number of sampled individuals (default 7)")
    p.add_argument("--strides", type=int, default=6, help="strides analysed per individual (default 6)")
    p.add_argument("--seed", type=int, default=0, help="seed of the individuals and of the episodes")
    p.add_argument("--warmup", type=float, default=1.0, help="seconds discarded at the start (default 1)")
    p.add_argument("--out", default="reports", help="output directory (default reports/)")
    p.add_argument("--rollout", nargs="+", metavar="FILE.npz", help="analyse saved rollouts instead of agents")
    p.add_argument("--save-rollouts", action="store_true", help="also write the recordings to OUT/rollouts/")
    p.add_argument("--granular-model", choices=["paper", "rft"],
                   help="run the agents on this granular force law (default: the one each agent trained on)")
    p.add_argument("--transition", metavar="AGENT_DIR",
                   help=f"agent run on the transition track (default: <agents>/{TRANSITION_DIR} if present, else "
                        "the solid agent; 'none' to skip)")
    p.add_argument("--transition-seconds", type=float, default=2.5, help="recorded time on the transition track, s")
    p.add_argument("--foot-area-factors", type=float, nargs="+", default=list(FOOT_AREA_FACTORS),
                   help="hind-foot area multiples the granular agent runs on (>= 3 distinct for the finding)")
    p.add_argument("--foot-area-individuals", type=int, default=2,
                   help="individuals per foot area (0 skips the foot-area experiment)")
    p.set_defaults(func=run)


def record_seconds(strides: int, warmup_s: float) -> float:
    """Warm-up + (strides + 1) strides at the slowest expected frequency + 0.2 s margin."""
    return warmup_s + (strides + 1) / MIN_STRIDE_FREQUENCY_HZ + 0.2


def find_agents(agents_dir: Path) -> tuple[dict, dict]:
    """{terrain: agent directory} present, and {terrain: reason} missing. Errors name the file."""
    found, missing = {}, {}
    for terrain, name in AGENT_DIRS.items():
        d = agents_dir / name
        if d.is_dir():
            found[terrain] = d
        else:
            missing[terrain] = f"no agent directory {str(d)!r}"
    if not found:
        raise FileNotFoundError("no agent found: looked for " + " and ".join(
            repr(str(agents_dir / n)) for n in AGENT_DIRS.values()) + " (use --agents DIR or --rollout FILE.npz)")
    return found, missing


def load_agents(found: dict) -> dict:
    from terrainrun.training.agents import load_agent

    agents = {}
    for terrain, d in found.items():
        agent = load_agent(d)                      # CheckpointError names the missing / bad file
        if agent.env_id != PURE_TERRAIN_ENV_ID[terrain]:
            raise ValueError(f"{d / 'config.yaml'}: agent is for {agent.env_id!r}, but directory {str(d)!r} "
                             f"must hold a {PURE_TERRAIN_ENV_ID[terrain]!r} agent")
        agents[terrain] = agent
    return agents


def _gait_name(kwargs: dict) -> str | None:
    g = kwargs.get("cpg_gait")
    return g if isinstance(g, str) else None


def record_agents(args, agents: dict, out: Path) -> tuple[dict, dict]:
    import gymnasium as gym
    from tqdm import tqdm

    from terrainrun.analysis.metrics import analyse_individual
    from terrainrun.analysis.recording import record_policy, save_rollout
    from terrainrun.model.morphology import sample_individuals

    individuals = sample_individuals(args.individuals, seed=args.seed)
    seconds = record_seconds(args.strides, args.warmup)
    results: dict = {}
    for terrain, k, ind in tqdm([(t, k, i) for t in agents for k, i in enumerate(individuals)],
                                desc="recording rollouts", unit="rollout"):
        agent = agents[terrain]
        kwargs = dict(agent.env_kwargs, morphology=ind, randomize_morphology=False)
        if args.granular_model:
            kwargs["granular_model"] = args.granular_model
        env = gym.make(agent.env_id, max_episode_steps=None, **kwargs)
        try:
            arrays, meta = record_policy(env.unwrapped, agent.act, seconds, seed=args.seed + k)
        finally:
            env.close()
        meta.update(agent=str(agent.path), individual=k, cpg_gait=_gait_name(agent.env_kwargs))
        label = f"{terrain}_ind{k}"
        if args.save_rollouts:
            save_rollout(out / "rollouts" / f"{label}.npz", arrays, meta)
        results.setdefault(terrain, []).append(analyse_individual(arrays, meta, label, args.warmup, args.strides))
    info = {"source": "agents " + ", ".join(f"{t}: {a.path}" for t, a in agents.items())
            + (f" (granular_model={args.granular_model})" if args.granular_model else ""),
            "individuals": args.individuals, "seed": args.seed, "recorded_s": seconds,
            "warmup_s": args.warmup, "max_strides": args.strides}
    return results, info


def transition_agent(args, agents: dict):
    """(agent on the transition track, note) or (None, reason). The transition task's agent if
    there is one; else the solid agent with the transition track's keywords."""
    from terrainrun.training.agents import load_agent

    choice = args.transition or str(Path(args.agents) / TRANSITION_DIR)
    if choice.lower() == "none":
        return None, "skipped (--transition none)"
    if Path(choice).is_dir():
        agent = load_agent(choice)
        if agent.env_id != TERRAIN_ENV_ID["transition"]:
            raise ValueError(f"{choice}/config.yaml: agent is for {agent.env_id!r}; --transition needs a "
                             f"{TERRAIN_ENV_ID['transition']!r} agent")
        return agent, f"the transition agent {agent.path}"
    if args.transition:
        raise FileNotFoundError(f"--transition: no agent directory {choice!r}")
    if "solid" not in agents:
        return None, f"no agent directory {choice!r} and no solid agent to run on the track"
    track = {k: TASK_KWARGS[TERRAIN_ENV_ID["transition"]][k] for k in TRACK_KEYS}
    solid = agents["solid"]
    return (dataclasses.replace(solid, env_kwargs={**solid.env_kwargs, **track}),
            f"the solid agent {solid.path} on the transition track (no agent directory {choice!r})")


def run_transition_track(args, agents: dict) -> tuple[dict | None, str]:
    from terrainrun.analysis.transition import run_transition
    from terrainrun.model.morphology import sample_individuals

    agent, note = transition_agent(args, agents)
    if agent is None:
        return None, note
    res = run_transition(agent, sample_individuals(args.individuals, seed=args.seed), args.transition_seconds,
                         seed=args.seed, warmup_s=args.warmup)
    res["agent"] = note
    return res, note


def run_foot_area(args, agents: dict) -> tuple[dict | None, str]:
    from tqdm import tqdm

    from terrainrun.experiments.morphology import agent_sweep

    if args.foot_area_individuals == 0:
        return None, "skipped (--foot-area-individuals 0)"
    if "granular" not in agents:
        return None, "no granular agent to run on the scaled feet"
    agent, factors = agents["granular"], sorted(set(args.foot_area_factors))
    with tqdm(total=len(factors) * args.foot_area_individuals, desc="foot-area experiment", unit="run") as bar:
        res = agent_sweep("foot-area", agent, factors, "granular", args.foot_area_individuals,
                          record_seconds(args.strides, args.warmup), args.warmup, args.seed, progress=bar.update)
    return res, (f"the granular agent {agent.path} on {args.foot_area_individuals} individuals per hind-foot area, "
                 f"each individual's area scaled by {', '.join(f'{f:g}' for f in factors)}")


def check_args(args) -> None:
    from terrainrun.cli import checks

    checks.numbers(args, {"individuals": ("integer", 1, 1000), "strides": ("integer", 1, 1000), "seed": ("seed",),
                          "warmup": ("number", 0, 60, {"unit": "s"}),
                          "transition_seconds": ("number", 0, 600, {"lo_open": True, "unit": "s"}),
                          "foot_area_individuals": ("integer", 0, 100)})
    for f in args.foot_area_factors:
        checks.number("--foot-area-factors", f, 0, 100, lo_open=True)


def run(args) -> int:
    from terrainrun.analysis.report import report_from_rollouts, write_report
    from terrainrun.outputs import check_output_dir

    check_args(args)
    out = check_output_dir(args.out, "--out")
    if args.rollout:
        doc = report_from_rollouts(args.rollout, out, args.warmup, args.strides)
    else:
        found, missing = find_agents(Path(args.agents))
        agents = load_agents(found)
        results, info = record_agents(args, agents, out)
        transition, t_note = run_transition_track(args, agents)
        foot_area, f_note = run_foot_area(args, agents)
        runs = (("transition", transition, t_note), ("foot_area", foot_area, f_note))
        reasons = {fid: note for fid, res, note in runs if res is None}     # why the evidence is missing
        notes = {fid: note for fid, res, note in runs if res is not None}   # how it was obtained
        doc = write_report(results, out, missing, info, foot_area, transition, reasons, notes)
    for t, why in doc["missing"].items():
        print(f"terrainrun report: {t} not reported: {why}")
    for f in doc["headline_findings"]:
        print(f"  [{f['status']}] {f['finding'][:90]}")
    c = doc["agreement"]["overall"]
    print(f"  {c['within']} of {c['of']} Table 2/3 entries within the paper's mean +- 1 sd")
    print(f"report written to {out / 'report.html'} (also report.md, metrics.json, strides.csv, figures/)")
    return 0
