"""Step-by-step adjustment across a terrain boundary (the transition task, ``TERRAIN_ENV_ID["transition"]``).

The paper (Discussion) saw the animals adjust foot posture partially on the first step on a new
surface and fully on the second. Here every right-hind stride of a transition rollout is
measured with the conventions of the surface its foot lands on (the report's gait and
energetics analysis, run once with each terrain's conventions) and indexed by step: 0 is the
first touchdown on the new surface, -1 the last one on the old. For each variable the
adjustment is the first step k >= 0 whose value lies within 1 sd of the agent's steady value
on the new terrain (mean +- sd over its strides on the pure-terrain env). Paper units at this
edge (deg, cm, energies per stride / E_touchdown) as in the report.
"""
from __future__ import annotations

import numpy as np

from terrainrun.analysis.energetics import analyse_energetics
from terrainrun.analysis.gait import analyse_gait

VARIABLES = ("touchdown_foot_angle_deg", "knee_extension_stance_deg", "W_muscle")


def _rows(arrays: dict, meta: dict, terrain: str) -> list[dict]:
    m = dict(meta, terrain=terrain)
    g = analyse_gait(arrays, m, 0.0)
    e_rows, _ = analyse_energetics(arrays, m, g.strides)
    return [{**a, **b} for a, b in zip(g.rows, e_rows)]


def surface_at(x_m: float, bed_x_range_m: tuple[float, float]) -> str:
    return "granular" if bed_x_range_m[0] <= x_m <= bed_x_range_m[1] else "solid"


def transition_steps(arrays: dict, meta: dict, bed_x_range_m: tuple[float, float], new_terrain: str) -> list[dict]:
    """One row per right-hind stride: step index, surface, touchdown x (m) and ``VARIABLES``."""
    by_terrain = {t: _rows(arrays, meta, t) for t in ("solid", "granular")}
    t = np.asarray(arrays["t_s"])
    toe_x = np.asarray(arrays["marker_T"])[:, 0]
    steps = []
    for i, row in enumerate(by_terrain["solid"]):
        x_td = float(np.interp(row["t_touchdown_s"], t, toe_x))
        surface = surface_at(x_td, bed_x_range_m)
        chosen = by_terrain[surface][i]
        steps.append({"t_touchdown_s": row["t_touchdown_s"], "touchdown_x_m": x_td, "surface": surface,
                      **{v: _num(chosen.get(v)) for v in VARIABLES}})
    new_idx = [i for i, s in enumerate(steps) if s["surface"] == new_terrain]
    first_new = new_idx[0] if new_idx else len(steps)
    for i, s in enumerate(steps):
        s["step"] = i - first_new
    return steps


def _num(v):
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if np.isfinite(f) else None


def steady_values(rows: list[dict]) -> dict:
    """Mean and sd of each variable over steady strides on the pure new terrain."""
    out = {}
    for v in VARIABLES:
        vals = np.array([r.get(v) for r in rows if r.get(v) is not None], dtype=float)
        vals = vals[np.isfinite(vals)]
        out[v] = {"mean": float(vals.mean()) if vals.size else None,
                  "sd": float(vals.std(ddof=1)) if vals.size > 1 else None, "n": int(vals.size)}
    return out


def steps_to_adjust(steps: list[dict], steady: dict) -> dict:
    """First step k >= 0 within 1 sd of the steady value, per variable (None if never)."""
    out = {}
    for v in VARIABLES:
        mean, sd = steady[v]["mean"], steady[v]["sd"]
        hit = None
        if mean is not None and sd is not None:
            for s in steps:
                if s["step"] >= 0 and s[v] is not None and abs(s[v] - mean) <= sd:
                    hit = s["step"]
                    break
        out[v] = hit
    return out


def run_transition(agent, individuals, seconds: float, seed: int = 0, steady_seconds: float = 2.5,
                   warmup_s: float = 1.0) -> dict:
    """Record ``agent`` on its transition track and, for the steady values, on the pure new
    terrain, once per individual (Morphology list). Returns per-individual steps, steady values
    and steps-to-adjust, plus the pooled (all individuals) step table."""
    import gymnasium as gym

    from terrainrun.analysis.metrics import analyse_individual
    from terrainrun.analysis.recording import record_policy
    from terrainrun.envs.registration import TERRAIN_ENV_ID

    kw = dict(agent.env_kwargs)
    order = kw.get("transition_order", "solid_to_granular")
    new_terrain = order.split("_to_")[1]
    per_ind = []
    for k, ind in enumerate(individuals):
        env = gym.make(TERRAIN_ENV_ID["transition"], max_episode_steps=None,
                       **dict(kw, morphology=ind, randomize_morphology=False))
        try:
            arrays, meta = record_policy(env.unwrapped, agent.act, seconds, seed=seed + k)
            bed = env.unwrapped.sim.granular
            bed_range = (bed.bed_x_min_m, bed.bed_x_max_m)
            boundary = env.unwrapped.transition_distance_m
        finally:
            env.close()
        steps = transition_steps(arrays, meta, bed_range, new_terrain)
        pure_kw = {k2: v for k2, v in kw.items() if k2 not in ("transition_order", "transition_distance_m")}
        env = gym.make(TERRAIN_ENV_ID[new_terrain], max_episode_steps=None,
                       **dict(pure_kw, terrain=new_terrain, morphology=ind, randomize_morphology=False))
        try:
            s_arrays, s_meta = record_policy(env.unwrapped, agent.act, steady_seconds, seed=seed + k)
        finally:
            env.close()
        steady = steady_values(analyse_individual(s_arrays, s_meta, f"steady_{k}", warmup_s)["rows"])
        per_ind.append({"individual": k, "fell": bool(meta.get("fell")), "boundary_x_m": boundary,
                        "steps": steps, "steady": steady, "steps_to_adjust": steps_to_adjust(steps, steady)})
    return {"order": order, "new_terrain": new_terrain, "individuals": per_ind,
            "step_table": pooled_steps(per_ind)}


def pooled_steps(per_ind: list[dict], steps_range=range(-2, 5)) -> list[dict]:
    """Mean +- sd over individuals of each variable at each step index."""
    table = []
    for k in steps_range:
        row = {"step": k}
        for v in VARIABLES:
            vals = [s[v] for ind in per_ind for s in ind["steps"] if s["step"] == k and s[v] is not None]
            row[v] = float(np.mean(vals)) if vals else None
            row[v + "_sd"] = float(np.std(vals, ddof=1)) if len(vals) > 1 else None
            row["n"] = max(row.get("n", 0), len(vals))
        table.append(row)
    return table


def transition_blocks(res: dict | None, reason: str | None = None) -> list:
    """The report's transition section as document blocks (``analysis.render``)."""
    if not res:
        return [("h2", "Terrain transition"), ("p", f"Not run: {reason}")]
    old, new = res["order"].split("_to_")

    def pm(row, v):
        m, s = row[v], row[v + "_sd"]
        return "n/a" if m is None else (f"{m:.2f}" if s is None else f"{m:.2f} ± {s:.2f}")
    steps = [[row["step"], row["n"]] + [pm(row, v) for v in VARIABLES] for row in res["step_table"]]
    adjust = [[ind["individual"], "yes" if ind["fell"] else "no"] +
              ["-" if ind["steps_to_adjust"][v] is None else ind["steps_to_adjust"][v] for v in VARIABLES]
              for ind in res["individuals"]]
    return [("h2", f"Terrain transition ({old} -> {new})"),
            ("p", f"Agent: {res.get('agent')}. Right-hind strides indexed by step (0 = first touchdown on the new "
                  f"surface), mean ± sd over {len(res['individuals'])} individuals; each step measured with the "
                  "conventions of the surface it lands on; W_muscle per step / E_touchdown (paper's definition)."),
            ("table", ["step", "n", "touchdown foot angle (deg)", "knee extension in stance (deg)", "W_muscle"], steps),
            ("p", f"Steps until within 1 sd of the agent's steady value on pure {new} (per individual; '-' = not "
                  "reached in the recording; the paper: partial on the first step, full on the second):"),
            ("table", ["individual", "fell", *VARIABLES], adjust)]
