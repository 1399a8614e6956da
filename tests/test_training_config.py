"""Training YAML is validated semantically before anything is written: each error names the
key, the value and what is allowed."""
import numpy as np
import pytest
import yaml

from terrainrun.config import ConfigError
from terrainrun.envs.registration import ENV_IDS
from terrainrun.training.config import check_env_builds, load_config, validate_block

ENV_ID = next(iter(ENV_IDS))
GOOD = {"n_timesteps": 1000, "n_envs": 1, "ppo": {"n_steps": 128, "batch_size": 64}}


def _with(section, **values):
    block = {**GOOD, section: {**GOOD.get(section, {}), **values}} if section else {**GOOD, **values}
    return block


@pytest.mark.parametrize("block, fragment", [
    (_with("ppo", max_grad_norm=-1), "'max_grad_norm' has value -1; allowed: a finite number > 0"),
    (_with("ppo", target_kl=-1), "'target_kl' has value -1"),
    (_with("ppo", learning_rate=True), "'learning_rate' has value True of type bool"),
    (_with("ppo", learning_rate=float("inf")), "'learning_rate' has value inf"),
    (_with("ppo", learning_rate="1e-3"), "write e.g. 1.0e-3"),
    (_with("ppo", n_epochs=0), "'n_epochs' has value 0; allowed: an integer >= 1"),
    (_with("ppo", n_steps=1.5), "'n_steps' has value 1.5"),
    (_with("ppo", batch_size=1), "'batch_size' has value 1"),
    (_with("ppo", batch_size=100), "'batch_size' has value 100 with n_steps 128 x n_envs 1 = 128"),
    (_with("ppo", batch_size=256), "allowed: a divisor of 128"),
    (_with("ppo", ent_coef=float("nan")), "'ent_coef' has value nan"),
    (_with("ppo", clip_range=0), "'clip_range' has value 0"),
    (_with("ppo", normalize_advantage=1), "'normalize_advantage' has value 1 of type int"),
    (_with("normalize", clip_obs=-1), "'clip_obs' has value -1; allowed: a finite number > 0"),
    (_with("normalize", norm_obs="yes"), "'norm_obs' has value 'yes'"),
    (_with("policy_kwargs", net_arch="big"), "'net_arch' has value 'big'"),
    (_with("policy_kwargs", net_arch=[64, 0]), "'net_arch' has value \\[64, 0\\]"),
    (_with("policy_kwargs", net_arch={"pi": [64], "q": [64]}), "'net_arch' has value"),
    (_with("policy_kwargs", net_arch={"pi": [64.5]}), "net_arch\\['pi'\\] has value \\[64.5\\]"),
    (_with("policy_kwargs", activation_fn="sigmoid"), "'activation_fn' has value 'sigmoid'"),
    (_with("policy_kwargs", log_std_init=float("nan")), "'log_std_init' has value nan"),
    (_with("policy_kwargs", squash_output=True), "'squash_output' has value True; allowed only with ppo use_sde"),
    (_with(None, n_timesteps=float("inf")), "'n_timesteps' has value inf"),
    (_with(None, n_timesteps=True), "'n_timesteps' has value True"),
    (_with(None, eval_freq=0), "'eval_freq' has value 0"),
    (_with(None, critic_warmup_timesteps=-1), "'critic_warmup_timesteps' has value -1; allowed: an integer >= 0"),
    (_with(None, critic_warmup_timesteps=True), "'critic_warmup_timesteps' has value True"),
    (_with(None, critic_warmup_timesteps=2.5), "'critic_warmup_timesteps' has value 2.5"),
    (_with(None, episode_steps=0), "'episode_steps' has value 0; allowed: null"),
    (_with(None, episode_steps=True), "'episode_steps' has value True"),
    (_with(None, episode_steps=1.5), "'episode_steps' has value 1.5"),
    (_with("env_kwargs", morphology={"mass_kg": -1.0}), "env_kwargs key 'morphology': morphology key 'mass_kg'"),
    (_with("env_kwargs", morphology={"foot": 1.0}), "env_kwargs key 'morphology': unknown morphology key"),
    (_with("env_kwargs", cpg_gait={"frequency_Hz": 5}), "env_kwargs key 'cpg_gait'"),
    (_with("env_kwargs", alpah=3e5), "unknown key 'alpah'"),
])
def test_semantic_errors_name_key_value_and_allowed(block, fragment):
    with pytest.raises(ConfigError, match=fragment):
        validate_block(ENV_ID, block, "test")


def test_shipped_config_blocks_are_valid():
    for env_id in ENV_IDS:
        load_config("configs/ppo/lizard.yaml", env_id)
    load_config("configs/ppo/multiterrain_crossing.yaml", "terrainrun/LizardMultiTerrain-v5")
    load_config("configs/ppo/multiterrain_edge.yaml", "terrainrun/LizardMultiTerrain-v5")
    load_config("configs/ppo/multiterrain_all.yaml", "terrainrun/LizardMultiTerrain-v5")


def test_duplicate_yaml_keys_are_rejected(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(f"{ENV_ID}:\n  n_timesteps: 1000\n  ppo: {{learning_rate: 3.0e-4, learning_rate: 1.0}}\n")
    with pytest.raises(ConfigError, match="duplicate key 'learning_rate' \\(first at line 3\\)"):
        load_config(path, ENV_ID)
    path.write_text(f"{ENV_ID}:\n  n_timesteps: 1000\n{ENV_ID}:\n  n_timesteps: 5\n")
    with pytest.raises(ConfigError, match="duplicate key"):
        load_config(path, ENV_ID)


def test_env_kwargs_the_schema_cannot_judge_fail_in_this_process():
    check_env_builds(ENV_ID, {}, "test")
    with pytest.raises(ConfigError, match="test: env_kwargs"):
        check_env_builds(ENV_ID, {"morphology": {"mass_kg": 1e-9}}, "test")


def test_bad_training_config_writes_nothing(tmp_path):
    from terrainrun.training.train import train
    out = tmp_path / "runs"
    with pytest.raises(ConfigError):
        train(ENV_ID, _with("ppo", max_grad_norm=-1), 0, out)
    with pytest.raises(ConfigError):
        train(ENV_ID, _with("env_kwargs", morphology={"mass_kg": 1e-9}), 0, out)
    assert not out.exists()
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({ENV_ID: GOOD}))
    assert load_config(path, ENV_ID)["ppo"]["batch_size"] == 64


def _params(module) -> list:
    return [p.detach().clone() for p in module.parameters()]


def _changed(before: list, module) -> bool:
    return any(not (a == b).all() for a, b in zip(before, module.parameters()))


def test_critic_warmup_trains_only_the_critic_until_its_timesteps():
    import gymnasium as gym
    from stable_baselines3 import PPO

    from terrainrun.training.callbacks import CriticWarmup

    model = PPO("MlpPolicy", gym.make("Pendulum-v1"), n_steps=64, batch_size=32, n_epochs=2, seed=0,
                learning_rate=1e-2, device="cpu")
    pol = model.policy
    actor = [pol.mlp_extractor.policy_net, pol.action_net]
    a0, c0, s0 = [_params(m) for m in actor], _params(pol.value_net), pol.log_std.detach().clone()
    model.learn(128, callback=CriticWarmup(256))
    assert not any(_changed(b, m) for b, m in zip(a0, actor)) and (pol.log_std == s0).all()
    assert _changed(c0, pol.value_net)
    model.learn(256, callback=CriticWarmup(256), reset_num_timesteps=False)   # past the warm-up
    assert all(_changed(b, m) for b, m in zip(a0, actor))
    assert all(p.requires_grad for p in pol.parameters())


def test_episode_steps_truncates_the_training_episodes():
    """``episode_steps`` is the training envs' time limit: their episodes end truncated there (so
    PPO bootstraps), and the evaluation env keeps ``eval_episode_steps``."""
    from terrainrun.training.config import validate_block
    from terrainrun.training.train import make_envs

    env_id = "terrainrun/LizardGranular-v5"
    cfg = validate_block(env_id, {"n_timesteps": 100, "episode_steps": 7, "n_envs": 1, "eval_episode_steps": 9,
                                  "normalize": False, "env_kwargs": {"flip_cos_threshold": -1.0}}, "test")
    venv, eval_env = make_envs(env_id, cfg, seed=0)
    try:
        venv.reset()
        for _ in range(6):
            _, _, done, _ = venv.step(np.zeros((1, 15)))
            assert not done[0]
        _, _, done, info = venv.step(np.zeros((1, 15)))
        assert done[0] and info[0]["TimeLimit.truncated"]
        assert eval_env.envs[0].spec.max_episode_steps == 9
    finally:
        venv.close()
        eval_env.close()
