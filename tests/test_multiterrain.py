"""terrain="multi" (LizardMultiTerrain-v5): each episode draws its course; the policy sees no label."""
import gymnasium as gym
import numpy as np
import pytest

import terrainrun  # noqa: F401  (registers the ids)
from terrainrun.config import ConfigError
from terrainrun.envs.lizard import COURSES, LizardEnv

ENV_ID = "terrainrun/LizardMultiTerrain-v5"


def test_every_course_is_drawn_and_a_boundary_lies_in_its_range():
    env = gym.make(ENV_ID, transition_distance_range_m=(0.4, 0.7))
    seen = {}
    for seed in range(40):
        _, info = env.reset(seed=seed)
        seen.setdefault(info["course"], []).append(info["transition_distance_m"])
        sim = env.unwrapped.sim
        expected = info["course"] if info["course"] in ("solid", "granular") else "transition"
        assert sim.terrain == expected
    assert set(seen) == set(COURSES)
    for course in ("solid_to_granular", "granular_to_solid"):
        assert all(0.4 <= x <= 0.7 for x in seen[course])
    assert seen["solid"] == [None] * len(seen["solid"])


def test_course_weights_select_the_courses():
    env = LizardEnv(terrain="multi", course_weights={"granular": 1.0, "solid": 0.0})
    courses = {env.reset(seed=s)[1]["course"] for s in range(10)}
    assert courses == {"granular"}


def test_same_seed_same_course_and_observation():
    a, b = gym.make(ENV_ID), gym.make(ENV_ID)
    for seed in (3, 11):
        oa, ia = a.reset(seed=seed)
        ob, ib = b.reset(seed=seed)
        assert ia["course"] == ib["course"] and np.array_equal(oa, ob)


def test_observation_space_is_the_single_terrain_ids():
    multi = gym.make(ENV_ID)
    for other in ("terrainrun/LizardSolid-v5", "terrainrun/LizardGranular-v5"):
        single = gym.make(other)
        assert multi.observation_space == single.observation_space
        assert multi.action_space == single.action_space


@pytest.mark.parametrize("bad", [{"sand": 1.0}, {"solid": -1.0}, {"solid": 0.0}, [1, 2]])
def test_bad_course_weights_raise_naming_the_key(bad):
    with pytest.raises(ConfigError, match="course_weights"):
        LizardEnv(terrain="multi", course_weights=bad)


@pytest.mark.parametrize("bad", [(0.0, 1.0), (1.0, 0.5), (0.3,), (0.3, float("inf"))])
def test_bad_distance_range_raises_naming_the_key(bad):
    with pytest.raises(ConfigError, match="transition_distance_range_m"):
        LizardEnv(terrain="multi", transition_distance_range_m=bad)
