"""One policy from terrain specialists: policy distillation by DAgger, the start of a PPO fine-tune.

Method: DAgger (Ross, Gordon & Bagnell 2011, "A reduction of imitation learning and structured
prediction to no-regret online learning"), with one teacher per surface, as in policy
distillation of several task experts into one network (Rusu et al. 2016, "Policy
distillation"). Episodes run on the multi-terrain env (its own course draws and individuals);
every visited observation is labelled with the deterministic action of the specialist of the
surface under the lizard (the course's; on a transition track, the surface under the CoM) or,
with a ``crossing`` teacher, of that teacher while the CoM is within ``CROSSING_WINDOW_M`` of a
sand-to-board boundary (the feet, sunk in the sand, meet the board's edge there: a skill neither
pure-terrain specialist has).
Iteration 0 runs the teachers; iteration i runs the student with probability 1 - beta_i
(beta_i = 0.5^i), so the student is taught in the states it visits itself. The executed action
carries Gaussian noise (``action_noise_std``; DART, Laskey et al. 2017, "DART: noise injection
for robust imitation learning"), so the labels cover the states just off the teachers' paths,
where a student's small errors take it. Crossing steps are rare (a tenth of a second of a
transition episode), so they count ``crossing_repeat`` times in the fit. The student is the
training config's PPO policy: its actor mean is fitted to the labels (mean squared error),
its critic to the discounted return of the normalized reward (as VecNormalize scales it), and
its log-std is the teachers' mean, so ``terrainrun train --init-from`` continues it with PPO.

The student senses the ground as every policy does (the observation); the teachers' terrain
labels exist only here, in the labelling. Its terrain differences are the teachers', which
PPO learned on the same prior and reward on each terrain.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import scipy.signal
import torch
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from terrainrun.training.agents import load_agent
from terrainrun.training.train import _policy_kwargs, run_meta

SURFACES = ("solid", "granular")
CRITIC_TAIL_STEPS = 200       # the last steps of a truncated episode lack their future: no critic target
# CoM positions relative to a sand-to-board boundary, m, where the crossing teacher labels: from
# just before the hind toes meet the edge to the hind feet past it
CROSSING_WINDOW_M = (-0.06, 0.10)


def surface_under(course: str, x_m: float, boundary_m: float | None) -> str:
    """The surface under a lizard at ``x_m`` on ``course`` (a transition's boundary at ``boundary_m``)."""
    if course in SURFACES:
        return course
    first, second = course.split("_to_")
    return first if x_m < boundary_m else second


def teacher_for(course: str, x_m: float, boundary_m: float | None, crossing: bool,
                window_m: tuple[float, float] = CROSSING_WINDOW_M) -> str:
    """Which teacher labels a step: ``"crossing"`` (when there is one) with the CoM within
    ``window_m`` (m, relative) of a sand-to-board boundary, else the surface under the lizard."""
    if crossing and course == "granular_to_solid":
        lo, hi = window_m
        if boundary_m + lo <= x_m < boundary_m + hi:
            return "crossing"
    return surface_under(course, x_m, boundary_m)


def _episode(env, teachers: dict, student, beta: float, rng: np.random.Generator, seed: int,
             noise_std: float, window_m: tuple[float, float]) -> dict:
    """One episode; returns observations, teacher labels (and which teacher), rewards and whether
    it was truncated."""
    obs, info = env.reset(seed=seed)
    rows = {"obs": [], "label": [], "reward": [], "crossing": []}
    done = truncated = False
    while not done:
        who = teacher_for(info["course"], info["x_position"], info["transition_distance_m"], "crossing" in teachers,
                          window_m)
        label = teachers[who].act(obs)
        act = label if student is None or rng.random() < beta else student(obs)
        act = act + noise_std * rng.standard_normal(act.shape)
        rows["obs"].append(obs)
        rows["label"].append(np.clip(label, -1.0, 1.0))
        rows["crossing"].append(who == "crossing")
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
    for ep in episodes:      # VecNormalize's running discounted return, every step of the episode
        ret_rms.update(scipy.signal.lfilter([1.0], [1.0, -gamma], ep["reward"]))
    targets, masks = [], []
    for ep in episodes:
        r = np.clip(ep["reward"] / np.sqrt(ret_rms.var + eps), -clip, clip)
        g = scipy.signal.lfilter([1.0], [1.0, -gamma], r[::-1])[::-1]     # sum_j gamma^j r[k + j]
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


def distill(env_id: str, cfg: dict, teachers: dict[str, Path], seed: int, out: Path, iterations: int = 5,
            episodes: int = 24, epochs: int = 30, batch: int = 512, lr: float = 1e-3, action_noise_std: float = 0.1,
            crossing_repeat: int = 5, crossing_window_m: tuple[float, float] = CROSSING_WINDOW_M, log=print) -> Path:
    """DAgger from ``teachers`` ({"solid", "granular"[, "crossing"]: agent dir}) into the config's PPO
    policy on ``env_id``; writes an agent directory (model.zip, vecnormalize.pkl, config.yaml,
    distill.json) at ``out``. The student's log-std is the surface teachers' mean."""
    started = time.monotonic()
    agents = {s: load_agent(d) for s, d in teachers.items()}
    venv = DummyVecEnv([lambda: gym.make(env_id, **cfg["env_kwargs"])])
    env = venv.envs[0]        # the episodes run on the student's own env (PPO never steps it here)
    norm_kw = cfg["normalize"] if isinstance(cfg["normalize"], dict) else {}
    vn = VecNormalize(venv, **norm_kw)
    model = PPO(cfg["policy"], vn, seed=seed, verbose=0, policy_kwargs=_policy_kwargs(cfg), **cfg["ppo"])
    with torch.no_grad():
        model.policy.log_std.copy_(torch.stack([agents[s].model.policy.log_std for s in SURFACES]).mean(0))
    rng, data, history, student = np.random.default_rng(seed), [], [], None
    for it in range(iterations):
        beta = 0.5 ** it
        new = [_episode(env, agents, student, beta, rng, seed + 1000 * it + k, action_noise_std, crossing_window_m)
               for k in range(episodes)]
        data += new
        if it == 0:       # the student's observation statistics: the teachers' states
            vn.obs_rms.update(np.concatenate([ep["obs"] for ep in new]))
        obs = np.concatenate([ep["obs"] for ep in data])
        labels = np.concatenate([ep["label"] for ep in data])
        returns, mask, vn.ret_rms = _returns(data, cfg["ppo"]["gamma"])
        # crossing steps repeated (their critic targets once: the repeats are masked out)
        cross = np.concatenate([ep["crossing"] for ep in data]).nonzero()[0]
        rep = cross.repeat(crossing_repeat - 1)
        obs_n = vn.normalize_obs(np.concatenate([obs, obs[rep]]))
        losses = fit_student(model, obs_n, np.concatenate([labels, labels[rep]]),
                             np.concatenate([returns, returns[rep]]), np.concatenate([mask, np.zeros(len(rep), bool)]),
                             epochs, batch, lr, seed + it)
        def student(obs):
            return model.predict(vn.normalize_obs(obs), deterministic=True)[0]
        lengths = [len(ep["reward"]) for ep in new]
        history.append({"iteration": it, "beta": beta, "episodes": episodes, "samples": int(len(obs)),
                        "crossing_samples": int(len(cross)),
                        "mean_episode_steps": float(np.mean(lengths)), **losses})
        log(f"distill: iteration {it}: beta {beta:.3f}, {len(obs)} samples ({len(cross)} crossing), episodes of"
            f" {np.mean(lengths):.0f}"
            f" steps, actor mse {losses['actor_mse']:.4f}, critic mse {losses['critic_mse']:.4f}")
    _write_student(out, model, vn, env_id, cfg, {"teachers": {k: str(v) for k, v in teachers.items()}, "seed": seed,
                                                 "epochs": epochs, "batch": batch, "lr": lr,
                                                 "action_noise_std": action_noise_std,
                                                 "crossing_repeat": crossing_repeat,
                                                 "crossing_window_m": list(crossing_window_m), "history": history,
                                                 "wall_clock_s": round(time.monotonic() - started, 1)})
    vn.close()
    return out


def _write_student(out: Path, model: PPO, vn: VecNormalize, env_id: str, cfg: dict, record: dict) -> None:
    """The student as an agent directory: model.zip, vecnormalize.pkl, config.yaml, distill.json, and
    status.json with their sha256 (what a PPO run's status.json records of its final files, so the
    student is shipped and fine-tuned with its files checked)."""
    from terrainrun.training.checkpoints import save_model_and_stats

    out.mkdir(parents=True, exist_ok=True)
    hashes = save_model_and_stats(model, vn, out / "model.zip", out / "vecnormalize.pkl")
    (out / "status.json").write_text(json.dumps({"sha256": hashes}, indent=2) + "\n")
    (out / "config.yaml").write_text(yaml.safe_dump({env_id: cfg, "seed": record["seed"]}, sort_keys=False))
    (out / "meta.json").write_text(json.dumps(run_meta(env_id, cfg, record["seed"]), indent=2) + "\n")
    (out / "distill.json").write_text(json.dumps({"env_id": env_id, **record}, indent=2) + "\n")
