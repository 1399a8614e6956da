"""Hind-limb resilience from passive work loops (Methods "Resilience measurements of hind
limb", Fig. 2A, Fig. 8): torque about the ankle vs the foot's angular displacement while the
anesthetized foot is pushed onto and lifted off a sandpaper force plate. Resilience
R = 1 - loop area / area under the loading curve = (work returned) / (work done).
The paper: R = 0.44 +- 0.12 (3 animals, 64 trials), independent of maximal torque, maximal
angular displacement and loading rate; passive ankle torsional stiffness ~1e-3 Nm/rad
(Appendix, "Tendon spring stiffness").

Trials run on the real model (``workloop_rig.PassiveFootRig``) over a grid of press depths
(-> maximal torque and displacement) and press speeds (-> loading rate). Defaults: depths 1.5,
3.0 and 4.5 mm (from light toe loading to just short of the ankle end of the foot meeting the
plate, about 5 mm for the mean animal), speeds 5, 10, 20, 40 and 80 mm/s (~30x in loading rate).
Loading rate = maximal torque / time from first contact to maximal torque (Nm/s). SI units.

The paper's protocol: foot deformation filmed at 250 frame/s (Methods), so a work loop whose
loading lasts under ``MIN_LOADING_FRAMES`` = 20 frames (80 ms) could not have been digitized as
one. The paper's statistics (R = 0.44, no trend) are compared with the trials that the paper
could have filmed (``resolvable_at_paper_frame_rate``); the faster presses are reported
separately (``fast_presses``, with the trends over all trials), a prediction beyond the paper's
data (docs/physics.md: what the toes' inertia does to single presses).

The limb is anesthetized: its relaxed lower-leg muscle is a spring k_m in series with the
tendon, k_m derived from the paper's anesthetized ankle stiffness (see ``workloop_rig``); the
running model keeps the isometric strut (``muscle_stiffness_N_per_m=math.inf`` here).

``matplotlib.ticker`` is imported inside ``plot_workloop`` (matplotlib, about half a second):
``terrainrun --help`` imports this module through ``terrainrun.validation``.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import stats

from terrainrun.common import new_figure, save_figure
from terrainrun.model.builder import FOOT_JOINT_DAMPING_NMS, GROUND_FRICTION
from terrainrun.model.morphology import Morphology
from terrainrun.validation import options as O
from terrainrun.validation.workloop_rig import PRESS_CLEARANCE_M, PassiveFootRig

PRESS_DEPTHS_M = (1.5e-3, 3.0e-3, 4.5e-3)
PRESS_SPEEDS_M_PER_S = (0.005, 0.01, 0.02, 0.04, 0.08)
PAPER_VIDEO_FRAME_RATE_HZ = 250.0   # Methods, "Resilience measurements of hind limb"
MIN_LOADING_FRAMES = 20             # video frames a loading branch needs to be digitized as a loop
PREDICTORS = ("loading_rate", "max_torque_Nm", "max_angular_displacement_rad")


def loop_resilience(x, y) -> tuple[float, float, float]:
    """(R, work in, work out) of a load-unload loop y(x), split at the largest x (trapezoids)."""
    x, y = np.asarray(x), np.asarray(y)
    i = int(np.argmax(x))
    w_in = float(np.trapezoid(y[:i + 1], x[:i + 1]))
    w_out = float(-np.trapezoid(y[i:], x[i:]))
    return (w_out / w_in if w_in > 0 else float("nan")), w_in, w_out


def analyse_trial(s: dict, press_depth_m: float, speed_m_per_s: float) -> dict:
    tau, dth, t = s["torque_Nm"], s["dtheta_rad"], s["t_s"]
    r, w_in, w_out = loop_resilience(dth, tau)
    r_tendon, _, _ = loop_resilience(s["tendon_stretch_m"], s["tendon_tension_N"])
    contact = np.flatnonzero(s["F_z_N"] > 0)
    i_max = int(np.argmax(tau))
    t_load = t[i_max] - t[contact[0]] if len(contact) else float("nan")
    i_peak = int(np.argmax(dth))      # end of the loading branch (largest displacement)
    # loading branch as filmed: first contact to the largest displacement
    t_branch = t[i_peak] - t[contact[0]] if len(contact) else float("nan")
    frames = t_branch * PAPER_VIDEO_FRAME_RATE_HZ
    load = slice(0, i_peak + 1)
    k = float(np.dot(tau[load], dth[load]) / np.dot(dth[load], dth[load]))
    return {"press_depth_m": press_depth_m, "press_speed_m_per_s": speed_m_per_s,
            "max_torque_Nm": float(tau.max()), "max_angular_displacement_rad": float(dth.max()),
            "loading_rate": float(tau.max() / t_load) if t_load > 0 else float("nan"),  # Nm/s
            "resilience": r, "work_in_J": w_in, "work_out_J": w_out,
            "loading_time_s": float(t_branch),
            "loading_video_frames": float(frames),
            "resolvable_at_paper_frame_rate": bool(frames >= MIN_LOADING_FRAMES),
            "tendon_resilience": r_tendon,   # cross-check: the tendon's own loop (tension vs stretch)
            "ankle_stiffness_Nm_per_rad": k,  # least squares tau = k dtheta on loading
            "max_vertical_force_N": float(s["F_z_N"].max()),
            "residual_angular_displacement_rad": float(dth[-1]),   # after lift-off
            "max_tendon_stretch_m": float(s["tendon_stretch_m"].max())}


def trend(trials: list[dict], key: str) -> dict:
    """Linear fit of R on one trial property; delta_R_over_range = slope * range of the property
    (needs >= 2 distinct values; the p-value of a zero slope needs >= 3 trials)."""
    x = np.array([tr[key] for tr in trials])
    y = np.array([tr["resilience"] for tr in trials])
    if len(x) < 2 or np.ptp(x) == 0:
        return {"slope": float("nan"), "p_value": float("nan"), "r": float("nan"),
                "delta_R_over_range": float("nan")}
    if len(x) == 2:
        slope = float((y[1] - y[0]) / (x[1] - x[0]))
        return {"slope": slope, "p_value": float("nan"), "r": float(np.sign(slope)),
                "delta_R_over_range": slope * float(np.ptp(x))}
    lr = stats.linregress(x, y)
    return {"slope": float(lr.slope), "p_value": float(lr.pvalue), "r": float(lr.rvalue),
            "delta_R_over_range": float(lr.slope * np.ptp(x))}


def run_workloop(press_depths_m=PRESS_DEPTHS_M, press_speeds_m_per_s=PRESS_SPEEDS_M_PER_S,
                 friction: float = GROUND_FRICTION[0], clearance_m: float = PRESS_CLEARANCE_M,
                 timestep_s: float = 5e-4, morphology: Morphology | None = None,
                 foot_joint_damping_Nms_per_rad: float = FOOT_JOINT_DAMPING_NMS,
                 muscle_stiffness_N_per_m: float | None = None) -> dict:
    """All trials of the grid depths x speeds; resilience mean/sd, trends, stiffness."""
    depths = O.positive_list("press_depths_m", press_depths_m, "m")
    speeds = O.positive_list("press_speeds_m_per_s", press_speeds_m_per_s, "m/s")
    O.positive("friction", friction)
    O.nonnegative("clearance_m", clearance_m, "m")
    O.open_interval("timestep_s", timestep_s, 0.0, 1e-3, "s")
    O.nonnegative("foot_joint_damping_Nms_per_rad", foot_joint_damping_Nms_per_rad, "Nms/rad")
    if muscle_stiffness_N_per_m is not None and not math.isinf(muscle_stiffness_N_per_m):
        O.positive("muscle_stiffness_N_per_m", muscle_stiffness_N_per_m, "N/m")
    rig = PassiveFootRig(morphology, friction=friction, clearance_m=clearance_m, timestep_s=timestep_s,
                         foot_joint_damping_Nms_per_rad=foot_joint_damping_Nms_per_rad,
                         muscle_stiffness_N_per_m=muscle_stiffness_N_per_m)
    for dp in depths:
        if dp >= rig.max_press_m:
            raise ValueError(f"press_depths_m has value {dp!r}; allowed: 0 < depth < {rig.max_press_m:.4g} m"
                             " (deeper, the rig presses the ankle itself into the plate)")
    trials, cols = [], {}
    for dp in depths:
        for sp in speeds:
            s = rig.press(dp, sp)
            trials.append(analyse_trial(s, dp, sp))
            s = {"trial": np.full(len(s["t_s"]), len(trials) - 1), **s}
            for key, v in s.items():
                cols.setdefault(key, []).extend(v.tolist())
    filmed = [tr for tr in trials if tr["resolvable_at_paper_frame_rate"]]
    fast = [tr for tr in trials if not tr["resolvable_at_paper_frame_rate"]]
    if len(filmed) < 2:
        raise ValueError(f"press_speeds_m_per_s {list(speeds)!r} x press_depths_m {list(depths)!r} give"
                         f" {len(filmed)} trial(s) whose loading lasts >= {MIN_LOADING_FRAMES} frames at"
                         f" {PAPER_VIDEO_FRAME_RATE_HZ:g} frame/s; allowed: grids with at least 2 such"
                         " (slower presses or deeper presses)")
    r = np.array([tr["resilience"] for tr in filmed])
    r_fast = np.array([tr["resilience"] for tr in fast])
    return {
        "experiment": "workloop",
        # the paper's statistics over the presses its 250 frame/s video could resolve
        "resilience_mean": float(r.mean()),
        "resilience_sd": float(r.std(ddof=1)) if len(r) > 1 else 0.0,
        "n_trials": len(filmed),
        "n_trials_total": len(trials),
        "min_loading_time_s": MIN_LOADING_FRAMES / PAPER_VIDEO_FRAME_RATE_HZ,
        "tendon_resilience_mean": float(np.mean([tr["tendon_resilience"] for tr in filmed])),
        "ankle_stiffness_Nm_per_rad": float(np.mean([tr["ankle_stiffness_Nm_per_rad"] for tr in filmed])),
        "trends": {key: trend(filmed, key) for key in PREDICTORS},
        # beyond the paper's data: presses loading in under 80 ms, and trends over every trial
        "fast_presses": {
            "n_trials": len(fast),
            "resilience_mean": float(r_fast.mean()) if len(fast) else float("nan"),
            "resilience_min": float(r_fast.min()) if len(fast) else float("nan"),
            "resilience_max": float(r_fast.max()) if len(fast) else float("nan"),
            "trends_all_trials": {key: trend(trials, key) for key in PREDICTORS},
        },
        "muscle_stiffness_N_per_m": rig.muscle_stiffness_N_per_m,          # inf: isometric strut
        "tendon_stiffness_N_per_m": rig.tendon_stiffness_N_per_m,
        "series_stiffness_N_per_m": rig.series_stiffness_N_per_m,          # k k_m / (k + k_m)
        # the series system's torsional stiffness about the ankle alone, k_eff r_A^2
        "series_ankle_stiffness_Nm_per_rad": rig.series_stiffness_N_per_m * rig.sim.morphology.ankle_radius_m ** 2,
        "friction": friction, "timestep_s": timestep_s,
        "foot_joint_damping_Nms_per_rad": foot_joint_damping_Nms_per_rad,
        "trials": trials,
        "series": {"loops": cols},
    }


def plot_workloop(result: dict, path) -> None:
    """Work loops (as Fig. 8A-C) and R vs loading rate (Fig. 8F)."""
    c = result["series"]["loops"]
    trial = np.asarray(c["trial"])
    fig, (ax, ax2) = new_figure(2)
    for i in range(len(result["trials"])):
        m = trial == i
        ax.plot(np.asarray(c["dtheta_rad"])[m], np.asarray(c["torque_Nm"])[m] * 1e3, lw=0.8)
    ax.set_xlabel("angular displacement dtheta (rad)")
    ax.set_ylabel("torque about the ankle (mNm)")
    ax.set_title(f"R = {result['resilience_mean']:.3f} +- {result['resilience_sd']:.3f}"
                 f" (n = {result['n_trials']} filmable of {result['n_trials_total']})")
    from matplotlib.ticker import NullFormatter

    for filmed, style, label in ((True, "o", "loading >= 80 ms (filmable at 250 frame/s)"),
                                 (False, "x", "faster presses (beyond the paper's data)")):
        sel = [tr for tr in result["trials"] if tr["resolvable_at_paper_frame_rate"] == filmed]
        if sel:
            ax2.semilogx([tr["loading_rate"] for tr in sel], [tr["resilience"] for tr in sel], style,
                         label=label)
    ax2.xaxis.set_minor_formatter(NullFormatter())
    ax2.axhspan(0.44 - 0.12, 0.44 + 0.12, color="0.9", label="paper 0.44 +- 0.12")
    ax2.axhline(0.44, color="k", lw=0.8)
    ax2.set_xlabel("loading rate (Nm/s)")
    ax2.set_ylabel("resilience R")
    ax2.set_ylim(0, 1)
    ax2.legend(fontsize=8)
    save_figure(fig, path)
