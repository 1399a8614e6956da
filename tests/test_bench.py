"""Performance regression guard: ratios measured in one process, never absolute times."""
import pytest

from terrainrun.bench import measure_env
from terrainrun.envs.registration import ENV_IDS

# Measured overhead (env time per physics substep / raw mj_step time) is ~1.0-1.3 on the 2-core
# machine (docs/performance.md). The pure-NumPy per-substep path was ~11x on granular: a bound
# of 5 catches a regression to Python-in-the-loop without failing on a noisy shared machine
# (Python's per-step share is guarded by tests/test_hot_path.py, by counting calls).
REGRESSION_BOUND = 5.0


def test_overhead_ratio_has_not_regressed_and_keys_exist():
    res = measure_env(rounds=3, env_steps=150, raw_steps=1500, gymnasium_steps=150)
    assert set(res["gymnasium"]) == {"HalfCheetah-v5", "Ant-v5", "Hopper-v5"}      # measured the same way
    for g in res["gymnasium"].values():
        assert g["overhead_ratio"] > 0 and g["env_steps_per_s"] > 0 and g["frame_skip"] >= 1, g
    for env_id in ENV_IDS:
        r = res[env_id]
        assert set(r) >= {"raw_steps_per_s", "env_steps_per_s", "overhead_ratio", "realtime_factor"}
        assert r["overhead_ratio"] < REGRESSION_BOUND, (env_id, r)
        assert r["realtime_factor"] > 0
        floor = r["compiled_physics"]       # the compiled step alone: no Python, so at most the env's
        assert 0.5 < floor["ratio"] < REGRESSION_BOUND and floor["raw_us"] > 0, (env_id, floor)


def test_overhead_lines_give_what_each_target_leaves_around_the_compiled_step():
    from terrainrun.bench import OVERHEAD_TARGETS, overhead_target_lines
    solid = "terrainrun/LizardSolid-v5"
    assert OVERHEAD_TARGETS[solid] == 1.10
    # raw 50000 substeps/s x 10 substeps = 200 us per env step; overhead 1.40, compiled step alone 1.05
    res = {"overhead_ratio": {solid: 1.40}, "compiled_physics": {solid: {"ratio": 1.05, "raw_us": 190.0}},
           "frame_skip": {solid: 10}, "raw_steps_per_s": {solid: 50000.0}}
    (line,) = overhead_target_lines(res)
    assert line.startswith(f"overhead, {solid}: 1.40 (target <= 1.10: missed)")
    assert "alone is 1.05x raw" in line and "leaves 10 us per env step" in line and "takes 70 us" in line
    res["compiled_physics"][solid]["ratio"] = 1.15          # the compiled step alone above the target
    (line,) = overhead_target_lines(res)
    assert "above the target: no code around it can meet it" in line and "takes 50 us" in line


@pytest.mark.integration
def test_ppo_throughput_runs_beside_halfcheetah():
    """One tiny PPO run per env id (n_envs 1 and 2, n_steps cut to 64 and one epoch so it takes
    seconds): steps per second and the time split, positive, for each; the ratios from them."""
    from terrainrun.bench import PPO_ENV_IDS, measure_ppo, ppo_ratios
    res = measure_ppo(n_envs_list=(1, 2), timesteps=512, rounds=1,
                      ppo_overrides={"n_steps": 64, "batch_size": 64, "n_epochs": 1})
    assert set(res) == set(PPO_ENV_IDS) and "HalfCheetah-v5" in res
    for env_id, per in res.items():
        assert set(per) == {"1", "2"}, (env_id, per)
        for r in per.values():
            assert len(r["rounds"]) == 1 and r["steps_per_s"] > 0 and r["env_step_us"] > 0 and r["update_us"] > 0, r
    ratios = ppo_ratios(res)
    assert set(ratios["lizard_vs_halfcheetah"]) == set(PPO_ENV_IDS) - {"HalfCheetah-v5"}
    assert set(ratios["two_envs_vs_one"]) == set(PPO_ENV_IDS)


def _fake_ppo(sps: dict) -> dict:
    """measure_ppo's result shape, each round's steps/s given, the time split made up."""
    return {e: {n: {"rounds": [{"steps_per_s": v, "env_step_us": 300.0, "rollout_rest_us": 200.0,
                                "update_us": 400.0} for v in vals], "steps_per_s": sorted(vals)[len(vals) // 2],
                    "env_step_us": 300.0, "rollout_rest_us": 200.0, "update_us": 400.0}
                for n, vals in per.items()} for e, per in sps.items()}


def test_ppo_ratios_are_taken_per_round_against_their_targets():
    from terrainrun.bench import PPO_TARGETS, ppo_ratios
    ppo = _fake_ppo({"terrainrun/LizardSolid-v5": {"1": [900, 1000, 800], "2": [1200, 1100, 1200]},
                     "HalfCheetah-v5": {"1": [1000, 1000, 1000], "2": [1500, 1000, 1300]}})
    r = ppo_ratios(ppo)
    q = r["lizard_vs_halfcheetah"]["terrainrun/LizardSolid-v5"]
    assert q == pytest.approx({"median": 0.9, "min": 0.8, "max": 1.0, "target": PPO_TARGETS["lizard_vs_halfcheetah"],
                               "met": True})
    two = r["two_envs_vs_one"]
    assert two["terrainrun/LizardSolid-v5"]["median"] == pytest.approx(1200 / 900)   # of 1.33, 1.1, 1.5
    assert two["HalfCheetah-v5"]["median"] == pytest.approx(1.3) and two["HalfCheetah-v5"]["min"] == 1.0
    # one env: the lizard's 1111 us per step = 300 env + 811 rest; HalfCheetah's 1000 us / 0.9 leaves 300 for the env
    b = r["budget"]["terrainrun/LizardSolid-v5 n_envs=1 vs HalfCheetah-v5"]
    assert b["env_step_us"] == 300.0 and b["max_env_step_us"] == pytest.approx(1e6 / 1000 / 0.9 - (1e6 / 900 - 300))


def test_bench_prints_the_cpu_and_both_ratios_with_their_targets(monkeypatch, capsys):
    import terrainrun.bench as bench
    from terrainrun.cli.main import main
    ppo = _fake_ppo({"terrainrun/LizardSolid-v5": {"1": [900], "2": [1000]},
                     "HalfCheetah-v5": {"1": [1000], "2": [1300]}})
    machine = {**bench.machine_description(), "load_average_1min_at_start": 2.0}
    res = {"raw_steps_per_s": {}, "env_steps_per_s": {}, "overhead_ratio": {}, "realtime_factor": {},
           "halfcheetah_env_steps_per_s": 3e4, "machine": machine,
           "gymnasium": {"Ant-v5": {"raw_steps_per_s": 2e4, "env_steps_per_s": 2.5e3, "overhead_ratio": 1.6,
                                    "frame_skip": 5}},
           "ppo_settings": bench.ppo_settings(1), "ppo": ppo, "ppo_ratios": bench.ppo_ratios(ppo)}
    monkeypatch.setattr(bench, "run_bench", lambda **kw: res)
    assert main(["bench"]) == 0
    out = capsys.readouterr().out
    assert f"CPU: {res['machine']['cpu']}" in out and "shared" in out
    assert "Ant-v5 (Gymnasium)" in out and "1.60" in out
    assert "/ HalfCheetah-v5's, one env each, terrainrun/LizardSolid-v5: 0.90 [0.90-0.90] (target >= 0.90: met)" in out
    assert "two envs / with one env, terrainrun/LizardSolid-v5: 1.11 [1.11-1.11] (target >= 1.20: missed)" in out
    assert "n_steps 2048 per env, batch 256, 10 epochs" in out and "budget" in out


def test_each_budget_is_set_beside_mujocos_own_step_of_the_model():
    from terrainrun.bench import add_physics_floor, ppo_ratios, ppo_report_lines, ppo_settings
    ppo = _fake_ppo({"terrainrun/LizardSolid-v5": {"1": [900], "2": [1000]}, "HalfCheetah-v5": {"1": [1000]}})
    res = {"raw_steps_per_s": {"terrainrun/LizardSolid-v5": 40000.0}, "frame_skip": {"terrainrun/LizardSolid-v5": 10},
           "ppo": ppo, "ppo_ratios": ppo_ratios(ppo), "ppo_settings": ppo_settings(1)}
    add_physics_floor(res)
    for b in res["ppo_ratios"]["budget"].values():
        assert b["physics_us"] == pytest.approx(10 * 1e6 / 40000.0)      # 250 us per env step
    lines = [x for x in ppo_report_lines(res) if x.startswith("budget")]
    one = next(x for x in lines if "n_envs=1 vs HalfCheetah-v5" in x)
    # the budget, 1111 - 1111 + 300 = 300 us (1e6/1000/0.9 - (1e6/900 - 300)), is above MuJoCo's 250
    assert "MuJoCo alone steps the model in 250 us per env step" in one and "less than MuJoCo" not in one
    two = next(x for x in lines if "n_envs=2 vs n_envs=1" in x)
    # 1e6/900/1.2 - (1e6/1000 - 300) = 226 us: below MuJoCo's own 250
    assert "(the target needs less than MuJoCo's own step)" in two


def test_the_states_of_the_compiled_step_timing_come_from_one_episode_or_a_clear_error():
    import gymnasium as gym
    import numpy as np

    from terrainrun.bench import MAX_STATE_EPISODES, _visited_states
    env = gym.make("terrainrun/LizardSolid-v5")
    states = _visited_states(env, np.random.default_rng(0), 3, every=5)
    assert len(states) == 3 and len({s.tobytes() for s in states}) == 3
    short = gym.make("terrainrun/LizardSolid-v5", max_episode_steps=4)      # every episode ends first
    with pytest.raises(RuntimeError, match=f"{MAX_STATE_EPISODES} episodes under random actions all ended"):
        _visited_states(short, np.random.default_rng(0), 3, every=5)
