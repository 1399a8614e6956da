"""The grounds the lizard runs on, as objects: each builds its own geometry into a ``mujoco.MjSpec``
and says where its granular bed lies, which the per-substep force law needs (flygym's arena
pattern: the arena builds its own geoms and tells the simulation what its ground does each step;
the law itself stays in ``terrainrun.physics``).

* ``Board()``: the rigid high-traction board (sandpaper), a plane at z = 0 (``name`` "solid").
* ``Bed()``: the 12 cm bed of glass beads over the whole track (``name`` "granular"): its free
  surface at z = 0 has no contact (the bed's force law acts on the elements below it, every
  substep), its rigid bottom ``BED_DEPTH_M`` down has.
* ``Transition(order, distance_m)``: a board and a bed meeting at x = ``distance_m`` (m), the board
  behind ("solid_to_granular") or ahead ("granular_to_solid"); both surfaces at z = 0, the track
  ``2 TRACK_HALF_LENGTH_M`` long and 2 m wide (``name`` "transition").
* ``MultiTerrainCourse(course_weights, transition_distance_range_m)``: not a ground but the draw of
  one per episode (``draw(rng)``, the env's terrain="multi").

Every ground has ``name`` (the simulation's terrain string), ``course`` (the env's
``info["course"]``), ``granular`` (whether the bed's force law must run each substep),
``bed_x_range_m`` ((x_min, x_max) in m of the bed along the track, None without a bed),
``surface_z_m`` (the free surface's height, m), ``bed_fields()`` (those as the force law's
parameters) and ``add_to(spec)``.

This module imports nothing above ``terrainrun.model`` (the env and the simulation import it). The
terrain keywords' schema and checks (``TERRAIN_SCHEMA``, ``check_terrain_keys``) give the env's
error texts; ``terrain_from_kwargs`` maps the env's keywords to a ground or a course.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import mujoco
import numpy as np

from terrainrun.common import is_finite_number
from terrainrun.config import ConfigError, Setting, check_settings, number_in, one_of, short_repr
from terrainrun.model import constants as C
from terrainrun.model._precision import sigs

TERRAINS = ("solid", "granular", "transition")             # the simulated grounds' names
TRANSITION_ORDERS = ("solid_to_granular", "granular_to_solid")
COURSES = ("solid", "granular") + TRANSITION_ORDERS        # what terrain="multi" draws from
ENV_TERRAINS = TERRAINS + ("multi",)                       # the env's terrain keyword
TRACK_HALF_LENGTH_M = 50.0      # the transition track's boxes extend this far each way, m
TRACK_HALF_WIDTH_M = 1.0        # the transition track's half width, m
BED_DEPTH_M = 0.12              # granular bed depth (paper: 12 cm), m
SURFACE_Z_M = 0.0               # the board's top and the bed's free surface, m
GROUND_FRICTION = (1.0, 0.005, 0.0001)   # sandpaper board: high traction (sliding, torsional, rolling)
BOARD_HALF_THICKNESS_M = 0.05   # the transition's board box (and the bed's bottom box), half thickness, m
BED_SURFACE_HALF_THICKNESS_M = 0.0005   # the transition's visual bed surface box, half thickness, m
PLANE_SIZE = (0.0, 0.0, 0.05)   # an infinite plane (MJCF size 0 0), grid spacing 5 cm for rendering
MAX_COURSE_WEIGHT = 1e6
DEFAULT_TRANSITION_DISTANCE_M = 0.5          # Transition's and the env's default boundary, m
DEFAULT_TRANSITION_RANGE_M = (0.3, 1.0)      # the multi course's boundary draw, m
# keywords only some terrains read, with their defaults: a course's draw on "multi", the track on
# "transition" (on "multi" each episode draws its own order and distance)
READ_ONLY_ON = {"course_weights": ("multi", None), "transition_distance_range_m": ("multi", DEFAULT_TRANSITION_RANGE_M),
                "transition_order": ("transition", "solid_to_granular"),
                "transition_distance_m": ("transition", DEFAULT_TRANSITION_DISTANCE_M)}
MULTI_COURSE_KEYS = tuple(k for k, (t, _) in READ_ONLY_ON.items() if t == "multi")


def _valid_course_weights(v) -> bool:
    """A mapping of course names (text) to finite numbers in [0, 1e6] (not booleans, not
    numeric text) with a positive sum."""
    if not isinstance(v, dict) or not all(isinstance(k, str) and k in COURSES for k in v):
        return False
    w = list(v.values())
    return all(is_finite_number(x) and 0 <= x <= MAX_COURSE_WEIGHT for x in w) and sum(w) > 0


def _valid_range(v) -> bool:
    """(lo, hi) of finite numbers (not booleans, not text), 0 < lo <= hi < the track's half length."""
    return (len(v) == 2 and all(is_finite_number(x) for x in v)
            and 0 < v[0] <= v[1] < TRACK_HALF_LENGTH_M)


TERRAIN_SCHEMA: dict[str, Setting] = {
    "terrain": one_of(*ENV_TERRAINS),
    "course_weights": Setting((dict, type(None)), "None (all courses equally likely) or a mapping"
                              " {course: weight} over 'solid', 'granular', 'solid_to_granular',"
                              " 'granular_to_solid', each weight a number in [0, 1e6] (not true/false or"
                              " text), with a positive sum",
                              lambda v: v is None or _valid_course_weights(v)),
    "transition_distance_range_m": Setting((tuple, list), f"(lo, hi), numbers (not true/false or text) with"
                                           f" 0 < lo <= hi < {TRACK_HALF_LENGTH_M:g} (the track's half"
                                           " length), m", _valid_range),
    "transition_distance_m": number_in(-TRACK_HALF_LENGTH_M, TRACK_HALF_LENGTH_M, "m", lo_open=True, hi_open=True),
    "transition_order": one_of(*TRANSITION_ORDERS),
}


def _same(value, default) -> bool:
    if isinstance(default, tuple):
        return isinstance(value, (tuple, list)) and tuple(value) == default
    return value == default


def check_terrain_keys(terrain, kwargs: dict, where: str) -> None:
    """A keyword the terrain does not read, set to other than its default, would be ignored: refused."""
    for key, (reader, default) in READ_ONLY_ON.items():
        if terrain != reader and key in kwargs and not _same(kwargs[key], default):
            raise ConfigError(f"{where}: key {key!r} has value {short_repr(kwargs[key], 80)} with terrain {terrain!r},"
                              f" which does not read it (only terrain={reader!r} does; the value would be ignored);"
                              " allowed: the default on this terrain (terrainrun.envs.registration.course_kwargs drops"
                              " such keys of an agent's keywords for another terrain)")


# ---------------------------------------------------------------------------------------- grounds
def add_ground_materials(spec: mujoco.MjSpec) -> None:
    """The board's checker and the sand's speckled textures and materials (once per spec)."""
    if spec.material("board") is not None:
        return
    tex2d = mujoco.mjtTexture.mjTEXTURE_2D
    spec.add_texture(name="grid", type=tex2d, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.45, 0.40, 0.35], rgb2=[0.40, 0.35, 0.30], width=256, height=256)
    spec.add_texture(name="sandtex", type=tex2d, builtin=mujoco.mjtBuiltin.mjBUILTIN_FLAT,
                     rgb1=[0.86, 0.78, 0.60], rgb2=[0.82, 0.74, 0.56], mark=mujoco.mjtMark.mjMARK_RANDOM,
                     random=0.2, markrgb=[0.7, 0.6, 0.45], width=256, height=256)
    for name, texture in (("board", "grid"), ("sand", "sandtex")):
        material = spec.add_material(name=name, texrepeat=[40, 40], reflectance=0.0)
        material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = texture


def _plane(spec: mujoco.MjSpec, name: str, z_m: float, contact: bool, **kw) -> mujoco.MjsGeom:
    """An infinite plane at height ``z_m``; ``contact``: the lizard's geoms collide with it. The
    ground geoms take the spec's default class for the rest (condim, solref, friction, rgba)."""
    return spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_PLANE, size=list(PLANE_SIZE),
                                   pos=[0.0, 0.0, z_m], contype=0, conaffinity=int(contact), **kw)


def _box(spec: mujoco.MjSpec, name: str, x_range_m, top_z_m: float, half_thickness_m: float, contact: bool,
         **kw) -> mujoco.MjsGeom:
    """A box spanning ``x_range_m`` along the track, 2 TRACK_HALF_WIDTH_M wide, its top at ``top_z_m``."""
    x0, x1 = x_range_m
    return spec.worldbody.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=sigs((0.5 * (x0 + x1), 0.0, top_z_m - half_thickness_m)),
        size=sigs((0.5 * (x1 - x0), TRACK_HALF_WIDTH_M, half_thickness_m)), contype=0,
        conaffinity=int(contact), **kw)


class Ground:
    """What every ground has (see the module docstring); subclasses set the class attributes."""
    name: ClassVar[str]
    granular: ClassVar[bool]
    surface_z_m: ClassVar[float] = SURFACE_Z_M

    @property
    def course(self) -> str:
        """The course's name (the env's ``info["course"]``)."""
        return self.name

    @property
    def bed_x_range_m(self) -> tuple[float, float] | None:
        """(x_min, x_max), m: where along the track the bed's grains are (None: no bed)."""
        return None

    def bed_fields(self) -> dict[str, float]:
        """The bed's fields of the force law's parameters (``sim.GranularParams``: surface_z_m,
        bed_x_min_m, bed_x_max_m; (-inf, inf) without a bed, where the law does not run)."""
        lo, hi = self.bed_x_range_m or (-math.inf, math.inf)
        return {"surface_z_m": self.surface_z_m, "bed_x_min_m": lo, "bed_x_max_m": hi}

    def add_to(self, spec: mujoco.MjSpec) -> None:
        """Build the ground's geoms (and its materials) into ``spec``'s world body."""
        raise NotImplementedError


@dataclass(frozen=True)
class Board(Ground):
    """The rigid high-traction board: a plane at z = 0, no bed."""
    name: ClassVar[str] = "solid"
    granular: ClassVar[bool] = False

    def add_to(self, spec: mujoco.MjSpec) -> None:
        add_ground_materials(spec)
        _plane(spec, C.FLOOR_GEOM, SURFACE_Z_M, True, material="board", friction=list(GROUND_FRICTION))


@dataclass(frozen=True)
class Bed(Ground):
    """The granular bed over the whole track: its free surface at z = ``surface_z_m`` (0) without
    contact (the force law acts below it), its rigid bottom ``BED_DEPTH_M`` (m) lower."""
    name: ClassVar[str] = "granular"
    granular: ClassVar[bool] = True
    depth_m: ClassVar[float] = BED_DEPTH_M

    @property
    def bed_x_range_m(self) -> tuple[float, float]:
        return (-math.inf, math.inf)

    def add_to(self, spec: mujoco.MjSpec) -> None:
        add_ground_materials(spec)
        _plane(spec, C.FLOOR_GEOM, SURFACE_Z_M, False, material="sand")
        _plane(spec, C.BED_BOTTOM_GEOM, SURFACE_Z_M - BED_DEPTH_M, True, friction=list(GROUND_FRICTION),
               rgba=[0.0, 0.0, 0.0, 0.0])


def check_track(order: str, distance_m: float) -> None:
    """The transition track's order and boundary, or a ValueError naming the bad one."""
    if order not in TRANSITION_ORDERS:
        raise ValueError(f"transition_order has value {order!r}; allowed: {TRANSITION_ORDERS}")
    try:
        ok = math.isfinite(distance_m) and abs(distance_m) < TRACK_HALF_LENGTH_M
    except (TypeError, OverflowError):
        ok = False
    if not ok:
        raise ValueError(f"transition_x_m has value {distance_m!r}; allowed: |x| < {TRACK_HALF_LENGTH_M} m")


@dataclass(frozen=True)
class Transition(Ground):
    """Board and bed boxes meeting at x = ``distance_m`` (m): the board behind the boundary and the
    bed beyond it ("solid_to_granular") or the other way round ("granular_to_solid"). Both tops at
    z = 0; the bed is a visual surface box without contact over its rigid bottom ``BED_DEPTH_M``
    down. ValueError for an order not in TRANSITION_ORDERS or |distance_m| >= TRACK_HALF_LENGTH_M."""
    order: str = "solid_to_granular"
    distance_m: float = DEFAULT_TRANSITION_DISTANCE_M
    name: ClassVar[str] = "transition"
    granular: ClassVar[bool] = True
    depth_m: ClassVar[float] = BED_DEPTH_M

    def __post_init__(self):
        check_track(self.order, self.distance_m)
        object.__setattr__(self, "distance_m", float(self.distance_m))

    @property
    def course(self) -> str:
        return self.order

    @property
    def _forward(self) -> bool:
        return self.order == "solid_to_granular"

    @property
    def board_x_range_m(self) -> tuple[float, float]:
        """(x_min, x_max), m: the board's part of the track."""
        far = TRACK_HALF_LENGTH_M
        return (-far, self.distance_m) if self._forward else (self.distance_m, far)

    @property
    def bed_x_range_m(self) -> tuple[float, float]:
        return (self.distance_m, math.inf) if self._forward else (-math.inf, self.distance_m)

    def add_to(self, spec: mujoco.MjSpec) -> None:
        add_ground_materials(spec)
        far, x0 = TRACK_HALF_LENGTH_M, self.distance_m
        bed_box = (x0, far) if self._forward else (-far, x0)
        friction = list(GROUND_FRICTION)
        _box(spec, C.FLOOR_GEOM, self.board_x_range_m, SURFACE_Z_M, BOARD_HALF_THICKNESS_M, True,
             material="board", friction=friction)
        _box(spec, "bed_surface", bed_box, SURFACE_Z_M, BED_SURFACE_HALF_THICKNESS_M, False, material="sand")
        _box(spec, C.BED_BOTTOM_GEOM, bed_box, SURFACE_Z_M - BED_DEPTH_M, BOARD_HALF_THICKNESS_M, True,
             friction=friction, rgba=[0.0, 0.0, 0.0, 0.0])


# ---------------------------------------------------------------------------------------- courses
class MultiTerrainCourse:
    """Each episode's course drawn at random: solid, granular or a transition either way
    (probabilities ``course_weights``, a mapping over COURSES; None: all equal), a transition's
    boundary uniform in ``transition_distance_range_m`` (m). Not a ground: ``draw`` one. The env
    builds ``Board()`` before its first reset (``first``)."""
    name = "multi"

    def __init__(self, course_weights: dict | None = None,
                 transition_distance_range_m: tuple[float, float] = DEFAULT_TRANSITION_RANGE_M):
        check_settings({"course_weights": course_weights, "transition_distance_range_m": transition_distance_range_m},
                       TERRAIN_SCHEMA, "MultiTerrainCourse")
        self.course_weights = dict(course_weights or {c: 1.0 for c in COURSES})
        self.transition_distance_range_m = tuple(float(x) for x in transition_distance_range_m)

    def __repr__(self) -> str:
        return (f"MultiTerrainCourse(course_weights={self.course_weights!r},"
                f" transition_distance_range_m={self.transition_distance_range_m!r})")

    def __eq__(self, other) -> bool:
        return (isinstance(other, MultiTerrainCourse) and self.course_weights == other.course_weights
                and self.transition_distance_range_m == other.transition_distance_range_m)

    @property
    def first(self) -> Board:
        """The ground before the first draw (the env's model before its first reset)."""
        return Board()

    def draw(self, rng: np.random.Generator) -> Board | Bed | Transition:
        """The episode's ground. Consumes ``rng`` as LizardEnv's draw did: one ``choice`` over the
        courses of positive weight, then one ``uniform`` for a transition's boundary only."""
        names = [c for c in COURSES if self.course_weights.get(c, 0.0) > 0]
        w = np.array([self.course_weights[c] for c in names], float)
        course = names[int(rng.choice(len(names), p=w / w.sum()))]
        if course == "solid":
            return Board()
        if course == "granular":
            return Bed()
        return Transition(course, float(rng.uniform(*self.transition_distance_range_m)))


def terrain_from_kwargs(terrain: str, *, where: str = "LizardEnv", **kwargs) -> Ground | MultiTerrainCourse:
    """The ground (or, terrain="multi", the course) of the env's terrain keywords: ``terrain`` and
    any of ``transition_order``, ``transition_distance_m`` (terrain="transition"),
    ``course_weights``, ``transition_distance_range_m`` (terrain="multi"). A ConfigError with the
    env's texts (``where``: its name) for a bad value or a keyword the terrain does not read set to
    other than its default; an unknown keyword is a ConfigError listing only these keys."""
    values = check_settings({"terrain": terrain, **kwargs}, TERRAIN_SCHEMA, where)
    check_terrain_keys(terrain, values, where)
    kw = {**{k: default for k, (_, default) in READ_ONLY_ON.items()}, **kwargs}
    if terrain == "solid":
        return Board()
    if terrain == "granular":
        return Bed()
    if terrain == "transition":
        return Transition(kw["transition_order"], float(kw["transition_distance_m"]))
    return MultiTerrainCourse(kw["course_weights"], kw["transition_distance_range_m"])
