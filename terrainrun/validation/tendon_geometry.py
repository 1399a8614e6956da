"""Strut-spring foot tendon of the model (Fig. 7B; Appendix "Tendon spring deformation" and
"Tendon spring stiffness").

1. Geometry: prescribe K, A, MP, PP rotations of the right hind limb of the ``LizardSim``
   model and compare MuJoCo's ``ten_length`` of "foot_tendon_R" with dl = sum r_i dtheta_i,
   r_i from the Morphology (r_K = r_A = 1.25 mm, r_MP = 0.75 mm, r_PP = 0.50 mm).
2. Mid-stance estimate from the model's own parameters: T_max = F_max dx_AT / r_A
   (``tendon.midstance_tension_N``; F_max = 0.3 N, dx_AT = 1.4 cm -> 3.4 N),
   sigma_max = T_max / (pi r_PP^2) (4.3 MPa).
3. Measured in the simulated model: the tendon is stretched (knee and ankle rotated, the joints
   no other spring spans) and its loading tension read as MuJoCo's passive force on the knee,
   -qfrc_spring / r_K, plus the slider's force on a monotonic load (the tendon's loss element);
   dl_max is the stretch at which that tension equals T_max (brentq), and k = T_max / dl_max as
   the paper defines it (4.4e3 N/m, dl_max = 0.78 mm). These rows check the model's parameters
   (they agree by construction once k is set); ``stance_foot`` loads the foot instead. SI units.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np
from scipy.optimize import brentq

from terrainrun.common import new_figure, save_figure
from terrainrun.model import constants as C
from terrainrun.model.morphology import Morphology
from terrainrun.physics import tendon as T
from terrainrun.sim import LizardSim
from terrainrun.validation import options as O

GROUND_FORCE_N = 0.3      # F_max, total ground reaction force at mid-stance
ANKLE_TO_TIP_M = 0.014    # dx_AT, horizontal ankle to digit tip at mid-stance


class TendonProbe:
    """Set tendon-joint angles of one side and read MuJoCo's tendon length and tension."""

    def __init__(self, model: mujoco.MjModel, morph: Morphology, side: str = "R"):
        self.model, self.morph = model, morph
        self.data = mujoco.MjData(model)
        self.tendon_id = model.tendon(C.tendon(side)).id
        ids = [model.joint(C.joint(j, side)).id for j in C.TENDON_JOINTS]
        self.qadr = np.array([model.jnt_qposadr[i] for i in ids])
        self.dof = np.array([model.jnt_dofadr[i] for i in ids])
        self.range = model.jnt_range[ids]

    def set(self, angles_rad) -> None:
        d = self.data
        d.qpos[:] = self.model.qpos0
        d.qpos[self.qadr] = angles_rad
        d.qvel[:] = 0.0
        mujoco.mj_forward(self.model, d)

    def length_m(self) -> float:
        return float(self.data.ten_length[self.tendon_id])

    def tension_N(self) -> float:
        """Spring tension from the knee's passive generalized force (only this tendon spans the
        knee; the ankle also carries its flexion spring)."""
        return float(-self.data.qfrc_spring[self.dof[0]] / self.morph.knee_radius_m)

    def tension_at_stretch(self, dl_m: float) -> float:
        """Tension on loading at stretch dl, N: MuJoCo's spring (knee and ankle rotated equally,
        dl = (r_K + r_A) theta) plus the tendon slider's force on a monotonic load from slack
        (``tendon.slider_force_N`` from a zero anchor), as the simulation applies it."""
        r = self.morph
        theta = dl_m / (r.knee_radius_m + r.ankle_radius_m)
        self.set([theta, theta, 0.0, 0.0])
        k_el = float(self.model.tendon_stiffness[self.tendon_id])
        eta = T.eta_for_resilience(r.hind_limb_resilience)
        slider, _ = T.slider_force_N(dl_m, 0.0, k_el, eta)
        return self.tension_N() + float(slider)


def run_tendon(ground_force_N: float = GROUND_FORCE_N, ankle_to_tip_m: float = ANKLE_TO_TIP_M,
               n_poses: int = 50, seed: int = 0, morphology: Morphology | None = None) -> dict:
    """Tendon geometry, stiffness, mid-stance tension, stretch and stress of the model."""
    O.positive("ground_force_N", ground_force_N, "N")
    O.positive("ankle_to_tip_m", ankle_to_tip_m, "m")
    O.count("n_poses", n_poses, 1)
    morph = morphology or Morphology()
    sim = LizardSim(morph, terrain="solid")
    probe = TendonProbe(sim.model, morph)
    radii = np.array(list(morph.joint_radii_m.values()))
    rng = np.random.default_rng(seed)
    angles = rng.uniform(probe.range[:, 0], probe.range[:, 1], size=(n_poses, 4))
    dl_model, dl_formula = np.empty(n_poses), np.empty(n_poses)
    for i, a in enumerate(angles):
        probe.set(a)
        dl_model[i] = probe.length_m()
        dl_formula[i] = float(T.tendon_stretch_m(a, radii))
    t_max = T.midstance_tension_N(ground_force_N, ankle_to_tip_m, morph.ankle_radius_m)
    # stretch at which MuJoCo's tendon pulls with T_max, and the paper's k = T_max / dl_max
    dl_max = brentq(lambda x: probe.tension_at_stretch(x) - t_max, 1e-9, 0.05, xtol=1e-15)
    sweep = np.linspace(-dl_max, 1.5 * dl_max, 51)
    tension = np.array([probe.tension_at_stretch(x) for x in sweep])
    slope = float(np.polyfit(sweep[sweep > 0], tension[sweep > 0], 1)[0])
    return {
        "experiment": "tendon",
        "stiffness_N_per_m": t_max / dl_max,
        "stiffness_fit_N_per_m": slope,
        "stiffness_configured_N_per_m": morph.tendon_stiffness_N_per_m,
        "max_tension_N": t_max,
        "max_stretch_m": dl_max,
        "max_stress_Pa": t_max / (math.pi * morph.pp_radius_m ** 2),
        "slack_max_tension_N": float(np.abs(tension[sweep < 0]).max()),
        "geometry_max_error_m": float(np.abs(dl_model - dl_formula).max()),
        "geometry_n_poses": n_poses,
        "ground_force_N": ground_force_N, "ankle_to_tip_m": ankle_to_tip_m,
        "ankle_radius_m": morph.ankle_radius_m, "pp_radius_m": morph.pp_radius_m,
        "series": {
            "geometry": {"theta_knee_rad": angles[:, 0], "theta_ankle_rad": angles[:, 1],
                         "theta_mp_rad": angles[:, 2], "theta_pp_rad": angles[:, 3],
                         "dl_mujoco_m": dl_model, "dl_sum_r_dtheta_m": dl_formula},
            "stretch_tension": {"stretch_m": sweep, "tension_N": tension},
        },
    }


def plot_tendon(result: dict, path) -> None:
    g = result["series"]["geometry"]
    st = result["series"]["stretch_tension"]
    fig, (ax, ax2) = new_figure(2)
    ax.plot(np.asarray(g["dl_sum_r_dtheta_m"]) * 1e3, np.asarray(g["dl_mujoco_m"]) * 1e3, "o", ms=3)
    lim = np.abs(np.asarray(g["dl_mujoco_m"])).max() * 1e3
    ax.plot([-lim, lim], [-lim, lim], "k--", lw=0.8)
    ax.set_xlabel("sum r_i dtheta_i (mm)")
    ax.set_ylabel("MuJoCo tendon length change (mm)")
    ax2.plot(np.asarray(st["stretch_m"]) * 1e3, st["tension_N"])
    ax2.plot(result["max_stretch_m"] * 1e3, result["max_tension_N"], "ro", label="mid-stance T_max")
    ax2.set_xlabel("tendon stretch dl (mm)")
    ax2.set_ylabel("tension (N)")
    ax2.set_title(f"k = {result['stiffness_N_per_m']:.4g} N/m")
    ax2.legend(fontsize=8)
    save_figure(fig, path)
