"""Gymnasium registration: each id is a task, with the keywords its agents were trained on.

``TASK_KWARGS`` is the one source of these keywords: ``gym.make(id)`` uses them as the registered
defaults, training (``configs/ppo/lizard.yaml``) starts from them and its ``env_kwargs`` only
override (e.g. ``randomize_morphology``), and a loaded agent runs on them plus its overrides. So
``PPO.load`` + ``VecNormalize.load`` on a plain ``gym.make(id)`` is the task the agent solves.

Registration happens on ``import terrainrun`` (and on ``import gymnasium`` through the installed
``terrainrun-gymnasium.pth``); ``gym.make("terrainrun:terrainrun/LizardSolid-v5")`` (Gymnasium's
module-prefix form) imports terrainrun first and so works without either.
"""
from __future__ import annotations

import copy

# import from the submodule: this may run while ``gymnasium`` itself is still initializing
from gymnasium.envs.registration import register, registry

# One prior and one reward for every task, so that every difference between terrains is learned:
# the animal's gait with a swing that lifts the whole hind foot (Table 2 by inverse kinematics,
# ``envs.animal_gait``, swing "lifted"; "animal_lifted_refined" is it tuned on this reward keeping
# half its swing clearance, ``training.gait_search.refine``), residuals wide enough to reach the
# paper's solid and granular postures (tests/test_animal_gait.py), stride frequency action
# +-50% (Table 2: 7.5 +- 1.6 and 8.1 +- 2.0 Hz), the metabolic muscle cost (W+/0.25 + |W-|/1.2)
# with the 11 g animal's metabolic cost of transport as baseline, an upright cost of
# 1 * (1 - cos tilt) per step and a fall penalty of 10 on the step the lizard flips (about 30-50
# steps of running reward; flipping is the main early failure).
TASK_REWARD_AND_PRIOR = {"cpg_gait": "animal_lifted_refined", "residual_scale": 0.75, "cpg_frequency_range": 0.5,
                         "reward_mode": "efficiency", "muscle_cost": "metabolic", "work_baseline_cot": 4.5,
                         "upright_cost_weight": 1.0, "fall_penalty": 10.0}
TASK_KWARGS: dict[str, dict] = {
    "terrainrun/LizardSolid-v5": {"terrain": "solid", **TASK_REWARD_AND_PRIOR},
    "terrainrun/LizardGranular-v5": {"terrain": "granular", **TASK_REWARD_AND_PRIOR},
    # board, then bed from x = 0.5 m
    "terrainrun/LizardTransition-v5": {"terrain": "transition", **TASK_REWARD_AND_PRIOR,
                                       "transition_order": "solid_to_granular", "transition_distance_m": 0.5},
    # every episode draws its course: solid, granular, or a transition either way with its boundary
    # 0.3-1.0 m ahead (the lizard crosses it after 0.3-1 s); the policy senses the ground only
    # through its feet and body, never a terrain label (the observation is the other ids')
    "terrainrun/LizardMultiTerrain-v5": {"terrain": "multi", **TASK_REWARD_AND_PRIOR,
                                         "course_weights": {"solid": 1.0, "granular": 1.0,
                                                            "solid_to_granular": 1.0, "granular_to_solid": 1.0},
                                         "transition_distance_range_m": (0.3, 1.0)},
}
ENV_IDS = TASK_KWARGS                      # kept for callers that iterate over the ids
TERRAIN_ENV_ID = {kw["terrain"]: env_id for env_id, kw in TASK_KWARGS.items()}   # "solid" -> its env id
PURE_TERRAINS = ("solid", "granular")
PURE_TERRAIN_ENV_ID = {t: TERRAIN_ENV_ID[t] for t in PURE_TERRAINS}
MAX_EPISODE_STEPS = 1000   # 5 s at the 200 Hz control rate
ENTRY_POINT = "terrainrun.envs.registration:make_lizard_env"


def task_kwargs(env_id: str, overrides: dict | None = None) -> dict:
    """The keywords ``gym.make(env_id, **overrides)`` builds the env with (a new dict)."""
    if not isinstance(env_id, str) or env_id not in TASK_KWARGS:
        raise KeyError(f"unknown env id {repr(env_id)[:80]}; allowed: {', '.join(TASK_KWARGS)}")
    if overrides is not None and not (isinstance(overrides, dict) and all(isinstance(k, str) for k in overrides)):
        from terrainrun.config import ConfigError, short_repr
        raise ConfigError(f"env keyword overrides for {env_id} have value {short_repr(overrides)}; allowed: a mapping"
                          " of keyword (text) -> value")
    return {**copy.deepcopy(TASK_KWARGS[env_id]), **(overrides or {})}


def course_kwargs(kwargs: dict, terrain: str) -> dict:
    """``kwargs`` (e.g. an agent's env keywords) to run on ``terrain``: a new dict with ``terrain``
    set and the keywords only another terrain reads dropped (``lizard.READ_ONLY_ON``: the
    multi-terrain course's draw, the transition track; the env refuses them elsewhere, since it
    would ignore them)."""
    from terrainrun.envs.lizard import READ_ONLY_ON

    out = {**kwargs, "terrain": terrain}
    for key, (reader, _) in READ_ONLY_ON.items():
        if terrain != reader:
            out.pop(key, None)
    return out


def make_lizard_env(**kwargs):
    """The registered entry point: ``LizardEnv(**kwargs)``, with a headless OpenGL backend chosen
    first when rendering is asked for (``terrainrun.rendering.ensure_gl_backend``)."""
    if kwargs.get("render_mode") is not None:
        from terrainrun.rendering import ensure_gl_backend
        ensure_gl_backend()
    from terrainrun.envs.lizard import LizardEnv
    return LizardEnv(**kwargs)


# what gym.make checks render_mode against: LizardEnv.metadata's render modes (not imported here:
# this module may load while gymnasium initializes)
make_lizard_env.metadata = {"render_modes": ["rgb_array", "depth_array"]}


def register_envs() -> None:
    for env_id, kwargs in TASK_KWARGS.items():
        if env_id in registry:
            continue
        register(id=env_id, entry_point=ENTRY_POINT, kwargs=copy.deepcopy(kwargs),
                 max_episode_steps=MAX_EPISODE_STEPS)
