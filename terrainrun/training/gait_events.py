"""A foot's contacts from its vertical ground force, and the gait check of an episode from its
per-step foot forces: what training (``training.agents.run_episode``'s stride frequency, the
open-loop gait search's gait term) and analysis (``analysis.gait``'s strides, ``terrainrun
evaluate``'s bar) measure alike, so it lies below both. NumPy only: a saved rollout is analysed
without Gymnasium.

Contacts (``contact_mask``, ``contact_events``): a foot is in stance while its vertical ground
force exceeds a threshold (``FORCE_THRESHOLD_BW``, 5% of body weight, as Li, Hsieh & Goldman
2012), debounced: force drop-outs shorter than ``MIN_SWING_S`` are bridged, stances shorter than
``MIN_STANCE_S`` dropped, so that contact chatter is ignored.

Gait check (``gait_check``): periodic strides and diagonal coordination (the bar of ``terrainrun
evaluate``; also a term of the open-loop gait search). ``info_log``: one dict per control step
with ``foot_forces_N`` (RH, LH, RF, LF vertical ground force, N) and ``weight_N`` (body weight,
N), as ``step_log`` makes it; ``dt_s``: the control step, s.
"""
from __future__ import annotations

import numpy as np

from terrainrun.common import GRAVITY_M_PER_S2

FORCE_THRESHOLD_BW = 0.05        # touchdown threshold, fraction of body weight
MIN_STANCE_S = 0.010             # shorter force bursts are chatter, not a stance
MIN_SWING_S = 0.020              # shorter force drop-outs are chatter, not a swing
# the gait check
PERIOD_TOLERANCE = 0.3    # an RH touchdown interval within 30% of the median is a regular stride
PERIODIC_FRACTION = 0.7   # periodic: at least 70% of the intervals are regular


# ---------------------------------------------------------------- contacts
def _runs(mask: np.ndarray) -> list[tuple[int, int, bool]]:
    """(start, stop, value) of the constant runs of a boolean array."""
    if mask.size == 0:
        return []
    edges = np.flatnonzero(np.diff(mask.astype(np.int8))) + 1
    starts = np.r_[0, edges]
    stops = np.r_[edges, mask.size]
    return [(int(a), int(b), bool(mask[a])) for a, b in zip(starts, stops)]


def contact_mask(force_N: np.ndarray, threshold_N: float, fs_Hz: float,
                 min_stance_s: float = MIN_STANCE_S, min_swing_s: float = MIN_SWING_S) -> np.ndarray:
    """Debounced contact: force > threshold, interior gaps < ``min_swing_s`` bridged, then
    contacts < ``min_stance_s`` removed."""
    c = np.asarray(force_N, dtype=float) > threshold_N
    n_swing, n_stance = int(round(min_swing_s * fs_Hz)), int(round(min_stance_s * fs_Hz))
    for a, b, v in _runs(c):
        if not v and a > 0 and b < c.size and b - a < n_swing:
            c[a:b] = True
    for a, b, v in _runs(c):
        if v and b - a < n_stance and a > 0 and b < c.size:
            c[a:b] = False
    return c


def contact_events(t_s: np.ndarray, force_N: np.ndarray, threshold_N: float, fs_Hz: float,
                   min_stance_s: float = MIN_STANCE_S, min_swing_s: float = MIN_SWING_S):
    """Touchdown and takeoff times (s) of a foot from its vertical force, debounced; each
    time is the threshold crossing interpolated between the two samples around it."""
    f = np.asarray(force_N, dtype=float)
    c = contact_mask(f, threshold_N, fs_Hz, min_stance_s, min_swing_s)
    on = np.flatnonzero(~c[:-1] & c[1:]) + 1
    off = np.flatnonzero(c[:-1] & ~c[1:]) + 1

    def crossing(i):
        f0, f1 = f[i - 1], f[i]
        w = 1.0 if f1 == f0 else float(np.clip((threshold_N - f0) / (f1 - f0), 0.0, 1.0))
        return t_s[i - 1] + w * (t_s[i] - t_s[i - 1])

    return np.array([crossing(i) for i in on]), np.array([crossing(i) for i in off])


# ---------------------------------------------------------------- gait check
def touchdowns(stance: np.ndarray) -> np.ndarray:
    return np.flatnonzero(np.diff(stance.astype(int)) > 0) + 1


def gait_check(dt_s: float, info_log: list) -> dict:
    """Periodic diagonal gait from the foot forces logged each control step (stance: > 5% of
    body weight, debounced). Periodic: >= 3 right-hind touchdowns, and at least
    ``PERIODIC_FRACTION`` of their intervals within ``PERIOD_TOLERANCE`` of the median
    (``stride_regularity``; an extra tap of the foot inside a stride splits one interval).
    Diagonal: while the right hind foot is in stance, the left fore foot is in stance more often
    than the right fore (``diagonal_overlap`` vs ``lateral_overlap``, both
    conditional on RH stance, so brief contacts do not inflate them). ``hind_phase_lag``: mean
    stride fraction from a RH touchdown to the next LH touchdown (0.5 = hind feet alternate)."""
    f = np.array([i["foot_forces_N"] for i in info_log])      # (n, 4): RH, LH, RF, LF
    w = info_log[0]["weight_N"]
    # debounced as the report's stride detection (a bounce on touchdown is not a new stride)
    stance = np.stack([contact_mask(f[:, j], FORCE_THRESHOLD_BW * w, 1.0 / dt_s) for j in range(4)], axis=1)
    none = {"periodic": False, "diagonal_overlap": None, "lateral_overlap": None,
            "hind_phase_lag_stride_fraction": None, "stride_period_s": None, "duty_factor_RH": None,
            "stride_regularity": None}
    if len(stance) < 20 or not stance[:, 0].any() or stance[:, 0].all():
        return none
    rh = stance[:, 0]
    td = touchdowns(rh)
    out = dict(none, duty_factor_RH=float(rh.mean()),
               diagonal_overlap=float(stance[rh, 3].mean()), lateral_overlap=float(stance[rh, 2].mean()))
    if len(td) < 3:
        return out
    intervals = np.diff(td)
    period = float(np.median(intervals))
    lh_td = touchdowns(stance[:, 1])
    lags = [((lh_td[(lh_td > a) & (lh_td < b)][0] - a) / (b - a)) for a, b in zip(td[:-1], td[1:])
            if np.any((lh_td > a) & (lh_td < b))]
    regular = float(np.mean(np.abs(intervals - period) <= PERIOD_TOLERANCE * period))
    out.update(periodic=bool(regular >= PERIODIC_FRACTION), stride_regularity=regular,
               stride_period_s=period * dt_s,
               hind_phase_lag_stride_fraction=float(np.mean(lags)) if lags else None)
    return out


def step_log(info: dict, fore_foot_forces_N) -> dict:
    """The per-step entry ``gait_check`` reads, from an env step's info and the fore-foot forces."""
    return {"foot_forces_N": np.concatenate([info["hind_foot_force_N"], fore_foot_forces_N]),
            "weight_N": info["mass_kg"] * GRAVITY_M_PER_S2}
