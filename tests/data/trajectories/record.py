"""Record the v5 trajectories that ``tests/test_trajectories.py`` compares the env with.

``trajectories_v5.npz`` was written by this script at commit 8a4ea17 (before the task config,
kernel and terrain restructuring), on an AMD EPYC (AVX2, no AVX-512), so that the restructured
env is checked against the code it replaced, not against itself. Each case steps
``gym.make(env_id, **overrides)`` from ``reset(seed=seed)`` with actions drawn from
``numpy.random.default_rng(ACTION_SEED)`` (until the episode ends) and stores every step's observation, reward, reward
terms and numeric info values. Rerun only to record a new version of the dynamics:
``python tests/data/trajectories/record.py``.
"""
from __future__ import annotations

import pathlib

import gymnasium as gym
import numpy as np

import terrainrun  # noqa: F401  (registers the ids)

ACTION_SEED = 7
N_STEPS = 40
CASES = {   # name: (env id, keyword overrides, reset seed)
    "solid": ("terrainrun/LizardSolid-v5", {}, 0),
    "granular": ("terrainrun/LizardGranular-v5", {}, 1),
    "transition": ("terrainrun/LizardTransition-v5", {"transition_distance_m": 0.02}, 2),
    "transition_reverse": ("terrainrun/LizardTransition-v5",
                           {"transition_order": "granular_to_solid", "transition_distance_m": 0.02}, 3),
    "multi": ("terrainrun/LizardMultiTerrain-v5", {}, 4),
    "multi_other_seed": ("terrainrun/LizardMultiTerrain-v5", {}, 11),
    "granular_rft_imitation": ("terrainrun/LizardGranular-v5",
                               {"granular_model": "rft", "imitation_weight": 0.5}, 5),
    "solid_direct_additive": ("terrainrun/LizardSolid-v5",
                              {"action_mode": "direct", "reward_mode": "additive", "work_cost_weight": 0.3,
                               "lateral_cost_weight": 0.2, "action_cost_weight": 0.01, "alive_reward": 0.1,
                               "heading_cost_weight": 0.3}, 6),
    "granular_random_body_target": ("terrainrun/LizardGranular-v5",
                                    {"randomize_morphology": True, "reward_mode": "target_speed",
                                     "muscle_cost": "positive_work", "granular_horizontal": False}, 8),
    "solid_handset": ("terrainrun/LizardSolid-v5", {"cpg_gait": "handset", "cpg_frequency_Hz": 9.0,
                                                    "cpg_duty_factor": 0.5}, 9),
}


def numeric_info(info: dict) -> dict:
    """The info values that are numbers or numeric arrays (booleans and text left out), as float arrays."""
    out = {}
    for k, v in info.items():
        if isinstance(v, bool) or v is None or isinstance(v, str):
            continue
        a = np.asarray(v)
        if a.dtype.kind in "fiu":
            out[k] = a.astype(np.float64)
    return out


def record(env_id: str, overrides: dict, seed: int, n_steps: int = N_STEPS) -> dict:
    """{"obs": (n+1, 67), "reward": (n,), "action", "terminated", "info/<key>": (n, ...)} of one
    case, n = ``n_steps`` or fewer where the episode terminated (the lizard flipped)."""
    env = gym.make(env_id, **overrides)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(ACTION_SEED)
    actions = rng.uniform(-1, 1, (n_steps,) + env.action_space.shape)
    observations, rewards, infos = [obs], [], []
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        observations.append(obs)
        rewards.append(r)
        infos.append(numeric_info(info))
        if term or trunc:
            break
    env.close()
    out = {"obs": np.array(observations), "reward": np.array(rewards), "action": actions[:len(rewards)],
           "terminated": np.array(bool(term))}
    for k in infos[0]:
        out[f"info/{k}"] = np.array([i[k] for i in infos])
    return out


def main() -> None:
    arrays = {}
    for name, (env_id, overrides, seed) in CASES.items():
        for k, v in record(env_id, overrides, seed).items():
            arrays[f"{name}/{k}"] = v
    path = pathlib.Path(__file__).with_name("trajectories_v5.npz")
    np.savez_compressed(path, **arrays)
    print(f"wrote {path} ({len(arrays)} arrays)")


if __name__ == "__main__":
    main()
