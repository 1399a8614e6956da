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


@pytest.mark.parametrize("name", sorted(CASES))
def test_compiled_model_equals_the_saved_one(name):
    case = CASES[name]
    spec = build_lizard(Morphology.from_dict(case["morphology"]), **case["build_kwargs"])
    new = _arrays(mujoco.MjModel.from_xml_string(spec.xml))
    old = _arrays(mujoco.MjModel.from_xml_string((DATA / f"{name}.xml").read_text()))
    assert set(new) == set(old) and len(new) > 100
    for key in old:
        np.testing.assert_array_equal(new[key], old[key], err_msg=key)
    elements = [{"name": e.name, "body": e.body, "pos_local_m": e.pos_local_m.tolist(),
                 "normal_local": e.normal_local.tolist(), "area_m2": e.area_m2} for e in spec.elements]
    assert elements == case["elements"]
    assert [str(x) for x in spec.bed_x_range_m] == case["bed_x_range_m"]

