"""Training configuration: one YAML block per env id (RL Zoo style), validated on load.

Example (``configs/ppo/lizard.yaml``)::

    terrainrun/LizardSolid-v5:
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

Validation is semantic, not only by type: every number SB3 needs positive is a finite number > 0
(``max_grad_norm: -1`` would flip the gradient, ``clip_obs: -1`` would clip every observation to
-1), booleans are not numbers (``learning_rate: true`` is not 1.0), a YAML file with a key twice
is rejected (instead of the last one silently winning), ``net_arch`` must be a list of layer
sizes or ``{pi: [...], vf: [...]}``, ``batch_size`` must divide ``n_steps * n_envs``, and
``env_kwargs`` go through the environment's own schema (``ENV_SCHEMA``, the morphology and gait
checks); ``check_env_builds`` then builds the environment once in this process. Every error names
the key, the value and what is allowed.
"""
from __future__ import annotations

import copy
from pathlib import Path

import yaml

from terrainrun.common import is_finite_number
from terrainrun.config import (
    ConfigError,
    Setting,
    boolean,
    check_settings,
    non_negative,
    one_of,
    positive,
    positive_int,
)
from terrainrun.envs.lizard import ENV_SCHEMA
from terrainrun.envs.registration import ENV_IDS

ACTIVATION_NAMES = ("relu", "tanh", "elu")


def _unit_interval() -> Setting:
    return Setting((int, float), "a finite number in (0, 1]", lambda v: is_finite_number(v) and 0 < v <= 1)


def _none_or_positive() -> Setting:
    return Setting((int, float, type(None)), "null or a finite number > 0",
                   lambda v: v is None or (is_finite_number(v) and v > 0))


BLOCK_SCHEMA = {
    "n_timesteps": Setting((int, float), "a finite number >= 1 (total environment steps)",
                           lambda v: is_finite_number(v) and 1 <= v <= 1e12),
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
    "critic_warmup_timesteps": Setting(int, "an integer >= 0 (steps that train only the critic; 0: none)",
                                       lambda v: not isinstance(v, bool) and v >= 0),
    "episode_steps": Setting((int, type(None)), "null (the id's registered limit) or an integer >= 1 (control"
                             " steps per training episode)",
                             lambda v: v is None or (not isinstance(v, bool) and v >= 1)),
}
PPO_SCHEMA = {
    "learning_rate": Setting((int, float), "a finite number in (0, 1]", lambda v: is_finite_number(v) and 0 < v <= 1),
    "n_steps": positive_int(),
    "batch_size": Setting(int, "an integer >= 2", lambda v: v >= 2),
    "n_epochs": positive_int(),
    "gamma": _unit_interval(),
    "gae_lambda": _unit_interval(),
    "clip_range": _unit_interval(),
    "clip_range_vf": _none_or_positive(),
    "normalize_advantage": boolean(),
    "ent_coef": non_negative(),
    "vf_coef": positive(),
    "max_grad_norm": positive(),
    "use_sde": boolean(),
    "sde_sample_freq": Setting(int, "an integer >= -1 (-1: only at the start of each rollout)", lambda v: v >= -1),
    "target_kl": _none_or_positive(),
}
POLICY_SCHEMA = {
    "log_std_init": Setting((int, float), "a finite number in [-20, 2]",
                            lambda v: is_finite_number(v) and -20 <= v <= 2),
    "net_arch": Setting((list, dict), "a list of layer sizes (integers >= 1) or {pi: [...], vf: [...]}"),
    "ortho_init": boolean(),
    "activation_fn": one_of(*ACTIVATION_NAMES),
    "squash_output": boolean(),
}
NORMALIZE_SCHEMA = {
    "norm_obs": boolean(),
    "norm_reward": boolean(),
    "clip_obs": positive(),
    "clip_reward": positive(),
    "gamma": _unit_interval(),
    "epsilon": positive(),
}
SB3_DEFAULTS = {"n_steps": 2048, "batch_size": 64}
DEFAULTS = {"n_envs": 2, "normalize": True, "policy": "MlpPolicy", "policy_kwargs": {}, "ppo": {},
            "env_kwargs": {}, "eval_freq": 20000, "n_eval_episodes": 3, "eval_episode_steps": 400,
            "checkpoint_freq": 50000, "vec_env": "subproc", "torch_threads": 1, "critic_warmup_timesteps": 0,
            "episode_steps": None}


# ---------------------------------------------------------------- YAML
class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that rejects a mapping with the same key twice."""


def _construct_unique_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            if key in seen and key != "<<":
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r} (first at line {seen[key]}); allowed: each key once",
                    key_node.start_mark)
            seen[key] = key_node.start_mark.line + 1
        except TypeError:
            continue                        # unhashable key: construct_mapping reports it
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)


def load_yaml(path: str | Path, what: str = "config file"):
    """Parse a YAML file safely (no Python objects), rejecting duplicate keys; errors name the file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} {str(path)!r} does not exist"
                                + (" (it is a directory)" if path.is_dir() else ""))
    try:
        return yaml.load(path.read_text(encoding="utf-8"), Loader=_UniqueKeyLoader)
    except UnicodeDecodeError as err:
        raise ConfigError(f"{path}: not a UTF-8 text file: {err}") from err
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML: {yaml_error_text(err)}") from err


def yaml_error_text(err: yaml.YAMLError) -> str:
    """'<problem> (line L, column C)' instead of PyYAML's several lines with a caret."""
    mark, problem = getattr(err, "problem_mark", None), getattr(err, "problem", None)
    if mark is None or not problem:
        return " ".join(str(err).split())
    context = f"{err.context} " if getattr(err, "context", None) else ""
    return f"{context}{problem} (line {mark.line + 1}, column {mark.column + 1})"


def load_yaml_mapping(path: str | Path, what: str = "config file") -> dict:
    data = load_yaml(path, what)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping, got {type(data).__name__} {data!r:.80}")
    return data


# ---------------------------------------------------------------- checks
def _check(values: dict, schema: dict, where: str) -> None:
    """check_settings, plus a hint for numbers YAML read as text (``1e-3`` needs ``1.0e-3``)."""
    for key, value in values.items():
        s = schema.get(key)
        if s is not None and isinstance(value, str) and float in (s.type if isinstance(s.type, tuple) else (s.type,)):
            try:
                float(value)
            except ValueError:
                continue
            raise ConfigError(f"{where}: key {key!r} has value {value!r} (text: YAML reads an exponent without a"
                              f" decimal point as a string, write e.g. 1.0e-3); allowed: {s.allowed}")
    check_settings(values, schema, where)


def _check_layers(layers, where: str) -> None:
    if not isinstance(layers, list) or not all(isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= 65536
                                               for n in layers):
        raise ConfigError(f"{where} has value {layers!r}; allowed: a list of layer sizes (integers in [1, 65536])")


def _check_net_arch(arch, where: str) -> None:
    if isinstance(arch, dict):
        unknown = set(arch) - {"pi", "vf"}
        if unknown or not arch:
            raise ConfigError(f"{where}: key 'net_arch' has value {arch!r}; allowed: a list of layer sizes or a"
                              " mapping with keys 'pi' and/or 'vf'")
        for k, layers in arch.items():
            _check_layers(layers, f"{where}: net_arch[{k!r}]")
    else:
        _check_layers(arch, f"{where}: key 'net_arch'")


def _check_rollout_sizes(out: dict, where: str) -> None:
    ppo = {**SB3_DEFAULTS, **out["ppo"]}
    n_steps, batch, n_envs = ppo["n_steps"], ppo["batch_size"], out["n_envs"]
    rollout = n_steps * n_envs
    if batch > rollout or rollout % batch:
        raise ConfigError(f"{where}: ppo key 'batch_size' has value {batch!r} with n_steps {n_steps} x n_envs {n_envs}"
                          f" = {rollout} steps per rollout; allowed: a divisor of {rollout} (>= 2)")


def _check_env_kwargs(env_kwargs: dict, where: str) -> None:
    """The env's own schema, then the nested morphology and gait as the env constructor checks them."""
    from terrainrun.envs import cpg
    from terrainrun.model.morphology import Morphology, MorphologyError

    _check(env_kwargs, ENV_SCHEMA, f"{where}: env_kwargs")
    if isinstance(env_kwargs.get("morphology"), dict):
        try:
            Morphology.from_dict(env_kwargs["morphology"])
        except MorphologyError as err:
            raise ConfigError(f"{where}: env_kwargs key 'morphology': {err}") from err
    if "cpg_gait" in env_kwargs:
        try:
            cpg.load_gait(env_kwargs["cpg_gait"])
        except (ValueError, TypeError, KeyError) as err:
            raise ConfigError(f"{where}: env_kwargs key 'cpg_gait': {err}") from err


def check_env_builds(env_id: str, env_kwargs: dict, where: str) -> tuple[tuple, tuple]:
    """Build and reset the environment once here, so keywords the schema cannot judge alone fail
    in this process with their message, not later inside a subprocess worker. Returns the
    (observation, action) shapes."""
    import gymnasium as gym

    try:
        env = gym.make(env_id, **env_kwargs)
        try:
            env.reset(seed=0)
            return env.observation_space.shape, env.action_space.shape
        finally:
            env.close()
    except ConfigError as err:
        raise ConfigError(f"{where}: env_kwargs: {err}") from err
    except Exception as err:  # noqa: BLE001  e.g. MuJoCo refusing the model these keywords build
        raise ConfigError(f"{where}: env_kwargs {env_kwargs!r} do not give a working {env_id}:"
                          f" {type(err).__name__}: {err}") from err


def _check_sections(out: dict, where: str) -> None:
    _check(out["ppo"], PPO_SCHEMA, f"{where}: ppo")
    _check(out["policy_kwargs"], POLICY_SCHEMA, f"{where}: policy_kwargs")
    if "net_arch" in out["policy_kwargs"]:
        _check_net_arch(out["policy_kwargs"]["net_arch"], f"{where}: policy_kwargs")
    if out["policy_kwargs"].get("squash_output") and not out["ppo"].get("use_sde"):
        raise ConfigError(f"{where}: policy_kwargs key 'squash_output' has value True;"
                          " allowed only with ppo use_sde: true")
    if isinstance(out["normalize"], dict):
        _check(out["normalize"], NORMALIZE_SCHEMA, f"{where}: normalize")
    _check_rollout_sizes(out, where)
    _check_env_kwargs(out["env_kwargs"], where)


def validate_block(env_id: str, block: dict, where: str) -> dict:
    """Return the block merged over the defaults, or raise ConfigError naming key and value."""
    if env_id not in ENV_IDS:
        raise ConfigError(f"{where}: unknown env id {env_id!r}; allowed: {', '.join(ENV_IDS)}")
    if not isinstance(block, dict):
        raise ConfigError(f"{where}: block for {env_id!r} must be a mapping, got {block!r}")
    _check(block, BLOCK_SCHEMA, where)
    if "n_timesteps" not in block:
        raise ConfigError(f"{where}: key 'n_timesteps' is required (a number >= 1)")
    out = copy.deepcopy(DEFAULTS)
    out.update(copy.deepcopy(block))
    out["n_timesteps"] = int(out["n_timesteps"])
    _check_sections(out, where)
    return out


def load_config(path: str | Path, env_id: str) -> dict:
    path = Path(path)
    data = load_yaml_mapping(path)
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
        try:
            out[key.strip()] = yaml.safe_load(raw)
        except yaml.YAMLError as err:
            raise ConfigError(f"--env-kwargs item {pair!r}: value is not valid YAML: {yaml_error_text(err)}") from err
    _check_env_kwargs(out, "--env-kwargs")
    return out
