"""One policy from terrain specialists: policy distillation by DAgger, the start of a PPO fine-tune.

Method: DAgger (Ross, Gordon & Bagnell 2011, "A reduction of imitation learning and structured
prediction to no-regret online learning"), with one teacher per surface, as in policy
distillation of several task experts into one network (Rusu et al. 2016, "Policy
distillation"). Episodes run on the multi-terrain env (its own course draws and individuals);
every visited observation is labelled with the deterministic action of the specialist of the
surface under the lizard (the course's; on a transition track, the surface under the CoM).
Iteration 0 runs the teachers; iteration i runs the student with probability 1 - beta_i
(beta_i = 0.5^i), so the student is taught in the states it visits itself. The student is the
training config's PPO policy: its actor mean is fitted to the labels (mean squared error),
its critic to the discounted return of the normalized reward (as VecNormalize scales it), and
its log-std is the teachers' mean, so ``terrainrun train --init-from`` continues it with PPO.

The student senses the ground as every policy does (the observation); the teachers' terrain
labels exist only here, in the labelling. Its terrain differences are the teachers', which
PPO learned on the same prior and reward on each terrain.
"""
from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from terrainrun.training.agents import load_agent
from terrainrun.training.train import _policy_kwargs

SURFACES = ("solid", "granular")
CRITIC_TAIL_STEPS = 200       # the last steps of a truncated episode lack their future: no critic target


def surface_under(course: str, x_m: float, boundary_m: float | None) -> str:
    """The surface under a lizard at ``x_m`` on ``course`` (a transition's boundary at ``boundary_m``)."""
    if course in SURFACES:
        return course
    first, second = course.split("_to_")
    return first if x_m < boundary_m else second


def _episode(env, teachers: dict, student, beta: float, rng: np.random.Generator, seed: int) -> dict:
    """One episode; returns observations, teacher labels, rewards and whether it was truncated."""
    obs, info = env.reset(seed=seed)
    rows = {"obs": [], "label": [], "reward": []}
    done = truncated = False
    while not done:
        label = teachers[surface_under(info["course"], info["x_position"], info["transition_distance_m"])].act(obs)
        act = label if student is None or rng.random() < beta else student(obs)
        rows["obs"].append(obs)
        rows["label"].append(np.clip(label, -1.0, 1.0))
        obs, reward, terminated, truncated, info = env.step(act)
        rows["reward"].append(reward)
        done = terminated or truncated
    out = {k: np.asarray(v) for k, v in rows.items()}
    out["truncated"] = bool(truncated)
    return out


def _returns(episodes: list, gamma: float, eps: float = 1e-8, clip: float = 10.0):
    """Per step: the discounted return of the reward scaled as VecNormalize scales it (by the
    std of the running discounted return), a mask of the steps with a complete future, and
    the return statistics (for the student's vecnormalize.pkl)."""
    ret_rms = RunningMeanStd(shape=())
    for ep in episodes:
        running = 0.0
        for r in ep["reward"]:
            running = running * gamma + r
            ret_rms.update(np.array([running]))
    targets, masks = [], []
    for ep in episodes:
        r = np.clip(ep["reward"] / np.sqrt(ret_rms.var + eps), -clip, clip)
        g, acc = np.empty_like(r), 0.0
        for k in range(len(r) - 1, -1, -1):
            acc = r[k] + gamma * acc
            g[k] = acc
        m = np.ones(len(r), bool)
        if ep["truncated"]:
            m[-CRITIC_TAIL_STEPS:] = False
        targets.append(g)
        masks.append(m)
    return np.concatenate(targets), np.concatenate(masks), ret_rms


def fit_student(model: PPO, obs_n: np.ndarray, labels: np.ndarray, returns: np.ndarray, mask: np.ndarray,
                epochs: int, batch: int, lr: float, seed: int) -> dict:
    """Actor mean to the labels, critic to the returns (``mask``ed steps); mean losses of the last epoch."""
    pol = model.policy
    opt = torch.optim.Adam([p for n, p in pol.named_parameters() if n != "log_std"], lr=lr)
    x, y = torch.as_tensor(obs_n, dtype=torch.float32), torch.as_tensor(labels, dtype=torch.float32)
    g, m = torch.as_tensor(returns, dtype=torch.float32), torch.as_tensor(mask, dtype=torch.float32)
    gen = torch.Generator().manual_seed(seed)
    for _ in range(epochs):
        losses = []
        for idx in torch.randperm(len(x), generator=gen).split(batch):
            mean = pol.get_distribution(x[idx]).distribution.mean
            actor = ((mean - y[idx]) ** 2).mean()
            critic = (m[idx] * (pol.predict_values(x[idx]).squeeze(-1) - g[idx]) ** 2).sum() / m[idx].sum().clamp(min=1)
            opt.zero_grad()
            (actor + 0.5 * critic).backward()
            opt.step()
            losses.append((actor.item(), critic.item()))
    a, c = np.mean(losses, axis=0)
    return {"actor_mse": float(a), "critic_mse": float(c)}


def _student_policy(model: PPO, obs_rms: RunningMeanStd, clip_obs: float, eps: float = 1e-8):
    def act(obs):
        o = np.clip((obs - obs_rms.mean) / np.sqrt(obs_rms.var + eps), -clip_obs, clip_obs)
        return model.predict(o, deterministic=True)[0]
    return act


def distill(env_id: str, cfg: dict, teachers: dict[str, Path], seed: int, out: Path, iterations: int = 4,
            episodes: int = 20, epochs: int = 30, batch: int = 512, lr: float = 1e-3, log=print) -> Path:
    """DAgger from ``teachers`` ({surface: agent dir}) into the config's PPO policy on ``env_id``;
    writes an agent directory (model.zip, vecnormalize.pkl, config.yaml, distill.json) at ``out``."""
    agents = {s: load_agent(teachers[s]) for s in SURFACES}
    env = gym.make(env_id, **cfg["env_kwargs"])
    venv = DummyVecEnv([lambda: gym.make(env_id, **cfg["env_kwargs"])])
    norm_kw = cfg["normalize"] if isinstance(cfg["normalize"], dict) else {}
    vn = VecNormalize(venv, **norm_kw)
    model = PPO(cfg["policy"], vn, seed=seed, verbose=0, policy_kwargs=_policy_kwargs(cfg), **cfg["ppo"])
    with torch.no_grad():
        model.policy.log_std.copy_(torch.stack([a.model.policy.log_std for a in agents.values()]).mean(0))
    rng, data, history, student = np.random.default_rng(seed), [], [], None
    for it in range(iterations):
        beta = 0.5 ** it
        new = [_episode(env, agents, student, beta, rng, seed + 1000 * it + k) for k in range(episodes)]
        data += new
        if it == 0:       # the student's observation statistics: the teachers' states
            vn.obs_rms.update(np.concatenate([ep["obs"] for ep in new]))
        obs = np.concatenate([ep["obs"] for ep in data])
        labels = np.concatenate([ep["label"] for ep in data])
        returns, mask, vn.ret_rms = _returns(data, cfg["ppo"]["gamma"])
        obs_n = vn.normalize_obs(obs)
        losses = fit_student(model, obs_n, labels, returns, mask, epochs, batch, lr, seed + it)
        student = _student_policy(model, vn.obs_rms, vn.clip_obs)
        lengths = [len(ep["reward"]) for ep in new]
        history.append({"iteration": it, "beta": beta, "episodes": episodes, "samples": int(len(obs)),
                        "mean_episode_steps": float(np.mean(lengths)), **losses})
        log(f"distill: iteration {it}: beta {beta:.3f}, {len(obs)} samples, episodes of {np.mean(lengths):.0f}"
            f" steps, actor mse {losses['actor_mse']:.4f}, critic mse {losses['critic_mse']:.4f}")
    _write_student(out, model, vn, env_id, cfg, {"teachers": {k: str(v) for k, v in teachers.items()}, "seed": seed,
                                                 "epochs": epochs, "batch": batch, "lr": lr, "history": history})
    env.close()
    vn.close()
    return out


def _write_student(out: Path, model: PPO, vn: VecNormalize, env_id: str, cfg: dict, record: dict) -> None:
    """The student as an agent directory: model.zip, vecnormalize.pkl, config.yaml, distill.json."""
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "model.zip")
    vn.save(out / "vecnormalize.pkl")
    (out / "config.yaml").write_text(yaml.safe_dump({env_id: cfg, "seed": record["seed"]}, sort_keys=False))
    (out / "distill.json").write_text(json.dumps({"env_id": env_id, **record}, indent=2) + "\n")
