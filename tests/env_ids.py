"""The ids the per-id tests run: every v5 id (the shipped agents' version), and of the muscle
version (``registration.MUSCLE_VERSION``) the board and the multi-terrain course. The muscle
version's four ids differ from v5's only by the same keywords (``MUSCLE_KWARGS``), so its board
covers the muscles on solid ground and its course draws the bed and both transitions; every one of
its ids is still made, checked and rendered by the tests that iterate ``TASK_KWARGS``
(test_task, test_front_door, test_input_bounds)."""
from terrainrun.envs.registration import MUSCLE_VERSION, TASK_KWARGS

TESTED_IDS = [env_id for env_id in TASK_KWARGS if env_id.endswith("-v5")] + [
    f"terrainrun/LizardSolid-{MUSCLE_VERSION}", f"terrainrun/LizardMultiTerrain-{MUSCLE_VERSION}"]
assert set(TESTED_IDS) <= set(TASK_KWARGS)
