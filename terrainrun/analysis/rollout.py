"""The energy ledger of a short rollout with random (or zero) actions: what ``terrainrun rollout``
prints per env id (the env's own ``info`` work terms summed over the steps, speed and falls)."""
from __future__ import annotations

import gymnasium as gym
import numpy as np


def rollout_energetics(env_id: str, seconds: float, seed: int, policy: str) -> dict:
    """``seconds`` of ``env_id`` (episode seed ``seed``; reset after a fall, the distance carried
    on) with ``policy`` "random" (uniform actions, seeded) or "zero" (the oscillator's reference
    gait alone)."""
    if not seconds > 0:
        raise ValueError(f"--seconds has value {seconds!r}; allowed: a positive number")
    env = gym.make(env_id, max_episode_steps=None)
    _, info0 = env.reset(seed=seed)
    env.action_space.seed(seed)
    n = max(1, int(round(seconds / env.unwrapped.dt)))      # at least one control step
    sums = {k: 0.0 for k in ("work_muscle_positive_J", "work_muscle_negative_J", "work_substrate_J",
                             "work_contact_J", "work_tendon_loss_J", "work_tendon_positive_J", "reward")}
    falls = 0
    x0 = info0["x_position"]
    steps = 0
    for _ in range(n):
        a = env.action_space.sample() if policy == "random" else np.zeros(env.action_space.shape)
        _, r, term, _, info = env.step(a)
        steps += 1
        sums["reward"] += r
        for k in sums:
            if k != "reward":
                sums[k] += float(np.sum(info[k]))
        if term:
            falls += 1
            _, info0 = env.reset()
            x0 = info0["x_position"] - (info["x_position"] - x0)
    t = steps * env.unwrapped.dt
    return {"env_id": env_id, "simulated_s": t, "mean_forward_speed_m_per_s": (info["x_position"] - x0) / t,
            "terminations": falls, "mass_kg": info["mass_kg"],
            "final_mechanical_energy_J": info["mechanical_energy_J"], **sums,
            "muscle_positive_power_W": sums["work_muscle_positive_J"] / t}
