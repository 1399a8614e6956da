"""The shipping bar's gait check (terrainrun evaluate) on synthetic foot-force patterns."""
from types import SimpleNamespace

import numpy as np

from terrainrun.training.gait_events import gait_check

ENV = SimpleNamespace(dt=0.005)    # control step, s
W = 0.108


def _log(phase_offsets, n=400, period=26, duty=0.4, bounce=False):
    t = np.arange(n)
    forces = np.stack([((t / period + off) % 1.0 < duty) * 2 * W for off in phase_offsets], axis=1)
    if bounce:     # a one-step drop-out right after each RH touchdown: chatter, not a new stride
        td = np.flatnonzero(np.diff(forces[:, 0] > 0) & (forces[1:, 0] > 0)) + 1
        forces[np.minimum(td + 1, n - 1), 0] = 0.0
    return [{"foot_forces_N": f, "weight_N": W} for f in forces]


def test_trot_is_periodic_and_diagonal():
    res = gait_check(ENV.dt, _log([0.0, 0.5, 0.5, 0.0]))     # RH+LF together, LH+RF half a cycle later
    assert res["periodic"] and res["stride_regularity"] == 1.0
    assert res["diagonal_overlap"] == 1.0 and res["lateral_overlap"] == 0.0
    assert abs(res["hind_phase_lag_stride_fraction"] - 0.5) < 0.05
    assert abs(res["stride_period_s"] - 26 * 0.005) < 1e-9
    assert abs(res["duty_factor_RH"] - 0.4) < 0.05   # 10.4 of 26 steps rounds up


def test_pace_is_lateral_not_diagonal():
    res = gait_check(ENV.dt, _log([0.0, 0.5, 0.0, 0.5]))     # RH with RF
    assert res["lateral_overlap"] > res["diagonal_overlap"]


def test_touchdown_bounces_are_not_extra_strides():
    res = gait_check(ENV.dt, _log([0.0, 0.5, 0.5, 0.0], bounce=True))
    assert res["periodic"] and abs(res["stride_period_s"] - 0.13) < 1e-9


def test_irregular_contacts_are_not_periodic():
    rng = np.random.default_rng(0)
    gaps = rng.integers(6, 60, 40)
    rh = np.zeros(sum(gaps) + 10)
    for start in np.cumsum(gaps)[:-1]:
        rh[start:start + 5] = 2 * W
    log = [{"foot_forces_N": np.array([f, f, 0.0, f]), "weight_N": W} for f in rh]
    assert not gait_check(ENV.dt, log)["periodic"]
