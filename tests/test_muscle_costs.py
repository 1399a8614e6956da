"""analysis.muscle_costs: each candidate cost against its formula on hand-computed force histories."""
import math

import numpy as np
import pytest

from terrainrun.analysis.muscle_costs import COSTS, MuscleCostMeter

# floats through SIMD, BLAS and libm: .ci/run runs these again with numpy's CPU dispatch reduced
pytestmark = pytest.mark.numerics


def test_meter_against_hand_sums():
    meter = MuscleCostMeter(np.array([0.01, 10.0]))
    dt = 0.005
    forces = [(-0.005, 0.0), (0.01, 5.0), (0.0, 10.0)]      # a = (0.5, 0), (1, 0.5), (0, 1)
    for f in forces:
        meter.add(np.array(f), dt, metabolic_J=0.002)
    a = np.array([[0.5, 0.0], [1.0, 0.5], [0.0, 1.0]])
    expected = {"metabolic_J": 0.006, "impulse_s": a.sum() * dt, "effort2_s": (a ** 2).sum() * dt,
                "effort3_s": (a ** 3).sum() * dt, "force_rate": np.abs(np.diff(a, axis=0)).sum()}
    assert meter.peak_activation == 1.0
    per = meter.per_metre(0.5)
    assert set(per) == set(COSTS)
    for k, v in expected.items():
        assert per[k] == pytest.approx(v / 0.5, rel=1e-12), k


def test_a_steady_force_costs_no_force_rate_and_impulse_grows_with_time():
    meter = MuscleCostMeter(np.array([2.0]))
    for _ in range(10):
        meter.add(np.array([1.0]), 0.01, metabolic_J=0.0)
    assert meter.totals["force_rate"] == 0.0
    assert meter.totals["impulse_s"] == pytest.approx(0.05, rel=1e-12)
    assert meter.totals["effort2_s"] == pytest.approx(0.025, rel=1e-12)


@pytest.mark.parametrize("distance", [0.0, -0.1, float("nan")])
def test_no_cost_per_metre_without_forward_travel(distance):
    meter = MuscleCostMeter(np.array([1.0]))
    meter.add(np.array([0.5]), 0.01, metabolic_J=0.1)
    assert all(math.isnan(v) for v in meter.per_metre(distance).values())


@pytest.mark.parametrize("bad", [np.array([1.0, 0.0]), np.array([[1.0]]), np.array([-1.0])])
def test_force_limits_must_be_positive(bad):
    with pytest.raises(ValueError, match="force_max_N has value .*allowed: a vector of positive forces"):
        MuscleCostMeter(bad)


def test_a_force_vector_of_another_length_is_refused():
    meter = MuscleCostMeter(np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match=r"force_N has shape \(3,\); allowed: \(2,\), one force per limit"):
        meter.add(np.zeros(3), 0.01, metabolic_J=0.0)
