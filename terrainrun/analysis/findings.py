"""The paper's seven headline findings, each judged by numeric criteria on the report's data.

``FINDING_PHRASES`` names each finding by an id and the phrase that identifies its text in
``li2012.json`` (so a reordered or edited list cannot pair a finding with another's criteria);
``CRITERIA`` holds each finding's criteria by id. A criterion is a text (``{v}`` is the measured
value, ``{r}`` a reference value where there is one), a function of the evidence giving the value
(None: could not be measured) and a test. A finding is "reproduced" when every criterion is met,
"not reproduced" when one fails, "not assessed" when none fails but one could not be measured.

Evidence: the metrics of both terrains (:mod:`metrics`), the foot-area sweep (the granular agent
on individuals whose hind foot area is scaled, ``experiments.morphology.agent_sweep``) and the
transition track (``analysis.transition.run_transition``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from terrainrun.analysis.metrics import RATIO_KEY, TERRAINS, sim_mean
from terrainrun.analysis.transition import steps_to_adapt
from terrainrun.common import GRAVITY_M_PER_S2, loglog_slope
from terrainrun.model.morphology import table1_mean_sd
from terrainrun.reference import load_li2012

FINDING_PHRASES = {
    "spring_mass_com": "spring-mass system",
    "stride_length": "stride length about 15% shorter",
    "solid_foot": "solid: digitigrade",
    "granular_foot": "granular: plantigrade",
    "muscle_work": "upper hind leg muscles",
    "foot_area": "larger foot sinks less",
    "transition": "solid-to-granular transition",
}
MAX_HEEL_LOAD_SHARE = 0.1          # digitigrade: the heel (ankle -> MP) carries ~no load
POSTURE_VARIABLE = "touchdown_foot_angle_deg"   # the transition's "foot posture"
POSTURE_LABEL = "touchdown foot angle"           # ... as the criteria's texts name it


@dataclass
class Evidence:
    metrics: dict
    present: tuple = TERRAINS            # terrains with measured individuals
    foot_area: dict | None = None        # agent_sweep result, or None
    transition: dict | None = None       # run_transition result, or None
    reasons: dict = field(default_factory=dict)   # {finding id: why its evidence is missing}
    notes: dict = field(default_factory=dict)     # {finding id: how its evidence was obtained}


@dataclass(frozen=True)
class Criterion:
    name: str                 # unique within its finding
    text: str
    value: Callable[[Evidence], float | None]
    ok: Callable[[float, float | None], bool]
    ref: Callable[[Evidence], float | None] = lambda ev: None


def finding_texts() -> dict[str, str]:
    """{finding id: the paper's finding text}; every text must be matched by exactly one phrase."""
    texts = load_li2012()["headline_findings"]
    out = {}
    for fid, phrase in FINDING_PHRASES.items():
        hits = [t for t in texts if phrase in t]
        if len(hits) != 1:
            raise ValueError(f"finding {fid!r}: phrase {phrase!r} matches {len(hits)} of the reference's "
                             "headline_findings (needs exactly 1)")
        out[fid] = hits[0]
    unmatched = set(texts) - set(out.values())
    if unmatched:
        raise ValueError(f"reference headline findings without criteria: {sorted(unmatched)}")
    return out


# ---------------------------------------------------------------- evidence accessors
def _m(terrain: str, key: str):
    return lambda ev: sim_mean(ev.metrics, terrain, key)


def _diff(a, b):
    return lambda ev: None if a(ev) is None or b(ev) is None else a(ev) - b(ev)


def _absdiff(a, b):
    return lambda ev: None if _diff(a, b)(ev) is None else abs(_diff(a, b)(ev))


def _quotient(a, b):
    """a / b, defined only for b > 0."""
    return lambda ev: None if a(ev) is None or b(ev) is None or not b(ev) > 0 else a(ev) / b(ev)


def _ratio(key: str):
    def f(ev):
        g, s = sim_mean(ev.metrics, "granular", key), sim_mean(ev.metrics, "solid", key)
        return g / s if g is not None and s not in (None, 0) else None
    return f


def _positive_ratio(key: str):
    """granular / solid, defined only when the solid value is > 0 (a ratio to a negative or zero
    work is no "times as much")."""
    def f(ev):
        s = sim_mean(ev.metrics, "solid", key)
        return _ratio(key)(ev) if s is not None and s > 0 else None
    return f


def _paper_ratio(key: str):
    ref = load_li2012()["energetics_table3"][key]
    return lambda ev: ref[1][0] / ref[0][0]


def _sweep_slope(key: str):
    """Log-log slope of an agent-sweep variable against the hind-foot area (>= 3 areas)."""
    def f(ev):
        rows = [r for r in (ev.foot_area or {}).get("rows", []) if r.get(key) is not None and r[key] > 0]
        if len({r["foot_area_m2"] for r in rows}) < 3:
            return None
        s = loglog_slope([r["foot_area_m2"] for r in rows], [r[key] for r in rows])
        return s if math.isfinite(s) else None
    return f


def _mp_radius_cm(ev) -> float:
    return load_li2012()["anatomy"]["joint_radius_mm"]["metatarsal_phalangeal"] / 10.0


# ---------------------------------------------------------------- transition accessors
def transition_adaptation(res: dict | None, variable: str = POSTURE_VARIABLE) -> list[dict] | None:
    """Per individual of a transition result: ``variable`` on the last step on the old surface
    (step -1, "old") and the first on the new (step 0, "first"), its steady value on the pure new
    terrain and sd, and its steps to adapt (``analysis.transition.steps_to_adapt``: the numbers
    the report tabulates; computed from the steps where the result does not carry them). None
    without a transition result."""
    if not res:
        return None
    out = []
    for ind in res["individuals"]:
        at = {s["step"]: s.get(variable) for s in ind["steps"]}
        st = ind["steady"][variable]
        ad = (ind.get("steps_to_adapt") or {}).get(variable) or \
            steps_to_adapt(ind["steps"], ind["steady"], (variable,))[variable]
        out.append({"old": at.get(-1), "first": at.get(0), "steady": st["mean"], "steady_sd": st["sd"],
                    "steps": ad["steps"], "new_steps": ad["new_steps"]})
    return out


def _median(values) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else None


def _change_in_sds(p: dict) -> float | None:
    """|steady - old| / steady sd: how far the old surface's posture is from the new one's."""
    if p["old"] is None or p["steady"] is None or not p["steady_sd"]:
        return None
    return abs(p["steady"] - p["old"]) / p["steady_sd"]


def _first_step_fraction(p: dict) -> float | None:
    """(first - old) / (steady - old): the share of the change made on the first new step."""
    if p["old"] is None or p["first"] is None or p["steady"] is None or p["steady"] == p["old"]:
        return None
    return (p["first"] - p["old"]) / (p["steady"] - p["old"])


def _adapted_on_second_share(per_ind: list[dict]) -> float | None:
    """Share of the individuals whose steps to adapt is 2, over those where it is known: a number,
    or not adapted in >= 2 recorded steps on the new surface."""
    known = [p for p in per_ind if p["steps"] is not None or p["new_steps"] >= 2]
    return sum(p["steps"] == 2 for p in known) / len(known) if known else None


def _ta(fn):
    """Evidence -> fn(per-individual adaptation of the posture variable), None without one."""
    def f(ev):
        per = transition_adaptation(ev.transition)
        return None if not per else fn(per)
    return f


# ---------------------------------------------------------------- criteria, by finding id
def _spring_mass(t: str) -> list[Criterion]:
    D = _m(t, "duty_factor")
    in_stance = lambda v, r: r is not None and 0 < v < r          # noqa: E731
    return [
        Criterion(f"{t}_energy_dip", f"{t}: E_mid_stance = {{v}} < 1", _m(t, "E_mid_stance"), lambda v, r: v < 1),
        Criterion(f"{t}_energy_recovers", f"{t}: E_aerial - E_mid_stance = {{v}} > 0",
                  _diff(_m(t, "E_aerial"), _m(t, "E_mid_stance")), lambda v, r: v > 0),
        Criterion(f"{t}_lowest_com_in_stance", f"{t}: time of lowest CoM = {{v}} T within RH stance (< D = {{r}})",
                  _m(t, "time_of_lowest_com_height_stride_fraction"), in_stance, D),
        Criterion(f"{t}_lowest_speed_in_stance",
                  f"{t}: time of lowest forward speed = {{v}} T within RH stance (< D = {{r}})",
                  _m(t, "time_of_lowest_forward_speed_stride_fraction"), in_stance, D),
        Criterion(f"{t}_highest_com_after_stance",
                  f"{t}: time of highest CoM = {{v}} T after RH stance (>= D - 0.05 = {{r}})",
                  _m(t, "time_of_highest_com_height_stride_fraction"), lambda v, r: r is not None and v >= r,
                  lambda ev: None if D(ev) is None else D(ev) - 0.05),
        Criterion(f"{t}_lateral_at_stride_frequency",
                  f"{t}: lateral CoM spectrum 1st/2nd harmonic = {{v}} > 1 (oscillates at f)",
                  _m(t, "com_lateral_fundamental_ratio"), lambda v, r: v > 1),
    ]


CRITERIA: dict[str, list[Criterion]] = {
    "spring_mass_com": _spring_mass("solid") + _spring_mass("granular"),
    "stride_length": [
        Criterion("stride_length_ratio", "stride length granular/solid = {v} in [0.75, 0.95]",
                  _ratio("stride_length_m"), lambda v, r: 0.75 <= v <= 0.95),
        Criterion("speed_ratio", "speed granular/solid = {v} in [0.8, 1.25]", _ratio("mean_forward_speed_m_per_s"),
                  lambda v, r: 0.8 <= v <= 1.25),
        Criterion("duty_factor_difference", "|duty factor granular - solid| = {v} <= 0.05",
                  _absdiff(_m("granular", "duty_factor"), _m("solid", "duty_factor")), lambda v, r: v <= 0.05)],
    "solid_foot": [
        Criterion("heel_load", "solid: heel (ankle-MP segment) share of the RH vertical load in mid-stance = {v} "
                  f"<= {MAX_HEEL_LOAD_SHARE} (digitigrade: the toes carry the load)",
                  _m("solid", "heel_load_share_midstance"), lambda v, r: v <= MAX_HEEL_LOAD_SHARE),
        Criterion("mp_off_ground", "solid: MP joint height at mid-stance = {v} cm > the MP joint radius {r} cm "
                  "(MP off the ground)", _m("solid", "midstance_mp_height_cm"), lambda v, r: v > r, _mp_radius_cm),
        Criterion("tendon_storage", "solid: E_storage (tendon stretched at mid-stance) = {v} > 0.02",
                  _m("solid", "E_storage"), lambda v, r: v > 0.02),
        Criterion("tendon_return_fraction", "solid: E_return / delta_E_mech = {v} in [0.2, 0.6] (about 40%)",
                  _m("solid", RATIO_KEY), lambda v, r: 0.2 <= v <= 0.6)],
    "granular_foot": [
        Criterion("mp_subsurface", "granular: MP joint below the surface at mid-stance: height = {v} cm < 0",
                  _m("granular", "midstance_mp_height_cm"), lambda v, r: v < 0),
        Criterion("tip_subsurface", "granular: digit tip below the surface at mid-stance: height = {v} cm < 0",
                  _m("granular", "midstance_digit_tip_height_cm"), lambda v, r: v < 0),
        Criterion("flatter_touchdown", "touchdown foot angle (fourth toe) solid - granular = {v} deg > 0 "
                  "(flatter foot on sand)",
                  _diff(_m("solid", "touchdown_foot_angle_deg"), _m("granular", "touchdown_foot_angle_deg")),
                  lambda v, r: v > 0),
        Criterion("foot_rotation", "granular: foot (A->T) rotation during stance = {v} deg in [60, 120] (about pi/2)",
                  _m("granular", "foot_rotation_stance_deg"), lambda v, r: 60 <= v <= 120),
        Criterion("substrate_loss_balance", "granular: E_substrate / delta_E_mech = {v} in [0.67, 1.5] (about equal)",
                  _quotient(_m("granular", "E_substrate"), _m("granular", "delta_E_mech")),
                  lambda v, r: 0.67 <= v <= 1.5)],
    "muscle_work": [
        Criterion("solid_muscle_work_positive", "solid: W_muscle (paper's balance delta_E_mech - E_return) = {v} > 0 "
                  "(muscles make up a loss)", _m("solid", "W_muscle"), lambda v, r: v > 0),
        Criterion("muscle_work_ratio", "W_muscle granular/solid (paper's definition) = {v} in [2, 4] "
                  "(paper {r}, about 3x)", _positive_ratio("W_muscle"), lambda v, r: 2 <= v <= 4,
                  _paper_ratio("W_muscle")),
        Criterion("upper_leg_actuator_ratio", "upper hind leg (hip + knee) actuator positive work granular/solid = "
                  "{v} in [2, 4]", _ratio("W_actuator_positive_upper_hind_leg"), lambda v, r: 2 <= v <= 4)],
    "foot_area": [
        Criterion("depth_slope_negative", "foot-area sweep: log-log slope of the max hind-foot depth vs A_foot = {v} "
                  "< 0 (a larger foot sinks less)", _sweep_slope("max_hind_foot_depth_stance_cm"), lambda v, r: v < 0),
        Criterion("substrate_slope_negative", "foot-area sweep: log-log slope of E_substrate vs A_foot = {v} < 0 "
                  "(loses less)", _sweep_slope("E_substrate"), lambda v, r: v < 0),
        Criterion("substrate_slope_inverse_area", "foot-area sweep: log-log slope of E_substrate vs A_foot = {v} in "
                  "[-1.5, -0.5] (proportional to 1/A_foot: -1)", _sweep_slope("E_substrate"),
                  lambda v, r: -1.5 <= v <= -0.5)],
    "transition": [
        Criterion("posture_change", f"{POSTURE_LABEL}: median over individuals of |steady new-surface value - "
                  "last old-surface step| / steady sd = {v} > 1 (a posture to adjust to)",
                  _ta(lambda per: _median(_change_in_sds(p) for p in per)), lambda v, r: v > 1),
        Criterion("partial_first_step", f"{POSTURE_LABEL}: median over individuals of the share of the change made "
                  "on the first step on the new surface = {v}, in [0.1, 0.9] (partial)",
                  _ta(lambda per: _median(_first_step_fraction(p) for p in per)), lambda v, r: 0.1 <= v <= 0.9),
        Criterion("adapted_on_second_step", f"{POSTURE_LABEL}: share of individuals whose steps to adapt (first "
                  "step on the new surface within 1 sd of the steady value) is 2 = {v} >= 0.5 (fully on the second "
                  "step)", _ta(_adapted_on_second_share), lambda v, r: v >= 0.5)],
}


@dataclass(frozen=True)
class Context:
    """A measured quantity printed beside a finding's criteria that bears on why it fails; never
    part of the verdict. ``text`` formats ``{v}`` (the value) and ``{r}`` (a paper value)."""
    text: str
    value: Callable[[Evidence], float | None]
    ref: Callable[[Evidence], float | None] = lambda ev: None


def _appendix_body_weights(ev: Evidence) -> float:
    """The Appendix's mid-stance ground reaction force on solid (0.3 N) in body weights of the
    paper's mean animal (Table 1 mass)."""
    mass_kg = table1_mean_sd()["mass_kg"][0]
    return load_li2012()["tendon_model"]["midstance_ground_reaction_force_N"] / (mass_kg * GRAVITY_M_PER_S2)


def _granular_model_body_weights(ev: Evidence) -> float:
    """The Appendix's granular foot model: F_z,max = 5 pi m g / 9 per hind foot, in body weights."""
    return 5.0 * math.pi / 9.0


def _return_share_of_actuator_work(ev: Evidence) -> float | None:
    return _quotient(_m("solid", "E_return"), _m("solid", "W_actuator_positive"))(ev)


_SOLID_PEAK = ("solid: peak RH vertical force in stance = {v} body weights (the Appendix's mid-stance force: {r})")
_EARLY_SWING = ("{t}: share of strides that begin with a second landing in the prior's cycle (touchdown in the "
                "first half of its swing) = {{v}}; a second landing splits a cycle of the prior into two strides")
CONTEXT: dict[str, list[Context]] = {
    "stride_length": [
        Context(_EARLY_SWING.format(t="solid"), _m("solid", "touchdown_in_prior_early_swing_share")),
        Context(_EARLY_SWING.format(t="granular"), _m("granular", "touchdown_in_prior_early_swing_share"))],
    "solid_foot": [
        Context(_SOLID_PEAK, _m("solid", "peak_vertical_force_stance_body_weights"), _appendix_body_weights),
        Context(_EARLY_SWING.format(t="solid"), _m("solid", "touchdown_in_prior_early_swing_share"))],
    "spring_mass_com": [
        Context(_SOLID_PEAK, _m("solid", "peak_vertical_force_stance_body_weights"), _appendix_body_weights)],
    "granular_foot": [
        Context("granular: peak RH vertical force in stance = {v} body weights (the Appendix's foot model: {r})",
                _m("granular", "peak_vertical_force_stance_body_weights"), _granular_model_body_weights),
        Context("granular: max RH foot depth in stance = {v} cm (the Appendix's model: {r} cm)",
                _m("granular", "max_hind_foot_depth_stance_cm"),
                lambda ev: load_li2012()["granular_foot_rotation_model"]["max_foot_depth_cm"])],
    "muscle_work": [
        Context("solid: E_return / the actuators' positive work per step = {v} (the share of the muscle work the "
                "tendon can save)", _return_share_of_actuator_work)],
}


def context(fid: str, ev: Evidence) -> list[dict]:
    """The measured context of finding ``fid`` (``CONTEXT``; empty for the others), the entries
    that could be measured."""
    out = []
    for c in CONTEXT.get(fid, []):
        v, r = c.value(ev), c.ref(ev)
        if v is not None:
            out.append({"text": c.text.format(v=_fmt(v), r=_fmt(r)), "value": v})
    return out


def verdict(met: list[bool | None]) -> str:
    if any(m is False for m in met):
        return "not reproduced"             # one failed criterion suffices
    if not met or any(m is None for m in met):
        return "not assessed"
    return "reproduced"


def _fmt(x) -> str:
    return "n/a" if x is None else f"{x:.3g}"


def judge(c: Criterion, ev: Evidence) -> dict:
    v, r = c.value(ev), c.ref(ev)
    met = None if v is None else bool(c.ok(v, r))
    return {"name": c.name, "criterion": c.text.format(v=_fmt(v), r=_fmt(r)), "met": met, "value": v}


def headline_findings(ev: Evidence) -> list[dict]:
    """Every finding (in ``FINDING_PHRASES`` order) with its judged criteria, status and, where
    its evidence is missing, the reason."""
    out = []
    for fid, text in finding_texts().items():
        checks = [judge(c, ev) for c in CRITERIA[fid]]
        f = {"id": fid, "finding": text, "checks": checks, "status": verdict([c["met"] for c in checks]),
             "context": context(fid, ev)}
        if ev.notes.get(fid):
            f["note"] = ev.notes[fid]
        if f["status"] == "not assessed":
            f["reason"] = ev.reasons.get(fid) or ("a quantity is missing: " + "; ".join(
                c["criterion"] for c in checks if c["met"] is None))
        if set(ev.present) != set(TERRAINS):
            f.setdefault("reason", "only " + (", ".join(ev.present) or "no terrain") + " measured")
        out.append(f)
    return out
