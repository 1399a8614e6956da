"""Terrain transition: the track, and the step-by-step analysis across the boundary."""
from types import SimpleNamespace

import numpy as np
import pytest

from terrainrun.analysis import transition as TR
from terrainrun.envs.lizard import LizardEnv
from terrainrun.model.morphology import Morphology

TRACK_ID = "terrainrun/LizardTransition-v5"      # the scripted agents run at v5


def test_bed_forces_appear_only_after_the_boundary():
    env = LizardEnv(terrain="transition", transition_distance_m=0.0, init_forward_speed_m_per_s=0.0)
    env.reset(seed=0)
    sim = env.sim
    for _ in range(40):
        env.step(np.zeros(env.action_space.shape))
    pos = sim.elements["world_pos_m"]
    pushed = np.abs(sim.elements["force_N"]).sum(axis=1) > 0
    assert pushed.any()                            # the fore feet stand on the bed
    assert np.all(pos[pushed, 0] >= 0.0)           # and nothing behind the boundary feels grains


# ------------------------------------------------------------------ steps to adapt, on hand-made step rows
ANGLE, DEPTH, MP = TR.ADAPT_VARIABLES


def _steps(table: dict) -> list[dict]:
    """Step rows from {step index: {variable: value}} (values written by hand, not computed)."""
    return [{"step": k, **{v: None for v in TR.VARIABLES}, **vals} for k, vals in sorted(table.items())]


def _steady(**by_var) -> dict:
    return {v: {"mean": by_var.get(v, (None, None))[0], "sd": by_var.get(v, (None, None))[1], "n": 5}
            for v in TR.VARIABLES}


def test_steps_to_adapt_counts_steps_on_the_new_surface_until_within_one_sd():
    # foot angle 30 -> 15 -> 10.5 (steady 10 +- 1): partly on the first step, within on the second: 2
    # depth 0 -> 0.9 (steady 1 +- 0.2): within on the first step: 1
    # MP height 0.5 -> 0.3 -> 0.2 -> 0.1 (steady -0.3 +- 0.1): never within: None
    steps = _steps({-2: {ANGLE: 31.0, DEPTH: 0.0, MP: 0.5}, -1: {ANGLE: 30.0, DEPTH: 0.0, MP: 0.5},
                    0: {ANGLE: 15.0, DEPTH: 0.9, MP: 0.3}, 1: {ANGLE: 10.5, DEPTH: 1.1, MP: 0.2},
                    2: {ANGLE: 9.8, DEPTH: 1.0, MP: 0.1}})
    out = TR.steps_to_adapt(steps, _steady(**{ANGLE: (10.0, 1.0), DEPTH: (1.0, 0.2), MP: (-0.3, 0.1)}))
    assert {v: out[v]["steps"] for v in TR.ADAPT_VARIABLES} == {ANGLE: 2, DEPTH: 1, MP: None}
    assert out[ANGLE]["reason"] is None and out[ANGLE]["new_steps"] == 3
    assert out[MP]["reason"] == "not within 1 sd in the 3 recorded step(s) on the new surface"


def test_steps_to_adapt_edges():
    steady = _steady(**{ANGLE: (10.0, 1.0), DEPTH: (1.0, None)})
    # exactly 1 sd away counts as within; a step without a value still counts as a step
    out = TR.steps_to_adapt(_steps({-1: {ANGLE: 20.0}, 0: {ANGLE: None}, 1: {ANGLE: 11.0}}), steady)
    assert out[ANGLE]["steps"] == 2 and out[ANGLE]["new_steps"] == 1
    assert TR.steps_to_adapt(_steps({0: {ANGLE: 9.0}}), steady)[ANGLE]["steps"] == 1
    # no sd on the steady terrain (one stride), no steady value, no step on the new surface (fell before it)
    assert out[DEPTH]["steps"] is None and "no steady value" in out[DEPTH]["reason"]
    assert out[MP]["steps"] is None and "no steady value" in out[MP]["reason"]
    before = TR.steps_to_adapt(_steps({-2: {ANGLE: 20.0}, -1: {ANGLE: 10.0}}), steady)[ANGLE]
    assert before == {"steps": None, "new_steps": 0, "reason": "no step on the new surface with a value"}


def test_steady_values_and_the_adaptation_table():
    rows = [{ANGLE: a, DEPTH: None, MP: float("nan")} for a in (1.0, 2.0, 3.0)]
    st = TR.steady_values(rows)
    assert st[ANGLE] == {"mean": 2.0, "sd": 1.0, "n": 3}
    assert st[DEPTH] == {"mean": None, "sd": None, "n": 0} and st[MP]["n"] == 0       # NaN is no value
    steps = _steps({-1: {ANGLE: 5.0}, 0: {ANGLE: 2.5}, 1: {ANGLE: 2.2}})
    ind = {"individual": 4, "steps": steps, "steady": st, "steps_to_adapt": TR.steps_to_adapt(steps, st)}
    rows = TR.adaptation_rows([ind])
    assert [r["variable"] for r in rows] == list(TR.ADAPT_VARIABLES)
    angle = rows[0]
    assert angle["individual"] == 4 and angle["values"] == [None, 5.0, 2.5, 2.2, None, None]   # steps -2..3
    assert (angle["steady_mean"], angle["steady_sd"], angle["steps_to_adapt"]) == (2.0, 1.0, 1)
    assert rows[1]["steps_to_adapt"] is None and "no steady value" in rows[1]["reason"]
    blocks = TR.transition_blocks({"order": "solid_to_granular", "individuals": [{**ind, "fell": False}],
                                   "adaptation": rows, "step_table": TR.pooled_steps([ind]), "agent": "x"})
    table = next(b for b in blocks if b[0] == "table")
    assert table[1][-1] == "steps to adapt" and table[2][0][-1] == 1
    with pytest.raises(ValueError, match="transition_order has value 'solid_to_mud'"):
        TR.new_terrain_of("solid_to_mud")


def test_pooled_steps_average_over_individuals():
    inds = [{"steps": [{"step": 0, **{v: a for v in TR.VARIABLES}}]} for a in (1.0, 3.0)]
    row = next(r for r in TR.pooled_steps(inds) if r["step"] == 0)
    assert row["n"] == 2 and row["W_muscle"] == pytest.approx(2.0) and row["W_muscle_sd"] == pytest.approx(2 ** 0.5)


def test_run_transition_indexes_steps_from_the_first_touchdown_on_the_new_surface():
    agent = SimpleNamespace(env_id=TRACK_ID, env_kwargs={"cpg_gait": "solid", "transition_order": "solid_to_granular",
                                        "transition_distance_m": 0.15},
                            act=lambda obs: np.zeros(15), path="scripted")
    res = TR.run_transition(agent, [Morphology()], seconds=1.5, steady_seconds=1.6, warmup_s=0.3)
    steps = res["individuals"][0]["steps"]
    assert steps, "no right-hind strides recorded"
    for s in steps:
        assert s["surface"] == ("granular" if s["touchdown_x_m"] >= 0.15 else "solid")
        assert (s["step"] >= 0) == (s["surface"] == "granular")
    assert {s["surface"] for s in steps} == {"solid", "granular"}, steps
    ind = res["individuals"][0]
    assert set(ind["steps_to_adapt"]) == set(TR.ADAPT_VARIABLES)
    assert len(res["adaptation"]) == len(TR.ADAPT_VARIABLES) and res["window"] == list(TR.WINDOW)
    assert "1.6 s on pure granular" in res["steady_source"]
    blocks = TR.transition_blocks(res)
    assert blocks[0] == ("h2", "Terrain transition (solid -> granular)")
    assert [b[0] for b in blocks].count("table") == 2
    assert TR.transition_blocks(None, "no agent")[1] == ("p", "Not run: no agent")


def test_given_steady_rows_the_pure_terrain_is_not_recorded_again(monkeypatch):
    from terrainrun.analysis import recording

    calls = []
    real = recording.record_policy

    def counting(env, *a, **kw):
        calls.append(env.terrain)
        return real(env, *a, **kw)
    monkeypatch.setattr(recording, "record_policy", counting)
    agent = SimpleNamespace(env_id=TRACK_ID,
                            env_kwargs={"transition_order": "solid_to_granular", "transition_distance_m": 0.1},
                            act=lambda obs: np.zeros(15), path="scripted")
    rows = [[{ANGLE: 3.0}, {ANGLE: 5.0}]]
    res = TR.run_transition(agent, [Morphology()], seconds=0.3, steady_rows=rows, steady_source="given rows")
    assert calls == ["transition"]                              # the track only
    assert res["individuals"][0]["steady"][ANGLE]["mean"] == pytest.approx(4.0)
    assert res["steady_source"] == "given rows"
    with pytest.raises(ValueError, match="steady_rows has 1 entries; allowed: one per individual \\(2\\)"):
        TR.run_transition(agent, [Morphology(), Morphology()], seconds=0.3, steady_rows=rows)
