"""``terrainrun report``: measure trained agents (or saved rollouts) as Li, Hsieh & Goldman (2012)
measured the animals and write metrics.json, strides.csv, report.md and report.html.

The source (:func:`report_source`):

* one policy (``--agent DIR``, or by default ``<agents>/LizardMultiTerrain-v5`` where it exists):
  the one agent runs on solid, on granular and on the transition track, once per individual of
  ``sample_individuals(n, seed)`` (the same individuals and episode seeds on every course), so
  Table 2/3, the statistics and the findings compare one lizard across substrates, as the paper
  did. Every v5 task shares one prior and reward, so any agent runs on any course with its own
  keywords and the course's (``terrain``, and the track's ``transition_order`` and
  ``transition_distance_m``). Its strides on the pure new terrain are the transition's steady
  values, and the specialists found in ``<agents>`` (``LizardSolid-v5``, ``LizardGranular-v5``)
  run on their own terrain for ``--specialist-individuals`` of the individuals, side by side
  with it;
* else (or with ``--specialists``) the specialists: ``<agents>/<name>/`` for each pure-terrain
  task (``PURE_TERRAIN_ENV_ID``; the directory is the id's name, e.g. ``LizardSolid-v5``), each
  on its own terrain; the transition track is run by the transition task's agent, or the solid
  agent where there is none;
* or saved rollouts (``--rollout``).

Agent directories hold model.zip, vecnormalize.pkl and config.yaml. The foot-area experiment
(the finding that a larger foot sinks less) runs the granular agent (the one policy, on a
one-policy report) on individuals with scaled hind-foot areas. All of it goes into one document
that ``analysis.report.write_report`` writes, once, as JSON, Markdown and HTML.
"""
from __future__ import annotations

import argparse
import dataclasses
import tempfile
import textwrap
from pathlib import Path

from terrainrun.envs.registration import PURE_TERRAIN_ENV_ID, TASK_KWARGS, TERRAIN_ENV_ID, course_kwargs

AGENT_DIRS = {t: env_id.split("/")[-1] for t, env_id in PURE_TERRAIN_ENV_ID.items()}
TRANSITION_DIR = TERRAIN_ENV_ID["transition"].split("/")[-1]
MULTI_DIR = TERRAIN_ENV_ID["multi"].split("/")[-1]        # the default one-policy source
TRACK_KEYS = ("terrain", "transition_order", "transition_distance_m")   # what makes the transition track
TRANSITION_ORDERS = ("solid_to_granular", "granular_to_solid")
DEFAULT_ORDER = TASK_KWARGS[TERRAIN_ENV_ID["transition"]]["transition_order"]
SPECIALIST_INDIVIDUALS = 3        # individuals per specialist beside a one-policy report
MIN_STRIDE_FREQUENCY_HZ = 5.0     # recording length assumes strides no slower than this
FOOT_AREA_FACTORS = (0.5, 1.0, 2.0)
SETS = 5                          # sets of individuals an agent report measures (the spread of its figures)
CONSOLE_WIDTH = 100               # the console summary wraps at word boundaries within this width


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="paper-style gait and energetics report (Table 2, Table 3, figures)")
    p.add_argument("--agent", metavar="AGENT_DIR",
                   help="one agent run on solid, granular and the transition track (a report on one lizard; "
                        f"default: <agents>/{MULTI_DIR} if present, else the specialists)")
    p.add_argument("--agents", default="agents", help="directory of the agents: " + ", ".join(
        f"{d}/" for d in AGENT_DIRS.values()) + f" (the specialists), {MULTI_DIR}/ (one policy)")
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
    p.add_argument("--granular-model", choices=["paper", "rft"],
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


def record_seconds(strides: int, warmup_s: float) -> float:
    """Warm-up + (strides + 1) strides at the slowest expected frequency + 0.2 s margin."""
    return warmup_s + (strides + 1) / MIN_STRIDE_FREQUENCY_HZ + 0.2


def report_source(args) -> tuple[str, Path | None]:
    """("rollouts", None), ("agent", directory of the one policy) or ("specialists", None): saved
    rollouts with ``--rollout``; the one agent of ``--agent``; else ``<agents>/LizardMultiTerrain-v5``
    where that directory exists (unless ``--specialists``); else the specialists."""
    from terrainrun.config import ConfigError

    if args.rollout and (args.agent or args.specialists):
        raise ConfigError(f"--rollout has value {args.rollout!r}; allowed: without --agent and --specialists "
                          "(saved rollouts are the source)")
    if args.agent and args.specialists:
        raise ConfigError(f"--agent has value {args.agent!r}; allowed: without --specialists (one source)")
    if args.rollout:
        return "rollouts", None
    if args.agent:
        return "agent", Path(args.agent)
    multi = Path(args.agents) / MULTI_DIR
    if not args.specialists and multi.is_dir():
        return "agent", multi
    return "specialists", None


def load_source_agent(directory: Path):
    """The one policy of a one-agent report (any v5 id: every task shares prior and reward)."""
    from terrainrun.training.agents import load_agent

    return load_agent(directory)                    # CheckpointError names the missing / bad file


def on_course(agent, terrain: str, track: dict | None = None, granular_model: str | None = None):
    """``agent`` with its env keywords set for one course: ``terrain`` (and the track's keys for
    the transition), and ``granular_model`` where one is forced."""
    kw = course_kwargs({**agent.env_kwargs, **(track or {})}, terrain)
    if granular_model:
        kw["granular_model"] = granular_model
    return dataclasses.replace(agent, env_kwargs=kw)


def track_keywords(order: str | None = None, base: dict | None = None) -> dict:
    """The transition track's keywords: ``base``'s (a transition agent's) or the registered
    transition task's, with ``order`` over them."""
    base = base if base is not None else TASK_KWARGS[TERRAIN_ENV_ID["transition"]]
    track = {k: base[k] for k in TRACK_KEYS if k in base}
    track["terrain"] = "transition"
    if order:
        track["transition_order"] = order
    return track


def find_specialists(agents_dir: Path) -> tuple[dict, dict]:
    """{terrain: specialist agent directory} present, and {terrain: reason} missing."""
    found, missing = {}, {}
    for terrain, name in AGENT_DIRS.items():
        d = agents_dir / name
        if d.is_dir():
            found[terrain] = d
        else:
            missing[terrain] = f"no agent directory {str(d)!r}"
    return found, missing


def find_agents(agents_dir: Path) -> tuple[dict, dict]:
    """{terrain: agent directory} present, and {terrain: reason} missing; at least one. Errors
    name the file."""
    found, missing = find_specialists(agents_dir)
    if not found:
        raise FileNotFoundError("no agent found: looked for " + " and ".join(
            repr(str(agents_dir / n)) for n in AGENT_DIRS.values()) + f" and {str(agents_dir / MULTI_DIR)!r} (use "
            "--agent DIR, --agents DIR or --rollout FILE.npz)")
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


def record_agents(args, agents: dict, out: Path, individuals: list | None = None,
                  save_prefix: str = "") -> tuple[dict, dict]:
    """Record ``agents[terrain]`` (an agent whose env keywords are set for that course,
    :func:`on_course`) on its terrain once per individual (default: ``--individuals`` sampled with
    ``--seed``; episode seed ``--seed + k``) and measure each rollout. Labels ``<terrain>_ind<k>``
    (the same for the same individual, whichever agent ran)."""
    import gymnasium as gym
    from tqdm import tqdm

    from terrainrun.analysis.metrics import analyse_individual
    from terrainrun.analysis.recording import record_policy, save_rollout
    from terrainrun.model.morphology import sample_individuals

    if individuals is None:
        individuals = sample_individuals(args.individuals, seed=args.seed)
    seconds = record_seconds(args.strides, args.warmup)
    results: dict = {}
    for terrain, k, ind in tqdm([(t, k, i) for t in agents for k, i in enumerate(individuals)],
                                desc=f"recording {save_prefix.replace('_', ' ')}rollouts", unit="rollout"):
        agent = agents[terrain]
        kwargs = dict(course_kwargs(agent.env_kwargs, terrain), morphology=ind, randomize_morphology=False)
        env = gym.make(TERRAIN_ENV_ID[terrain], max_episode_steps=None, **kwargs)
        try:
            arrays, meta = record_policy(env.unwrapped, agent.act, seconds, seed=args.seed + k)
        finally:
            env.close()
        meta.update(agent=str(agent.path), individual=k, cpg_gait=_gait_name(agent.env_kwargs))
        label = f"{terrain}_ind{k}"
        if args.save_rollouts:
            save_rollout(out / "rollouts" / f"{save_prefix}{label}.npz", arrays, meta)
        results.setdefault(terrain, []).append(analyse_individual(arrays, meta, label, args.warmup, args.strides))
    info = {"source": "agents " + ", ".join(f"{t}: {a.path}" for t, a in agents.items())
            + (f" (granular_model={args.granular_model})" if args.granular_model else ""),
            "individuals": len(individuals), "seed": args.seed, "recorded_s": seconds,
            "warmup_s": args.warmup, "max_strides": args.strides}
    return results, info


def same_policy(a, b) -> bool:
    """Whether two agents are one policy with one set of keywords apart from the course."""
    def kw(x):
        return {k: v for k, v in x.env_kwargs.items() if k not in TRACK_KEYS}
    return a is not None and b is not None and Path(a.path) == Path(b.path) and kw(a) == kw(b)


def transition_agent(args, agents: dict, source=None):
    """(agent on the transition track, note) or (None, reason). ``--transition DIR`` if given;
    else the one policy ``source`` of a one-agent report; else the transition task's agent if
    there is one; else the solid agent with the transition track's keywords."""
    from terrainrun.training.agents import load_agent

    if args.transition and args.transition.lower() == "none":
        return None, "skipped (--transition none)"
    if source is not None and not args.transition:
        return (on_course(source, "transition", track_keywords(args.transition_order), args.granular_model),
                f"the report's agent {source.path} on the transition track")
    choice = args.transition or str(Path(args.agents) / TRANSITION_DIR)
    if Path(choice).is_dir():
        agent = load_agent(choice)
        if agent.env_id != TERRAIN_ENV_ID["transition"]:
            raise ValueError(f"{choice}/config.yaml: agent is for {agent.env_id!r}; --transition needs a "
                             f"{TERRAIN_ENV_ID['transition']!r} agent")
        return (on_course(agent, "transition", track_keywords(args.transition_order, agent.env_kwargs),
                          args.granular_model), f"the transition agent {agent.path}")
    if args.transition:
        raise FileNotFoundError(f"--transition: no agent directory {choice!r}")
    if "solid" not in agents:
        return None, f"no agent directory {choice!r} and no solid agent to run on the track"
    solid = agents["solid"]
    return (on_course(solid, "transition", track_keywords(args.transition_order), args.granular_model),
            f"the solid agent {solid.path} on the transition track (no agent directory {choice!r})")


def run_transition_track(args, agents: dict, results: dict, source=None) -> tuple[dict | None, str]:
    """The transition track (``transition_agent``); where the agent that recorded the report's
    pure new terrain is the same policy, its strides there are the steady values (no second
    recording)."""
    from terrainrun.analysis.transition import new_terrain_of, run_transition
    from terrainrun.model.morphology import sample_individuals

    agent, note = transition_agent(args, agents, source)
    if agent is None:
        return None, note
    new = new_terrain_of(agent.env_kwargs.get("transition_order", "solid_to_granular"))
    steady_rows = steady_source = None
    if same_policy(agent, agents.get(new)) and len(results.get(new, [])) == args.individuals:
        steady_rows = [i["rows"] for i in results[new]]
        steady_source = (f"the report's own strides of the same agent on pure {new} (the same individuals and "
                         "episode seeds)")
    res = run_transition(agent, sample_individuals(args.individuals, seed=args.seed), args.transition_seconds,
                         seed=args.seed, warmup_s=args.warmup, steady_rows=steady_rows, steady_source=steady_source)
    res["agent"] = note
    return res, note


def run_specialists(args, source, out: Path) -> tuple[dict | None, str]:
    """The specialists of ``<agents>`` beside the one policy ``source``: each on its own terrain,
    on the report's first ``--specialist-individuals`` individuals. Returns ({"results", "missing",
    "agents"}, note) or (None, why not)."""
    from terrainrun.model.morphology import sample_individuals
    from terrainrun.training.agents import load_agent
    from terrainrun.training.checkpoints import CheckpointError

    n = min(args.specialist_individuals, args.individuals)
    if n == 0:
        return None, "skipped (--specialist-individuals 0)"
    found, missing = find_specialists(Path(args.agents))
    agents = {}
    for terrain, d in found.items():
        if Path(d).resolve() == Path(source.path).resolve():
            missing[terrain] = f"{d} is the report's agent itself"
            continue
        try:
            agent = load_agent(d)
        except (CheckpointError, ValueError) as err:
            missing[terrain] = f"{d}: could not be loaded: {err}"
            continue
        if agent.env_id != PURE_TERRAIN_ENV_ID[terrain]:
            missing[terrain] = (f"{d / 'config.yaml'}: agent is for {agent.env_id!r}, not "
                                f"{PURE_TERRAIN_ENV_ID[terrain]!r}")
            continue
        agents[terrain] = on_course(agent, terrain, granular_model=args.granular_model)
    if not agents:
        return None, "no specialist agent: " + "; ".join(f"{t}: {why}" for t, why in missing.items())
    inds = sample_individuals(args.individuals, seed=args.seed)[:n]
    results, _ = record_agents(args, agents, out, inds, save_prefix="specialist_")
    return ({"results": results, "missing": missing, "agents": {t: str(a.path) for t, a in agents.items()}},
            f"specialists on the report's first {n} individuals: " + ", ".join(f"{t}: {a.path}"
                                                                              for t, a in agents.items()))


def run_foot_area(args, agents: dict, who: str = "the granular agent") -> tuple[dict | None, str]:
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
    return res, (f"{who} {agent.path} on {args.foot_area_individuals} individuals per hind-foot area, "
                 f"each individual's area scaled by {', '.join(f'{f:g}' for f in factors)}")


def check_args(args) -> None:
    from terrainrun.cli import checks
    from terrainrun.config import ConfigError

    checks.numbers(args, {"individuals": ("integer", 1, 1000), "strides": ("integer", 1, 1000), "seed": ("seed",),
                          "warmup": ("number", 0, 60, {"unit": "s"}),
                          "transition_seconds": ("number", 0, 600, {"lo_open": True, "unit": "s"}),
                          "foot_area_individuals": ("integer", 0, 100),
                          "specialist_individuals": ("integer", 0, 1000)})
    checks.integer("--sets", args.sets, 1, 100)
    if args.sets is not None and args.sets > 1 and args.rollout:
        raise ConfigError(f"--sets has value {args.sets}; saved rollouts (--rollout) are one set: allowed with "
                          "--rollout: 1")
    from terrainrun.analysis.spread import set_seeds
    n_sets = args.sets or SETS
    last = set_seeds(args.seed, n_sets)[-1]
    if last > checks.MAX_SEED:
        raise ConfigError(f"--seed has value {args.seed}; with --sets {n_sets} its last set's seed "
                          f"{last} exceeds {checks.MAX_SEED}: allowed: --seed <= "
                          f"{checks.MAX_SEED - (last - args.seed)}")
    for f in args.foot_area_factors:
        checks.number("--foot-area-factors", f, 0, 100, lo_open=True)


def report_agents(args, out: Path) -> dict:
    """The report on agents, on ``--sets`` sets of individuals: the sets after the first are
    measured first (their documents kept, their files in a temporary directory), then the first
    set is written to ``out`` with the spread over all of them (:mod:`terrainrun.analysis.spread`)."""
    from terrainrun.analysis.spread import set_seeds

    seeds = set_seeds(args.seed, args.sets or SETS)
    others = []
    with tempfile.TemporaryDirectory(prefix="terrainrun-report-sets-") as tmp:
        for seed in seeds[1:]:
            print(f"terrainrun report: set of individuals with seed {seed} ({len(others) + 2} of {len(seeds)})")
            other = argparse.Namespace(**{**vars(args), "seed": seed, "save_rollouts": False})
            others.append(report_one_set(other, Path(tmp) / f"seed_{seed}"))
    return report_one_set(args, out, (seeds, others))


def report_one_set(args, out: Path, other_sets: tuple[list, list] | None = None) -> dict:
    """The report on agents for one set of individuals (``--seed``): one policy (``kind ==
    "agent"``) or the specialists; ``other_sets`` = (every set's seed, the other sets' documents)."""
    from terrainrun.analysis.report import write_report

    kind, directory = report_source(args)
    source = specialists = None
    if kind == "agent":
        source = load_source_agent(directory)
        agents = {t: on_course(source, t, granular_model=args.granular_model) for t in AGENT_DIRS}
        missing: dict = {}
    else:
        found, missing = find_agents(Path(args.agents))
        agents = {t: on_course(a, t, granular_model=args.granular_model) for t, a in load_agents(found).items()}
    results, info = record_agents(args, agents, out)
    if source is not None:
        info["source"] = (f"one agent on every course: {source.path} ({source.env_id}) on solid, granular and the "
                          "transition track" + (f" (granular_model={args.granular_model})" if args.granular_model
                                                else ""))
    transition, t_note = run_transition_track(args, agents, results, source)
    foot_area, f_note = run_foot_area(args, agents, "the granular agent" if source is None else "the report's agent")
    runs = [("transition", transition, t_note), ("foot_area", foot_area, f_note)]
    if source is not None:
        specialists, s_note = run_specialists(args, source, out)
        runs.append(("specialists", specialists, s_note))
    reasons = {fid: note for fid, res, note in runs if res is None}     # why the evidence is missing
    notes = {fid: note for fid, res, note in runs if res is not None}   # how it was obtained
    return write_report(results, out, missing, info, foot_area, transition, reasons, notes, specialists, other_sets)


def read_reference(path: str | None) -> dict | None:
    """The metrics.json of ``--against`` (checked before any work: readable, with a spread over >= 2 sets)."""
    import json

    from terrainrun.config import ConfigError

    if path is None:
        return None
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise ConfigError(f"--against has value {path!r}; allowed: a report's metrics.json ({e})") from None
    sp = doc.get("spread") if isinstance(doc, dict) else None
    if not isinstance(sp, dict) or sp.get("n_sets", 0) < 2:
        raise ConfigError(f"--against has value {path!r}: it has no spread over sets of individuals; allowed: the "
                          "metrics.json of a report made with --sets 2 or more")
    return doc


def comparison_lines(mine: dict, reference: dict, path: str) -> list[str]:
    """The console comparison of this report's spread with ``--against``'s."""
    from terrainrun.analysis.spread import compare_spreads

    c = compare_spreads(mine, reference)
    lines = [f"  against {path} ({reference['n_sets']} sets; here {mine['n_sets']}):"]
    for name, here, there, ok in c["headline"]:
        lines.append(f"    {'agrees' if ok else 'DIFFERS'}: {name}: {here} here, {there} there")
    apart = c["entries_apart"]
    lines.append(f"    entries whose ranges over the sets do not overlap: {len(apart)} of {c['entries_compared']} "
                 f"(by chance about {c['chance_apart'] * c['entries_compared']:.1f} expected)"
                 + (f": {', '.join(apart)}" if apart else ""))
    return lines


def summary_lines(doc: dict, width: int = CONSOLE_WIDTH) -> list[str]:
    """The console summary: each headline finding with its verdict (whole, wrapped on word
    boundaries; continuation lines indented under the text), then the agreement count and, over
    several sets of individuals, its range and the findings whose verdict flips."""
    from terrainrun.analysis.spread import range_text
    lines = []
    for f in doc["headline_findings"]:
        head = f"  [{f['status']}] "
        lines += textwrap.wrap(f["finding"], width, initial_indent=head, subsequent_indent=" " * len(head),
                               break_long_words=False, break_on_hyphens=False)
    c = doc["agreement"]["overall"]
    lines.append(f"  {c['within']} of {c['of']} Table 2/3 entries within the paper's mean ± 1 sd")
    sp = doc.get("spread")
    if sp and sp["n_sets"] > 1:
        flips = [fid for fid, f in sp["findings"].items() if f["flips"]]
        lines.append(f"  over {sp['n_sets']} sets of individuals (seeds {', '.join(map(str, sp['seeds']))}): "
                     f"{range_text(sp['agreement']['overall'])} of {c['of']} entries within 1 sd, "
                     f"{range_text(sp['findings_reproduced'])} of {sp['findings_reproduced']['of']} findings "
                     f"reproduced; verdicts that flip: {', '.join(flips) or 'none'}")
    return lines


def run(args) -> int:
    from terrainrun.analysis.report import report_from_rollouts
    from terrainrun.outputs import check_output_dir

    check_args(args)
    kind, _ = report_source(args)                      # conflicting sources fail before any work
    reference = read_reference(args.against)
    out = check_output_dir(args.out, "--out")
    if kind == "rollouts":
        doc = report_from_rollouts(args.rollout, out, args.warmup, args.strides)
    else:
        doc = report_agents(args, out)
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
