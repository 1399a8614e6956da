"""The animal's gait as the oscillator prior: Table 2 kinematics, by inverse kinematics on the model.

Method. For a substrate's Table 2 means (or the mean of both substrates, ``"shared"``, the prior
every task uses) the right hind limb is posed at four or five keyframes of the stance-warped phase psi
(``envs.cpg.stance_phase``): touchdown (psi = 0), mid-stance (pi/2), takeoff (pi) and, by the
``swing`` style, mid-swing (3 pi/2; "mid") or early and late swing (5 pi/4, 7 pi/4; "lifted").
At each keyframe a least-squares fit (``scipy.optimize.least_squares``, 1 cm weighed
as 1 rad) finds hip adduction, hip protraction and ankle with the trunk at the paper's pelvis
height and pitch and the knee at the paper's interior angle, such that

* in stance the digit tip T is on the ground (in sand at the depth of the Appendix's rotation
  model, 0, 0.71 and 1 cm; the shared prior at half of it), at the stance sweep's fore-aft position relative
  to the hip, and the hip-to-tip line makes the paper's sprawl angle in the posterior view;
* at touchdown the foot (MP -> T, toes straight) makes the paper's touchdown foot angle;
* "mid": in mid-swing the tip is ``SWING_CLEARANCE_M`` above the ground under the hip, knee at
  its mid-stance angle (the v2 tasks' prior, ``animal_refined``, was refined from this);
* "lifted": in early and late swing the digit tip is ``SWING_CLEARANCE_M`` above the ground,
  half the stance sweep behind and ahead of the hip, with the ankle and MP joint at least as high
  (the knee free): the whole foot is lifted, not only the toes. The two keyframes are fitted
  together with a small cost on the second harmonics (``SWING_SMOOTHING``), so that the curve
  through them does not swing the joints far past them.

The servos are compliant (a muscle's stiffness, ``model.builder.ACTUATOR_GAINS``), so a target
equal to the posture sags under the body's weight. The mid-stance targets of hip and knee are
therefore the posture plus the offset that holds it against a vertical force of the paper's
mid-stance ground reaction force (0.3 N, Appendix): inverse statics, kp (target - q) + J^T F = 0.

The stance sweep is the distance the body travels over the planted tip, stride length x duty
factor (Table 2), centred on the hip. Knee keyframes: touchdown knee angle at touchdown, lowest
knee angle at mid-stance, highest at takeoff (Table 2; the paper reports the extremes, not
their times: assigning them to mid-stance and takeoff follows Fig. 6's knee course). The ankle
command sets the strut in series with the tendon (``C.STRUT_COMMAND``): it is held at the
touchdown ankle angle all cycle, so the tendon is slack-free at touchdown (the paper's
Appendix: "dl = 0 at touchdown") and the strut is isometric in stance, the paper's strut-spring
(Fig. 7B); everything else about the ankle is for the policy to learn. Each joint's
keyframes, interpolated exactly by c + a cos psi + b sin psi + a2 cos 2 psi (four keyframes) or
with + b2 sin 2 psi (five), and the mirror-image left limb give a Fourier gait (``envs.cpg``).

The fore limbs are not in the paper. They follow the same construction with assumed numbers:
fore foot on the ground at the model's fore sprawl, a stance sweep of ``FORE_SWEEP_SHARE`` of
the hind sweep (the fore limb is about half as long), elbow kept straight-ish at 0, and a
swing clearance of half the hind one at the swing keyframes. Stride frequency and duty factor are Table 2's.

Every number this prior fixes is "prior-constrained" in the report (``PRIOR_TABLE2_KEYS``).
"""
from __future__ import annotations

import copy
import functools
import math

import mujoco
import numpy as np
from scipy.optimize import least_squares

from terrainrun.model import constants as C

SUBSTRATES = ("shared", "solid", "granular")
SWING_CLEARANCE_M = 0.010      # swing-keyframe tip height (assumed: the paper gives no swing kinematics)
SWING_REACH_SHARE = 0.5        # "lifted": early/late-swing tip behind/ahead of the hip, share of the half sweep
SWING_SMOOTHING = 1.0          # "lifted": weight per rad of second harmonic against 1 cm of swing-foot error
FORE_SWEEP_SHARE = 0.4         # fore stance sweep / hind stance sweep (assumed)
FORE_SWING_CLEARANCE_M = 0.005
MIDSTANCE_FORCE_N = 0.3        # hind-foot ground reaction force at mid-stance (Appendix; li2012.json)
# Table 2 entries the prior sets (the report marks them "prior-constrained")
PRIOR_TABLE2_KEYS = ("stride_frequency_Hz", "duty_factor", "mean_pelvis_height_cm", "mean_trunk_pitch_deg",
                     "touchdown_knee_angle_deg", "lowest_knee_angle_deg", "highest_knee_angle_deg",
                     "knee_extension_stance_deg", "mean_leg_sprawl_angle_stance_deg",
                     "touchdown_foot_angle_deg", "stride_length_m")
# swing styles: "mid" (one mid-swing keyframe lifting the digit tip; v2's registered prior was
# refined from it) and "lifted" (early- and late-swing keyframes lifting the whole foot; v3's)
SWINGS = ("mid", "lifted")
KEYFRAME_PSI = {"mid": (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi),
                "lifted": (0.0, 0.5 * math.pi, math.pi, 1.25 * math.pi, 1.75 * math.pi)}


def fourier_basis(psis) -> np.ndarray:
    """Rows (1, cos psi, sin psi, cos 2psi, sin 2psi) at ``psis`` (rad): a Fourier gait's joint
    targets at those phases are ``fourier_basis(psis) @ coef``."""
    psis = np.asarray(psis, float)
    return np.stack([np.ones_like(psis), np.cos(psis), np.sin(psis), np.cos(2 * psis), np.sin(2 * psis)], axis=-1)



def _table2() -> dict:
    from terrainrun.reference import load_li2012
    return load_li2012()["gait_table2"]


def paper_targets(substrate: str = "shared") -> dict:
    """The Table 2 means the prior is built from, SI units (m, rad, Hz). ``"shared"`` is the mean
    of the solid and granular means."""
    if substrate not in SUBSTRATES:
        raise ValueError(f"substrate has value {substrate!r}; allowed: {SUBSTRATES}")
    t2 = _table2()
    w = {"solid": 0.0, "granular": 1.0, "shared": 0.5}[substrate]     # weight of the sand depth

    def mean(key: str) -> float:
        solid, gran = t2[key][0][0], t2[key][1][0]
        return {"solid": solid, "granular": gran, "shared": 0.5 * (solid + gran)}[substrate]

    return {"frequency_Hz": mean("stride_frequency_Hz"), "duty_factor": mean("duty_factor"),
            "stride_length_m": mean("stride_length_m"),
            "pelvis_height_m": mean("mean_pelvis_height_cm") / 100.0,
            "trunk_pitch_rad": math.radians(mean("mean_trunk_pitch_deg")),
            "knee_interior_rad": [math.radians(mean(k)) for k in
                                  ("touchdown_knee_angle_deg", "lowest_knee_angle_deg", "highest_knee_angle_deg")],
            "sprawl_rad": math.radians(mean("mean_leg_sprawl_angle_stance_deg")),
            "touchdown_foot_angle_rad": math.radians(mean("touchdown_foot_angle_deg")),
            "tip_depth_m": [w * d for d in _granular_tip_depth_m()]}


def _granular_tip_depth_m() -> list[float]:
    """Digit-tip depth in sand at touchdown, mid-stance and takeoff, m: the Appendix's rotation
    model, |z| = |z|max sin(omega t) with omega t = 0, pi/4, pi/2 (|z|max = 1 cm)."""
    from terrainrun.reference import load_li2012
    z_max = load_li2012()["granular_foot_rotation_model"]["max_foot_depth_cm"] / 100.0
    return [z_max * math.sin(a) for a in (0.0, 0.25 * math.pi, 0.5 * math.pi)]


class _Poser:
    """The default animal's model, posed by root height/pitch and limb joint angles."""

    def __init__(self):
        from terrainrun.sim import LizardSim
        self.sim = LizardSim(None, terrain="solid")
        self.model, self.data = self.sim.model, self.sim.data
        m = self.model
        self.qadr = {j: int(m.jnt_qposadr[m.joint(C.joint(j, "R")).id]) for j in C.HIND_JOINTS + C.FORE_JOINTS}
        self.site = {n: m.site(C.marker_site(n)).id for n in ("H", "A", "MP", "T")}
        self.tip_r = float(m.geom_size[m.geom(C.hind_foot_geoms("R")[-1]).id][0])
        ff = m.geom(C.fore_foot_geoms("R")[0]).id
        self.fore_geom, self.fore_r = ff, float(m.geom_size[ff][0])
        self.shoulder_body = m.body("upperarm_R").id
        self.hip_body = m.body("thigh_R").id

    def pose(self, pelvis_m: float, pitch_rad: float, joints: dict) -> None:
        """Trunk pitched nose-up by ``pitch_rad`` with the hip at ``pelvis_m``; joints in rad."""
        m, d = self.model, self.data
        d.qpos[:] = m.qpos0
        d.qpos[3:7] = (math.cos(pitch_rad / 2), 0.0, -math.sin(pitch_rad / 2), 0.0)
        for name, value in joints.items():
            d.qpos[self.qadr[name]] = value
        mujoco.mj_kinematics(m, d)
        d.qpos[2] += pelvis_m - d.xpos[self.hip_body, 2]
        mujoco.mj_kinematics(m, d)

    def hold_offsets(self, force_N: float) -> dict:
        """Servo target offsets (rad) that hold the current pose against a vertical ground force
        of ``force_N`` on the digit tip: kp (target - q) + J^T F = 0 for hip and knee (the
        ankle's moment is the tendon's, through the strut). Vertical, not along the leg as in the
        paper's Appendix: a force through the hip needs no hip moment, and the body's weight is
        what the servos must carry."""
        m, d = self.model, self.data
        e = np.array([0.0, 0.0, 1.0])
        jac = np.zeros((3, m.nv))
        mujoco.mj_comPos(m, d)          # the Jacobian needs the com-based dof frames
        mujoco.mj_jacSite(m, d, jac, None, self.site["T"])
        tau = jac.T @ (force_N * e / np.linalg.norm(e))
        out = {}
        for name in ("hip_add", "hip_flex", "knee"):
            dof = int(m.jnt_dofadr[m.joint(C.joint(name, "R")).id])
            kp = float(m.actuator_gainprm[m.actuator(C.actuator(name, "R")).id, 0])
            out[name] = -float(tau[dof]) / kp
        return out

    def fore_tip(self) -> np.ndarray:
        """World position of the fore foot's distal end, m."""
        d, g = self.data, self.fore_geom
        half = float(self.model.geom_size[g][1])
        return d.geom_xpos[g] + half * d.geom_xmat[g].reshape(3, 3)[:, 2]


def _solve(poser: _Poser, fixed: dict, free: tuple, residual_fn, pelvis_m: float, pitch_rad: float,
           start: dict | None = None):
    """Least squares over the ``free`` joints (within their ranges), the others ``fixed``; started
    from ``start`` (the previous keyframe) and from three points of the ranges; the best fit."""
    m = poser.model
    ids = [m.joint(C.joint(n, "R")).id for n in free]
    lo, hi = m.jnt_range[ids, 0], m.jnt_range[ids, 1]

    def residual(x):
        poser.pose(pelvis_m, pitch_rad, {**fixed, **dict(zip(free, x))})
        return residual_fn(poser)

    starts = [lo + f * (hi - lo) for f in (0.5, 0.25, 0.75)]
    if start is not None:
        starts.insert(0, np.clip([start[n] for n in free], lo + 1e-6, hi - 1e-6))
    fits = [least_squares(residual, x0=x0, bounds=(lo, hi), xtol=1e-10, ftol=1e-10) for x0 in starts]
    fit = min(fits, key=lambda f: f.cost)     # several starts: the limb has local minima at the bounds
    residual(fit.x)
    return {**fixed, **dict(zip(free, map(float, fit.x)))}, float(np.max(np.abs(fit.fun)))


def _sprawl(hip: np.ndarray, tip: np.ndarray) -> float:
    """Hip-to-tip angle below the horizontal in the posterior view, rad (Table 2's sprawl)."""
    v = tip - hip
    return math.atan2(-v[2], abs(v[1]))


def hind_keyframes(substrate: str = "shared", swing: str = "mid") -> dict:
    """Right hind joint angles (rad) at touchdown, mid-stance, takeoff and the swing keyframes of
    ``swing`` (``KEYFRAME_PSI``), and the worst fit residual (m as cm-weighted, rad). See the
    module docstring for the constraints."""
    _check_swing(swing)
    t, p = paper_targets(substrate), _poser()
    half_sweep = 0.5 * t["stride_length_m"] * t["duty_factor"]
    knee = [k - math.pi / 2 for k in t["knee_interior_rad"]]    # knee 0 = 90 deg interior
    frames, worst = [], 0.0

    def stance(dx_m, depth_m, foot_angle=None):
        def res(q):
            hip, tip, mp = (q.data.site_xpos[q.site[n]] for n in ("H", "T", "MP"))
            r = [(tip[2] - q.tip_r + depth_m) * 100.0, (tip[0] - hip[0] - dx_m) * 100.0,
                 _sprawl(hip, tip) - t["sprawl_rad"]]
            if foot_angle is not None:
                r.append(math.atan2(mp[2] - tip[2], tip[0] - mp[0]) - foot_angle)
            return r
        return res

    z = t["tip_depth_m"]
    specs = [(knee[0], stance(half_sweep, z[0], t["touchdown_foot_angle_rad"])), (knee[1], stance(0.0, z[1])),
             (knee[2], stance(-half_sweep, z[2]))]
    for k, res in specs:
        q, err = _solve(p, {"knee": k}, ("hip_add", "hip_flex", "ankle"), res, t["pelvis_height_m"],
                        t["trunk_pitch_rad"], frames[-1] if frames else None)
        frames.append(q)
        worst = max(worst, err)
    # mid-stance carries the paper's ground force (half-sine in stance: zero at touchdown/takeoff)
    p.pose(t["pelvis_height_m"], t["trunk_pitch_rad"], frames[1])
    hold = p.hold_offsets(MIDSTANCE_FORCE_N)

    if swing == "mid":
        q, err = _solve(p, {"knee": knee[1], "ankle": frames[0]["ankle"]}, ("hip_add", "hip_flex"), _mid_swing,
                        t["pelvis_height_m"], t["trunk_pitch_rad"], frames[1])
        frames.append(q)
        worst = max(worst, err)
    targets = [dict(f) for f in frames]
    targets[1].update({j: frames[1][j] + hold[j] for j in hold})
    if swing == "lifted":
        for dx in (-SWING_REACH_SHARE * half_sweep, SWING_REACH_SHARE * half_sweep):
            q, _ = _solve(p, {"ankle": frames[0]["ankle"]}, ("hip_add", "hip_flex", "knee"),
                          _swing_residual(dx, knee[1]), t["pelvis_height_m"], t["trunk_pitch_rad"], frames[-1])
            frames.append(q)
        frames[3:], err = _smooth_swing(p, t, targets, frames[3:], half_sweep)
        worst = max(worst, err)
    targets += [dict(f) for f in frames[len(targets):]]
    return {"frames": frames, "targets_rad": targets, "hold_offsets_rad": hold,
            "worst_residual": worst, "targets": t}


def _smooth_swing(p: _Poser, t: dict, stance_targets: list, starts: list, half_sweep_m: float):
    """The "lifted" swing keyframes refit together: the foot constraints of ``_swing_residual``
    (without its knee term) at both, plus ``SWING_SMOOTHING`` x the second-harmonic coefficients
    of hip adduction, hip protraction and knee through all five keyframes, so that the exact
    interpolation does not swing the knee far past its keyframes (the harmonic through
    separately solved keyframes flexed it to -0.65 rad between them, both at -0.19). Returns the
    two frames and the worst foot residual."""
    joints, ankle = ("hip_add", "hip_flex", "knee"), starts[0]["ankle"]
    ids = [p.model.joint(C.joint(n, "R")).id for n in joints]
    lo, hi = np.tile(p.model.jnt_range[ids, 0], 2), np.tile(p.model.jnt_range[ids, 1], 2)
    basis = fourier_basis(KEYFRAME_PSI["lifted"])
    dxs = (-SWING_REACH_SHARE * half_sweep_m, SWING_REACH_SHARE * half_sweep_m)

    def residual(x):
        r = []
        for k, dx in enumerate(dxs):
            pose = {"ankle": ankle, **dict(zip(joints, x[3 * k:3 * k + 3]))}
            p.pose(t["pelvis_height_m"], t["trunk_pitch_rad"], pose)
            r += _swing_residual(dx, None)(p)
        for i, j in enumerate(joints):
            coef = np.linalg.solve(basis, [*(f[j] for f in stance_targets), x[i], x[3 + i]])
            r += [SWING_SMOOTHING * coef[3], SWING_SMOOTHING * coef[4]]
        return r

    x0 = np.clip([f[j] for f in starts for j in joints], lo + 1e-6, hi - 1e-6)
    fit = least_squares(residual, x0=x0, bounds=(lo, hi), xtol=1e-10, ftol=1e-10)
    frames = [{"ankle": ankle, **{j: float(fit.x[3 * k + i]) for i, j in enumerate(joints)}} for k in range(2)]
    return frames, float(np.max(np.abs(fit.fun[:8])))


def _check_swing(swing: str) -> None:
    if swing not in SWINGS:
        raise ValueError(f"swing has value {swing!r}; allowed: {SWINGS}")


def _mid_swing(q):
    """Mid-swing keyframe of the "mid" swing: the tip ``SWING_CLEARANCE_M`` up, under the hip."""
    hip, tip = q.data.site_xpos[q.site["H"]], q.data.site_xpos[q.site["T"]]
    return [(tip[2] - q.tip_r - SWING_CLEARANCE_M) * 100.0, (tip[0] - hip[0]) * 100.0]


def _swing_residual(dx_m: float, knee_rad: float | None):
    """Swing keyframe: tip ``SWING_CLEARANCE_M`` up at ``dx_m`` ahead of the hip, ankle and MP no
    lower (one-sided), the knee weakly (0.1 per rad) held at ``knee_rad`` (None: free)."""
    def res(q):
        hip, tip = q.data.site_xpos[q.site["H"]], q.data.site_xpos[q.site["T"]]
        lift = [min(0.0, q.data.site_xpos[q.site[n], 2] - tip[2]) * 100.0 for n in ("A", "MP")]
        r = [(tip[2] - q.tip_r - SWING_CLEARANCE_M) * 100.0, (tip[0] - hip[0] - dx_m) * 100.0, *lift]
        if knee_rad is not None:
            r.append(0.1 * (q.data.qpos[q.qadr["knee"]] - knee_rad))
        return r
    return res


def fore_keyframes(substrate: str = "shared", swing: str = "mid") -> dict:
    """Right fore joint angles (rad) at the keyframes of ``swing`` (assumed numbers, module docstring)."""
    _check_swing(swing)
    t, p = paper_targets(substrate), _poser()
    half_sweep = FORE_SWEEP_SHARE * 0.5 * t["stride_length_m"] * t["duty_factor"]
    frames, worst = [], 0.0
    reach = SWING_REACH_SHARE * half_sweep
    swings = ([(0.0, FORE_SWING_CLEARANCE_M)] if swing == "mid" else
              [(-reach, FORE_SWING_CLEARANCE_M), (reach, FORE_SWING_CLEARANCE_M)])
    for dx, clearance in [(half_sweep, 0.0), (0.0, 0.0), (-half_sweep, 0.0), *swings]:
        def res(q, dx=dx, clearance=clearance):
            tip, sh = q.fore_tip(), q.data.xpos[q.shoulder_body]
            return [(tip[2] - q.fore_r - clearance) * 100.0, (tip[0] - sh[0] - dx) * 100.0]
        q, err = _solve(p, {"elbow": 0.0}, ("shoulder_add", "shoulder_flex"), res, t["pelvis_height_m"],
                        t["trunk_pitch_rad"], frames[-1] if frames else None)
        frames.append(q)
        worst = max(worst, err)
    return {"frames": frames, "worst_residual": worst}


def swing_clearance_m(gait: dict, substrate: str = "shared", n: int = 9) -> float:
    """Lowest height above the ground, m, of the right hind ankle, MP joint and digit tip (less the
    tip's radius) over the gait's early-to-late swing (psi in [5 pi/4, 7 pi/4], ``n`` points), the
    limb posed kinematically at the paper's pelvis height and pitch: whether the prior lifts the
    whole foot. ``gait`` is a ``cpg.load_gait`` mapping."""
    t, p = paper_targets(substrate), _poser()
    lowest = math.inf
    for basis in fourier_basis(np.linspace(1.25 * math.pi, 1.75 * math.pi, n)):
        q = {j: float(np.dot(gait["joints"][j], basis)) for j in C.HIND_ACTUATED}
        p.pose(t["pelvis_height_m"], t["trunk_pitch_rad"], q)
        lowest = min(lowest, min(float(p.data.site_xpos[p.site[s], 2]) for s in ("A", "MP", "T")) - p.tip_r)
    return lowest


@functools.lru_cache(maxsize=1)
def _poser() -> _Poser:
    return _Poser()


def _harmonic(values, swing: str) -> list[float]:
    """[c, a, b, a2, b2] of c + a cos psi + b sin psi + a2 cos 2psi + b2 sin 2psi through the
    keyframes at ``KEYFRAME_PSI[swing]``: four values give four coefficients (b2 = 0), five give
    five; exact either way."""
    if swing == "mid":          # psi = 0, pi/2, pi, 3pi/2 in closed form
        td, ms, to, sw = values
        return [0.25 * (td + ms + to + sw), 0.5 * (td - to), 0.5 * (ms - sw), 0.25 * (td - ms + to - sw), 0.0]
    return [float(c) for c in np.linalg.solve(fourier_basis(KEYFRAME_PSI[swing]), np.asarray(values, float))]



@functools.lru_cache(maxsize=len(SUBSTRATES) * len(SWINGS))
def _animal_gait(substrate: str, swing: str) -> dict:
    hind, fore = hind_keyframes(substrate, swing), fore_keyframes(substrate, swing)
    joints = {j: _harmonic([f[j] for f in hind["targets_rad"]], swing) for j in C.HIND_ACTUATED}
    joints["ankle"] = [hind["frames"][0]["ankle"], 0.0, 0.0, 0.0, 0.0]        # strut held at touchdown length
    joints.update({j: _harmonic([f[j] for f in fore["frames"]], swing) for j in C.FORE_ACTUATED})
    t = hind["targets"]
    lifted = "" if swing == "mid" else ", swing lifting the whole foot"
    return {"frequency_Hz": t["frequency_Hz"], "duty_factor": t["duty_factor"], "joints": joints,
            "source": f"Li et al. 2012 Table 2 ({substrate}), inverse kinematics (terrainrun.envs.animal_gait){lifted}",
            "keyframes": {"hind": hind["frames"], "fore": fore["frames"]},
            "worst_residual": max(hind["worst_residual"], fore["worst_residual"])}


def animal_gait(substrate: str = "shared", swing: str = "mid") -> dict:
    """The prior as a gait mapping for ``cpg_gait`` (``envs.cpg.load_gait``), a new dict (the
    inverse kinematics runs once per substrate and swing)."""
    _check_swing(swing)
    return copy.deepcopy(_animal_gait(substrate, swing))
