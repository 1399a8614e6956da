"""The paper-style analysis (terrainrun.analysis.gait / energetics / stats / report) on synthetic
trajectories whose answers follow from their construction, plus one end-to-end report run."""
import json
import math

import gymnasium as gym
import numpy as np
import pytest

from terrainrun.analysis import gait, stats
from terrainrun.analysis.energetics import analyse_energetics, com_energy_J
from terrainrun.envs.registration import PURE_TERRAIN_ENV_ID
from terrainrun.reference import load_li2012
from terrainrun.training.gait_events import contact_events

FS = 500.0
DT = 1.0 / FS
G = 9.81
DEG = math.pi / 180


# ------------------------------------------------------------------ primitives
def test_filter_keeps_stride_frequency_and_removes_200_Hz():
    t = np.arange(2000) * DT
    slow, fast = np.sin(2 * np.pi * 7.5 * t), 0.5 * np.sin(2 * np.pi * 200.0 * t)
    out = gait.lowpass(slow + fast, FS)
    core = slice(200, -200)
    assert np.max(np.abs(out[core] - slow[core])) < 0.01          # 7.5 Hz kept (and 200 Hz gone)
    assert np.std(gait.lowpass(fast, FS)[core]) < 0.01 * np.std(fast)
    assert gait.BUTTER_ORDER == 4 and gait.CUTOFF_HZ == 75.0


def _square_force(n, edges, bw):
    """Force that ramps 0 -> bw over one sample starting at each (on, off) sample pair."""
    f = np.zeros(n)
    for on, off in edges:
        f[on + 1:off + 1] = bw
    return f


def test_touchdown_sequence_with_chatter():
    rng = np.random.default_rng(3)
    bw = 0.11
    n = 3000
    ons = np.cumsum(rng.integers(55, 80, 30)) + 20           # irregular stride lengths (samples)
    ons = ons[ons < n - 100]
    stance = rng.integers(22, 35, ons.size)
    edges = list(zip(ons, ons + stance))
    f = _square_force(n, edges, bw)
    # chatter: 1-4-sample drop-outs inside stances, 1-3-sample spikes in mid-swing
    for on, off in edges:
        k = rng.integers(on + 6, off - 6)
        f[k:k + rng.integers(1, 5)] = 0.0
    for (_on, off), nxt in zip(edges[:-1], ons[1:]):
        k = (off + nxt) // 2
        f[k:k + rng.integers(1, 4)] = bw
    f += rng.normal(0, 0.002 * bw, n)
    t = np.arange(n) * DT
    td, to = contact_events(t, f, 0.05 * bw, FS)
    # the threshold crossing of the one-sample ramps: on + 0.05 dt and off + 0.95 dt
    np.testing.assert_allclose(td, t[ons] + 0.05 * DT, atol=0.2 * DT)
    np.testing.assert_allclose(to, t[ons + stance] + 0.95 * DT, atol=0.2 * DT)


def test_geometry_angles_from_constructed_markers():
    rng = np.random.default_rng(0)
    for _ in range(20):
        theta = rng.uniform(0.2, 3.0)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        w = np.cross(u, rng.normal(size=3))
        w /= np.linalg.norm(w)
        K = rng.normal(size=3)
        H = K + 0.016 * u
        A = K + 0.021 * (np.cos(theta) * u + np.sin(theta) * w)
        assert gait.interior_angle(H, K, A) == pytest.approx(theta, abs=1e-9)
    beta, yaw = 12 * DEG, 0.7
    A = np.array([0.1, 0.2, 0.01])
    T = A + 0.027 * np.array([np.cos(beta) * np.cos(yaw), np.cos(beta) * np.sin(yaw), -np.sin(beta)])
    assert gait.elevation_angle(T, A) == pytest.approx(beta)       # foot angle: A->T below horizontal
    assert gait.elevation_angle(np.zeros(3), np.array([np.cos(0.1), 0, np.sin(0.1)])) == pytest.approx(0.1)
    sigma, L = 40 * DEG, 0.05
    for heading in (0.0, 0.5, -1.0):
        # hip -> digit tip: lateral (to the right) and down at sigma from horizontal, plus a forward part
        fwd, right = np.array([np.cos(heading), np.sin(heading), 0]), np.array([np.sin(heading), -np.cos(heading), 0])
        d = 0.02 * fwd + L * np.cos(sigma) * right - np.array([0, 0, L * np.sin(sigma)])
        h, s = gait.sprawl_angle(np.zeros(3), d, heading)
        assert h == pytest.approx(sigma) and s == pytest.approx(np.pi / 2 - sigma)


# ------------------------------------------------------------------ synthetic run
PERIOD_SAMPLES = 67                      # stride period 0.134 s: f = 7.4627 Hz
T_STRIDE = PERIOD_SAMPLES * DT
FORCE_OFF = 27                           # RH force ramps down after 27 samples
LH_SHIFT = 33                            # LH touchdown 33 samples after RH
D_KNEE = 0.46                            # knee maximum (kinematic takeoff) phase
V0, A_V = 1.2, 0.06                      # forward speed, its oscillation at 2f (m/s)
Z0, A_Z = 0.030, 0.0015                  # CoM height and oscillation at 2f (m)
A_Y = 0.004                              # lateral oscillation amplitude at f (m)
PITCH = 9 * DEG
PSI = 50 * DEG                           # leg plane tilt: posterior-view sprawl = 90 deg - PSI
KNOTS_KNEE = [(0.0, 90), (0.15, 80), (D_KNEE, 150), (0.75, 60), (1.0, 90)]
KNOTS_FOOT = [(0.0, 4), (D_KNEE, 90), (0.8, 4), (1.0, 4)]
MASS, R = 0.011, 0.44
E_TENDON_MAX, E_SUB, W_KNEE, W_HIP = 2e-4, 3e-4, 0.004, 0.006   # J, J, W, W
DEPTH_MAX = 0.008


def _eased(phase, knots):
    """Piecewise cosine interpolation through knots (zero slope at each knot), degrees -> rad."""
    out = np.empty_like(phase)
    for (p0, v0), (p1, v1) in zip(knots[:-1], knots[1:]):
        m = (phase >= p0) & (phase <= p1)
        s = (phase[m] - p0) / (p1 - p0)
        out[m] = v0 + (v1 - v0) * 0.5 * (1 - np.cos(np.pi * s))
    return out * DEG


def _z(ph):
    return Z0 + A_Z * np.cos(4 * np.pi * (ph - 0.48))


def _vx(ph):
    return V0 + A_V * np.cos(4 * np.pi * (ph - 0.48))


def _energy(ph):
    vz = -A_Z * 4 * np.pi / T_STRIDE * np.sin(4 * np.pi * (ph - 0.48))
    vy = A_Y * 2 * np.pi / T_STRIDE * np.cos(2 * np.pi * ph + 0.3)
    return com_energy_J(np.array([0, 0, _z(ph)]), np.array([_vx(ph), vy, vz]), MASS)


def synthetic_rollout(terrain="granular", n_strides=8):
    n = PERIOD_SAMPLES * n_strides + 60
    i = np.arange(n)
    t = i * DT
    j0 = 20                                              # first RH force ramp starts at sample 20
    t_td0 = (j0 + 0.05) * DT                             # ... so touchdown (5% crossing) is here
    ph = ((t - t_td0) / T_STRIDE) % 1.0
    k = np.floor((t - t_td0) / T_STRIDE)
    bw = MASS * G
    ons = j0 + PERIOD_SAMPLES * np.arange(-1, n_strides + 1)
    f_rh = _square_force(n + 200, [(a, a + FORCE_OFF) for a in ons if a >= 0], bw)[:n]
    f_lh = _square_force(n + 200, [(a + LH_SHIFT, a + LH_SHIFT + FORCE_OFF) for a in ons if a + LH_SHIFT >= 0], bw)[:n]
    x = V0 * t + A_V * T_STRIDE / (4 * np.pi) * np.sin(4 * np.pi * (ph - 0.48))
    y = A_Y * np.sin(2 * np.pi * ph + 0.3)
    z = _z(ph)
    com = np.stack([x, y, z], 1)
    vel = np.stack([_vx(ph), A_Y * 2 * np.pi / T_STRIDE * np.cos(2 * np.pi * ph + 0.3),
                    -A_Z * 4 * np.pi / T_STRIDE * np.sin(4 * np.pi * (ph - 0.48))], 1)
    P = com + np.array([-0.015, 0.0, -0.002])
    N = P + 0.04 * np.array([np.cos(PITCH), 0.0, np.sin(PITCH)])
    H = P + np.array([0.0, -0.007, 0.0])
    # thigh and shank in the x-z plane, then the plane tilted about x by -PSI (leg to the right)
    alpha = 30 * DEG
    e_th = np.array([np.sin(alpha), 0.0, -np.cos(alpha)])
    kh = -e_th                                           # K -> H
    th = _eased(ph, KNOTS_KNEE)                          # interior knee angle H-K-A
    ka = np.stack([kh[0] * np.cos(th) + kh[2] * np.sin(th), np.zeros(n), -kh[0] * np.sin(th) + kh[2] * np.cos(th)], 1)
    rot = np.array([[1, 0, 0], [0, np.cos(-PSI), -np.sin(-PSI)], [0, np.sin(-PSI), np.cos(-PSI)]])
    K = H + 0.016 * (rot @ e_th)
    A = K + 0.021 * ka @ rot.T
    beta = _eased(ph, KNOTS_FOOT)                        # foot (A->T) angle below horizontal
    foot = np.stack([np.cos(beta), np.zeros(n), -np.sin(beta)], 1)
    MP, PP, T = A + 0.010 * foot, A + 0.016 * foot, A + 0.027 * foot
    stance_t = (ph >= 0.06) & (ph <= 0.40)
    e_t = np.where(stance_t, E_TENDON_MAX * np.sin(np.pi * (ph - 0.06) / 0.34) ** 2, 0.0)
    recoil = np.where(ph < 0.23, 0.0, np.where(ph > 0.40, E_TENDON_MAX, E_TENDON_MAX - e_t))
    cum_tendon_R = k * E_TENDON_MAX + recoil
    s_sub = np.clip((ph - 0.05) / 0.35, 0, 1)
    cum_sub_R = -(k * E_SUB + E_SUB * 0.5 * (1 - np.cos(np.pi * s_sub))) if terrain == "granular" else 0 * t
    depth = np.where(ph < 0.42, DEPTH_MAX * np.sin(np.pi * ph / 0.42) ** 2, 0.0) if terrain == "granular" else 0 * t
    arrays = {"t_s": t, "com_m": com, "com_velocity_m_per_s": vel,
              "foot_force_N": np.stack([f_rh, f_lh, np.zeros(n), np.zeros(n)], 1),
              "hind_foot_depth_m": np.stack([depth, depth], 1),
              "tendon_stretch_m": np.stack([np.sqrt(2 * e_t / 4400.0)] * 2, 1),
              "tendon_energy_J": np.stack([e_t, e_t], 1),
              "cum_actuator_positive_J": np.stack([W_KNEE * t, W_HIP * t], 1),
              "cum_substrate_J": np.stack([2 * cum_sub_R, cum_sub_R, cum_sub_R], 1),
              "cum_tendon_J": np.stack([0 * t, 0 * t, cum_tendon_R, cum_tendon_R], 1)}
    for name, m in zip(gait.MARKERS, (N, com, P, H, K, A, MP, PP, T)):
        arrays[f"marker_{name}"] = m
    meta = {"terrain": terrain, "mass_kg": MASS, "sample_rate_Hz": FS, "hind_limb_resilience": R,
            "actuator_names": ["act_knee_R", "act_hip_flex_R"], "morphology": {"svl_m": 0.072}, "fell": False}
    return arrays, meta, {"t_td0": t_td0, "K": K}


@pytest.fixture(scope="module")
def granular_run():
    arrays, meta, info = synthetic_rollout("granular")
    g = gait.analyse_gait(arrays, meta, warmup_s=0.1)
    e_rows, _ = analyse_energetics(arrays, meta, g.strides)
    return arrays, meta, info, g, e_rows


def test_strides_frequency_and_duty_factors(granular_run):
    _, _, info, g, _ = granular_run
    assert len(g.rows) >= 5
    for s in g.strides:
        n_strides = (s.t0 - info["t_td0"]) / T_STRIDE
        assert n_strides == pytest.approx(round(n_strides), abs=1e-6)      # touchdowns where constructed
    for r in g.rows:
        assert np.isnan(r["oscillator_cycles_per_stride"])        # no phase recorded
        assert r["stride_frequency_Hz"] == pytest.approx(1 / T_STRIDE, rel=1e-9)
        assert r["duty_factor_force_based"] == pytest.approx((FORCE_OFF + 0.95 - 0.05) / PERIOD_SAMPLES, abs=1e-6)
        assert r["duty_factor_kinematic"] == pytest.approx(D_KNEE, abs=1 / PERIOD_SAMPLES)
        assert r["duty_factor"] == r["duty_factor_kinematic"]          # granular: the paper's knee criterion
        assert r["takeoff_source"] == "kinematic"
        assert r["mean_forward_speed_m_per_s"] == pytest.approx(V0, rel=2e-3)
        assert r["stride_length_m"] == pytest.approx(V0 * T_STRIDE, rel=2e-3)
        assert r["accepted"]


@pytest.mark.parametrize("cycles_per_stride", [1.0, 0.5, 0.75])
def test_oscillator_cycles_per_stride(cycles_per_stride):
    """A prior whose phase advances by cycles_per_stride per constructed stride (wrapped)."""
    arrays, meta, info = synthetic_rollout("solid")
    arrays["cpg_phase_rad"] = (2 * np.pi * cycles_per_stride * (arrays["t_s"] - 0.003) / T_STRIDE) % (2 * np.pi)
    g = gait.analyse_gait(arrays, meta, warmup_s=0.1)
    assert len(g.rows) >= 5
    for r in g.rows:
        assert r["oscillator_cycles_per_stride"] == pytest.approx(cycles_per_stride, rel=1e-9)


@pytest.mark.parametrize("phase_at_touchdown, duty_factor, expected", [
    (0.2, 0.45, 0.0), (np.pi, 0.45, 1.0), (np.pi, 0.6, 0.0), (1.85 * np.pi, 0.9, 1.0), (1.9 * np.pi, 0.45, 0.0)])
def test_touchdown_in_prior_early_swing(phase_at_touchdown, duty_factor, expected):
    """The touchdown's oscillator phase mapped through the prior's duty factor: early swing when
    the stance-warped phase psi is in [pi, 3 pi/2) (phase / 2 pi within the first half of the
    swing share 1 - duty factor); a landing late in the swing (1.9 pi at duty 0.45) is not."""
    arrays, meta, info = synthetic_rollout("solid")
    t0 = info["t_td0"]
    arrays["cpg_phase_rad"] = (phase_at_touchdown + 2 * np.pi * (arrays["t_s"] - t0) / T_STRIDE) % (2 * np.pi)
    meta["cpg_duty_factor"] = duty_factor
    rows = gait.analyse_gait(arrays, meta, warmup_s=0.1).rows
    assert len(rows) >= 5
    assert [r["touchdown_in_prior_early_swing_share"] for r in rows] == [expected] * len(rows)
    del meta["cpg_duty_factor"]                       # older recordings: no duty factor, no answer
    assert all(np.isnan(r["touchdown_in_prior_early_swing_share"]) for r in gait.analyse_gait(arrays, meta, 0.1).rows)


def test_peak_vertical_force_in_stance():
    """The peak is taken from touchdown to takeoff of the given force: a larger spike just after
    takeoff or just before touchdown does not count, one inside the stance does."""
    t = np.arange(0.0, 0.2, DT)
    s = gait.Stride(t0=0.05, t1=0.15, takeoff_force=0.09, takeoff_kinematic=float("nan"), takeoff=0.09,
                    takeoff_source="force", lh_touchdown=float("nan"))
    f = np.where((t >= 0.05) & (t <= 0.09), 0.3, 0.0)
    f[np.searchsorted(t, 0.096)] = 5.0                 # after takeoff
    f[np.searchsorted(t, 0.044)] = 5.0                 # before touchdown
    assert gait.peak_stance_force(t, f, s, 0.1)["peak_vertical_force_stance_body_weights"] == pytest.approx(3.0)
    f[np.searchsorted(t, 0.07)] = 0.8
    assert gait.peak_stance_force(t, f, s, 0.1)["peak_vertical_force_stance_body_weights"] == pytest.approx(8.0)


def test_peak_vertical_force_is_low_passed_like_the_kinematics():
    """A one-sample impact spike on the synthetic stance is smoothed by the 75 Hz filter the
    markers get: the reported peak is the filtered force's, below the raw spike."""
    arrays, meta, info = synthetic_rollout("solid")
    f = arrays["foot_force_N"][:, 0].copy()
    bw = gait.body_weight_N(meta)
    base = gait.analyse_gait(arrays, meta, warmup_s=0.1)
    for st in base.strides:
        f[int(np.searchsorted(arrays["t_s"], st.t0 + 0.5 * (st.takeoff - st.t0)))] = 6.0 * bw
    arrays["foot_force_N"] = np.column_stack([f, arrays["foot_force_N"][:, 1:]])
    rows = gait.analyse_gait(arrays, meta, warmup_s=0.1).rows
    expected = np.max(gait.lowpass(f, FS)[(arrays["t_s"] >= base.strides[0].t0)
                                          & (arrays["t_s"] <= base.strides[0].takeoff)]) / bw
    assert rows[0]["peak_vertical_force_stance_body_weights"] == pytest.approx(expected, rel=1e-12)
    assert 1.0 < rows[0]["peak_vertical_force_stance_body_weights"] < 6.0


def test_com_oscillations(granular_run):
    _, _, _, g, _ = granular_run
    for r in g.rows:
        assert r["mean_com_height_cm"] == pytest.approx(Z0 * 100, abs=0.05 * A_Z * 100)
        assert r["com_vertical_oscillation_cm"] == pytest.approx(2 * A_Z * 100, rel=5e-3)
        assert r["lowest_com_height_cm"] == pytest.approx((Z0 - A_Z) * 100, abs=1e-3)
        assert r["highest_com_height_cm"] == pytest.approx((Z0 + A_Z) * 100, abs=1e-3)
        assert r["time_of_lowest_com_height_stride_fraction"] == pytest.approx(0.23)
        assert r["time_of_highest_com_height_stride_fraction"] == pytest.approx(0.48)
        assert r["time_of_lowest_forward_speed_stride_fraction"] == pytest.approx(0.23)
        assert r["com_lateral_oscillation_cm"] == pytest.approx(2 * A_Y * 100, rel=5e-3)
        assert r["com_lateral_fundamental_ratio"] > 10
        assert r["mean_pelvis_height_cm"] == pytest.approx((Z0 - 0.002) * 100, abs=0.05 * A_Z * 100)
        assert r["mean_trunk_pitch_deg"] == pytest.approx(9.0, abs=1e-3)


def test_knee_foot_and_sprawl(granular_run):
    arrays, _, info, g, _ = granular_run
    t = arrays["t_s"]
    for s, r in zip(g.strides, g.rows):
        assert r["touchdown_knee_angle_deg"] == pytest.approx(90, abs=0.2)
        assert r["lowest_knee_angle_deg"] == pytest.approx(80, abs=0.2)
        assert r["highest_knee_angle_deg"] == pytest.approx(150, abs=0.3)
        assert r["knee_extension_stance_deg"] == pytest.approx(70, abs=0.3)
        assert r["touchdown_foot_angle_deg"] == pytest.approx(4, abs=0.05)
        assert r["foot_rotation_stance_deg"] == pytest.approx(86, abs=0.5)
        assert r["mean_leg_sprawl_angle_stance_deg"] == pytest.approx(90 - PSI / DEG, abs=1e-6)   # hip -> ankle
        assert r["mean_leg_sprawl_angle_vs_sagittal_stance_deg"] == pytest.approx(PSI / DEG, abs=1e-6)
        # knee height: the constructed K at touchdown, and its lowest point (CoM lowest, phase 0.23)
        kz = info["K"][:, 2]
        k_td = np.interp(s.t0, t, kz)
        k_low = k_td - A_Z * (np.cos(4 * np.pi * 0.48) + 1)
        assert r["touchdown_knee_height_cm"] == pytest.approx(k_td * 100, abs=1e-4)
        assert r["lowest_knee_height_cm"] == pytest.approx(k_low * 100, abs=2e-3)
        assert r["knee_vertical_displacement_stance_cm"] == pytest.approx((k_td - k_low) * 100, abs=2e-3)


def test_touchdown_foot_angle_is_measured_along_the_fourth_toe():
    """MP -> T (the paper: "measured along the fourth toe"), not ankle -> tip: with the toe bent
    30 deg down from a metatarsus at 4 deg, the foot angle is 30 deg and the ankle -> tip line's
    angle follows from the two segments' geometry."""
    arrays, meta, _ = synthetic_rollout("granular", n_strides=4)
    MP = arrays["marker_MP"]
    gamma = 30 * DEG
    toe = np.array([np.cos(gamma), 0.0, -np.sin(gamma)])
    arrays = {**arrays, "marker_PP": MP + 0.006 * toe, "marker_T": MP + 0.017 * toe}
    g = gait.analyse_gait(arrays, meta, warmup_s=0.1)
    beta = 4 * DEG                                   # metatarsus (A -> MP) angle at touchdown
    ankle_tip = math.atan2(0.010 * math.sin(beta) + 0.017 * math.sin(gamma),
                           0.010 * math.cos(beta) + 0.017 * math.cos(gamma))
    for r in g.rows:
        assert r["touchdown_foot_angle_deg"] == pytest.approx(30.0, abs=0.05)
        assert r["touchdown_ankle_tip_angle_deg"] == pytest.approx(ankle_tip / DEG, abs=0.1)


def test_kinematic_takeoff_needs_flexion_after_extension():
    t = np.arange(200) * DT
    ph = t / (200 * DT)
    knee = _eased(ph, [(0, 80), (1.0, 150)])            # extends all stride, never flexes
    assert math.isnan(gait.kinematic_takeoff(t, knee, 0.0, t[-1]))
    knee = _eased(ph, [(0, 90), (0.2, 80), (0.5, 150), (1.0, 60)])
    assert gait.kinematic_takeoff(t, knee, 0.0, t[-1]) == pytest.approx(0.5 * 200 * DT, abs=DT)


def test_energetics_known_dip_storage_substrate_and_work(granular_run):
    _, _, info, g, e_rows = granular_run
    for r in e_rows:
        e_td = _energy(0.0)
        assert r["E_touchdown"] == 1.0
        assert r["E_touchdown_J"] == pytest.approx(e_td, rel=1e-3)
        assert r["E_mid_stance"] == pytest.approx(_energy(D_KNEE / 2) / e_td, abs=2e-3)
        assert r["E_mid_stance"] < 0.9                          # the dip is real, not a rounding
        aerial_phase = 0.5 * (D_KNEE + (LH_SHIFT + 0.05 - 0.05) / PERIOD_SAMPLES)
        assert r["E_aerial"] == pytest.approx(_energy(aerial_phase) / e_td, abs=3e-3)
        assert r["delta_E_mech"] == pytest.approx(1 - r["E_mid_stance"])
        assert r["E_storage"] == pytest.approx(E_TENDON_MAX / e_td, rel=5e-3)   # peak at mid-stance
        # the peak may fall between two samples: sin^2 is lower there by <= (pi/0.34 * dt/2/T)^2 ~ 0.5%
        assert r["E_storage_max_stance"] == pytest.approx(E_TENDON_MAX / e_td, rel=5e-3)
        assert r["E_storage_max_stance"] >= r["E_storage"]
        assert r["E_return"] == pytest.approx(R * r["E_storage"])
        # ledger quantities are exact relative to the measured E_touchdown (checked above to 1e-3)
        e_m = r["E_touchdown_J"]
        assert r["E_return_measured"] == pytest.approx(E_TENDON_MAX / e_m, rel=1e-6)
        assert r["E_substrate_bed_work"] == pytest.approx(E_SUB / e_m, rel=1e-6)
        # the paper's E_substrate: F = mg while the foot sinks to DEPTH_MAX (phase 0 .. 0.21), then
        # rises again (no work): integral F d|z| = mg DEPTH_MAX
        assert r["E_substrate"] == pytest.approx(MASS * G * DEPTH_MAX / e_td, rel=0.01)
        # the paper's granular W_muscle = E_substrate + delta_E_mech, from the construction
        dE = 1 - _energy(D_KNEE / 2) / e_td
        assert r["W_muscle"] == pytest.approx(MASS * G * DEPTH_MAX / e_td + dE, rel=0.01)
        assert r["W_actuator_positive"] == pytest.approx((W_KNEE + W_HIP) * T_STRIDE / 2 / e_m, rel=1e-9)
        assert r["W_actuator_positive_joint_knee"] == pytest.approx(W_KNEE * T_STRIDE / 2 / e_m, rel=1e-9)


def test_solid_uses_force_takeoff_and_no_substrate_loss():
    arrays, meta, _, = synthetic_rollout("solid", n_strides=4)
    g = gait.analyse_gait(arrays, meta, warmup_s=0.05)
    e_rows, _ = analyse_energetics(arrays, meta, g.strides)
    assert g.rows and all(r["takeoff_source"] == "force" for r in g.rows)
    assert all(r["duty_factor"] == pytest.approx((FORCE_OFF + 0.9) / PERIOD_SAMPLES, abs=1e-6) for r in g.rows)
    assert all(r["E_substrate"] == 0.0 for r in e_rows)
    # the paper's solid W_muscle = delta_E_mech - R E_storage, from the construction: mid-stance at
    # half the force-based stance, tendon energy E_TENDON_MAX sin^2(pi (phase - 0.06) / 0.34) there
    ph_mid = 0.5 * (FORCE_OFF + 0.9) / PERIOD_SAMPLES
    e_td = _energy(0.0)
    storage = E_TENDON_MAX * np.sin(np.pi * (ph_mid - 0.06) / 0.34) ** 2 / e_td
    for r in e_rows:
        assert r["W_muscle"] == pytest.approx(1 - _energy(ph_mid) / e_td - R * storage, abs=3e-3)
        assert r["W_muscle"] == pytest.approx(r["delta_E_mech"] - r["E_return"])


def test_statistics_never_crash_with_few_individuals():
    assert stats.ancova_substrate([1.0, 2.0], ["solid", "granular"], [1, 1], [0.07, 0.07])["F"] is None
    same = stats.ancova_substrate(np.full(8, 7.5), ["solid"] * 4 + ["granular"] * 4, np.linspace(1, 1.3, 8),
                                  np.linspace(0.065, 0.08, 8))          # e.g. a frequency the prior pins
    assert same["F"] is None and same["reason"] == "the variable has no variance"
    res = stats.one_way_anova({"E_touchdown": [1.0], "E_mid_stance": [0.8], "E_aerial": [0.9]})
    assert res["F"] is None and "needs" in res["reason"]
    rng = np.random.default_rng(1)
    svl = np.r_[rng.normal(0.072, 0.006, 7)] * np.ones(2)[:, None]
    y = np.r_[np.full(7, 3.2), np.full(7, 2.2)] + rng.normal(0, 0.2, 14)
    res = stats.ancova_substrate(y, ["solid"] * 7 + ["granular"] * 7, rng.normal(1.1, 0.2, 14), svl.ravel())
    assert res["P"] < 0.001 and res["df"] == [1, 11]
    res = stats.one_way_anova({"E_touchdown": np.ones(7), "E_mid_stance": 0.8 + rng.normal(0, 0.05, 7),
                               "E_aerial": 0.97 + rng.normal(0, 0.05, 7)})
    pair = {(x["group1"], x["group2"]): x for x in res["tukey"]}
    assert pair[("E_mid_stance", "E_touchdown")]["reject"]


# ------------------------------------------------------------------ end to end
def _finite_or_reason(rec):
    if rec["sim"] is None:
        return bool(rec["reason"])
    mean, sd = rec["sim"]
    return math.isfinite(mean) and (sd is None and bool(rec["reason"]) or sd is not None and math.isfinite(sd))


def test_report_end_to_end_on_saved_rollouts(tmp_path, capsys):
    from terrainrun.analysis.recording import record_policy, save_rollout
    from terrainrun.cli.main import main
    from terrainrun.model.morphology import sample_individuals

    paths = []
    for k, ind in enumerate(sample_individuals(2, seed=0)):
        for env_id in PURE_TERRAIN_ENV_ID.values():
            env = gym.make(env_id, morphology=ind, randomize_morphology=False, max_episode_steps=None)
            zero = np.zeros(env.action_space.shape)
            arrays, meta = record_policy(env.unwrapped, lambda obs, zero=zero: zero, 2.0, seed=k)
            env.close()
            paths.append(str(save_rollout(tmp_path / f"{meta['terrain']}_{k}.npz", arrays, meta)))
    out = tmp_path / "rep"
    assert main(["report", "--rollout", *paths, "--out", str(out)]) == 0
    for name in ("metrics.json", "report.md", "report.html", "strides.csv", "figures/fig5_com.png",
                 "figures/fig9_solid.png", "figures/fig11_granular.png"):
        assert (out / name).is_file(), name
    text = (out / "metrics.json").read_text()
    doc = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in metrics.json"))
    ref = load_li2012()
    keys = [k for tab in ("gait_table2", "energetics_table3") for k in ref[tab]
            if k not in ("columns", "notes", "normalization")]
    for terrain in ("solid", "granular"):
        for key in keys:
            rec = doc[terrain][key]
            assert set(rec) >= {"sim", "paper", "within_1sd", "per_individual"}
            assert _finite_or_reason(rec), (terrain, key, rec)
    assert doc["solid"]["stride_frequency_Hz"]["paper"] == ref["gait_table2"]["stride_frequency_Hz"][0]
    assert len(doc["headline_findings"]) == len(ref["headline_findings"])
    assert all(f["status"] in ("reproduced", "not reproduced", "not assessed") for f in doc["headline_findings"])
    # rollouts hold no agent to run the experiments: those two findings say why, in all three outputs
    by_id = {f["id"]: f for f in doc["headline_findings"]}
    for fid in ("foot_area", "transition"):
        assert by_id[fid]["status"] == "not assessed" and "saved rollouts only" in by_id[fid]["reason"]
    for page in ((out / "report.md").read_text(), (out / "report.html").read_text()):
        assert page.count("Not run: saved rollouts only") == 2
    from terrainrun.versions import NUMERICAL_PACKAGES
    assert all(doc["info"]["versions"][name] for name in NUMERICAL_PACKAGES)      # what the numbers depend on
    assert "Package versions: " in (out / "report.md").read_text()
    assert "data:image/png;base64," in (out / "report.html").read_text()
    # one terrain only: the other is reported missing, still without NaN
    out1 = tmp_path / "rep_solid"
    assert main(["report", "--rollout", paths[0], "--out", str(out1)]) == 0
    doc1 = json.loads((out1 / "metrics.json").read_text())
    assert doc1["granular"]["duty_factor"]["sim"] is None and "granular" in doc1["granular"]["duty_factor"]["reason"]
    assert "granular" in doc1["missing"]
    # a policy that falls before a full stride: the report says so instead of NaN means
    from terrainrun.analysis.recording import load_rollout
    arrays, meta = load_rollout(paths[0])
    fallen = save_rollout(tmp_path / "fallen.npz", {k: v[:400] for k, v in arrays.items()}, {**meta, "fell": True})
    out2 = tmp_path / "rep_fallen"
    assert main(["report", "--rollout", str(fallen), paths[1], "--out", str(out2)]) == 0
    doc2 = json.loads((out2 / "metrics.json").read_text())
    rec = doc2["solid"]["stride_length_m"]
    assert rec["sim"] is None and "fell" in rec["reason"] and rec["per_individual"] == [None]
    assert doc2["granular"]["stride_length_m"]["per_individual"] != []   # the other file still analysed
    assert "fell" in (out2 / "report.md").read_text()
    # determinism: the same rollouts give identical metrics, and re-recording with the same seed
    # gives identical rollouts
    out3 = tmp_path / "rep_again"
    assert main(["report", "--rollout", *paths, "--out", str(out3)]) == 0
    assert (out3 / "metrics.json").read_text() == text
    ind = sample_individuals(2, seed=0)[0]
    env = gym.make(PURE_TERRAIN_ENV_ID["granular"], morphology=ind, randomize_morphology=False, max_episode_steps=None)
    again, _ = record_policy(env.unwrapped, lambda obs: np.zeros(env.action_space.shape), 2.0, seed=0)
    first, _ = load_rollout(paths[1])
    for key in ("marker_T", "com_m", "cum_substrate_J"):
        np.testing.assert_array_equal(again[key], first[key])


def test_report_without_agents_names_the_directory(tmp_path, capsys):
    from terrainrun.cli.main import main

    assert main(["report", "--agents", str(tmp_path / "nowhere"), "--out", str(tmp_path / "r")]) == 2
    assert PURE_TERRAIN_ENV_ID["solid"].split("/")[-1] in capsys.readouterr().err
