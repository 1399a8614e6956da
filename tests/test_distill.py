"""Distillation of the terrain specialists into one policy (``training.distill``)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from terrainrun.envs import step_state as SS
from terrainrun.training import distill as D


@pytest.mark.parametrize("course, x, boundary, surface", [
    ("solid", 3.0, None, "solid"), ("granular", -1.0, None, "granular"),
    ("solid_to_granular", 0.29, 0.3, "solid"), ("solid_to_granular", 0.31, 0.3, "granular"),
    ("granular_to_solid", 0.1, 0.77, "granular"), ("granular_to_solid", 0.9, 0.77, "solid")])
def test_the_teacher_is_the_specialist_of_the_surface_under_the_lizard(course, x, boundary, surface):
    assert D.surface_under(course, x, boundary) == surface


@pytest.mark.parametrize("x, teacher", [(0.3, "granular"), (0.39, "granular"), (0.41, "crossing"), (0.45, "crossing"),
                                        (0.55, "crossing"), (0.61, "solid"), (2.0, "solid")])
def test_a_crossing_teacher_labels_only_near_the_sand_to_board_boundary(x, teacher):
    window = (-0.10, 0.10)
    assert D.teacher_for("granular_to_solid", x, 0.5, True, window) == teacher
    assert D.teacher_for("granular_to_solid", x, 0.5, False, window) == D.surface_under("granular_to_solid", x, 0.5)
    for course in ("solid", "granular", "solid_to_granular"):
        assert D.teacher_for(course, x, 0.5, True, window) == D.surface_under(course, x, 0.5)
    lo, hi = D.CROSSING_WINDOW_M          # the default window
    assert D.teacher_for("granular_to_solid", 0.5 + lo, 0.5, True) == "crossing"
    assert D.teacher_for("granular_to_solid", 0.5 + hi, 0.5, True) == "solid"


def test_critic_targets_are_discounted_returns_of_the_scaled_reward():
    rng = np.random.default_rng(0)
    eps = [{"reward": rng.normal(1.0, 0.3, 300), "truncated": True},
           {"reward": rng.normal(0.5, 0.3, 120), "truncated": False}]
    g, mask, ret_rms = D._returns(eps, gamma=0.9)
    scale = np.sqrt(ret_rms.var + 1e-8)
    r0 = eps[0]["reward"] / scale
    assert g[0] == pytest.approx(sum(0.9 ** k * r for k, r in enumerate(r0)), rel=1e-10)
    assert g[299] == pytest.approx(r0[-1])
    assert g[300] == pytest.approx(sum(0.9 ** k * r for k, r in enumerate(eps[1]["reward"] / scale)), rel=1e-10)
    # a truncated episode's last steps have no complete future; an ended one's do
    assert not mask[300 - D.CRITIC_TAIL_STEPS:300].any() and mask[:300 - D.CRITIC_TAIL_STEPS].all()
    assert mask[300:].all()


def test_fitting_brings_the_student_to_the_teacher():
    """A teacher that is a fixed smooth function of the observation: the student's mean action
    approaches it (the loss falls by more than 10x)."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    env = gym.make("terrainrun/LizardSolid-v5")
    model = PPO("MlpPolicy", env, seed=0, policy_kwargs={"net_arch": [64, 64]}, n_steps=64, batch_size=64)
    rng = np.random.default_rng(1)
    obs = rng.normal(size=(4000, SS.OBS_SIZE)).astype(np.float32)
    labels = np.tanh(obs[:, :15] * 0.5 + obs[:, 15:30] * 0.3)
    returns, mask = obs[:, 0] * 2.0, np.ones(4000, bool)
    first = D.fit_student(model, obs, labels, returns, mask, epochs=1, batch=256, lr=1e-3, seed=0)
    last = D.fit_student(model, obs, labels, returns, mask, epochs=40, batch=256, lr=1e-3, seed=0)
    assert last["actor_mse"] < 0.1 * first["actor_mse"]
    assert last["critic_mse"] < 0.1 * first["critic_mse"]


def test_a_tiny_distillation_writes_an_agent_ppo_can_fine_tune(tmp_path):
    from pathlib import Path

    from terrainrun.training.agents import load_agent
    from terrainrun.training.config import load_config
    from terrainrun.training.files import sha256_file
    from terrainrun.training.manifest import write_manifest
    from terrainrun.training.train import _init_from_files

    env_id = "terrainrun/LizardMultiTerrain-v5"
    cfg = load_config("configs/ppo/lizard.yaml", env_id)
    teachers = {"solid": Path("agents/LizardSolid-v5"), "granular": Path("agents/LizardGranular-v5")}
    out = D.distill(env_id, cfg, teachers, 0, tmp_path / "LizardMultiTerrain-v5", iterations=2, episodes=1,
                    epochs=1, log=lambda s: None)
    recorded = json.loads((out / "status.json").read_text())["sha256"]     # as a PPO run's final files
    assert recorded == {n: sha256_file(out / n) for n in ("model.zip", "vecnormalize.pkl")}
    write_manifest(tmp_path)
    agent = load_agent(out)
    assert agent.env_id == env_id and agent.act(np.zeros(SS.OBS_SIZE)).shape == (15,)
    _init_from_files(out, cfg, ((SS.OBS_SIZE,), (15,)))            # what `train --init-from` checks
    teacher_log_std = np.mean([load_agent(d).model.policy.log_std.detach().numpy() for d in teachers.values()], 0)
    np.testing.assert_allclose(agent.model.policy.log_std.detach().numpy(), teacher_log_std, rtol=1e-6)
