"""The lizard simulation: MuJoCo model + granular force law + tendon loss, stepped per substep,
with exact per-substep energy bookkeeping. The Gymnasium env and the validation experiments
both use this class, so they run the same physics.

Each substep: the struts move the tendons' slack lengths, ``mj_step1`` (positions, velocities),
then the force law and the tendon loss are evaluated on the fresh kinematics and written to
``xfrc_applied`` / ``qfrc_applied``, then ``mj_step2`` (actuation, constraints, integration).
Power terms are evaluated on the state at the start of the substep (the one the forces were
computed from) and integrated with dt (``physics.step.substep``).

The state the substeps need lives in a few preallocated named records (``physics.state``): the
compiled step (``physics.step.control_step``) takes those, and Python reads and writes the same
memory by the same names (``sim.elements["frontier_m"]``, ``sim.params[0]["tendon_spring_N_per_m"]``).
"""
from __future__ import annotations

import mujoco
import numpy as np

from terrainrun.model import constants as C
from terrainrun.model import muscles as MU
from terrainrun.model.body import gain_scale
from terrainrun.model.builder import (
    ACTUATOR_GAINS,
    JOINT_RANGE,
    SERVO_TIME_CONSTANT_S,
    STRUT_MAX_FORCE_N,
    STRUT_MAX_SPEED_M_PER_S,
    STRUT_TIME_CONSTANT_S,
    LizardSpec,
    build_lizard,
    compile_lizard,
)
from terrainrun.model.morphology import Morphology
from terrainrun.model.terrains import Ground
from terrainrun.physics import granular as G
from terrainrun.physics import kernels as K
from terrainrun.physics import muscle_heat as MH
from terrainrun.physics import state as S
from terrainrun.physics import step as STEP
from terrainrun.physics import tendon as T

__all__ = ["LizardSim", "standing_qpos"]


class LizardSim:
    """One lizard on one terrain. ``terrain`` is a ground (``model.terrains``: ``Board()``,
    ``Bed()``, ``Transition(order, distance_m)``) or its name, "solid", "granular" or "transition"
    (the track then set by ``transition_x_m``, m, and ``transition_order``); ``alpha``
    (N/m^3), ``granular_horizontal`` and ``granular_model`` ("paper" or "rft", see
    ``physics.granular``) configure the bed, ``tendon_loss`` the tendon's hysteretic slider;
    ``actuation`` "servo" (position servos) or "muscle" (muscle pairs with activation dynamics,
    ``model.muscles``, behind reflexes of ``reflex_gain`` x the servos' kp and kv) drives the joints."""

    def __init__(self, morphology: Morphology | None = None, terrain: str | Ground = "solid", timestep_s: float = 5e-4,
                 *, alpha: float = G.ALPHA_GLASS_BEADS_N_PER_M3, granular_horizontal: bool = True,
                 granular_model: str = "paper", tendon_loss: bool = True, transition_x_m: float = 0.5,
                 transition_order: str = "solid_to_granular", model_edit=None, actuation: str = "servo",
                 reflex_gain: float = MU.REFLEX_GAIN):
        if granular_model not in G.GRANULAR_MODELS:
            raise ValueError(f"granular_model has value {granular_model!r}; allowed: {G.GRANULAR_MODELS}")
        self.morphology = morphology or Morphology()
        self.terrain = terrain.name if isinstance(terrain, Ground) else terrain
        self.actuation, self.reflex_gain = actuation, reflex_gain
        self.spec: LizardSpec = build_lizard(self.morphology, terrain, timestep_s, transition_x_m=transition_x_m,
                                             transition_order=transition_order, actuation=actuation)
        self.model = compile_lizard(self.spec, model_edit)   # model_edit: see compile_lizard
        self.data = mujoco.MjData(self.model)
        self.trunk_id = self.model.body(C.TRUNK_BODY).id
        self.params = np.zeros(1, dtype=S.PHYSICS)
        self._init_elements()
        self._init_tendons(tendon_loss)
        self._init_actuators()
        self._init_foot_geoms()
        self._set_bed_params(alpha, granular_horizontal, granular_model)
        self.ledger = np.zeros(1, dtype=S.ledger_dtype(self.model.nu + len(C.STRUTS)))
        self.mj = S.mj_addresses(self.model, self.data)
        self.v0 = np.zeros(self.model.nv)       # qvel at the start of a substep (scratch)

    # ------------------------------------------------------------------ construction
    def _init_elements(self) -> None:
        """The granular elements (all body parts); foot elements flagged for per-foot bookkeeping."""
        m, els = self.model, self.spec.elements
        el = self.elements = np.zeros(len(els), dtype=S.ELEMENT)
        el["pos_local_m"] = [e.pos_local_m for e in els]
        el["normal_local"] = [e.normal_local for e in els]
        el["area_m2"] = [e.area_m2 for e in els]
        el["anchor_m"] = np.nan
        el["body"] = [m.body(e.body).id for e in els]
        el["root_body"] = m.body_rootid[el["body"]]
        el["hind_side"] = [0 if e.name.startswith("hindfoot_R") else 1 if e.name.startswith("hindfoot_L") else -1
                           for e in els]
        el["fore_side"] = [0 if e.name == "forefoot_R" else 1 if e.name == "forefoot_L" else -1 for e in els]

    def _init_tendons(self, tendon_loss: bool) -> None:
        """The foot tendons: the hysteretic loss is applied through the fixed tendon's joint
        coefficients; the muscle struts in series set their slack lengths."""
        m, p = self.model, self.params[0]
        tn = self.tendons = np.zeros(2, dtype=S.TENDON)
        for s, side in enumerate(C.SIDES):
            jids = [m.joint(C.joint(jn, side)).id for jn in C.TENDON_JOINTS]
            tn[s]["tendon_id"] = m.tendon(C.tendon(side)).id
            tn[s]["dof"] = m.jnt_dofadr[jids]
            tn[s]["qpos_adr"] = m.jnt_qposadr[jids]
        tn["moment_arms_m"] = list(self.morphology.joint_radii_m.values())
        ids = tn["tendon_id"]
        # elastic spring constant, N/m: with the slider the loading branch is the morphology's k
        # (the paper's T_max / dl_max); without it the spring alone is k
        k = float(m.tendon_stiffness[ids[0]]) if tendon_loss else self.morphology.tendon_stiffness_N_per_m
        m.tendon_stiffness[ids] = k
        dt = float(m.opt.timestep)
        p["timestep_s"], p["tendon_spring_N_per_m"], p["tendon_loss"] = dt, k, tendon_loss
        p["tendon_eta"] = T.eta_for_resilience(self.morphology.hind_limb_resilience)
        p["slider_stiffness_ratio"] = T.SLIDER_STIFFNESS_RATIO
        p["strut_gain"] = T.strut_filter_gain(dt, STRUT_TIME_CONSTANT_S)
        p["strut_max_force_N"] = STRUT_MAX_FORCE_N
        p["strut_max_step_m"] = STRUT_MAX_SPEED_M_PER_S * dt
        p["strut_mass_kg"] = MU.muscle_mass_kg(STRUT_MAX_FORCE_N, MU.STRUT_FIBRE_LENGTH_M)
        p["activation_heat_W_per_kg"] = MH.ACTIVATION_HEAT_W_PER_KG

    def _init_actuators(self) -> None:
        """The actuators' records (``physics.state.ACTUATOR``): dof, velocity gain and force limit
        for the work bookkeeping, gear, muscle mass and activation address for the activation heat,
        each muscle's reflex (``model.muscles``); per side the swing-only servos (ankle, MP, PP)
        with their gains (kp, kv)."""
        m = self.model
        if not np.all(m.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT):
            raise ValueError("every actuator must drive a joint")
        act = self.actuators = np.zeros(m.nu, dtype=S.ACTUATOR)
        joints = m.actuator_trnid[:, 0]
        act["dof"], act["qpos_adr"] = m.jnt_dofadr[joints], m.jnt_qposadr[joints]
        act["gear"], act["act_adr"] = m.actuator_gear[:, 0], m.actuator_actadr
        muscle = m.actuator_dyntype == mujoco.mjtDyn.mjDYN_MUSCLE
        act["reflex"], act["direction"] = muscle, np.where(muscle, -act["gear"], 0.0)
        act["kv"] = np.where(muscle, 0.0, -m.actuator_biasprm[:, 2])
        # force limits (N m): a clamped servo's force has no implicit damping term (actuator_work);
        # a muscle's: its peak isometric torque
        act["force_max_Nm"] = np.where(muscle, m.actuator_gainprm[:, 2], m.actuator_forcerange[:, 1] * (1 - 1e-9))
        # the model's force limits, N m: a servo's forcerange, a muscle's peak isometric torque
        tau_max = np.where(muscle, m.actuator_gainprm[:, 2], m.actuator_forcerange[:, 1])
        for i in range(m.nu):
            name = m.joint(joints[i]).name[:-2]              # "hip_add_R" -> "hip_add"
            act[i]["mass_kg"] = MU.muscle_mass_kg(tau_max[i], MU.fibre_length_rad(JOINT_RANGE[name]))
            if muscle[i]:
                kp = ACTUATOR_GAINS[name][0] * gain_scale(self.morphology) * self.reflex_gain
                act[i]["kp_Nm_per_rad"], act[i]["kv_Nms_per_rad"] = kp, kp * SERVO_TIME_CONSTANT_S
        self.swing_servo_ids = np.array([[m.actuator(C.actuator(j, s)).id for j in C.SWING_SERVOS]
                                         for s in C.SIDES], dtype=np.int64)          # (2, 3)
        self.swing_servo_gains = np.stack([m.actuator_gainprm[self.swing_servo_ids, 0],
                                           -m.actuator_biasprm[self.swing_servo_ids, 2]], axis=-1)  # (2, 3, 2)

    def _init_foot_geoms(self) -> None:
        """geom id -> hind / fore foot side (0 R, 1 L, -1 none), for the contact foot forces."""
        m = self.model
        self.geom_hind_side = np.full(m.ngeom, -1, dtype=np.int64)
        self.geom_fore_side = np.full(m.ngeom, -1, dtype=np.int64)
        for s, side in enumerate(C.SIDES):
            self.geom_hind_side[[m.geom(g).id for g in C.hind_foot_geoms(side)]] = s
            self.geom_fore_side[[m.geom(g).id for g in C.fore_foot_geoms(side)]] = s

    def _set_bed_params(self, alpha: float, horizontal: bool, model: str) -> None:
        """The bed law's constants and the terrain's extent of grains into ``params``."""
        p = self.params[0]
        p["alpha"], p["surface_z_m"] = alpha, 0.0
        p["granular_horizontal"], p["granular_model"] = horizontal, G.GRANULAR_MODELS.index(model)
        p["granular"] = self.terrain in ("granular", "transition")
        # where the grains are along the track (the transition track's bed covers only its part)
        p["bed_x_min_m"], p["bed_x_max_m"] = self.spec.bed_x_range_m

    # ------------------------------------------------------------------ state
    def reset_state(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Set the state, clear all internal memories (grain holes, anchors, slider) and the ledger."""
        m, d, el, tn = self.model, self.data, self.elements, self.tendons
        mujoco.mj_resetData(m, d)
        self.actuators["target_rad"] = qpos[self.actuators["qpos_adr"]]   # the reflexes hold the pose
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        mujoco.mj_forward(m, d)
        el["frontier_m"], el["coef_z"], el["anchor_m"] = 0.0, 0.0, np.nan
        tn["slider_anchor_m"] = 0.0
        # dl = 0 in the starting pose: the strut holds the tendon just taut (Appendix)
        tn["slack_m"] = tn["target_slack_m"] = self.tendon_path_m()
        m.tendon_lengthspring[tn["tendon_id"], 1] = tn["slack_m"]
        mujoco.mj_forward(m, d)
        el["force_N"], el["pending_force_N"] = 0.0, 0.0
        tn["prev_slider_force_N"] = 0.0
        tn["prev_elastic_energy_J"] = self.tendon_energy_J()
        self.ledger[...] = 0

    def tendon_path_m(self) -> np.ndarray:
        """Path length sum_i r_i theta_i of each foot tendon (R, L) at the current qpos, m."""
        return K.tendon_paths_m(self.mj, self.tendons)

    def set_swing_servos(self, loaded) -> None:
        """Switch each hind foot's swing servos (ankle, MP, PP; R, L) off while ``loaded`` and on
        in swing: they must not act in parallel with the tendon in stance. Their gains and the
        work bookkeeping's implicit-damping term follow."""
        K.set_swing_servos(self.mj, self.actuators, self.swing_servo_ids, self.swing_servo_gains,
                           np.asarray(loaded, bool))

    def set_strut_command(self, angle_rad) -> None:
        """Command the struts (R, L) by the ankle angle (rad) at which each tendon becomes taut
        with straight toes and the knee at 0: slack length r_A * angle (m)."""
        self.tendons["target_slack_m"] = self.morphology.ankle_radius_m * np.asarray(angle_rad, float)

    def refresh_elements(self) -> None:
        """World position, normal and velocity of every element at the current kinematics (into
        ``elements``' ``world_pos_m``, ``world_normal``, ``world_vel_m_per_s``)."""
        K.element_state(self.mj, self.elements)

    # ------------------------------------------------------------------ stepping
    def substep(self) -> None:
        """One physics step with the bed and tendon-loss forces, and exact work bookkeeping."""
        self.control_step(1)

    def control_step(self, nsub: int, settle: bool = False) -> int:
        """``nsub`` substeps in one compiled call; with ``settle`` the step is finished
        (``finish_step``) inside the same call. Returns the number of substeps run (fewer if
        the state became non-finite)."""
        return STEP.control_step(self.mj, nsub, settle, self.elements, self.tendons, self.actuators,
                                 self.ledger, self.params, self.v0)

    def finish_step(self) -> None:
        """End of a control step: derived quantities at the final state (``refresh_derived``) and
        the ledger settled (``settle``), so that observations and work are exact now."""
        STEP.finish_step(self.mj, self.elements, self.tendons, self.ledger, self.params)

    def refresh_derived(self) -> None:
        """Positions/velocity-derived quantities at the current qpos/qvel (no collision)."""
        STEP.refresh_derived(self.mj)

    def settle(self) -> None:
        """Book the pending second half-step of work with the current state, so that the ledger
        is exact at this instant (call after positions/velocities are brought up to date,
        e.g. by ``refresh_derived``). Idempotent until the next substep."""
        K.settle_pending_work(self.mj, self.elements, self.tendons, self.ledger, self.params)

    # ------------------------------------------------------------------ observables
    def tendon_stretch_m(self) -> np.ndarray:
        """Stretch of each foot tendon (R, L) beyond the slack length its strut sets, m
        (negative while slack), from the last computed ``ten_length``."""
        tn = self.tendons
        return self.data.ten_length[tn["tendon_id"]] - tn["slack_m"]

    def tendon_tension_N(self) -> np.ndarray:
        """Tension of each foot tendon (R, L), N: the spring's k_el dl+ plus the slider force the
        last substep applied (zero when slack, and zero once a control step's work is settled:
        the settlement books that force's pending work and clears it)."""
        k = self.params[0]["tendon_spring_N_per_m"]
        return T.tendon_elastic_force_N(self.tendon_stretch_m(), k) + self.tendons["prev_slider_force_N"]

    def tendon_energy_J(self) -> np.ndarray:
        """Elastic energy of each foot tendon (R, L), J."""
        return T.tendon_elastic_energy_J(self.tendon_stretch_m(), self.params[0]["tendon_spring_N_per_m"])

    def com(self) -> np.ndarray:
        return self.data.subtree_com[self.trunk_id].copy()

    def hind_foot_forces_N(self) -> np.ndarray:
        """Vertical ground force (N) on each hind foot (R, L): contact on solid, bed on granular."""
        return self._foot_forces_N(self.geom_hind_side, self.elements["hind_side"])

    def fore_foot_forces_N(self) -> np.ndarray:
        """Vertical ground force (N) on each fore foot (R, L): contact on solid, bed on granular."""
        return self._foot_forces_N(self.geom_fore_side, self.elements["fore_side"])

    def _foot_forces_N(self, geom_side: np.ndarray, el_side: np.ndarray) -> np.ndarray:
        """Sum of vertical forces on the geoms (solid) or elements (granular) of each side."""
        out = np.zeros(2)
        if self.params[0]["granular"]:
            fz = self.elements["force_N"][:, 2]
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
