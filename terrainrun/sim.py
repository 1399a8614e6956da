"""The lizard simulation: MuJoCo model + granular force law + tendon loss, stepped per substep,
with exact per-substep energy bookkeeping. The Gymnasium env and the validation experiments
both use this class, so they run the same physics.

Each substep: ``mj_step1`` (positions, velocities), then the force law and the tendon loss are
evaluated on the fresh kinematics and written to ``xfrc_applied`` / ``qfrc_applied``, then
``mj_step2`` (actuation, constraints, integration). Power terms are evaluated on the state at
the start of the substep (the one the forces were computed from) and integrated with dt.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from terrainrun.model import constants as C
from terrainrun.model.builder import (
    STRUT_MAX_FORCE_N,
    STRUT_MAX_SPEED_M_PER_S,
    STRUT_TIME_CONSTANT_S,
    LizardSpec,
    build_lizard,
    compile_lizard,
)
from terrainrun.model.morphology import Morphology
from terrainrun.physics import granular as G
from terrainrun.physics import kernels as K
from terrainrun.physics import tendon as T


class WorkLedger:
    """Energy flows (J) accumulated since the last ``reset``; positive = work done on the lizard.

    Stored in a few flat arrays so the compiled kernels can accumulate into them in place.
    """

    def __init__(self, n_muscles: int):
        # per muscle: MuJoCo's servos (model actuator order), then the two struts (R, L)
        self.actuator_positive_J = np.zeros(n_muscles)
        self.actuator_negative_J = np.zeros(n_muscles)
        self.tendon = np.zeros(4)        # [slider loss, elastic, positive R, positive L]
        self.substrate = np.zeros(3)     # [granular bed total, hind foot R, hind foot L]
        self.generalized = np.zeros(2)   # [rigid contacts + joint limits, passive joint damping]

    def reset(self) -> None:
        for arr in (self.actuator_positive_J, self.actuator_negative_J, self.tendon,
                    self.substrate, self.generalized):
            arr[:] = 0.0

    tendon_loss_J = property(lambda self: float(self.tendon[0]), doc="hysteretic tendon loss (<= 0)")
    tendon_elastic_J = property(lambda self: float(self.tendon[1]), doc="work of the tendon springs")
    tendon_positive_J = property(lambda self: self.tendon[2:4], doc="positive work of each tendon (recoil)")
    substrate_J = property(lambda self: float(self.substrate[0]), doc="work of the granular bed (<= 0)")
    hind_substrate_J = property(lambda self: self.substrate[1:3], doc="bed work on each hind foot")
    contact_J = property(lambda self: float(self.generalized[0]), doc="work of rigid contacts and limits")
    damping_J = property(lambda self: float(self.generalized[1]), doc="passive joint damping work")

    def snapshot(self) -> dict:
        return {"actuator_positive_J": self.actuator_positive_J.copy(),
                "actuator_negative_J": self.actuator_negative_J.copy(),
                "substrate_J": self.substrate_J, "contact_J": self.contact_J,
                "tendon_elastic_J": self.tendon_elastic_J, "tendon_loss_J": self.tendon_loss_J,
                "damping_J": self.damping_J, "hind_substrate_J": self.hind_substrate_J.copy(),
                "tendon_positive_J": self.tendon_positive_J.copy()}


@dataclass
class GranularParams:
    alpha_N_per_m3: float = G.ALPHA_GLASS_BEADS_N_PER_M3
    horizontal: bool = True            # RFT horizontal component
    surface_z_m: float = 0.0
    bed_x_min_m: float = -math.inf     # the bed's extent along the track, m (transition terrain)
    bed_x_max_m: float = math.inf
    model: str = "paper"               # "paper" (Eqn 1 vertical) or "rft" (RFT alpha_z vertical); see granular.py


class LizardSim:
    """One lizard on one terrain. ``terrain`` is "solid" or "granular"."""

    def __init__(self, morphology: Morphology | None = None, terrain: str = "solid",
                 timestep_s: float = 5e-4, granular: GranularParams | None = None,
                 tendon_loss: bool = True, backend: str = "numba", transition_x_m: float = 0.5,
                 transition_order: str = "solid_to_granular", model_edit=None):
        self.morphology = morphology or Morphology()
        self.terrain = terrain
        self.granular = granular or GranularParams()
        self.tendon_loss = tendon_loss
        if backend not in ("numba", "numpy"):
            raise ValueError(f"backend has value {backend!r}; allowed: 'numba', 'numpy'")
        self.backend = backend
        self.spec: LizardSpec = build_lizard(self.morphology, terrain, timestep_s,
                                             transition_x_m=transition_x_m, transition_order=transition_order)
        if terrain == "transition":    # the bed covers only its part of the track
            lo, hi = self.spec.bed_x_range_m
            self.granular = dataclasses.replace(self.granular, bed_x_min_m=lo, bed_x_max_m=hi)
        self.model = compile_lizard(self.spec, model_edit)   # model_edit: see compile_lizard
        self.data = mujoco.MjData(self.model)
        self.dt = float(self.model.opt.timestep)
        m = self.model
        self.trunk_id = m.body(C.TRUNK_BODY).id
        # granular elements (all body parts); foot elements flagged for per-foot bookkeeping
        els = self.spec.elements
        self.el_body = np.array([m.body(e.body).id for e in els])
        self.el_pos = np.array([e.pos_local_m for e in els])
        self.el_normal = np.array([e.normal_local for e in els])
        self.el_area = np.array([e.area_m2 for e in els])
        self.el_names = [e.name for e in els]
        self.el_hind_side = np.array([0 if e.name.startswith("hindfoot_R") else
                                      1 if e.name.startswith("hindfoot_L") else -1 for e in els])
        self.el_fore_side = np.array([0 if e.name == "forefoot_R" else 1 if e.name == "forefoot_L" else -1
                                      for e in els])
        self.el_root_com_body = m.body_rootid[self.el_body]
        if self.granular.model not in G.GRANULAR_MODELS:
            raise ValueError(f"granular model has value {self.granular.model!r}; allowed: {G.GRANULAR_MODELS}")
        self.frontier = np.zeros(len(els))          # m, deepest depth since entering the bed
        self.coef_z = np.zeros(len(els))            # RFT vertical coefficient at the last yield (model "rft")
        self.anchor = np.full((len(els), 2), np.nan)  # m, horizontal frictional anchors
        self.el_force = np.zeros((len(els), 3))       # N, bed force on each element (last substep)
        self._pend_el_force = np.zeros((len(els), 3))  # N, force whose 2nd half-step work is pending
        self.el_world_pos = np.zeros((len(els), 3))
        # tendons: the hysteretic loss is applied through the fixed tendon's joint coefficients
        self.tendon_ids = np.array([m.tendon(C.tendon(s)).id for s in C.SIDES])
        self.tendon_dofs = []
        self.tendon_coefs = []
        for s in C.SIDES:
            dofs, coefs = [], []
            for jn, rad in zip(C.TENDON_JOINTS, self.morphology.joint_radii_m.values()):
                dofs.append(m.jnt_dofadr[m.joint(C.joint(jn, s)).id])
                coefs.append(rad)
            self.tendon_dofs.append(dofs)
            self.tendon_coefs.append(coefs)
        self.tendon_dofs = np.array(self.tendon_dofs, dtype=np.int64)     # (2, 4)
        self.tendon_coefs = np.array(self.tendon_coefs, dtype=np.float64)  # (2, 4), m
        # elastic spring constant, N/m: with the slider the loading branch is the morphology's k
        # (the paper's T_max / dl_max); without it the spring alone is k
        self.k_tendon = (float(m.tendon_stiffness[self.tendon_ids[0]]) if tendon_loss
                         else self.morphology.tendon_stiffness_N_per_m)
        m.tendon_stiffness[self.tendon_ids] = self.k_tendon
        self.resilience = self.morphology.hind_limb_resilience
        self.eta = T.eta_for_resilience(self.resilience)
        self.slider_anchor = np.zeros(2)             # m, tendon slider state
        # the muscle struts in series with the tendons (builder.STRUT_TIME_CONSTANT_S)
        self.tendon_qpos = np.array([[m.jnt_qposadr[m.joint(C.joint(jn, s)).id] for jn in C.TENDON_JOINTS]
                                     for s in C.SIDES], dtype=np.int64)     # (2, 4)
        self.strut_gain = T.strut_filter_gain(self.dt, STRUT_TIME_CONSTANT_S)
        self.strut_max_force_N = STRUT_MAX_FORCE_N
        self.strut_max_step_m = STRUT_MAX_SPEED_M_PER_S * self.dt
        self.strut_slack_m = np.zeros(2)     # m, tendon slack length set by the strut (R, L)
        self.strut_target_m = np.zeros(2)    # m, the strut's commanded slack length
        self.ledger = WorkLedger(m.nu + len(C.STRUTS))
        self.hind_foot_geoms = [set(m.geom(g).id for g in C.hind_foot_geoms(s)) for s in C.SIDES]
        self._geom_hind_side = np.full(m.ngeom, -1, dtype=int)   # geom id -> hind foot 0 (R), 1 (L)
        self._geom_fore_side = np.full(m.ngeom, -1, dtype=int)   # geom id -> fore foot 0 (R), 1 (L)
        for s, side in enumerate(C.SIDES):
            self._geom_hind_side[list(self.hind_foot_geoms[s])] = s
            self._geom_fore_side[[m.geom(g).id for g in C.fore_foot_geoms(side)]] = s
        self.floor_ids = {m.geom(C.FLOOR_GEOM).id}
        if terrain != "solid":
            self.floor_ids.add(m.geom(C.BED_BOTTOM_GEOM).id)
        # joint actuators (gear 1): dof index and velocity gain, for the work bookkeeping
        if not np.all(m.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT):
            raise ValueError("every actuator must drive a joint")
        self.act_dof = m.jnt_dofadr[m.actuator_trnid[:, 0]]
        self.act_kv = -m.actuator_biasprm[:, 2].copy()
        # force limits (N m): a clamped servo's force has no implicit damping term (actuator_work)
        self._act_fmax = m.actuator_forcerange[:, 1] * (1 - 1e-9)
        # per side: the swing-only servos (ankle, MP, PP) and their gains (kp, kv)
        self._swing_servo_ids = [np.array([m.actuator(C.actuator(j, s)).id for j in C.SWING_SERVOS])
                                 for s in C.SIDES]
        self._swing_servo_gains = [(m.actuator_gainprm[ids, 0].copy(), -m.actuator_biasprm[ids, 2].copy())
                                   for ids in self._swing_servo_ids]
        self._prev_f_loss = np.zeros(2)
        self._prev_e_el = np.zeros(2)
        self.is_granular = terrain in ("granular", "transition")   # the bed's force law runs
        self._el_force_buf = np.zeros((len(els), 3))
        self._el_force_obs = np.zeros((len(els), 3))
        self._nrm_tmp = np.zeros((len(els), 3))
        self._vel_tmp = np.zeros((len(els), 3))
        self.el_world_pos = np.zeros((len(els), 3))
        self._bind_views()

    def reset_state(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Set the state, clear all internal memories (grain holes, anchors, slider) and the ledger."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        mujoco.mj_forward(self.model, d)
        self.frontier[:] = 0.0
        self.coef_z[:] = 0.0
        self.anchor[:] = np.nan
        self.slider_anchor = np.zeros(2)
        # dl = 0 in the starting pose: the strut holds the tendon just taut (Appendix)
        self.strut_slack_m = self.tendon_path_m()
        self.strut_target_m = self.strut_slack_m.copy()
        self.model.tendon_lengthspring[self.tendon_ids, 1] = self.strut_slack_m
        mujoco.mj_forward(self.model, d)
        self.el_force = np.zeros_like(self.el_force)
        self._pend_el_force = np.zeros_like(self.el_force)
        self._el_force_buf = np.zeros_like(self.el_force)
        self._prev_f_loss = np.zeros(2)
        self._prev_e_el = T.tendon_elastic_energy_J(self.tendon_stretch_m(), self.k_tendon)
        self.ledger.reset()

    def tendon_path_m(self) -> np.ndarray:
        """Path length sum_i r_i theta_i of each foot tendon (R, L) at the current qpos, m."""
        q = self.data.qpos
        return np.einsum("sj,sj->s", self.tendon_coefs, q[self.tendon_qpos])

    def set_swing_servos(self, loaded) -> None:
        """Switch each hind foot's swing servos (ankle, MP, PP; R, L) off while ``loaded`` and on
        in swing: they must not act in parallel with the tendon in stance. Their gains and the
        work bookkeeping's implicit-damping term follow."""
        m = self.model
        for s, on in enumerate(np.logical_not(np.asarray(loaded, bool))):
            ids, (kp, kv) = self._swing_servo_ids[s], self._swing_servo_gains[s]
            m.actuator_gainprm[ids, 0] = kp * on
            m.actuator_biasprm[ids, 1] = -kp * on
            m.actuator_biasprm[ids, 2] = -kv * on
            self.act_kv[ids] = kv * on

    def set_strut_command(self, angle_rad) -> None:
        """Command the struts (R, L) by the ankle angle (rad) at which each tendon becomes taut
        with straight toes and the knee at 0: slack length r_A * angle (m)."""
        self.strut_target_m[:] = self.morphology.ankle_radius_m * np.asarray(angle_rad, float)

    # ------------------------------------------------------------------ kinematics
    def element_kinematics(self):
        """World position (n,3), normal (n,3) and velocity (n,3) of every granular element."""
        if self.backend == "numba":
            v, n = self._v, len(self.el_body)
            pos, nrm, vel = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
            K.element_state(v["xpos"], v["xmat"], v["cvel"], v["subtree_com"], self._el_body64,
                            self._el_root64, self.el_pos, self.el_normal, pos, nrm, vel)
            return pos, nrm, vel
        d = self.data
        R = d.xmat[self.el_body].reshape(-1, 3, 3)
        pos = d.xpos[self.el_body] + np.einsum("nij,nj->ni", R, self.el_pos)
        nrm = np.einsum("nij,nj->ni", R, self.el_normal)
        cvel = d.cvel[self.el_body]         # [omega, v at subtree_com of the root body]
        lever = pos - d.subtree_com[self.el_root_com_body]
        vel = cvel[:, 3:] + np.cross(cvel[:, :3], lever)
        return pos, nrm, vel

    # ------------------------------------------------------------------ stepping
    def substep(self) -> None:
        """One physics step with the bed and tendon-loss forces, and exact work bookkeeping."""
        if self.backend == "numba":
            self.control_step(1)        # the compiled kernel, one substep
        else:
            self._substep_numpy()

    def _bind_views(self) -> None:
        """Cache numpy views of MjData arrays (each attribute access makes a new array object)."""
        d = self.data
        self._v = dict(qpos=d.qpos, qvel=d.qvel, xpos=d.xpos, xmat=d.xmat, xipos=d.xipos, cvel=d.cvel,
                       subtree_com=d.subtree_com, xfrc=d.xfrc_applied, qfrc_applied=d.qfrc_applied,
                       ten_length=d.ten_length, ten_velocity=d.ten_velocity,
                       actuator_force=d.actuator_force, qfrc_constraint=d.qfrc_constraint,
                       qfrc_damper=d.qfrc_damper)
        self._v0 = np.zeros(self.model.nv)
        self._el_side = self.el_hind_side.astype(np.int64)
        self._el_body64 = self.el_body.astype(np.int64)
        self._el_root64 = self.el_root_com_body.astype(np.int64)
        self._tendon_ids64 = self.tendon_ids.astype(np.int64)
        self._act_dof64 = self.act_dof.astype(np.int64)

    def control_step(self, nsub: int, settle: bool = False) -> int:
        """``nsub`` substeps; with the numba backend all of them run in one compiled call.
        With ``settle`` the derived quantities (kinematics, CoM, tendon, energy) are brought to
        the final state and the ledger is settled (``settle()``), inside the same call.
        Returns the number of substeps run (fewer if the state became non-finite)."""
        if self.backend != "numba":
            for _ in range(nsub):
                self._substep_numpy()
            if settle:
                self.refresh_derived()
                self.settle()
            return nsub
        m, d, led, v = self.model, self.data, self.ledger, self._v
        gp = self.granular
        done, swapped = K.fused_control_step(
            m._address, d._address, nsub, self.dt, self.is_granular, self.tendon_loss,
            v["qvel"], v["xpos"], v["xmat"], v["xipos"], v["cvel"], v["subtree_com"], v["xfrc"],
            v["qfrc_applied"], v["ten_length"], v["ten_velocity"], v["actuator_force"],
            v["qfrc_constraint"], v["qfrc_damper"], m.dof_damping, self._tendon_ids64,
            self.tendon_dofs, self.tendon_coefs, self.k_tendon, self.eta, T.SLIDER_STIFFNESS_RATIO,
            v["qpos"], self.tendon_qpos, m.tendon_lengthspring, self.strut_slack_m,
            self.strut_target_m, self.strut_gain, self.strut_max_step_m, self.strut_max_force_N,
            self._act_dof64, self.act_kv, self._act_fmax, self._el_body64, self._el_root64, self.el_pos,
            self.el_normal, self.el_area, self._el_side, gp.alpha_N_per_m3, gp.surface_z_m,
            gp.bed_x_min_m, gp.bed_x_max_m, gp.horizontal, gp.model == "rft", self.coef_z, self.slider_anchor,
            self._prev_f_loss, self._prev_e_el, self.frontier,
            self.anchor, self._pend_el_force, self._el_force_buf, led.tendon, led.substrate,
            led.generalized, led.actuator_positive_J, led.actuator_negative_J, self._v0,
            settle and True, self.el_world_pos, self._el_force_obs, self._nrm_tmp, self._vel_tmp)
        if swapped:
            self._pend_el_force, self._el_force_buf = self._el_force_buf, self._pend_el_force
        if settle and done == nsub:
            self.el_force = self._el_force_obs.copy()
        else:
            self.el_force = self._pend_el_force
        return done

    def refresh_derived(self) -> None:
        """Positions/velocity-derived quantities at the current qpos/qvel (no collision)."""
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_subtreeVel(m, d)
        mujoco.mj_tendon(m, d)
        mujoco.mj_energyPos(m, d)
        mujoco.mj_energyVel(m, d)

    def _substep_numpy(self) -> None:
        """One physics step with the bed and tendon-loss forces, and exact work bookkeeping.

        Work of a force over a step of the semi-implicit integrator is F . v_mid dt with
        v_mid the mean of the velocities before and after the step; for the servo and joint
        damping, which MuJoCo integrates implicitly, the effective force F0 - kv (v1 - v0) is
        used. Python-applied forces (bed, tendon slider) are constant over the step; their
        power is F . (v(t_k) + v(t_k+1)) / 2, the second half booked at the next substep.
        """
        m, d, led = self.model, self.data, self.ledger
        self._strut_numpy()
        mujoco.mj_step1(m, d)
        dt = self.dt
        half = 0.5 * dt
        v0 = d.qvel.copy()
        d.qfrc_applied[:] = 0.0
        x = self.tendon_stretch_m()
        xd = d.ten_velocity[self.tendon_ids]
        # tendon: elastic (MuJoCo's spring) and the hysteretic slider (applied here)
        if self.tendon_loss:
            f_loss, self.slider_anchor = T.slider_force_N(x, self.slider_anchor, self.k_tendon, self.eta)
            for i in range(2):
                if f_loss[i] != 0.0:
                    d.qfrc_applied[self.tendon_dofs[i]] -= self.tendon_coefs[i] * f_loss[i]
        else:
            f_loss = np.zeros(2)
        # work over the previous substep: slider F (v_prev + v_now)/2 (half booked last time),
        # elastic spring exactly -(E(x_now) - E(x_prev)) per tendon
        w_loss = -half * (self._prev_f_loss + f_loss) * xd
        e_el = T.tendon_elastic_energy_J(x, self.k_tendon)
        w_el = self._prev_e_el - e_el
        led.tendon[0] += float(w_loss.sum())
        led.tendon[1] += float(w_el.sum())
        led.tendon[2:4] += np.maximum(w_el + w_loss, 0.0)
        self._prev_f_loss, self._prev_e_el = f_loss, e_el
        # granular bed
        if self.is_granular:
            pos, nrm, vel = self.element_kinematics()
            gp = self.granular
            p_prev = np.einsum("ij,ij->i", self._pend_el_force, vel)  # previous force, current velocity
            force, self.frontier, self.anchor, self.coef_z = G.granular_forces(
                pos, nrm, vel, self.el_area, gp.alpha_N_per_m3, self.frontier, self.anchor,
                surface_z_m=gp.surface_z_m, bed_x_range_m=(gp.bed_x_min_m, gp.bed_x_max_m),
                horizontal=gp.horizontal, model=gp.model, coef_z=self.coef_z)
            p_now = np.einsum("ij,ij->i", force, vel)
            p_el = half * (p_prev + p_now)
            led.substrate[0] += float(p_el.sum())
            led.substrate[1] += float(p_el[self.el_hind_side == 0].sum())
            led.substrate[2] += float(p_el[self.el_hind_side == 1].sum())
            self.el_force = force
            self._pend_el_force = force
            self.el_world_pos = pos
            xfrc = d.xfrc_applied
            xfrc[:] = 0.0
            torque = np.cross(pos - d.xipos[self.el_body], force)
            np.add.at(xfrc[:, :3], self.el_body, force)
            np.add.at(xfrc[:, 3:], self.el_body, torque)
        mujoco.mj_step2(m, d)
        v1 = d.qvel
        v_mid = 0.5 * (v0 + v1)
        dv_act = v1[self.act_dof] - v0[self.act_dof]
        # MuJoCo integrates a servo's damping implicitly, except while its force is clamped
        kv = np.where(np.abs(d.actuator_force) < self._act_fmax, self.act_kv, 0.0)
        f_act = d.actuator_force - kv * dv_act
        p_act = f_act * v_mid[self.act_dof] * dt
        led.actuator_positive_J[:m.nu] += np.maximum(p_act, 0.0)
        led.actuator_negative_J[:m.nu] += np.minimum(p_act, 0.0)
        led.generalized[0] += float(np.dot(d.qfrc_constraint, v_mid)) * dt
        led.generalized[1] += float(np.dot(d.qfrc_damper - m.dof_damping * (v1 - v0), v_mid)) * dt

    def _strut_numpy(self) -> None:
        """The struts' slack-length step and its work (as ``kernels.strut_substep``)."""
        led = self.ledger
        s1, w_strut, d_el, loss = T.strut_slack_step(self.tendon_path_m(), self.strut_slack_m,
                                                     self.strut_target_m, self.strut_gain,
                                                     self.k_tendon, self._prev_f_loss,
                                                     self.strut_max_force_N, self.strut_max_step_m)
        first = self.model.nu
        moved = s1 != self.strut_slack_m
        led.actuator_positive_J[first:] += np.where(moved, np.maximum(w_strut, 0.0), 0.0)
        led.actuator_negative_J[first:] += np.where(moved, np.minimum(w_strut, 0.0), 0.0)
        led.tendon[0] += float(np.where(moved, loss, 0.0).sum())
        self._prev_e_el = self._prev_e_el + np.where(moved, d_el, 0.0)
        self.strut_slack_m[:] = s1
        self.model.tendon_lengthspring[self.tendon_ids, 1] = s1

    def settle(self) -> None:
        """Book the pending second half-step of work with the current state, so that the ledger
        is exact at this instant (call after positions/velocities are brought up to date,
        e.g. at the end of a control step). Idempotent until the next substep."""
        d, led, half = self.data, self.ledger, 0.5 * self.dt
        x = self.tendon_stretch_m()
        xd = np.array([np.dot(self.tendon_coefs[i], d.qvel[self.tendon_dofs[i]]) for i in range(2)])
        w_loss = -half * self._prev_f_loss * xd
        e_el = T.tendon_elastic_energy_J(x, self.k_tendon)
        w_el = self._prev_e_el - e_el
        led.tendon[0] += float(w_loss.sum())
        led.tendon[1] += float(w_el.sum())
        led.tendon[2:4] += np.maximum(w_el + w_loss, 0.0)
        self._prev_f_loss = np.zeros(2)
        self._prev_e_el = e_el
        pos, _, vel = self.element_kinematics()
        self.el_world_pos = pos                       # current element positions (observations)
        if self.is_granular and np.any(self._pend_el_force):
            p_el = half * np.einsum("ij,ij->i", self._pend_el_force, vel)
            led.substrate[0] += float(p_el.sum())
            led.substrate[1] += float(p_el[self.el_hind_side == 0].sum())
            led.substrate[2] += float(p_el[self.el_hind_side == 1].sum())
            self._pend_el_force = np.zeros_like(self._pend_el_force)

    # ------------------------------------------------------------------ observables
    def mechanical_energy_J(self) -> float:
        """Kinetic + gravitational + spring potential energy of the whole model (MuJoCo's)."""
        mujoco.mj_energyPos(self.model, self.data)
        mujoco.mj_energyVel(self.model, self.data)
        return float(self.data.energy[0] + self.data.energy[1])

    def tendon_stretch_m(self) -> np.ndarray:
        """Stretch of each foot tendon (R, L) beyond the slack length its strut sets, m
        (negative while slack), from the last computed ``ten_length``."""
        return self.data.ten_length[self.tendon_ids] - self.strut_slack_m

    def tendon_tension_N(self) -> np.ndarray:
        """Tension of each foot tendon (R, L), N: the spring's k_el dl+ plus the slider force the
        last substep applied (zero when slack)."""
        x = np.maximum(self.tendon_stretch_m(), 0.0)
        return self.k_tendon * x + self._prev_f_loss

    def tendon_energy_J(self) -> np.ndarray:
        return T.tendon_elastic_energy_J(self.tendon_stretch_m(), self.k_tendon)

    def com(self) -> np.ndarray:
        return self.data.subtree_com[self.trunk_id].copy()

    def hind_foot_forces_N(self) -> np.ndarray:
        """Vertical ground force (N) on each hind foot (R, L): contact on solid, bed on granular."""
        return self._foot_forces_N(self._geom_hind_side, self.el_hind_side)

    def fore_foot_forces_N(self) -> np.ndarray:
        """Vertical ground force (N) on each fore foot (R, L): contact on solid, bed on granular."""
        return self._foot_forces_N(self._geom_fore_side, self.el_fore_side)

    def _foot_forces_N(self, geom_side: np.ndarray, el_side: np.ndarray) -> np.ndarray:
        """Sum of vertical forces on the geoms (solid) or elements (granular) of each side."""
        out = np.zeros(2)
        if self.is_granular:
            for s in (0, 1):
                out[s] = self.el_force[el_side == s, 2].sum()
            if self.terrain == "granular":
                return out
        m, d = self.model, self.data
        n = d.ncon
        if n == 0:
            return out
        geoms = d.contact.geom[:n]                   # (n, 2); the floor is always one of them
        side = geom_side[geoms].max(axis=1)
        f6 = np.zeros(6)
        for i in np.nonzero(side >= 0)[0]:
            mujoco.mj_contactForce(m, d, int(i), f6)
            out[side[i]] += abs(f6[0] * d.contact.frame[i, 2])   # normal force, vertical part
        return out



def standing_qpos(sim: LizardSim, clearance_m: float = 0.0005) -> np.ndarray:
    """The reference pose (all joints 0), root lifted so the lowest foot point clears the
    surface by ``clearance_m`` (solid floor or granular free surface, both at z = 0)."""
    m = sim.model
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_kinematics(m, d)
    lowest = np.inf
    for g in range(m.ngeom):
        if m.geom_bodyid[g] == 0:
            continue
        r = m.geom_size[g][0]
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
            half = m.geom_size[g][1]
            axis = d.geom_xmat[g].reshape(3, 3)[:, 2]
            z = min(d.geom_xpos[g][2] + half * axis[2], d.geom_xpos[g][2] - half * axis[2]) - r
        else:
            z = d.geom_xpos[g][2] - m.geom_rbound[g]
        lowest = min(lowest, z)
    qpos = m.qpos0.copy()
    qpos[2] += clearance_m - lowest
    return qpos
