"""terrainrun.common: the shared finite checks, JSON cleaning and gravity constant."""
import json
import math

import numpy as np
import pytest

from terrainrun.common import GRAVITY_M_PER_S2, finite_mean, is_finite_number, to_jsonable
from terrainrun.model.morphology import Morphology


@pytest.mark.parametrize("v, ok", [(1, True), (-2.5, True), (0.0, True), (True, False), (math.nan, False),
                                   (math.inf, False), ("1", False), (None, False)])
def test_is_finite_number(v, ok):
    assert is_finite_number(v) is ok


def test_finite_mean_skips_none_nan_and_inf():
    assert finite_mean([1.0, None, math.nan, 3.0, math.inf]) == 2.0
    assert math.isnan(finite_mean([None, math.nan]))


def test_to_jsonable_is_strict_json():
    doc = to_jsonable({1: np.float64(0.5), "a": np.array([1.0, np.nan]), "t": (np.int64(3), np.bool_(True)),
                       "m": Morphology(mass_kg=0.012)})
    text = json.dumps(doc, allow_nan=False)            # raises if a NaN slipped through
    back = json.loads(text)
    assert back["1"] == 0.5 and back["a"] == [1.0, None] and back["t"] == [3, True]
    assert back["m"]["mass_kg"] == 0.012


def test_one_gravity_everywhere():
    from terrainrun.sim import LizardSim
    assert GRAVITY_M_PER_S2 == 9.81
    np.testing.assert_array_equal(LizardSim().model.opt.gravity, [0.0, 0.0, -9.81])
