"""Morphology experiments the paper could not do on live animals (Discussion): how much does a
larger hind foot save on sand, and how does tendon stiffness change elastic storage?

Two levels for each sweep (factor f times the paper's mean animal):
* **prescribed model** (no policy): the Appendix granular stance model on the project's force law
  (``validation.foot_rotation``) for the foot area, and the model's own MuJoCo tendon stretched to
  the paper's mid-stance tension T_max = 3.4 N for the stiffness. Predictions (paper):
  E_substrate proportional to 1 / (alpha A_foot); elastic energy stored at a given tension
  E = T^2 / (2 k), proportional to 1 / k. Each is tested by the log-log slope of the sweep
  (predicted -1).
* **agent**: a shipped agent runs (deterministic) on individuals whose foot area or tendon
  stiffness is scaled, and the report's per-stride energetics are measured (Table 3 variables,
  normalized by E_touchdown, as the paper). The agent was trained on f = 1: this measures the
  body's effect under a fixed controller, not a re-adapted animal.

SI units inside; the JSON carries the unit in every key.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from terrainrun.common import finite_mean
from terrainrun.model.morphology import Morphology
from terrainrun.physics import granular as G
from terrainrun.physics import tendon as T
from terrainrun.sim import LizardSim
from terrainrun.validation.foot_rotation import FOOT_AREA_M2, run_foot_rotation
from terrainrun.validation.tendon_geometry import ANKLE_TO_TIP_M, GROUND_FORCE_N, TendonProbe

FOOT_AREA_FACTORS = (0.5, 0.75, 1.0, 1.5, 2.0)
TENDON_STIFFNESS_FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)
EXPERIMENTS = ("foot-area", "tendon-stiffness")
AGENT_KEYS = ("E_substrate", "E_substrate_bed_work_stance", "E_storage", "E_storage_max_stance",
              "E_return_measured", "W_muscle", "W_actuator_positive", "delta_E_mech", "mean_forward_speed_m_per_s",
              "stride_frequency_Hz", "touchdown_foot_angle_deg", "max_hind_foot_depth_stance_cm")


def _check_factors(name: str, factors) -> list[float]:
    out = [float(f) for f in factors]
    if not out or not all(math.isfinite(f) and f > 0 for f in out):
        raise ValueError(f"{name} has value {list(factors)!r}; allowed: one or more finite numbers > 0")
    return out


def loglog_slope(x, y) -> float:
    """Least-squares slope of log y against log x (the power of a power law); NaN for < 2 points."""
    if len(set(np.asarray(x, float).tolist())) < 2:
        return float("nan")
    return float(np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)[0])


def foot_area_prescribed(factors=FOOT_AREA_FACTORS, alpha_N_per_m3: float = G.ALPHA_GLASS_BEADS_N_PER_M3,
                         base_area_m2: float = FOOT_AREA_M2) -> dict:
    """E_substrate of the Appendix stance model for foot areas f * ``base_area_m2``."""
    factors = _check_factors("factors", factors)
    rows = []
    for f in factors:
        r = run_foot_rotation(foot_area_m2=f * base_area_m2, alpha_N_per_m3=alpha_N_per_m3, n_steps=1000)
        rows.append({"factor": f, "foot_area_m2": f * base_area_m2, "E_substrate_J": r["E_substrate_J"],
                     "E_substrate_expected_J": r["E_substrate_expected_J"], "z_max_m": r["z_max_m"],
                     "F_z_max_N": r["F_z_max_N"],
                     "E_substrate_over_E_touchdown": r["E_substrate_over_E_touchdown"]})
    slope = loglog_slope([r["foot_area_m2"] for r in rows], [r["E_substrate_J"] for r in rows])
    return {"rows": rows, "loglog_slope": slope, "predicted_slope": -1.0,
            "prediction": "E_substrate proportional to 1/(alpha A_foot)", "alpha_N_per_m3": alpha_N_per_m3}


def tendon_stiffness_prescribed(factors=TENDON_STIFFNESS_FACTORS, ground_force_N: float = GROUND_FORCE_N,
                                ankle_to_tip_m: float = ANKLE_TO_TIP_M) -> dict:
    """Stretch and elastic energy of the model's MuJoCo tendon at the mid-stance tension T_max,
    for stiffness f * k_paper. The energy is integrated from MuJoCo's tension, not from k."""
    factors = _check_factors("factors", factors)
    base = Morphology()
    rows = []
    for f in factors:
        morph = dataclasses.replace(base, tendon_stiffness_N_per_m=f * base.tendon_stiffness_N_per_m,
                                    allow_unphysical=True)   # any --factors: beyond the animal on purpose
        probe = TendonProbe(LizardSim(morph, terrain="solid").model, morph)
        t_max = T.midstance_tension_N(ground_force_N, ankle_to_tip_m, morph.ankle_radius_m)
        dl = brentq(lambda x, probe=probe, t_max=t_max: probe.tension_at_stretch(x) - t_max, 1e-10, 0.05,
                    xtol=1e-16)
        xs = np.linspace(0.0, dl, 201)
        energy = float(np.trapezoid([probe.tension_at_stretch(x) for x in xs], xs))
        rows.append({"factor": f, "stiffness_N_per_m": morph.tendon_stiffness_N_per_m, "tension_N": t_max,
                     "stretch_m": dl, "elastic_energy_J": energy,
                     "elastic_energy_expected_J": t_max ** 2 / (2 * morph.tendon_stiffness_N_per_m)})
    slope = loglog_slope([r["stiffness_N_per_m"] for r in rows], [r["elastic_energy_J"] for r in rows])
    return {"rows": rows, "loglog_slope": slope, "predicted_slope": -1.0,
            "prediction": "elastic energy stored at a given tension = T^2/(2k), proportional to 1/k"}


def scaled_morphology(experiment: str, factor: float, base: Morphology) -> Morphology:
    """``base`` with its foot area or tendon stiffness times ``factor``. The experiment scales the
    part on purpose, beyond an animal's range if the factor says so (``allow_unphysical``)."""
    if experiment == "foot-area":
        return dataclasses.replace(base, hind_foot_area_m2=factor * base.hind_foot_area_m2,
                                   allow_unphysical=True)
    if experiment == "tendon-stiffness":
        return dataclasses.replace(base, tendon_stiffness_N_per_m=factor * base.tendon_stiffness_N_per_m,
                                   allow_unphysical=True)
    raise ValueError(f"experiment has value {experiment!r}; allowed: {EXPERIMENTS}")


def agent_sweep(experiment: str, agent, factors, terrain: str, individuals: int = 3, seconds: float = 3.0,
                warmup_s: float = 1.0, seed: int = 0, progress=None) -> dict:
    """Run ``agent`` on ``individuals`` Table-1 animals with the scaled body part; mean of the
    per-stride report variables (strides accepted by the paper's criteria) per factor."""
    import gymnasium as gym

    from terrainrun.analysis.metrics import analyse_individual
    from terrainrun.analysis.recording import record_policy
    from terrainrun.model.morphology import sample_individuals

    factors = _check_factors("factors", factors)
    from terrainrun.envs.registration import TERRAIN_ENV_ID, course_kwargs
    env_id = TERRAIN_ENV_ID[terrain]
    inds = sample_individuals(individuals, seed=seed)
    rows = []
    # the swept value: its key in each row and its Morphology field
    swept_key, swept_attr = {"foot-area": ("foot_area_m2", "hind_foot_area_m2"),
                 "tendon-stiffness": ("tendon_stiffness_N_per_m", "tendon_stiffness_N_per_m")}[experiment]
    for f in factors:
        per_ind, falls, values = [], 0, []
        for k, ind in enumerate(inds):
            morph = scaled_morphology(experiment, f, ind)
            values.append(getattr(morph, swept_attr))
            kwargs = dict(course_kwargs(agent.env_kwargs, terrain), randomize_morphology=False, morphology=morph)
            env = gym.make(env_id, max_episode_steps=None, **kwargs)
            try:
                arrays, meta = record_policy(env.unwrapped, agent.act, seconds, seed=seed + k)
            finally:
                env.close()
            falls += int(bool(meta.get("fell")))
            res = analyse_individual(arrays, meta, f"{experiment}_{f}_ind{k}", warmup_s)
            if res["rows"]:
                per_ind.append({key: finite_mean([r.get(key) for r in res["rows"]]) for key in AGENT_KEYS})
            if progress:
                progress()
        row = {"factor": f, swept_key: float(np.mean(values)), "individuals": individuals, "falls": falls,
               "individuals_with_strides": len(per_ind)}
        for key in AGENT_KEYS:
            vals = [p[key] for p in per_ind if np.isfinite(p[key])]
            row[key] = float(np.mean(vals)) if vals else None
        rows.append(row)
    return {"rows": rows, "agent": str(agent.path), "terrain": terrain, "seconds": seconds,
            "note": "E_*, W_muscle and W_actuator_positive are per step, normalized by E_touchdown (Table 3 "
                    "convention); E_substrate is the paper's F_z d|z| over the penetration"}
