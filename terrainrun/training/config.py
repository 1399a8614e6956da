"""Training configuration: one YAML block per env id (RL Zoo style), validated on load.

Example (``configs/ppo/lizard.yaml``)::

    terrainrun/LizardSolid-v0:
      n_timesteps: 1.0e6
      n_envs: 2
      normalize: {gamma: 0.98}
      policy: MlpPolicy
      policy_kwargs: {log_std_init: -1.0, net_arch: {pi: [128, 128], vf: [128, 128]}}
      ppo: {n_steps: 1024, batch_size: 256, gamma: 0.98, learning_rate: 3.0e-4}
      env_kwargs: {randomize_morphology: true}
      eval_freq: 20000
      n_eval_episodes: 3
      checkpoint_freq: 50000
"""
from __future__ import annotations

import copy
from pathlib import Path

import yaml

from terrainrun.config import ConfigError, Setting, check_settings, positive_int
from terrainrun.envs.lizard import ENV_SCHEMA
from terrainrun.envs.registration import ENV_IDS

BLOCK_SCHEMA = {
    "n_timesteps": Setting((int, float), "a number >= 1", lambda v: v >= 1),
    "n_envs": positive_int(),
    "normalize": Setting((bool, dict), "true/false or a mapping of VecNormalize keywords"),
    "policy": Setting(str, "'MlpPolicy'", lambda v: v == "MlpPolicy"),
    "policy_kwargs": Setting(dict, "a mapping of policy keywords (log_std_init, net_arch, ortho_init, activation_fn)"),
    "ppo": Setting(dict, "a mapping of stable_baselines3.PPO keywords"),
    "env_kwargs": Setting(dict, "a mapping of LizardEnv keywords"),
    "eval_freq": positive_int(),
    "n_eval_episodes": positive_int(),
    "eval_episode_steps": positive_int(),
    "checkpoint_freq": positive_int(),
    "vec_env": Setting(str, "'subproc' or 'dummy'", lambda v: v in ("subproc", "dummy")),
    "torch_threads": positive_int(),
}
PPO_KEYS = {"learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range",
            "clip_range_vf", "normalize_advantage", "ent_coef", "vf_coef", "max_grad_norm",
            "use_sde", "sde_sample_freq", "target_kl"}
POLICY_KEYS = {"log_std_init", "net_arch", "ortho_init", "activation_fn", "squash_output"}
NORMALIZE_KEYS = {"norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon"}
DEFAULTS = {"n_envs": 2, "normalize": True, "policy": "MlpPolicy", "policy_kwargs": {}, "ppo": {},
            "env_kwargs": {}, "eval_freq": 20000, "n_eval_episodes": 3, "eval_episode_steps": 400,
            "checkpoint_freq": 50000, "vec_env": "subproc", "torch_threads": 1}


def _check_subkeys(values: dict, allowed: set, where: str) -> None:
    for key in values:
        if key not in allowed:
            raise ConfigError(f"{where}: unknown key {key!r} with value {values[key]!r}; allowed keys:"
                              f" {', '.join(sorted(allowed))}")


def validate_block(env_id: str, block: dict, where: str) -> dict:
    """Return the block merged over the defaults, or raise ConfigError naming key and value."""
    if env_id not in ENV_IDS:
        raise ConfigError(f"{where}: unknown env id {env_id!r}; allowed: {', '.join(ENV_IDS)}")
    if not isinstance(block, dict):
        raise ConfigError(f"{where}: block for {env_id!r} must be a mapping, got {block!r}")
    check_settings(block, BLOCK_SCHEMA, where)
    if "n_timesteps" not in block:
        raise ConfigError(f"{where}: key 'n_timesteps' is required (a number >= 1)")
    out = copy.deepcopy(DEFAULTS)
    out.update(copy.deepcopy(block))
    out["n_timesteps"] = int(out["n_timesteps"])
    _check_subkeys(out["ppo"], PPO_KEYS, f"{where}: ppo")
    _check_subkeys(out["policy_kwargs"], POLICY_KEYS, f"{where}: policy_kwargs")
    if isinstance(out["normalize"], dict):
        _check_subkeys(out["normalize"], NORMALIZE_KEYS, f"{where}: normalize")
    check_settings(out["env_kwargs"], ENV_SCHEMA, f"{where}: env_kwargs")
    for key in ("learning_rate", "gamma", "gae_lambda", "clip_range"):
        v = out["ppo"].get(key)
        if v is not None and not (isinstance(v, (int, float)) and v > 0):
            raise ConfigError(f"{where}: ppo key {key!r} has value {v!r}; allowed: a number > 0")
    for key in ("gamma", "gae_lambda"):
        v = out["ppo"].get(key)
        if v is not None and not v <= 1:
            raise ConfigError(f"{where}: ppo key {key!r} has value {v!r}; allowed: 0 < value <= 1")
    return out


def load_config(path: str | Path, env_id: str) -> dict:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"config file {str(path)!r} does not exist")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML: {err}") from err
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of env id -> block, got {type(data).__name__}")
    for key in data:
        if key not in ENV_IDS:
            raise ConfigError(f"{path}: unknown env id {key!r}; allowed: {', '.join(ENV_IDS)}")
    if env_id not in data:
        raise ConfigError(f"{path}: has no block for env id {env_id!r} (it has: {', '.join(data)})")
    return validate_block(env_id, data[env_id], f"{path} [{env_id}]")


def parse_env_kwargs(pairs: list[str]) -> dict:
    """``["alpha=2e5", "terrain=granular"]`` -> dict, values parsed as YAML scalars."""
    out = {}
    for pair in pairs or []:
        if "=" not in pair:
            raise ConfigError(f"--env-kwargs item {pair!r} is not of the form key=value")
        key, raw = pair.split("=", 1)
        out[key.strip()] = yaml.safe_load(raw)
    check_settings(out, ENV_SCHEMA, "--env-kwargs")
    return out
