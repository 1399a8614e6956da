"""The report's judgement: findings paired with their criteria by id, the digitigrade check on
synthetic toe- and heel-walkers, prior-constrained agreement counts, the foot-area, transition
and muscle-work criteria on constructed evidence, and one writer for md, html and json."""
import json
from pathlib import Path

import numpy as np
import pytest
from test_analysis import synthetic_rollout

from terrainrun.analysis import findings as F
from terrainrun.analysis import metrics as P
from terrainrun.analysis.metrics import analyse_individual, build_metrics
from terrainrun.reference import load_li2012


def _judged(fid: str, ev: F.Evidence) -> dict:
    checks = {c.name: F.judge(c, ev) for c in F.CRITERIA[fid]}
    return {"checks": checks, "status": F.verdict([c["met"] for c in checks.values()])}


# ------------------------------------------------------------------ findings by id
def test_every_reference_finding_has_criteria_by_id_whatever_its_position(monkeypatch):
    ref = load_li2012()
    assert set(F.CRITERIA) == set(F.FINDING_PHRASES)
    texts = F.finding_texts()
    assert sorted(texts.values()) == sorted(ref["headline_findings"])
    shuffled = {**ref, "headline_findings": list(reversed(ref["headline_findings"]))}
    monkeypatch.setattr(F, "load_li2012", lambda: shuffled)
    assert F.finding_texts() == texts                     # the same pairing after reordering
    assert "digitigrade" in F.finding_texts()["solid_foot"] and "transition" in F.finding_texts()["transition"]
    monkeypatch.setattr(F, "load_li2012", lambda: {**ref, "headline_findings": ref["headline_findings"] + ["new"]})
    with pytest.raises(ValueError, match="without criteria"):
        F.finding_texts()


# ------------------------------------------------------------------ digitigrade
def _walker(heel_share: float, heights_m: dict) -> dict:
    """Synthetic solid run whose right hind foot carries ``heel_share`` of its load on the heel
    (metatarsus), the rest on the toe, with the foot markers at constant heights."""
    arrays, meta, _ = synthetic_rollout("solid", n_strides=5)
    f = arrays["foot_force_N"][:, 0]
    arrays["hind_foot_segment_force_N"] = np.stack([heel_share * f, 0 * f, (1 - heel_share) * f], 1)
    for m, z in heights_m.items():
        arrays[f"marker_{m}"] = arrays[f"marker_{m}"].copy()
        arrays[f"marker_{m}"][:, 2] = z
    ind = analyse_individual(arrays, meta, "walker", warmup_s=0.05)
    return build_metrics({"solid": [ind]}, {"granular": "not measured"})


def test_a_toe_walker_passes_the_digitigrade_check_and_a_heel_walker_fails_it():
    toe = _judged("solid_foot", F.Evidence(_walker(0.0, {"A": 0.010, "MP": 0.005, "PP": 0.002, "T": 0.0005})))
    heel = _judged("solid_foot", F.Evidence(_walker(0.6, {"A": 0.0012, "MP": 0.0006, "PP": 0.0005, "T": 0.0005})))
    assert toe["checks"]["heel_load"]["value"] == pytest.approx(0.0)
    assert toe["checks"]["heel_load"]["met"] and toe["checks"]["mp_off_ground"]["met"]
    assert toe["checks"]["mp_off_ground"]["value"] == pytest.approx(0.5)          # cm
    assert heel["checks"]["heel_load"]["value"] == pytest.approx(0.6)
    assert heel["checks"]["heel_load"]["met"] is False and heel["checks"]["mp_off_ground"]["met"] is False
    assert heel["status"] == "not reproduced"


def test_context_reports_measured_values_and_never_changes_the_verdict(monkeypatch):
    """The solid foot's context: the stance's peak force beside the Appendix's 0.3 N in body weights
    of the paper's 11 g animal, computed from the measured rows; removing the context leaves the
    verdict as it was."""
    metrics = _walker(0.6, {"A": 0.0012, "MP": 0.0006, "PP": 0.0005, "T": 0.0005})
    ev = F.Evidence(metrics)
    found = {f["id"]: f for f in F.headline_findings(ev)}
    peak = found["solid_foot"]["context"][0]
    assert peak["value"] == pytest.approx(P.sim_mean(metrics, "solid", "peak_vertical_force_stance_body_weights"))
    assert 1.0 < peak["value"] < 1.15     # a one-body-weight square stance, low-passed (the filter overshoots)
    assert "(the Appendix's mid-stance force: 2.78)" in peak["text"]
    assert found["granular_foot"]["context"] == []           # no granular individual: nothing measured, nothing said
    assert [c["text"] for c in found["solid_foot"]["context"]] == [peak["text"]]   # no phase recorded: no share
    monkeypatch.setattr(F, "CONTEXT", {})
    bare = {f["id"]: f for f in F.headline_findings(ev)}
    assert all(bare[k]["status"] == found[k]["status"] and bare[k]["context"] == [] for k in found)


@pytest.mark.parametrize("terrain", ["solid", "granular"])
def test_recorded_segment_forces_sum_to_the_right_hind_foot_force(terrain):
    import gymnasium as gym

    from terrainrun.analysis.recording import record_policy
    from terrainrun.envs.registration import PURE_TERRAIN_ENV_ID

    env = gym.make(PURE_TERRAIN_ENV_ID[terrain], max_episode_steps=None)
    zero = np.zeros(env.action_space.shape)
    arrays, _ = record_policy(env.unwrapped, lambda obs: zero, 0.3, seed=0)
    env.close()
    seg, foot = arrays["hind_foot_segment_force_N"], arrays["foot_force_N"][:, 0]
    assert seg.shape == (foot.size, 3) and foot.max() > 0
    np.testing.assert_allclose(seg.sum(axis=1), foot, rtol=1e-9, atol=1e-12)


def test_without_segment_forces_the_digitigrade_check_is_not_assessed():
    arrays, meta, _ = synthetic_rollout("solid", n_strides=4)
    metrics = build_metrics({"solid": [analyse_individual(arrays, meta, "old", warmup_s=0.05)]}, {})
    assert _judged("solid_foot", F.Evidence(metrics))["checks"]["heel_load"]["met"] is None


# ------------------------------------------------------------------ prior-constrained counts
def test_prior_constrained_sets_name_table2_entries():
    table2 = set(load_li2012()["gait_table2"])
    for keys in [P.DEFAULT_PRIOR_CONSTRAINED, *P.PRIOR_CONSTRAINED.values()]:
        assert keys <= table2
    assert P.constrained_keys([]) == P.DEFAULT_PRIOR_CONSTRAINED
    assert P.constrained_keys(["solid", None]) == P.DEFAULT_PRIOR_CONSTRAINED
    assert P.constrained_keys(["animal"]) == P.PRIOR_CONSTRAINED["animal"]


def test_agreement_counts_each_group_and_overall():
    def rec(paper, within):
        return {"paper": paper, "within_1sd": within}
    metrics = {"solid": {"stride_frequency_Hz": rec([7.5, 1.6], True), "duty_factor": rec([0.46, 0.05], False),
                         "mean_com_height_cm": rec([3.2, 0.7], True), "E_touchdown": rec([1.0, 0.0], True),
                         "E_storage": rec([0.18, 0.13], True)},
               "granular": {"stride_frequency_Hz": rec([8.1, 2.0], None), "E_storage": rec(None, None)}}
    c = P.agreement_counts(metrics, ["stride_frequency_Hz", "duty_factor", "mean_com_height_cm"],
                           ["E_touchdown", "E_storage"], {t: P.DEFAULT_PRIOR_CONSTRAINED for t in metrics})
    assert (c["prior_constrained"]["within"], c["prior_constrained"]["of"]) == (1, 3)   # a missing sim: not within
    assert (c["emergent_table2"]["within"], c["emergent_table2"]["of"]) == (1, 1)
    assert (c["table3"]["within"], c["table3"]["of"]) == (1, 1)        # E_touchdown and paper-less entries left out
    assert (c["overall"]["within"], c["overall"]["of"]) == (3, 5)


# ------------------------------------------------------------------ experiments' criteria
def _sweep(power: float) -> dict:
    areas = [0.5e-4, 1e-4, 2e-4]
    return {"rows": [{"foot_area_m2": a, "E_substrate": 0.1 * (a / 1e-4) ** power,
                      "max_hind_foot_depth_stance_cm": 0.9 * (a / 1e-4) ** power} for a in areas]}


def test_foot_area_finding_from_three_areas():
    inverse = _judged("foot_area", F.Evidence({}, foot_area=_sweep(-1.0)))
    assert inverse["status"] == "reproduced"
    assert inverse["checks"]["substrate_slope_inverse_area"]["value"] == pytest.approx(-1.0)
    weak = _judged("foot_area", F.Evidence({}, foot_area=_sweep(-0.2)))
    assert weak["status"] == "not reproduced" and weak["checks"]["substrate_slope_negative"]["met"]
    two = {"rows": _sweep(-1.0)["rows"][:2]}
    assert _judged("foot_area", F.Evidence({}, foot_area=two))["status"] == "not assessed"


def _ind(old, first, second, steady=4.0, sd=1.0):
    return {"steps": [{"step": k, F.POSTURE_VARIABLE: v} for k, v in ((-1, old), (0, first), (1, second))],
            "steady": {F.POSTURE_VARIABLE: {"mean": steady, "sd": sd, "n": 5}}}


def _transition(old, first, second, steady=4.0, sd=1.0):
    return {"individuals": [_ind(old, first, second, steady, sd)] * 2}


def test_transition_finding_partial_on_the_first_step_full_on_the_second():
    assert _judged("transition", F.Evidence({}, transition=_transition(-10.0, -3.0, 4.5)))["status"] == "reproduced"
    at_once = _judged("transition", F.Evidence({}, transition=_transition(-10.0, 4.0, 4.0)))
    assert at_once["status"] == "not reproduced" and at_once["checks"]["partial_first_step"]["value"] == 1.0
    same_posture = _judged("transition", F.Evidence({}, transition=_transition(4.2, 4.1, 4.0)))
    assert same_posture["checks"]["posture_change"]["met"] is False
    assert _judged("transition", F.Evidence({}))["status"] == "not assessed"


def test_transition_finding_counts_the_individuals_steps_to_adapt():
    # steps to adapt by hand: _ind(-10, -3, 4.5) adapts on the 2nd step, _ind(-10, 4, 4) on the 1st,
    # _ind(-10, -9, -8) in neither of its two new-surface steps
    second, first, never = _ind(-10.0, -3.0, 4.5), _ind(-10.0, 4.0, 4.0), _ind(-10.0, -9.0, -8.0)
    share = {c: _judged("transition", F.Evidence({}, transition={"individuals": inds}))["checks"]
             ["adapted_on_second_step"] for c, inds in (("half", [second, first]), ("third", [second, first, never]),
                                                         ("all", [second, second]))}
    assert share["half"]["value"] == pytest.approx(0.5) and share["half"]["met"]
    assert share["third"]["value"] == pytest.approx(1 / 3) and share["third"]["met"] is False
    assert share["all"]["value"] == 1.0
    # the numbers the report stores are used where present (here: claiming the 1st step)
    stored = {**second, "steps_to_adapt": {F.POSTURE_VARIABLE: {"steps": 1, "new_steps": 2, "reason": None}}}
    judged = _judged("transition", F.Evidence({}, transition={"individuals": [stored]}))
    assert judged["checks"]["adapted_on_second_step"]["value"] == 0.0
    # one step on the new surface without adapting: not known whether the second would; left out
    short = {**never, "steps": never["steps"][:2]}
    assert _judged("transition", F.Evidence({}, transition={"individuals": [short]}))["checks"][
        "adapted_on_second_step"]["met"] is None


def test_muscle_work_ratio_needs_positive_solid_work():
    from terrainrun.analysis.report import muscle_work_ratio

    def metrics(solid, granular):
        return {t: {"W_muscle": {"sim": [v, 0.01]}, "W_actuator_positive_upper_hind_leg": {"sim": [1.0, 0.1]}}
                for t, v in (("solid", solid), ("granular", granular))}
    negative = _judged("muscle_work", F.Evidence(metrics(-0.01, 0.1)))
    assert negative["status"] == "not reproduced" and negative["checks"]["muscle_work_ratio"]["met"] is None
    assert muscle_work_ratio(metrics(-0.01, 0.1))["sim"] is None
    assert _judged("muscle_work", F.Evidence(metrics(0.1, 0.3)))["checks"]["muscle_work_ratio"]["value"] == \
        pytest.approx(3.0)
    assert muscle_work_ratio(metrics(0.1, 0.3))["paper"] == pytest.approx(0.31 / 0.11)


# ------------------------------------------------------------------ one writer, every finding assessed
def _fake_record(env, policy, seconds, seed, **kw):
    """A synthetic recording of ``seconds`` in place of a policy run (the plumbing under test does
    not depend on the policy): the env's terrain and morphology, toe-walking load shares."""
    arrays, meta, _ = synthetic_rollout("solid" if env.terrain == "solid" else "granular",
                                        n_strides=max(2, int(seconds / 0.134)))
    f = arrays["foot_force_N"][:, 0]
    arrays["hind_foot_segment_force_N"] = np.stack([0.05 * f, 0.25 * f, 0.7 * f], 1)
    return arrays, {**meta, "terrain": env.terrain, "morphology": env.morphology.to_dict(), "seed": seed}


def test_default_report_assesses_every_finding_in_md_html_and_json(tmp_path, monkeypatch):
    """The agents' report (recordings replaced by synthetic ones): the foot-area sweep and the
    transition track run inside the report, every finding is assessed, and report.md,
    report.html and metrics.json carry the same sections."""
    from terrainrun.analysis import recording
    from terrainrun.cli.main import main
    from terrainrun.envs.registration import PURE_TERRAIN_ENV_ID, task_kwargs
    from terrainrun.experiments import agent_report as R
    from terrainrun.training.agents import Agent

    agents = {t: Agent(env_id, task_kwargs(env_id), None, None, 10.0, 1e-8, Path(f"scripted-{t}"))
              for t, env_id in PURE_TERRAIN_ENV_ID.items()}           # no model: nothing is run
    monkeypatch.setattr(recording, "record_policy", _fake_record)
    monkeypatch.setattr(R, "find_agents", lambda d, version: ({t: d for t in agents}, {}))
    monkeypatch.setattr(R, "load_agents", lambda found, version: agents)
    out = tmp_path / "rep"
    assert main(["report", "--agents", str(tmp_path), "--individuals", "2", "--strides", "3",
                 "--foot-area-individuals", "1", "--out", str(out)]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert [f["id"] for f in doc["headline_findings"]] == list(F.FINDING_PHRASES)
    assert all(f["status"] != "not assessed" for f in doc["headline_findings"]), \
        [(f["id"], f.get("reason")) for f in doc["headline_findings"] if f["status"] == "not assessed"]
    assert len({r["foot_area_m2"] for r in doc["experiments"]["foot_area"]["rows"]}) == 3
    assert "solid agent" in doc["transition"]["agent"]       # no transition agent: the solid one ran the track
    assert {s["surface"] for i in doc["transition"]["individuals"] for s in i["steps"]} == {"solid", "granular"}
    md, page = (out / "report.md").read_text(), (out / "report.html").read_text()
    for text in (md, page):
        assert "Terrain transition (solid -" in text and "Experiment: hind-foot area on granular" in text
        assert "Agreement with the paper" in text and "prior-constrained" in text
        assert "W_muscle granular/solid on the paper&#x27;s definition" in text or \
            "W_muscle granular/solid on the paper's definition" in text
    c = doc["agreement"]["overall"]
    assert f"| overall | {c['within']} | {c['of']} |" in md
