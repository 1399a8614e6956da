"""The animal prior: built from Table 2 by inverse kinematics, shared by every task, and wide
enough (with the task's residual) to reach the paper's solid and granular postures."""
import math

import gymnasium as gym
import numpy as np
import pytest

from terrainrun.envs import animal_gait as ag
from terrainrun.envs import cpg
from terrainrun.envs.registration import MUSCLE_KWARGS, MUSCLE_VERSION, TASK_KWARGS
from terrainrun.envs.task import TaskConfig
from terrainrun.model.builder import JOINT_RANGE, SERVO_RANGE_INSET_RAD
from terrainrun.reference import load_li2012


@pytest.mark.parametrize("version", ["v5", MUSCLE_VERSION])
def test_every_task_uses_one_prior_and_one_reward(version):
    course = {"terrain", "transition_order", "transition_distance_m", "course_weights",
              "transition_distance_range_m"}      # where the lizard runs, not how it is rewarded
    ids = [env_id for env_id in TASK_KWARGS if env_id.endswith(version)]
    shared = [{k: v for k, v in gym.make(env_id).unwrapped.task.kwargs().items() if k not in course}
              for env_id in ids]
    assert len(shared) == 4 and all(s == shared[0] for s in shared)
    muscles = version == MUSCLE_VERSION
    assert shared[0]["muscle_cost"] == ("force_aware" if muscles else "metabolic")
    assert shared[0]["cpg_gait"] == "animal_lifted_refined" and shared[0]["reflex_gain"] == 1.0
    own = set(MUSCLE_KWARGS) if muscles else set()      # the muscles and their cost
    assert all(set(TASK_KWARGS[i]) <= course | own for i in ids)      # the ids set only where the lizard runs


def test_the_prior_keeps_the_papers_timing():
    t2 = load_li2012()["gait_table2"]
    g = cpg.load_gait(TaskConfig().prior.cpg_gait)
    assert g["frequency_Hz"] == pytest.approx(0.5 * (t2["stride_frequency_Hz"][0][0] + t2["stride_frequency_Hz"][1][0]))
    assert g["duty_factor"] == pytest.approx(0.5 * (t2["duty_factor"][0][0] + t2["duty_factor"][1][0]))


def test_stance_keyframes_put_the_tip_on_the_ground_at_the_sprawl_angle():
    """Mechanics of the model decide this: pose the solid keyframes and measure."""
    h = ag.hind_keyframes("solid")
    p, t = ag._poser(), h["targets"]
    for frame in h["frames"][:2]:               # touchdown and mid-stance are reachable exactly
        p.pose(t["pelvis_height_m"], t["trunk_pitch_rad"], frame)
        hip, tip = p.data.site_xpos[p.site["H"]], p.data.site_xpos[p.site["T"]]
        assert tip[2] - p.tip_r == pytest.approx(0.0, abs=2e-3)
        assert math.degrees(ag._sprawl(hip, tip)) == pytest.approx(40.0, abs=15.0)
    p.pose(t["pelvis_height_m"], t["trunk_pitch_rad"], h["frames"][1])
    assert p.data.xpos[p.hip_body, 2] == pytest.approx(0.031, abs=1e-6)


@pytest.mark.parametrize("substrate", ["solid", "granular"])
def test_the_papers_postures_are_reachable_with_the_task_residual(substrate):
    """Each substrate's stance keyframe targets (the paper's postures; the swing keyframes are
    assumed, not the paper's) lie within prior +- residual_scale x half range."""
    kw = TaskConfig().kwargs()
    shared = cpg.load_gait(kw["cpg_gait"])
    h = ag.hind_keyframes(substrate)
    for k, psi in enumerate(ag.KEYFRAME_PSI["mid"][:3]):
        for j in ("hip_add", "hip_flex", "knee", "ankle"):
            target = h["frames"][0]["ankle"] if j == "ankle" else h["targets_rad"][k][j]
            lo, hi = JOINT_RANGE[j]
            half = 0.5 * (hi - lo) - SERVO_RANGE_INSET_RAD
            ref = float(ag.fourier_basis(psi) @ shared["joints"][j])
            assert abs(target - ref) <= kw["residual_scale"] * half + 1e-9, (substrate, k, j, target, ref)


def test_metabolic_cost_charges_negative_work():
    from terrainrun.envs import rewards as R
    assert R.metabolic_energy_J(1.0, 0.0) == pytest.approx(4.0)
    assert R.metabolic_energy_J(0.0, -1.2) == pytest.approx(1.0)
    assert R.metabolic_energy_J(0.5, -0.6) == pytest.approx(2.5)


def test_reward_work_uses_the_metabolic_energy_in_info():
    from terrainrun.envs import rewards as R
    from terrainrun.envs.lizard import LizardEnv
    env = LizardEnv(terrain="solid", cpg_gait="animal")
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        _, reward, term, _, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        met = R.metabolic_energy_J(info["work_muscle_positive_J"], info["work_muscle_negative_J"])
        assert info["metabolic_energy_J"] == pytest.approx(met, rel=1e-12)
        ratio = R.muscle_power_ratio(met, env.dt, float(env.sim.model.body_mass.sum()))
        expected = R.efficiency_work_term(info["reward_forward"], ratio, env.task.reward.work_baseline_cot)
        assert info["reward_work"] == pytest.approx(expected, rel=1e-9, abs=1e-15)
        if term:
            break
    env.close()


@pytest.mark.parametrize("substrate", ["shared", "solid", "granular"])
def test_lifted_swing_keyframes_lift_the_whole_foot(substrate):
    """Pose the early- and late-swing keyframes and measure: the digit tip near the clearance (a
    soft constraint, traded against smoothness), the ankle and MP joint off the ground, the tip behind
    the hip early and ahead of it late."""
    h = ag.hind_keyframes(substrate, swing="lifted")
    p, t = ag._poser(), h["targets"]
    for frame, sign in zip(h["frames"][3:], (-1.0, 1.0)):
        p.pose(t["pelvis_height_m"], t["trunk_pitch_rad"], frame)
        z = {n: p.data.site_xpos[p.site[n], 2] for n in ("A", "MP", "T")}
        assert 0.7 * ag.SWING_CLEARANCE_M <= z["T"] - p.tip_r <= ag.SWING_CLEARANCE_M + 1e-3
        assert min(z["A"], z["MP"]) - p.tip_r >= 0.5 * ag.SWING_CLEARANCE_M       # the whole foot is off the ground
        assert sign * (p.data.site_xpos[p.site["T"], 0] - p.data.site_xpos[p.site["H"], 0]) > 0.005


def test_swing_clearance_tells_a_lifted_swing_from_a_dragging_one():
    g = cpg.load_gait("animal_lifted")
    assert ag.swing_clearance_m(g) >= 0.7 * ag.SWING_CLEARANCE_M
    low = {**g, "joints": {**g["joints"], "hip_add": [c + (0.3 if k == 0 else 0.0)        # adducted: foot down
                                                      for k, c in enumerate(g["joints"]["hip_add"])]}}
    assert ag.swing_clearance_m(low) < 0.5 * ag.SWING_CLEARANCE_M


def test_the_lifted_swing_does_not_swing_the_knee_far_past_its_keyframes():
    g, h = ag.animal_gait(swing="lifted"), ag.hind_keyframes(swing="lifted")
    knee = ag.fourier_basis(np.linspace(0.0, 2 * math.pi, 129)) @ np.array(g["joints"]["knee"])
    keys = [f["knee"] for f in h["targets_rad"]]
    assert knee.min() >= min(keys) - 0.2 and knee.max() <= max(keys) + 0.2


def test_the_lifted_refined_prior_kept_its_swing_clearance():
    g = cpg.load_gait("animal_lifted_refined")
    share = g["refine"]["min_clearance_share"]
    assert share > 0 and ag.swing_clearance_m(g) >= share * ag.swing_clearance_m(cpg.load_gait("animal_lifted"))
    assert g["refine"]["swing_clearance_m"] == pytest.approx(ag.swing_clearance_m(g), abs=1e-9)


def test_the_mid_swing_prior_lifts_only_the_tip_and_is_unknown_swing_rejected():
    mid, lifted = cpg.load_gait("animal"), cpg.load_gait("animal_lifted")
    assert ag.swing_clearance_m(mid) < ag.swing_clearance_m(lifted)
    with pytest.raises(ValueError, match="swing has value 'high'"):
        ag.animal_gait(swing="high")
