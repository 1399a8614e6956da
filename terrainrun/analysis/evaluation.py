"""The shipping bar of an agent (``terrainrun evaluate``), on its own courses and the others.

Deterministic episodes (5 of 2 s by default, :class:`EvaluateOptions`) on different individuals:
mean forward CoM speed, falls, lateral drift, heading change, stride frequency, and the
diagonal-gait check (right hind and left fore in stance together, phase lag of the left hind
about half a stride). :func:`ship_evaluated` ships a run's model (``training.ship``) with this
evaluation, and its card (``training.card``), done on the candidate before it replaces the old
agent. :func:`result_lines` is the console output: a line per course and episode, a legend and
one verdict line (the shipping bar on the agent's own courses).

Straight running: the task's running direction is +x. Each episode records its lateral drift (the
CoM's final y minus its y at reset, m, over the episode's duration, not scaled to another one) and
the trunk's yaw from +x at the end and its largest magnitude over the episode (:func:`straightness`);
each course their spread over the individuals and the drift bar, ``LATERAL_DRIFT_BAR_M``
(:func:`straightness_summary`). The drift bar is reported beside the verdict, not in it: the
verdict is the shipping bar (speed with no fall), as the gait check's thresholds are reported only.

statsmodels (about a second) is imported inside ``fall_rate_ci95``: the command line imports
this module for ``terrainrun --help``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from terrainrun.config import check_options
from terrainrun.envs.registration import PURE_TERRAIN_ENV_ID, TASK_KWARGS, course_kwargs, same_version_env_id
from terrainrun.model.morphology import SIZE_CORRELATION, sample_individuals
from terrainrun.training.agents import load_agent
from terrainrun.training.card import BlockOf, write_agent_readme
from terrainrun.training.gait_events import PERIOD_TOLERANCE, PERIODIC_FRACTION, gait_check, step_log
from terrainrun.training.ship import ship


@dataclass(frozen=True)
class EvaluateOptions:
    """The episodes of an evaluation (``terrainrun evaluate``'s options, same names and defaults);
    checked when constructed, each error naming the option, its value and what is allowed."""
    episodes: int = 5                          # episodes per course, one individual each
    seconds: float = 2.0                       # simulated seconds per episode
    seed: int = 1000                           # seed of the individuals; episode k uses seed + k
    size_correlation: float | None = None      # None: model.morphology.SIZE_CORRELATION

    def __post_init__(self):
        check_options(self, {"episodes": ("integer", 1, 1000),
                             "seconds": ("number", 0, 3600, {"lo_open": True, "unit": "s"}), "seed": ("seed",),
                             "size_correlation": ("number", 0, 1, {"hi_open": True})})


# What an agent is evaluated on: both pure terrains always; the transition agent also its track,
# the multi-terrain agent both transition orders. A transition course puts the boundary at
# EVAL_TRANSITION_X_M (the transition id's own), so the lizard crosses it within the first second.
TRANSITION_COURSES = ("solid_to_granular", "granular_to_solid")
EVAL_TRANSITION_X_M = 0.5
BAR_M_PER_S = {"solid": 0.8, "granular": 0.8, "solid_to_granular": 0.6, "granular_to_solid": 0.6}
OWN_TRACK_BAR_M_PER_S = 0.8     # a transition agent on its own track: the bar of its own terrain
# Straight running: |final CoM y - y at reset| at most this over an episode as run (the target: 10 cm
# over 4 s, ``--seconds 4``); reported per course, not part of the verdict.
LATERAL_DRIFT_BAR_M = 0.10


def bar_m_per_s(env_id: str, course: str) -> float:
    """The speed bar of ``course`` for an agent of ``env_id``: 0.8 m/s on a pure terrain and on a
    transition agent's own track, 0.6 m/s over a transition for the multi-terrain agent."""
    kw = TASK_KWARGS.get(env_id, {})
    if kw.get("terrain") == "transition" and course == kw.get("transition_order", "solid_to_granular"):
        return OWN_TRACK_BAR_M_PER_S
    return BAR_M_PER_S[course]


def agent_courses(env_id: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(courses evaluated, the agent's own courses) for an agent trained on ``env_id``."""
    terrain = TASK_KWARGS.get(env_id, {}).get("terrain", "solid")
    if terrain == "multi":
        return tuple(PURE_TERRAIN_ENV_ID) + TRANSITION_COURSES, tuple(PURE_TERRAIN_ENV_ID) + TRANSITION_COURSES
    if terrain == "transition":
        order = TASK_KWARGS[env_id].get("transition_order", "solid_to_granular")
        return tuple(PURE_TERRAIN_ENV_ID) + (order,), (order,)
    return tuple(PURE_TERRAIN_ENV_ID), (terrain,)


def _course_env(agent, course: str, individual):
    kwargs = {a: b for a, b in agent.env_kwargs.items() if a != "morphology"}
    if course in TRANSITION_COURSES:
        kwargs.update(terrain="transition", transition_order=course, transition_distance_m=EVAL_TRANSITION_X_M)
    else:
        kwargs.update(terrain=course)
    env_id = same_version_env_id(agent.env_id, kwargs["terrain"])      # the agent's version's course
    kwargs = course_kwargs(kwargs, kwargs["terrain"])
    kwargs["randomize_morphology"] = False
    return gym.make(env_id, max_episode_steps=None, morphology=individual, **kwargs)


def trunk_yaw_deg(qpos) -> float:
    """The trunk's yaw from +x (the running direction; + turns left), deg, from the free joint's
    quaternion ``qpos[3:7]`` (w, x, y, z): atan2(2(wz + xy), 1 - 2(y^2 + z^2))."""
    w, x, y, z = (float(v) for v in qpos[3:7])
    return float(np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))))


def straightness(y_reset_m: float, y_final_m: float, yaws_deg) -> dict:
    """An episode's straightness: lateral drift (the CoM's final y minus its y at reset, m; + is
    left of the +x track) and its magnitude, the trunk's yaw at the end and the largest |yaw| of
    ``yaws_deg`` (deg; the yaw at reset and after each step)."""
    drift = float(y_final_m - y_reset_m)
    yaws = np.asarray(yaws_deg, dtype=float)
    return {"lateral_drift_m": drift, "abs_lateral_drift_m": abs(drift), "final_heading_deg": float(yaws[-1]),
            "max_abs_heading_deg": float(np.max(np.abs(yaws)))}


def _episode(agent, env, seed: int, seconds: float) -> dict:
    obs, info = env.reset(seed=seed)
    x0, y0 = info["x_position"], info["y_position"]
    log, fell, yaws = [], False, [trunk_yaw_deg(env.unwrapped.data.qpos)]
    n = max(1, int(round(seconds / env.unwrapped.dt)))
    for _ in range(n):
        obs, _, term, _, info = env.step(agent.act(obs))
        log.append(step_log(info, env.unwrapped.sim.fore_foot_forces_N()))
        yaws.append(trunk_yaw_deg(env.unwrapped.data.qpos))
        if term:
            fell = True
            break
    t = len(log) * env.unwrapped.dt
    return {"speed_m_per_s": (info["x_position"] - x0) / t, "fell": fell, "seconds": t,
            "final_x_m": info["x_position"], **straightness(y0, info["y_position"], yaws),
            **gait_check(env.unwrapped.dt, log)}


def straightness_summary(rows: list[dict]) -> dict:
    """A course's straightness over its episodes (individuals): |lateral drift| (cm) and |final
    heading| (deg), mean +- sd (as the speeds') and max; the drift per metre run (cm/m: the summed
    |drift| over the summed forward distance, so courses run at different speeds compare); and the
    drift bar: how many episodes drift more than ``LATERAL_DRIFT_BAR_M``; met when none does."""
    drift_cm = 100 * np.array([r["abs_lateral_drift_m"] for r in rows])
    heading = np.abs([r["final_heading_deg"] for r in rows])
    exceed = int(sum(r["abs_lateral_drift_m"] > LATERAL_DRIFT_BAR_M for r in rows))
    run_m = sum(max(r["speed_m_per_s"] * r["seconds"], 0.0) for r in rows)    # forward distance, m
    return {"mean_abs_lateral_drift_cm": float(np.mean(drift_cm)), "sd_abs_lateral_drift_cm": float(np.std(drift_cm)),
            "max_abs_lateral_drift_cm": float(np.max(drift_cm)),
            "lateral_drift_cm_per_m": float(np.sum(drift_cm) / run_m) if run_m > 0 else float("nan"),
            "mean_abs_final_heading_deg": float(np.mean(heading)), "sd_abs_final_heading_deg": float(np.std(heading)),
            "max_abs_final_heading_deg": float(np.max(heading)),
            "lateral_drift_bar_m": LATERAL_DRIFT_BAR_M, "lateral_drift_bar_exceeded": exceed,
            "meets_lateral_drift_bar": exceed == 0}


def evaluate_agent(agent_dir: str | Path, options: EvaluateOptions = EvaluateOptions(), agent=None) -> dict:
    """Deterministic episodes on every course of ``agent_courses``: one individual (Table 1) and
    seed ``seed + k`` per episode k, the same individuals on every course (``agent``: the agent
    of ``agent_dir`` already loaded)."""
    o = options
    corr = SIZE_CORRELATION if o.size_correlation is None else o.size_correlation
    individuals = sample_individuals(o.episodes, o.seed, size_correlation=corr)
    agent = agent if agent is not None else load_agent(agent_dir)
    courses, own = agent_courses(agent.env_id)
    out = {"agent": str(agent_dir), "env_id": agent.env_id, "episodes": o.episodes, "seconds": o.seconds,
           "seed": o.seed, "size_correlation": corr, "courses": list(courses), "own_courses": list(own)}
    for course in courses:
        rows = []
        for k, ind in enumerate(individuals):
            env = _course_env(agent, course, ind)
            rows.append(_episode(agent, env, o.seed + k, o.seconds))
            env.close()
        speeds = [r["speed_m_per_s"] for r in rows]
        falls = int(sum(r["fell"] for r in rows))
        bar = bar_m_per_s(agent.env_id, course)
        out[course] = {"own_terrain": course in own, "mean_forward_speed_m_per_s": float(np.mean(speeds)),
                       "sd_forward_speed_m_per_s": float(np.std(speeds)), "falls": falls,
                       "fall_rate_ci95": fall_rate_ci95(falls, len(rows)), "bar_m_per_s": bar,
                       "meets_bar": bool(np.mean(speeds) >= bar and falls == 0),
                       **straightness_summary(rows), "episodes": rows}
    return out


def fall_rate_ci95(falls: int, episodes: int) -> list[float]:
    """Wilson 95% interval of the per-episode fall probability (statsmodels): 0 falls in 5
    episodes still allows a rate up to 0.43, so a fall rate needs many individuals
    (``--episodes 50``)."""
    from statsmodels.stats.proportion import proportion_confint

    lo, hi = proportion_confint(falls, episodes, alpha=0.05, method="wilson")
    return [float(lo), float(hi)]


def ship_evaluated(run_dir: Path, out: Path, which: str, options: EvaluateOptions = EvaluateOptions(),
                   write_readme: bool = False, *, block_of: BlockOf, log=None) -> tuple[dict, Path]:
    """Ship ``which`` of ``run_dir`` as ``<out>/<EnvName>/`` (``training.ship.ship``), evaluated
    (and with ``write_readme`` its card written, ``block_of``: ``training.card``) on the
    candidate before it replaces the agent there. Returns (the evaluation, naming the shipped
    directory; that directory)."""
    done = {}

    def check(staged: Path, agent, dest: Path) -> None:
        res = evaluate_agent(staged, options, agent=agent)
        done["res"] = {**res, "agent": str(dest)}
        if write_readme:
            write_agent_readme(staged, done["res"], shown_as=dest, block_of=block_of)

    dest = ship(Path(run_dir), Path(out), which, check=check, log=log)
    return done["res"], dest


def legend() -> list[str]:
    """What the console figures of ``result_lines`` mean."""
    return ["legend: speed = mean forward CoM speed (m/s), +- its sd over the episodes; a course's bar is met"
            " by a mean speed at or above it with no fall; own = a course the agent is for (the verdict),"
            " other = shown only",
            "        drift = lateral CoM drift over the episode (final y - y at reset, + left of the +x track) in its"
            " duration (shorter where it fell); heading = trunk yaw from +x at the end (max: largest |yaw| over"
            " the episode; beyond 90 deg: turned back)",
            f"        straight = |drift| (cm) and |heading| (deg), mean +- sd over the episodes (max); drift bar ="
            f" |drift| <= {LATERAL_DRIFT_BAR_M * 100:g} cm over the episode as run (not scaled to another duration),"
            " shown only, not part of the verdict",
            f"        regularity = fraction of right-hind (RH) touchdown intervals within {PERIOD_TOLERANCE:.0%} of"
            f" their median (periodic: >= {PERIODIC_FRACTION:.2f})",
            "        LF|RH, RF|RH = fraction of RH stance with the left / right fore foot in stance too (a diagonal"
            " gait: LF|RH above RF|RH); hind lag = left hind touchdown after the RH's, in strides (0.5: the"
            " hind feet alternate)"]


def verdict(res: dict) -> str:
    """One line: whether the agent meets the shipping bar on its own courses (speed at the bar, no
    fall), naming each course that misses it and why; the other courses are not part of it."""
    own = res["own_courses"]
    missed = []
    for course in own:
        r = res[course]
        if r["meets_bar"]:
            continue
        why = []
        if r["mean_forward_speed_m_per_s"] < r["bar_m_per_s"]:
            why.append(f"speed {r['mean_forward_speed_m_per_s']:.3f} < {r['bar_m_per_s']} m/s")
        if r["falls"]:
            why.append(f"{r['falls']}/{len(r['episodes'])} falls")
        missed.append(f"{course} " + " and ".join(why))
    n = f"{len(own) - len(missed)}/{len(own)} own course{'s' if len(own) > 1 else ''}"
    if missed:
        return f"verdict: does not meet the shipping bar (met on {n}): " + "; ".join(missed)
    return f"verdict: meets the shipping bar on {n}"


def result_lines(res: dict) -> list[str]:
    """The console output of ``terrainrun evaluate``: a line per course and per episode, the
    legend, and the verdict as the last line."""
    lines = []
    for terrain in res["courses"]:
        r = res[terrain]
        tag = "own" if r["own_terrain"] else "other"
        lines.append(f"{terrain:17s} ({tag}): speed {r['mean_forward_speed_m_per_s']:.3f} +- "
                     f"{r['sd_forward_speed_m_per_s']:.3f} m/s, falls {r['falls']}/{len(r['episodes'])}"
                     f" (rate 95% CI {r['fall_rate_ci95'][0]:.3f}-{r['fall_rate_ci95'][1]:.3f}), "
                     f"bar {r['bar_m_per_s']} m/s {'MET' if r['meets_bar'] else 'not met'}")
        lines += _straightness_lines(r)
        for e in r["episodes"]:
            lines.append(f"    {e['speed_m_per_s']:.3f} m/s  fell={e['fell']}  drift {e['lateral_drift_m'] * 100:.1f}"
                         f" cm in {e['seconds']:.2f} s  heading {e['final_heading_deg']:.0f} deg"
                         f" (max {e['max_abs_heading_deg']:.0f})  periodic={e['periodic']}"
                         f"  regularity={_r2(e.get('stride_regularity'))}  LF|RH={_r2(e.get('diagonal_overlap'))}"
                         f"  RF|RH={_r2(e.get('lateral_overlap'))}"
                         f"  hind lag={_r2(e.get('hind_phase_lag_stride_fraction'))}")
    return lines + legend() + [verdict(res)]


def _straightness_lines(r: dict) -> list[str]:
    """A course's straightness (``straightness_summary``) and its drift bar, two console lines."""
    bar_cm = r["lateral_drift_bar_m"] * 100
    return [f"  straight: |drift| {r['mean_abs_lateral_drift_cm']:.1f} +- {r['sd_abs_lateral_drift_cm']:.1f} cm"
            f" (max {r['max_abs_lateral_drift_cm']:.1f} cm; {r['lateral_drift_cm_per_m']:.1f} cm per metre run),"
            f" |heading| {r['mean_abs_final_heading_deg']:.0f} +-"
            f" {r['sd_abs_final_heading_deg']:.0f} deg (max {r['max_abs_final_heading_deg']:.0f} deg)",
            f"  drift bar: lateral drift <= {bar_cm:g} cm over the episode, {r['lateral_drift_bar_exceeded']}/"
            f"{len(r['episodes'])} episodes exceed it, {'MET' if r['meets_lateral_drift_bar'] else 'not met'}"]


def _r2(value) -> str:
    """A figure for the human output: 2 decimals, '-' when missing."""
    if value is None:
        return "-"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.floating, np.integer)):
        return str(value)
    return f"{float(value):.2f}"
