"""Training YAML is validated semantically before anything is written: each error names the
key, the value and what is allowed. The files are RL Zoo blocks plus terrainrun's own settings
under ``terrainrun:``, and resolve to the settings the shipped agents were trained with."""
import numpy as np
import pytest
import yaml

from terrainrun.config import ConfigError
from terrainrun.envs.registration import ENV_IDS
from terrainrun.training.config import check_env_builds, load_config, validate_block, zoo_hyperparameters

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
    (_with("ppo", n_epochs=0), "'n_epochs' has value 0; allowed: an integer in \\[1, 10000\\]"),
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
    (_with(None, critic_warmup_timesteps=-1),
     "'critic_warmup_timesteps' has value -1; allowed: an integer in \\[0, 1e12\\]"),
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


# ---------------------------------------------------------------- the shipped files' settings
def _resolved(n_timesteps, ppo, env_kwargs, **own):
    """A resolved block from literal values: the shipped files share the policy and normalization."""
    return {"n_envs": 1, "normalize": {"gamma": 0.995}, "policy": "MlpPolicy",
            "policy_kwargs": {"log_std_init": -1.5, "net_arch": {"pi": [256, 256], "vf": [256, 256]}},
            "ppo": {"gamma": 0.995, "gae_lambda": 0.95, "n_epochs": 10, "clip_range": 0.2, **ppo},
            "env_kwargs": env_kwargs, "vec_env": "subproc", "torch_threads": 1, "critic_warmup_timesteps": 0,
            "episode_steps": None, "stop_at_speed_m_per_s": None, "n_timesteps": n_timesteps, **own}


_LIZARD_PPO = {"n_steps": 2048, "batch_size": 256, "learning_rate": 3.0e-4}
_LIZARD_OWN = {"eval_freq": 25000, "n_eval_episodes": 3, "eval_episode_steps": 400, "checkpoint_freq": 50000}
_RANDOM = {"randomize_morphology": True}
_STAGE_OWN = {"n_eval_episodes": 8, "eval_episode_steps": 800}
# The settings the shipped agents were trained with, as literal values: what each block of the files resolves to.
SHIPPED = [
    ("lizard.yaml", "terrainrun/LizardSolid-v5", _resolved(1000000, _LIZARD_PPO, _RANDOM, **_LIZARD_OWN)),
    ("lizard.yaml", "terrainrun/LizardGranular-v5", _resolved(1000000, _LIZARD_PPO, _RANDOM, **_LIZARD_OWN)),
    ("lizard.yaml", "terrainrun/LizardTransition-v5", _resolved(300000, _LIZARD_PPO, _RANDOM, **_LIZARD_OWN)),
    ("lizard.yaml", "terrainrun/LizardMultiTerrain-v5",
     _resolved(1000000, _LIZARD_PPO, _RANDOM, **{**_LIZARD_OWN, "n_eval_episodes": 4})),
    # the stages' shared block (the stage `all`; tests/test_stages.py checks every stage)
    ("multiterrain.yaml", "terrainrun/LizardMultiTerrain-v5",
     {**_resolved(300000, {"n_steps": 2048, "batch_size": 256, "learning_rate": 1.0e-4}, _RANDOM,
                  eval_freq=50000, checkpoint_freq=100000, critic_warmup_timesteps=50000, **_STAGE_OWN),
      "n_envs": 2}),
    # v6: the same settings with 2 envs; the ablation's shared block (500k steps)
    ("lizard.yaml", "terrainrun/LizardSolid-v6",
     {**_resolved(1000000, _LIZARD_PPO, _RANDOM, **_LIZARD_OWN), "n_envs": 2}),
    ("lizard.yaml", "terrainrun/LizardGranular-v6",
     {**_resolved(1000000, _LIZARD_PPO, _RANDOM, **_LIZARD_OWN), "n_envs": 2}),
    ("ablation_v6.yaml", "terrainrun/LizardSolid-v6", {**_resolved(500000, _LIZARD_PPO, _RANDOM, **_LIZARD_OWN),
                                                       "n_envs": 2}),
    # the heading experiment: the ablation's block (its stages set the arm's keywords)
    ("heading_v6.yaml", "terrainrun/LizardSolid-v6", {**_resolved(500000, _LIZARD_PPO, _RANDOM, **_LIZARD_OWN),
                                                      "n_envs": 2}),
    # v6's multi-terrain stages: the v5 stages' shared block
    ("multiterrain_v6.yaml", "terrainrun/LizardMultiTerrain-v6",
     {**_resolved(300000, {"n_steps": 2048, "batch_size": 256, "learning_rate": 1.0e-4}, _RANDOM,
                  eval_freq=50000, checkpoint_freq=100000, critic_warmup_timesteps=50000, **_STAGE_OWN),
      "n_envs": 2}),
]


@pytest.mark.parametrize("name, env_id, expected", SHIPPED, ids=[f"{n}-{e.split('/')[1]}" for n, e, _ in SHIPPED])
def test_shipped_files_resolve_to_the_settings_they_trained_with(name, env_id, expected):
    assert load_config(f"configs/ppo/{name}", env_id) == expected


def test_every_shipped_file_is_covered():
    from pathlib import Path
    assert {p.name for p in Path("configs/ppo").glob("*.yaml")} == {name for name, _, _ in SHIPPED}


# ---------------------------------------------------------------- the file format
ZOO_BLOCK = {"n_timesteps": 1000, "n_envs": 1, "policy": "MlpPolicy", "n_steps": 128, "batch_size": 64}


def _file(tmp_path, data) -> str:
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(path)


@pytest.mark.parametrize("data, fragment", [
    ({ENV_ID: {**ZOO_BLOCK, "ppo": {"n_steps": 128}}},
     r"key 'ppo' has value a mapping of 'n_steps'; allowed: each PPO keyword at the block's top level"),
    ({ENV_ID: {**ZOO_BLOCK, "eval_freq": 500}},
     r"key 'eval_freq' has value 500, a terrainrun train setting that RL Zoo would pass to PPO\(\); allowed: under"
     r" 'terrainrun:'"),
    ({ENV_ID: {**ZOO_BLOCK, "gama": 0.9}},
     r"unknown key 'gama' with value 0.9 \(did you mean 'gamma'\?\); allowed keys: .*n_steps"),
    ({ENV_ID: {**ZOO_BLOCK, "frame_stack": 4}}, r"unknown key 'frame_stack'"),
    ({ENV_ID: {**ZOO_BLOCK, "gamma": 1.5}}, r"key 'gamma' has value 1.5; allowed: a finite number in \(0, 1\]"),
    ({ENV_ID: {**ZOO_BLOCK, "batch_size": 100}}, r"'batch_size' has value 100 with n_steps 128 x n_envs 1"),
    ({ENV_ID: {k: v for k, v in ZOO_BLOCK.items() if k != "n_timesteps"}},
     r"key 'n_timesteps' is required \(RL Zoo reads it\); allowed: a finite number in \[1, 1e12\]"),
    ({ENV_ID: [1, 2]}, r"block for 'terrainrun/LizardSolid-v5' has value \[1, 2\]; allowed: a mapping"),
    ({ENV_ID: {**ZOO_BLOCK, "normalize": "{'gamma': 0.99, 'norm_obs': __import__('os')}"}},
     r"key 'normalize' has value .*__import__\('os'\)\" is not read here\); allowed: a mapping, or RL Zoo's text"),
    ({ENV_ID: {**ZOO_BLOCK, "normalize": "{'gamma': "}}, r"key 'normalize' has value .*\(not Python"),
    ({ENV_ID: {**ZOO_BLOCK, "policy_kwargs": "[64, 64]"}},
     r"key 'policy_kwargs' has value '\[64, 64\]' \(not a mapping\)"),
    ({ENV_ID: {**ZOO_BLOCK, "policy_kwargs": {"activation_fn": "tanh"}}},
     r"policy_kwargs key 'activation_fn' has value 'tanh' in a mapping, .*allowed: policy_kwargs in Zoo's text form,"
     r" e.g. \"dict\(activation_fn=nn.Tanh, ...\)\""),
    ({ENV_ID: ZOO_BLOCK, "terrainrun": {ENV_ID: {"eval_freq": 0}}},
     r"\[terrainrun: terrainrun/LizardSolid-v5\]: key 'eval_freq' has value 0; allowed: an integer in \[1, 1e12\]"),
    ({ENV_ID: ZOO_BLOCK, "terrainrun": {ENV_ID: {"n_steps": 64}}},
     r"\[terrainrun: terrainrun/LizardSolid-v5\]: key 'n_steps' has value 64, an RL Zoo hyperparameter .*;"
     r" allowed: in the file's 'terrainrun/LizardSolid-v5' block"),
    ({ENV_ID: ZOO_BLOCK, "terrainrun": {ENV_ID: {"eval_freqs": 64}}},
     r"\[terrainrun: terrainrun/LizardSolid-v5\]: unknown key 'eval_freqs' with value 64 \(did you mean 'eval_freq'"
     r"\?\); allowed keys: checkpoint_freq, .*vec_env"),
    ({ENV_ID: ZOO_BLOCK, "terrainrun": {"terrainrun/LizardGranular-v5": {"eval_freq": 5}}},
     r"\[terrainrun\]: key 'terrainrun/LizardGranular-v5' has no RL Zoo block in the file; allowed: the file's env"
     r" ids \(terrainrun/LizardSolid-v5\)"),
    ({ENV_ID: ZOO_BLOCK, "terrainrun": [1]}, r"\[terrainrun\]: has value \[1\]; allowed: a mapping of env id"),
    ({ENV_ID: ZOO_BLOCK, "default": {}}, r"unknown env id 'default'; allowed: .*, or 'terrainrun'"),
])
def test_file_errors_name_key_value_and_allowed(tmp_path, data, fragment):
    with pytest.raises(ConfigError, match=fragment):
        load_config(_file(tmp_path, data), ENV_ID)


def test_a_block_means_what_it_means_to_rl_zoo(tmp_path):
    """Omitted n_envs and normalize are Zoo's defaults (1, false), not terrainrun's dict defaults,
    and Zoo's text forms of normalize and policy_kwargs are read (without eval)."""
    cfg = load_config(_file(tmp_path, {ENV_ID: {"n_timesteps": 1000, "n_steps": 128, "batch_size": 64}}), ENV_ID)
    assert cfg["n_envs"] == 1 and cfg["normalize"] is False and cfg["ppo"] == {"n_steps": 128, "batch_size": 64}
    assert cfg["policy"] == "MlpPolicy"
    block = {**ZOO_BLOCK, "normalize": "{'gamma': 0.99, 'norm_reward': False}",
             "policy_kwargs": "dict(log_std_init=-2, net_arch=dict(pi=[64, 64], vf=(64,)), activation_fn=nn.ReLU)"}
    cfg = load_config(_file(tmp_path, {ENV_ID: block, "terrainrun": {ENV_ID: {"eval_freq": 500}}}), ENV_ID)
    assert cfg["normalize"] == {"gamma": 0.99, "norm_reward": False}
    assert cfg["policy_kwargs"] == {"log_std_init": -2, "net_arch": {"pi": [64, 64], "vf": [64]},
                                    "activation_fn": "relu"}
    assert cfg["eval_freq"] == 500 and cfg["checkpoint_freq"] == 50000       # terrainrun's own default


def test_zoo_hyperparameters_give_the_block_back(tmp_path):
    """A resolved block, written back as Zoo's block plus its terrainrun settings, loads as itself."""
    from terrainrun.training.config import OWN_KEYS

    for name, env_id, _ in SHIPPED:
        cfg = load_config(f"configs/ppo/{name}", env_id)
        own = {k: cfg[k] for k in OWN_KEYS}
        assert load_config(_file(tmp_path, {env_id: zoo_hyperparameters(cfg), "terrainrun": {env_id: own}}),
                           env_id) == cfg
    cfg = load_config(_file(tmp_path, {ENV_ID: {**ZOO_BLOCK, "policy_kwargs": "dict(activation_fn=nn.Tanh)"}}), ENV_ID)
    zoo = zoo_hyperparameters(cfg)
    assert zoo["policy_kwargs"] == "dict(activation_fn=nn.Tanh)" and "ppo" not in zoo and zoo["n_steps"] == 128
    assert load_config(_file(tmp_path, {ENV_ID: zoo}), ENV_ID)["policy_kwargs"] == {"activation_fn": "tanh"}


def test_duplicate_yaml_keys_are_rejected(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(f"{ENV_ID}:\n  n_timesteps: 1000\n  learning_rate: 3.0e-4\n  learning_rate: 1.0\n")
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
    path.write_text(yaml.safe_dump({ENV_ID: ZOO_BLOCK}))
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
