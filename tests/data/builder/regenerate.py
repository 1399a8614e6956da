"""Save the builder's MJCF, morphologies and granular elements of the models tests/test_builder.py
compares with (run from the repository root, only for a deliberate model change)."""
import json

import numpy as np

from terrainrun.model.builder import build_lizard
from terrainrun.model.morphology import Morphology, sample_morphology

out = "tests/data/builder"   # run from the repository root
cases = {
    "solid_mean": (Morphology(), dict(terrain="solid")),
    "granular_mean": (Morphology(), dict(terrain="granular")),
    "transition_mean": (Morphology(), dict(terrain="transition", transition_x_m=0.5)),
    "transition_reverse_sampled": (sample_morphology(np.random.default_rng(7)),
                                   dict(terrain="transition", transition_x_m=-0.3,
                                        transition_order="granular_to_solid")),
    "granular_sampled_dt": (sample_morphology(np.random.default_rng(3)), dict(terrain="granular", timestep_s=2.5e-4)),
}
index = {}
for name, (morph, kw) in cases.items():
    spec = build_lizard(morph, **kw)
    open(f"{out}/{name}.xml", "w").write(spec.xml)
    index[name] = {"morphology": morph.to_dict(), "build_kwargs": kw,
                   "elements": [{"name": e.name, "body": e.body, "pos_local_m": e.pos_local_m.tolist(),
                                 "normal_local": e.normal_local.tolist(), "area_m2": e.area_m2} for e in spec.elements],
                   "bed_x_range_m": [str(x) for x in spec.bed_x_range_m]}
json.dump(index, open(f"{out}/cases.json", "w"), indent=1)
