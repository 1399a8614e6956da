"""Compiled per-control-step work of ``LizardEnv``: the command (oscillator reference gait plus
residual, clipped), the servos, struts and swing servos it sets, and after the physics the
checks, the observation, the reward terms and the info values, all written into preallocated
arrays (the layout below), so that Python does only Gymnasium's bookkeeping.

The references are ``envs.cpg`` (gaits), ``envs.rewards`` (reward terms) and the formulas of
``LizardEnv``'s docstring; ``tests/test_hot_path.py`` compares each kernel with them. Sums are
taken in NumPy's order (``_np_sum``: pairwise with eight accumulators, as ``ndarray.sum``) and
dot products with ``np.dot`` (BLAS, as NumPy's), so the values equal the NumPy expressions they
replace to the last bit (the gait's 5-term sums follow NumPy's two-lane ``einsum``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from terrainrun.physics import kernels as K
from terrainrun.physics import state as S
from terrainrun.physics.step import mj_contact_force

# ---- ctl: the command's scalars and the episode's oscillator phase ---------------------------
(C_PHASE, C_FREQ_HZ, C_FREQ_RANGE, C_RESIDUAL, C_DUTY, C_DT, C_ANKLE_RADIUS, C_TOE_TARGET,
 C_DIRECT, C_FOURIER, C_LOAD_N, C_WEIGHT_N, C_MASS_KG, C_SURFACE_Z, C_FLIP_COS, C_MAX_JOINT_SPEED,
 C_REWARD_MODE, C_METABOLIC, C_TARGET_SPEED, C_BASELINE_COT, C_V_REF, C_G,
 C_W_FORWARD, C_W_WORK, C_W_LATERAL, C_W_ACTION, C_W_ALIVE, C_W_FALL, C_W_UPRIGHT, C_W_HEADING,
 C_POS_EFF, C_NEG_EFF, C_W_IMITATION, C_IMITATION_K, C_N) = range(35)
# reward modes (``C_REWARD_MODE``), in ``rewards.REWARD_MODES`` order
MODE_EFFICIENCY, MODE_ADDITIVE, MODE_FORWARD, MODE_TARGET_SPEED = 0, 1, 2, 3

# ---- cmd: one row per command (``constants.COMMANDS`` order) ---------------------------------
CMD_LO, CMD_HI, CMD_MID, CMD_HALF = 0, 1, 2, 3      # rad: servo target range, its centre and half
CMD_COEF = 4                                        # 5: the gait's coefficients of its features
CMD_VALUE = 9                                       # the command of this step, rad
CMD_NCOL = 10

# ---- idx: int64 indices; the step writes the three divergence warnings' counts at its start
# (I_WARN_COUNT) and, when a joint is too fast, that joint's dof (I_FAST_DOF) ---------------------
(I_TRUNK, I_STRUT_R, I_STRUT_L, I_N_SERVOS, I_WARN, I_WARN_COUNT, I_FAST_DOF) = 0, 1, 2, 3, 4, 7, 10
I_LIMB = 11                     # n_cmd: each command's limb (its phase offset row)
N_CMD = 14
I_CTRL_SOURCE = I_LIMB + N_CMD  # n_servos (= N_CMD): the command each commanded servo follows
N_HINGE = 18
I_HINGE_QPOS = I_CTRL_SOURCE + N_CMD
I_HINGE_DOF = I_HINGE_QPOS + N_HINGE
N_MARKER = 10                   # the imitation term's markers (``imitation.MARKER_SITES``): their bodies
I_MARKER = I_HINGE_DOF + N_HINGE
I_N = I_MARKER + N_MARKER

# ---- out: observation, reward terms, info values, the step's starting snapshot ---------------
OBS_N = 67
N_FEET = 4           # ground-force vectors: hind R, hind L, fore R, fore L (``geom_foot`` codes 0-3)
REWARD_N = 9
INFO_BASE_N = 15     # x, y, com(3), KE, PE, E_mech, stretch(2), tendon energy(2), hind force(2), phase
INFO_STEP = INFO_BASE_N   # v(3), com velocity(3), W+, W-, metabolic, substrate(1+2), contact,
INFO_STEP_N = 18          # tendon elastic, loss, positive(2), damping; then W+ and W- per muscle
# status codes of ``finish``
OK, BAD_STATE, BAD_WARNING, BAD_JOINT_SPEED, BAD_OUTPUT = 0, 1, 2, 3, 4


# the blocks of ``out``: offsets in the ``lay`` array (``out_layout``)
L_OBS, L_REWARD, L_INFO, L_COM0, L_LEDGER0, L_FOOT, L_N = range(7)


def out_layout(n_muscles: int, n_ledger: int) -> np.ndarray:
    """Offsets of the ``out`` array's blocks: observation, reward terms, info values, the step's
    starting CoM (3) and ledger (``n_ledger``), the foot forces (``foot_forces``: 2 + 12, N), and
    the total size."""
    lay = np.zeros(7, dtype=np.int64)
    lay[L_OBS], lay[L_REWARD], lay[L_INFO] = 0, OBS_N, OBS_N + REWARD_N
    lay[L_COM0] = lay[L_INFO] + INFO_STEP + INFO_STEP_N + 2 * n_muscles
    lay[L_LEDGER0] = lay[L_COM0] + 3
    lay[L_FOOT] = lay[L_LEDGER0] + n_ledger
    lay[L_N] = lay[L_FOOT] + 2 + 3 * N_FEET
    return lay


# ---------------------------------------------------------------------------------------------
# the command
@njit(cache=True)
def _stance_phase(phase, duty):
    """``cpg.stance_phase``: psi in [0, pi) in stance (the first ``duty`` of the cycle), else swing."""
    p = (phase % (2 * math.pi)) / (2 * math.pi)
    if p < duty:
        return math.pi * p / duty
    return math.pi + math.pi * (p - duty) / (1.0 - duty)


@njit(cache=True)
def gait_reference(ctl, cmd, idx, offsets, out):
    """Reference targets (rad) of the oscillator at ``ctl[C_PHASE]``: ``cpg.FourierGait`` (one
    or two harmonics) or ``cpg.ReferenceGait`` (the hand-set shape) into ``out``."""
    feats = np.empty((4, 5))
    duty = ctl[C_DUTY]
    for limb in range(4):
        psi = _stance_phase(ctl[C_PHASE] + offsets[limb], duty)
        if ctl[C_FOURIER] != 0.0:
            feats[limb, 0], feats[limb, 1], feats[limb, 2] = 1.0, math.cos(psi), math.sin(psi)
            feats[limb, 3], feats[limb, 4] = math.cos(2 * psi), math.sin(2 * psi)
        else:
            s = math.sin(psi)
            push = s if s > 0.0 else 0.0
            feats[limb, 0], feats[limb, 1] = math.cos(psi), -s if s < 0.0 else 0.0
            feats[limb, 2], feats[limb, 3], feats[limb, 4] = push * psi / math.pi, push, 0.0
    for i in range(cmd.shape[0]):
        f = feats[idx[I_LIMB + i]]
        p0, p1, p2 = cmd[i, CMD_COEF] * f[0], cmd[i, CMD_COEF + 1] * f[1], cmd[i, CMD_COEF + 2] * f[2]
        p3 = cmd[i, CMD_COEF + 3] * f[3]
        if ctl[C_FOURIER] != 0.0:      # NumPy's einsum order: even terms, odd terms, their sum
            out[i] = ((p0 + p2) + cmd[i, CMD_COEF + 4] * f[4]) + (p1 + p3)
        else:
            out[i] = (p0 + p2) + (p1 + p3)


# status codes of ``command``
COMMAND_OK, BAD_ACTION, BAD_COMMAND = 0, 1, 2


@njit(cache=True)
def command(a, ctl, cmd, idx, offsets):
    """This step's commands (rad) into ``cmd[:, CMD_VALUE]`` from the action ``a`` (clipped to
    [-1, 1] in place): ``direct``: centre + a * half-range; ``cpg_residual``: the oscillator
    advances by 2 pi f dt (f = f0 (1 + range * a[-1])) and the command is its reference plus
    residual * a * half-range, clipped to the range. Returns COMMAND_OK, BAD_ACTION (a non-finite
    action; nothing changed) or BAD_COMMAND (a non-finite command)."""
    n = cmd.shape[0]
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return BAD_ACTION
    for i in range(a.shape[0]):
        a[i] = min(max(a[i], -1.0), 1.0)
    if ctl[C_DIRECT] != 0.0:
        for i in range(n):
            cmd[i, CMD_VALUE] = cmd[i, CMD_MID] + a[i] * cmd[i, CMD_HALF]
    else:
        freq = ctl[C_FREQ_HZ] * (1.0 + ctl[C_FREQ_RANGE] * a[n])
        ctl[C_PHASE] = (ctl[C_PHASE] + 2 * math.pi * freq * ctl[C_DT]) % (2 * math.pi)
        ref = np.empty(n)
        gait_reference(ctl, cmd, idx, offsets, ref)
        for i in range(n):
            c = ref[i] + ctl[C_RESIDUAL] * a[i] * cmd[i, CMD_HALF]
            if c < cmd[i, CMD_LO]:
                c = cmd[i, CMD_LO]
            if c > cmd[i, CMD_HI]:
                c = cmd[i, CMD_HI]
            cmd[i, CMD_VALUE] = c
    for i in range(n):
        if not math.isfinite(cmd[i, CMD_VALUE]):
            return BAD_COMMAND
    return COMMAND_OK


@njit(cache=True)
def begin_step(mj, ctl, cmd, idx, out, lay, act, swing_ids, swing_gains, tendons, led, warn):
    """Set the servos' targets, the struts' commands (slack length r_A * angle) and the swing
    servos (off on a foot that carried more than the load threshold at the last step), and keep
    the step's starting CoM, ledger and MuJoCo warning counts."""
    v = K.mj_views(mj)
    n_servo = idx[I_N_SERVOS]
    for i in range(n_servo):
        v.ctrl[i] = cmd[idx[I_CTRL_SOURCE + i], CMD_VALUE]
    for i in range(n_servo, v.ctrl.shape[0]):
        v.ctrl[i] = ctl[C_TOE_TARGET]
    tendons[0, S.TN_TARGET] = ctl[C_ANKLE_RADIUS] * cmd[idx[I_STRUT_R], CMD_VALUE]
    tendons[1, S.TN_TARGET] = ctl[C_ANKLE_RADIUS] * cmd[idx[I_STRUT_L], CMD_VALUE]
    loaded = np.empty(2, dtype=np.bool_)
    for s in range(2):
        loaded[s] = out[lay[L_FOOT] + s] > ctl[C_LOAD_N]
    K.set_swing_servos(mj, act, swing_ids, swing_gains, loaded)
    trunk = idx[I_TRUNK]
    for r in range(3):
        out[lay[L_COM0] + r] = v.subtree_com[trunk, r]
    out[lay[L_LEDGER0]:lay[L_LEDGER0] + led.shape[0]] = led
    for k in range(3):
        idx[I_WARN_COUNT + k] = warn[idx[I_WARN + k]]


# ---------------------------------------------------------------------------------------------
# after the physics
@njit(cache=True)
def _np_sum(x):
    """Sum of ``x`` in NumPy's order (``ndarray.sum``: pairwise with eight accumulators up to 128
    elements), so that the value equals NumPy's to the last bit."""
    n = x.shape[0]
    if n < 8:
        res = 0.0
        for i in range(n):
            res += x[i]
        return 0.0 + res
    r = x[:8].copy()
    i = 8
    while i < n - (n % 8):
        for j in range(8):
            r[j] += x[i + j]
        i += 8
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        res += x[i]
        i += 1
    return 0.0 + res


@njit(cache=True)
def check_state(mj, ctl, idx, warn):
    """OK, or why the step is unstable: a non-finite state, a new MuJoCo divergence warning (MuJoCo
    reset the state), or a joint faster than ``ctl[C_MAX_JOINT_SPEED]`` (its dof into idx)."""
    v = K.mj_views(mj)
    for j in range(v.qvel.shape[0]):
        if not math.isfinite(v.qvel[j]):
            return BAD_STATE
    for j in range(v.qpos.shape[0]):
        if not math.isfinite(v.qpos[j]):
            return BAD_STATE
    for k in range(3):
        if warn[idx[I_WARN + k]] - idx[I_WARN_COUNT + k] > 0:
            return BAD_WARNING
    fastest, dof = -1.0, 6
    for j in range(6, v.qvel.shape[0]):
        if abs(v.qvel[j]) > fastest:
            fastest, dof = abs(v.qvel[j]), j
    if fastest > ctl[C_MAX_JOINT_SPEED]:
        idx[I_FAST_DOF] = dof
        return BAD_JOINT_SPEED
    return OK


@njit(cache=True)
def foot_forces(mj, el, eli, prm, geom_foot, cgeom, cframe, board, out):
    """Ground forces (N) on the feet into ``out``: ``out[0:2]``, the vertical force on each hind
    foot (R, L): the bed's on its elements (granular terrains) plus the vertical part of the rigid
    contacts' normal forces on its geoms; ``out[2:14]``, the whole ground-force vector (world
    frame) on each foot (hind R, hind L, fore R, fore L): the bed's on its elements plus the rigid
    contacts' normal and friction forces on its geoms. ``board``: solid and transition terrains;
    ``geom_foot``: each geom's foot (0-3, -1 none); the contacts' geoms ``cgeom`` (ncon, 2) and
    frames ``cframe`` (ncon, 9; normal first, pointing from geom 1 to geom 2)."""
    for k in range(2 + 3 * N_FEET):
        out[k] = 0.0
    if prm[S.P_GRANULAR] != 0.0:
        for i in range(el.shape[0]):
            foot = eli[i, S.ELI_HIND_SIDE] if eli[i, S.ELI_HIND_SIDE] >= 0 else (
                2 + eli[i, S.ELI_FORE_SIDE] if eli[i, S.ELI_FORE_SIDE] >= 0 else -1)
            if foot >= 0:
                for c in range(3):
                    out[2 + 3 * foot + c] += el[i, S.EL_FORCE + c]
        for s in range(2):                 # the bed's vertical force on each hind foot
            out[s] = out[2 + 3 * s + 2]
    if not board:
        return
    f6 = np.zeros(6)
    for i in range(cgeom.shape[0]):
        foot, sign = geom_foot[cgeom[i, 1]], 1.0          # the force on geom 2 is along +normal
        if foot < 0:
            foot, sign = geom_foot[cgeom[i, 0]], -1.0
        if foot < 0:
            continue
        mj_contact_force(mj[S.MJ_MODEL_PTR], mj[S.MJ_DATA_PTR], i, f6.ctypes)
        if foot < 2:
            out[foot] += abs(f6[0] * cframe[i, 2])        # normal force, vertical part
        for c in range(3):
            out[2 + 3 * foot + c] += sign * (f6[0] * cframe[i, c] + f6[1] * cframe[i, 3 + c] + f6[2] * cframe[i, 6 + c])


@njit(cache=True)
def _positive(x):
    """max(x, 0) as ``np.maximum(x, 0.0)`` (NaN stays NaN)."""
    return 0.0 if x < 0.0 else x


@njit(cache=True)
def _deepest(el, eli, prm, col, s):
    """Depth (m) of the lowest element of foot side ``s`` (element-index column ``col``) below the
    surface (negative above; NaN if any is NaN)."""
    deepest, nan = -np.inf, False
    for i in range(el.shape[0]):
        if eli[i, col] == s:
            depth = prm[S.P_SURFACE_Z] - el[i, S.EL_WORLD_POS + 2]
            nan = nan or math.isnan(depth)
            deepest = max(deepest, depth)
    return np.nan if nan else deepest


@njit(cache=True)
def observe(mj, ctl, idx, el, eli, tendons, tni, prm, foot, obs):
    """The observation (``LizardEnv`` docstring, 67 values) into ``obs``; ``foot`` is the
    ``foot_forces`` block."""
    v = K.mj_views(mj)
    obs[0:5] = v.qpos[2:7]
    for j in range(N_HINGE):
        obs[5 + j] = v.qpos[idx[I_HINGE_QPOS + j]]
        obs[29 + j] = v.qvel[idx[I_HINGE_DOF + j]]
    obs[23:29] = v.qvel[0:6]
    weight = ctl[C_WEIGHT_N]
    for s in range(2):
        obs[47 + s] = _positive(v.ten_length[tni[s, S.TNI_ID]] - tendons[s, S.TN_SLACK])
        obs[49 + s] = foot[s] / weight
        obs[51 + s] = _deepest(el, eli, prm, S.ELI_HIND_SIDE, s)
    obs[53] = math.sin(ctl[C_PHASE])
    obs[54] = math.cos(ctl[C_PHASE])
    q = v.qpos[3:7]               # the trunk's heading: yaw of its quaternion (w, x, y, z)
    yaw = math.atan2(2.0 * (q[0] * q[3] + q[1] * q[2]), 1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]))
    c, s_ = math.cos(yaw), math.sin(yaw)
    for f in range(N_FEET):
        fx, fy = foot[2 + 3 * f], foot[3 + 3 * f]
        obs[55 + 2 * f] = (c * fx + s_ * fy) / weight
        obs[56 + 2 * f] = (c * fy - s_ * fx) / weight
    for s in range(2):
        obs[63 + s] = foot[2 + 3 * (2 + s) + 2] / weight
        obs[65 + s] = _deepest(el, eli, prm, S.ELI_FORE_SIDE, s)


@njit(cache=True)
def base_info(mj, ctl, idx, tendons, tni, prm, foot, info):
    """The info values of every step and reset (the first INFO_BASE_N entries of ``info``)."""
    v = K.mj_views(mj)
    trunk, mass = idx[I_TRUNK], ctl[C_MASS_KG]
    com = v.subtree_com[trunk]
    info[0], info[1] = com[0], com[1]
    info[2:5] = com
    vcom = v.subtree_linvel[trunk]
    info[5] = 0.5 * mass * np.dot(vcom, vcom)
    info[6] = mass * ctl[C_G] * com[2]
    info[7] = v.energy[0] + v.energy[1]
    for s in range(2):
        x = _positive(v.ten_length[tni[s, S.TNI_ID]] - tendons[s, S.TN_SLACK])
        info[8 + s] = x
        info[10 + s] = 0.5 * prm[S.P_K_TENDON] * x * x
        info[12 + s] = foot[s]
    info[14] = ctl[C_PHASE]


@njit(cache=True)
def imitation_error_m2(mj, ctl, idx, imitation):
    """sum_e |p_e - p^_e(phase)|^2 (m^2, ``imitation.marker_error_m2``): the markers in the trunk
    frame against the prior's. ``imitation[0]``: each marker's position in its body (bodies at
    ``idx[I_MARKER:]``); ``imitation[1:]``: ``imitation.reference_table``, linearly interpolated
    at the oscillator phase."""
    v = K.mj_views(mj)
    n_phase = imitation.shape[0] - 1
    x = (ctl[C_PHASE] % (2 * math.pi)) / (2 * math.pi) * n_phase
    k0 = int(math.floor(x)) % n_phase
    f = x - math.floor(x)
    k1 = (k0 + 1) % n_phase
    trunk = idx[I_TRUNK]
    rot, p0 = v.xmat[trunk], v.xpos[trunk]
    err = 0.0
    for m in range(imitation.shape[1]):
        b, loc = idx[I_MARKER + m], imitation[0, m]
        d = np.empty(3)
        for r in range(3):     # marker in the world, relative to the trunk origin
            d[r] = (v.xpos[b, r] + v.xmat[b, 3 * r] * loc[0] + v.xmat[b, 3 * r + 1] * loc[1]
                    + v.xmat[b, 3 * r + 2] * loc[2] - p0[r])
        for c in range(3):     # in the trunk frame, against the interpolated reference
            local = rot[c] * d[0] + rot[3 + c] * d[1] + rot[6 + c] * d[2]
            ref = (1.0 - f) * imitation[1 + k0, m, c] + f * imitation[1 + k1, m, c]
            err += (local - ref) ** 2
    return err


@njit(cache=True)
def reward_terms(mj, a, ctl, idx, info, terms, imitation):
    """The reward terms (``REWARD_TERMS`` order, ``envs.rewards``) of the step into ``terms``,
    from the step's CoM velocity and muscle work (``step_info`` wrote them into ``info``).
    ``imitation``: the imitation term's marker table (``imitation_error_m2``).
    Returns the reward (their sum, in order) and whether the trunk flipped."""
    v = K.mj_views(mj)
    vx, vy = info[INFO_STEP], info[INFO_STEP + 1]
    pos_J, metabolic_J = info[INFO_STEP + 6], info[INFO_STEP + 8]
    v_ref, mode = ctl[C_V_REF], ctl[C_REWARD_MODE]
    if mode == MODE_TARGET_SPEED:
        fwd = ctl[C_W_FORWARD] * (1.0 - abs(vx - ctl[C_TARGET_SPEED]) / ctl[C_TARGET_SPEED])
    else:
        fwd = ctl[C_W_FORWARD] * vx / v_ref
    cost_J = metabolic_J if ctl[C_METABOLIC] != 0.0 else pos_J
    ratio = cost_J / ctl[C_DT] / (ctl[C_MASS_KG] * ctl[C_G] * v_ref)     # rewards.muscle_power_ratio
    if mode == MODE_EFFICIENCY:                                # rewards.cost_muscle_work_efficiency
        factor = 1.0 + ratio / ctl[C_BASELINE_COT]
        work = (fwd / factor if fwd >= 0 else fwd * factor) - fwd
    else:
        work = -ctl[C_W_WORK] * ratio
    trunk = idx[I_TRUNK]
    up_z, ax, ay = v.xmat[trunk, 8], v.xmat[trunk, 0], v.xmat[trunk, 3]   # trunk z axis up; x axis
    flipped = up_z < ctl[C_FLIP_COS]
    norm = math.hypot(ax, ay)
    terms[0], terms[1] = fwd, work
    terms[2] = -ctl[C_W_LATERAL] * (vy / v_ref) ** 2
    terms[3] = -ctl[C_W_ACTION] * np.dot(a, a)
    terms[4] = ctl[C_W_ALIVE]
    terms[5] = -ctl[C_W_FALL] if flipped else 0.0
    terms[6] = -ctl[C_W_UPRIGHT] * (1.0 - up_z)
    terms[7] = 0.0 if norm < 1e-9 else -ctl[C_W_HEADING] * (1.0 - ax / norm)
    terms[8] = 0.0                                             # rewards.reward_imitation
    if ctl[C_W_IMITATION] != 0.0:
        terms[8] = ctl[C_W_IMITATION] * math.exp(-ctl[C_IMITATION_K] * imitation_error_m2(mj, ctl, idx, imitation))
    reward = 0.0
    for t in terms:
        reward += t
    return reward, flipped


@njit(cache=True)
def step_info(mj, ctl, idx, out, lay, led, info):
    """The step's own info values: CoM velocity over the step (m/s) and every work flow of the
    step (J: the ledger now minus at the start), per muscle and summed, and the metabolic energy."""
    v = K.mj_views(mj)
    com0, led0 = out[lay[L_COM0]:lay[L_COM0] + 3], out[lay[L_LEDGER0]:lay[L_LEDGER0] + led.shape[0]]
    trunk, j = idx[I_TRUNK], INFO_STEP
    for r in range(3):
        vel = (v.subtree_com[trunk, r] - com0[r]) / ctl[C_DT]
        info[j + r], info[j + 3 + r] = vel, vel
    n_m = (led.shape[0] - S.LED_MUSCLE_POS) // 2
    per = j + INFO_STEP_N
    for k in range(2 * n_m):
        info[per + k] = led[S.LED_MUSCLE_POS + k] - led0[S.LED_MUSCLE_POS + k]
    pos_J, neg_J = _np_sum(info[per:per + n_m]), _np_sum(info[per + n_m:per + 2 * n_m])
    info[j + 6], info[j + 7] = pos_J, neg_J
    info[j + 8] = pos_J / ctl[C_POS_EFF] + abs(neg_J) / ctl[C_NEG_EFF]   # rewards.metabolic_energy_J
    for k, at in enumerate((S.LED_SUBSTRATE, S.LED_SUBSTRATE + 1, S.LED_SUBSTRATE + 2, S.LED_GENERALIZED,
                            S.LED_TENDON + 1, S.LED_TENDON, S.LED_TENDON + 2, S.LED_TENDON + 3,
                            S.LED_GENERALIZED + 1)):
        info[j + 9 + k] = led[at] - led0[at]


@njit(cache=True)
def finish(mj, a, ctl, idx, out, lay, el, eli, tendons, tni, led, prm, warn, geom_foot, cgeom, cframe, board,
           imitation):
    """After the physics: the checks (``check_state``), then the step info, reward terms, foot
    forces and observation into ``out``, and the observation's and reward's finiteness.
    Returns (status, reward, flipped)."""
    status = check_state(mj, ctl, idx, warn)
    if status != OK:
        return status, 0.0, False
    info = out[lay[L_INFO]:lay[L_COM0]]
    step_info(mj, ctl, idx, out, lay, led, info)
    reward, flipped = reward_terms(mj, a, ctl, idx, info, out[lay[L_REWARD]:lay[L_REWARD] + REWARD_N], imitation)
    foot = out[lay[L_FOOT]:lay[L_N]]
    foot_forces(mj, el, eli, prm, geom_foot, cgeom, cframe, board, foot)
    obs = out[lay[L_OBS]:lay[L_OBS] + OBS_N]
    observe(mj, ctl, idx, el, eli, tendons, tni, prm, foot, obs)
    if not math.isfinite(reward):
        return BAD_OUTPUT, reward, flipped
    for x in obs:
        if not math.isfinite(x):
            return BAD_OUTPUT, reward, flipped
    base_info(mj, ctl, idx, tendons, tni, prm, foot, info)
    return OK, reward, flipped


@njit(cache=True)
def observe_reset(mj, ctl, idx, out, lay, el, eli, tendons, tni, prm, geom_foot, cgeom, cframe, board):
    """At reset: foot forces, observation and the base info values into ``out``."""
    foot = out[lay[L_FOOT]:lay[L_N]]
    foot_forces(mj, el, eli, prm, geom_foot, cgeom, cframe, board, foot)
    observe(mj, ctl, idx, el, eli, tendons, tni, prm, foot, out[lay[L_OBS]:lay[L_OBS] + OBS_N])
    base_info(mj, ctl, idx, tendons, tni, prm, foot, out[lay[L_INFO]:lay[L_COM0]])
