"""Speed benchmark: the environment against MuJoCo's own stepping of the same model.

All numbers of one run are measured in one process and interleaved (raw, env, raw, env, ...),
and the reported ratios use the median of the rounds, so they hold on a noisy shared machine.
"""
from __future__ import annotations

import statistics
import time

import gymnasium as gym
import mujoco
import numpy as np

from terrainrun.envs.registration import ENV_IDS, PURE_TERRAIN_ENV_ID
from terrainrun.sim import LizardSim, standing_qpos

# PPO throughput is measured on the two pure-terrain ids and MuJoCo's HalfCheetah-v5 (the
# transition and multi-terrain ids step the same physics; measuring them too doubles the run).
PPO_ENV_IDS = (*PURE_TERRAIN_ENV_ID.values(), "HalfCheetah-v5")


def _raw_substep_s(terrain: str, n: int) -> float:
    """Seconds per ``mj_step`` of the compiled lizard model, no Python in the loop (granular law off)."""
    sim = LizardSim(terrain=terrain)
    sim.reset_state(standing_qpos(sim), np.zeros(sim.model.nv))
    sim.data.qvel[0] = 0.5
    mujoco.mj_step(sim.model, sim.data, nstep=50)
    t = time.perf_counter()
    mujoco.mj_step(sim.model, sim.data, nstep=n)
    return (time.perf_counter() - t) / n


def _env_step_s(env, n: int, rng) -> float:
    env.reset(seed=0)
    actions = rng.uniform(-1, 1, (n,) + env.action_space.shape).astype(np.float32)
    t = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return (time.perf_counter() - t) / n


def measure_env(rounds: int = 5, env_steps: int = 400, raw_steps: int = 4000) -> dict:
    rng = np.random.default_rng(0)
    out = {}
    for env_id in ENV_IDS:
        terrain = "granular" if "Granular" in env_id else "solid"
        env = gym.make(env_id)
        frame_skip = env.unwrapped.frame_skip
        dt = env.unwrapped.dt
        _env_step_s(env, 20, rng)               # warm-up (compiled kernels load from cache)
        raw, stepped = [], []
        for _ in range(rounds):
            raw.append(_raw_substep_s(terrain, raw_steps))
            stepped.append(_env_step_s(env, env_steps, rng))
        r, e = statistics.median(raw), statistics.median(stepped)
        out[env_id] = {"raw_steps_per_s": 1.0 / r, "env_steps_per_s": 1.0 / e,
                       "overhead_ratio": (e / frame_skip) / r, "realtime_factor": dt / e,
                       "frame_skip": frame_skip}
        env.close()
    try:
        hc = gym.make("HalfCheetah-v5")
        _env_step_s(hc, 50, rng)
        out["halfcheetah_env_steps_per_s"] = 1.0 / statistics.median(
            [_env_step_s(hc, 1000, rng) for _ in range(rounds)])
        hc.close()
    except Exception as err:  # gymnasium[mujoco] assets missing
        out["halfcheetah_env_steps_per_s"] = None
        out["halfcheetah_error"] = repr(err)
    return out


def measure_ppo(n_envs_list=(1, 2, 4), timesteps: int = 2048, env_ids=PPO_ENV_IDS) -> dict:
    """Env steps per second of a short PPO run (including its updates), same settings everywhere:
    {env_id: {str(n_envs): steps/s}}; n_envs > 1 use subprocess envs."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    out = {}
    for env_id in env_ids:
        res = {}
        for n_envs in n_envs_list:
            vec_cls = SubprocVecEnv if n_envs > 1 else DummyVecEnv
            venv = make_vec_env(env_id, n_envs=n_envs, seed=0, vec_env_cls=vec_cls)
            model = PPO("MlpPolicy", venv, n_steps=max(64, 512 // n_envs), batch_size=64, n_epochs=4,
                        seed=0, verbose=0, device="cpu")
            model.learn(256)   # warm-up
            t = time.perf_counter()
            model.learn(timesteps, reset_num_timesteps=False)
            res[str(n_envs)] = timesteps / (time.perf_counter() - t)
            venv.close()
        out[env_id] = res
    return out


def run_bench(rounds: int = 5, ppo: bool = True, ppo_timesteps: int = 2048) -> dict:
    import os
    import platform

    env = measure_env(rounds=rounds)
    result = {
        "raw_steps_per_s": {k: v["raw_steps_per_s"] for k, v in env.items() if k in ENV_IDS},
        "env_steps_per_s": {k: v["env_steps_per_s"] for k, v in env.items() if k in ENV_IDS},
        "overhead_ratio": {k: v["overhead_ratio"] for k, v in env.items() if k in ENV_IDS},
        "realtime_factor": {k: v["realtime_factor"] for k, v in env.items() if k in ENV_IDS},
        "halfcheetah_env_steps_per_s": env["halfcheetah_env_steps_per_s"],
        "frame_skip": {k: v["frame_skip"] for k, v in env.items() if k in ENV_IDS},
        "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform(),
                    "python": platform.python_version(), "mujoco": mujoco.__version__},
        "rounds": rounds,
    }
    if ppo:
        result["ppo_steps_per_s"] = measure_ppo(timesteps=ppo_timesteps)
    return result
