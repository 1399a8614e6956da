"""Load a trained agent (model.zip + vecnormalize.pkl or normalization.json + config.yaml) with clear
errors, and roll it out. Nothing from the agent's files runs as code: the policy is built from the
zip's saved spaces and keywords and its weights read with ``torch.load(weights_only=True)``, the
observation statistics come from ``normalization.json`` (or vecnormalize.pkl by the restricted
unpickler), as ``training.safeload`` describes."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from terrainrun.common import GRAVITY_M_PER_S2
from terrainrun.envs.registration import ENV_IDS
from terrainrun.training.checkpoints import load_vecnormalize_stats
from terrainrun.training.files import CheckpointError, check_model_file
from terrainrun.training.gait_events import FORCE_THRESHOLD_BW, contact_events


@dataclass
class Agent:
    env_id: str
    env_kwargs: dict
    model: object               # a safeload.SafeModel (policy, spaces, predict) or an SB3 model
    obs_rms: object | None      # observation statistics (.mean, .var), or None
    clip_obs: float
    epsilon: float
    path: Path

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        if self.obs_rms is None:
            return obs
        return np.clip((obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon),
                       -self.clip_obs, self.clip_obs)

    def act(self, obs: np.ndarray) -> np.ndarray:
        action, _ = self.model.predict(self.normalize(obs), deterministic=True)
        return action


@dataclass
class AgentFiles:
    """An agent directory's files, checked (manifest, then read as data only) before use."""
    directory: Path
    env_id: str
    block: dict
    model: Path
    vecnormalize: Path | None      # None when the agent did not normalize observations
    normalized: bool
    manifest_checked: bool
    normalization: Path | None = None   # normalization.json (read instead of vecnormalize.pkl), if there


def _agent_block(d: Path) -> tuple[str, dict]:
    """(env id, block) of an agent's config.yaml, checked as training checks it: one env id block
    (``validate_block``: unknown keys, wrong types, e.g. ``normalize: "no"``, and out-of-range
    values refused) and at most a ``seed`` (an integer) beside it; nothing else."""
    from terrainrun.config import MAX_SEED, ConfigError, short_repr
    from terrainrun.training.config import DEFAULTS, load_yaml_mapping, validate_block

    cfg_path = d / "config.yaml"
    if not cfg_path.is_file():
        raise CheckpointError(f"agent directory {str(d)!r} has no config.yaml")
    raw = load_yaml_mapping(cfg_path, "agent config")
    env_ids = [k for k in raw if k in ENV_IDS]
    if len(env_ids) != 1:
        raise CheckpointError(f"{cfg_path}: expected exactly one env id block among {list(ENV_IDS)},"
                              f" got keys {[short_repr(k, 60) for k in list(raw)[:8]]}")
    for key in raw:
        if key not in (env_ids[0], "seed"):
            raise ConfigError(f"{cfg_path}: unknown key {short_repr(key, 80)} with value {short_repr(raw[key])};"
                              f" allowed: the env id block {env_ids[0]!r} and 'seed'")
    seed = raw.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed <= MAX_SEED:
        raise ConfigError(f"{cfg_path}: key 'seed' has value {short_repr(seed)}; allowed: an integer in"
                          f" [0, {MAX_SEED}] (the seed the agent was trained with)")
    block = raw[env_ids[0]]
    if not isinstance(block, dict):
        raise CheckpointError(f"{cfg_path}: block {env_ids[0]!r} has value {short_repr(block, 80)}; allowed: a mapping")
    env_kwargs = block.get("env_kwargs", {})
    if not isinstance(env_kwargs, dict):
        raise CheckpointError(f"{cfg_path}: key 'env_kwargs' has value {short_repr(env_kwargs, 80)};"
                              " allowed: a mapping")
    validate_block(env_ids[0], block, str(cfg_path))
    return env_ids[0], {**block, "env_kwargs": env_kwargs, "normalize": block.get("normalize", DEFAULTS["normalize"])}


def inspect_agent(directory: str | Path, log=None, check_manifest: bool = True) -> AgentFiles:
    """Check an agent directory (config.yaml, model.zip, and vecnormalize.pkl when the config
    says the agent normalized observations) and its sha256 manifest; print the pickle notice when
    no manifest covers it, and the version notice when the installed mujoco, torch or
    stable-baselines3 is not what its training recorded. The model's fields and the statistics are
    read as data only (``_check_as_data``: no code from them runs; one that names code is an
    IntegrityError). ``check_manifest=False``: a directory no manifest can cover yet (a ship in progress, whose
    files were checked against its run's hashes)."""
    from terrainrun.training.manifest import pickle_notice, verify_agent

    d = Path(directory)
    if not d.is_dir():
        raise CheckpointError(f"agent directory {str(d)!r} "
                              + ("is not a directory" if d.exists() else "does not exist"))
    env_id, block = _agent_block(d)
    check_model_file(d / "model.zip")
    normalized = bool(block["normalize"])
    vn = d / "vecnormalize.pkl"
    if normalized and not vn.is_file():
        raise CheckpointError(f"{str(vn)!r} is missing" + (" (it is a directory)" if vn.is_dir() else "")
                              + f": {d / 'config.yaml'} says the agent was trained with normalize:"
                              f" {block['normalize']!r}, and without its observation statistics the policy"
                              " sees raw observations (copy the run's vecnormalize.pkl beside model.zip)")
    checked = verify_agent(d) if check_manifest else False
    if check_manifest:                       # a ship in progress: ship says both for the agent it made
        if not checked:
            pickle_notice(d, log)
        version_notice(d, log)
    norm = d / "normalization.json"
    files = AgentFiles(d, env_id, block, d / "model.zip", vn if normalized else None, normalized, checked,
                       norm if normalized and norm.is_file() else None)
    _check_as_data(files)
    return files


def _check_as_data(files: AgentFiles) -> None:
    """Read the agent's model fields and statistics as data (``training.safeload``): a file that
    names code is an IntegrityError here, before a caller (fine-tuning, distill, a sweep) does any
    work or ``PPO.load`` reads the zip."""
    from terrainrun.training.safeload import check_sb3_zip, load_state_dict, read_normalization

    check_sb3_zip(files.model)
    load_state_dict(files.model)             # torch.load(weights_only=True): tensors only
    if files.normalization is not None:
        read_normalization(files.normalization, files.vecnormalize)
    elif files.vecnormalize is not None:
        load_vecnormalize_stats(files.vecnormalize)


# the packages whose version changes what a loaded agent does: the simulator (a mujoco minor
# version changes the dynamics), the policy's arithmetic and its loading
VERSION_CHECKED = ("mujoco", "torch", "stable-baselines3")


def recorded_versions(directory: Path) -> dict:
    """The package versions recorded when the agent was trained: ``versions`` of its
    training_meta.json (a shipped agent) or meta.json (a run directory); {} when neither has them."""
    import json

    for name in ("training_meta.json", "meta.json"):
        path = Path(directory) / name
        if path.is_file():
            try:
                versions = json.loads(path.read_text()).get("versions")
            except (OSError, ValueError, AttributeError):
                return {}
            return versions if isinstance(versions, dict) else {}
    return {}


def installed_versions(packages=VERSION_CHECKED) -> dict:
    """``{package: installed version or None}``."""
    from importlib import metadata

    out = {}
    for name in packages:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _release(version) -> str:
    """A version without its local label (torch's ``+cpu``): the same release built for another device."""
    return str(version).split("+")[0]


def version_differences(recorded: dict, installed: dict) -> list[tuple[str, str, str]]:
    """``(package, recorded, installed)`` for each of ``VERSION_CHECKED`` whose recorded release
    differs from the installed one (a package the agent's files do not record is not compared)."""
    return [(name, str(recorded[name]), str(installed.get(name) or "not installed"))
            for name in VERSION_CHECKED
            if recorded.get(name) and _release(recorded[name]) != _release(installed.get(name))]


def version_line(directory: Path, differences: list[tuple[str, str, str]]) -> str:
    """The one line that names each package whose version differs from the agent's training."""
    parts = ", ".join(f"{name} {was} (installed: {now})" for name, was, now in differences)
    minor = any(name == "mujoco" and was.split(".")[:2] != now.split(".")[:2] for name, was, now in differences)
    why = ("a mujoco minor version changes the dynamics, so the agent may not run as its README's evaluation says"
           if minor else "its README's evaluation ran on the recorded versions")
    return f"terrainrun: notice: {directory} was trained with {parts}; {why}"


def version_notice(directory: Path, log=None, installed: dict | None = None) -> str | None:
    """One line (once per agent directory and process) when the installed mujoco, torch or
    stable-baselines3 differs from the version the agent's training recorded; nothing when they
    match or nothing was recorded. Returns the line, or None."""
    diffs = version_differences(recorded_versions(directory), installed or installed_versions())
    from terrainrun.common import notice_once

    if not diffs:
        return None
    line = version_line(directory, diffs)
    return line if notice_once("versions", directory, line, log) else None


def load_model(path: Path):
    """The policy of a PPO zip without running code from it (``safeload.load_sb3_model``: every
    field of the zip is checked, so a ``PPO.load`` of the same file afterwards loads checked
    bytes); CheckpointError for a broken file, IntegrityError for one naming code."""
    from terrainrun.training.safeload import load_sb3_model

    return load_sb3_model(path)


def _check_spaces(files: AgentFiles, model) -> None:
    from terrainrun.config import ConfigError

    try:
        probe = gym.make(files.env_id, **files.block["env_kwargs"])
    except ConfigError as err:
        raise ConfigError(f"{files.directory / 'config.yaml'}: env_kwargs: {err}") from err
    try:
        obs_shape, act_shape = probe.observation_space.shape, probe.action_space.shape
    finally:
        probe.close()
    if model.observation_space.shape != obs_shape:
        raise CheckpointError(f"agent {str(files.directory)!r} expects observations of shape"
                              f" {model.observation_space.shape},"
                              f" {files.env_id} gives {obs_shape}")
    if model.action_space.shape != act_shape:
        raise CheckpointError(f"agent {str(files.directory)!r} outputs actions of shape {model.action_space.shape},"
                              f" {files.env_id} takes {act_shape}")


def load_agent(directory: str | Path, log=None, check_manifest: bool = True) -> Agent:
    """``directory`` holds model.zip, config.yaml (``{env_id: block}``) and, when the block says
    ``normalize``, vecnormalize.pkl (required then; its statistics are read from
    normalization.json when that is there). Checked against ``<parent>/SHA256SUMS`` first;
    one line says when the installed mujoco, torch or stable-baselines3 is not the version its
    training recorded (``version_notice``). No code from the files runs (``training.safeload``)."""
    files = inspect_agent(directory, log, check_manifest)
    model = load_model(files.model)
    _check_spaces(files, model)
    obs_rms, clip_obs, eps = None, 10.0, 1e-8
    if files.normalization is not None:
        from terrainrun.training.safeload import read_normalization

        stats = read_normalization(files.normalization, files.vecnormalize)
        where, shape = files.normalization, stats.mean.shape
        obs_rms, clip_obs, eps = (stats if stats.norm_obs else None), stats.clip_obs, stats.epsilon
    elif files.vecnormalize is not None:
        vn = load_vecnormalize_stats(files.vecnormalize)
        where, shape = files.vecnormalize, getattr(vn.obs_rms, "mean", np.zeros(0)).shape
        obs_rms, clip_obs, eps = (vn.obs_rms if vn.norm_obs else None), vn.clip_obs, vn.epsilon
    if files.vecnormalize is not None and shape != model.observation_space.shape:
        raise CheckpointError(f"{where}: statistics of shape {shape} do not match the model")
    return Agent(files.env_id, agent_env_kwargs(files), model, obs_rms, clip_obs, eps, files.directory)


def agent_env_kwargs(files: AgentFiles) -> dict:
    """All the keywords of the env the agent was trained on: its id's registered task keywords
    with its config's ``env_kwargs`` over them (so running it on another terrain's id keeps its
    own gait prior and reward)."""
    from terrainrun.envs.registration import task_kwargs

    return task_kwargs(files.env_id, files.block["env_kwargs"])


LOADING_SNIPPET = """\
import gymnasium as gym
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

agent, env_id = "{agent_dir}", "{env_id}"
venv = VecNormalize.load(f"{{agent}}/vecnormalize.pkl", DummyVecEnv([lambda: gym.make(env_id)]))
venv.training, venv.norm_reward = False, False      # evaluation: statistics frozen
model = PPO.load(f"{{agent}}/model.zip", device="cpu")
obs, speeds = venv.reset(), []
for _ in range(400):                                # 2 s at 200 Hz
    action, _ = model.predict(obs, deterministic=True)
    obs, reward, done, info = venv.step(action)
    speeds.append(info[0]["x_velocity"])
print(f"mean forward speed {{sum(speeds) / len(speeds):.2f}} m/s")
"""


def loading_snippet(agent_dir: str | Path, env_id: str) -> str:
    """Plain stable-baselines3 code that runs the agent in ``agent_dir`` on ``gym.make(env_id)``."""
    return LOADING_SNIPPET.format(agent_dir=str(agent_dir), env_id=env_id)


def run_episode(agent: Agent, seconds: float, seed: int, env_id: str | None = None,
                env_overrides: dict | None = None, render: bool = False, on_step=None) -> dict:
    """One deterministic episode of ``seconds``; returns a summary (and frames if ``render``)."""
    from terrainrun.envs.registration import course_kwargs

    kwargs = dict(agent.env_kwargs)
    kwargs.update(env_overrides or {})
    if "terrain" in kwargs:
        kwargs = course_kwargs(kwargs, kwargs["terrain"])
    if render:
        kwargs["render_mode"] = "rgb_array"
    env = gym.make(env_id or agent.env_id, max_episode_steps=None, **kwargs)
    obs, info = env.reset(seed=seed)
    dt = env.unwrapped.dt
    n = max(1, int(round(seconds / dt)))
    x0, y0 = info["x_position"], info["y_position"]
    work = 0.0
    frames, fell, steps = [], False, 0
    forces = []
    for k in range(n):
        obs, r, term, trunc, info = env.step(agent.act(obs))
        steps += 1
        work += info["work_muscle_positive_J"]
        forces.append(info["hind_foot_force_N"][0])
        if on_step is not None:
            on_step(env, info)
        if render and k % 2 == 0:
            frames.append(env.render())
        if term:
            fell = True
            break
    t = steps * dt
    env.close()
    times = np.arange(1, steps + 1) * dt       # touchdowns debounced, as the report's strides
    td, _ = contact_events(times, np.array(forces), FORCE_THRESHOLD_BW * info["mass_kg"] * GRAVITY_M_PER_S2, 1.0 / dt)
    touchdowns = len(td)
    stride_hz = (len(td) - 1) / (td[-1] - td[0]) if len(td) >= 2 else float("nan")
    return {"seconds": t, "fell": fell, "mean_forward_speed_m_per_s": (info["x_position"] - x0) / t,
            "lateral_drift_m": info["y_position"] - y0,
            "stride_frequency_Hz": stride_hz, "muscle_positive_power_W": work / t,
            "muscle_work_per_stride_J": work / touchdowns if touchdowns else float("nan"),
            "frames": frames, "fps": 1.0 / (2 * dt)}
