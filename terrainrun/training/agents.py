"""Load a trained agent (model.zip + vecnormalize.pkl + config.yaml) with clear errors, and roll it out."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import yaml

from terrainrun.envs.registration import ENV_IDS
from terrainrun.training.checkpoints import CheckpointError, check_model_file, load_vecnormalize_stats


@dataclass
class Agent:
    env_id: str
    env_kwargs: dict
    model: object
    obs_rms: object | None      # RunningMeanStd of observations, or None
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


def load_agent(directory: str | Path) -> Agent:
    """``directory`` holds model.zip, vecnormalize.pkl and config.yaml (``{env_id: block}``)."""
    from stable_baselines3 import PPO

    d = Path(directory)
    cfg_path = d / "config.yaml"
    if not cfg_path.is_file():
        raise CheckpointError(f"agent directory {str(d)!r} has no config.yaml")
    raw = yaml.safe_load(cfg_path.read_text()) or {}
    env_ids = [k for k in raw if k in ENV_IDS]
    if len(env_ids) != 1:
        raise CheckpointError(f"{cfg_path}: expected exactly one env id block among {list(ENV_IDS)}, got {list(raw)}")
    env_id = env_ids[0]
    env_kwargs = dict(raw[env_id].get("env_kwargs", {}))
    check_model_file(d / "model.zip")
    model = PPO.load(d / "model.zip", device="cpu")
    probe = gym.make(env_id, **env_kwargs)
    if model.observation_space.shape != probe.observation_space.shape:
        raise CheckpointError(f"agent {str(d)!r} expects observations of shape {model.observation_space.shape},"
                              f" {env_id} gives {probe.observation_space.shape}")
    if model.action_space.shape != probe.action_space.shape:
        raise CheckpointError(f"agent {str(d)!r} outputs actions of shape {model.action_space.shape},"
                              f" {env_id} takes {probe.action_space.shape}")
    probe.close()
    obs_rms, clip_obs, eps = None, 10.0, 1e-8
    vn_path = d / "vecnormalize.pkl"
    if vn_path.exists():
        vn = load_vecnormalize_stats(vn_path)
        if vn.obs_rms.mean.shape != model.observation_space.shape:
            raise CheckpointError(f"{vn_path}: statistics of shape {vn.obs_rms.mean.shape} do not match the model")
        obs_rms, clip_obs, eps = (vn.obs_rms if vn.norm_obs else None), vn.clip_obs, vn.epsilon
    return Agent(env_id, env_kwargs, model, obs_rms, clip_obs, eps, d)


def run_episode(agent: Agent, seconds: float, seed: int, env_id: str | None = None,
                env_overrides: dict | None = None, render: bool = False, on_step=None) -> dict:
    """One deterministic episode of ``seconds``; returns a summary (and frames if ``render``)."""
    kwargs = dict(agent.env_kwargs)
    kwargs.update(env_overrides or {})
    if render:
        kwargs["render_mode"] = "rgb_array"
    env = gym.make(env_id or agent.env_id, max_episode_steps=None, **kwargs)
    obs, info = env.reset(seed=seed)
    dt = env.unwrapped.dt
    n = int(round(seconds / dt))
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
    from terrainrun.analysis.gait import contact_events   # debounced, as the report does

    times = np.arange(1, steps + 1) * dt
    td, _ = contact_events(times, np.array(forces), 0.05 * info["mass_kg"] * 9.81, 1.0 / dt)
    touchdowns = len(td)
    stride_hz = (len(td) - 1) / (td[-1] - td[0]) if len(td) >= 2 else float("nan")
    return {"seconds": t, "fell": fell, "mean_forward_speed_m_per_s": (info["x_position"] - x0) / t,
            "lateral_drift_m": info["y_position"] - y0,
            "stride_frequency_Hz": stride_hz, "muscle_positive_power_W": work / t,
            "muscle_work_per_stride_J": work / touchdowns if touchdowns else float("nan"),
            "frames": frames, "fps": 1.0 / (2 * dt)}
