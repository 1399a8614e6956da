"""Gymnasium registration: each id is a task, with the keywords its agents were trained on.

``TASK_KWARGS`` is the one source of these keywords, each id's terrain keywords over the task's
defaults (``envs.task.TaskConfig``, which ``LizardEnv``'s class defaults are): ``gym.make(id)``
uses them as the registered defaults, training (``configs/ppo/lizard.yaml``) starts from them and
its ``env_kwargs`` only override (e.g. ``randomize_morphology``), and a loaded agent runs on them plus its overrides. So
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
# the task's defaults (``envs.task.TaskConfig``, ``LizardEnv``'s class defaults) are the animal's
# gait with a swing that lifts the whole hind foot, residuals of 0.75 x each joint's half range, a
# stride frequency action of +-50%, the metabolic muscle cost with the 11 g animal's metabolic
# cost of transport as baseline, an upright cost of 1 and a fall penalty of 10; each id sets only
# its terrain's keywords. ``TASK_REWARD_AND_PRIOR``: those prior and reward keywords, for callers
# that run another env (the gait search, the foot-use experiment) on the same reward and prior.
PRIOR_AND_REWARD_KEYS = ("cpg_gait", "residual_scale", "cpg_frequency_range", "reward_mode", "muscle_cost",
                         "work_baseline_cot", "upright_cost_weight", "fall_penalty")
TASK_KWARGS: dict[str, dict] = {
    "terrainrun/LizardSolid-v5": {"terrain": "solid"},
    "terrainrun/LizardGranular-v5": {"terrain": "granular"},
    # board, then bed from x = 0.5 m
    "terrainrun/LizardTransition-v5": {"terrain": "transition", "transition_order": "solid_to_granular",
                                       "transition_distance_m": 0.5},
    # every episode draws its course: solid, granular, or a transition either way with its boundary
    # 0.3-1.0 m ahead (the lizard crosses it after 0.3-1 s); the policy senses the ground only
    # through its feet and body, never a terrain label (the observation is the other ids')
    "terrainrun/LizardMultiTerrain-v5": {"terrain": "multi",
                                         "course_weights": {"solid": 1.0, "granular": 1.0,
                                                            "solid_to_granular": 1.0, "granular_to_solid": 1.0},
                                         "transition_distance_range_m": (0.3, 1.0)},
}
# v6: the same tasks with muscles (activation dynamics and force-velocity limits behind a stretch
# reflex, ``model.muscles``) and the force-aware metabolic cost (Margaria's work plus the activation-
# maintenance heat, ``physics.muscle_heat``); the observation adds the 24 muscle activations
MUSCLE_VERSION = "v6"
MUSCLE_KWARGS = {"actuation": "muscle", "muscle_cost": "force_aware"}
TASK_KWARGS.update({env_id.replace("-v5", f"-{MUSCLE_VERSION}"): {**kw, **MUSCLE_KWARGS}
                    for env_id, kw in list(TASK_KWARGS.items())})
ENV_IDS = TASK_KWARGS                      # kept for callers that iterate over the ids
# "solid" -> its env id (the shipped agents' version, v5)
TERRAIN_ENV_ID = {kw["terrain"]: env_id for env_id, kw in TASK_KWARGS.items() if env_id.endswith("-v5")}
# terrain keyword -> the name of its ids at every version ("solid" -> "LizardSolid")
FAMILY_NAMES = {t: env_id.split("/")[1].rsplit("-", 1)[0] for t, env_id in TERRAIN_ENV_ID.items()}
PURE_TERRAINS = ("solid", "granular")
PURE_TERRAIN_ENV_ID = {t: TERRAIN_ENV_ID[t] for t in PURE_TERRAINS}
MAX_EPISODE_STEPS = 1000   # 5 s at the 200 Hz control rate
ENTRY_POINT = "terrainrun.envs.registration:make_lizard_env"


def task_reward_and_prior() -> dict:
    """The task's prior and reward keywords (``PRIOR_AND_REWARD_KEYS``) with their values."""
    from terrainrun.envs.task import TaskConfig
    kw = TaskConfig().kwargs()
    return {k: kw[k] for k in PRIOR_AND_REWARD_KEYS}


def __getattr__(name: str):
    if name == "TASK_REWARD_AND_PRIOR":      # computed on first use: this module loads before envs.task can
        return task_reward_and_prior()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def env_version(env_id: str) -> str:
    """The version of a terrainrun id ("terrainrun/LizardSolid-v6" -> "v6")."""
    if env_id not in TASK_KWARGS:
        raise KeyError(f"unknown env id {repr(env_id)[:80]}; allowed: {', '.join(TASK_KWARGS)}")
    return env_id.rsplit("-", 1)[1]


def terrain_env_id(terrain: str, version: str = "v5") -> str:
    """The registered id of ``terrain`` ("solid", "granular", "transition", "multi") at ``version``."""
    env_id = f"terrainrun/{FAMILY_NAMES.get(terrain, terrain)}-{version}"
    if terrain not in FAMILY_NAMES or env_id not in TASK_KWARGS:
        raise KeyError(f"no env id for terrain {terrain!r} at version {version!r}; allowed: terrain one of"
                       f" {', '.join(FAMILY_NAMES)}, version one of {', '.join(registered_versions())}")
    return env_id


def registered_versions() -> tuple[str, ...]:
    """The versions with registered ids, oldest first."""
    return tuple(sorted({env_id.rsplit("-", 1)[1] for env_id in TASK_KWARGS}, key=lambda v: int(v[1:])))


def same_version_env_id(env_id: str, terrain: str) -> str:
    """The id of ``terrain`` at ``env_id``'s version: where an agent of ``env_id`` runs on that
    course (its version's dynamics, observation and cost)."""
    return terrain_env_id(terrain, env_version(env_id))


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
    from terrainrun.model.terrains import READ_ONLY_ON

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
