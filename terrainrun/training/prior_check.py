"""The animal priors open loop: speed, posed swing clearance and how often the swing foot is loaded.

``python -m terrainrun.training.prior_check`` prints the table of docs/training.md ("The shared
prior") for the four animal presets, with the registered task's reward keywords and zero residual:

* speed: ``gait_search.evaluate_gait`` (3 individuals, 2 s), quiet and with residual noise 0.2, m/s;
* kinematic clearance: ``animal_gait.swing_clearance_m``, cm;
* loaded: share of control steps with the right hind foot loaded (> ``LOADED_N``) in early swing
  (psi in [pi, 5pi/4)) and in the first half of swing ([pi, 3pi/2)), 3 individuals x 2.5 s after
  0.5 s, per terrain.
"""
from __future__ import annotations

import math

import numpy as np

PRIORS = ("animal", "animal_refined", "animal_lifted", "animal_lifted_refined")
LOADED_N = 0.01
SEEDS = (0, 1, 2)


def swing_loading(gait: str, terrain: str, seconds: float = 3.0, warmup_s: float = 0.5) -> tuple[float, float]:
    """(early-swing, first-half-swing) share of control steps with the right hind foot loaded."""
    from terrainrun.envs.cpg import stance_phase
    from terrainrun.envs.lizard import LizardEnv
    from terrainrun.envs.registration import PURE_TERRAIN_ENV_ID, task_kwargs

    env = LizardEnv(**task_kwargs(PURE_TERRAIN_ENV_ID[terrain], {"cpg_gait": gait}))
    psi, loaded = [], []
    for seed in SEEDS:
        env.reset(seed=seed)
        for k in range(int(round(seconds / env.dt))):
            _, _, term, _, info = env.step(np.zeros(env.action_space.shape))
            if k * env.dt >= warmup_s:
                psi.append(stance_phase(info["cpg_phase_rad"], env.cpg_duty_factor))
                loaded.append(float(np.sum(info["hind_foot_force_N"][0])) > LOADED_N)
            if term:
                break
    env.close()
    psi, loaded = np.array(psi), np.array(loaded)
    early, half = (psi >= math.pi) & (psi < 1.25 * math.pi), (psi >= math.pi) & (psi < 1.5 * math.pi)
    return float(loaded[early].mean()), float(loaded[half].mean())


def row(name: str) -> str:
    from terrainrun.envs import cpg
    from terrainrun.envs.animal_gait import swing_clearance_m
    from terrainrun.envs.registration import TASK_REWARD_AND_PRIOR
    from terrainrun.training.gait_search import evaluate_gait

    task = {k: v for k, v in TASK_REWARD_AND_PRIOR.items() if k != "cpg_gait"}
    gait = cpg.load_gait(name)
    cells = [f"`{name}`", f"{swing_clearance_m(gait) * 100:.2f}"]
    for terrain in ("solid", "granular"):
        quiet, noisy = (evaluate_gait(gait, terrain, SEEDS, action_noise_std=n, env_kwargs=task).speed_m_per_s
                        for n in (0.0, 0.2))
        cells.append(f"{quiet:.3f} / {noisy:.3f}")
    cells += ["{:.2f} / {:.2f}".format(*swing_loading(name, t)) for t in ("solid", "granular")]
    return "| " + " | ".join(cells) + " |"


def main() -> None:
    print("| prior | kinematic clearance (cm) | solid, quiet / noisy (m/s) | granular, quiet / noisy (m/s) |"
          " foot loaded in early / first-half swing, solid | same, granular |")
    print("|---|---|---|---|---|---|")
    for name in PRIORS:
        print(row(name), flush=True)


if __name__ == "__main__":
    main()
