"""An agent runs every course at its own version: the ids of a terrain at a version, and the
evaluation's, transition's and report's envs built from the agent's id (a v6 agent on v6's
muscles, never on v5's servos)."""
from pathlib import Path

import pytest

from terrainrun.analysis.evaluation import _course_env
from terrainrun.envs.registration import (
    FAMILY_NAMES,
    env_version,
    registered_versions,
    same_version_env_id,
    terrain_env_id,
)
from terrainrun.experiments import agent_report as AR
from terrainrun.training.agents import Agent


def _agent(env_id: str) -> Agent:
    return Agent(env_id, {"randomize_morphology": True}, None, None, 10.0, 1e-8, Path("nowhere"))


def test_the_id_of_a_terrain_at_a_version():
    assert registered_versions() == ("v5", "v6")
    assert terrain_env_id("granular", "v6") == "terrainrun/LizardGranular-v6"
    assert terrain_env_id("multi") == "terrainrun/LizardMultiTerrain-v5"
    assert env_version("terrainrun/LizardTransition-v6") == "v6"
    assert same_version_env_id("terrainrun/LizardMultiTerrain-v6", "solid") == "terrainrun/LizardSolid-v6"
    assert set(FAMILY_NAMES) == {"solid", "granular", "transition", "multi"}
    with pytest.raises(KeyError, match="no env id for terrain 'solid' at version 'v4'"):
        terrain_env_id("solid", "v4")
    with pytest.raises(KeyError, match="no env id for terrain 'sand'"):
        terrain_env_id("sand", "v6")
    with pytest.raises(KeyError, match="unknown env id"):
        env_version("terrainrun/LizardSolid-v4")


@pytest.mark.parametrize("version, actuation", [("v5", "servo"), ("v6", "muscle")])
@pytest.mark.parametrize("course", ["solid", "granular", "granular_to_solid"])
def test_an_agent_is_evaluated_on_its_own_versions_course(version, actuation, course):
    env = _course_env(_agent(f"terrainrun/LizardMultiTerrain-{version}"), course, None)
    try:
        u = env.unwrapped
        assert env.spec.id.endswith(f"-{version}") and u.task.body.actuation == actuation
        assert u.task.reward.muscle_cost == ("force_aware" if version == "v6" else "metabolic")
        assert u.terrain == ("transition" if course == "granular_to_solid" else course)
    finally:
        env.close()


def test_the_report_looks_for_and_checks_agents_named_as_its_versions_ids(tmp_path):
    (tmp_path / "LizardSolid-v6").mkdir()
    found, missing = AR.find_specialists(tmp_path, "v6")
    assert found == {"solid": tmp_path / "LizardSolid-v6"} and "LizardGranular-v6" in missing["granular"]
    assert AR.find_specialists(tmp_path)[0] == {}                   # v5's names by default
    assert AR.ReportOptions(env_version="v6").env_version == "v6"
    with pytest.raises(Exception, match="--env-version has value 'v4'"):
        AR.ReportOptions(env_version="v4")
