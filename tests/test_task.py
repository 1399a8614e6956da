"""The task config: the class defaults are the registered task, one name per keyword, validation
before any work, and a reward term added in two edits."""
from __future__ import annotations

import copy
import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import terrainrun  # noqa: F401
from terrainrun.config import ConfigError
from terrainrun.envs import rewards as R
from terrainrun.envs.lizard import LizardEnv
from terrainrun.envs.registration import MUSCLE_KWARGS, MUSCLE_VERSION, TASK_KWARGS
from terrainrun.envs.task import ENV_SCHEMA, SECTION_KEYS, RewardConfig, RewardScales, TaskConfig

SOLID = "terrainrun/LizardSolid-v5"


def test_every_keyword_is_one_field_of_one_section():
    keys = [k for section in SECTION_KEYS.values() for k in section]
    assert len(keys) == len(set(keys))
    assert set(keys) == set(ENV_SCHEMA)
    assert set(TaskConfig().kwargs()) == set(ENV_SCHEMA)


def test_the_class_defaults_are_the_registered_solid_task():
    made = gym.make(SOLID).unwrapped
    assert LizardEnv().task == made.task == TaskConfig()
    assert TASK_KWARGS[SOLID] == {"terrain": "solid"}


def test_registration_passes_only_terrain_keywords():
    terrain_keys = set(SECTION_KEYS["terrain"])
    for env_id, kwargs in TASK_KWARGS.items():
        own = set(MUSCLE_KWARGS) if env_id.endswith(f"-{MUSCLE_VERSION}") else set()   # the muscles and their cost
        assert set(kwargs) - own <= terrain_keys and own <= set(kwargs), env_id
        assert gym.spec(env_id).kwargs == kwargs


def test_default_env_and_registered_id_give_the_same_rewards():
    rng = np.random.default_rng(3)
    a = LizardEnv()
    b = gym.make(SOLID)
    a.reset(seed=5)
    b.reset(seed=5)
    for action in rng.uniform(-1, 1, (20, 15)):
        ra, rb = a.step(action)[1], b.step(action)[1]
        assert ra == pytest.approx(rb, rel=1e-12, abs=1e-15)


def test_bad_keyword_is_refused_before_any_model_is_built(monkeypatch):
    import terrainrun.envs.lizard as L
    built = []
    monkeypatch.setattr(L, "LizardSim", lambda *a, **k: built.append(1))
    with pytest.raises(ConfigError, match="alpha"):
        LizardEnv(alpha=-1.0)
    with pytest.raises(ConfigError, match="'cpg_gait'"):
        LizardEnv(cpg_gait={"frequency_Hz": 5.0})
    with pytest.raises(ConfigError, match="alpah"):
        LizardEnv(alpah=1.0)
    assert built == []


def test_task_and_keywords_round_trip_and_cannot_be_mixed():
    task = TaskConfig.from_kwargs(alpha=2e5, terrain="granular", fall_penalty=3.0)
    assert task.terrain.alpha == 2e5 and task.reward.scales.fall_penalty == 3.0
    assert TaskConfig.from_kwargs(**task.kwargs()) == task
    env = LizardEnv(task=task)
    assert env.task is task and env.terrain == "granular"
    with pytest.raises(ConfigError, match="either a task or keywords"):
        LizardEnv(task=task, alpha=1e5)


def test_a_new_reward_term_takes_two_edits(monkeypatch):
    """(1) a ``_reward_<term>`` function in envs.rewards, (2) its scale in RewardScales."""
    monkeypatch.setattr(R, "_reward_speed_squared", lambda q, cfg, scale, terms: scale * q["x_velocity"] ** 2,
                        raising=False)
    scales_cls = dataclasses.make_dataclass(
        "Scales", [("speed_squared_weight", float, dataclasses.field(default=0.5, metadata={"term": "speed_squared"}))],
        bases=(RewardScales,), frozen=True)
    env = LizardEnv(task=TaskConfig(reward=RewardConfig(scales=scales_cls())))
    assert copy.deepcopy(env).task == env.task               # a copy is rebuilt from the task itself
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(15))
    assert info["reward_speed_squared"] == pytest.approx(0.5 * info["x_velocity"] ** 2, rel=1e-12)
    terms = [v for k, v in info.items() if k.startswith("reward_")]
    assert len(terms) == 10 and reward == sum(terms)


def test_a_scale_without_a_term_function_is_refused():
    scales_cls = dataclasses.make_dataclass(
        "Scales", [("nothing_weight", float, dataclasses.field(default=1.0, metadata={"term": "nothing"}))],
        bases=(RewardScales,), frozen=True)
    with pytest.raises(KeyError, match="_reward_nothing"):
        LizardEnv(task=TaskConfig(reward=RewardConfig(scales=scales_cls())))


def test_a_new_scale_is_a_keyword_with_the_weights_range(monkeypatch):
    """The scale's field is all the schema needs: gym.make takes it, checked as every weight is."""
    import terrainrun.envs.task as T
    assert all(T.ENV_SCHEMA[f.name] is T.ENV_SCHEMA["fall_penalty"] for f in dataclasses.fields(RewardScales))
    with pytest.raises(ConfigError, match="upright_cost_weight"):
        LizardEnv(upright_cost_weight=-1.0)


def test_a_task_given_as_dataclasses_is_checked_as_keywords_are():
    from terrainrun.envs.task import PriorConfig, TerrainConfig
    with pytest.raises(ConfigError, match="'alpha' has value -5.0"):
        LizardEnv(task=TaskConfig(terrain=TerrainConfig(alpha=-5.0)))
    with pytest.raises(ConfigError, match="'cpg_gait'"):
        LizardEnv(task=TaskConfig(prior=PriorConfig(cpg_gait={"frequency_Hz": 5.0})))
    with pytest.raises(ConfigError, match="control steps per cycle"):
        LizardEnv(task=TaskConfig(prior=PriorConfig(cpg_frequency_Hz=29.0, cpg_frequency_range=0.9)))
