"""The lizard simulation: MuJoCo model + granular force law + tendon loss, stepped per substep,
with exact per-substep energy bookkeeping. The Gymnasium env and the validation experiments
both use this class, so they run the same physics.

Each substep: the struts move the tendons' slack lengths, ``mj_step1`` (positions, velocities),
then the force law and the tendon loss are evaluated on the fresh kinematics and written to
``xfrc_applied`` / ``qfrc_applied``, then ``mj_step2`` (actuation, constraints, integration).
Power terms are evaluated on the state at the start of the substep (the one the forces were
computed from) and integrated with dt.

The state the substeps need lives in a few preallocated arrays (``physics.state``): the compiled
step (``physics.step.control_step``) takes those, and the attributes below are views of them.
``backend="numpy"`` steps with the pure NumPy reference laws instead (``_substep_numpy``).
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
from terrainrun.physics import state as S
from terrainrun.physics import step as STEP
from terrainrun.physics import tendon as T
from terrainrun.physics.state import InPlace, Param, WorkLedger

__all__ = ["GranularParams", "LizardSim", "WorkLedger", "standing_qpos"]


@dataclass
class GranularParams:
    alpha_N_per_m3: float = G.ALPHA_GLASS_BEADS_N_PER_M3
    horizontal: bool = True            # RFT horizontal component
    surface_z_m: float = 0.0
    bed_x_min_m: float = -math.inf     # the bed's extent along the track, m (transition terrain)
    bed_x_max_m: float = math.inf
    model: str = "paper"               # "paper" (Eqn 1 vertical) or "rft" (RFT alpha_z vertical); see granular.py


def _cols(start: int, n: int = 1):
    """Index of ``n`` columns from ``start`` of a (rows, columns) state group (1 column: a vector)."""
    return (slice(None), start) if n == 1 else (slice(None), slice(start, start + n))


class LizardSim:
    """One lizard on one terrain. ``terrain`` is "solid", "granular" or "transition"."""

    # views of the state groups (assigning one fills the group in place)
    frontier = InPlace("elements", _cols(S.EL_FRONTIER), "m, deepest depth of each element since entering the bed")
    coef_z = InPlace("elements", _cols(S.EL_COEF_Z), "RFT vertical coefficient at each element's last yield")
    anchor = InPlace("elements", _cols(S.EL_ANCHOR, 2), "m, horizontal frictional anchors (NaN: none)")
    _pend_el_force = InPlace("elements", _cols(S.EL_PENDING, 3), "N, bed force whose 2nd half-step work is pending")
    el_pos = InPlace("elements", _cols(S.EL_POS, 3), "m, element centres in their body frames")
    el_normal = InPlace("elements", _cols(S.EL_NORMAL, 3), "element unit normals in their body frames")
    el_area = InPlace("elements", _cols(S.EL_AREA), "m^2, element areas")
    tendon_coefs = InPlace("tendons", _cols(S.TN_COEF, 4), "m, moment arms of the tendon joints (R, L rows)")
    strut_slack_m = InPlace("tendons", _cols(S.TN_SLACK), "m, tendon slack length set by the strut (R, L)")
    strut_target_m = InPlace("tendons", _cols(S.TN_TARGET), "m, the strut's commanded slack length")
    slider_anchor = InPlace("tendons", _cols(S.TN_SLIDER_ANCHOR), "m, tendon slider anchors")
    _prev_f_loss = InPlace("tendons", _cols(S.TN_PREV_F_LOSS), "N, slider force of the last substep")
    _prev_e_el = InPlace("tendons", _cols(S.TN_PREV_E_EL), "J, elastic energy at the last booking")
    act_kv = InPlace("actuators", _cols(S.ACT_KV), "servo velocity gains for the work bookkeeping")
    # scalars of the laws (the params group)
    dt = Param(S.P_DT, float, "s, physics timestep")
    k_tendon = Param(S.P_K_TENDON, float, "N/m, the tendon spring's constant")
    eta = Param(S.P_ETA, float, "the tendon slider's bound (dimensionless)")
    strut_gain = Param(S.P_STRUT_GAIN, float, "the strut's first-order step gain")
    strut_max_step_m = Param(S.P_STRUT_MAX_STEP, float, "m, the strut's largest change per substep")
    strut_max_force_N = Param(S.P_STRUT_F_MAX, float, "N, the strut's strength")
    is_granular = Param(S.P_GRANULAR, bool, "the bed's force law runs (granular or transition)")
    tendon_loss = Param(S.P_TENDON_LOSS, bool, "the tendon's hysteretic slider acts")

    def __init__(self, morphology: Morphology | None = None, terrain: str = "solid",
                 timestep_s: float = 5e-4, granular: GranularParams | None = None,
                 tendon_loss: bool = True, backend: str = "numba", transition_x_m: float = 0.5,
                 transition_order: str = "solid_to_granular", model_edit=None):
        self.morphology = morphology or Morphology()
        self.terrain = terrain
        self.granular = granular or GranularParams()
        self.params = np.zeros(S.P_N)
        self.tendon_loss = tendon_loss
        if backend not in ("numba", "numpy"):
            raise ValueError(f"backend has value {backend!r}; allowed: 'numba', 'numpy'")
        if self.granular.model not in G.GRANULAR_MODELS:
            raise ValueError(f"granular model has value {self.granular.model!r}; allowed: {G.GRANULAR_MODELS}")
        self.backend = backend
        self.spec: LizardSpec = build_lizard(self.morphology, terrain, timestep_s,
                                             transition_x_m=transition_x_m, transition_order=transition_order)
        if terrain == "transition":    # the bed covers only its part of the track
            lo, hi = self.spec.bed_x_range_m
            self.granular = dataclasses.replace(self.granular, bed_x_min_m=lo, bed_x_max_m=hi)
        self.model = compile_lizard(self.spec, model_edit)   # model_edit: see compile_lizard
        self.data = mujoco.MjData(self.model)
        self.dt = float(self.model.opt.timestep)
        self.trunk_id = self.model.body(C.TRUNK_BODY).id
        self.is_granular = terrain in ("granular", "transition")
        self._init_elements()
        self._init_tendons()
        self._init_actuators()
        self._init_foot_geoms()
        self.ledger = WorkLedger(self.model.nu + len(C.STRUTS))
        self._set_bed_params()
        self.mj = S.mj_addresses(self.model, self.data)
        self._v0 = np.zeros(self.model.nv)       # qvel at the start of a substep (scratch)

    # ------------------------------------------------------------------ construction
    def _init_elements(self) -> None:
        """The granular elements (all body parts); foot elements flagged for per-foot bookkeeping."""
        m, els = self.model, self.spec.elements
        self.elements = np.zeros((len(els), S.EL_NCOL))
        self.element_index = np.zeros((len(els), S.ELI_NCOL), dtype=np.int64)
        self.el_pos = np.array([e.pos_local_m for e in els])
        self.el_normal = np.array([e.normal_local for e in els])
        self.el_area = np.array([e.area_m2 for e in els])
        self.anchor = np.nan
        idx = self.element_index
        idx[:, S.ELI_BODY] = [m.body(e.body).id for e in els]
        idx[:, S.ELI_ROOT] = m.body_rootid[idx[:, S.ELI_BODY]]
        idx[:, S.ELI_HIND_SIDE] = [0 if e.name.startswith("hindfoot_R") else
                                   1 if e.name.startswith("hindfoot_L") else -1 for e in els]
        idx[:, S.ELI_FORE_SIDE] = [0 if e.name == "forefoot_R" else 1 if e.name == "forefoot_L" else -1
                                   for e in els]
        self.el_body = idx[:, S.ELI_BODY]
        self.el_root_com_body = idx[:, S.ELI_ROOT]
        self.el_hind_side = idx[:, S.ELI_HIND_SIDE]
        self.el_fore_side = idx[:, S.ELI_FORE_SIDE]

    def _init_tendons(self) -> None:
        """The foot tendons: the hysteretic loss is applied through the fixed tendon's joint
        coefficients; the muscle struts in series set their slack lengths."""
        m = self.model
        self.tendons = np.zeros((2, S.TN_NCOL))
        self.tendon_index = np.zeros((2, S.TNI_NCOL), dtype=np.int64)
        for s, side in enumerate(C.SIDES):
            jids = [m.joint(C.joint(jn, side)).id for jn in C.TENDON_JOINTS]
            self.tendon_index[s, S.TNI_ID] = m.tendon(C.tendon(side)).id
            self.tendon_index[s, S.TNI_DOF:S.TNI_DOF + 4] = m.jnt_dofadr[jids]
            self.tendon_index[s, S.TNI_QPOS:S.TNI_QPOS + 4] = m.jnt_qposadr[jids]
        self.tendon_coefs = np.array([list(self.morphology.joint_radii_m.values())] * 2)
        self.tendon_ids = self.tendon_index[:, S.TNI_ID]
        self.tendon_dofs = self.tendon_index[:, S.TNI_DOF:S.TNI_DOF + 4]
        self.tendon_qpos = self.tendon_index[:, S.TNI_QPOS:S.TNI_QPOS + 4]
        # elastic spring constant, N/m: with the slider the loading branch is the morphology's k
        # (the paper's T_max / dl_max); without it the spring alone is k
        self.k_tendon = (float(m.tendon_stiffness[self.tendon_ids[0]]) if self.tendon_loss
                         else self.morphology.tendon_stiffness_N_per_m)
        m.tendon_stiffness[self.tendon_ids] = self.k_tendon
        self.resilience = self.morphology.hind_limb_resilience
        self.eta = T.eta_for_resilience(self.resilience)
        self.strut_gain = T.strut_filter_gain(self.dt, STRUT_TIME_CONSTANT_S)
        self.strut_max_force_N = STRUT_MAX_FORCE_N
        self.strut_max_step_m = STRUT_MAX_SPEED_M_PER_S * self.dt

    def _init_actuators(self) -> None:
        """Joint servos (gear 1): dof, velocity gain and force limit for the work bookkeeping, and
        per side the swing-only servos (ankle, MP, PP) with their gains (kp, kv)."""
        m = self.model
        if not np.all(m.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT):
            raise ValueError("every actuator must drive a joint")
        self.act_dof = m.jnt_dofadr[m.actuator_trnid[:, 0]].astype(np.int64)
        self.actuators = np.zeros((m.nu, S.ACT_NCOL))
        self.act_kv = -m.actuator_biasprm[:, 2]
        # force limits (N m): a clamped servo's force has no implicit damping term (actuator_work)
        self.actuators[:, S.ACT_FMAX] = m.actuator_forcerange[:, 1] * (1 - 1e-9)
        self.swing_servo_ids = np.array([[m.actuator(C.actuator(j, s)).id for j in C.SWING_SERVOS]
                                         for s in C.SIDES], dtype=np.int64)          # (2, 3)
        self.swing_servo_gains = np.stack([m.actuator_gainprm[self.swing_servo_ids, 0],
                                           -m.actuator_biasprm[self.swing_servo_ids, 2]], axis=-1)  # (2, 3, 2)

    def _init_foot_geoms(self) -> None:
        """geom id -> hind / fore foot side (0 R, 1 L, -1 none), for the contact foot forces."""
        m = self.model
        self._geom_hind_side = np.full(m.ngeom, -1, dtype=int)
        self._geom_fore_side = np.full(m.ngeom, -1, dtype=int)
        for s, side in enumerate(C.SIDES):
            self._geom_hind_side[[m.geom(g).id for g in C.hind_foot_geoms(side)]] = s
            self._geom_fore_side[[m.geom(g).id for g in C.fore_foot_geoms(side)]] = s

    def _set_bed_params(self) -> None:
        """The bed law's constants from ``granular`` into the params group."""
        p, gp = self.params, self.granular
        p[S.P_SLIDER_RATIO] = T.SLIDER_STIFFNESS_RATIO
        p[S.P_ALPHA], p[S.P_SURFACE_Z] = gp.alpha_N_per_m3, gp.surface_z_m
        p[S.P_BED_X_MIN], p[S.P_BED_X_MAX] = gp.bed_x_min_m, gp.bed_x_max_m
        p[S.P_HORIZONTAL], p[S.P_RFT] = gp.horizontal, gp.model == "rft"

    # ------------------------------------------------------------------ state
    @property
    def el_force(self) -> np.ndarray:
        """N, bed force on each element at the last substep (a copy)."""
        return self.elements[:, S.EL_FORCE:S.EL_FORCE + 3].copy()

    @el_force.setter
    def el_force(self, value) -> None:
        self.elements[:, S.EL_FORCE:S.EL_FORCE + 3] = value

    @property
    def el_world_pos(self) -> np.ndarray:
        """m, world position of each element at the last refresh (a copy)."""
        return self.elements[:, S.EL_WORLD_POS:S.EL_WORLD_POS + 3].copy()

    @el_world_pos.setter
    def el_world_pos(self, value) -> None:
        self.elements[:, S.EL_WORLD_POS:S.EL_WORLD_POS + 3] = value

    def reset_state(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Set the state, clear all internal memories (grain holes, anchors, slider) and the ledger."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        mujoco.mj_forward(self.model, d)
        self.frontier = 0.0
        self.coef_z = 0.0
        self.anchor = np.nan
        self.slider_anchor = 0.0
        # dl = 0 in the starting pose: the strut holds the tendon just taut (Appendix)
        self.strut_slack_m = self.tendon_path_m()
        self.strut_target_m = self.strut_slack_m
        self.model.tendon_lengthspring[self.tendon_ids, 1] = self.strut_slack_m
        mujoco.mj_forward(self.model, d)
        self.el_force = 0.0
        self._pend_el_force = 0.0
        self._prev_f_loss = 0.0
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
        K.set_swing_servos(self.mj, self.actuators, self.swing_servo_ids, self.swing_servo_gains,
                           np.asarray(loaded, bool))

    def set_strut_command(self, angle_rad) -> None:
        """Command the struts (R, L) by the ankle angle (rad) at which each tendon becomes taut
        with straight toes and the knee at 0: slack length r_A * angle (m)."""
        self.strut_target_m = self.morphology.ankle_radius_m * np.asarray(angle_rad, float)

    # ------------------------------------------------------------------ kinematics
    def element_kinematics(self):
        """World position (n,3), normal (n,3) and velocity (n,3) of every granular element."""
        if self.backend == "numba":
            K.element_state(self.mj, self.elements, self.element_index)
            el = self.elements
            return (el[:, S.EL_WORLD_POS:S.EL_WORLD_POS + 3].copy(), el[:, S.EL_WORLD_NRM:S.EL_WORLD_NRM + 3].copy(),
                    el[:, S.EL_WORLD_VEL:S.EL_WORLD_VEL + 3].copy())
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
            self.control_step(1)        # the compiled step, one substep
        else:
            self._substep_numpy()

    def control_step(self, nsub: int, settle: bool = False) -> int:
        """``nsub`` substeps; with the numba backend all of them run in one compiled call.
        With ``settle`` the step is finished (``finish_step``) inside the same call.
        Returns the number of substeps run (fewer if the state became non-finite)."""
        if self.backend != "numba":
            for _ in range(nsub):
                self._substep_numpy()
            if settle:
                self.finish_step()
            return nsub
        return STEP.control_step(self.mj, nsub, settle, self.elements, self.element_index, self.tendons,
                                 self.tendon_index, self.actuators, self.act_dof, self.ledger.flat,
                                 self.params, self._v0)

    def finish_step(self) -> None:
        """End of a control step: derived quantities at the final state (``refresh_derived``) and
        the ledger settled (``settle``), so that observations and work are exact now."""
        if self.backend == "numba":
            STEP.finish_step(self.mj, self.elements, self.element_index, self.tendons, self.tendon_index,
                             self.ledger.flat, self.params)
        else:
            self.refresh_derived()
            self._settle_numpy()

    def refresh_derived(self) -> None:
        """Positions/velocity-derived quantities at the current qpos/qvel (no collision)."""
        STEP.refresh_derived(self.mj)

    def settle(self) -> None:
        """Book the pending second half-step of work with the current state, so that the ledger
        is exact at this instant (call after positions/velocities are brought up to date,
        e.g. by ``refresh_derived``). Idempotent until the next substep."""
        if self.backend == "numba":
            K.settle_pending_work(self.mj, self.elements, self.element_index, self.tendons,
                                  self.tendon_index, self.ledger.flat, self.params)
        else:
            self._settle_numpy()

    # ------------------------------------------------------------------ the NumPy reference
    def _substep_numpy(self) -> None:
        """One physics step with the bed and tendon-loss forces, and exact work bookkeeping.

        Work of a force over a step of the semi-implicit integrator is F . v_mid dt with
        v_mid the mean of the velocities before and after the step; for the servo and joint
        damping, which MuJoCo integrates implicitly, the effective force F0 - kv (v1 - v0) is
        used. Python-applied forces (bed, tendon slider) are constant over the step; their
        power is F . (v(t_k) + v(t_k+1)) / 2, the second half booked at the next substep.
        """
        m, d = self.model, self.data
        self._strut_numpy()
        mujoco.mj_step1(m, d)
        v0 = d.qvel.copy()
        self._tendon_numpy()
        if self.is_granular:
            self._granular_numpy()
        mujoco.mj_step2(m, d)
        self._work_numpy(v0)

    def _strut_numpy(self) -> None:
        """The struts' slack-length step and its work (as ``kernels.strut_substep``)."""
        led = self.ledger
        slack0 = self.strut_slack_m
        s1, w_strut, d_el, loss = T.strut_slack_step(self.tendon_path_m(), slack0, self.strut_target_m,
                                                     self.strut_gain, self.k_tendon, self._prev_f_loss,
                                                     self.strut_max_force_N, self.strut_max_step_m)
        first = self.model.nu
        moved = s1 != slack0
        led.actuator_positive_J[first:] += np.where(moved, np.maximum(w_strut, 0.0), 0.0)
        led.actuator_negative_J[first:] += np.where(moved, np.minimum(w_strut, 0.0), 0.0)
        led.tendon[0] += float(np.where(moved, loss, 0.0).sum())
        self._prev_e_el = self._prev_e_el + np.where(moved, d_el, 0.0)
        self.strut_slack_m = s1
        self.model.tendon_lengthspring[self.tendon_ids, 1] = s1

    def _tendon_numpy(self) -> None:
        """Tendon: elastic (MuJoCo's spring) and the hysteretic slider (applied here); the work
        over the previous substep: slider F (v_prev + v_now)/2 (half booked last time), elastic
        spring exactly -(E(x_now) - E(x_prev)) per tendon (as ``kernels.tendon_substep``)."""
        d, led, half = self.data, self.ledger, 0.5 * self.dt
        d.qfrc_applied[:] = 0.0
        x = self.tendon_stretch_m()
        xd = d.ten_velocity[self.tendon_ids]
        if self.tendon_loss:
            f_loss, self.slider_anchor = T.slider_force_N(x, self.slider_anchor, self.k_tendon, self.eta)
            for i in range(2):
                if f_loss[i] != 0.0:
                    d.qfrc_applied[self.tendon_dofs[i]] -= self.tendon_coefs[i] * f_loss[i]
        else:
            f_loss = np.zeros(2)
        w_loss = -half * (self._prev_f_loss + f_loss) * xd
        e_el = T.tendon_elastic_energy_J(x, self.k_tendon)
        w_el = self._prev_e_el - e_el
        led.tendon[0] += float(w_loss.sum())
        led.tendon[1] += float(w_el.sum())
        led.tendon[2:4] += np.maximum(w_el + w_loss, 0.0)
        self._prev_f_loss, self._prev_e_el = f_loss, e_el

    def _granular_numpy(self) -> None:
        """Bed forces (``granular.granular_forces``) into ``xfrc_applied`` and their work: the
        previous force with the current velocity (its second half-step) plus the new one's first."""
        d, led, half, gp = self.data, self.ledger, 0.5 * self.dt, self.granular
        pos, nrm, vel = self.element_kinematics()
        p_prev = np.einsum("ij,ij->i", self._pend_el_force, vel)  # previous force, current velocity
        force, self.frontier, self.anchor, self.coef_z = G.granular_forces(
            pos, nrm, vel, self.el_area, gp.alpha_N_per_m3, self.frontier, self.anchor,
            surface_z_m=gp.surface_z_m, bed_x_range_m=(gp.bed_x_min_m, gp.bed_x_max_m),
            horizontal=gp.horizontal, model=gp.model, coef_z=self.coef_z)
        p_el = half * (p_prev + np.einsum("ij,ij->i", force, vel))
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

    def _work_numpy(self, v0: np.ndarray) -> None:
        """Work of the servos, the constraints and joint damping over the step just taken (as
        ``kernels.actuator_work`` and ``kernels.generalized_work``)."""
        m, d, led, dt = self.model, self.data, self.ledger, self.dt
        v1 = d.qvel
        v_mid = 0.5 * (v0 + v1)
        dv_act = v1[self.act_dof] - v0[self.act_dof]
        # MuJoCo integrates a servo's damping implicitly, except while its force is clamped
        kv = np.where(np.abs(d.actuator_force) < self.actuators[:, S.ACT_FMAX], self.act_kv, 0.0)
        f_act = d.actuator_force - kv * dv_act
        p_act = f_act * v_mid[self.act_dof] * dt
        led.actuator_positive_J[:m.nu] += np.maximum(p_act, 0.0)
        led.actuator_negative_J[:m.nu] += np.minimum(p_act, 0.0)
        led.generalized[0] += float(np.dot(d.qfrc_constraint, v_mid)) * dt
        led.generalized[1] += float(np.dot(d.qfrc_damper - m.dof_damping * (v1 - v0), v_mid)) * dt

    def _settle_numpy(self) -> None:
        """The settlement in NumPy (reference of ``kernels.settle_pending_work``)."""
        d, led, half = self.data, self.ledger, 0.5 * self.dt
        x = self.tendon_stretch_m()
        xd = np.array([np.dot(self.tendon_coefs[i], d.qvel[self.tendon_dofs[i]]) for i in range(2)])
        w_loss = -half * self._prev_f_loss * xd
        e_el = T.tendon_elastic_energy_J(x, self.k_tendon)
        w_el = self._prev_e_el - e_el
        led.tendon[0] += float(w_loss.sum())
        led.tendon[1] += float(w_el.sum())
        led.tendon[2:4] += np.maximum(w_el + w_loss, 0.0)
        self._prev_f_loss = 0.0
        self._prev_e_el = e_el
        pos, _, vel = self.element_kinematics()
        self.el_world_pos = pos                       # current element positions (observations)
        if self.is_granular and np.any(self._pend_el_force):
            p_el = half * np.einsum("ij,ij->i", self._pend_el_force, vel)
            led.substrate[0] += float(p_el.sum())
            led.substrate[1] += float(p_el[self.el_hind_side == 0].sum())
            led.substrate[2] += float(p_el[self.el_hind_side == 1].sum())
            self._pend_el_force = 0.0

    # ------------------------------------------------------------------ observables
    def tendon_stretch_m(self) -> np.ndarray:
        """Stretch of each foot tendon (R, L) beyond the slack length its strut sets, m
        (negative while slack), from the last computed ``ten_length``."""
        return self.data.ten_length[self.tendon_ids] - self.strut_slack_m

    def tendon_tension_N(self) -> np.ndarray:
        """Tension of each foot tendon (R, L), N: the spring's k_el dl+ plus the slider force the
        last substep applied (zero when slack, and zero once a control step's work is settled:
        the settlement books that force's pending work and clears it)."""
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
            fz = self.elements[:, S.EL_FORCE + 2]
            for s in (0, 1):
                out[s] = fz[el_side == s].sum()
            if self.terrain == "granular":
                return out
        return self.add_contact_foot_forces_N(geom_side, out)

    def add_contact_foot_forces_N(self, geom_side: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Add the vertical part of the rigid contacts' normal forces on the geoms of each side
        (R, L) to ``out`` (N) and return it."""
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
