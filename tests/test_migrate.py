"""``terrainrun migrate``: a v4 agent carried to v5 with zero weights on the new inputs."""
from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import yaml

from terrainrun.cli.main import main
from terrainrun.envs import step_kernels as SK
from terrainrun.training.checkpoints import CheckpointError
from terrainrun.training.migrate import migrate_agent


class _V4Spaces(gym.Env):
    """Only the spaces of a v4 env (55 observations, 15 actions): the old agent is built on them."""
    observation_space = gym.spaces.Box(-np.inf, np.inf, (55,), np.float64)
    action_space = gym.spaces.Box(-1.0, 1.0, (15,), np.float32)

    def reset(self, seed=None, options=None):
        return np.zeros(55), {}

    def step(self, action):
        return np.zeros(55), 0.0, False, False, {}


def _v4_agent(d, name="LizardSolid-v4"):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    vn = VecNormalize(DummyVecEnv([_V4Spaces]), gamma=0.995)
    rng = np.random.default_rng(0)
    vn.obs_rms.update(rng.normal(0.0, 0.3, (500, 55)))
    model = PPO("MlpPolicy", vn, seed=0, n_steps=64, batch_size=64, n_epochs=1, policy_kwargs={"net_arch": [32, 32]})
    model.learn(64)                             # Adam has moments to carry over
    d.mkdir(parents=True)
    model.save(d / "model.zip")
    vn.save(str(d / "vecnormalize.pkl"))
    (d / "config.yaml").write_text(yaml.safe_dump({f"terrainrun/{name}": {"env_kwargs": {}}, "seed": 3}))
    (d / "training_meta.json").write_text(json.dumps({"env_id": f"terrainrun/{name}", "seed": 3}))
    return model, vn


def test_a_migrated_agent_acts_as_before_and_loads_on_v5(tmp_path):
    from terrainrun.training.agents import load_agent

    old, vn = _v4_agent(tmp_path / "old")
    out = migrate_agent(tmp_path / "old", tmp_path / "new" / "LizardSolid-v5", steps=60, seed=1)
    agent = load_agent(out)                   # checks the shapes against terrainrun/LizardSolid-v5
    assert agent.env_id == "terrainrun/LizardSolid-v5"
    w = agent.model.policy.mlp_extractor.policy_net[0].weight.detach().numpy()
    assert w.shape[1] == SK.OBS_N and np.all(w[:, 55:] == 0)
    np.testing.assert_array_equal(w[:, :55], old.policy.mlp_extractor.policy_net[0].weight.detach().numpy())
    np.testing.assert_array_equal(agent.obs_rms.mean[:55], vn.obs_rms.mean)
    assert np.all(agent.obs_rms.var[55:] >= 0) and agent.obs_rms.mean.shape == (SK.OBS_N,)
    env = gym.make("terrainrun/LizardSolid-v5")
    obs, _ = env.reset(seed=4)
    for _ in range(20):
        old_action, _ = old.predict(vn.normalize_obs(obs[:55]), deterministic=True)
        np.testing.assert_allclose(agent.act(obs), old_action, atol=1e-5)
        obs, *_ = env.step(old_action)
    meta = json.loads((out / "training_meta.json").read_text())
    assert meta["env_id"] == "terrainrun/LizardSolid-v5"
    assert meta["relabeled"]["from_env_id"] == "terrainrun/LizardSolid-v4"
    assert meta["relabeled"]["new_inputs"] == [55, 67]
    # the optimizer's moments came along, padded like the weights (a fine-tune resumes them)
    names = [n for n, _ in agent.model.policy.named_parameters()]
    new_state = agent.model.policy.optimizer.state_dict()["state"]
    old_state = old.policy.optimizer.state_dict()["state"]
    i = names.index("mlp_extractor.policy_net.0.weight")
    for key in ("exp_avg", "exp_avg_sq"):
        got, was = new_state[i][key].numpy(), old_state[i][key].numpy()
        assert got.shape == (32, SK.OBS_N) and np.all(got[:, 55:] == 0) and np.any(was != 0)
        np.testing.assert_array_equal(got[:, :55], was)


def test_only_an_observation_only_version_change_migrates(tmp_path):
    _v4_agent(tmp_path / "v5agent", name="LizardSolid-v5")
    with pytest.raises(CheckpointError, match="v5.*no observation-only migration; allowed: v4 -> v5"):
        migrate_agent(tmp_path / "v5agent", tmp_path / "out")


def test_the_command_refuses_a_non_empty_out(tmp_path, capsys):
    _v4_agent(tmp_path / "old")
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "model.zip").write_text("an agent")
    assert main(["migrate", str(tmp_path / "old"), "--out", str(tmp_path / "busy")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "not empty" in err
    assert main(["migrate", str(tmp_path / "old"), "--out", str(tmp_path / "o"), "--steps", "0"]) == 2
    assert "--steps" in capsys.readouterr().err


def test_a_tampered_agent_is_refused_before_loading(tmp_path):
    from terrainrun.training.manifest import write_manifest

    _v4_agent(tmp_path / "agents" / "old")
    write_manifest(tmp_path / "agents")
    (tmp_path / "agents" / "old" / "model.zip").write_bytes(b"not the listed model")
    with pytest.raises(CheckpointError, match="model.zip.*has sha256"):
        migrate_agent(tmp_path / "agents" / "old", tmp_path / "out")
