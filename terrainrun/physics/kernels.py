"""Compiled (numba) twins of the per-substep laws in ``granular.py``, ``tendon.py`` and the work
bookkeeping of ``LizardSim._substep_numpy``.

The pure NumPy functions are the reference implementation; ``tests/test_kernels.py`` compares
these kernels with them to 1e-9 from identical states. The kernels exist only for speed: they
work in place on the simulation's state groups (``physics.state``) and view MuJoCo's own arrays
through their addresses (``mj_views``), so a call passes a handful of arrays and Python does no
per-element arithmetic. Each kernel does the same floating-point operations in the same order as
the code it replaces, so trajectories are bit-identical to the earlier kernels. Compiled on first
use and cached on disk (``cache=True``).
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import carray, njit, types
from numba.extending import intrinsic

from terrainrun.physics import state as S
from terrainrun.physics.granular import ELASTIC_DEPTH_M, ELASTIC_SLIP_M, RFT_COEFFS

_C01, _C11, _C_11, _D10 = (RFT_COEFFS[k] for k in ("C01", "C11", "C_11", "D10"))
_A00, _A10, _B01, _B11, _B_11 = (RFT_COEFFS[k] for k in ("A00", "A10", "B01", "B11", "B_11"))


@intrinsic
def _f64_ptr(typingctx, address):
    """The integer ``address`` as a float64 pointer (for ``numba.carray``)."""
    sig = types.CPointer(types.float64)(types.int64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))
    return sig, codegen


MjViews = namedtuple("MjViews", ["qpos", "qvel", "xpos", "xmat", "xipos", "cvel", "subtree_com", "xfrc",
                                 "qfrc_applied", "ten_length", "ten_velocity", "actuator_force",
                                 "qfrc_constraint", "qfrc_damper", "subtree_linvel", "energy", "ctrl",
                                 "dof_damping", "lengthspring", "gainprm", "biasprm"])


@njit(cache=True)
def mj_views(mj):
    """MjData/MjModel arrays as numpy views of MuJoCo's memory, from the ``mj`` address group."""
    nq, nv, nb, nt, nu = mj[S.MJ_NQ], mj[S.MJ_NV], mj[S.MJ_NBODY], mj[S.MJ_NTENDON], mj[S.MJ_NU]
    return MjViews(
        qpos=carray(_f64_ptr(mj[S.MJ_QPOS]), (nq,)), qvel=carray(_f64_ptr(mj[S.MJ_QVEL]), (nv,)),
        xpos=carray(_f64_ptr(mj[S.MJ_XPOS]), (nb, 3)), xmat=carray(_f64_ptr(mj[S.MJ_XMAT]), (nb, 9)),
        xipos=carray(_f64_ptr(mj[S.MJ_XIPOS]), (nb, 3)), cvel=carray(_f64_ptr(mj[S.MJ_CVEL]), (nb, 6)),
        subtree_com=carray(_f64_ptr(mj[S.MJ_SUBTREE_COM]), (nb, 3)),
        xfrc=carray(_f64_ptr(mj[S.MJ_XFRC]), (nb, 6)),
        qfrc_applied=carray(_f64_ptr(mj[S.MJ_QFRC_APPLIED]), (nv,)),
        ten_length=carray(_f64_ptr(mj[S.MJ_TEN_LENGTH]), (nt,)),
        ten_velocity=carray(_f64_ptr(mj[S.MJ_TEN_VELOCITY]), (nt,)),
        actuator_force=carray(_f64_ptr(mj[S.MJ_ACT_FORCE]), (nu,)),
        qfrc_constraint=carray(_f64_ptr(mj[S.MJ_QFRC_CONSTRAINT]), (nv,)),
        qfrc_damper=carray(_f64_ptr(mj[S.MJ_QFRC_DAMPER]), (nv,)),
        subtree_linvel=carray(_f64_ptr(mj[S.MJ_SUBTREE_LINVEL]), (nb, 3)),
        energy=carray(_f64_ptr(mj[S.MJ_ENERGY]), (2,)), ctrl=carray(_f64_ptr(mj[S.MJ_CTRL]), (nu,)),
        dof_damping=carray(_f64_ptr(mj[S.MJ_DOF_DAMPING]), (nv,)),
        lengthspring=carray(_f64_ptr(mj[S.MJ_LENGTHSPRING]), (nt, 2)),
        gainprm=carray(_f64_ptr(mj[S.MJ_GAINPRM]), (nu, 10)), biasprm=carray(_f64_ptr(mj[S.MJ_BIASPRM]), (nu, 10)))


# ---------------------------------------------------------------------------------------------
# granular bed (granular.granular_forces)
@njit(cache=True)
def _element_kinematics(v, el, eli, i):
    """World position, normal and velocity of element ``i`` into its EL_WORLD_* columns."""
    b = eli[i, S.ELI_BODY]
    xpos, xmat = v.xpos, v.xmat
    for r in range(3):
        el[i, S.EL_WORLD_POS + r] = (xpos[b, r] + xmat[b, 3 * r] * el[i, S.EL_POS]
                                     + xmat[b, 3 * r + 1] * el[i, S.EL_POS + 1]
                                     + xmat[b, 3 * r + 2] * el[i, S.EL_POS + 2])
        el[i, S.EL_WORLD_NRM + r] = (xmat[b, 3 * r] * el[i, S.EL_NORMAL] + xmat[b, 3 * r + 1] * el[i, S.EL_NORMAL + 1]
                                     + xmat[b, 3 * r + 2] * el[i, S.EL_NORMAL + 2])
    root = eli[i, S.ELI_ROOT]
    lx = el[i, S.EL_WORLD_POS] - v.subtree_com[root, 0]
    ly = el[i, S.EL_WORLD_POS + 1] - v.subtree_com[root, 1]
    lz = el[i, S.EL_WORLD_POS + 2] - v.subtree_com[root, 2]
    wx, wy, wz = v.cvel[b, 0], v.cvel[b, 1], v.cvel[b, 2]
    el[i, S.EL_WORLD_VEL] = v.cvel[b, 3] + wy * lz - wz * ly
    el[i, S.EL_WORLD_VEL + 1] = v.cvel[b, 4] + wz * lx - wx * lz
    el[i, S.EL_WORLD_VEL + 2] = v.cvel[b, 5] + wx * ly - wy * lx


@njit(cache=True)
def element_state(mj, el, eli):
    """World position (m), unit normal and velocity (m/s) of every element (EL_WORLD_* columns)."""
    v = mj_views(mj)
    for i in range(el.shape[0]):
        _element_kinematics(v, el, eli, i)


@njit(cache=True)
def _rft_angles(vx, vy, vz, nx, ny, nz):
    """RFT attack angle beta and intrusion angle gamma (rad), as ``granular.attack_and_intrusion_angles``."""
    speed_h = math.hypot(vx, vy)
    nh = math.hypot(nx, ny)
    if speed_h > 1e-9:
        ex, ey = vx / speed_h, vy / speed_h
    elif nh > 1e-9:
        ex, ey = nx / nh, ny / nh
    else:
        ex, ey = 1.0, 0.0
    v_r = vx * ex + vy * ey
    n_r = nx * ex + ny * ey
    t_r, t_up = nz, -n_r
    if t_r < 0.0:
        t_r, t_up = -t_r, -t_up
    return math.atan2(t_up, t_r), math.atan2(-vz, v_r)


@njit(cache=True)
def _bed_force(el, i, depth, prm):
    """Bed force (N) on element ``i`` at ``depth`` (m, > 0, inside the bed); updates its memory."""
    alpha = prm[S.P_ALPHA]
    horizontal, rft_vertical = prm[S.P_HORIZONTAL] != 0.0, prm[S.P_RFT] != 0.0
    # RFT scale calibrated on the plate test: alpha / alpha_z(0, pi/2) (granular.rft_zeta_N_per_m3)
    zeta = alpha / (_A00 + _A10 + _B01 + _B11 + _B_11)
    yielding = depth >= el[i, S.EL_FRONTIER]
    front = max(el[i, S.EL_FRONTIER], depth)
    el[i, S.EL_FRONTIER] = front
    unload = min(max(1.0 - (front - depth) / ELASTIC_DEPTH_M, 0.0), 1.0)
    vx, vy, vz = el[i, S.EL_WORLD_VEL], el[i, S.EL_WORLD_VEL + 1], el[i, S.EL_WORLD_VEL + 2]
    beta = gamma = 0.0
    if horizontal or rft_vertical:
        beta, gamma = _rft_angles(vx, vy, vz, el[i, S.EL_WORLD_NRM], el[i, S.EL_WORLD_NRM + 1],
                                  el[i, S.EL_WORLD_NRM + 2])
    area = el[i, S.EL_AREA]
    if rft_vertical:
        if yielding:
            az = (_A00 + _A10 * math.cos(2 * beta) + _B01 * math.sin(gamma)
                  + _B11 * math.sin(2 * beta + gamma) + _B_11 * math.sin(-2 * beta + gamma))
            el[i, S.EL_COEF_Z] = max(az, 0.0)
        fz = zeta * depth * area * el[i, S.EL_COEF_Z] * unload
    else:
        fz = alpha * depth * area * abs(el[i, S.EL_WORLD_NRM + 2]) * unload
    fx = fy = 0.0
    if horizontal:
        px, py = el[i, S.EL_WORLD_POS], el[i, S.EL_WORLD_POS + 1]
        if math.isnan(el[i, S.EL_ANCHOR]):
            el[i, S.EL_ANCHOR], el[i, S.EL_ANCHOR + 1] = px, py
        ax = (_C01 * math.cos(gamma) + _C11 * math.cos(2 * beta + gamma)
              + _C_11 * math.cos(-2 * beta + gamma) + _D10 * math.sin(2 * beta))
        f_max = abs(ax) * zeta * depth * area
        sx, sy = px - el[i, S.EL_ANCHOR], py - el[i, S.EL_ANCHOR + 1]
        slip_len = math.hypot(sx, sy)
        k = f_max / ELASTIC_SLIP_M
        if k * slip_len > f_max:          # the anchor slides: plastic flow at the cap
            scale = ELASTIC_SLIP_M / max(slip_len, 1e-300)
            sx *= scale
            sy *= scale
        el[i, S.EL_ANCHOR], el[i, S.EL_ANCHOR + 1] = px - sx, py - sy
        fx, fy = -k * sx, -k * sy
    return fx, fy, fz


@njit(cache=True)
def _apply_element_wrench(v, el, eli, i, fx, fy, fz):
    """Add element ``i``'s force and its torque about its body's centre of mass to ``xfrc``."""
    b = eli[i, S.ELI_BODY]
    rx = el[i, S.EL_WORLD_POS] - v.xipos[b, 0]
    ry = el[i, S.EL_WORLD_POS + 1] - v.xipos[b, 1]
    rz = el[i, S.EL_WORLD_POS + 2] - v.xipos[b, 2]
    v.xfrc[b, 0] += fx
    v.xfrc[b, 1] += fy
    v.xfrc[b, 2] += fz
    v.xfrc[b, 3] += ry * fz - rz * fy
    v.xfrc[b, 4] += rz * fx - rx * fz
    v.xfrc[b, 5] += rx * fy - ry * fx


@njit(cache=True)
def granular_substep(v, el, eli, prm, led):
    """Bed forces on every element at the current state, written into ``xfrc`` (zeroed first).

    Updates the elements' frontier/anchor/coefficient in place, writes each force (N) to
    EL_FORCE, then to EL_PENDING, and books its work (J) over the previous half-step (the pending
    force) plus this half-step: led[LED_SUBSTRATE] (all elements) and LED_SUBSTRATE + 1 + side
    (hind-foot elements). The bed spans P_BED_X_MIN <= x <= P_BED_X_MAX. Same mathematics as
    ``granular.granular_forces``.
    """
    half_dt = 0.5 * prm[S.P_DT]
    v.xfrc[:, :] = 0.0
    for i in range(el.shape[0]):
        _element_kinematics(v, el, eli, i)
        vx, vy, vz = el[i, S.EL_WORLD_VEL], el[i, S.EL_WORLD_VEL + 1], el[i, S.EL_WORLD_VEL + 2]
        work = half_dt * (el[i, S.EL_PENDING] * vx + el[i, S.EL_PENDING + 1] * vy + el[i, S.EL_PENDING + 2] * vz)
        fx = fy = fz = 0.0
        depth = prm[S.P_SURFACE_Z] - el[i, S.EL_WORLD_POS + 2]
        if depth > 0.0 and prm[S.P_BED_X_MIN] <= el[i, S.EL_WORLD_POS] <= prm[S.P_BED_X_MAX]:
            fx, fy, fz = _bed_force(el, i, depth, prm)
        else:                               # out of the bed: its memory is cleared
            el[i, S.EL_FRONTIER] = 0.0
            el[i, S.EL_COEF_Z] = 0.0
            el[i, S.EL_ANCHOR] = np.nan
            el[i, S.EL_ANCHOR + 1] = np.nan
        el[i, S.EL_FORCE], el[i, S.EL_FORCE + 1], el[i, S.EL_FORCE + 2] = fx, fy, fz
        work += half_dt * (fx * vx + fy * vy + fz * vz)
        led[S.LED_SUBSTRATE] += work
        side = eli[i, S.ELI_HIND_SIDE]
        if side >= 0:
            led[S.LED_SUBSTRATE + 1 + side] += work
        _apply_element_wrench(v, el, eli, i, fx, fy, fz)
    el[:, S.EL_PENDING:S.EL_PENDING + 3] = el[:, S.EL_FORCE:S.EL_FORCE + 3]


# ---------------------------------------------------------------------------------------------
# tendon and strut (tendon.slider_force_N, tendon.strut_slack_step)
@njit(cache=True)
def tendon_path_m(v, tn, tni, s):
    """Path length sum_i r_i theta_i of tendon ``s`` (0 R, 1 L) at the current qpos, m."""
    path = 0.0
    for j in range(4):
        path += tn[s, S.TN_COEF + j] * v.qpos[tni[s, S.TNI_QPOS + j]]
    return path


@njit(cache=True)
def strut_substep(v, tn, tni, led, prm, first_muscle):
    """Move each tendon's slack length toward its strut command (before ``mj_step1``, joints
    fixed) and book the work: the muscle's into the ledger's muscle ``first_muscle + s``, the
    slider's share into the tendon loss. Same mathematics as ``tendon.strut_slack_step``."""
    k, f_max, gain, max_step = prm[S.P_K_TENDON], prm[S.P_STRUT_F_MAX], prm[S.P_STRUT_GAIN], prm[S.P_STRUT_MAX_STEP]
    n_muscles = (led.shape[0] - S.LED_MUSCLE_POS) // 2
    for s in range(2):
        s0 = tn[s, S.TN_SLACK]
        L = tendon_path_m(v, tn, tni, s)
        step = min(max(gain * (tn[s, S.TN_TARGET] - s0), -max_step), max_step)   # bounded strut speed
        s1 = max(s0 + step, L - f_max / k)                  # the strut yields at f_max
        if s1 == s0:
            continue
        x0 = max(L - s0, 0.0)
        x1 = max(L - s1, 0.0)
        d_el = 0.5 * k * (x1 * x1 - x0 * x0)
        loss = tn[s, S.TN_PREV_F_LOSS] * (s1 - s0)
        w = d_el - loss
        if w > 0.0:
            led[S.LED_MUSCLE_POS + first_muscle + s] += w
        else:
            led[S.LED_MUSCLE_POS + n_muscles + first_muscle + s] += w
        led[S.LED_TENDON] += loss
        tn[s, S.TN_PREV_E_EL] += d_el          # the elastic work booked next is the joints' share only
        tn[s, S.TN_SLACK] = s1
        v.lengthspring[tni[s, S.TNI_ID], 1] = s1


@njit(cache=True)
def tendon_substep(v, tn, tni, led, prm):
    """Tendon slider force into ``qfrc_applied`` (zeroed first) and its work bookkeeping: the
    ledger's tendon loss, elastic and per-tendon positive work. Stretch = ten_length - slack (m).
    Same mathematics as ``tendon.slider_force_N``."""
    k, eta, half_dt = prm[S.P_K_TENDON], prm[S.P_ETA], 0.5 * prm[S.P_DT]
    apply_loss = prm[S.P_TENDON_LOSS] != 0.0
    v.qfrc_applied[:] = 0.0
    kf = prm[S.P_SLIDER_RATIO] * k
    for s in range(2):
        x = v.ten_length[tni[s, S.TNI_ID]] - tn[s, S.TN_SLACK]
        xd = v.ten_velocity[tni[s, S.TNI_ID]]
        xpos = max(x, 0.0)
        f = 0.0
        if apply_loss:
            bound = eta * k * xpos
            trial = kf * (x - tn[s, S.TN_SLIDER_ANCHOR])
            f = min(max(trial, -bound), bound)
            tn[s, S.TN_SLIDER_ANCHOR] = x - f / kf
            if f != 0.0:
                for j in range(4):
                    v.qfrc_applied[tni[s, S.TNI_DOF + j]] -= tn[s, S.TN_COEF + j] * f
        w_loss = -half_dt * (tn[s, S.TN_PREV_F_LOSS] + f) * xd
        e_el = 0.5 * k * xpos * xpos
        _book_tendon_work(led, s, w_loss, tn[s, S.TN_PREV_E_EL] - e_el)
        tn[s, S.TN_PREV_F_LOSS] = f
        tn[s, S.TN_PREV_E_EL] = e_el


@njit(cache=True)
def _book_tendon_work(led, s, w_loss, w_el):
    led[S.LED_TENDON] += w_loss
    led[S.LED_TENDON + 1] += w_el
    led[S.LED_TENDON + 2 + s] += max(w_el + w_loss, 0.0)


# ---------------------------------------------------------------------------------------------
# work of MuJoCo's own forces over a step
@njit(cache=True)
def actuator_work(v, act, act_dof, v0, led, dt):
    """Positive and negative work of each servo over the step: the force MuJoCo integrated,
    F - kv (v1 - v0) with the damping taken implicitly, except for a servo whose force is
    clamped at its limit (no velocity derivative then)."""
    n_muscles = (led.shape[0] - S.LED_MUSCLE_POS) // 2
    v1 = v.qvel
    for a in range(act_dof.shape[0]):
        j = act_dof[a]
        kv = act[a, S.ACT_KV] if abs(v.actuator_force[a]) < act[a, S.ACT_FMAX] else 0.0
        f = v.actuator_force[a] - kv * (v1[j] - v0[j])
        w = f * 0.5 * (v0[j] + v1[j]) * dt
        if w > 0.0:
            led[S.LED_MUSCLE_POS + a] += w
        else:
            led[S.LED_MUSCLE_POS + n_muscles + a] += w


@njit(cache=True)
def generalized_work(v, v0, led, dt):
    """Work of the constraint forces (contacts, limits) and of passive joint damping over the step
    (J), with the damping taken implicitly as MuJoCo integrates it."""
    v1 = v.qvel
    wc = 0.0
    wd = 0.0
    for j in range(v0.shape[0]):
        vm = 0.5 * (v0[j] + v1[j])
        wc += v.qfrc_constraint[j] * vm
        wd += (v.qfrc_damper[j] - v.dof_damping[j] * (v1[j] - v0[j])) * vm
    led[S.LED_GENERALIZED] += wc * dt
    led[S.LED_GENERALIZED + 1] += wd * dt


# ---------------------------------------------------------------------------------------------
# settling the ledger at the end of a control step
@njit(cache=True)
def settle_pending_work(mj, el, eli, tn, tni, led, prm):
    """Book the pending second half-step of work with the current state, so that the ledger is
    exact at this instant: the tendon slider's (its last force with the current stretch rate),
    the springs' (elastic energy now) and the bed's (each element's pending force with its
    current velocity); refreshes the elements' world state. Idempotent until the next substep.
    Call after positions/velocities are brought up to date (``step.finish_step``)."""
    v = mj_views(mj)
    half = 0.5 * prm[S.P_DT]
    k = prm[S.P_K_TENDON]
    for t in range(2):
        x = v.ten_length[tni[t, S.TNI_ID]] - tn[t, S.TN_SLACK]
        xd = 0.0
        for j in range(4):
            xd += tn[t, S.TN_COEF + j] * v.qvel[tni[t, S.TNI_DOF + j]]
        w_loss = -half * tn[t, S.TN_PREV_F_LOSS] * xd
        xp = max(x, 0.0)
        e_el = 0.5 * k * xp * xp
        _book_tendon_work(led, t, w_loss, tn[t, S.TN_PREV_E_EL] - e_el)
        tn[t, S.TN_PREV_F_LOSS] = 0.0
        tn[t, S.TN_PREV_E_EL] = e_el
    for i in range(el.shape[0]):
        _element_kinematics(v, el, eli, i)
    if prm[S.P_GRANULAR] != 0.0:
        for i in range(el.shape[0]):
            w = half * (el[i, S.EL_PENDING] * el[i, S.EL_WORLD_VEL]
                        + el[i, S.EL_PENDING + 1] * el[i, S.EL_WORLD_VEL + 1]
                        + el[i, S.EL_PENDING + 2] * el[i, S.EL_WORLD_VEL + 2])
            if w != 0.0:
                led[S.LED_SUBSTRATE] += w
                if eli[i, S.ELI_HIND_SIDE] >= 0:
                    led[S.LED_SUBSTRATE + 1 + eli[i, S.ELI_HIND_SIDE]] += w
            for r in range(3):
                el[i, S.EL_PENDING + r] = 0.0


# ---------------------------------------------------------------------------------------------
# servo switching (not a law: the control of which servos act)
@njit(cache=True)
def set_swing_servos(mj, act, servo_ids, servo_gains, loaded):
    """Turn each side's swing servos (``servo_ids`` (2, 3), gains ``servo_gains`` (2, 3, [kp, kv]))
    off while ``loaded[side]`` and on otherwise: MuJoCo's gain and bias and the bookkeeping's kv."""
    v = mj_views(mj)
    for s in range(2):
        on = 0.0 if loaded[s] else 1.0
        for j in range(servo_ids.shape[1]):
            a = servo_ids[s, j]
            kp, kv = servo_gains[s, j, 0], servo_gains[s, j, 1]
            v.gainprm[a, 0] = kp * on
            v.biasprm[a, 1] = -kp * on
            v.biasprm[a, 2] = -kv * on
            act[a, S.ACT_KV] = kv * on
