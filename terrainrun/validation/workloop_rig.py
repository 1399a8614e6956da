"""The passive work-loop rig of Fig. 2A on the real ``LizardSim`` model: an anesthetized
(zero-activation) hind limb whose foot, kept in the vertical plane, is pushed down onto a rigid
sandpaper force plate and lifted off again.

Rig (SI units):
* ``LizardSim(terrain="solid")``, stepped with its own ``substep`` (MuJoCo + the tendon's
  hysteretic slider, exactly as in the environment); all actuator gains and biases are zeroed.
* Clamp: every degree of freedom except the right ankle, MP and PP joints is prescribed
  (its qpos and qvel overwritten before each substep) and given a huge armature (1e3), so the
  held limb acts as a rigid arm and the foot alone responds. The trunk is rolled by the sprawl
  angle so that the right leg plane (and foot) is vertical, as in the experiment.
* Only the right hind-foot geoms touch the plate (the floor); friction of plate and foot is
  ``friction`` (MuJoCo takes the larger of the two; the builder's sandpaper value is 1.0).
* Gravity is off: the relaxed foot must be straight before touchdown (Fig. 2A, dashed) and the
  model's ankle has no passive stiffness while the tendon is slack, so under gravity it would
  droop to its joint limit; the foot's weight (1.4e-3 N) is < 5% of the smallest loads here.
* Relaxed lower-leg muscle: in the running model (and the environment) the tendon pulls from the
  distal end of an isometric, activated muscle strut (the paper's stance assumption). The
  anesthetized muscle is relaxed and compliant, so here it is a spring k_m in series with the
  tendon k: the rig's tendon (MuJoCo's ``tendon_stiffness`` of foot_tendon_R/L and the slider's
  ``params["tendon_spring_N_per_m"]``) is the series system k_eff = k k_m / (k + k_m). k_m is derived, not
  fitted, from the paper's anesthetized ankle torsional stiffness (Appendix, ~1e-3 Nm/rad):
  k_eff r_A^2 = 1e-3 Nm/rad, i.e. k_eff = 1e-3 / r_A^2 = 640 N/m and
  k_m = k k_eff / (k - k_eff) = 749 N/m for r_A = 1.25 mm, k = 4.4e3 N/m
  (``relaxed_muscle_stiffness_N_per_m``). ``muscle_stiffness_N_per_m=math.inf`` gives back the
  isometric strut. The slider's loss parameter eta stays the calibrated one (R = 0.44): the paper
  measured R on exactly this passive limb and applies it to the tendon (E_return = R E_storage),
  so the loss belongs to the series system the rig loads.
* Passive foot-joint damping: the builder's ``FOOT_JOINT_DAMPING_NMS`` unless overridden
  (an option, to separate the tendon's loss from the joints').
* Motion: the clamped limb starts with the lowest foot point ``clearance_m`` above the plate,
  moves straight down until it is ``press_depth_m`` below first contact and straight back up,
  along a raised cosine (mean speed ``speed_m_per_s`` each way): a hand-driven press has no
  velocity step. A constant-speed press hit the plate at full speed, and at 40-80 mm/s the
  impact set the relaxed foot (~30 Hz about the ankle) ringing, which contacts and joint stops
  dissipated: R fell to 0.29-0.35 while the tendon's own loop stayed at 0.44.
* Measured each substep (state at the start of the substep, the one the contact forces belong
  to): torque of the plate's contact forces about the ankle axis (mj_contactForce; positive
  dorsiflexes, i.e. stretches the tendon), and the foot's angular displacement
  dtheta = theta_0 - theta, theta the angle at A between the tibia (A->K) and the foot (A->T).
"""
from __future__ import annotations

import math

import mujoco
import numpy as np

from terrainrun.model import constants as C
from terrainrun.model.builder import FOOT_JOINT_DAMPING_NMS, GROUND_FRICTION
from terrainrun.model.morphology import Morphology
from terrainrun.physics.tendon import elastic_stiffness_N_per_m
from terrainrun.reference import load_li2012
from terrainrun.sim import LizardSim

CLAMP_ARMATURE_KG_M2 = 1e3
PRESS_CLEARANCE_M = 2e-5   # initial toe clearance: the smooth press meets the plate almost at rest
FREE_JOINTS = ("ankle", "mp", "pp")
# Appendix "Tendon spring stiffness": ankle torsional stiffness of the anesthetized limb
ANESTHETIZED_ANKLE_STIFFNESS_NM_PER_RAD = float(
    load_li2012()["tendon_model"]["ankle_torsional_stiffness_anesthetized_Nm_per_rad"])


def series_stiffness_N_per_m(k_tendon_N_per_m: float, k_muscle_N_per_m: float) -> float:
    """Stiffness of tendon and muscle in series, k k_m / (k + k_m); k_m = inf: the tendon alone."""
    if math.isinf(k_muscle_N_per_m):
        return float(k_tendon_N_per_m)
    return float(k_tendon_N_per_m * k_muscle_N_per_m / (k_tendon_N_per_m + k_muscle_N_per_m))


def relaxed_muscle_stiffness_N_per_m(
        morphology: Morphology | None = None,
        ankle_stiffness_Nm_per_rad: float = ANESTHETIZED_ANKLE_STIFFNESS_NM_PER_RAD) -> float:
    """Stiffness k_m (N/m) of the relaxed lower-leg muscle in series with the tendon such that
    the passive ankle torsional stiffness k_eff r_A^2 equals ``ankle_stiffness_Nm_per_rad``:
    k_eff = K_A / r_A^2, k_m = k k_eff / (k - k_eff) (k: the tendon's stiffness, r_A: the ankle's
    moment arm, from the morphology). Mean animal, paper's 1e-3 Nm/rad: k_eff = 640 N/m,
    k_m = 749 N/m. Needs K_A < k r_A^2 (a series spring can only soften the tendon)."""
    morph = morphology or Morphology()
    k, r_a = morph.tendon_stiffness_N_per_m, morph.ankle_radius_m
    k_eff = ankle_stiffness_Nm_per_rad / r_a ** 2
    if not 0 < k_eff < k:
        raise ValueError(f"ankle_stiffness_Nm_per_rad has value {ankle_stiffness_Nm_per_rad!r}; allowed:"
                         f" 0 < value < k r_A^2 = {k * r_a ** 2:.4g} Nm/rad (the isometric strut's)")
    return float(k * k_eff / (k - k_eff))


class PassiveFootRig:
    """A clamped, passive right hind limb over a rigid plate (see module docstring)."""

    def __init__(self, morphology: Morphology | None = None, friction: float = GROUND_FRICTION[0],
                 clearance_m: float = PRESS_CLEARANCE_M, timestep_s: float = 5e-4,
                 foot_joint_damping_Nms_per_rad: float = FOOT_JOINT_DAMPING_NMS,
                 muscle_stiffness_N_per_m: float | None = None):
        self.sim = sim = LizardSim(morphology, terrain="solid", timestep_s=timestep_s)
        m = self.model = sim.model
        self.data = sim.data
        # relaxed muscle in series with the tendon (None: derived from the paper; inf: isometric)
        k_m = (relaxed_muscle_stiffness_N_per_m(sim.morphology) if muscle_stiffness_N_per_m is None
               else float(muscle_stiffness_N_per_m))
        if not k_m > 0:
            raise ValueError(f"muscle_stiffness_N_per_m has value {muscle_stiffness_N_per_m!r};"
                             " allowed: a positive number or inf (isometric strut)")
        self.muscle_stiffness_N_per_m = k_m
        self.tendon_stiffness_N_per_m = sim.morphology.tendon_stiffness_N_per_m
        k_eff = self.series_stiffness_N_per_m = series_stiffness_N_per_m(self.tendon_stiffness_N_per_m, k_m)
        # the series system's loading stiffness is k_eff; its elastic part (MuJoCo's spring of
        # foot_tendon_R/L and the slider's bound eta k_el dl) k_eff / (1 + eta), as in the model
        k_el = elastic_stiffness_N_per_m(k_eff, sim.morphology.hind_limb_resilience)
        m.tendon_stiffness[sim.tendons["tendon_id"]] = k_el
        sim.params[0]["tendon_spring_N_per_m"] = k_el
        m.actuator_gainprm[:] = 0.0
        m.actuator_biasprm[:] = 0.0
        sim.actuators["kv"] = 0.0
        m.opt.gravity[:] = 0.0
        self.foot_geoms = {m.geom(g).id for g in C.hind_foot_geoms("R")}
        self.floor = m.geom(C.FLOOR_GEOM).id
        for g in range(m.ngeom):
            if m.geom_bodyid[g] != 0 and g not in self.foot_geoms:
                m.geom_contype[g] = 0
        for g in list(self.foot_geoms) + [self.floor]:
            m.geom_friction[g, 0] = friction
        free = [m.joint(C.joint(j, "R")).id for j in FREE_JOINTS]
        self.ankle_joint = free[0]
        free_dofs = {int(m.jnt_dofadr[j]) for j in free}
        m.dof_damping[sorted(free_dofs)] = foot_joint_damping_Nms_per_rad   # the model's value by default
        free_q = {int(m.jnt_qposadr[j]) for j in free}
        self.clamp_dofs = np.array([i for i in range(m.nv) if i not in free_dofs])
        self.clamp_q = np.array([i for i in range(m.nq) if i not in free_q])
        m.dof_armature[self.clamp_dofs] = CLAMP_ARMATURE_KG_M2
        roll = sim.morphology.sprawl_angle_rad
        q = m.qpos0.copy()
        q[3:7] = [math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0]
        d = self.data
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        q[2] += clearance_m - self._lowest_foot_z()
        self.q0 = q
        self.clearance_m = clearance_m
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        self.site = {n: m.site(C.marker_site(n)).id for n in ("K", "A", "T")}
        self.theta0 = self._foot_angle()
        g = m.geom(C.hind_foot_geoms("R")[0]).id
        # press depth at which the ankle end of the metatarsus would reach the plate
        self.max_press_m = float(d.site_xpos[self.site["A"], 2] - m.geom_size[g][0] - clearance_m)

    def _lowest_foot_z(self) -> float:
        m, d = self.model, self.data
        z = np.inf
        for g in self.foot_geoms:
            axis_z = d.geom_xmat[g].reshape(3, 3)[2, 2]
            z = min(z, d.geom_xpos[g][2] - m.geom_size[g][1] * abs(axis_z) - m.geom_size[g][0])
        return float(z)

    def _foot_angle(self) -> float:
        p = self.data.site_xpos
        u = p[self.site["K"]] - p[self.site["A"]]
        v = p[self.site["T"]] - p[self.site["A"]]
        return float(math.acos(np.clip(np.dot(u, v) / np.linalg.norm(u) / np.linalg.norm(v), -1, 1)))

    def _contact_load(self):
        """(torque about the ankle axis Nm, vertical force N) of the plate on the foot."""
        m, d = self.model, self.data
        pa = d.site_xpos[self.site["A"]]
        axis = d.xaxis[self.ankle_joint]
        f6 = np.zeros(6)
        tau = fz = 0.0
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 not in self.foot_geoms and c.geom2 not in self.foot_geoms:
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            f = c.frame.reshape(3, 3).T @ f6[:3]      # on geom2, world frame
            if c.geom1 in self.foot_geoms:
                f = -f
            tau += float(np.dot(np.cross(c.pos - pa, f), axis))
            fz += float(f[2])
        return tau, fz

    def press(self, press_depth_m: float, speed_m_per_s: float) -> dict:
        """One load-unload trial; returns the time series (arrays, SI). The limb moves down by
        clearance + depth and back along a raised cosine (a hand-driven press: no velocity step,
        so no impact when the toes meet the plate), ``speed_m_per_s`` the mean speed each way."""
        sim, m, d = self.sim, self.model, self.data
        sim.reset_state(self.q0, np.zeros(m.nv))
        travel = self.clearance_m + press_depth_m
        t_turn = travel / speed_m_per_s
        omega = math.pi / t_turn                      # rad/s, one full cosine down and up
        dt = float(sim.params[0]["timestep_s"])
        n = int(math.ceil(2 * t_turn / dt)) + 1
        z0 = self.q0[2]
        cols = {k: np.empty(n) for k in ("t_s", "lift_m", "torque_Nm", "F_z_N", "dtheta_rad",
                                          "tendon_stretch_m", "tendon_tension_N")}
        for k in range(n):
            t = k * dt
            d.qpos[self.clamp_q] = self.q0[self.clamp_q]
            lift = -0.5 * travel * (1.0 - math.cos(omega * t))
            d.qpos[2] = z0 + lift
            d.qvel[self.clamp_dofs] = 0.0
            d.qvel[2] = -0.5 * travel * omega * math.sin(omega * t)
            sim.substep()
            tau, fz = self._contact_load()
            x = float(sim.tendon_stretch_m()[0])
            cols["t_s"][k] = t
            cols["lift_m"][k] = lift
            cols["torque_Nm"][k] = tau
            cols["F_z_N"][k] = fz
            cols["dtheta_rad"][k] = self.theta0 - self._foot_angle()
            cols["tendon_stretch_m"][k] = x
            # elastic part + the slider (loss) force the substep just applied
            cols["tendon_tension_N"][k] = sim.tendon_tension_N()[0]
        return cols
