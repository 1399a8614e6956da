"""The actuation x muscle-cost ablation on the board: which foot use each trained arm settles on.

``python -m terrainrun.experiments.ablation RUN_OR_AGENT_DIR [...]`` runs each trained policy on
the board (terrain solid, the policy's own env keywords, actuation and muscle cost included):
``--individuals`` individuals of the report's sampling (``sample_individuals(n, seed)``, episode
seed ``--seed + k``), ``--seconds`` each, recorded at the report's 500 Hz
(``analysis.recording.record_policy``) and measured by the report's per-individual analysis
(``analysis.metrics.analyse_individual``, strides after ``--warmup``). Per individual:

* right-hind touchdowns per oscillator cycle: the strides the analysis found (one touchdown
  each, first touchdown to the last stride's next one) over the cycles the unwrapped oscillator
  phase ``cpg_phase_rad`` advances in that window (1: one landing per cycle of the prior);
* the report's ``heel_load_share_midstance``, ``touchdown_foot_angle_deg``, ``E_storage`` (of
  E_touchdown) and ``mean_forward_speed_m_per_s``: means over the individual's strides used;
* cost per metre of CoM travel over the control steps after the warm-up: the env's
  ``metabolic_energy_J`` (work only, W+/0.25 + |W-|/1.2), ``metabolic_energy_force_aware_J``
  (that plus the activation heat) and ``activation_heat_J``, summed, over the CoM's forward
  travel (sum of ``x_velocity`` dt); NaN where it did not move forward.

The policies are grouped into arms by (actuation, muscle_cost); a markdown table gives, per arm,
mean +- sd (ddof 1) over all individuals of all its seeds, with a row per seed beneath; ``--json``
writes every per-individual value. A directory is an agent (``training.agents.load_agent``), a
finished run (its final model.zip and vecnormalize.pkl, checked against the sha256 its
status.json records) or a ``terrainrun train --out`` directory holding one run (``ppo/<Env>_<n>/``).
"""
from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from terrainrun.analysis.metrics import analyse_individual, individual_value
from terrainrun.analysis.recording import record_policy
from terrainrun.common import to_jsonable
from terrainrun.config import check_options
from terrainrun.envs.registration import course_kwargs, same_version_env_id
from terrainrun.envs.rewards import MUSCLE_COSTS
from terrainrun.experiments.foot_use import WARMUP_S
from terrainrun.model.morphology import sample_individuals
from terrainrun.model.muscles import ACTUATIONS
from terrainrun.outputs import check_output_file
from terrainrun.training.agents import load_agent, version_notice
from terrainrun.training.checkpoints import no_hash_notice, verify_recorded
from terrainrun.training.config import parse_env_kwargs
from terrainrun.training.files import CheckpointError

TERRAIN = "solid"
TERRAINS = ("solid", "granular")
PRIOR_ENV_ID = "terrainrun/LizardSolid-v6"   # the open-loop prior's (--prior)
# per-individual key -> the report's key (mean over the strides used)
REPORT_KEYS = {"heel_load_share_midstance": "heel_load_share_midstance",
               "touchdown_foot_angle_deg": "touchdown_foot_angle_deg", "E_storage": "E_storage",
               "speed_m_per_s": "mean_forward_speed_m_per_s"}
# summed per individual -> the env's info key (J per control step)
COST_KEYS = {"metabolic_J": "metabolic_energy_J", "force_aware_J": "metabolic_energy_force_aware_J",
             "activation_heat_J": "activation_heat_J"}
COLUMNS = {"touchdowns_per_cycle": "touchdowns/cycle", "heel_load_share_midstance": "heel share",
           "touchdown_foot_angle_deg": "touchdown foot angle (deg)", "E_storage": "E_storage (E_td)",
           "speed_m_per_s": "speed (m/s)", "metabolic_J_per_m": "work-only cost (J/m)",
           "force_aware_J_per_m": "force-aware cost (J/m)"}
NAN = float("nan")


# ---------------------------------------------------------------- the policies
@dataclass
class Policy:
    agent: object              # training.agents.Agent
    path: Path                 # the agent or run directory it was loaded from
    seed: int | None           # the seed it was trained with (None: not recorded)
    actuation: str
    muscle_cost: str
    open_loop: bool = False    # the prior alone (zero residual), not a trained policy
    imitation: str = ""        # its imitation term ("hind_foot x 0.1"; "": none)
    variant: str = ""          # a prior's keywords over its id's ("reflex_gain=1"; "": none)


class _ZeroResidual:
    """The oscillator prior alone: a zero action (zero residual, the gait's own frequency)."""

    def __init__(self, env_id: str, env_kwargs: dict):
        self.env_id, self.env_kwargs = env_id, dict(env_kwargs)
        self.shape = gym.make(env_id).action_space.shape

    def act(self, obs):
        return np.zeros(self.shape, np.float32)


def prior_policy(actuation: str, env_kwargs: dict | None = None) -> Policy:
    """The open-loop prior of ``PRIOR_ENV_ID`` with ``actuation`` and ``env_kwargs`` over the
    id's keywords (its muscle cost the id's unless they set one); the keywords are checked here."""
    from terrainrun.envs.registration import task_kwargs
    from terrainrun.envs.task import TaskConfig

    own = {**(env_kwargs or {}), "actuation": actuation}
    kw = task_kwargs(PRIOR_ENV_ID, own)
    TaskConfig.from_kwargs("ablation --prior-env-kwargs", **kw)
    variant = ", ".join(f"{k}={v if not isinstance(v, dict) else 'a mapping'}" for k, v in (env_kwargs or {}).items())
    return Policy(_ZeroResidual(PRIOR_ENV_ID, own), Path(f"open-loop prior, {actuation}"), None,
                  actuation, kw["muscle_cost"], open_loop=True, variant=variant)


def policy_dir(path: str | Path) -> Path:
    """The agent or run directory of ``path``: itself, or the one run of a ``train --out``
    directory (``ppo/<Env>_<n>/``)."""
    d = Path(path)
    if not d.is_dir() or (d / "config.yaml").is_file():
        return d                                       # load_agent names what is wrong with it
    runs = sorted(p.parent for p in d.glob("ppo/*/config.yaml"))
    if len(runs) == 1:
        return runs[0]
    found = f"; its runs: {', '.join(str(r) for r in runs)}" if runs else ""
    raise CheckpointError(f"directory {str(d)!r} has no config.yaml and {len(runs)} runs under ppo/{found};"
                          " allowed: an agent directory, a run directory, or a train --out directory with one run")


def load_run(run: Path, log=None):
    """The final model of a finished run directory as an agent: model.zip (and vecnormalize.pkl
    when the run normalized) checked against the sha256 its status.json records, then read as
    data only by ``load_agent`` (which checks the config, the files and the spaces)."""
    from terrainrun.training.train import read_run_config, read_status

    _, cfg, _ = read_run_config(run)
    files = [run / "model.zip"] + ([run / "vecnormalize.pkl"] if cfg["normalize"] else [])
    status = read_status(run)
    missing = [f for f in files if not f.is_file()]
    if missing or status.get("interrupted_by_signal") or status.get("error"):
        why = f"{str(missing[0])!r} does not exist" if missing else f"{run / 'status.json'} says it stopped early"
        raise CheckpointError(f"run {str(run)!r} is not finished ({why}); allowed: a finished run, or an agent"
                              f" shipped from it (terrainrun evaluate --ship {run} --which best)")
    if not verify_recorded(files, status.get("sha256"), run / "status.json"):
        no_hash_notice(run / "status.json", log)
    agent = load_agent(run, log=log, check_manifest=False)
    version_notice(run, log)
    return agent


def trained_seed(d: Path) -> int | None:
    """The seed of the agent's or run's config.yaml, else of its (training_)meta.json."""
    from terrainrun.training.config import load_yaml_mapping

    seed = load_yaml_mapping(d / "config.yaml", "agent config").get("seed")
    for name in ("meta.json", "training_meta.json"):
        if seed is None and (d / name).is_file():
            try:
                seed = json.loads((d / name).read_text()).get("seed")
            except (OSError, ValueError, AttributeError):
                pass
    return seed if isinstance(seed, int) and not isinstance(seed, bool) else None


def load_policy(path: str | Path, log=None) -> Policy:
    """An agent, a run or a ``train --out`` directory as a :class:`Policy` (module docstring)."""
    from terrainrun.envs.task import TaskConfig

    d = policy_dir(path)
    agent = load_run(d, log) if (d / "status.json").is_file() else load_agent(d, log=log)
    kw, defaults = agent.env_kwargs, TaskConfig().kwargs()
    weight = float(kw.get("imitation_weight", defaults["imitation_weight"]))
    imitation = f"{kw.get('imitation_markers', defaults['imitation_markers'])} x {weight:g}" if weight else ""
    return Policy(agent, d, trained_seed(d), kw.get("actuation", defaults["actuation"]),
                  kw.get("muscle_cost", defaults["muscle_cost"]), imitation=imitation)


# ---------------------------------------------------------------- one individual
def touchdown_rate(arrays: dict, rows: list) -> dict:
    """Right-hind touchdowns per oscillator cycle over the strides ``rows`` (module docstring)."""
    if not rows:
        return {"touchdowns": 0, "oscillator_cycles": NAN, "touchdowns_per_cycle": NAN}
    phase = np.unwrap(np.asarray(arrays["cpg_phase_rad"], dtype=float))
    p0, p1 = np.interp([rows[0]["t_touchdown_s"], rows[-1]["t_next_touchdown_s"]], arrays["t_s"], phase)
    cycles = float(p1 - p0) / (2.0 * math.pi)
    return {"touchdowns": len(rows), "oscillator_cycles": cycles,
            "touchdowns_per_cycle": len(rows) / cycles if cycles > 0 else NAN}


def cost_per_metre(sums: dict) -> dict:
    """The summed costs, the window's travel and speed, and each cost per metre (NaN where the
    CoM did not move forward)."""
    d, t = sums["distance_m"], sums["seconds"]
    out = {"window_s": t, "window_distance_m": d, "window_speed_m_per_s": d / t if t > 0 else NAN}
    for key in COST_KEYS:
        out[key] = sums[key]
        out[f"{key}_per_m"] = sums[key] / d if d > 0 else NAN
    return out


def measure(ind: dict, arrays: dict, sums: dict) -> dict:
    """The per-individual values of one analysed rollout (``analyse_individual``'s ``ind``)."""
    out = {"label": ind["label"], "svl_m": ind["svl_m"], "mass_kg": ind["mass_kg"], "fell": ind["fell"],
           "seconds": ind["seconds"], "strides": len(ind["all_rows"]), "strides_used": len(ind["rows"]),
           "notes": list(ind["notes"])}
    out.update(touchdown_rate(arrays, ind["all_rows"]))
    for key, report_key in REPORT_KEYS.items():
        value, why = individual_value(ind, report_key)
        out[key] = NAN if value is None else value
        if why and ind["rows"]:
            out["notes"].append(why)
    out.update(cost_per_metre(sums))
    return out


def run_individual(agent, individual, seed: int, seconds: float, warmup_s: float, terrain: str = TERRAIN) -> dict:
    """One rollout of ``agent`` as ``individual`` on ``terrain`` (episode seed ``seed``), measured."""
    kw = dict(course_kwargs(agent.env_kwargs, terrain), morphology=individual, randomize_morphology=False)
    # the course's own id at the agent's version: a multi-terrain agent's id registers its course draw
    env = gym.make(same_version_env_id(agent.env_id, terrain), max_episode_steps=None, **kw)
    sums = dict.fromkeys(("t_s", "seconds", "distance_m", *COST_KEYS), 0.0)

    def add(_reward, info):
        dt = float(info["control_dt_s"])
        start, sums["t_s"] = sums["t_s"], sums["t_s"] + dt
        if start < warmup_s - 1e-9:                    # the step began in the warm-up
            return
        sums["seconds"] += dt
        sums["distance_m"] += float(info["x_velocity"]) * dt
        for key, name in COST_KEYS.items():
            sums[key] += float(info[name])
    try:
        arrays, meta = record_policy(env.unwrapped, agent.act, seconds, seed, on_step=add)
    finally:
        env.close()
    ind = analyse_individual(arrays, meta, f"{terrain}_seed{seed}", warmup_s, None)
    return {"episode_seed": seed, **measure(ind, arrays, sums)}


def run_policy(policy: Policy, individuals: int, seed: int, seconds: float, warmup_s: float,
               terrain: str = TERRAIN) -> dict:
    """Every individual of one policy: its arm, seed, directory and per-individual values."""
    inds = [{"individual": k, **run_individual(policy.agent, ind, seed + k, seconds, warmup_s, terrain)}
            for k, ind in enumerate(sample_individuals(individuals, seed=seed))]
    return {"path": str(policy.path), "env_id": policy.agent.env_id, "actuation": policy.actuation,
            "muscle_cost": policy.muscle_cost, "seed": policy.seed, "open_loop": policy.open_loop,
            "imitation": policy.imitation, "variant": policy.variant, "individuals": inds}


# ---------------------------------------------------------------- arms
def mean_sd(values) -> dict:
    """Mean and sd (ddof 1; None for fewer than 2) of the finite ``values``, how many there were
    (``n``) and of how many (``of``)."""
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    n = len(vals)
    return {"mean": float(np.mean(vals)) if n else None, "sd": float(np.std(vals, ddof=1)) if n > 1 else None,
            "n": n, "of": len(values)}


def column_stats(individuals: list) -> dict:
    """:func:`mean_sd` of each of ``COLUMNS`` over ``individuals``."""
    return {key: mean_sd([i.get(key) for i in individuals]) for key in COLUMNS}


def _rank(order: tuple, value) -> tuple:
    return (order.index(value), "") if value in order else (len(order), str(value))


def arms(results: list) -> list:
    """The policies' results (:func:`run_policy`) grouped by (actuation, muscle_cost): per arm its
    seeds, the statistics over all its individuals and per seed (seeds in order)."""
    groups: dict = {}
    for r in results:
        key = (bool(r.get("open_loop")), r["actuation"], r["muscle_cost"], r.get("imitation") or "",
               r.get("variant") or "")
        groups.setdefault(key, []).append(r)
    out = []
    for key in sorted(groups, key=lambda a: (a[0], a[3], _rank(ACTUATIONS, a[1]), _rank(MUSCLE_COSTS, a[2]), a[4])):
        prior, act, cost, imitation, variant = key
        runs = sorted(groups[key], key=lambda r: (r["seed"] is None, r["seed"] or 0, r["path"]))
        name = f"open-loop prior, {act}" if prior else f"{act} / {cost}" + (f", imitating {imitation}" if imitation
                                                                             else "")
        name += f" ({variant})" if variant else ""
        out.append({"arm": name, "actuation": act, "muscle_cost": cost, "open_loop": prior,
                    "seeds": [r["seed"] for r in runs],
                    "stats": column_stats([i for r in runs for i in r["individuals"]]),
                    "per_seed": [{"seed": r["seed"], "path": r["path"], "stats": column_stats(r["individuals"])}
                                 for r in runs]})
    return out


# ---------------------------------------------------------------- output
def cell(stat: dict) -> str:
    """``mean +- sd`` (3 significant digits), with ``(n of m)`` where some individuals had no value."""
    if stat["mean"] is None:
        return "-"
    text = f"{stat['mean']:.3g}" + (f" ± {stat['sd']:.2g}" if stat["sd"] is not None else "")
    return text + (f" ({stat['n']} of {stat['of']})" if stat["n"] < stat["of"] else "")


def _seed(seed) -> str:
    return "?" if seed is None else str(seed)


def render(doc: dict) -> str:
    """The markdown table of :func:`ablation`'s document."""
    o = doc["options"]
    where = {"solid": "the board", "granular": "the bed"}.get(o.get("terrain", TERRAIN), o.get("terrain"))
    lines = [f"### Ablation on {where} ({o.get('terrain', TERRAIN)}): {o['individuals']} individuals per policy"
             f" (seed {o['seed']}"
             f" + k), {o['seconds']:g} s each, analysed after {o['warmup']:g} s", "",
             "Each cell: mean ± sd (ddof 1) over the individuals of the arm (or of the seed); (n of m): individuals"
             " with a value.", "",
             "| arm | seeds | " + " | ".join(COLUMNS.values()) + " |", "|---" * (2 + len(COLUMNS)) + "|"]
    for arm in doc["arms"]:
        cells = [cell(arm["stats"][k]) for k in COLUMNS]
        seeds = "-" if arm.get("open_loop") else ", ".join(map(_seed, arm["seeds"]))
        lines.append(f"| **{arm['arm']}** | {seeds} | " + " | ".join(cells) + " |")
        for row in ([] if arm.get("open_loop") else arm["per_seed"]):
            cells = [cell(row["stats"][k]) for k in COLUMNS]
            lines.append(f"| ↳ seed {_seed(row['seed'])} | {_seed(row['seed'])} | " + " | ".join(cells) + " |")
    lines.append("")
    for p in doc["policies"]:
        fell = sum(bool(i["fell"]) for i in p["individuals"])
        lines.append(f"- {p['actuation']} / {p['muscle_cost']}, seed {_seed(p['seed'])}: {p['path']}"
                     f" ({len(p['individuals'])} individuals, {fell} fell)")
    return "\n".join(lines)


def ablation(policies: list, individuals: int, seed: int, seconds: float, warmup_s: float = WARMUP_S,
             terrain: str = TERRAIN) -> dict:
    """Every policy on ``terrain`` and the arms' statistics: the document ``--json`` writes."""
    results = [run_policy(p, individuals, seed, seconds, warmup_s, terrain) for p in policies]
    return {"options": {"individuals": individuals, "seed": seed, "seconds": seconds, "warmup": warmup_s,
                        "terrain": terrain}, "policies": results, "arms": arms(results)}


def combine(docs: list) -> dict:
    """One document of several :func:`ablation` documents measured with the same options (their
    policies together, the arms recomputed); a ValueError names the first option that differs."""
    first = docs[0]["options"]
    for d in docs[1:]:
        for key, value in first.items():
            if d["options"].get(key) != value:
                raise ValueError(f"--combine: option {key!r} is {d['options'].get(key)!r} in one file and {value!r}"
                                 " in another; allowed: files measured with the same options")
    results = [p for d in docs for p in d["policies"]]
    return {"options": dict(first), "policies": results, "arms": arms(results)}


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("policies", nargs="*", metavar="RUN_OR_AGENT_DIR",
                   help="policies to measure (with --combine: the --json files of earlier measurements)")
    p.add_argument("--prior", action="append", default=[], choices=ACTUATIONS, metavar="ACTUATION",
                   help=f"also measure the open-loop prior (zero residual) of {PRIOR_ENV_ID} with this actuation"
                        f" ({', '.join(ACTUATIONS)}; repeatable)")
    p.add_argument("--prior-env-kwargs", nargs="*", action="extend", default=[], metavar="KEY=VALUE",
                   help="with --prior: keywords over the id's for the priors (e.g. reflex_gain=1; each key once)")
    p.add_argument("--terrain", default=TERRAIN, choices=TERRAINS, help="where to run (default solid)")
    p.add_argument("--combine", action="store_true",
                   help="render one table from earlier --json files (same options) instead of measuring")
    p.add_argument("--individuals", type=int, default=5, help="individuals per policy (default 5)")
    p.add_argument("--seed", type=int, default=100, help="seed of the individuals and episodes (default 100)")
    p.add_argument("--seconds", type=float, default=3.0, help="seconds per episode (default 3)")
    p.add_argument("--warmup", type=float, default=WARMUP_S,
                   help=f"seconds before the strides and costs are measured (default {WARMUP_S:g})")
    p.add_argument("--json", default=None, metavar="FILE", help="write every per-individual value to FILE (.json)")
    args = p.parse_args(argv)
    check_options(args, {"individuals": ("integer", 1, 1000), "seed": ("seed",),
                         "warmup": ("number", 0, 60, {"unit": "s"})})
    check_options(args, {"seconds": ("number", args.warmup, 3600, {"lo_open": True, "unit": "s"})})
    if args.json is not None:
        check_output_file(args.json, "--json", (".json",))
    if not args.policies and not args.prior:
        p.error("give at least one RUN_OR_AGENT_DIR or --prior ACTUATION")
    if args.prior_env_kwargs and not args.prior:
        p.error(f"--prior-env-kwargs has value {args.prior_env_kwargs!r}; allowed only with --prior")
    args.prior_env_kwargs = parse_env_kwargs(args.prior_env_kwargs)
    return args


def main(argv=None) -> None:
    args = parse_args(argv)
    if args.combine:
        doc = combine([json.loads(Path(f).read_text()) for f in args.policies])
    else:
        policies = [load_policy(d) for d in args.policies]      # every directory checked before any run
        policies += [prior_policy(a, args.prior_env_kwargs) for a in args.prior]
        doc = ablation(policies, args.individuals, args.seed, args.seconds, args.warmup, args.terrain)
    print(render(doc), flush=True)
    if args.json is not None:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(to_jsonable(doc), indent=1, allow_nan=False) + "\n")


if __name__ == "__main__":
    main()
