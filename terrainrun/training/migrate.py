"""Carry an agent to a newer env version that only appended observations.

v5 appended the feet's ground-force channels (observation indices 55-66) to v4's 55 values and
changed nothing else, so a v4 policy runs on v5 once its first layers take the new inputs with
zero weight. Its actions are then the trained ones up to float32 rounding (the first layer's sum
runs over more terms, so it rounds differently: about 1e-7); a 4 s episode amplifies such a
difference into another trajectory, so a migrated agent is evaluated again, not assumed.
The new inputs' normalization statistics are measured on the agent's own task (its rollout on
the new id), so that a fine-tune (``terrainrun train --init-from``) starts with well-scaled
inputs; ``VecNormalize`` would barely move them otherwise (its count is the old run's).
"""
from __future__ import annotations

import copy
import json
import pickle
import re
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
import yaml

from terrainrun.training.checkpoints import CheckpointError, load_vecnormalize_stats

# old version -> (new version, the old observation's size: the new one's first entries)
OBSERVATION_EXTENSIONS = {"v4": ("v5", 55)}
_ID = re.compile(r"^(terrainrun/Lizard\w+)-(v\d+)$")
# The new inputs' variance floor: a channel that never fires in the statistics rollout (var 0)
# would otherwise normalize its first non-zero value to the clip, and VecNormalize, counting the
# old run's millions of samples, would hardly correct it. 1e-6 is an sd of 1 mm of depth or 0.001
# body weights, below every shipped agent's measured variance (2e-5 and up).
VAR_FLOOR = 1e-6
# the agent-directory files carried over as they are (the model, statistics and config are rewritten)
_CARRIED = ("shipped.json", "training_evaluations.csv", "training_status.json", "training_distill.json")


def _old_block(d: Path) -> tuple[str, dict, dict]:
    """(env id, its block, the whole config) of an agent's config.yaml, any version."""
    from terrainrun.training.config import load_yaml_mapping

    path = d / "config.yaml"
    if not path.is_file():
        raise CheckpointError(f"agent directory {str(d)!r} has no config.yaml")
    raw = load_yaml_mapping(path, "agent config")
    ids = [k for k in raw if isinstance(k, str) and _ID.match(k)]
    if len(ids) != 1:
        raise CheckpointError(f"{path}: expected exactly one 'terrainrun/Lizard<Name>-v<N>' block, got keys"
                              f" {[str(k) for k in raw]}")
    return ids[0], raw[ids[0]], raw


def new_env_id(env_id: str) -> tuple[str, int]:
    """The id an agent of ``env_id`` migrates to, and the old observation size."""
    name, version = _ID.match(env_id).groups()
    if version not in OBSERVATION_EXTENSIONS:
        raise CheckpointError(f"agent env id {env_id!r}: version {version!r} has no observation-only migration;"
                              f" allowed: {', '.join(f'{o} -> {n}' for o, (n, _) in OBSERVATION_EXTENSIONS.items())}")
    new, n_old = OBSERVATION_EXTENSIONS[version]
    return f"{name}-{new}", n_old


def _pad_columns(t: torch.Tensor, n_new: int) -> torch.Tensor:
    out = torch.zeros((t.shape[0], n_new), dtype=t.dtype)
    out[:, :t.shape[1]] = t
    return out


def _padded_policy(model, new_space):
    """A policy of the model's class on ``new_space``: the old parameters, the first layers'
    new input columns zero, and the optimizer's moments padded the same way (zeros: Adam then
    takes steps of a few learning rates on those columns for the first few hundred updates of a
    fine-tune, before their second moment has grown; accepted: a transient on the new inputs'
    weights only)."""
    old = model.policy
    new = model.policy_class(new_space, model.action_space, model.lr_schedule, use_sde=model.use_sde,
                             **model.policy_kwargs)
    names = [n for n, _ in old.named_parameters()]
    state = old.state_dict()
    n_old, n_new = old.observation_space.shape[0], new_space.shape[0]
    padded = [k for k, v in state.items() if v.ndim == 2 and v.shape[1] == n_old and k.startswith("mlp_extractor.")]
    if not padded or any(not k.endswith(".0.weight") for k in padded):
        raise CheckpointError(f"policy parameters {padded}: expected the first layers of an MlpPolicy's"
                              " networks to take the observation")
    new.load_state_dict({k: _pad_columns(v, n_new) if k in padded else v for k, v in state.items()})
    opt = old.optimizer.state_dict()
    for i, moments in opt["state"].items():
        if names[i] in padded:
            for key in ("exp_avg", "exp_avg_sq"):
                moments[key] = _pad_columns(moments[key], n_new)
    new.optimizer.load_state_dict(opt)
    return new, padded


def _new_input_statistics(agent, env, n_old: int, steps: int, seed: int):
    """Mean and variance of the new observation entries over ``steps`` control steps of the
    agent (deterministic, on its old inputs) on ``env``, episodes seeded ``seed``, ``seed + 1``, ..."""
    rows, episode = [], 0
    while len(rows) < steps:
        obs, _ = env.reset(seed=seed + episode)
        episode += 1
        for _ in range(min(400, steps - len(rows))):
            obs, _, term, _, _ = env.step(agent.act(obs[:n_old]))
            rows.append(obs[n_old:])
            if term:
                break
    x = np.asarray(rows)
    return x.mean(0), np.maximum(x.var(0), VAR_FLOOR), episode


def migrate_agent(agent_dir: str | Path, out: str | Path, steps: int = 4000, seed: int = 0) -> Path:
    """Write ``agent_dir``'s agent for the newer id (``OBSERVATION_EXTENSIONS``) into ``out``;
    returns ``out``. Its actions on the new observation equal the old agent's on the old one to
    1e-5 (checked here over 50 steps)."""
    from stable_baselines3 import PPO

    from terrainrun.envs.registration import task_kwargs
    from terrainrun.training.agents import Agent
    from terrainrun.training.manifest import pickle_notice, verify_agent
    from terrainrun.training.safeload import check_sb3_zip, write_normalization

    src, out = Path(agent_dir), Path(out)
    old_id, block, raw = _old_block(src)
    env_id, n_old = new_env_id(old_id)
    if not verify_agent(src):            # the pickles are checked against SHA256SUMS before loading
        pickle_notice(src)
    check_sb3_zip(src / "model.zip")     # every field read by the restricted unpickler before PPO.load
    model = PPO.load(src / "model.zip", device="cpu")
    if model.observation_space.shape != (n_old,):
        raise CheckpointError(f"{src / 'model.zip'}: observations of shape {model.observation_space.shape},"
                              f" {old_id} has ({n_old},)")
    env_kwargs = task_kwargs(env_id, block.get("env_kwargs", {}))
    vn = load_vecnormalize_stats(src / "vecnormalize.pkl")
    old_agent = Agent(old_id, env_kwargs, model, vn.obs_rms, vn.clip_obs, vn.epsilon, src)
    env = gym.make(env_id, max_episode_steps=None, **env_kwargs)
    try:
        new_space = env.observation_space
        mean, var, episodes = _new_input_statistics(old_agent, env, n_old, steps, seed)
        policy, padded = _padded_policy(model, new_space)
        rms = copy.deepcopy(vn.obs_rms)
        rms.mean, rms.var = np.concatenate([rms.mean, mean]), np.concatenate([rms.var, var])
        _check_same_actions(old_agent, Agent(env_id, env_kwargs, policy, rms, vn.clip_obs, vn.epsilon, out),
                            env, n_old, seed + 10_000)
    finally:
        env.close()
    vn.obs_rms, vn.observation_space = rms, new_space
    model.policy, model.observation_space = policy, new_space
    model._last_obs = None                # the old run's last observation has the old size
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "model.zip")
    vn.class_attributes, vn.returns = {}, None      # what VecNormalize's pickling drops (no venv here)
    (out / "vecnormalize.pkl").write_bytes(pickle.dumps(vn))
    write_normalization(out, vn)          # the statistics as data, which terrainrun reads
    (out / "config.yaml").write_text(yaml.safe_dump({env_id: block, **{k: v for k, v in raw.items() if k != old_id}},
                                                    sort_keys=False))
    for name in _CARRIED:
        if (src / name).is_file():
            shutil.copyfile(src / name, out / name)
    _write_meta(src, out, old_id, env_id, {"zero_weight_parameters": padded, "new_inputs": [n_old, new_space.shape[0]],
                                          "statistics_steps": steps, "statistics_episodes": episodes,
                                          "statistics_seed": seed})
    return out


def _check_same_actions(old_agent, new_agent, env, n_old: int, seed: int) -> None:
    """The padded agent on new observations acts as the old agent on the old ones (50 steps)."""
    obs, _ = env.reset(seed=seed)
    for _ in range(50):
        a_old, a_new = old_agent.act(obs[:n_old]), new_agent.act(obs)
        if not np.allclose(a_old, a_new, rtol=0, atol=1e-5):
            raise CheckpointError(f"migration to {new_agent.env_id}: the padded policy acts differently"
                                  f" (max |difference| {np.abs(a_old - a_new).max():.3g})")
        obs, _, term, _, _ = env.step(a_old)
        if term:
            break


def _write_meta(src: Path, out: Path, old_id: str, env_id: str, record: dict) -> None:
    meta_path = src / "training_meta.json"
    meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
    meta["env_id"] = env_id
    rel = {"from_env_id": old_id, "to_env_id": env_id,
           "why": f"trained on {old_id}; {env_id} only appends observations (its dynamics, actions and reward are"
                  f" {old_id}'s), which this agent takes with zero weight: its actions are those it was trained to"
                  " take up to float32 rounding (terrainrun.training.migrate); evaluated again on the new id", **record}
    if "relabeled" in meta:
        rel["earlier"] = meta["relabeled"]
    meta["relabeled"] = rel
    (out / "training_meta.json").write_text(json.dumps(meta, indent=2) + "\n")
