"""Terrain transition: the track, and the step-by-step analysis across the boundary."""
from types import SimpleNamespace

import numpy as np
import pytest

from terrainrun.analysis import transition as TR
from terrainrun.envs.lizard import LizardEnv
from terrainrun.model.morphology import Morphology


def test_bed_forces_appear_only_after_the_boundary():
    env = LizardEnv(terrain="transition", transition_distance_m=0.0, init_forward_speed_m_per_s=0.0)
    env.reset(seed=0)
    sim = env.sim
    for _ in range(40):
        env.step(np.zeros(env.action_space.shape))
    pos = sim.el_world_pos
    pushed = np.abs(sim.el_force).sum(axis=1) > 0
    assert pushed.any()                            # the fore feet stand on the bed
    assert np.all(pos[pushed, 0] >= 0.0)           # and nothing behind the boundary feels grains


def test_steps_to_adjust_finds_the_first_step_within_one_sd():
    steady = {v: {"mean": 10.0, "sd": 1.0, "n": 5} for v in TR.VARIABLES}
    steps = [{"step": k, **{v: val for v in TR.VARIABLES}} for k, val in ((-1, 30.0), (0, 15.0), (1, 10.5), (2, 9.8))]
    assert TR.steps_to_adjust(steps, steady) == {v: 1 for v in TR.VARIABLES}
    never = [{"step": 0, **{v: 20.0 for v in TR.VARIABLES}}]
    assert TR.steps_to_adjust(never, steady) == {v: None for v in TR.VARIABLES}


def test_pooled_steps_average_over_individuals():
    inds = [{"steps": [{"step": 0, **{v: a for v in TR.VARIABLES}}]} for a in (1.0, 3.0)]
    row = next(r for r in TR.pooled_steps(inds) if r["step"] == 0)
    assert row["n"] == 2 and row["W_muscle"] == pytest.approx(2.0) and row["W_muscle_sd"] == pytest.approx(2 ** 0.5)


def test_run_transition_indexes_steps_from_the_first_touchdown_on_the_new_surface():
    agent = SimpleNamespace(env_kwargs={"cpg_gait": "solid", "transition_order": "solid_to_granular",
                                        "transition_distance_m": 0.15},
                            act=lambda obs: np.zeros(15), path="scripted")
    res = TR.run_transition(agent, [Morphology()], seconds=1.5, steady_seconds=1.6, warmup_s=0.3)
    steps = res["individuals"][0]["steps"]
    assert steps, "no right-hind strides recorded"
    for s in steps:
        assert s["surface"] == ("granular" if s["touchdown_x_m"] >= 0.15 else "solid")
        assert (s["step"] >= 0) == (s["surface"] == "granular")
    assert {s["surface"] for s in steps} == {"solid", "granular"}, steps
    blocks = TR.transition_blocks(res)
    assert blocks[0] == ("h2", "Terrain transition (solid -> granular)")
    assert [b[0] for b in blocks].count("table") == 2
    assert TR.transition_blocks(None, "no agent")[1] == ("p", "Not run: no agent")
