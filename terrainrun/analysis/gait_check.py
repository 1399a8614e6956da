"""Gait check of an episode from its per-step foot forces: periodic strides and diagonal
coordination (the bar of ``terrainrun evaluate``; also a term of the open-loop gait search).

``info_log``: one dict per control step with ``foot_forces_N`` (RH, LH, RF, LF vertical ground
force, N) and ``weight_N`` (body weight, N); ``dt_s``: the control step, s.
"""
from __future__ import annotations

import numpy as np

from terrainrun.analysis.gait import FORCE_THRESHOLD_BW, G_M_PER_S2, contact_mask

PERIOD_TOLERANCE = 0.3    # an RH touchdown interval within 30% of the median is a regular stride
PERIODIC_FRACTION = 0.7   # periodic: at least 70% of the intervals are regular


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
            "weight_N": info["mass_kg"] * G_M_PER_S2}
