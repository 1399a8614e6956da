"""Gymnasium / SB3 conformance, determinism, pickling, reward terms and info consistency."""
import math
import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from env_ids import TESTED_IDS
from gymnasium.utils.env_checker import check_env as gym_check_env

# floats through SIMD, BLAS and libm: .ci/run runs these again with numpy's CPU dispatch reduced
pytestmark = pytest.mark.numerics

IDS = TESTED_IDS


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env(env_id):
    env = gym.make(env_id)
    gym_check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env
    check_env(gym.make(env_id).unwrapped, warn=True)


def test_make_works_without_importing_terrainrun():
    code = ("import sys, gymnasium as gym; e = gym.make('terrainrun/LizardGranular-v5');"
            " e.reset(seed=0); e.step(e.action_space.sample()); print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("ok")


@pytest.mark.parametrize("first_import", ["terrainrun.envs.lizard", "terrainrun.envs", "gymnasium"])
def test_any_first_import_registers_without_warnings(first_import):
    # importing the env module first loads gymnasium.envs from inside terrainrun.envs.registration;
    # the import hook must not re-enter the half-initialized module (it used to warn)
    code = (f"import {first_import}, gymnasium as gym;"
            " assert 'terrainrun/LizardSolid-v5' in gym.registry; print('ok')")
    out = subprocess.run([sys.executable, "-W", "error", "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("ok")


def rollout(env, seed, n=60, action_seed=0):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(action_seed)
    traj = [obs]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        traj.append(np.append(obs, r))
        if term or trunc:
            break
    return traj


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_trajectory_and_reset_is_randomized(env_id):
    a = rollout(gym.make(env_id), seed=1)
    b = rollout(gym.make(env_id), seed=1)
    c = rollout(gym.make(env_id), seed=2)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])


def test_randomized_morphology_is_seeded():
    env = gym.make("terrainrun/LizardSolid-v5", randomize_morphology=True)
    env.reset(seed=5)
    m1 = env.unwrapped.morphology
    env.reset(seed=6)
    m2 = env.unwrapped.morphology
    env.reset(seed=5)
    assert env.unwrapped.morphology == m1 != m2


@pytest.mark.parametrize("env_id", IDS)
def test_pickle_round_trip(env_id):
    env = gym.make(env_id, alpha=2e5).unwrapped
    clone = pickle.loads(pickle.dumps(env))
    assert clone.task.terrain.alpha == 2e5 and clone.terrain == env.terrain
    np.testing.assert_array_equal(rollout(env, 3)[-1], rollout(clone, 3)[-1])


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("mode", ["efficiency", "additive", "forward", "target_speed"])
def test_reward_equals_sum_of_terms_and_info_speed_matches_com(env_id, mode):
    env = gym.make(env_id, reward_mode=mode, action_cost_weight=0.01, alive_reward=0.1,
                   upright_cost_weight=0.5, heading_cost_weight=0.5, imitation_weight=0.3)
    _, info = env.reset(seed=0)
    x_prev = info["com_position_m"]
    rng = np.random.default_rng(0)
    for _ in range(40):
        _, r, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert len(terms) == 9
        assert r == sum(terms)
        fd = (info["com_position_m"] - x_prev) / env.unwrapped.dt
        assert info["x_velocity"] == pytest.approx(fd[0], abs=1e-12)
        assert info["y_velocity"] == pytest.approx(fd[1], abs=1e-12)
        x_prev = info["com_position_m"]
        if term or trunc:
            break


def _q(**kw):
    base = dict(x_velocity=0.0, y_velocity=0.0, metabolic_energy_J=0.0, work_muscle_positive_J=0.0,
                control_dt_s=0.005, mass_kg=0.011, up_z=1.0, forward_axis_x=1.0, forward_axis_y=0.0,
                action_sq_sum=0.0, imitation_error_m2=0.0, flipped=False)
    return {**base, **kw}


def test_heading_cost_is_one_minus_cos_yaw():
    from terrainrun.envs import rewards as R
    from terrainrun.envs.task import RewardConfig
    cfg = RewardConfig()
    for yaw in (0.0, 0.3, -0.3, 1.5, math.pi):
        for scale in (1.0, 0.2):     # only the direction of the projected axis matters
            q = _q(forward_axis_x=scale * math.cos(yaw), forward_axis_y=scale * math.sin(yaw))
            assert R._reward_heading(q, cfg, 2.0, {}) == pytest.approx(-2.0 * (1.0 - math.cos(yaw)), abs=1e-12)
    assert R._reward_heading(_q(forward_axis_x=0.0), cfg, 1.0, {}) == 0.0


def test_heading_cost_in_env_follows_trunk_yaw():
    """A trunk turned by yaw at reset pays -w (1 - cos yaw) on its first step (it cannot turn back
    in 50 ms); at yaw 0 the term is ~0."""
    for yaw in (0.0, 0.6):
        env = gym.make("terrainrun/LizardSolid-v5", heading_cost_weight=1.0, reset_noise_scale=0.0).unwrapped
        env.reset(seed=0)
        q, v = env.sim.data.qpos.copy(), env.sim.data.qvel.copy()
        q[3:7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        env.sim.reset_state(q, v)
        _, _, _, _, info = env.step(np.zeros(env.action_space.shape))
        assert info["reward_heading"] == pytest.approx(-(1.0 - math.cos(yaw)), abs=0.02)


def test_standing_still_is_not_rewarded():
    """Zero speed earns no forward reward and any muscle work costs: reward <= 0 at rest."""
    env = gym.make("terrainrun/LizardSolid-v5", init_forward_speed_m_per_s=0.0)
    env.reset(seed=0)
    for _ in range(50):
        _, r, _, _, info = env.step(np.zeros(env.action_space.shape))
        assert info["reward_work"] <= 0.0 and info["reward_alive"] == 0.0
    from terrainrun.envs import rewards as R
    from terrainrun.envs.task import RewardConfig
    assert R._reward_forward(_q(), RewardConfig(), 1.0, {}) == 0.0
    assert R._reward_work(_q(), RewardConfig(reward_mode="additive"), 1.0, {}) == 0.0
    # efficiency form: zero at standstill whatever the work; monotone in speed and in work
    assert R.efficiency_work_term(0.0, 5.0, 0.5) == 0.0

    def tot(f, c):
        return f + R.efficiency_work_term(f, c, 0.5)

    assert tot(1.0, 0.1) > tot(1.0, 0.2) > 0.0
    assert tot(1.0, 0.2) > tot(0.5, 0.2)
    assert tot(-0.5, 0.2) < tot(-0.5, 0.1) < 0.0


@pytest.mark.parametrize("env_id", IDS)
def test_random_actions_ten_simulated_seconds_stay_stable(env_id):
    env = gym.make(env_id, max_episode_steps=None).unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    steps = int(round(10.0 / env.dt))
    for _ in range(steps):
        obs, _, term, _, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        assert not info["sim_unstable"]
        assert np.all(np.isfinite(obs))
        if term:
            env.reset()


def test_bad_action_and_bad_kwargs_give_clear_errors():
    env = gym.make("terrainrun/LizardSolid-v5")
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape)
    a[3] = np.nan
    with pytest.raises(ValueError, match="indices \\[3\\]"):
        env.step(a)
    big = np.full(env.action_space.shape, 7.0)
    env.step(big)  # clipped, documented
    from terrainrun.config import ConfigError
    with pytest.raises(ConfigError, match="'terrain'.*'sand'"):
        gym.make("terrainrun/LizardSolid-v5", terrain="sand")
    with pytest.raises(ConfigError, match="'alpha'.*-1"):
        gym.make("terrainrun/LizardSolid-v5", alpha=-1.0)
    with pytest.raises(ConfigError, match="unknown key 'alpah'.*did you mean 'alpha'"):
        gym.make("terrainrun/LizardSolid-v5", alpah=3e5)
    with pytest.raises(ConfigError, match="mass_kg"):
        gym.make("terrainrun/LizardSolid-v5", morphology={"mass_kg": 0.0})


def test_render_rgb_array_headless():
    env = gym.make("terrainrun/LizardSolid-v5", render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    try:
        frame = env.render()
    except Exception as err:  # no GL library on this machine
        pytest.skip(f"no headless OpenGL available (MUJOCO_GL): {err!r}")
    assert frame.shape == (48, 64, 3) and frame.std() > 0


@pytest.mark.parametrize("old", ["v0", "v1", "v2", "v3", "v4"])
@pytest.mark.parametrize("name", ["LizardSolid", "LizardGranular", "LizardTransition", "LizardMultiTerrain"])
def test_old_ids_raise_an_error_naming_the_newest(name, old):
    """v1 changed the foot (strut, not servo); v2 the prior (the animal's, shared) and the reward
    (metabolic cost, shared); v3 the prior's swing (the whole foot lifted), so the actions mean
    something else; v4 the individuals ``randomize_morphology`` draws (one size factor); v5 the
    observation (the ground-force vectors of all four feet and the fore feet's depth); v6 the
    actuators (muscles) and the cost (force-aware). v5 stays registered: the shipped agents run on it."""
    with pytest.raises(gym.error.DeprecatedEnv, match=f"terrainrun/{name}-v6"):
        gym.make(f"terrainrun/{name}-{old}")
