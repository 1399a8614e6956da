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

``terrainrun.analysis.metrics`` (pandas) is imported inside ``agent_sweep``: the command line
imports this module for its defaults. ``record_policy`` is looked up on its module at each call
(the tests replace it).
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from scipy.optimize import brentq

from terrainrun.analysis import recording
from terrainrun.common import finite_mean, loglog_slope, new_figure, save_figure, to_jsonable
from terrainrun.config import ConfigError, check_number, check_options
from terrainrun.envs.registration import course_kwargs, same_version_env_id
from terrainrun.model.morphology import Morphology, sample_individuals
from terrainrun.physics import granular as G
from terrainrun.physics import tendon as T
from terrainrun.sim import LizardSim
from terrainrun.validation.foot_rotation import FOOT_AREA_M2, run_foot_rotation
from terrainrun.validation.tendon_geometry import ANKLE_TO_TIP_M, GROUND_FORCE_N, TendonProbe

FOOT_AREA_FACTORS = (0.5, 0.75, 1.0, 1.5, 2.0)
TENDON_STIFFNESS_FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)
EXPERIMENTS = ("foot-area", "tendon-stiffness")
# the agent each sweep runs by default, and its terrain
DEFAULT_AGENT = {"foot-area": ("agents/LizardGranular-v5", "granular"),
                 "tendon-stiffness": ("agents/LizardSolid-v5", "solid")}
AGENT_TERRAINS = ("solid", "granular")
AGENT_KEYS = ("E_substrate", "E_substrate_bed_work_stance", "E_storage", "E_storage_max_stance",
              "E_return_measured", "W_muscle", "W_actuator_positive", "delta_E_mech", "mean_forward_speed_m_per_s",
              "stride_frequency_Hz", "touchdown_foot_angle_deg", "max_hind_foot_depth_stance_cm")


@dataclass(frozen=True)
class ExperimentOptions:
    """One sweep of ``terrainrun experiment`` (its options, same names and defaults); checked when
    constructed, each error naming the option, its value and what is allowed."""
    name: str                                 # foot-area | tendon-stiffness
    factors: tuple[float, ...] | None = None  # multiples of the paper's value (None: the sweep's defaults)
    agent: str | None = None                  # agent directory (None: DEFAULT_AGENT; 'none': prescribed only)
    terrain: str | None = None                # terrain of the agent runs (None: DEFAULT_AGENT's)
    individuals: int = 3
    seconds: float = 3.0                      # simulated time per agent run (1 s warm-up discarded)
    seed: int = 0
    out: str | None = None                    # directory for <name>.json and <name>.png

    def __post_init__(self):
        if self.name not in EXPERIMENTS:
            raise ConfigError(f"name has value {self.name!r}; allowed: {', '.join(EXPERIMENTS)}")
        if self.factors is not None:
            object.__setattr__(self, "factors", tuple(self.factors))
        check_options(self, {"individuals": ("integer", 1, 1000), "seed": ("seed",),
                             "seconds": ("number", 1, 3600, {"lo_open": True,
                                                             "unit": "s (1 s warm-up is discarded)"})})
        for f in self.factors or ():
            check_number("--factors", f, 0, 1000, lo_open=True)
        if self.terrain is not None and self.terrain not in AGENT_TERRAINS:
            raise ConfigError(f"--terrain has value {self.terrain!r}; allowed: {', '.join(AGENT_TERRAINS)}")

    @property
    def factor_values(self) -> list[float]:
        if self.factors:
            return list(self.factors)
        return list(FOOT_AREA_FACTORS if self.name == "foot-area" else TENDON_STIFFNESS_FACTORS)

    @property
    def agent_dir(self) -> str | None:
        """The agent the sweep runs, None for the prescribed model only (``agent`` 'none')."""
        agent = self.agent or DEFAULT_AGENT[self.name][0]
        return None if agent.lower() == "none" else agent

    @property
    def agent_terrain(self) -> str:
        return self.terrain or DEFAULT_AGENT[self.name][1]


def prescribed_result(name: str, factors) -> dict:
    """The result document of sweep ``name`` on the prescribed model: {"experiment", "prescribed"}."""
    run = foot_area_prescribed if name == "foot-area" else tendon_stiffness_prescribed
    return {"experiment": name, "prescribed": run(factors)}


def write_result(result: dict, out: Path) -> tuple[Path, Path]:
    """``<out>/<experiment>.json`` and its plot ``<experiment>.png`` (directories created)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = result["experiment"]
    (out / f"{name}.json").write_text(json.dumps(to_jsonable(result), indent=1) + "\n")
    plot(result, out / f"{name}.png")
    return out / f"{name}.json", out / f"{name}.png"


def plot(result: dict, path: Path) -> None:
    """The prescribed model's sweep on log-log axes with the 1/x prediction, and the agent's
    per-stride energetics beside it where the sweep ran one."""
    pre = result["prescribed"]["rows"]
    agent = result.get("agent")
    fig, axes = new_figure(2 if agent else 1)
    ax = axes[0]
    f = [r["factor"] for r in pre]
    if result["experiment"] == "foot-area":
        y = [r["E_substrate_J"] * 1e3 for r in pre]
        y0 = pre[f.index(1.0)]["E_substrate_J"] * 1e3 if 1.0 in f else y[0] * f[0]
        ax.set_ylabel("E_substrate per stance, prescribed model (mJ)")
        ax.set_xlabel("foot area / paper's")
    else:
        y = [r["elastic_energy_J"] * 1e3 for r in pre]
        y0 = pre[f.index(1.0)]["elastic_energy_J"] * 1e3 if 1.0 in f else y[0] * f[0]
        ax.set_ylabel("elastic energy at T_max (mJ)")
        ax.set_xlabel("tendon stiffness / paper's")
    fs = np.geomspace(min(f), max(f), 50)
    ax.loglog(f, y, "o", label="model")
    ax.loglog(fs, y0 / fs, "k--", lw=0.8, label="prediction ~ 1/x")
    ax.legend(fontsize=8)
    if agent:
        ax2 = axes[1]
        rows = agent["rows"]
        for key in ("E_substrate", "E_storage", "W_muscle"):
            ax2.plot([r["factor"] for r in rows], [np.nan if r[key] is None else r[key] for r in rows], "o-", label=key)
        ax2.set_xscale("log")
        ax2.set_xlabel("factor")
        ax2.set_ylabel("per stride / E_touchdown (agent)")
        ax2.legend(fontsize=8)
    save_figure(fig, path)


def _check_factors(name: str, factors) -> list[float]:
    out = [float(f) for f in factors]
    if not out or not all(math.isfinite(f) and f > 0 for f in out):
        raise ValueError(f"{name} has value {list(factors)!r}; allowed: one or more finite numbers > 0")
    return out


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
    from terrainrun.analysis.metrics import analyse_individual

    factors = _check_factors("factors", factors)
    env_id = same_version_env_id(agent.env_id, terrain)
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
                arrays, meta = recording.record_policy(env.unwrapped, agent.act, seconds, seed=seed + k)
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
