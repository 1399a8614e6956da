"""Morphology experiments (issue 8): the paper's scaling predictions on the prescribed models,
and the agent sweep's plumbing (scaled body part reaches the simulator)."""
import json
import math
from pathlib import Path

import pytest

from terrainrun.cli.main import main
from terrainrun.experiments import morphology as M
from terrainrun.model.morphology import Morphology

# The agents in agents/ were trained on the v0 foot; these run an agent, so they wait for the
# v1 agents (trained on the strut-spring foot) rather than run a v0 policy on v1 physics.
NEEDS_V1_AGENT = pytest.mark.skipif(
    not (Path(__file__).resolve().parents[1] / "agents" / "LizardGranular-v5").is_dir(),
    reason="no agents/LizardGranular-v5 in this checkout")


def test_substrate_energy_scales_as_one_over_foot_area():
    res = M.foot_area_prescribed(factors=(0.5, 1.0, 2.0))
    assert res["loglog_slope"] == pytest.approx(-1.0, abs=0.02)
    e = {r["factor"]: r["E_substrate_J"] for r in res["rows"]}
    assert e[2.0] / e[1.0] == pytest.approx(0.5, rel=0.02)
    for r in res["rows"]:
        assert r["E_substrate_J"] == pytest.approx(r["E_substrate_expected_J"], rel=0.05)


def test_substrate_energy_scales_as_one_over_alpha():
    lo = M.foot_area_prescribed(factors=(1.0,), alpha_N_per_m3=1.75e5)["rows"][0]["E_substrate_J"]
    hi = M.foot_area_prescribed(factors=(1.0,), alpha_N_per_m3=3.5e5)["rows"][0]["E_substrate_J"]
    assert lo / hi == pytest.approx(2.0, rel=0.02)


def test_elastic_storage_at_fixed_tension_scales_as_one_over_k():
    res = M.tendon_stiffness_prescribed(factors=(0.25, 1.0, 4.0))
    assert res["loglog_slope"] == pytest.approx(-1.0, abs=0.02)
    for r in res["rows"]:
        assert r["elastic_energy_J"] == pytest.approx(r["elastic_energy_expected_J"], rel=0.02)
        assert r["stretch_m"] == pytest.approx(r["tension_N"] / r["stiffness_N_per_m"], rel=0.02)


def test_scaled_morphology_changes_only_the_swept_part():
    base = Morphology()
    m = M.scaled_morphology("foot-area", 2.0, base)
    assert m.hind_foot_area_m2 == pytest.approx(2 * base.hind_foot_area_m2)
    assert m.tendon_stiffness_N_per_m == base.tendon_stiffness_N_per_m
    with pytest.raises(ValueError, match="experiment"):
        M.scaled_morphology("tail-length", 2.0, base)


def test_bad_factors_are_named():
    with pytest.raises(ValueError, match="factors"):
        M.foot_area_prescribed(factors=(1.0, -2.0))


@NEEDS_V1_AGENT
def test_cli_writes_json_and_plot_with_an_agent(tmp_path):
    rc = main(["experiment", "foot-area", "--factors", "0.5", "2", "--individuals", "1",
               "--seconds", "1.5", "--out", str(tmp_path)])
    assert rc == 0
    res = json.loads((tmp_path / "foot-area.json").read_text())
    assert [r["factor"] for r in res["agent"]["rows"]] == [0.5, 2.0]
    assert (tmp_path / "foot-area.png").stat().st_size > 0


# ---------------------------------------------------------------- foot use on the board
@pytest.mark.parametrize("phase, duty, group", [
    (0.1, 0.45, "prior stance"), (0.44 * 2 * 3.141592653589793, 0.45, "prior stance"),
    (0.6 * 2 * 3.141592653589793, 0.45, "prior early swing"), (0.8 * 2 * 3.141592653589793, 0.45, "prior late swing"),
    (0.6 * 2 * 3.141592653589793, 0.65, "prior stance")])
def test_foot_use_touchdown_group(phase, duty, group):
    """The prior's stance is the first duty-factor share of its cycle; its swing's first half
    (stance-warped psi in [pi, 3 pi/2)) is 'early'."""
    from terrainrun.analysis.gait import prior_cycle_part
    assert prior_cycle_part(phase, duty) == group


@NEEDS_V1_AGENT
def test_foot_use_on_the_shipped_solid_agent():
    """Every stride lands in one group, and the reward is the registered task's with imitation off."""
    from terrainrun.experiments.foot_use import GROUPS, STRIDE_KEYS, foot_use, render
    from terrainrun.training.agents import load_agent
    agent = load_agent(Path(__file__).resolve().parents[1] / "agents" / "LizardSolid-v5")
    res = foot_use(agent, individuals=1, seed=3, seconds=1.5)
    counts = [len(res["groups"][g][STRIDE_KEYS[0]]) for g in GROUPS]
    assert sum(counts) >= 3                       # 1 s after the warm-up at > 5 Hz
    assert all(len(res["groups"][g][k]) == c for g, c in zip(GROUPS, counts) for k in STRIDE_KEYS)
    assert 0.0 < res["speed_m_per_s"] < 3.0 and res["work_term_per_speed"] < 0.0
    assert "prior early swing" in render(res)
    costs = res["muscle_costs_per_m"]
    assert all(0.0 < costs[k] < math.inf for k in costs)
    # the limits line up with the forces: no servo beyond its force limit, no strut beyond its yield
    # force (a shifted or swapped limit vector puts a 10 N strut limit on a 1 mNm servo or back)
    assert 0.05 < res["peak_activation"] <= 1.0 + 1e-9
    assert "impulse_s" in render(res)


@pytest.mark.parametrize("argv, message", [
    (["x", "--individuals", "0"], "--individuals has value 0; allowed: an integer in [1, 1000]"),
    (["x", "--seconds", "0.2"], "--seconds has value 0.2; allowed: a finite number in (0.5, 3600] s"),
    (["x", "--seconds", "inf"], "--seconds has value inf; allowed: a finite number in (0.5, 3600] s"),
    (["x", "--seed", "-1"], "--seed has value -1; allowed: an integer in [0, 2147483647]")])
def test_foot_use_rejects_bad_input_before_any_run(argv, message):
    from terrainrun.config import ConfigError
    from terrainrun.experiments.foot_use import main as foot_use_main
    with pytest.raises(ConfigError) as err:
        foot_use_main(argv)
    assert str(err.value) == message


def test_foot_use_checks_every_agent_directory_first(tmp_path):
    from terrainrun.experiments.foot_use import main as foot_use_main
    from terrainrun.training.agents import CheckpointError
    solid = Path(__file__).resolve().parents[1] / "agents" / "LizardSolid-v5"
    with pytest.raises(CheckpointError, match="does not exist"):
        foot_use_main([str(solid), str(tmp_path / "missing")])


def test_foot_use_pays_the_registered_reward_whatever_the_agent_trained_on(monkeypatch):
    """An agent trained with other reward keywords runs with the registered task's reward."""
    import gymnasium as gym

    from terrainrun.envs.registration import TASK_REWARD_AND_PRIOR
    from terrainrun.experiments import foot_use as FU
    seen = {}

    class Agent:
        env_kwargs = {**TASK_REWARD_AND_PRIOR, "fall_penalty": 99.0, "imitation_weight": 0.5}

    def make(env_id, **kw):
        seen.update(kw)
        raise RuntimeError("stop")
    monkeypatch.setattr(gym, "make", make)
    with pytest.raises(RuntimeError, match="stop"):
        FU.run_individual(Agent(), None, 0, 1.0)
    assert seen["fall_penalty"] == TASK_REWARD_AND_PRIOR["fall_penalty"] and seen["imitation_weight"] == 0.0
