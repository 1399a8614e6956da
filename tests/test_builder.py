"""The model builder by parts produces the model the single-template builder produced.

tests/data/builder/ holds that builder's MJCF for five models (mean and sampled individuals,
every terrain, both transition orders, another timestep) with their morphologies and granular
elements, saved before it was split into parts. Regenerate them only for a deliberate model
change (``python tests/data/builder/regenerate.py``, and say so in CHANGELOG.md).
"""
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from terrainrun.model.builder import build_lizard
from terrainrun.model.morphology import Morphology

DATA = Path(__file__).parent / "data" / "builder"
CASES = json.loads((DATA / "cases.json").read_text())


def _arrays(model: mujoco.MjModel) -> dict:
    out = {}
    for name in dir(model):
        if name.startswith("_"):
            continue
        value = getattr(model, name)
        if isinstance(value, np.ndarray):
            out[name] = value
    return out


# The compiled model passes through libm (sin, cos, sqrt of the MJCF's angles and sizes) and MuJoCo's
# SIMD code paths, which differ in the last bits between CPUs (seen: -0.3608179266209849 against
# -0.36081792662098494 on a foot-plate normal). Floats are compared to 1e-12 relative (about 4500
# ulps, far below any modelling change: the smallest deliberate one, a 1% size, is 1e-2) plus
# 1e-15 absolute for values that are zero up to rounding; integers and names must be identical.
RTOL, ATOL = 1e-12, 1e-15


def _assert_same(new, old, what: str) -> None:
    new, old = np.asarray(new), np.asarray(old)
    if np.issubdtype(old.dtype, np.floating):
        np.testing.assert_allclose(new, old, rtol=RTOL, atol=ATOL, err_msg=what)
    else:
        np.testing.assert_array_equal(new, old, err_msg=what)


@pytest.mark.numerics
@pytest.mark.parametrize("name", sorted(CASES))
def test_compiled_model_equals_the_saved_one(name):
    case = CASES[name]
    spec = build_lizard(Morphology.from_dict(case["morphology"]), **case["build_kwargs"])
    new = _arrays(mujoco.MjModel.from_xml_string(spec.xml))
    old = _arrays(mujoco.MjModel.from_xml_string((DATA / f"{name}.xml").read_text()))
    assert set(new) == set(old) and len(new) > 100
    for key in old:
        _assert_same(new[key], old[key], key)
    assert [(e.name, e.body) for e in spec.elements] == [(e["name"], e["body"]) for e in case["elements"]]
    for e, saved in zip(spec.elements, case["elements"]):
        for field in ("pos_local_m", "normal_local", "area_m2"):
            _assert_same(getattr(e, field), saved[field], f"{e.name}.{field}")
    _assert_same([float(x) for x in spec.bed_x_range_m], [float(x) for x in case["bed_x_range_m"]], "bed_x_range_m")


def test_a_changed_model_fails_the_comparison():
    """The tolerance is far tighter than a model change: a tibia 1% longer is caught."""
    case = CASES["solid_mean"]
    morph = dict(case["morphology"])
    morph["tibia_length_m"] *= 1.01
    new = _arrays(mujoco.MjModel.from_xml_string(build_lizard(Morphology.from_dict(morph), **case["build_kwargs"]).xml))
    old = _arrays(mujoco.MjModel.from_xml_string((DATA / "solid_mean.xml").read_text()))
    with pytest.raises(AssertionError):
        for k in old:
            _assert_same(new[k], old[k], k)
