"""The report on trained agents (or saved rollouts), measured as Li, Hsieh & Goldman (2012)
measured the animals: what ``terrainrun report`` runs (:func:`build_report`, on a
:class:`ReportOptions`), before ``analysis.report.write_report`` writes metrics.json,
strides.csv, report.md and report.html.

The source (:func:`report_source`):

* one policy (``agent``, or by default ``<agents>/LizardMultiTerrain-v5`` where it exists):
  the one agent runs on solid, on granular and on the transition track, once per individual of
  ``sample_individuals(n, seed)`` (the same individuals and episode seeds on every course), so
  Table 2/3, the statistics and the findings compare one lizard across substrates, as the paper
  did. Every v5 task shares one prior and reward, so any agent runs on any course with its own
  keywords and the course's (``terrain``, and the track's ``transition_order`` and
  ``transition_distance_m``). Its strides on the pure new terrain are the transition's steady
  values, and the specialists found in ``<agents>`` (``LizardSolid-v5``, ``LizardGranular-v5``)
  run on their own terrain for ``specialist_individuals`` of the individuals, side by side
  with it;
* else (or with ``specialists``) the specialists: ``<agents>/<name>/`` for each pure-terrain
  task (``PURE_TERRAIN_ENV_ID``; the directory is the id's name, e.g. ``LizardSolid-v5``), each
  on its own terrain; the transition track is run by the transition task's agent, or the solid
  agent where there is none;
* or saved rollouts (``rollout``).

Agent directories hold model.zip, vecnormalize.pkl and config.yaml. The foot-area experiment
(the finding that a larger foot sinks less) runs the granular agent (the one policy, on a
one-policy report) on individuals with scaled hind-foot areas. All of it goes into one document
that ``analysis.report.write_report`` writes, once, as JSON, Markdown and HTML.

The options are named as the command line names them (``individuals`` is ``--individuals``), and
so are their errors.

Imports kept inside functions: ``terrainrun.analysis.report`` (matplotlib and pandas, about a
second) where the report is written; ``terrainrun.analysis.metrics`` (pandas) where a rollout is
measured; ``terrainrun --help`` imports this module for the command's defaults.
``training.agents.load_agent`` is looked up on its module at each call (the tests replace it).
"""
from __future__ import annotations

import dataclasses
import json
import tempfile
import textwrap
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
from tqdm import tqdm

from terrainrun.analysis import recording
from terrainrun.analysis.spread import compare_spreads, range_text, set_seeds
from terrainrun.analysis.transition import new_terrain_of, run_transition
from terrainrun.config import MAX_SEED, ConfigError, check_integer, check_number, check_options
from terrainrun.envs.registration import (
    PURE_TERRAIN_ENV_ID,
    TASK_KWARGS,
    TERRAIN_ENV_ID,
    course_kwargs,
    registered_versions,
    same_version_env_id,
    terrain_env_id,
)
from terrainrun.experiments.morphology import agent_sweep
from terrainrun.model.morphology import sample_individuals
from terrainrun.outputs import check_output_dir
from terrainrun.training import agents as training_agents
from terrainrun.training.files import CheckpointError

AGENT_DIRS = {t: env_id.split("/")[-1] for t, env_id in PURE_TERRAIN_ENV_ID.items()}   # v5's, as shipped
TRANSITION_DIR = TERRAIN_ENV_ID["transition"].split("/")[-1]
MULTI_DIR = TERRAIN_ENV_ID["multi"].split("/")[-1]        # the default one-policy source
TRACK_KEYS = ("terrain", "transition_order", "transition_distance_m")   # what makes the transition track
TRANSITION_ORDERS = ("solid_to_granular", "granular_to_solid")
GRANULAR_MODELS = ("paper", "rft")
DEFAULT_ORDER = TASK_KWARGS[TERRAIN_ENV_ID["transition"]]["transition_order"]
SPECIALIST_INDIVIDUALS = 3        # individuals per specialist beside a one-policy report
MIN_STRIDE_FREQUENCY_HZ = 5.0     # recording length assumes strides no slower than this
FOOT_AREA_FACTORS = (0.5, 1.0, 2.0)
SETS = 5                          # sets of individuals an agent report measures (the spread of its figures)
CONSOLE_WIDTH = 100               # the console summary wraps at word boundaries within this width


@dataclass(frozen=True)
class ReportOptions:
    """What a report measures (the fields are ``terrainrun report``'s options, same names and
    defaults); checked when constructed, each error naming the option, its value and what is
    allowed."""
    agent: str | None = None                  # the one policy's directory
    agents: str = "agents"                    # directory of the specialists and the multi-terrain agent
    specialists: bool = False                 # report the specialists even where the multi-terrain agent exists
    specialist_individuals: int = SPECIALIST_INDIVIDUALS
    individuals: int = 7
    strides: int = 6                          # strides analysed per individual
    seed: int = 0                             # seed of the individuals and of the episodes
    sets: int | None = None                   # sets of individuals (None: SETS)
    against: str | None = None                # another report's metrics.json to compare the spread with
    warmup: float = 1.0                       # seconds discarded at the start
    out: str = "reports"
    rollout: tuple[str, ...] | None = None    # saved rollouts instead of agents
    save_rollouts: bool = False
    granular_model: str | None = None         # force this granular law (None: each agent's own)
    transition: str | None = None             # agent on the transition track ('none': skip)
    transition_order: str | None = None
    transition_seconds: float = 2.5
    foot_area_factors: tuple[float, ...] = FOOT_AREA_FACTORS
    foot_area_individuals: int = 2
    env_version: str = "v5"                  # the version of the agents in ``agents`` (their directory names)

    def __post_init__(self):
        if self.rollout is not None:
            object.__setattr__(self, "rollout", tuple(self.rollout))
        object.__setattr__(self, "foot_area_factors", tuple(self.foot_area_factors))
        check_options(self, {"individuals": ("integer", 1, 1000), "strides": ("integer", 1, 1000), "seed": ("seed",),
                             "warmup": ("number", 0, 60, {"unit": "s"}),
                             "transition_seconds": ("number", 0, 600, {"lo_open": True, "unit": "s"}),
                             "foot_area_individuals": ("integer", 0, 100),
                             "specialist_individuals": ("integer", 0, 1000)})
        check_integer("--sets", self.sets, 1, 100)
        if self.sets is not None and self.sets > 1 and self.rollout:
            raise ConfigError(f"--sets has value {self.sets}; saved rollouts (--rollout) are one set: allowed with "
                              "--rollout: 1")
        n_sets = self.sets or SETS
        last = set_seeds(self.seed, n_sets)[-1]
        if last > MAX_SEED:
            raise ConfigError(f"--seed has value {self.seed}; with --sets {n_sets} its last set's seed "
                              f"{last} exceeds {MAX_SEED}: allowed: --seed <= {MAX_SEED - (last - self.seed)}")
        for f in self.foot_area_factors:
            check_number("--foot-area-factors", f, 0, 100, lo_open=True)
        for flag, value, allowed in (("--granular-model", self.granular_model, GRANULAR_MODELS),
                                     ("--transition-order", self.transition_order, TRANSITION_ORDERS),
                                     ("--env-version", self.env_version, registered_versions())):
            if value is not None and value not in allowed:
                raise ConfigError(f"{flag} has value {value!r}; allowed: {', '.join(allowed)}")


def dir_name(terrain: str, version: str = "v5") -> str:
    """The agent directory's name of ``terrain``'s id at ``version`` (e.g. ``LizardSolid-v6``)."""
    return terrain_env_id(terrain, version).split("/")[-1]


def record_seconds(strides: int, warmup_s: float) -> float:
    """Warm-up + (strides + 1) strides at the slowest expected frequency + 0.2 s margin."""
    return warmup_s + (strides + 1) / MIN_STRIDE_FREQUENCY_HZ + 0.2


def report_source(options: ReportOptions) -> tuple[str, Path | None]:
    """("rollouts", None), ("agent", directory of the one policy) or ("specialists", None): saved
    rollouts with ``rollout``; the one agent of ``agent``; else ``<agents>/LizardMultiTerrain-v5``
    where that directory exists (unless ``specialists``); else the specialists."""
    if options.rollout and (options.agent or options.specialists):
        raise ConfigError(f"--rollout has value {list(options.rollout)!r}; allowed: without --agent and "
                          "--specialists (saved rollouts are the source)")
    if options.agent and options.specialists:
        raise ConfigError(f"--agent has value {options.agent!r}; allowed: without --specialists (one source)")
    if options.rollout:
        return "rollouts", None
    if options.agent:
        return "agent", Path(options.agent)
    multi = Path(options.agents) / dir_name("multi", options.env_version)
    if not options.specialists and multi.is_dir():
        return "agent", multi
    return "specialists", None


def load_source_agent(directory: Path):
    """The one policy of a one-agent report (any v5 id: every task shares prior and reward)."""
    return training_agents.load_agent(directory)     # CheckpointError names the missing / bad file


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


def find_specialists(agents_dir: Path, version: str = "v5") -> tuple[dict, dict]:
    """{terrain: specialist agent directory} present, and {terrain: reason} missing (the
    directories named as ``version``'s ids)."""
    found, missing = {}, {}
    for terrain in AGENT_DIRS:
        d = agents_dir / dir_name(terrain, version)
        if d.is_dir():
            found[terrain] = d
        else:
            missing[terrain] = f"no agent directory {str(d)!r}"
    return found, missing


def find_agents(agents_dir: Path, version: str = "v5") -> tuple[dict, dict]:
    """{terrain: agent directory} present, and {terrain: reason} missing; at least one. Errors
    name the file."""
    found, missing = find_specialists(agents_dir, version)
    if not found:
        raise FileNotFoundError("no agent found: looked for " + " and ".join(
            repr(str(agents_dir / dir_name(t, version))) for t in AGENT_DIRS)
            + f" and {str(agents_dir / dir_name('multi', version))!r} (use "
            "--agent DIR, --agents DIR or --rollout FILE.npz)")
    return found, missing


def load_agents(found: dict, version: str = "v5") -> dict:
    agents = {}
    for terrain, d in found.items():
        agent = training_agents.load_agent(d)        # CheckpointError names the missing / bad file
        if agent.env_id != terrain_env_id(terrain, version):
            raise ValueError(f"{d / 'config.yaml'}: agent is for {agent.env_id!r}, but directory {str(d)!r} "
                             f"must hold a {terrain_env_id(terrain, version)!r} agent")
        agents[terrain] = agent
    return agents


def _gait_name(kwargs: dict) -> str | None:
    g = kwargs.get("cpg_gait")
    return g if isinstance(g, str) else None


def record_agents(options: ReportOptions, agents: dict, out: Path, individuals: list | None = None,
                  save_prefix: str = "") -> tuple[dict, dict]:
    """Record ``agents[terrain]`` (an agent whose env keywords are set for that course,
    :func:`on_course`) on its terrain once per individual (default: ``individuals`` sampled with
    ``seed``; episode seed ``seed + k``) and measure each rollout. Labels ``<terrain>_ind<k>``
    (the same for the same individual, whichever agent ran)."""
    from terrainrun.analysis.metrics import analyse_individual

    o = options
    if individuals is None:
        individuals = sample_individuals(o.individuals, seed=o.seed)
    seconds = record_seconds(o.strides, o.warmup)
    results: dict = {}
    for terrain, k, ind in tqdm([(t, k, i) for t in agents for k, i in enumerate(individuals)],
                                desc=f"recording {save_prefix.replace('_', ' ')}rollouts", unit="rollout"):
        agent = agents[terrain]
        kwargs = dict(course_kwargs(agent.env_kwargs, terrain), morphology=ind, randomize_morphology=False)
        env = gym.make(same_version_env_id(agent.env_id, terrain), max_episode_steps=None, **kwargs)
        try:
            arrays, meta = recording.record_policy(env.unwrapped, agent.act, seconds, seed=o.seed + k)
        finally:
            env.close()
        meta.update(agent=str(agent.path), individual=k, cpg_gait=_gait_name(agent.env_kwargs))
        label = f"{terrain}_ind{k}"
        if o.save_rollouts:
            recording.save_rollout(out / "rollouts" / f"{save_prefix}{label}.npz", arrays, meta)
        results.setdefault(terrain, []).append(analyse_individual(arrays, meta, label, o.warmup, o.strides))
    info = {"source": "agents " + ", ".join(f"{t}: {a.path}" for t, a in agents.items())
            + (f" (granular_model={o.granular_model})" if o.granular_model else ""),
            "individuals": len(individuals), "seed": o.seed, "recorded_s": seconds,
            "warmup_s": o.warmup, "max_strides": o.strides}
    return results, info


def same_policy(a, b) -> bool:
    """Whether two agents are one policy with one set of keywords apart from the course."""
    def kw(x):
        return {k: v for k, v in x.env_kwargs.items() if k not in TRACK_KEYS}
    return a is not None and b is not None and Path(a.path) == Path(b.path) and kw(a) == kw(b)


def transition_agent(options: ReportOptions, agents: dict, source=None):
    """(agent on the transition track, note) or (None, reason). ``transition`` (a directory) if
    given; else the one policy ``source`` of a one-agent report; else the transition task's agent
    if there is one; else the solid agent with the transition track's keywords."""
    o = options
    if o.transition and o.transition.lower() == "none":
        return None, "skipped (--transition none)"
    if source is not None and not o.transition:
        return (on_course(source, "transition", track_keywords(o.transition_order), o.granular_model),
                f"the report's agent {source.path} on the transition track")
    choice = o.transition or str(Path(o.agents) / dir_name("transition", o.env_version))
    if Path(choice).is_dir():
        agent = training_agents.load_agent(choice)
        if agent.env_id != terrain_env_id("transition", o.env_version):
            raise ValueError(f"{choice}/config.yaml: agent is for {agent.env_id!r}; --transition needs a "
                             f"{terrain_env_id('transition', o.env_version)!r} agent")
        return (on_course(agent, "transition", track_keywords(o.transition_order, agent.env_kwargs),
                          o.granular_model), f"the transition agent {agent.path}")
    if o.transition:
        raise FileNotFoundError(f"--transition: no agent directory {choice!r}")
    if "solid" not in agents:
        return None, f"no agent directory {choice!r} and no solid agent to run on the track"
    solid = agents["solid"]
    return (on_course(solid, "transition", track_keywords(o.transition_order), o.granular_model),
            f"the solid agent {solid.path} on the transition track (no agent directory {choice!r})")


def run_transition_track(options: ReportOptions, agents: dict, results: dict,
                         source=None) -> tuple[dict | None, str]:
    """The transition track (``transition_agent``); where the agent that recorded the report's
    pure new terrain is the same policy, its strides there are the steady values (no second
    recording)."""
    o = options
    agent, note = transition_agent(o, agents, source)
    if agent is None:
        return None, note
    new = new_terrain_of(agent.env_kwargs.get("transition_order", "solid_to_granular"))
    steady_rows = steady_source = None
    if same_policy(agent, agents.get(new)) and len(results.get(new, [])) == o.individuals:
        steady_rows = [i["rows"] for i in results[new]]
        steady_source = (f"the report's own strides of the same agent on pure {new} (the same individuals and "
                         "episode seeds)")
    res = run_transition(agent, sample_individuals(o.individuals, seed=o.seed), o.transition_seconds,
                         seed=o.seed, warmup_s=o.warmup, steady_rows=steady_rows, steady_source=steady_source)
    res["agent"] = note
    return res, note


def run_specialists(options: ReportOptions, source, out: Path) -> tuple[dict | None, str]:
    """The specialists of ``<agents>`` beside the one policy ``source``: each on its own terrain,
    on the report's first ``specialist_individuals`` individuals. Returns ({"results", "missing",
    "agents"}, note) or (None, why not)."""
    o = options
    n = min(o.specialist_individuals, o.individuals)
    if n == 0:
        return None, "skipped (--specialist-individuals 0)"
    found, missing = find_specialists(Path(o.agents), o.env_version)
    agents = {}
    for terrain, d in found.items():
        if Path(d).resolve() == Path(source.path).resolve():
            missing[terrain] = f"{d} is the report's agent itself"
            continue
        try:
            agent = training_agents.load_agent(d)
        except (CheckpointError, ValueError) as err:
            missing[terrain] = f"{d}: could not be loaded: {err}"
            continue
        if agent.env_id != terrain_env_id(terrain, o.env_version):
            missing[terrain] = (f"{d / 'config.yaml'}: agent is for {agent.env_id!r}, not "
                                f"{terrain_env_id(terrain, o.env_version)!r}")
            continue
        agents[terrain] = on_course(agent, terrain, granular_model=o.granular_model)
    if not agents:
        return None, "no specialist agent: " + "; ".join(f"{t}: {why}" for t, why in missing.items())
    inds = sample_individuals(o.individuals, seed=o.seed)[:n]
    results, _ = record_agents(o, agents, out, inds, save_prefix="specialist_")
    return ({"results": results, "missing": missing, "agents": {t: str(a.path) for t, a in agents.items()}},
            f"specialists on the report's first {n} individuals: " + ", ".join(f"{t}: {a.path}"
                                                                              for t, a in agents.items()))


def run_foot_area(options: ReportOptions, agents: dict, who: str = "the granular agent") -> tuple[dict | None, str]:
    o = options
    if o.foot_area_individuals == 0:
        return None, "skipped (--foot-area-individuals 0)"
    if "granular" not in agents:
        return None, "no granular agent to run on the scaled feet"
    agent, factors = agents["granular"], sorted(set(o.foot_area_factors))
    with tqdm(total=len(factors) * o.foot_area_individuals, desc="foot-area experiment", unit="run") as bar:
        res = agent_sweep("foot-area", agent, factors, "granular", o.foot_area_individuals,
                          record_seconds(o.strides, o.warmup), o.warmup, o.seed, progress=bar.update)
    return res, (f"{who} {agent.path} on {o.foot_area_individuals} individuals per hind-foot area, "
                 f"each individual's area scaled by {', '.join(f'{f:g}' for f in factors)}")


def report_agents(options: ReportOptions, out: Path) -> dict:
    """The report on agents, on ``sets`` sets of individuals: the sets after the first are
    measured first (their documents kept, their files in a temporary directory), then the first
    set is written to ``out`` with the spread over all of them (:mod:`terrainrun.analysis.spread`)."""
    seeds = set_seeds(options.seed, options.sets or SETS)
    others = []
    with tempfile.TemporaryDirectory(prefix="terrainrun-report-sets-") as tmp:
        for seed in seeds[1:]:
            print(f"terrainrun report: set of individuals with seed {seed} ({len(others) + 2} of {len(seeds)})")
            # one set of its own seed (sets=1: the spread is the first set's, over all of them)
            other = dataclasses.replace(options, seed=seed, save_rollouts=False, sets=1)
            others.append(report_one_set(other, Path(tmp) / f"seed_{seed}"))
    return report_one_set(options, out, (seeds, others))


def report_one_set(options: ReportOptions, out: Path, other_sets: tuple[list, list] | None = None) -> dict:
    """The report on agents for one set of individuals (``seed``): one policy (``kind ==
    "agent"``) or the specialists; ``other_sets`` = (every set's seed, the other sets' documents)."""
    from terrainrun.analysis.report import write_report

    o = options
    kind, directory = report_source(o)
    source = specialists = None
    if kind == "agent":
        source = load_source_agent(directory)
        agents = {t: on_course(source, t, granular_model=o.granular_model) for t in AGENT_DIRS}
        missing: dict = {}
    else:
        found, missing = find_agents(Path(o.agents), o.env_version)
        agents = {t: on_course(a, t, granular_model=o.granular_model)
                  for t, a in load_agents(found, o.env_version).items()}
    results, info = record_agents(o, agents, out)
    if source is not None:
        info["source"] = (f"one agent on every course: {source.path} ({source.env_id}) on solid, granular and the "
                          "transition track" + (f" (granular_model={o.granular_model})" if o.granular_model
                                                else ""))
    transition, t_note = run_transition_track(o, agents, results, source)
    foot_area, f_note = run_foot_area(o, agents, "the granular agent" if source is None else "the report's agent")
    runs = [("transition", transition, t_note), ("foot_area", foot_area, f_note)]
    if source is not None:
        specialists, s_note = run_specialists(o, source, out)
        runs.append(("specialists", specialists, s_note))
    reasons = {fid: note for fid, res, note in runs if res is None}     # why the evidence is missing
    notes = {fid: note for fid, res, note in runs if res is not None}   # how it was obtained
    return write_report(results, out, missing, info, foot_area, transition, reasons, notes, specialists, other_sets)


def read_reference(path: str | None) -> dict | None:
    """The metrics.json of ``against`` (checked before any work: readable, with a spread over >= 2 sets)."""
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


def build_report(options: ReportOptions) -> tuple[dict, dict | None, Path]:
    """The report of ``options``, written to its ``out``: (the document, the ``against``
    reference or None, the output directory). The source, the reference and the output
    directory are checked before any work."""
    kind, _ = report_source(options)                   # conflicting sources fail before any work
    reference = read_reference(options.against)
    out = check_output_dir(options.out, "--out")
    if kind == "rollouts":
        from terrainrun.analysis.report import report_from_rollouts
        doc = report_from_rollouts(list(options.rollout), out, options.warmup, options.strides)
    else:
        doc = report_agents(options, out)
    return doc, reference, out


def comparison_lines(mine: dict, reference: dict, path: str) -> list[str]:
    """The console comparison of this report's spread with ``against``'s."""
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
