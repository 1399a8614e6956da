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
    res = measure_env(rounds=3, env_steps=150, raw_steps=1500)
    for env_id in ENV_IDS:
        r = res[env_id]
        assert set(r) >= {"raw_steps_per_s", "env_steps_per_s", "overhead_ratio", "realtime_factor"}
        assert r["overhead_ratio"] < REGRESSION_BOUND, (env_id, r)
        assert r["realtime_factor"] > 0


@pytest.mark.integration
def test_ppo_throughput_runs_beside_halfcheetah():
    """One tiny PPO run per env id (n_envs 1 and 2): steps per second, positive, for each."""
    from terrainrun.bench import PPO_ENV_IDS, measure_ppo
    res = measure_ppo(n_envs_list=(1, 2), timesteps=512)
    assert set(res) == set(PPO_ENV_IDS) and "HalfCheetah-v5" in res
    for env_id, per in res.items():
        assert set(per) == {"1", "2"} and all(v > 0 for v in per.values()), (env_id, per)
