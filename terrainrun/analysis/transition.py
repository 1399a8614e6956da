"""Step-by-step adjustment across a terrain boundary (the transition track, ``TERRAIN_ENV_ID["transition"]``).

The paper (Discussion) saw the animals adjust foot posture partially on the first step on a new
surface and fully on the second ("when confronted by a substrate which transitioned from solid
into granular (or vice versa)"). Here every right-hind stride of a transition rollout is
measured with the conventions of the surface its foot lands on (the report's gait and
energetics analysis, run once with each terrain's conventions) and indexed by step: 0 is the
first touchdown on the new surface, -1 the last one on the old.

Steps to adapt: for each foot variable of ``ADAPT_VARIABLES`` (the touchdown foot angle along the
fourth toe MP -> T, the right hind foot's maximum depth below the surface in stance, the MP joint
height at mid-stance) the number of steps on the new surface until its value first lies within
1 sd of the steady value: 1 when the first step on the new surface already does, 2 when the
second does (the paper's "fully on the second step"), None when no recorded step does. The
steady value is mean +- sd (ddof 1) over the same policy's strides on the pure new terrain with
the same individual. ``WINDOW`` is what the report tabulates: the last two steps on the old
surface and the first four on the new. Paper units at this edge (deg, cm, energies per step /
E_touchdown) as in the report.

``terrainrun.analysis.metrics`` (pandas) is imported inside ``run_transition``: the command line
imports this module (through ``experiments.agent_report``) for ``terrainrun --help``.
``record_policy`` is looked up on its module at each call (the tests replace it).
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np

from terrainrun.analysis import recording
from terrainrun.analysis.energetics import analyse_energetics
from terrainrun.analysis.gait import analyse_gait
from terrainrun.envs.registration import course_kwargs, same_version_env_id

# the foot's adaptation, tabulated per individual with its steps to adapt
ADAPT_VARIABLES = ("touchdown_foot_angle_deg", "max_hind_foot_depth_stance_cm", "midstance_mp_height_cm")
VARIABLES = ADAPT_VARIABLES + ("knee_extension_stance_deg", "W_muscle")     # every step row carries these
LABELS = {"touchdown_foot_angle_deg": "touchdown foot angle MP->T (deg)",
          "max_hind_foot_depth_stance_cm": "max foot depth in stance (cm)",
          "midstance_mp_height_cm": "MP height at mid-stance (cm)",
          "knee_extension_stance_deg": "knee extension in stance (deg)", "W_muscle": "W_muscle"}
WINDOW = (-2, -1, 0, 1, 2, 3)       # last two steps on the old surface, first four on the new
ORDERS = ("solid_to_granular", "granular_to_solid")


def _rows(arrays: dict, meta: dict, terrain: str) -> list[dict]:
    m = dict(meta, terrain=terrain)
    g = analyse_gait(arrays, m, 0.0)
    e_rows, _ = analyse_energetics(arrays, m, g.strides)
    return [{**a, **b} for a, b in zip(g.rows, e_rows)]


def surface_at(x_m: float, bed_x_range_m: tuple[float, float]) -> str:
    return "granular" if bed_x_range_m[0] <= x_m <= bed_x_range_m[1] else "solid"


def new_terrain_of(order: str) -> str:
    if order not in ORDERS:
        raise ValueError(f"transition_order has value {order!r}; allowed: {', '.join(ORDERS)}")
    return order.split("_to_")[1]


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
    """Mean and sd (ddof 1) of each variable over steady strides on the pure new terrain."""
    out = {}
    for v in VARIABLES:
        vals = np.array([_num(r.get(v)) for r in rows if _num(r.get(v)) is not None], dtype=float)
        out[v] = {"mean": float(vals.mean()) if vals.size else None,
                  "sd": float(vals.std(ddof=1)) if vals.size > 1 else None, "n": int(vals.size)}
    return out


def steps_to_adapt(steps: list[dict], steady: dict, variables=ADAPT_VARIABLES) -> dict:
    """Per variable: {"steps": n, "new_steps": m, "reason": ...}. n = 1 + the index of the first
    step on the new surface (index >= 0) whose value lies within 1 sd of the steady mean (1: the
    first step on the new surface, 2: the second), None when none of the m recorded steps on the
    new surface does or when it cannot be judged (``reason`` says which)."""
    new = sorted((s for s in steps if s["step"] >= 0), key=lambda s: s["step"])
    out = {}
    for v in variables:
        st = steady.get(v) or {}
        mean, sd = st.get("mean"), st.get("sd")
        vals = [(s["step"], s.get(v)) for s in new]
        n_new = sum(x is not None for _, x in vals)
        rec = {"steps": None, "new_steps": n_new, "reason": None}
        if mean is None or sd is None:
            rec["reason"] = (f"no steady value on the pure new terrain ({st.get('n', 0)} stride(s) with a value; "
                             "needs 2 for an sd)")
        elif not n_new:
            rec["reason"] = "no step on the new surface with a value"
        else:
            rec["steps"] = next((k + 1 for k, x in vals if x is not None and abs(x - mean) <= sd), None)
            if rec["steps"] is None:
                rec["reason"] = f"not within 1 sd in the {n_new} recorded step(s) on the new surface"
        out[v] = rec
    return out


def adaptation_rows(per_ind: list[dict], window=WINDOW, variables=ADAPT_VARIABLES) -> list[dict]:
    """One row per (individual, variable): the values at the steps of ``window`` (None where the
    recording has no such step or no value), the steady value and the steps to adapt."""
    rows = []
    for ind in per_ind:
        by_step = {s["step"]: s for s in ind["steps"]}
        for v in variables:
            st, ad = ind["steady"][v], ind["steps_to_adapt"][v]
            rows.append({"individual": ind["individual"], "variable": v,
                         "values": [by_step[k].get(v) if k in by_step else None for k in window],
                         "steady_mean": st["mean"], "steady_sd": st["sd"], "steady_n": st["n"],
                         "steps_to_adapt": ad["steps"], "reason": ad["reason"]})
    return rows


def run_transition(agent, individuals, seconds: float, seed: int = 0, steady_seconds: float = 2.5,
                   warmup_s: float = 1.0, steady_rows: list | None = None, steady_source: str | None = None) -> dict:
    """Record ``agent`` on its transition track once per individual (Morphology list; episode seed
    ``seed + k``) and take the steady values on the pure new terrain: from ``steady_rows`` (one
    list of stride rows per individual: the same policy's strides on the pure new terrain, e.g.
    the report's own recordings; ``steady_source`` says what they are) or, without them, from a
    recording of ``steady_seconds`` per individual. Returns per-individual steps, steady values
    and steps to adapt, the per-individual adaptation table and the pooled step table."""
    from terrainrun.analysis.metrics import analyse_individual

    kw = course_kwargs(agent.env_kwargs, "transition")
    order = kw.get("transition_order", "solid_to_granular")
    new_terrain = new_terrain_of(order)
    if steady_rows is not None and len(steady_rows) != len(individuals):
        raise ValueError(f"steady_rows has {len(steady_rows)} entries; allowed: one per individual "
                         f"({len(individuals)})")
    per_ind = []
    for k, ind in enumerate(individuals):
        env = gym.make(same_version_env_id(agent.env_id, "transition"), max_episode_steps=None,
                       **dict(kw, morphology=ind, randomize_morphology=False))
        try:
            arrays, meta = recording.record_policy(env.unwrapped, agent.act, seconds, seed=seed + k)
            bed = env.unwrapped.sim.params[0]
            bed_range = (float(bed["bed_x_min_m"]), float(bed["bed_x_max_m"]))
            boundary = env.unwrapped.transition_distance_m
        finally:
            env.close()
        steps = transition_steps(arrays, meta, bed_range, new_terrain)
        if steady_rows is not None:
            rows = steady_rows[k]
        else:
            pure_kw = {k2: v for k2, v in kw.items() if k2 not in ("transition_order", "transition_distance_m")}
            env = gym.make(same_version_env_id(agent.env_id, new_terrain), max_episode_steps=None,
                           **dict(pure_kw, terrain=new_terrain, morphology=ind, randomize_morphology=False))
            try:
                s_arrays, s_meta = recording.record_policy(env.unwrapped, agent.act, steady_seconds, seed=seed + k)
            finally:
                env.close()
            rows = analyse_individual(s_arrays, s_meta, f"steady_{k}", warmup_s)["rows"]
        steady = steady_values(rows)
        per_ind.append({"individual": k, "fell": bool(meta.get("fell")), "boundary_x_m": boundary,
                        "steps": steps, "steady": steady, "steps_to_adapt": steps_to_adapt(steps, steady)})
    if steady_rows is None:
        steady_source = (f"the same agent's strides (after {warmup_s:g} s) in {steady_seconds:g} s on pure "
                         f"{new_terrain}, the same individuals and seeds")
    return {"order": order, "new_terrain": new_terrain, "individuals": per_ind, "window": list(WINDOW),
            "adapt_variables": list(ADAPT_VARIABLES), "steady_source": steady_source,
            "adaptation": adaptation_rows(per_ind), "step_table": pooled_steps(per_ind)}


def pooled_steps(per_ind: list[dict], steps_range=WINDOW) -> list[dict]:
    """Mean +- sd over individuals of each variable at each step index."""
    table = []
    for k in steps_range:
        row = {"step": k}
        for v in VARIABLES:
            vals = [s[v] for ind in per_ind for s in ind["steps"] if s["step"] == k and s.get(v) is not None]
            row[v] = float(np.mean(vals)) if vals else None
            row[v + "_sd"] = float(np.std(vals, ddof=1)) if len(vals) > 1 else None
            row["n"] = max(row.get("n", 0), len(vals))
        table.append(row)
    return table


def _f(x, digits=2) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def transition_blocks(res: dict | None, reason: str | None = None) -> list:
    """The report's transition section as document blocks (``analysis.render``)."""
    if not res:
        return [("h2", "Terrain transition"), ("p", f"Not run: {reason}")]
    old, new = res["order"].split("_to_")

    def pm(row, v):
        m, s = row[v], row[v + "_sd"]
        return "n/a" if m is None else (f"{m:.2f}" if s is None else f"{m:.2f} ± {s:.2f}")
    steps = [[row["step"], row["n"]] + [pm(row, v) for v in VARIABLES] for row in res["step_table"]]
    window = res.get("window", list(WINDOW))
    adapt = [[r["individual"], LABELS.get(r["variable"], r["variable"])] + [_f(x) for x in r["values"]] +
             ["-" if r["steady_mean"] is None else f"{_f(r['steady_mean'])} ± {_f(r['steady_sd'])} (n={r['steady_n']})",
              r["steps_to_adapt"] if r["steps_to_adapt"] is not None else f"- ({r['reason']})"]
             for r in res.get("adaptation", [])]
    falls = [i["individual"] for i in res["individuals"] if i["fell"]]
    return [("h2", f"Terrain transition ({old} -> {new})"),
            ("p", f"Agent: {res.get('agent')}. Right-hind strides indexed by step (0 = first touchdown on the new "
                  f"surface, -1 = last on the old), each measured with the conventions of the surface it lands on. "
                  f"{len(res['individuals'])} individuals; fell: {', '.join(map(str, falls)) or 'none'}."),
            ("h3", "Steps to adapt, per individual"),
            ("p", f"The right hind foot on the last two steps on {old} and the first four on {new}; steady = mean ± sd "
                  f"over {res.get('steady_source') or 'the same agent on pure ' + new}. Steps to adapt = the number "
                  f"of steps on {new} until the value is first within 1 sd of the steady value (1 = on the first "
                  "step; the paper: partly adjusted on the first step, fully on the second, i.e. 2)."),
            ("table", ["individual", "variable", *[f"step {k}" for k in window], f"steady on {new}",
                       "steps to adapt"], adapt),
            ("h3", "All individuals, by step"),
            ("p", "Mean ± sd over individuals; W_muscle per step / E_touchdown (paper's definition)."),
            ("table", ["step", "n", *[LABELS[v] for v in VARIABLES]], steps)]
