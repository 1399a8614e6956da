"""Per-individual measurement and the metrics of the report: every Table 2 and Table 3 number of
Li, Hsieh & Goldman (2012) beside the simulation's, measured the paper's way.

Per individual (one rollout of one morphology on one terrain): strides after the warm-up are
measured (:mod:`gait`, :mod:`energetics`); the strides that meet the paper's acceptance criteria
(speed change < 20%, straight run) are used, or all strides if none does (said so); the
individual's value of a variable is the mean over its strides used. ``sim`` = mean +- sd (ddof 1)
over individuals, as the paper's mean +- sd over its 7 representative runs. Anything that cannot
be computed is ``null`` with a ``reason``; the JSON never holds NaN. Which Table 2 entries the
gait prior sets ("prior-constrained", ``PRIOR_CONSTRAINED``) and the agreement counts are at the end.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from terrainrun.analysis import stats
from terrainrun.analysis.energetics import JOINT_PREFIX, analyse_energetics, cost_of_transport
from terrainrun.analysis.gait import EXTRAS, analyse_gait
from terrainrun.envs.animal_gait import PRIOR_TABLE2_KEYS
from terrainrun.reference import load_li2012

TERRAINS = ("solid", "granular")
SKIP_KEYS = ("columns", "notes", "normalization")
RATIO_KEY = "E_return_fraction_of_delta_E_mech_solid"
ENERGY_EXTRAS = ("cost_of_transport", "E_mid_swing_RH", "E_min_stance", "E_storage_max_stance",
                 "E_return_R_times_storage", "E_return_measured", "E_substrate_bed_work", "E_substrate_bed_work_stance",
                 "W_actuator_positive", "W_actuator_positive_upper_hind_leg")

DEFINITIONS = {
    "mean_forward_speed_m_per_s": "CoM-marker x displacement over the stride / stride period",
    "stride_frequency_Hz": "1 / time between successive right-hind (RH) touchdowns (force > 5% body weight, debounced)",
    "duty_factor": "RH stance / stride period; takeoff by force on solid, by the knee criterion on granular (paper)",
    "stride_length_m": "CoM-marker x displacement over the stride (= speed / frequency)",
    "mean_com_height_cm": "mean CoM-marker height above the surface over the stride",
    "com_vertical_oscillation_cm": "highest - lowest CoM-marker height over the stride",
    "lowest_com_height_cm": "minimum CoM-marker height over the stride",
    "time_of_lowest_com_height_stride_fraction": "phase of the lowest CoM height within the RH step (RH touchdown "
                                                 "to LH touchdown)",
    "highest_com_height_cm": "maximum CoM-marker height over the stride",
    "time_of_highest_com_height_stride_fraction": "phase of the highest CoM height within the RH step (RH touchdown "
                                                  "to LH touchdown)",
    "com_lateral_oscillation_cm": "max - min of the CoM-marker position normal to the running direction, linearly "
                                  "detrended over the stride",
    "mean_pelvis_height_cm": "mean height of marker P over the stride",
    "mean_trunk_pitch_deg": "mean elevation of the P->N line above horizontal (nose up positive)",
    "touchdown_knee_height_cm": "height of marker K at RH touchdown",
    "lowest_knee_height_cm": "minimum height of K during RH stance",
    "knee_vertical_displacement_stance_cm": "touchdown knee height - lowest knee height in stance",
    "touchdown_knee_angle_deg": "interior angle H-K-A at RH touchdown",
    "lowest_knee_angle_deg": "minimum H-K-A angle during RH stance",
    "highest_knee_angle_deg": "maximum H-K-A angle during RH stance",
    "knee_extension_stance_deg": "maximum H-K-A angle after the stance minimum - that minimum",
    "mean_leg_sprawl_angle_stance_deg": "mean over stance of the hip->digit tip (solid) / hip->ankle (granular) "
                                        "line's angle from the horizontal plane in the posterior view (paper's "
                                        "definition)",
    "touchdown_foot_angle_deg": "angle of the fourth toe MP->T below the horizontal at RH touchdown (paper: "
                                "'measured along the fourth toe')",
    "E_touchdown": "CoM mechanical energy 0.5 m v^2 + m g z (whole-body CoM) at RH touchdown / itself (= 1)",
    "E_mid_stance": "CoM energy at the midpoint of RH stance / E_touchdown",
    "E_aerial": "CoM energy at the midpoint between RH takeoff and the next LH touchdown / E_touchdown",
    "delta_E_mech": "1 - E_mid_stance",
    "E_storage": "RH tendon elastic energy at mid-stance / E_touchdown",
    "E_return": "R * E_storage (paper; R = the individual's hind-limb resilience)",
    "E_substrate": "sum of F_z d|z| while the RH foot sinks below the surface (the penetration), RH touchdown to "
                   "the next, / E_touchdown (paper's Appendix: integral of F_z d|z| from 0 to |z|max); 0 on solid",
    "W_muscle": "paper's energy balance per step / E_touchdown: solid delta_E_mech - E_return; granular "
                "E_substrate + delta_E_mech (the paper's Table 3: 0.17 + 0.14 = 0.31)",
    RATIO_KEY: "E_return / delta_E_mech (ratio of the individual's means; solid only)",
    "cost_of_transport": "extra: positive work of all actuators over the stride / (m g stride length) (mechanical "
                         "cost of transport, dimensionless)",
    "W_actuator_positive": "extra: positive work of all actuators over the stride / 2 (per step) / E_touchdown",
    "E_substrate_bed_work": "extra: -(bed work on the RH foot, all axes, from RH touchdown to the next) / E_touchdown",
    "midstance_mp_height_cm": "extra: height of marker MP above the surface at the midpoint of RH stance (< 0: "
                              "below it)",
    "max_hind_foot_depth_stance_cm": "extra: maximum depth of the RH foot's lowest element below the surface during "
                                     "RH stance (< 0: above it)",
    "touchdown_in_prior_early_swing_share": "extra: share of the strides whose RH touchdown falls in the first half "
                                            "of the oscillator prior's swing (stance-warped phase psi in [pi, 3 pi/2), "
                                            "just after the prior's takeoff): a second landing in the prior's cycle",
    "peak_vertical_force_stance_body_weights": "extra: largest RH vertical ground force (low-passed at 75 Hz like "
                                               "the kinematics) from touchdown to takeoff / body weight (the "
                                               "paper's Appendix: 0.3 N at mid-stance on solid, 2.8 body weights)",
    "heel_load_share_midstance": "extra: share of the RH foot's vertical load on its heel (metatarsus, ankle->MP) "
                                 "over the middle third of RH stance",
    "toe_load_share_midstance": "extra: share of the RH foot's vertical load on its toe segment (PP->T) over the "
                                "middle third of RH stance",
}


# ---------------------------------------------------------------- helpers
def _f(x) -> float | None:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def reference_keys() -> dict[str, list[str]]:
    ref = load_li2012()
    return {"gait": [k for k in ref["gait_table2"] if k not in SKIP_KEYS],
            "energetics": [k for k in ref["energetics_table3"] if k not in SKIP_KEYS]}


def paper_value(key: str, terrain: str):
    ref = load_li2012()
    i = TERRAINS.index(terrain)
    if key == RATIO_KEY:
        return ref["energetics_table3"][key] if terrain == "solid" else None
    for table in ("gait_table2", "energetics_table3"):
        if key in ref[table]:
            v = ref[table][key][i]
            return None if v is None else [float(v[0]), float(v[1])]
    return None


# ---------------------------------------------------------------- one individual
def analyse_individual(arrays: dict, meta: dict, label: str, warmup_s: float = 1.0,
                       max_strides: int | None = None) -> dict:
    """Measure one rollout; returns rows/curves of the strides used plus all rows and notes."""
    terrain = meta.get("terrain")
    if terrain not in TERRAINS:
        raise ValueError(f"rollout {label!r}: meta terrain {terrain!r}; allowed: {TERRAINS}")
    g = analyse_gait(arrays, meta, warmup_s, max_strides)
    e_rows, e_curves = analyse_energetics(arrays, meta, g.strides)
    rows = [{**a, **b} for a, b in zip(g.rows, e_rows)]
    mass = _f(meta.get("mass_kg"))
    for r in rows:
        r["cost_of_transport"] = cost_of_transport(r, mass) if mass is not None else float("nan")
    curves = [{**a, **b} for a, b in zip(g.curves, e_curves)]
    notes = list(g.notes)
    if meta.get("fell"):
        t_end = float(arrays["t_s"][-1])
        notes.append(f"the policy fell (flipped) at t = {t_end:.2f} s" if not meta.get("sim_unstable")
                     else f"the simulation went unstable at t = {t_end:.2f} s")
    used = [bool(r["accepted"]) for r in rows]
    if rows and not any(used):
        used = [True] * len(rows)
        notes.append("no stride met the paper's acceptance criteria (speed change < 20%, heading within "
                     "30 deg of +x): all strides used")
    for r, u in zip(rows, used):
        r["used"] = u
        for s in (x for x in g.strides if x.t0 == r["t_touchdown_s"]):
            if s.notes:
                r["notes"] = "; ".join(s.notes)
    morph = meta.get("morphology", {})
    return {"label": label, "terrain": terrain, "svl_m": _f(morph.get("svl_m")),
            "mass_kg": _f(meta.get("mass_kg")), "hind_foot_area_m2": _f(morph.get("hind_foot_area_m2")),
            "mp_radius_m": _f(morph.get("mp_radius_m")), "cpg_gait": meta.get("cpg_gait"),
            "fell": bool(meta.get("fell")), "seconds": float(arrays["t_s"][-1]), "notes": notes,
            "all_rows": rows, "rows": [r for r, u in zip(rows, used) if u],
            "curves": [c for c, u in zip(curves, used) if u]}


def individual_value(ind: dict, key: str) -> tuple[float | None, str | None]:
    """Mean over the individual's strides used, or (None, reason)."""
    if not ind["rows"]:
        return None, f"{ind['label']}: " + ("; ".join(ind["notes"]) or "no stride")
    if key == RATIO_KEY:
        if ind["terrain"] != "solid":
            return None, "defined for solid only (the paper's E_return fraction)"
        de = np.nanmean([r["delta_E_mech"] for r in ind["rows"]])
        er = np.nanmean([r["E_return"] for r in ind["rows"]])
        if not de > 0:
            return None, f"{ind['label']}: delta_E_mech = {de:.3g} <= 0 (CoM energy did not drop in early stance)"
        return float(er / de), None
    v = np.array([r.get(key, np.nan) for r in ind["rows"]], dtype=float)
    if not np.isfinite(v).any():
        return None, f"{ind['label']}: {key} undefined in every stride"
    return float(np.nanmean(v)), None


# ---------------------------------------------------------------- metrics
def sim_mean(metrics: dict, terrain: str, key: str) -> float | None:
    """The sim mean of ``key`` on ``terrain`` (None when it could not be computed)."""
    rec = metrics.get(terrain, {}).get(key) or {}
    return rec["sim"][0] if rec.get("sim") else None


def variable_record(inds: list, key: str, terrain: str, missing: str | None, is_paper_key: bool) -> dict:
    paper = paper_value(key, terrain) if is_paper_key else None
    rec = {"sim": None, "paper": paper, "within_1sd": None, "per_individual": [],
           "individuals": [i["label"] for i in inds], "n_individuals": 0,
           "paper_key": is_paper_key, "reason": None}
    if missing:
        rec["reason"] = missing
        return rec
    vals, reasons = [], []
    for ind in inds:
        v, why = individual_value(ind, key)
        rec["per_individual"].append(v)
        if v is None:
            reasons.append(why)
        else:
            vals.append(v)
    rec["n_individuals"] = len(vals)
    if not vals:
        rec["reason"] = "no individual gives a value: " + " | ".join(sorted(set(reasons)))
        return rec
    sd = float(np.std(vals, ddof=1)) if len(vals) > 1 else None
    rec["sim"] = [float(np.mean(vals)), sd]
    notes = []
    if sd is None:
        notes.append("one individual only: no sd")
    if reasons:
        notes.append(f"{len(reasons)} individual(s) without a value: " + " | ".join(sorted(set(reasons))))
    if paper is not None:
        rec["within_1sd"] = bool(abs(rec["sim"][0] - paper[0]) <= paper[1] + 1e-9)
    else:
        notes.append("the paper gives no value for this terrain" if is_paper_key else "not in the paper")
    rec["reason"] = "; ".join(notes) or None
    return rec


def metric_keys(results: dict) -> tuple[list[str], list[str]]:
    ref = reference_keys()
    paper_keys = ref["gait"] + ref["energetics"]
    extra = list(EXTRAS) + list(ENERGY_EXTRAS)
    joints = sorted({k for inds in results.values() for i in inds for r in i["rows"] for k in r
                     if k.startswith(JOINT_PREFIX)})
    return paper_keys, extra + joints


def build_metrics(results: dict, missing: dict) -> dict:
    paper_keys, extra = metric_keys(results)
    out = {}
    for terrain in TERRAINS:
        inds = results.get(terrain, [])
        out[terrain] = {k: variable_record(inds, k, terrain, missing.get(terrain), k in paper_keys)
                        for k in paper_keys + extra}
    return out


def per_individual_table(results: dict, keys: list[str]) -> pd.DataFrame:
    rows = []
    for terrain, inds in results.items():
        for ind in inds:
            r = {"terrain": terrain, "individual": ind["label"], "svl_m": ind["svl_m"]}
            for k in keys:
                r[k] = individual_value(ind, k)[0]
            rows.append(r)
    return pd.DataFrame(rows).astype({k: float for k in keys + ["svl_m"]}) if rows else pd.DataFrame()


def run_statistics(results: dict) -> dict:
    ref = reference_keys()
    keys = ref["gait"] + ref["energetics"]
    table = per_individual_table(results, keys)
    out = {"ancova": {}, "energetics": {}}
    if table.empty:
        out["reason"] = "no individual with a stride"
        return out
    if set(table.terrain) >= set(TERRAINS):
        out["ancova"] = stats.substrate_tests(table, ref["gait"])
    else:
        out["ancova_reason"] = "the substrate effect needs both terrains; only " + ", ".join(sorted(set(table.terrain)))
    out["energetics"] = stats.energy_tests(table)
    return out


# ---------------------------------------------------------------- prior-constrained entries and agreement
# The agents run a residual policy on an oscillator prior (``envs.cpg``): the prior sets some
# Table 2 entries directly (its stride frequency and duty factor always; a prior built from the
# paper's kinematics also its postures), so agreement on those says little about what the policy
# learned. The report marks them "prior-constrained" and counts agreement with the paper (sim mean
# within the paper's mean +- 1 sd) separately for them, for the emergent Table 2 entries, for
# Table 3 (no prior sets an energy) and overall.
#
# ``PRIOR_CONSTRAINED`` is the one place that says which entries each prior sets, keyed by the
# agent's ``cpg_gait`` name; the prior's owner keeps it up to date. A gait not listed (the
# speed-searched presets, a mapping) sets ``DEFAULT_PRIOR_CONSTRAINED``: the oscillator's
# frequency and duty factor.
DEFAULT_PRIOR_CONSTRAINED = frozenset({"stride_frequency_Hz", "duty_factor"})
# the prior built from the paper's Table 2 by inverse kinematics (envs.animal_gait), and the same
# prior refined by CMA-ES ("*_refined"), either swing: they set the same entries (its own list), to
# other values
_ANIMAL = frozenset(PRIOR_TABLE2_KEYS)
PRIOR_CONSTRAINED: dict[str, frozenset] = {name: _ANIMAL for name in ("animal", "animal_refined", "animal_lifted",
                                                                      "animal_lifted_refined")}
NOT_COUNTED = ("E_touchdown",)    # 1 by the normalization itself, not a measurement


def constrained_keys(cpg_gaits) -> frozenset:
    """Table 2 keys set by the priors named ``cpg_gaits`` (the gait names of one terrain's
    individuals; None, an unlisted name or no name at all: the default)."""
    out = set()
    for g in set(cpg_gaits) or {None}:
        out |= PRIOR_CONSTRAINED.get(g, DEFAULT_PRIOR_CONSTRAINED)
    return frozenset(out)


def constrained_by_terrain(results: dict, terrains) -> dict[str, list[str]]:
    """{terrain: sorted prior-constrained keys} from the individuals' recorded ``cpg_gait``."""
    return {t: sorted(constrained_keys(i.get("cpg_gait") for i in results.get(t, []))) for t in terrains}


def agreement_counts(metrics: dict, table2_keys, table3_keys, constrained: dict) -> dict:
    """Entries (terrain, key) with a paper value, by group: {group: {"within": n, "of": m,
    "entries": [...]}}. An entry whose sim value is missing counts as not within."""
    groups = {"prior_constrained": [], "emergent_table2": [], "table3": []}
    for terrain, cons in constrained.items():
        for key in list(table2_keys) + list(table3_keys):
            rec = metrics.get(terrain, {}).get(key)
            if rec is None or rec.get("paper") is None or key in NOT_COUNTED:
                continue
            group = "table3" if key in table3_keys else ("prior_constrained" if key in cons else "emergent_table2")
            groups[group].append((terrain, key, rec.get("within_1sd") is True))
    out = {g: {"within": sum(ok for *_, ok in e), "of": len(e), "entries": [f"{t}/{k}" for t, k, _ in e]}
           for g, e in groups.items()}
    out["emergent"] = {"within": out["emergent_table2"]["within"] + out["table3"]["within"],
                       "of": out["emergent_table2"]["of"] + out["table3"]["of"]}
    out["overall"] = {"within": out["emergent"]["within"] + out["prior_constrained"]["within"],
                      "of": out["emergent"]["of"] + out["prior_constrained"]["of"]}
    return out
