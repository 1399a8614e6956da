"""The tuned-oscillator machinery: gait encoding, validation, presets and a tiny search."""
import json

import numpy as np
import pytest

from terrainrun.config import ConfigError
from terrainrun.envs import cpg
from terrainrun.envs.lizard import LizardEnv
from terrainrun.model import constants as C
from terrainrun.training import gait_search as gs


def test_encode_decode_round_trip():
    x = np.random.default_rng(0).uniform(-1, 1, 3 * len(cpg.GAIT_JOINTS) + 2)
    np.testing.assert_allclose(gs.encode(gs.decode(x)), x, atol=1e-12)


def test_handset_fit_reproduces_the_handset_swing():
    # the hip swing of the hand-set gait is exactly a cosine in psi: the fit must recover it
    fit = gs.handset_as_fourier()
    c, a, b = fit["joints"]["hip_flex"]
    assert a == pytest.approx(cpg.HIND_HIP_SWING_RAD, abs=1e-9)
    assert abs(c) < 1e-9 and abs(b) < 1e-9


def test_fourier_gait_targets_follow_the_formula():
    gait = gs.decode(np.linspace(-0.9, 0.9, 23))
    env = LizardEnv(cpg_gait=gait)
    ref = env._reference_gait(0.3, gait["duty_factor"])
    i = list(C.COMMANDS).index("knee_R")
    psi = cpg.stance_phase(0.3 + cpg.LIMB_PHASE_OFFSET_RAD[("hind", "R")], gait["duty_factor"])
    c, a, b = gait["joints"]["knee"]
    assert ref[i] == pytest.approx(c + a * np.cos(psi) + b * np.sin(psi))
    assert env.cpg_frequency_Hz == pytest.approx(gait["frequency_Hz"])
    assert env.cpg_duty_factor == pytest.approx(gait["duty_factor"])


@pytest.mark.parametrize("bad, key", [
    ({"frequency_Hz": 7.0, "duty_factor": 0.5}, "joints"),
    ({"frequency_Hz": -1.0, "duty_factor": 0.5, "joints": None}, "frequency_Hz"),
    ("trot", "cpg_gait"),
])
def test_bad_gait_names_the_key(bad, key):
    if isinstance(bad, dict) and bad.get("joints", 0) is None:
        bad = dict(bad, joints=gs.decode(np.zeros(23))["joints"])
    with pytest.raises(ConfigError, match=key):
        LizardEnv(cpg_gait=bad)


def test_gait_with_a_missing_joint_names_it():
    gait = gs.decode(np.zeros(23))
    del gait["joints"]["elbow"]
    with pytest.raises(ConfigError, match="elbow"):
        LizardEnv(cpg_gait=gait)


@pytest.mark.parametrize("preset", ["solid", "granular", "granular_diagonal"])
def test_presets_load_and_record_their_search(preset):
    gait = cpg.load_gait(preset)
    assert set(gait["joints"]) == set(cpg.GAIT_JOINTS)
    assert gait["search"]["terrain"] == preset.split("_")[0]


def test_tiny_search_is_never_worse_than_its_start(tmp_path):
    start = gs.handset_as_fourier()
    res = gs.search("solid", generations=2, popsize=4, start=start, episodes=2, duration_s=0.1,
                    holdout_seeds=(0,), holdout_every=1, log=lambda s: None)

    def score(noise):
        return gs.evaluate_gait(start, "solid", seeds=(0,), duration_s=0.1, action_noise_std=noise).fitness

    start_fit = 0.5 * (score(0.0) + score(0.2))
    found = res["gait"]["search"]
    assert found["start_holdout_fitness_m_per_s"] == pytest.approx(start_fit)
    # a search that keeps its start re-scores it in another order: equal to rounding
    assert (found["holdout_fitness_m_per_s"] >= start_fit
            or found["holdout_fitness_m_per_s"] == pytest.approx(start_fit, rel=1e-12))
    assert len(res["history"]) == 2 and "holdout_fitness" in res["history"][-1]
    path = gs.save_gait(res, tmp_path / "g.json")
    assert cpg.load_gait(json.loads(path.read_text()))["frequency_Hz"] > 0


def test_diagonal_penalty_subtracts_the_measured_deficit():
    """The granular preset's fore feet are not diagonal (deficit > 0), the solid preset's are; the
    penalty lowers the fitness by exactly penalty * mean deficit on the same episodes."""
    from terrainrun.envs import cpg
    from terrainrun.training import gait_search as gs

    kw = dict(seeds=(0,), duration_s=0.6, action_noise_std=0.0)
    for preset in ("granular", "solid"):
        g = cpg.load_gait(preset)
        plain = gs.evaluate_gait(g, preset, **kw)
        pen = gs.evaluate_gait(g, preset, diagonal_penalty_m_per_s=2.0, **kw)
        assert plain.diagonal_deficit == 0.0          # not measured when the penalty is off
        assert 0.0 <= pen.diagonal_deficit <= gs.DIAGONAL_MARGIN + 1.0
        assert pen.fitness == pytest.approx(plain.fitness - 2.0 * pen.diagonal_deficit, abs=1e-12)
        if preset == "granular":
            granular_deficit = pen.diagonal_deficit
        else:
            assert pen.diagonal_deficit < granular_deficit


def test_refine_moves_each_first_harmonic_by_at_most_its_share_and_keeps_the_timing():
    from terrainrun.envs.animal_gait import animal_gait
    from terrainrun.model.builder import JOINT_RANGE
    base = animal_gait()
    x = np.ones(3 * len(cpg.GAIT_JOINTS)) * 5.0          # clipped to +1
    moved = gs._refined(base, x)
    assert moved["frequency_Hz"] == base["frequency_Hz"] and moved["duty_factor"] == base["duty_factor"]
    for j in cpg.GAIT_JOINTS:
        lo, hi = JOINT_RANGE[j]
        step = gs.REFINE_SHARE * 0.5 * (hi - lo)
        assert np.allclose(np.array(moved["joints"][j][:3]) - base["joints"][j][:3], step)
        assert moved["joints"][j][3:] == base["joints"][j][3:]          # second harmonic untouched


def test_refine_with_a_clearance_share_never_scores_a_dragging_swing(monkeypatch):
    from terrainrun.envs import animal_gait as ag
    base = cpg.load_gait("animal_lifted")
    floor = 0.9 * ag.swing_clearance_m(base)
    scored = []

    def fake_fitness(gait, task, seeds, **kw):      # the reward is not what this test is about
        scored.append(ag.swing_clearance_m(gait))
        return -sum(abs(c) for c in gait["joints"]["hip_add"])

    monkeypatch.setattr(gs, "reward_fitness", fake_fitness)
    out = gs.refine(base, {}, generations=3, popsize=8, sigma0=0.5, min_clearance_share=0.9, log=lambda s: None)
    assert scored and min(scored) >= floor - 1e-12
    assert out["refine"]["swing_clearance_m"] >= floor - 1e-12
    with pytest.raises(ValueError, match="min_clearance_share has value 1.5"):
        gs.refine(base, {}, generations=1, min_clearance_share=1.5)


def test_touchdowns_per_cycle_counts_each_rise_of_the_load_over_the_phases_advance():
    load = [0, 0, 0.3, 0.4, 0.01, 0.2, 0, 0, 0.5, 0.04, 0.06, 0.0]    # body weights; rises at 2, 5, 8, 10
    phase = np.linspace(0.0, 4 * np.pi, len(load)) % (2 * np.pi)     # two cycles, wrapped
    assert gs.touchdowns_per_cycle(load, phase) == pytest.approx(4 / 2)
    assert gs.touchdowns_per_cycle(load, phase, threshold_bw=0.35) == pytest.approx(2 / 2)
    assert np.isnan(gs.touchdowns_per_cycle(load, np.zeros(len(load))))


def test_the_touchdown_penalty_subtracts_its_weight_times_the_deviation(monkeypatch):
    rates = iter([1.5, 1.0, float("nan"), 0.5])       # per episode: |r - 1| = 0.5, 0, 1 (no cycle), 0.5

    def fake_episode(env, seed, n_steps, action_noise_std):
        return 0.0, next(rates)

    monkeypatch.setattr(gs, "_episode", fake_episode)
    got = gs.reward_fitness(cpg.load_gait("animal_lifted_refined"), {}, seeds=(1, 2), touchdown_penalty=0.2)
    assert got == pytest.approx(-0.2 * (0.5 + 0 + 1 + 0.5) / 4)


def test_refine_task_takes_the_ids_keywords_and_refuses_the_ones_it_sets():
    from terrainrun.cli.gait_search import refine_task
    from terrainrun.config import ConfigError
    task = refine_task("terrainrun/LizardMultiTerrain-v6", {"reflex_gain": 3.0})
    assert task["actuation"] == "muscle" and task["muscle_cost"] == "force_aware" and task["reflex_gain"] == 3.0
    assert "terrain" not in task and "cpg_gait" not in task and "course_weights" not in task
    assert "actuation" not in refine_task(None, {})            # the class default: servos
    with pytest.raises(ConfigError, match="key 'terrain' has value 'granular'"):
        refine_task(None, {"terrain": "granular"})
    with pytest.raises(ConfigError, match="reflex_gain"):
        refine_task(None, {"reflex_gain": 3.0})           # servos have no reflex
