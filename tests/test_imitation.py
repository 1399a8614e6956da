"""The optional imitation reward (DeepMimic's end-effector term on the prior's markers)."""
from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from terrainrun.config import ConfigError
from terrainrun.envs import imitation as IM
from terrainrun.envs import step_kernels as SK
from terrainrun.envs.registration import TASK_REWARD_AND_PRIOR, task_kwargs


@pytest.mark.parametrize("env_id", ["terrainrun/LizardSolid-v5", "terrainrun/LizardMultiTerrain-v5"])
def test_off_by_default_and_on_no_registered_id(env_id):
    assert "imitation_weight" not in TASK_REWARD_AND_PRIOR
    assert task_kwargs(env_id, {}).get("imitation_weight", 0.0) == 0.0
    env = gym.make(env_id)
    env.reset(seed=0)
    for _ in range(20):
        _, _, _, _, info = env.step(env.action_space.sample())
        assert info["reward_imitation"] == 0.0


def _kernel_error(env) -> float:
    return SK.imitation_error_m2(env._arrays, env.sim.mj)


@pytest.mark.parametrize("k", [0, 37, 101])
def test_the_reference_pose_anywhere_and_turned_any_way_has_zero_error(k):
    """The table's pose, moved and rotated as a whole, matches its own table row exactly: the
    error is measured in the trunk frame."""
    env = gym.make("terrainrun/LizardGranular-v5", imitation_weight=1.0, randomize_morphology=True).unwrapped
    env.reset(seed=k)
    e, m, d = env._arrays, env.model, env.data
    phase = 2 * math.pi * k / IM.N_PHASE
    qpos = IM.reference_pose_qpos(m, env._reference_gait(phase, env.cpg_duty_factor), e.cmd["lo_rad"],
                                  e.cmd["hi_rad"])
    rng = np.random.default_rng(k)
    quat = rng.normal(size=4)
    qpos[:3], qpos[3:7] = rng.uniform(-1, 1, 3), quat / np.linalg.norm(quat)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    env.phase = phase
    assert _kernel_error(env) < 1e-20
    env.phase = phase + 0.5 * 2 * math.pi / IM.N_PHASE      # between two rows: off by the interpolation only
    assert _kernel_error(env) < (1e-3) ** 2 * len(IM.MARKER_SITES)


def _mean_imitation(residual_amplitude: float, seed: int) -> float:
    env = gym.make("terrainrun/LizardSolid-v5", imitation_weight=1.0)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    terms = []
    for _ in range(200):
        a = np.zeros(15)
        a[:14] = residual_amplitude * rng.uniform(-1, 1, 14)
        _, _, term, _, info = env.step(a)
        terms.append(info["reward_imitation"])
        if term:
            break
    return float(np.mean(terms))


def test_following_the_prior_scores_higher_than_departing_from_it():
    """Decided by the servos and the ground, not by construction: the open-loop prior (zero
    residual) must track its own markers better than the prior with random full residuals."""
    for seed in (3, 4):
        on_prior, off_prior = _mean_imitation(0.0, seed), _mean_imitation(1.0, seed)
        assert 0.0 < off_prior < on_prior <= 1.0


@pytest.mark.parametrize("key, value", [("imitation_length_scale_m", 0.0), ("imitation_length_scale_m", -1e-3),
                                        ("imitation_length_scale_m", 6e-177),
                                        ("imitation_weight", -1.0), ("imitation_weight", float("nan"))])
def test_bad_imitation_keywords_name_the_key(key, value):
    with pytest.raises(ConfigError, match=key):
        gym.make("terrainrun/LizardSolid-v5", **{key: value})


def test_hind_foot_markers_compare_the_hind_feet_alone():
    """imitation_markers="hind_foot": the error is the hind feet's six markers' (ankle, MP, digit tip
    of both sides), recomputed here from the sites in the trunk frame against the table; a pose
    that moves only the fore limbs and knees away from the reference leaves it at 0."""
    env = gym.make("terrainrun/LizardSolid-v6", imitation_weight=1.0, imitation_markers="hind_foot").unwrapped
    env.reset(seed=2)
    e, m, d = env._arrays, env.model, env.data
    phase = 2 * math.pi * 11 / IM.N_PHASE
    env.phase = phase
    d.qpos[:] = IM.reference_pose_qpos(m, env._reference_gait(phase, env.cpg_duty_factor), e.cmd["lo_rad"],
                                       e.cmd["hi_rad"])
    for name in ("shoulder_flex_R", "elbow_L", "shoulder_add_L"):
        d.qpos[m.joint(name).qposadr[0]] += 0.4
    mujoco.mj_kinematics(m, d)
    assert _kernel_error(env) < 1e-20
    d.qpos[m.joint("ankle_R").qposadr[0]] += 0.3              # now a hind-foot marker moves
    mujoco.mj_kinematics(m, d)
    trunk = m.body("trunk").id
    rot = d.xmat[trunk].reshape(3, 3)
    hind = [i for i, n in enumerate(IM.MARKER_SITES) if n in IM.MARKER_SETS["hind_foot"]]
    assert len(hind) == 6
    sites = [m.site(IM.MARKER_SITES[i]).id for i in hind]
    local = (d.site_xpos[sites] - d.xpos[trunk]) @ rot
    want = float(((local - e.imitation[1 + 11][hind]) ** 2).sum())
    assert want > 1e-8 and _kernel_error(env) == pytest.approx(want, rel=1e-9)
    with pytest.raises(ConfigError, match="imitation_markers"):
        gym.make("terrainrun/LizardSolid-v6", imitation_markers="fore")
