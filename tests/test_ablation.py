"""The actuation x muscle-cost ablation (experiments.ablation): grouping and statistics on
hand-made values, the option errors, loading run directories, and one short run of a tiny policy."""
import hashlib
import json
import math

import numpy as np
import pytest
import yaml

from terrainrun.config import ConfigError
from terrainrun.experiments import ablation as A
from terrainrun.training.files import CheckpointError, IntegrityError

ENV_ID = "terrainrun/LizardSolid-v6"


def _ind(**values):
    """One individual's values: every column NaN but those given."""
    return {**dict.fromkeys(A.COLUMNS, float("nan")), "fell": False, **values}


def _result(act, cost, seed, *inds):
    return {"actuation": act, "muscle_cost": cost, "seed": seed, "path": f"/runs/{act}_{cost}_s{seed}",
            "individuals": list(inds)}


RESULTS = [   # given out of order: muscle before servo, seed 12 before 11
    _result("muscle", "force_aware", 12, _ind(touchdowns_per_cycle=2.0), _ind(touchdowns_per_cycle=1.0)),
    _result("servo", "metabolic", 12, _ind(touchdowns_per_cycle=3.0, metabolic_J_per_m=30.0),
            _ind(metabolic_J_per_m=50.0)),
    _result("servo", "metabolic", 11, _ind(touchdowns_per_cycle=1.0, metabolic_J_per_m=10.0),
            _ind(touchdowns_per_cycle=2.0, metabolic_J_per_m=20.0)),
]


def test_arms_group_by_actuation_and_cost_in_a_fixed_order():
    arms = A.arms(RESULTS)
    assert [a["arm"] for a in arms] == ["servo / metabolic", "muscle / force_aware"]
    assert arms[0]["seeds"] == [11, 12] and [s["seed"] for s in arms[0]["per_seed"]] == [11, 12]
    assert arms[1]["seeds"] == [12]


def test_arm_statistics_are_over_every_individual_of_every_seed():
    servo = A.arms(RESULTS)[0]
    # touchdowns/cycle: 1, 2 (seed 11), 3, NaN (seed 12) -> mean 2, sd 1 over 3 of 4
    assert servo["stats"]["touchdowns_per_cycle"] == {"mean": 2.0, "sd": pytest.approx(1.0), "n": 3, "of": 4}
    # work-only cost: 10, 20, 30, 50 -> mean 27.5, sd sqrt(875 / 3) = 17.0783
    cost = servo["stats"]["metabolic_J_per_m"]
    assert cost["mean"] == pytest.approx(27.5) and cost["sd"] == pytest.approx(17.0783, abs=1e-4)
    s11, s12 = servo["per_seed"]
    assert s11["stats"]["touchdowns_per_cycle"]["mean"] == pytest.approx(1.5)
    assert s11["stats"]["touchdowns_per_cycle"]["sd"] == pytest.approx(0.707107, abs=1e-6)   # sqrt(1/2)
    assert s12["stats"]["touchdowns_per_cycle"] == {"mean": 3.0, "sd": None, "n": 1, "of": 2}
    assert s12["stats"]["metabolic_J_per_m"]["mean"] == pytest.approx(40.0)
    assert servo["stats"]["E_storage"] == {"mean": None, "sd": None, "n": 0, "of": 4}


def test_the_table_has_an_arm_row_then_its_seed_rows():
    doc = {"options": {"individuals": 2, "seed": 100, "seconds": 3.0, "warmup": 0.5}, "policies": RESULTS,
           "arms": A.arms(RESULTS)}
    lines = [line for line in A.render(doc).splitlines() if line.startswith("| ")]
    assert lines[0].startswith("| arm | seeds | touchdowns/cycle | heel share | touchdown foot angle (deg) |")
    assert [line.split(" | ")[0] for line in lines[1:]] == [
        "| **servo / metabolic**", "| ↳ seed 11", "| ↳ seed 12", "| **muscle / force_aware**", "| ↳ seed 12"]
    assert lines[1].split(" | ")[1:3] == ["11, 12", "2 ± 1 (3 of 4)"]
    assert lines[3].split(" | ")[2] == "3 (1 of 2)"          # one value: no sd
    assert lines[1].split(" | ")[3] == "-"                    # no value at all
    assert lines[4].split(" | ")[2] == "1.5 ± 0.71"


def test_touchdowns_per_cycle_counts_strides_over_the_unwrapped_phase():
    t = np.arange(0, 2.0 + 1e-9, 0.002)
    phase = (2 * math.pi * 5.0 * t + 1.0) % (2 * math.pi)      # a 5 Hz prior, wrapped
    rows = [{"t_touchdown_s": 0.5 + 0.1 * k, "t_next_touchdown_s": 0.6 + 0.1 * k} for k in range(10)]
    rate = A.touchdown_rate({"t_s": t, "cpg_phase_rad": phase}, rows)   # 10 landings in 1 s = 5 cycles
    assert rate["touchdowns"] == 10 and rate["oscillator_cycles"] == pytest.approx(5.0)
    assert rate["touchdowns_per_cycle"] == pytest.approx(2.0)
    assert math.isnan(A.touchdown_rate({"t_s": t, "cpg_phase_rad": phase}, [])["touchdowns_per_cycle"])


def test_costs_per_metre_of_forward_travel():
    sums = {"seconds": 2.0, "distance_m": 0.5, "metabolic_J": 1.0, "force_aware_J": 1.5, "activation_heat_J": 0.5}
    c = A.cost_per_metre(sums)
    assert (c["metabolic_J_per_m"], c["force_aware_J_per_m"], c["activation_heat_J_per_m"]) == (2.0, 3.0, 1.0)
    assert c["window_speed_m_per_s"] == 0.25
    assert math.isnan(A.cost_per_metre({**sums, "distance_m": -0.1})["metabolic_J_per_m"])   # it went backwards


@pytest.mark.parametrize("argv, message", [
    (["x", "--individuals", "0"], "--individuals has value 0; allowed: an integer in [1, 1000]"),
    (["x", "--seed", "-1"], "--seed has value -1; allowed: an integer in [0, 2147483647]"),
    (["x", "--seconds", "0.5"], "--seconds has value 0.5; allowed: a finite number in (0.5, 3600] s"),
    (["x", "--seconds", "nan"], "--seconds has value nan; allowed: a finite number in (0.5, 3600] s"),
    (["x", "--warmup", "1", "--seconds", "1"], "--seconds has value 1.0; allowed: a finite number in (1, 3600] s"),
    (["x", "--warmup", "-1"], "--warmup has value -1.0; allowed: a finite number in [0, 60] s"),
    (["x", "--json", "out.csv"], "--json 'out.csv' has suffix '.csv'; allowed: .json")])
def test_bad_options_are_named_before_any_run(argv, message):
    with pytest.raises(ConfigError) as err:
        A.main(argv)
    assert str(err.value) == message


def test_a_missing_directory_and_an_ambiguous_out_directory_are_named(tmp_path):
    with pytest.raises(CheckpointError, match="does not exist"):
        A.main([str(tmp_path / "missing")])
    for n in (1, 2):
        (tmp_path / "out" / "ppo" / f"LizardSolid-v6_{n}").mkdir(parents=True)
        (tmp_path / "out" / "ppo" / f"LizardSolid-v6_{n}" / "config.yaml").write_text("{}")
    with pytest.raises(CheckpointError, match="has no config.yaml and 2 runs under ppo/.*allowed: an agent"):
        A.policy_dir(tmp_path / "out")


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    """An untrained PPO zip for the v6 muscle lizard (nothing is trained)."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    env = gym.make(ENV_ID, actuation="muscle", muscle_cost="metabolic")
    path = tmp_path_factory.mktemp("tiny") / "model.zip"
    PPO("MlpPolicy", env, seed=0, n_steps=64, batch_size=32, policy_kwargs={"net_arch": [8]}).save(path)
    env.close()
    return path


def _run_dir(tmp_path, model, hashes=True):
    """``<tmp>/out/ppo/LizardSolid-v6_1/`` laid out as a finished run (no normalization)."""
    run = tmp_path / "out" / "ppo" / "LizardSolid-v6_1"
    run.mkdir(parents=True)
    (run / "model.zip").write_bytes(model.read_bytes())
    block = {"n_timesteps": 1, "normalize": False, "env_kwargs": {"actuation": "muscle", "muscle_cost": "metabolic"}}
    (run / "config.yaml").write_text(yaml.safe_dump({ENV_ID: block, "seed": 7}))
    status = {"num_timesteps": 1, "total_timesteps": 1, "interrupted_by_signal": None}
    if hashes:
        status["sha256"] = {"model.zip": hashlib.sha256(model.read_bytes()).hexdigest()}
    (run / "status.json").write_text(json.dumps(status))
    return run


def test_a_run_directory_loads_its_final_model_checked_against_its_hashes(tiny_model, tmp_path):
    run = _run_dir(tmp_path, tiny_model)
    policy = A.load_policy(tmp_path / "out", log=lambda s: None)       # a train --out directory: its one run
    assert (policy.path, policy.seed, policy.actuation, policy.muscle_cost) == (run, 7, "muscle", "metabolic")
    with open(run / "model.zip", "ab") as f:
        f.write(b"x")
    with pytest.raises(IntegrityError, match="changed after the run wrote it"):
        A.load_policy(run, log=lambda s: None)
    (run / "model.zip").unlink()
    with pytest.raises(CheckpointError, match="is not finished .*model.zip' does not exist"):
        A.load_policy(run, log=lambda s: None)


@pytest.mark.integration
def test_one_individual_of_a_tiny_policy_for_half_a_second(tiny_model, tmp_path, capsys):
    _run_dir(tmp_path, tiny_model)
    out = tmp_path / "ablation.json"
    A.main([str(tmp_path / "out"), "--individuals", "1", "--seconds", "0.5", "--warmup", "0", "--json", str(out)])
    text = capsys.readouterr().out
    assert "| **muscle / metabolic** | 7 |" in text and "| ↳ seed 7 | 7 |" in text
    doc = json.loads(out.read_text())
    (ind,) = doc["policies"][0]["individuals"]
    assert ind["episode_seed"] == 100 and ind["window_s"] == pytest.approx(0.5)
    assert 0.0 < ind["metabolic_J"] < ind["force_aware_J"]
    assert ind["force_aware_J"] == pytest.approx(ind["metabolic_J"] + ind["activation_heat_J"])
    assert set(A.COLUMNS) <= set(ind) and doc["arms"][0]["stats"]["touchdowns_per_cycle"]["of"] == 1


def test_combine_pools_the_policies_of_files_measured_alike():
    from terrainrun.experiments.ablation import combine
    opts = {"individuals": 1, "seed": 100, "seconds": 3.0, "warmup": 0.5, "terrain": "solid"}
    ind = {"touchdowns_per_cycle": 1.0}
    a = {"options": opts, "policies": [{"actuation": "servo", "muscle_cost": "metabolic", "seed": 11, "path": "a",
                                        "individuals": [ind]}]}
    b = {"options": opts, "policies": [{"actuation": "servo", "muscle_cost": "metabolic", "seed": 12, "path": "b",
                                        "individuals": [{"touchdowns_per_cycle": 2.0}]}]}
    doc = combine([a, b])
    assert doc["arms"][0]["seeds"] == [11, 12]
    assert doc["arms"][0]["stats"]["touchdowns_per_cycle"]["mean"] == pytest.approx(1.5)
    with pytest.raises(ValueError, match="option 'seconds'"):
        combine([a, {**b, "options": {**opts, "seconds": 2.0}}])


def test_the_open_loop_prior_is_its_own_row_beside_the_trained_arm():
    from terrainrun.experiments.ablation import arms, render
    ind = {"touchdowns_per_cycle": 1.5, "fell": False}
    trained = {"actuation": "muscle", "muscle_cost": "force_aware", "seed": 11, "path": "r", "individuals": [ind]}
    prior = {"actuation": "muscle", "muscle_cost": "force_aware", "seed": None, "path": "open-loop prior, muscle",
             "open_loop": True, "individuals": [{"touchdowns_per_cycle": 1.0, "fell": False}]}
    rows = arms([trained, prior])
    assert [r["arm"] for r in rows] == ["muscle / force_aware", "open-loop prior, muscle"]
    assert rows[1]["stats"]["touchdowns_per_cycle"]["mean"] == 1.0
    doc = {"options": {"individuals": 1, "seed": 100, "seconds": 3.0, "warmup": 0.5, "terrain": "granular"},
           "policies": [trained, prior], "arms": rows}
    text = render(doc)
    assert "on the bed (granular)" in text and "| **open-loop prior, muscle** | - |" in text


def test_an_imitating_run_is_its_own_arm():
    from terrainrun.experiments.ablation import arms
    base = {"actuation": "muscle", "muscle_cost": "force_aware", "path": "r", "individuals": [{"fell": False}]}
    rows = arms([{**base, "seed": 11}, {**base, "seed": 11, "imitation": "hind_foot x 0.1"}])
    assert [r["arm"] for r in rows] == ["muscle / force_aware", "muscle / force_aware, imitating hind_foot x 0.1"]


def test_priors_with_other_keywords_are_their_own_arms_named_by_them():
    from terrainrun.experiments.ablation import arms, prior_policy
    p = prior_policy("muscle", {"reflex_gain": 1.0})
    assert p.variant == "reflex_gain=1.0" and p.agent.env_kwargs == {"reflex_gain": 1.0, "actuation": "muscle"}
    base = {"actuation": "muscle", "muscle_cost": "force_aware", "seed": None, "open_loop": True,
            "path": "open-loop prior, muscle", "individuals": [{"fell": False}]}
    rows = arms([{**base, "variant": "reflex_gain=1.0"}, base])
    assert [r["arm"] for r in rows] == ["open-loop prior, muscle", "open-loop prior, muscle (reflex_gain=1.0)"]


def test_prior_keywords_are_checked_before_any_run():
    from terrainrun.experiments.ablation import prior_policy
    with pytest.raises(ConfigError, match="key 'reflex_gain' has value 3.0 with 'actuation' 'servo'"):
        prior_policy("servo", {"reflex_gain": 3.0})
    with pytest.raises(SystemExit):
        A.main(["--prior-env-kwargs", "reflex_gain=2", "x"])        # without --prior


def test_a_multi_terrain_agent_runs_on_the_board_at_its_own_version(monkeypatch):
    """A multi-terrain agent's keywords carry its course draw (course_weights): the rollout is made
    from the board's own id at the agent's version, so it neither refuses those keywords nor
    changes the agent's version (v6: muscles, 91 observations)."""
    from terrainrun.envs.registration import task_kwargs
    from terrainrun.model.morphology import Morphology

    env_id = "terrainrun/LizardMultiTerrain-v6"
    agent = A._ZeroResidual(env_id, {k: v for k, v in task_kwargs(env_id).items() if k != "terrain"})
    made, real_make = [], A.gym.make

    def make(env_id, **kw):
        made.append(env_id)
        return real_make(env_id, **kw)

    monkeypatch.setattr(A.gym, "make", make)
    A.run_individual(agent, Morphology(), 3, 0.2, 0.05, terrain="solid")
    assert made == ["terrainrun/LizardSolid-v6"]
