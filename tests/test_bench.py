"""Performance regression guard: ratios measured in one process, never absolute times."""
from terrainrun.bench import measure_env
from terrainrun.envs.registration import ENV_IDS

# Measured overhead (env time per physics substep / raw mj_step time) is ~1.5-2.5 on the 2-core
# machine (docs/performance.md). The pure-NumPy per-substep path was ~11x on granular: a bound
# of 5 catches a regression to Python-in-the-loop without failing on a noisy shared machine.
REGRESSION_BOUND = 5.0


def test_overhead_ratio_has_not_regressed_and_keys_exist():
    res = measure_env(rounds=3, env_steps=150, raw_steps=1500)
    for env_id in ENV_IDS:
        r = res[env_id]
        assert set(r) >= {"raw_steps_per_s", "env_steps_per_s", "overhead_ratio", "realtime_factor"}
        assert r["overhead_ratio"] < REGRESSION_BOUND, (env_id, r)
        assert r["realtime_factor"] > 0
