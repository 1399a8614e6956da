"""The ground objects (``model.terrains``) against what the simulation, the env and the string
builder do today: each ground's bed extent, surface and flags are the ones ``LizardSim`` fills its
force law's parameters with for the same keywords; the multi course's draw is the env's for the
same seeds, consuming the generator the same way; the env's keywords map to the grounds with the
env's error texts; a model built from a ground is the string builder's, bit for bit, and the
saved reference models' (tests/data/builder, at test_builder's tolerance).
"""
import json
import math
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils import seeding

import terrainrun  # noqa: F401  (registers the ids)
from terrainrun.config import ConfigError
from terrainrun.envs.registration import TASK_KWARGS
from terrainrun.model.builder import build_lizard, build_model, compile_lizard
from terrainrun.model.morphology import Morphology
from terrainrun.model.terrains import (
    BED_DEPTH_M,
    COURSES,
    TRACK_HALF_LENGTH_M,
    Bed,
    Board,
    MultiTerrainCourse,
    Transition,
    terrain_from_kwargs,
)

DATA = Path(__file__).parent / "data" / "builder"
MULTI = "terrainrun/LizardMultiTerrain-v5"
GROUNDS = [Board(), Bed(), Transition(), Transition("granular_to_solid", 0.5), Transition("solid_to_granular", 0.3),
           Transition("granular_to_solid", -0.3), Transition("solid_to_granular", 0.4372819364)]


def _sim_keywords(ground) -> dict:
    """LizardSim's keywords for ``ground`` today (terrain name, transition track)."""
    if isinstance(ground, Transition):
        return {"terrain": "transition", "transition_x_m": ground.distance_m, "transition_order": ground.order}
    return {"terrain": ground.name}


def _arrays(model: mujoco.MjModel) -> dict:
    return {k: getattr(model, k) for k in dir(model)
            if not k.startswith("_") and isinstance(getattr(model, k), np.ndarray)}


def _bed_params(sim) -> dict:
    """The simulation's force-law parameters for the bed: whether the law runs, the bed's extent
    along x and its surface (m), from its params (named fields of one record, or a vector indexed
    by ``physics.state``'s P_* constants)."""
    p = sim.params
    if p.dtype.names:
        r = p[0]
        return {"granular": bool(r["granular"]), "bed_x_min_m": float(r["bed_x_min_m"]),
                "bed_x_max_m": float(r["bed_x_max_m"]), "surface_z_m": float(r["surface_z_m"])}
    from terrainrun.physics import state as S
    return {"granular": bool(p[S.P_GRANULAR]), "bed_x_min_m": float(p[S.P_BED_X_MIN]),
            "bed_x_max_m": float(p[S.P_BED_X_MAX]), "surface_z_m": float(p[S.P_SURFACE_Z])}


def _assert_sim_is_on(sim, ground, what) -> None:
    """``sim`` runs the force law where ``ground`` says, with its bed's extent and surface."""
    params = _bed_params(sim)
    assert params.pop("granular") == ground.granular == (ground.bed_x_range_m is not None), what
    assert params == ground.bed_fields(), what
    assert sim.terrain == ground.name, what
    assert sim.spec.bed_x_range_m == (ground.bed_fields()["bed_x_min_m"], ground.bed_fields()["bed_x_max_m"]), what


@pytest.mark.parametrize("ground", GROUNDS, ids=repr)
def test_bed_extent_surface_and_flags_are_the_simulations(ground):
    from terrainrun.sim import LizardSim
    sim = LizardSim(**_sim_keywords(ground))
    _assert_sim_is_on(sim, ground, repr(ground))
    lo, hi = ground.bed_x_range_m or (-math.inf, math.inf)
    assert ground.bed_fields() == {"surface_z_m": 0.0, "bed_x_min_m": lo, "bed_x_max_m": hi}


MULTI_OVERRIDES = {
    "registered": {},
    "weighted": {"course_weights": {"solid": 0.0, "granular": 2.0, "solid_to_granular": 1.0, "granular_to_solid": 0.5},
                 "transition_distance_range_m": (2.0, 3.5)},
    "one": {"course_weights": {"granular_to_solid": 1.0}},
}


@pytest.mark.parametrize("overrides", MULTI_OVERRIDES.values(), ids=MULTI_OVERRIDES.keys())
def test_multi_course_draws_what_the_env_draws(overrides):
    kw = {**TASK_KWARGS[MULTI], **overrides}
    course = terrain_from_kwargs("multi", course_weights=kw["course_weights"],
                                 transition_distance_range_m=kw["transition_distance_range_m"])
    env = gym.make(MULTI, **overrides)
    try:
        for seed in range(12):
            _, info = env.reset(seed=seed)
            ground = course.draw(seeding.np_random(seed)[0])
            assert info["course"] == ground.course, seed
            assert info["transition_distance_m"] == getattr(ground, "distance_m", None), seed
            _assert_sim_is_on(env.unwrapped.sim, ground, f"seed {seed}")
    finally:
        env.close()


@pytest.mark.parametrize("seed", range(20))
def test_draw_consumes_the_generator_as_the_env_did(seed):
    """One choice over the courses of positive weight, then one uniform for a transition only."""
    weights = {"solid": 1.0, "granular": 0.0, "solid_to_granular": 3.0, "granular_to_solid": 2.0}
    course = MultiTerrainCourse(weights, (0.3, 1.0))
    rng, ref = np.random.default_rng(seed), np.random.default_rng(seed)
    ground = course.draw(rng)
    names = [c for c in COURSES if weights[c] > 0]
    w = np.array([weights[c] for c in names])
    name = names[int(ref.choice(len(names), p=w / w.sum()))]
    assert ground.course == name
    if name != "solid":
        assert ground.distance_m == float(ref.uniform(0.3, 1.0))
    assert rng.random() == ref.random()       # the same state after the draw


def test_env_keywords_map_to_grounds():
    assert terrain_from_kwargs("solid") == Board()
    assert terrain_from_kwargs("granular") == Bed()
    assert terrain_from_kwargs("transition") == Transition("solid_to_granular", 0.5)
    assert terrain_from_kwargs("transition", transition_order="granular_to_solid",
                               transition_distance_m=-2) == Transition("granular_to_solid", -2.0)
    assert terrain_from_kwargs("multi") == MultiTerrainCourse({c: 1.0 for c in COURSES}, (0.3, 1.0))
    # a keyword another terrain reads, at its default, is accepted (the env's rule)
    assert terrain_from_kwargs("solid", transition_order="solid_to_granular", course_weights=None) == Board()
    assert [Board().course, Bed().course, Transition("granular_to_solid").course] == ["solid", "granular",
                                                                                     "granular_to_solid"]


BAD_KEYWORDS = [
    {"terrain": "sand"},
    {"terrain": "transition", "transition_order": "sideways"},
    {"terrain": "transition", "transition_distance_m": 50.0},
    {"terrain": "transition", "transition_distance_m": True},
    {"terrain": "multi", "course_weights": {"solid": -1.0}},
    {"terrain": "multi", "course_weights": {"mud": 1.0}},
    {"terrain": "multi", "transition_distance_range_m": (1.0, 0.5)},
    {"terrain": "solid", "transition_order": "granular_to_solid"},
    {"terrain": "transition", "course_weights": {"solid": 1.0}},
    {"terrain": "granular", "transition_distance_range_m": (0.3, 2.0)},
]


@pytest.mark.parametrize("kw", BAD_KEYWORDS, ids=lambda kw: "-".join(map(str, kw.values())))
def test_bad_terrain_keywords_raise_the_envs_error(kw):
    from terrainrun.envs.lizard import LizardEnv
    with pytest.raises(ConfigError) as env_err:
        LizardEnv(**kw)
    with pytest.raises(ConfigError) as ours:
        terrain_from_kwargs(**kw)
    assert str(ours.value) == str(env_err.value)


def test_grounds_refuse_bad_tracks_and_courses():
    with pytest.raises(ValueError, match="transition_order"):
        Transition("sideways", 0.5)
    with pytest.raises(ValueError, match="transition_x_m"):
        Transition("solid_to_granular", TRACK_HALF_LENGTH_M)
    with pytest.raises(ConfigError, match="course_weights"):
        MultiTerrainCourse({"solid": 0.0})
    with pytest.raises(ValueError, match="transition_x_m"):
        build_lizard(Morphology(), Transition(), transition_x_m=0.3)
    with pytest.raises(TypeError, match="MultiTerrainCourse"):
        build_model(Morphology(), MultiTerrainCourse())


@pytest.mark.parametrize("ground", GROUNDS, ids=repr)
@pytest.mark.parametrize("timestep_s", [5e-4, 2.5e-4])
def test_model_from_a_ground_is_the_string_builders(ground, timestep_s):
    morph = Morphology()
    new = build_model(morph, ground, timestep_s)
    old = build_lizard(morph, timestep_s=timestep_s, **_sim_keywords(ground))   # by name and keywords
    assert (new.terrain, new.bed_x_range_m, new.ground) == (old.terrain, old.bed_x_range_m, old.ground)
    a, b = compile_lizard(new), compile_lizard(old)
    assert a.names == b.names
    for key, value in _arrays(b).items():
        np.testing.assert_array_equal(_arrays(a)[key], value, err_msg=key)
    assert build_lizard(morph, ground, timestep_s).xml == old.xml


CASES = json.loads((DATA / "cases.json").read_text())


@pytest.mark.parametrize("name", sorted(CASES))
def test_model_from_a_ground_is_the_saved_one(name):
    """tests/data/builder's models (test_builder's tolerance), built from ground objects."""
    case = CASES[name]
    kw = dict(case["build_kwargs"])
    terrain = kw.pop("terrain")
    ground = (Transition(kw.pop("transition_order", "solid_to_granular"), kw.pop("transition_x_m", 0.5))
              if terrain == "transition" else terrain_from_kwargs(terrain))
    spec = build_model(Morphology.from_dict(case["morphology"]), ground, **kw)
    new = _arrays(spec.mjspec.compile())
    old = _arrays(mujoco.MjModel.from_xml_string((DATA / f"{name}.xml").read_text()))
    assert set(new) == set(old)
    for key, value in old.items():
        if np.issubdtype(value.dtype, np.floating):
            np.testing.assert_allclose(new[key], value, rtol=1e-12, atol=1e-15, err_msg=key)
        else:
            np.testing.assert_array_equal(new[key], value, err_msg=key)
    assert [float(x) for x in spec.bed_x_range_m] == [float(x) for x in case["bed_x_range_m"]]


@pytest.mark.parametrize("ground", GROUNDS, ids=repr)
def test_ground_builds_on_a_bare_spec_where_it_says_its_bed_is(ground):
    spec = mujoco.MjSpec()
    ground.add_to(spec)
    model = spec.compile()
    names = {model.geom(i).name for i in range(model.ngeom)}
    assert "floor" in names and ("bed_bottom" in names) == ground.granular
    if not isinstance(ground, Transition):
        return
    bottom, floor = model.geom("bed_bottom"), model.geom("floor")
    lo, hi = ground.bed_x_range_m
    edge = lo if math.isfinite(lo) else hi
    box_edges = (bottom.pos[0] - bottom.size[0], bottom.pos[0] + bottom.size[0])
    # the bed's box starts at the boundary, to the 7 significant digits of its centre and half length
    # (about 25 m: 1e-5 m), as the MJCF text wrote them (model._precision); the force law's is exact
    assert min(abs(e - edge) for e in box_edges) <= 1e-5
    assert bottom.pos[2] + bottom.size[2] == pytest.approx(-BED_DEPTH_M)     # its rigid bottom 12 cm down
    assert floor.pos[2] + floor.size[2] == pytest.approx(ground.surface_z_m)  # the board's top at the surface
    assert (floor.pos[0] < edge) == (ground.order == "solid_to_granular")     # the board behind the boundary


def test_terrains_imports_nothing_above_the_model():
    """Only the model package and the shared helpers (the env and the simulation import it)."""
    code = ("import sys, terrainrun.model.terrains;"
            " print(' '.join(m for m in sys.modules if m.startswith('terrainrun')))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    allowed = ("terrainrun.model", "terrainrun.common", "terrainrun.config")
    assert "terrainrun.model.terrains" in loaded
    others = [m for m in loaded if not m.startswith(allowed) and m not in ("terrainrun", "terrainrun._autoregister")]
    assert others == []


def test_spec_pickles_and_copies_to_the_same_model():
    """LizardSpec carries its MjSpec as MJCF text through pickle and deepcopy (an MjSpec does not pickle)."""
    import copy
    import pickle
    spec = build_model(Morphology(), Transition("granular_to_solid", 0.4372819364))
    want = _arrays(compile_lizard(spec))
    for other in (copy.deepcopy(spec), pickle.loads(pickle.dumps(spec))):
        assert (other.ground, other.bed_x_range_m, other.xml) == (spec.ground, spec.bed_x_range_m, spec.xml)
        got = _arrays(compile_lizard(other))
        for key, value in want.items():
            np.testing.assert_array_equal(got[key], value, err_msg=key)
