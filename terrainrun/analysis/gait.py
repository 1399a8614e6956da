"""Gait and kinematic variables of Table 2, measured the way Li, Hsieh & Goldman (2012) did.

Methods ("Three-dimensional kinematics"), as implemented here:

* markers sampled at 500 Hz are low-pass filtered with a Butterworth filter, cutoff 75 Hz,
  order 4, applied forward and backward (``scipy.signal.filtfilt``: zero phase lag);
* the right hind (RH) foot touches down / takes off when its vertical ground force
  ``foot_force_N[:, 0]`` crosses 5% of body weight, debounced (stances shorter than 10 ms are
  dropped, force drop-outs shorter than 20 ms are bridged) so that contact chatter is ignored;
  crossing times are interpolated linearly between samples (``training.gait_events``, which the
  training's measurements use too);
* on granular media the paper defined takeoff kinematically, "when the knee began to flex
  following extension" (the hind foot was hidden by grains): the first local maximum of the
  knee angle H-K-A after its post-touchdown minimum; both takeoffs and duty factors are reported,
  and the paper's choice (force on solid, knee on granular) is the one used for "stance";
* a stride runs between successive RH touchdowns and is resampled to 0-100% (101 points);
  lateral quantities (CoM lateral position, sprawl in the posterior view) are taken normal to
  the stride's running direction (its net CoM displacement; +x for a straight run);
* the CoM of the kinematics is the CoM *marker* (the paper's painted trunk point), not the
  whole-body centre of mass (that one is used for the energetics);
* the touchdown foot angle is the angle of the fourth toe, MP -> T, below the horizontal. The
  paper (Methods) placed "the metatarsal-phalangeal joint (MP), distal end of the proximal
  phalanx (PP), and digit tip (T) of the fourth toe", and (Results) "The touchdown foot angle
  (measured along the fourth toe) was theta_touchdown = 12 +- 4 deg relative to the surface".
  The whole foot's ankle -> tip line is reported beside it (``touchdown_ankle_tip_angle_deg``)
  and is the line whose rotation in stance is ``foot_rotation_stance_deg`` (Fig. 11C rotates
  the whole foot about the ankle);
* the foot's load: the vertical ground force on the right hind foot's three segments
  (``hind_foot_segment_force_N``: metatarsus A -> MP, the "heel"; proximal phalanx MP -> PP;
  toe PP -> T) summed over the middle third of the stance, as shares of the foot's total. The
  paper's digitigrade foot (Results): "During the entire stride, the hind foot engaged the solid
  surface only with the digit tips", i.e. the heel (ankle to MP) carries no load.

Everything is SI inside; :func:`table2_row` converts to the paper's units (cm, deg) at the edge.
Axes: +x forward, +y left, +z up; the surface is z = 0 on both terrains.

``terrainrun.envs.cpg`` is imported inside ``prior_cycle_part``: importing ``terrainrun.envs``
registers the Gymnasium ids (imports gymnasium), and a saved rollout is analysed without it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import butter, filtfilt

from terrainrun.common import GRAVITY_M_PER_S2
from terrainrun.training.gait_events import (
    FORCE_THRESHOLD_BW,
    MIN_STANCE_S,
    MIN_SWING_S,
    contact_events,
    contact_mask,
)

G_M_PER_S2 = GRAVITY_M_PER_S2   # the project's one g (terrainrun.common)
BUTTER_ORDER = 4
CUTOFF_HZ = 75.0
N_STRIDE_POINTS = 101            # 0, 1, ..., 100 % of the stride
MIN_KNEE_EXTENSION_RAD = np.radians(5.0)   # extension needed before a knee maximum counts
KNEE_FLEX_TOL_RAD = np.radians(1.0)        # flexion that confirms the knee "began to flex"
MAX_HEADING_DEG = 30.0                     # "the run was straight"
MARKERS = ("N", "CoM", "P", "H", "K", "A", "MP", "PP", "T")

# Table 2 key -> (SI key computed here, factor to the paper's unit)
_CM, _DEG = 100.0, 180.0 / np.pi
TABLE2 = {
    "mean_forward_speed_m_per_s": ("mean_forward_speed_m_per_s", 1.0),
    "stride_frequency_Hz": ("stride_frequency_Hz", 1.0),
    "duty_factor": ("duty_factor", 1.0),
    "stride_length_m": ("stride_length_m", 1.0),
    "mean_com_height_cm": ("mean_com_height_m", _CM),
    "com_vertical_oscillation_cm": ("com_vertical_oscillation_m", _CM),
    "lowest_com_height_cm": ("lowest_com_height_m", _CM),
    "time_of_lowest_com_height_stride_fraction": ("time_of_lowest_com_height_stride_fraction", 1.0),
    "highest_com_height_cm": ("highest_com_height_m", _CM),
    "time_of_highest_com_height_stride_fraction": ("time_of_highest_com_height_stride_fraction", 1.0),
    "com_lateral_oscillation_cm": ("com_lateral_oscillation_m", _CM),
    "mean_pelvis_height_cm": ("mean_pelvis_height_m", _CM),
    "mean_trunk_pitch_deg": ("mean_trunk_pitch_rad", _DEG),
    "touchdown_knee_height_cm": ("touchdown_knee_height_m", _CM),
    "lowest_knee_height_cm": ("lowest_knee_height_m", _CM),
    "knee_vertical_displacement_stance_cm": ("knee_vertical_displacement_stance_m", _CM),
    "touchdown_knee_angle_deg": ("touchdown_knee_angle_rad", _DEG),
    "lowest_knee_angle_deg": ("lowest_knee_angle_rad", _DEG),
    "highest_knee_angle_deg": ("highest_knee_angle_rad", _DEG),
    "knee_extension_stance_deg": ("knee_extension_stance_rad", _DEG),
    "mean_leg_sprawl_angle_stance_deg": ("mean_leg_sprawl_angle_stance_rad", _DEG),
    "touchdown_foot_angle_deg": ("touchdown_foot_angle_rad", _DEG),
}
# extra per-stride variables (beside Table 2), same SI -> paper-unit edge
EXTRAS = {
    "duty_factor_force_based": ("duty_factor_force_based", 1.0),
    "duty_factor_kinematic": ("duty_factor_kinematic", 1.0),
    "mean_leg_sprawl_angle_vs_sagittal_stance_deg": ("mean_leg_sprawl_angle_vs_sagittal_stance_rad", _DEG),
    "touchdown_ankle_tip_angle_deg": ("touchdown_ankle_tip_angle_rad", _DEG),
    "foot_rotation_stance_deg": ("foot_rotation_stance_rad", _DEG),
    "mean_mp_height_stance_cm": ("mean_mp_height_stance_m", _CM),
    "mean_ankle_height_stance_cm": ("mean_ankle_height_stance_m", _CM),
    "midstance_digit_tip_height_cm": ("midstance_digit_tip_height_m", _CM),
    "midstance_mp_height_cm": ("midstance_mp_height_m", _CM),
    "max_hind_foot_depth_stance_cm": ("max_hind_foot_depth_stance_m", _CM),
    "time_of_lowest_forward_speed_stride_fraction": ("time_of_lowest_forward_speed_stride_fraction", 1.0),
    "com_lateral_fundamental_ratio": ("com_lateral_fundamental_ratio", 1.0),
    "heading_deg": ("heading_rad", _DEG),
    "heel_load_share_midstance": ("heel_load_share_midstance", 1.0),
    "toe_load_share_midstance": ("toe_load_share_midstance", 1.0),
    "oscillator_cycles_per_stride": ("oscillator_cycles_per_stride", 1.0),
    "touchdown_in_prior_early_swing_share": ("touchdown_in_prior_early_swing", 1.0),
    "peak_vertical_force_stance_body_weights": ("peak_vertical_force_stance_body_weights", 1.0),
}
SEGMENTS = ("metatarsus", "phalanx", "toe")   # columns of hind_foot_segment_force_N


# ---------------------------------------------------------------- signal primitives
def lowpass(x: np.ndarray, fs_Hz: float, cutoff_Hz: float = CUTOFF_HZ, order: int = BUTTER_ORDER) -> np.ndarray:
    """Zero-phase Butterworth low-pass (order ``order``, forward-backward) along axis 0."""
    x = np.asarray(x, dtype=float)
    if not 0 < cutoff_Hz < fs_Hz / 2:
        raise ValueError(f"cutoff_Hz {cutoff_Hz!r} must lie in (0, fs/2 = {fs_Hz / 2:g})")
    b, a = butter(order, cutoff_Hz / (fs_Hz / 2))
    if x.shape[0] < 2:
        return x.copy()
    padlen = min(3 * max(len(a), len(b)), x.shape[0] - 1)
    return filtfilt(b, a, x, axis=0, padlen=padlen)


def resample(t_s: np.ndarray, x: np.ndarray, t0: float, t1: float, n: int = N_STRIDE_POINTS) -> np.ndarray:
    """``x(t)`` interpolated at n equally spaced times from t0 to t1 (0-100% of a stride)."""
    grid = np.linspace(t0, t1, n)
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        return np.interp(grid, t_s, x)
    return np.stack([np.interp(grid, t_s, x[:, j]) for j in range(x.shape[1])], axis=1)


# ---------------------------------------------------------------- geometry (rad)
def interior_angle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Angle a-b-c at vertex b (rad); the knee angle is interior_angle(H, K, A)."""
    u, v = np.asarray(a) - np.asarray(b), np.asarray(c) - np.asarray(b)
    cosang = np.sum(u * v, axis=-1) / (np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1))
    return np.arccos(np.clip(cosang, -1.0, 1.0))


def elevation_angle(p_from: np.ndarray, p_to: np.ndarray) -> np.ndarray:
    """Angle of the line p_from -> p_to above the horizontal plane (rad)."""
    d = np.asarray(p_to) - np.asarray(p_from)
    return np.arctan2(d[..., 2], np.hypot(d[..., 0], d[..., 1]))


def sprawl_angle(hip: np.ndarray, distal: np.ndarray, heading_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Leg orientation hip -> distal in the posterior view (the plane normal to the running
    direction ``heading_rad``; the y-z plane for a run along +x): (angle from the horizontal
    plane, angle from the sagittal plane), rad. The paper defines theta_sprawl as the first
    (Results, "Hind foot, hind leg, and trunk kinematics")."""
    d = np.asarray(distal) - np.asarray(hip)
    lat = np.abs(-np.sin(heading_rad) * d[..., 0] + np.cos(heading_rad) * d[..., 1])
    dz = np.abs(d[..., 2])
    return np.arctan2(dz, lat), np.arctan2(lat, dz)


def kinematic_takeoff(t_s: np.ndarray, knee_rad: np.ndarray, t_td: float, t_next: float,
                      min_stance_s: float = MIN_STANCE_S, min_swing_s: float = MIN_SWING_S,
                      min_extension_rad: float = MIN_KNEE_EXTENSION_RAD,
                      flex_tol_rad: float = KNEE_FLEX_TOL_RAD) -> float:
    """The paper's granular takeoff: the knee "began to flex following extension".

    Finds the knee minimum in the first half of the stride, then the first later sample that is
    a local maximum, at least ``min_extension_rad`` above that minimum, and followed by a flexion
    of at least ``flex_tol_rad`` before the next touchdown. Returns the time (s, refined by a
    parabola through the three samples around the maximum) or NaN when no such maximum exists.
    """
    idx = np.flatnonzero((t_s >= t_td) & (t_s < t_next))
    if idx.size < 5:
        return float("nan")
    th = knee_rad[idx]
    tt = t_s[idx]
    first_half = tt < t_td + 0.5 * (t_next - t_td)
    i_min = int(np.argmin(np.where(first_half, th, np.inf)))
    for i in range(max(i_min, 1), idx.size - 1):
        if tt[i] < t_td + min_stance_s or tt[i] > t_next - min_swing_s:
            continue
        if not (th[i] >= th[i - 1] and th[i] > th[i + 1]):
            continue
        if th[i] - th[i_min] < min_extension_rad or th[i:].min() > th[i] - flex_tol_rad:
            continue
        y0, y1, y2 = th[i - 1], th[i], th[i + 1]
        den = y0 - 2 * y1 + y2
        shift = 0.5 * (y0 - y2) / den if den != 0 else 0.0
        return float(tt[i] + np.clip(shift, -1, 1) * (tt[i + 1] - tt[i]))
    return float("nan")


# ---------------------------------------------------------------- strides
@dataclass
class Stride:
    """Event times (s) of one stride between right-hind touchdowns ``t0`` and ``t1``."""
    t0: float
    t1: float
    takeoff_force: float
    takeoff_kinematic: float          # NaN when the knee criterion found no takeoff
    takeoff: float                    # the one used for "stance" (paper's choice per terrain)
    takeoff_source: str               # "force" or "kinematic" (or "force (knee criterion failed)")
    lh_touchdown: float               # first left-hind touchdown after t0, NaN if none
    notes: list = field(default_factory=list)

    @property
    def period(self) -> float:
        return self.t1 - self.t0

    @property
    def mid_stance(self) -> float:
        """Midpoint (time) of the right-hind stance."""
        return 0.5 * (self.t0 + self.takeoff)

    @property
    def aerial(self) -> float:
        """Midpoint between RH takeoff and the next LH touchdown (the aerial phase that follows
        the RH stance); if no LH touchdown is found, RH takeoff + 2.5% of the stride."""
        if np.isfinite(self.lh_touchdown):
            return 0.5 * (self.takeoff + self.lh_touchdown)
        return self.takeoff + 0.025 * self.period

    @property
    def step_end(self) -> float:
        """End of the RH step: the next LH touchdown (or half the stride)."""
        lh = self.lh_touchdown
        return lh if np.isfinite(lh) and lh > self.t0 else self.t0 + 0.5 * self.period


def filtered_markers(arrays: dict, fs_Hz: float) -> dict[str, np.ndarray]:
    """All right-side paper markers, Butterworth-filtered (m)."""
    return {m: lowpass(arrays[f"marker_{m}"], fs_Hz) for m in MARKERS if f"marker_{m}" in arrays}


def body_weight_N(meta: dict) -> float:
    return float(meta["mass_kg"]) * G_M_PER_S2


def contact_masks(arrays: dict, meta: dict) -> np.ndarray:
    """Debounced contact (N, 4) of hind R, hind L, fore R, fore L."""
    fs = float(meta.get("sample_rate_Hz", 500.0))
    thr = FORCE_THRESHOLD_BW * body_weight_N(meta)
    f = arrays["foot_force_N"]
    return np.stack([contact_mask(f[:, j], thr, fs) for j in range(f.shape[1])], axis=1)


def detect_strides(arrays: dict, meta: dict, knee_rad: np.ndarray, warmup_s: float = 0.0,
                   max_strides: int | None = None) -> list[Stride]:
    """Strides between successive RH touchdowns that start at or after ``warmup_s``."""
    t = arrays["t_s"]
    fs = float(meta.get("sample_rate_Hz", 500.0))
    thr = FORCE_THRESHOLD_BW * body_weight_N(meta)
    f = arrays["foot_force_N"]
    td, to = contact_events(t, f[:, 0], thr, fs)
    lh_td, _ = contact_events(t, f[:, 1], thr, fs)
    granular = meta.get("terrain") == "granular"
    out = []
    for t0, t1 in zip(td[:-1], td[1:]):
        if t0 < warmup_s:
            continue
        offs = to[(to > t0) & (to < t1)]
        to_force = float(offs[0])
        to_kin = kinematic_takeoff(t, knee_rad, t0, t1)
        notes = []
        if granular and np.isfinite(to_kin):
            used, src = to_kin, "kinematic"
        elif granular:
            used, src = to_force, "force (knee criterion failed)"
            notes.append("knee never began to flex after extending: force takeoff used")
        else:
            used, src = to_force, "force"
        lh = lh_td[(lh_td > t0) & (lh_td < t1)]
        out.append(Stride(float(t0), float(t1), to_force, to_kin, float(used), src,
                          float(lh[0]) if lh.size else float("nan"), notes))
        if max_strides is not None and len(out) >= max_strides:
            break
    return out


def _window(t: np.ndarray, a: float, b: float) -> np.ndarray:
    return np.flatnonzero((t >= a) & (t <= b))


def stride_kinematics_si(t: np.ndarray, mk: dict, knee: np.ndarray, s: Stride, terrain: str,
                         depth_R: np.ndarray | None = None) -> tuple[dict, dict]:
    """Table 2 variables (SI, rad) of one stride and its 101-point curves."""
    T = s.period
    com, pel, kn = mk["CoM"], mk["P"], mk["K"]
    grid = np.linspace(0.0, 1.0, N_STRIDE_POINTS)
    at = lambda x, tt: np.interp(tt, t, x)                       # noqa: E731
    st = _window(t, s.t0, s.takeoff)
    if st.size == 0:
        st = np.array([int(np.searchsorted(t, s.t0))])
    dx = at(com[:, 0], s.t1) - at(com[:, 0], s.t0)
    dy = at(com[:, 1], s.t1) - at(com[:, 1], s.t0)
    heading = float(np.arctan2(dy, dx)) if dx or dy else 0.0     # running direction of the stride
    # CoM marker curves over the stride; lateral = normal to the running direction, detrended
    z = resample(t, com[:, 2], s.t0, s.t1)
    y = resample(t, -np.sin(heading) * com[:, 0] + np.cos(heading) * com[:, 1], s.t0, s.t1)
    y_detr = y - np.linspace(y[0], y[-1], y.size)
    y_detr -= y_detr.mean()
    vx_t = np.gradient(com[:, 0], t)
    vx = resample(t, vx_t, s.t0, s.t1)
    vz = resample(t, np.gradient(com[:, 2], t), s.t0, s.t1)
    step = grid <= (s.step_end - s.t0) / T + 1e-9               # RH touchdown .. LH touchdown
    i_low = int(np.argmin(np.where(step, z, np.inf)))
    i_high = int(np.argmax(np.where(step, z, -np.inf)))
    i_vlow = int(np.argmin(np.where(step, vx, np.inf)))
    spec = np.abs(np.fft.rfft(y_detr[:-1]))
    # knee, pelvis, trunk, foot
    pitch_t = elevation_angle(mk["P"], mk["N"])
    foot_t = elevation_angle(mk["T"], mk["A"])                  # > 0: digit tip below ankle
    toe_t = elevation_angle(mk["T"], mk["MP"])                  # the fourth toe; > 0: tip below MP
    distal = mk["A"] if terrain == "granular" else mk["T"]
    spr_h, spr_s = sprawl_angle(mk["H"], distal, heading)
    knee_st = knee[st]
    i_kmin = int(np.argmin(knee_st))
    si = {
        "mean_forward_speed_m_per_s": dx / T,
        "stride_frequency_Hz": 1.0 / T,
        "duty_factor": (s.takeoff - s.t0) / T,
        "duty_factor_force_based": (s.takeoff_force - s.t0) / T,
        "duty_factor_kinematic": (s.takeoff_kinematic - s.t0) / T,
        "stride_length_m": dx,
        "mean_com_height_m": z.mean(),
        "com_vertical_oscillation_m": z.max() - z.min(),
        "lowest_com_height_m": z.min(),
        "time_of_lowest_com_height_stride_fraction": grid[i_low],
        "highest_com_height_m": z.max(),
        "time_of_highest_com_height_stride_fraction": grid[i_high],
        "com_lateral_oscillation_m": y_detr.max() - y_detr.min(),
        "com_lateral_fundamental_ratio": spec[1] / max(spec[2], 1e-12),
        "time_of_lowest_forward_speed_stride_fraction": grid[i_vlow],
        "mean_pelvis_height_m": resample(t, pel[:, 2], s.t0, s.t1).mean(),
        "mean_trunk_pitch_rad": resample(t, pitch_t, s.t0, s.t1).mean(),
        "touchdown_knee_height_m": at(kn[:, 2], s.t0),
        "lowest_knee_height_m": min(kn[st, 2].min(), at(kn[:, 2], s.t0)),
        "touchdown_knee_angle_rad": at(knee, s.t0),
        "lowest_knee_angle_rad": knee_st.min(),
        "highest_knee_angle_rad": knee_st.max(),
        "knee_extension_stance_rad": knee_st[i_kmin:].max() - knee_st[i_kmin],
        "mean_leg_sprawl_angle_stance_rad": spr_h[st].mean(),
        "mean_leg_sprawl_angle_vs_sagittal_stance_rad": spr_s[st].mean(),
        "touchdown_foot_angle_rad": at(toe_t, s.t0),
        "touchdown_ankle_tip_angle_rad": at(foot_t, s.t0),
        "foot_rotation_stance_rad": at(foot_t, s.takeoff) - at(foot_t, s.t0),
        "mean_mp_height_stance_m": mk["MP"][st, 2].mean(),
        "mean_ankle_height_stance_m": mk["A"][st, 2].mean(),
        "midstance_digit_tip_height_m": at(mk["T"][:, 2], s.mid_stance),
        "midstance_mp_height_m": at(mk["MP"][:, 2], s.mid_stance),
        "max_hind_foot_depth_stance_m": (float(depth_R[st].max()) if depth_R is not None else float("nan")),
        "heading_rad": heading,
    }
    si["knee_vertical_displacement_stance_m"] = si["touchdown_knee_height_m"] - si["lowest_knee_height_m"]
    curves = {
        "com_forward_speed_m_per_s": vx, "com_vertical_speed_m_per_s": vz,
        "com_height_m": z, "com_lateral_m": y_detr,
        "knee_height_m": resample(t, kn[:, 2], s.t0, s.t1),
        "pelvis_height_m": resample(t, pel[:, 2], s.t0, s.t1),
        "knee_angle_rad": resample(t, knee, s.t0, s.t1),
        "trunk_pitch_rad": resample(t, pitch_t, s.t0, s.t1),
        "foot_angle_rad": resample(t, toe_t, s.t0, s.t1),
    }
    return si, curves


def foot_load_shares(t: np.ndarray, segment_force_N: np.ndarray | None, s: Stride) -> dict:
    """Shares of the right hind foot's vertical load on its heel (metatarsus, ankle -> MP) and on
    its toe (PP -> T) over the middle third of the stance (force summed over the samples there).
    NaN without segment forces (older recordings) or without load in that window."""
    nan = {"heel_load_share_midstance": float("nan"), "toe_load_share_midstance": float("nan")}
    if segment_force_N is None:
        return nan
    d = s.takeoff - s.t0
    w = _window(t, s.t0 + d / 3.0, s.t0 + 2.0 * d / 3.0)
    f = np.clip(np.asarray(segment_force_N, dtype=float)[w], 0.0, None).sum(axis=0)
    total = float(f.sum())
    if w.size == 0 or not total > 0:
        return nan
    return {"heel_load_share_midstance": float(f[SEGMENTS.index("metatarsus")]) / total,
            "toe_load_share_midstance": float(f[SEGMENTS.index("toe")]) / total}


PRIOR_CYCLE_PARTS = ("prior stance", "prior early swing", "prior late swing")


def prior_cycle_part(phase_rad: float, duty_factor: float) -> str:
    """Where an oscillator phase (rad) falls in the prior's cycle: its stance (stance-warped psi
    in [0, pi)), the first half of its swing ([pi, 3 pi/2)) or the second."""
    from terrainrun.envs.cpg import stance_phase

    psi = stance_phase(phase_rad, duty_factor)
    return PRIOR_CYCLE_PARTS[0 if psi < np.pi else (1 if psi < 1.5 * np.pi else 2)]


def oscillator_cycles(t: np.ndarray, phase_rad: np.ndarray | None, s: Stride,
                      duty_factor: float | None = None) -> dict:
    """Cycles of the oscillator prior over the stride (RH touchdown to the next): 1 when the
    foot lands once per cycle of the prior, 0.5 when it lands twice. The phase advances by less
    than pi per sample (2 pi f / 500 Hz, f <= 30 Hz), so unwrapping it is exact. And whether the
    touchdown falls in the first half of the prior's swing (its stance-warped phase psi in
    [pi, 3 pi/2), ``duty_factor`` the prior's), right after the prior's takeoff: a second landing
    in the cycle, not an early one (1.0 or 0.0; NaN without the duty factor). NaN without the phase."""
    if phase_rad is None:
        return {"oscillator_cycles_per_stride": float("nan"), "touchdown_in_prior_early_swing": float("nan")}
    ph = np.unwrap(np.asarray(phase_rad, dtype=float))
    p0, p1 = np.interp([s.t0, s.t1], t, ph)
    in_swing = float("nan")
    if duty_factor is not None:
        in_swing = float(prior_cycle_part(float(p0), float(duty_factor)) == PRIOR_CYCLE_PARTS[1])
    return {"oscillator_cycles_per_stride": float((p1 - p0) / (2 * np.pi)),
            "touchdown_in_prior_early_swing": in_swing}


def peak_stance_force(t: np.ndarray, force_lowpass_N: np.ndarray, s: Stride, body_weight: float) -> dict:
    """Largest RH vertical ground force from touchdown to takeoff, in body weights, of the force
    low-passed as the kinematics are (``lowpass``, 75 Hz: the paper's forces come from filtered
    CoM kinematics; its Appendix's mid-stance F_max = 0.3 N is 2.8 body weights of an 11 g animal)."""
    w = _window(t, s.t0, s.takeoff)
    peak = float(np.max(force_lowpass_N[w])) / body_weight if w.size else float("nan")
    return {"peak_vertical_force_stance_body_weights": peak}


def table2_row(si: dict) -> dict:
    """Table 2 keys (and the extras) in the paper's units: the only unit conversion."""
    out = {}
    for table in (TABLE2, EXTRAS):
        for key, (si_key, factor) in table.items():
            out[key] = float(si[si_key]) * factor
    return out


@dataclass
class GaitResult:
    strides: list            # list[Stride]
    rows: list               # per-stride dicts, paper units (Table 2 keys + extras + events)
    curves: list             # per-stride dict name -> (101,) arrays, SI
    contact: np.ndarray      # (N, 4) debounced contact of hind R, hind L, fore R, fore L
    notes: list


def analyse_gait(arrays: dict, meta: dict, warmup_s: float = 0.0, max_strides: int | None = None) -> GaitResult:
    """Filter the markers, find the strides after ``warmup_s`` and measure each of them."""
    fs = float(meta.get("sample_rate_Hz", 500.0))
    t = np.asarray(arrays["t_s"], dtype=float)
    mk = filtered_markers(arrays, fs)
    knee = interior_angle(mk["H"], mk["K"], mk["A"])
    contact = contact_masks(arrays, meta)
    strides = detect_strides(arrays, meta, knee, warmup_s, max_strides)
    terrain = meta.get("terrain", "solid")
    depth = arrays.get("hind_foot_depth_m")
    depth_R = None if depth is None else np.asarray(depth)[:, 0]
    notes = []
    if not strides:
        reason = "fell" if meta.get("fell") else "no two right-hind touchdowns"
        notes.append(f"no full stride after the {warmup_s:g} s warm-up ({reason}; recorded "
                     f"{t[-1] - t[0]:.2f} s)")
    rows, curves = [], []
    force_lp = lowpass(np.asarray(arrays["foot_force_N"], dtype=float)[:, 0], fs) if strides else None
    for k, s in enumerate(strides):
        si, cv = stride_kinematics_si(t, mk, knee, s, terrain, depth_R)
        si.update(foot_load_shares(t, arrays.get("hind_foot_segment_force_N"), s))
        si.update(oscillator_cycles(t, arrays.get("cpg_phase_rad"), s, meta.get("cpg_duty_factor")))
        si.update(peak_stance_force(t, force_lp, s, body_weight_N(meta)))
        for j, name in enumerate(("contact_hind_R", "contact_hind_L", "contact_fore_R", "contact_fore_L")):
            cv[name] = resample(t, contact[:, j].astype(float), s.t0, s.t1)
        cv["tendon_stretch_R_m"] = (resample(t, arrays["tendon_stretch_m"][:, 0], s.t0, s.t1)
                                    if "tendon_stretch_m" in arrays else np.full(N_STRIDE_POINTS, np.nan))
        row = {"stride": k, "t_touchdown_s": s.t0, "t_next_touchdown_s": s.t1,
               "t_takeoff_s": s.takeoff, "takeoff_source": s.takeoff_source,
               "t_takeoff_force_s": s.takeoff_force, "t_takeoff_kinematic_s": s.takeoff_kinematic,
               "t_lh_touchdown_s": s.lh_touchdown, **table2_row(si)}
        rows.append(row)
        curves.append(cv)
    # the paper's acceptance criteria: forward speed changes < 20% after the stride; a straight
    # run (here: running direction within 30 deg of +x)
    v = [r["mean_forward_speed_m_per_s"] for r in rows]
    for k, r in enumerate(rows):
        ref = v[k + 1] if k + 1 < len(v) else (v[k - 1] if k > 0 else float("nan"))
        change = abs(ref - v[k]) / abs(v[k]) if v[k] != 0 else float("inf")
        r["speed_change_fraction"] = change           # NaN: a single stride, nothing to compare
        r["accepted"] = bool(v[k] > 0 and not change >= 0.2 and abs(r["heading_deg"]) < MAX_HEADING_DEG)
    return GaitResult(strides, rows, curves, contact, notes)
