"""The preallocated arrays of ``LizardEnv``'s compiled step (layout: ``envs.step_kernels``), built
once per simulation, and the dict views Gymnasium's ``info`` is made of."""
from __future__ import annotations

import mujoco
import numpy as np

from terrainrun.common import GRAVITY_M_PER_S2
from terrainrun.envs import cpg
from terrainrun.envs import imitation as IM
from terrainrun.envs import rewards as R
from terrainrun.envs import step_kernels as SK
from terrainrun.model import constants as C
from terrainrun.model.builder import TOE_SWING_TARGET_RAD

# The reward terms, in the order they are summed (the reward equals their sum exactly).
REWARD_TERMS = ("reward_forward", "reward_work", "reward_lateral", "reward_action", "reward_alive",
                "reward_fall", "reward_upright", "reward_heading", "reward_imitation")
# MuJoCo's divergence warnings: after one of them MuJoCo has reset the state
DIVERGENCE_WARNINGS = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC")


class StepBuffers:
    """``ctl`` (scalars and the oscillator phase), ``cmd`` (per command: range, gait coefficients,
    value), ``idx`` (indices), ``offsets`` (the limbs' phase offsets) and ``out`` (observation,
    reward terms, info values, the step's starting snapshot, foot forces; blocks at ``lay``)."""

    def __init__(self, env, sim, gait, swing_load_threshold_bw: float):
        m = sim.model
        self.ctl = np.zeros(SK.C_N)
        self._set_command_scalars(env, sim, swing_load_threshold_bw)
        self._set_reward_scalars(env)
        self.cmd = np.zeros((len(C.COMMANDS), SK.CMD_NCOL))
        self.idx = np.zeros(SK.I_N, dtype=np.int64)
        self._set_commands(m, gait)
        self._set_indices(m, sim)
        self.imitation = np.zeros((1 + IM.N_PHASE, SK.N_MARKER, 3))   # step_kernels.imitation_error_m2
        bodies, self.imitation[0] = IM.marker_bodies(m)
        self.idx[SK.I_MARKER:SK.I_MARKER + SK.N_MARKER] = bodies
        self.offsets = np.array([float(o) for o in cpg.LIMB_PHASE_OFFSET_RAD.values()])
        self.lay = SK.out_layout(len(sim.ledger.actuator_positive_J), len(sim.ledger.flat))
        self.out = np.zeros(self.lay[SK.L_N])
        self.info = self.out[self.lay[SK.L_INFO]:self.lay[SK.L_COM0]]
        # each geom's foot for the contact forces: hind R, L = 0, 1; fore R, L = 2, 3; -1 none
        fore = sim._geom_fore_side
        self.geom_foot = np.where(fore >= 0, 2 + fore, sim._geom_hind_side).astype(np.int64)
        self.board = sim.terrain != "granular"          # rigid contacts carry the feet somewhere
        self.no_contacts = (np.zeros((0, 2), dtype=np.int32), np.zeros((0, 9)))
        self.warn = sim.data.warning.number               # a view of MjData's warning counts

    def _set_command_scalars(self, env, sim, swing_load_threshold_bw: float) -> None:
        c = self.ctl
        mass = float(sim.model.body_mass.sum())
        c[SK.C_FREQ_HZ], c[SK.C_FREQ_RANGE] = env.cpg_frequency_Hz, env.cpg_frequency_range
        c[SK.C_RESIDUAL], c[SK.C_DUTY] = env.residual_scale, env.cpg_duty_factor
        c[SK.C_DT] = env.timestep_s * env.frame_skip
        c[SK.C_ANKLE_RADIUS], c[SK.C_TOE_TARGET] = sim.morphology.ankle_radius_m, TOE_SWING_TARGET_RAD
        c[SK.C_DIRECT] = env.action_mode == "direct"
        c[SK.C_MASS_KG], c[SK.C_WEIGHT_N] = mass, mass * GRAVITY_M_PER_S2
        c[SK.C_LOAD_N] = swing_load_threshold_bw * c[SK.C_WEIGHT_N]
        c[SK.C_SURFACE_Z], c[SK.C_G] = sim.granular.surface_z_m, GRAVITY_M_PER_S2
        c[SK.C_FLIP_COS], c[SK.C_MAX_JOINT_SPEED] = env.flip_cos_threshold, env.max_joint_speed

    def _set_reward_scalars(self, env) -> None:
        c, w = self.ctl, env.w
        c[SK.C_REWARD_MODE] = R.REWARD_MODES.index(env.reward_mode)
        c[SK.C_METABOLIC] = env.muscle_cost == "metabolic"
        c[SK.C_TARGET_SPEED], c[SK.C_BASELINE_COT] = env.target_speed, env.work_baseline_cot
        c[SK.C_V_REF], c[SK.C_POS_EFF], c[SK.C_NEG_EFF] = (R.V_REF_M_PER_S, R.POSITIVE_WORK_EFFICIENCY,
                                                           R.NEGATIVE_WORK_EFFICIENCY)
        for key, col in (("forward", SK.C_W_FORWARD), ("work", SK.C_W_WORK), ("lateral", SK.C_W_LATERAL),
                         ("action", SK.C_W_ACTION), ("alive", SK.C_W_ALIVE), ("fall", SK.C_W_FALL),
                         ("upright", SK.C_W_UPRIGHT), ("heading", SK.C_W_HEADING),
                         ("imitation", SK.C_W_IMITATION)):
            c[col] = w[key]
        c[SK.C_IMITATION_K] = 1.0 / (SK.N_MARKER * env.imitation_length_scale_m ** 2)

    def set_imitation_reference(self, model, gait, duty_factor: float) -> None:
        """The prior's marker table (``imitation.reference_table``) for the model and duty factor."""
        lo, hi = self.cmd[:, SK.CMD_LO], self.cmd[:, SK.CMD_HI]
        self.imitation[1:] = IM.reference_table(model, gait, duty_factor, lo, hi, IM.N_PHASE)

    def _set_commands(self, m, gait) -> None:
        """Servo target ranges (the ankle command is also the strut's) and the gait's coefficients."""
        n = len(C.COMMANDS)
        servo_source = [C.COMMANDS.index(m.joint(m.actuator_trnid[i, 0]).name) for i in range(n)]
        ranges = np.empty((n, 2))
        ranges[servo_source] = m.actuator_ctrlrange[:n]
        lo, hi = ranges[:, 0].copy(), ranges[:, 1].copy()
        cmd = self.cmd
        cmd[:, SK.CMD_LO], cmd[:, SK.CMD_HI] = lo, hi
        cmd[:, SK.CMD_MID], cmd[:, SK.CMD_HALF] = 0.5 * (lo + hi), 0.5 * (hi - lo)
        cmd[:, SK.CMD_COEF:SK.CMD_COEF + gait.coef.shape[1]] = gait.coef
        self.ctl[SK.C_FOURIER] = isinstance(gait, cpg.FourierGait)
        self.idx[SK.I_LIMB:SK.I_LIMB + n] = gait.limb
        self.idx[SK.I_CTRL_SOURCE:SK.I_CTRL_SOURCE + n] = servo_source
        self.idx[SK.I_N_SERVOS] = n

    def _set_indices(self, m, sim) -> None:
        idx = self.idx
        hinges = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
        if len(hinges) != SK.N_HINGE or len(C.COMMANDS) != SK.N_CMD:
            raise ValueError(f"the model has {len(hinges)} hinges and {len(C.COMMANDS)} commands;"
                             f" the step's layout expects {SK.N_HINGE} and {SK.N_CMD}")
        idx[SK.I_HINGE_QPOS:SK.I_HINGE_QPOS + SK.N_HINGE] = m.jnt_qposadr[hinges]
        idx[SK.I_HINGE_DOF:SK.I_HINGE_DOF + SK.N_HINGE] = m.jnt_dofadr[hinges]
        idx[SK.I_TRUNK] = sim.trunk_id
        idx[SK.I_STRUT_R], idx[SK.I_STRUT_L] = (C.COMMANDS.index(C.joint(C.STRUT_COMMAND, s)) for s in C.SIDES)
        idx[SK.I_WARN:SK.I_WARN + 3] = [int(getattr(mujoco.mjtWarning, w)) for w in DIVERGENCE_WARNINGS]

    # ------------------------------------------------------------------ reading the outputs
    def contacts(self, data):
        """The rigid contacts' geoms and frames (copies), or none off the board."""
        if not self.board or data.ncon == 0:
            return self.no_contacts
        c = data.contact
        return c.geom.copy(), c.frame.copy()

    def obs(self) -> np.ndarray:
        return self.out[self.lay[SK.L_OBS]:self.lay[SK.L_OBS] + SK.OBS_N].copy()

    def reward_terms(self) -> list[float]:
        return self.out[self.lay[SK.L_REWARD]:self.lay[SK.L_REWARD] + SK.REWARD_N].tolist()

    def foot_forces(self) -> np.ndarray:
        return self.out[self.lay[SK.L_FOOT]:self.lay[SK.L_FOOT] + 2].copy()

    def foot_force_vectors(self) -> np.ndarray:
        """(4, 3) ground-force vectors (N, world frame) on the hind R, hind L, fore R, fore L feet."""
        at = self.lay[SK.L_FOOT] + 2
        return self.out[at:at + 3 * SK.N_FEET].reshape(SK.N_FEET, 3).copy()

    def base_info(self, env, info: np.ndarray) -> dict:
        """The info of every step and reset, from ``info`` (a copy of the info block)."""
        v = info[:SK.INFO_BASE_N].tolist()
        return {"time_s": env.time_s, "x_position": v[0], "y_position": v[1], "com_position_m": info[2:5],
                "com_kinetic_energy_J": v[5], "com_potential_energy_J": v[6], "mechanical_energy_J": v[7],
                "tendon_stretch_m": info[8:10], "tendon_elastic_energy_J": info[10:12],
                "hind_foot_force_N": info[12:14], "foot_force_vector_N": self.foot_force_vectors(),
                "cpg_phase_rad": v[14],
                "mass_kg": self.ctl[SK.C_MASS_KG].item(), "control_dt_s": self.ctl[SK.C_DT].item(),
                "course": env.course,
                "transition_distance_m": None if env.course in ("solid", "granular") else env.transition_distance_m}

    def step_info(self, info: np.ndarray) -> dict:
        """The step's own info (CoM velocity, work of every flow over the step)."""
        j, n_m = SK.INFO_STEP, (len(info) - SK.INFO_STEP - SK.INFO_STEP_N) // 2
        v = info[j:j + SK.INFO_STEP_N].tolist()
        per = j + SK.INFO_STEP_N
        return {"x_velocity": v[0], "y_velocity": v[1], "z_velocity": v[2], "com_velocity_m_per_s": info[j + 3:j + 6],
                "work_muscle_positive_J": v[6], "work_muscle_negative_J": v[7], "metabolic_energy_J": v[8],
                "work_muscle_positive_per_actuator_J": info[per:per + n_m],
                "work_muscle_negative_per_actuator_J": info[per + n_m:per + 2 * n_m],
                "work_substrate_J": v[9], "work_substrate_hind_J": info[j + 10:j + 12], "work_contact_J": v[12],
                "work_tendon_elastic_J": v[13], "work_tendon_loss_J": v[14],
                "work_tendon_positive_J": info[j + 15:j + 17], "work_damping_J": v[17]}


class StepScalar:
    """An env attribute the compiled step reads (e.g. ``cpg_frequency_Hz``): kept on the env and
    mirrored into its ``ctl`` array, so that changing it between steps changes the next step."""

    def __init__(self, column: int):
        self.column = column

    def __set_name__(self, owner, name):
        self.name = "_" + name

    def __get__(self, obj, objtype=None):
        return self if obj is None else getattr(obj, self.name)

    def __set__(self, obj, value):
        setattr(obj, self.name, value)
        buf = obj.__dict__.get("_buf")
        if buf is not None:
            buf.ctl[self.column] = value
