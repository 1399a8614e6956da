"""Generate the lizard's MJCF from a :class:`Morphology` (morphology is data, the XML is derived).

Geometry (SI, metres): +x forward, +y left, +z up. Each limb lies in a "leg plane" that
contains the forward axis and makes the paper's sprawl angle with the horizontal plane in the
posterior view (theta_sprawl ~ 40 deg, Results: "the angle between the horizontal plane and the
leg orientation in the posterior view"), i.e. it is tilted 90 - 40 = 50 deg from the vertical; every joint
distal to the hip rotates about that plane's normal, so the hind limb is the paper's
two-dimensional strut-spring model (Fig. 7B) set at 40 deg sprawl. The hip and shoulder have
two axes, as in sprawling lizards: protraction/retraction about the vertical (positive = foot
forward on both sides) and adduction about the forward axis (positive = foot down, under the
body). All in-plane joint axes are local -y, so a positive angle turns the distal segment
"counter-clockwise" in the plane: extension at the knee, dorsiflexion at the ankle and
hyperextension at MP and PP (the directions that stretch the ventral tendon).

The elastic foot tendon is a MuJoCo *fixed* tendon whose length is sum_i r_i theta_i over
K, A, MP and PP (the paper's Appendix formula dl = sum r_i dtheta_i, exactly), with a
spring dead band so it resists stretch only; see ``terrainrun.physics.tendon``. The dead
band's upper end is the tendon's slack length, which the simulation moves with the lower-leg
muscle strut in series (``LizardSim.set_strut_command``); the ankle has no servo.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from terrainrun.common import GRAVITY_M_PER_S2
from terrainrun.model import constants as C
from terrainrun.model.morphology import Morphology
from terrainrun.physics import tendon as tendon_physics

# Mass shares of the body (sum to 1; assumed, lizard-like: trunk heavy, slender limbs).
MASS_SHARE = {
    "trunk": 0.56, "head": 0.10, "tail": 0.10,
    "thigh": 0.035, "shank": 0.022, "metatarsus": 0.007, "phalanx": 0.004, "toe": 0.002,
    "upperarm": 0.025, "forearm": 0.025,
}
# Reference (touchdown-like) directions of the segments in the leg plane, rad, measured
# from +x toward +z. Knee interior angle 90 deg, foot 12 deg below the ground line
# (Table 2 touchdown foot angle 12 deg on solid), the straight foot defines the tendon's rest length.
FEMUR_DIR_RAD = math.radians(315.0)
TIBIA_DIR_RAD = math.radians(225.0)
FOOT_DIR_RAD = math.radians(348.0)
HUMERUS_DIR_RAD = math.radians(255.0)
FOREARM_DIR_RAD = math.radians(285.0)
FORE_SPRAWL_RAD = math.radians(30.0)
HUMERUS_SVL_RATIO = 0.20     # forelimb segments (not in Table 1; assumed from lizard proportions)
FOREARM_SVL_RATIO = 0.18
FORE_FOOT_LENGTH_M = 0.006

# Joint ranges, rad (lower, upper). MP and PP flex by at most 0.05 rad: the toes bend under load
# only into the paper's c-shape (hyperextension, Fig. 7, 9), and a single ventral tendon over
# MP and PP otherwise has a zero-stiffness zig-zag mode (MP hyperextends while PP flexes with
# r_MP dth_MP + r_PP dth_PP = 0, no stretch; with 0.2 rad of flexion allowed, the loaded
# stance-foot rig still folded ankle-up/toes-down and lost 0.25 mm of stretch).
JOINT_RANGE = {
    "hip_add": (-0.6, 0.6), "hip_flex": (-1.2, 1.2), "knee": (-1.0, 1.2),
    "ankle": (-1.2, 0.9), "mp": (-0.05, 1.2), "pp": (-0.05, 1.2),
    "shoulder_add": (-0.6, 0.6), "shoulder_flex": (-1.2, 1.2), "elbow": (-1.0, 1.0),
}
# Muscle-like position servos at 11 g: kp (Nm/rad), force limit (Nm). Hip limit 0.01 Nm ~
# 3 body weights of foot force at a 3 cm moment arm (the paper's granular stance model needs a
# peak of 1.75 body weights per hind foot). In stance the ankle is held by the paper's strut in
# series with the foot tendon (Fig. 7B, ``STRUT_TIME_CONSTANT_S``); its servo is weak (a quarter
# of the paper's running ankle stiffness 0.012 Nm/rad) and acts only while the foot is off the
# ground (``LizardSim.set_swing_servos``): without it the unloaded foot, whose tendon is slack
# and whose joints weigh ~1e-8 kg m^2, flailed at 500+ rad/s into its joint limits.
ANKLE_SWING_SERVO_KP = 0.003
# The toes' swing servos (the digital flexors hold the toes in swing; the paper's foot is
# straight at touchdown): kp (Nm/rad) about the tendon's stiffness at PP, their damping
# (kv = kp SERVO_TIME_CONSTANT_S) what stops the light toes being whipped at 300-500 rad/s into
# their limits when the tendon is slack. Off in stance, like the ankle's.
TOE_SWING_SERVO_KP = 0.001
TOE_SWING_TARGET_RAD = 0.0
ACTUATOR_GAINS = {
    "mp": (TOE_SWING_SERVO_KP, 0.001), "pp": (TOE_SWING_SERVO_KP, 0.001),
    "hip_add": (0.025, 0.010), "hip_flex": (0.025, 0.010), "knee": (0.02, 0.008),
    "ankle": (ANKLE_SWING_SERVO_KP, 0.002),
    "shoulder_add": (0.012, 0.005), "shoulder_flex": (0.012, 0.005), "elbow": (0.01, 0.004),
}
# The lower-leg muscle strut (Fig. 7B): a rigid strut whose length the policy commands, the
# foot tendon in series from its distal end to the digit tip. Its length follows the command
# with this first-order time constant (s; muscle activation/deactivation is ~10-40 ms, MuJoCo's
# muscle default 10 ms), and is held otherwise: isometric in stance unless the command moves.
# The command is the ankle angle (rad, within the ankle's range) at which the tendon becomes
# taut with straight toes and the knee at its reference angle: slack length r_A * angle.
STRUT_TIME_CONSTANT_S = 0.01
# The strut's strength: it yields (lengthens) where the tendon's tension would exceed this, N.
# Three times the paper's peak running tension 3.4 N (small-lizard muscle works at about a third
# of its maximal stress in steady running). Without a limit a fully shortened strut on a
# dorsiflexed foot pre-stretched the tendon by 2.6 mm (11 N) and drove the toes past their limits.
STRUT_MAX_FORCE_N = 10.0
# The strut's largest shortening/lengthening speed, m/s: about 10 fibre lengths per second for a
# lower-leg muscle of ~1 cm (assumed; fast lizard muscle). It keeps the strut from snapping the
# light foot: at r_A = 1.25 mm it moves the ankle at up to 80 rad/s.
STRUT_MAX_SPEED_M_PER_S = 0.1
# Joint limits: MuJoCo's default soft limit (0.02 s time constant) lets the foot joints, of
# ~1e-9 kg m^2, run far past their range under 1e-4 Nm. A stiff limit (time constant two
# substeps, the shortest MuJoCo accepts, and a hard impedance) keeps them within 0.02 rad
# under the paper's 3.4 N tendon tension plus a 2-body-weight foot load (tests/test_foot.py).
LIMIT_SOLIMP = (0.99, 0.999, 0.001)
# kv = kp * tau: servo velocity gain, s. Muscle is strongly damped (force-velocity); with 2 ms
# (~0.3 of critical at the hip) bang-bang commands swung the light limbs at 200-300 rad/s into
# their joint limits (up to 0.4 rad past them); 8 ms is ~1.2 of critical at the hip.
SERVO_TIME_CONSTANT_S = 0.008
# Servo targets stay this far inside each joint's range, rad: a servo commanded to the bony stop
# itself drives the joint into it at full speed.
SERVO_RANGE_INSET_RAD = 0.1
# Armature (rotor-like inertia, kg m^2). The toes weigh ~0.07 g (inertia ~2e-9 kg m^2 at MP): the
# tendon snapped them into their stops at 250-370 rad/s and a limit caught one 0.5 ms step late
# let them overshoot by 0.1-0.15 rad. 5e-8 at MP and PP stands for the digital flexors' and
# tendons' co-moving mass and keeps every hinge within 0.04 rad of its range under random and
# bang-bang actions; the passive work loop's R drops from 0.44 to 0.41 with it (the tendon's own
# loop stays 0.44), and its rate trend over every press from -0.09 to -0.01 (docs/physics.md).
# The ankle keeps its small value (the relaxed foot's work loop depends on it).
ANKLE_ARMATURE_KG_M2 = 2e-9
TOE_ARMATURE_KG_M2 = 5e-8
JOINT_ARMATURE_KG_M2 = 3e-8     # hip, knee, shoulder, elbow: bang-bang commands slammed them too
# Passive damping of the ankle, MP and PP joints, Nms/rad. Was 2e-6 as a numerical stabilizer;
# the environments stay stable without it (env, energy, kernel and soak tests pass with 0), and
# the paper's foot has no such loss besides the tendon's (R = 0.44), so it is 0. Kept as a
# constant so the work-loop rig can still set one (``--foot-joint-damping``).
FOOT_JOINT_DAMPING_NMS = 0.0
GROUND_FRICTION = (1.0, 0.005, 0.0001)   # sandpaper board: high traction
# Thigh, shank, upper arm and forearm do not collide with the ground: a running lizard stands on
# its feet (the foot capsules start at the ankle and wrist, so heel and palm contacts remain).
# With them colliding, the tuned gaits "walked" on shanks and forearms (0.3 body weights each on
# average) with the hind feet nearly unloaded. On sand they still feel the bed's force law.
NO_GROUND = 'contype="0" conaffinity="0"'

CONTACT_SOLREF = (0.002, 1.0)   # contact time constant 2 ms (< 45 ms stance), critically damped
BED_DEPTH_M = 0.12              # granular bed depth (paper: 12 cm)


@dataclass
class GranularElement:
    """A flat element that feels the granular force law: a plate of ``area_m2`` centred at
    ``pos_local_m`` on ``body``, with unit normal ``normal_local`` (body frame)."""
    name: str
    body: str
    pos_local_m: np.ndarray
    normal_local: np.ndarray
    area_m2: float


@dataclass
class LizardSpec:
    """Everything the environment needs to know about one generated lizard."""
    xml: str
    morphology: Morphology
    terrain: str
    elements: list[GranularElement] = field(default_factory=list)
    bed_x_range_m: tuple[float, float] = (-math.inf, math.inf)   # where the grains are (transition)


def _v(*xs: float) -> str:
    return " ".join(f"{x:.7g}" for x in xs)


def _dir(angle_rad: float) -> np.ndarray:
    """Unit vector in the leg plane's local x-z."""
    return np.array([math.cos(angle_rad), 0.0, math.sin(angle_rad)])


def _up_in_plane_frame(tilt_rad: float) -> np.ndarray:
    """World +z expressed in a leg-plane frame rotated by ``tilt_rad`` about x."""
    return np.array([0.0, math.sin(tilt_rad), math.cos(tilt_rad)])


def _plate_normal(segment_dir: np.ndarray, up_local: np.ndarray) -> np.ndarray:
    """Normal of a foot plate lying along ``segment_dir``: the part of 'up' orthogonal to it."""
    n = up_local - np.dot(up_local, segment_dir) * segment_dir
    return n / np.linalg.norm(n)


TERRAINS = ("solid", "granular", "transition")
TRANSITION_ORDERS = ("solid_to_granular", "granular_to_solid")
TRACK_HALF_LENGTH_M = 50.0      # the transition track's boxes extend this far each way, m

# The renderer's scale (visual only: MuJoCo's physics never reads model.stat.extent, and no array of
# the compiled model changes with it). MuJoCo states the clip planes and the shadow map's reach as
# fractions of model.stat.extent (MJCF visual/map), and the compiler would take the extent from the
# geoms' bounding box: 0.17 m for the lizard on a plane, but 100 m on the transition track, whose
# boxes reach +-TRACK_HALF_LENGTH_M; the near plane then lay 1 m from the side camera, beyond the
# lizard 0.35 m away, and the frame was black. So the builder fixes the extent at the lizard's
# scale on every terrain and states each distance in metres.
VIEW_EXTENT_M = 0.2                     # model.stat.extent (MJCF statistic/extent), about the lizard's length, m
SIDE_CAMERA_POS_M = (0.0, -0.35, 0.06)  # the "side" camera from the trunk, tracking the CoM (trackcom), m
CLIP_NEAR_M = 0.002                     # near clip plane's distance from the camera, m (the lizard: 0.3-0.4 m;
# 0.01 of VIEW_EXTENT_M, the fraction the model had: MuJoCo also sets cam_intrinsic's focal length from it,
# and the compiled arrays stay those of tests/data/builder)
CLIP_FAR_M = 10.0                       # far clip plane's distance, m: the plane's ground then ends 0.5 deg
# below the horizon, seen from the camera 9 cm up (the transition track, 2 m wide, shows to under 2 m; a
# plane drawn to 20 m or farther leaves shadow artifacts in a renderer's first frame, seen with EGL)
SHADOW_HALF_WIDTH_M = 0.2               # the sun's shadow map covers |x|, |y| up to this from the origin, m
# (the sun is fixed in the world, so the lizard casts a shadow over its first 0.2 m only; a wider map leaves
# dark patches near its edge (seen at 0.5 m) and shadow acne on the distant plane (1 m and more); a shadow
# along the run needs a light that tracks the lizard, a change of the model's arrays)


def build_lizard(morph: Morphology, terrain: str = "solid", timestep_s: float = 5e-4,
                 transition_x_m: float = 0.5, transition_order: str = "solid_to_granular") -> LizardSpec:
    """Return the MJCF text and granular elements of ``morph`` on ``terrain``. On
    ``"transition"`` the track is a rigid board for x < ``transition_x_m`` (m) and a granular
    bed beyond it (``"granular_to_solid"``: the other way round); both surfaces at z = 0."""
    if terrain not in TERRAINS:
        raise ValueError(f"terrain has value {terrain!r}; allowed: {TERRAINS}")
    if transition_order not in TRANSITION_ORDERS:
        raise ValueError(f"transition_order has value {transition_order!r}; allowed: {TRANSITION_ORDERS}")
    if not (math.isfinite(transition_x_m) and abs(transition_x_m) < TRACK_HALF_LENGTH_M):
        raise ValueError(f"transition_x_m has value {transition_x_m!r}; allowed: |x| < {TRACK_HALF_LENGTH_M} m")
    body = _Body(morph)
    trunk = _trunk(body)
    limbs = [_hind_limb(body, side, sgn) for side, sgn in (("R", -1.0), ("L", 1.0))]
    limbs += [_fore_limb(body, side, sgn) for side, sgn in (("R", -1.0), ("L", 1.0))]
    floor, bed_x_range = _terrain(terrain, transition_x_m, transition_order)
    xml = _document(timestep_s, floor, trunk, "".join(limbs), _tendons(morph), _actuators(morph))
    return LizardSpec(xml=xml, morphology=morph, terrain=terrain, elements=body.elements, bed_x_range_m=bed_x_range)


class _Body:
    """The morphology's derived sizes and masses, and the granular elements the parts add."""

    def __init__(self, morph: Morphology):
        self.m = morph
        self.L, self.W = morph.trunk_length_m, morph.pelvic_width_m
        self.trunk_hw = 0.55 * self.W          # trunk half-width, m
        self.trunk_hh = 0.35 * self.W          # trunk half-height, m (dorso-ventrally flattened)
        self.neck_len = 0.003
        self.head_len = max(morph.svl_m - self.L - 2 * self.neck_len, 0.005)
        self.mass = {k: v * morph.mass_kg for k, v in MASS_SHARE.items()}
        self.elements: list[GranularElement] = []

    def add_element(self, name, body, pos, normal, area) -> None:
        self.elements.append(GranularElement(name, body, np.asarray(pos, float),
                                             np.asarray(normal, float) / np.linalg.norm(normal), float(area)))


def _trunk(b: _Body) -> str:
    """Trunk, head and tail geoms and the midline markers; belly, head and tail also meet the
    grains if they sink (horizontal plates)."""
    m, L, W, mass = b.m, b.L, b.W, b.mass
    tail_pitch = math.radians(15.0)
    tail_start = np.array([-L / 2 - b.neck_len, 0.0, 0.0])
    tail_end = tail_start + m.tail_length_m * np.array([-math.cos(tail_pitch), 0, math.sin(tail_pitch)])
    head_start = np.array([L / 2 + b.neck_len, 0, 0.1 * b.trunk_hh])
    head_end = head_start + np.array([b.head_len, 0, 0])
    tail_r = 0.25 * W
    head_r = 0.35 * W
    xml = (f"""
      <geom name="trunk_geom" type="ellipsoid" size="{_v(L / 2 + b.neck_len, b.trunk_hw, b.trunk_hh)}\""""
           f""" mass="{mass['trunk']:.7g}" rgba="0.76 0.70 0.55 1"/>
      <geom name="head_geom" type="capsule" fromto="{_v(*head_start, *head_end)}" size="{head_r:.7g}\""""
           f""" mass="{mass['head']:.7g}" rgba="0.72 0.66 0.52 1"/>
      <geom name="tail_geom" type="capsule" fromto="{_v(*tail_start, *tail_end)}" size="{tail_r:.7g}\""""
           f""" mass="{mass['tail']:.7g}" rgba="0.80 0.74 0.60 1"/>
      <site name="N" pos="{_v(L / 2 + b.neck_len, 0, b.trunk_hh)}" size="0.001"/>
      <site name="CoM" pos="{_v(0, 0, b.trunk_hh)}" size="0.001"/>
      <site name="P" pos="{_v(-L / 2, 0, b.trunk_hh)}" size="0.001"/>""")
    for i, x in enumerate(np.linspace(-L / 2, L / 2, 4)):
        b.add_element(f"belly_{i}", C.TRUNK_BODY, [x, 0, -b.trunk_hh], [0, 0, 1], L * 2 * b.trunk_hw / 4)
    b.add_element("head", C.TRUNK_BODY, (head_start + head_end) / 2 - [0, 0, head_r], [0, 0, 1],
                  b.head_len * 2 * head_r)
    for i, f in enumerate((0.25, 0.75)):
        p = tail_start + f * (tail_end - tail_start) - [0, 0, tail_r]
        b.add_element(f"tail_{i}", C.TRUNK_BODY, p, [0, 0, 1], m.tail_length_m * 2 * tail_r / 2)
    return xml


def _hinge(name: str, side: str, axis: str = "0 -1 0", armature: float = JOINT_ARMATURE_KG_M2,
           damping: float | None = 0.0) -> str:
    """A hinge joint with its range (``JOINT_RANGE``); the fore limbs' carry no damping attribute."""
    lo, hi = JOINT_RANGE[name]
    tail = "" if damping is None else f' damping="{damping:.3g}"'
    return (f'<joint name="{name}_{side}" type="hinge" axis="{axis}" range="{lo:.5g} {hi:.5g}"'
            f' armature="{armature:.3g}"{tail}/>')


_HIND_SEG_R = {"thigh": 0.0015, "shank": 0.00125, "metatarsus": 0.00110, "phalanx": 0.00075, "toe": 0.0005}
_FOOT_RGBA = 'rgba="0.55 0.45 0.35 1"'


def _hind_limb(b: _Body, side: str, sgn: float) -> str:
    """Thigh and shank in the sprawled leg plane (hip with two axes), then the foot."""
    m, mass = b.m, b.mass
    tilt_from_vertical = math.pi / 2 - m.sprawl_angle_rad
    tilt = -tilt_from_vertical if side == "R" else tilt_from_vertical
    up = _up_in_plane_frame(tilt)
    knee = m.femur_length_m * _dir(FEMUR_DIR_RAD)
    ankle_rel = m.tibia_length_m * _dir(TIBIA_DIR_RAD)
    add_axis = "1 0 0" if side == "R" else "-1 0 0"
    feet = _hind_foot(b, side, up)
    n_thigh = _plate_normal(_dir(FEMUR_DIR_RAD), up)
    n_shank = _plate_normal(_dir(TIBIA_DIR_RAD), up)
    b.add_element(f"thigh_{side}", f"thigh_{side}", knee / 2, n_thigh, m.femur_length_m * 2 * _HIND_SEG_R["thigh"])
    b.add_element(f"shank_{side}", f"shank_{side}", ankle_rel / 2, n_shank,
                  m.tibia_length_m * 2 * _HIND_SEG_R["shank"])
    return f"""
      <body name="thigh_{side}" pos="{_v(-b.L / 2, sgn * b.W / 2, 0)}" euler="{_v(tilt, 0, 0)}">
        {_hinge("hip_add", side, add_axis)}
        {_hinge("hip_flex", side, _v(*(up if side == "R" else -up)))}
        <site name="H_{side}" pos="0 0 0" size="0.001"/>
        <geom name="thigh_{side}_geom" type="capsule" fromto="{_v(0, 0, 0, *knee)}" size="{_HIND_SEG_R['thigh']}\"""" \
        f""" mass="{mass['thigh']:.7g}" {NO_GROUND}/>
        <body name="shank_{side}" pos="{_v(*knee)}">
          {_hinge("knee", side)}
          <site name="K_{side}" pos="0 0 0" size="0.001"/>
          <geom name="shank_{side}_geom" type="capsule" fromto="{_v(0, 0, 0, *ankle_rel)}\"""" \
        f""" size="{_HIND_SEG_R['shank']}" mass="{mass['shank']:.7g}" {NO_GROUND}/>
          <body name="metatarsus_{side}" pos="{_v(*ankle_rel)}">{feet}
          </body>
        </body>
      </body>"""


def _hind_foot(b: _Body, side: str, up: np.ndarray) -> str:
    """Metatarsus, proximal phalanx and distal toe (the strut-spring foot's A, MP, PP joints) and
    the foot area split along the foot: metatarsus 35%, proximal phalanx 25%, distal toe 40%."""
    m, mass = b.m, b.mass
    l_pp = m.proximal_phalanx_fraction * m.fourth_toe_length_m
    l_toe = m.fourth_toe_length_m - l_pp
    foot = _dir(FOOT_DIR_RAD)
    mp_rel, pp_rel, tip_rel = m.tarsals_metatarsals_length_m * foot, l_pp * foot, l_toe * foot
    n_foot, A = _plate_normal(foot, up), m.hind_foot_area_m2
    b.add_element(f"hindfoot_{side}_0", f"metatarsus_{side}", mp_rel / 2, n_foot, 0.35 * A)
    b.add_element(f"hindfoot_{side}_1", f"phalanx_{side}", pp_rel / 2, n_foot, 0.25 * A)
    b.add_element(f"hindfoot_{side}_2", f"toe_{side}", tip_rel * 0.25, n_foot, 0.20 * A)
    b.add_element(f"hindfoot_{side}_3", f"toe_{side}", tip_rel * 0.75, n_foot, 0.20 * A)
    seg = _HIND_SEG_R
    return f"""
            {_hinge("ankle", side, armature=ANKLE_ARMATURE_KG_M2, damping=FOOT_JOINT_DAMPING_NMS)}
            <site name="A_{side}" pos="0 0 0" size="0.001"/>
            <geom name="metatarsus_{side}_geom" type="capsule" fromto="{_v(0, 0, 0, *mp_rel)}\"""" \
        f""" size="{seg['metatarsus']}" mass="{mass['metatarsus']:.7g}" {_FOOT_RGBA}/>
            <body name="phalanx_{side}" pos="{_v(*mp_rel)}">
              {_hinge("mp", side, armature=TOE_ARMATURE_KG_M2, damping=FOOT_JOINT_DAMPING_NMS)}
              <site name="MP_{side}" pos="0 0 0" size="0.001"/>
              <geom name="phalanx_{side}_geom" type="capsule" fromto="{_v(0, 0, 0, *pp_rel)}\"""" \
        f""" size="{seg['phalanx']}" mass="{mass['phalanx']:.7g}" {_FOOT_RGBA}/>
              <body name="toe_{side}" pos="{_v(*pp_rel)}">
                {_hinge("pp", side, armature=TOE_ARMATURE_KG_M2, damping=FOOT_JOINT_DAMPING_NMS)}
                <site name="PP_{side}" pos="0 0 0" size="0.001"/>
                <geom name="toe_{side}_geom" type="capsule" fromto="{_v(0, 0, 0, *tip_rel)}\"""" \
        f""" size="{seg['toe']}" mass="{mass['toe']:.7g}" {_FOOT_RGBA}/>
                <site name="T_{side}" pos="{_v(*tip_rel)}" size="0.001"/>
              </body>
            </body>"""


def _fore_limb(b: _Body, side: str, sgn: float) -> str:
    """Upper arm and forearm in the fore leg plane (30 deg sprawl) with the fore foot at the wrist."""
    m, mass = b.m, b.mass
    l_hum, l_fa = HUMERUS_SVL_RATIO * m.svl_m, FOREARM_SVL_RATIO * m.svl_m
    tilt = -FORE_SPRAWL_RAD if side == "R" else FORE_SPRAWL_RAD
    up = _up_in_plane_frame(tilt)
    elbow, wrist = l_hum * _dir(HUMERUS_DIR_RAD), l_fa * _dir(FOREARM_DIR_RAD)
    ff = FORE_FOOT_LENGTH_M * _dir(0.0)
    add_axis = "1 0 0" if side == "R" else "-1 0 0"
    b.add_element(f"forefoot_{side}", f"forearm_{side}", wrist + ff / 2, _plate_normal(_dir(0.0), up),
                  m.fore_foot_area_m2)
    return f"""
      <body name="upperarm_{side}" pos="{_v(b.L / 2, sgn * 0.85 * b.trunk_hw, 0)}" euler="{_v(tilt, 0, 0)}">
        {_hinge("shoulder_add", side, add_axis, damping=None)}
        {_hinge("shoulder_flex", side, _v(*(up if side == "R" else -up)), damping=None)}
        <geom name="upperarm_{side}_geom" type="capsule" fromto="{_v(0, 0, 0, *elbow)}" size="0.0012\"""" \
        f""" mass="{mass['upperarm']:.7g}" {NO_GROUND}/>
        <body name="forearm_{side}" pos="{_v(*elbow)}">
          {_hinge("elbow", side, damping=None)}
          <geom name="forearm_{side}_geom" type="capsule" fromto="{_v(0, 0, 0, *wrist)}" size="0.001\"""" \
        f""" mass="{0.8 * mass['forearm']:.7g}" {NO_GROUND}/>
          <geom name="forefoot_{side}_geom" type="capsule" fromto="{_v(*wrist, *(wrist + ff))}" size="0.0008\"""" \
        f""" mass="{0.2 * mass['forearm']:.7g}" {_FOOT_RGBA}/>
          <site name="forefoot_{side}" pos="{_v(*(wrist + ff / 2))}" size="0.001"/>
        </body>
      </body>"""


def _tendons(m: Morphology) -> str:
    """The strut-spring foot tendon (stretch only) and the weaker flexion springs, per side.

    Foot stiffness in flexion (paper: 0.7e3 N/m), one spring per joint (ankle, MP, PP), each
    k_flex r_j^2 in torsion. One spring on r_MP th_MP + r_PP th_PP left zero-stiffness modes:
    under load the foot folded in a zig-zag (MP +0.6 rad, PP -0.7 rad; ankle flexed, MP extended)
    with the tendon barely stretched. The ankle's spring is ~10% of its servo gain when running
    and is the relaxed ankle's only resistance to flexion in the work-loop rig."""
    r = m.joint_radii_m
    # the spring's constant: its loading branch with the tendon's slider is the paper's k
    k_ext = tendon_physics.elastic_stiffness_N_per_m(m.tendon_stiffness_N_per_m, m.hind_limb_resilience)
    k_flex = 700.0  # N/m
    out = []
    for side in C.SIDES:
        out.append(f"""
    <fixed name="{C.tendon(side)}" stiffness="{k_ext:.12g}" springlength="-1 0">
      <joint joint="knee_{side}" coef="{r['knee']:.7g}"/>
      <joint joint="ankle_{side}" coef="{r['ankle']:.7g}"/>
      <joint joint="mp_{side}" coef="{r['mp']:.7g}"/>
      <joint joint="pp_{side}" coef="{r['pp']:.7g}"/>
    </fixed>""" + "".join(f"""
    <fixed name="foot_flexion_{j}_{side}" stiffness="{k_flex:.7g}" springlength="0 1">
      <joint joint="{j}_{side}" coef="{r[j]:.7g}"/>
    </fixed>""" for j in ("ankle", "mp", "pp")))
    return "".join(out)


def _actuators(m: Morphology) -> list[str]:
    """Position servos (``ACTUATOR_GAINS`` scaled with mass), in ``constants.ACTUATORS`` order."""
    scale = (m.mass_kg / Morphology().mass_kg)   # muscle force ~ mass (isometric-ish scaling)
    acts = {}
    for side in C.SIDES:
        for name in C.HIND_ACTUATED + C.FORE_ACTUATED + C.TOE_SWING_SERVOED:
            kp, fmax = ACTUATOR_GAINS[name]
            kp *= scale
            fmax *= scale
            lo, hi = JOINT_RANGE[name]
            lo, hi = lo + SERVO_RANGE_INSET_RAD, hi - SERVO_RANGE_INSET_RAD
            acts[C.actuator(name, side)] = (
                f'<position name="{C.actuator(name, side)}" joint="{name}_{side}" kp="{kp:.6g}"'
                f' kv="{kp * SERVO_TIME_CONSTANT_S:.6g}" ctrlrange="{lo:.5g} {hi:.5g}"'
                f' forcerange="{-fmax:.6g} {fmax:.6g}" forcelimited="true"/>')
    return [acts[n] for n in C.ACTUATORS]


def _terrain(terrain: str, transition_x_m: float, transition_order: str) -> tuple[str, tuple[float, float]]:
    """The ground geoms and the bed's extent along x (m): a high-traction plane (solid); the bed's
    free surface (no contact) over its rigid bottom 12 cm down (granular); board and bed boxes
    meeting at ``transition_x_m`` (transition)."""
    friction = f'friction="{_v(*GROUND_FRICTION)}"'
    if terrain == "solid":
        return (f'<geom name="{C.FLOOR_GEOM}" type="plane" size="0 0 0.05" pos="0 0 0" material="board"'
                f' contype="0" conaffinity="1" {friction}/>'), (-math.inf, math.inf)
    if terrain == "granular":
        return (f'<geom name="{C.FLOOR_GEOM}" type="plane" size="0 0 0.05" pos="0 0 0" material="sand"'
                ' contype="0" conaffinity="0"/>\n'
                f'    <geom name="{C.BED_BOTTOM_GEOM}" type="plane" size="0 0 0.05" pos="0 0 {-BED_DEPTH_M}"'
                f' contype="0" conaffinity="1" {friction} rgba="0 0 0 0"/>'), (-math.inf, math.inf)
    x0, far = float(transition_x_m), TRACK_HALF_LENGTH_M
    forward = transition_order == "solid_to_granular"
    board, bed = ((-far, x0), (x0, far)) if forward else ((x0, far), (-far, x0))

    def box(name, xr, top_z, thick, extra):
        return (f'<geom name="{name}" type="box" pos="{_v(0.5 * (xr[0] + xr[1]), 0, top_z - thick)}"'
                f' size="{_v(0.5 * (xr[1] - xr[0]), 1.0, thick)}" {extra}/>')
    floor = "\n    ".join([
        box(C.FLOOR_GEOM, board, 0.0, 0.05, f'material="board" contype="0" conaffinity="1" {friction}'),
        box("bed_surface", bed, 0.0, 0.0005, 'material="sand" contype="0" conaffinity="0"'),
        box(C.BED_BOTTOM_GEOM, bed, -BED_DEPTH_M, 0.05, f'contype="0" conaffinity="1" {friction} rgba="0 0 0 0"')])
    return floor, ((x0, math.inf) if forward else (-math.inf, x0))


def _document(timestep_s: float, floor: str, trunk: str, limbs: str, tendons: str, acts: list[str]) -> str:
    """The whole MJCF: options (implicit-fast integrator, energy), visuals (the extent, clip planes
    and shadow reach in metres, VIEW_EXTENT_M and after), defaults (stiff joint limits, ground
    contact), materials, the world with the lizard on its free joint."""
    return f"""<mujoco model="zebra_tailed_lizard">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep_s:.6g}" integrator="implicitfast" gravity="0 0 {-GRAVITY_M_PER_S2:.7g}">
    <flag energy="enable"/>
  </option>
  <size memory="4M"/>
  <statistic extent="{VIEW_EXTENT_M:.7g}"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <map znear="{CLIP_NEAR_M / VIEW_EXTENT_M:.7g}" zfar="{CLIP_FAR_M / VIEW_EXTENT_M:.7g}\"""" \
        f""" shadowclip="{SHADOW_HALF_WIDTH_M / VIEW_EXTENT_M:.7g}"/>
    <scale framelength="0.01" framewidth="0.001" contactwidth="0.002" contactheight="0.001" forcewidth="0.001"/>
  </visual>
  <default>
    <joint solreflimit="{_v(2 * timestep_s, 1.0)}" solimplimit="{_v(*LIMIT_SOLIMP)}"/>
    <geom contype="1" conaffinity="0" condim="3" friction="{_v(*GROUND_FRICTION)}" solref="{_v(*CONTACT_SOLREF)}\"""" \
        f""" rgba="0.70 0.63 0.50 1"/>
    <site rgba="1 0 0 1" group="4"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.45 0.40 0.35" rgb2="0.40 0.35 0.30" width="256\"""" \
        f""" height="256"/>
    <texture name="sandtex" type="2d" builtin="flat" rgb1="0.86 0.78 0.60" rgb2="0.82 0.74 0.56" mark="random\"""" \
        f""" random="0.2" markrgb="0.7 0.6 0.45" width="256" height="256"/>
    <material name="board" texture="grid" texrepeat="40 40" reflectance="0"/>
    <material name="sand" texture="sandtex" texrepeat="40 40" reflectance="0"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 1" dir="0 0 -1" directional="true"/>
    {floor}
    <body name="{C.TRUNK_BODY}" pos="0 0 0.03">
      <freejoint name="{C.ROOT_JOINT}"/>
      <camera name="side" pos="{_v(*SIDE_CAMERA_POS_M)}" xyaxes="1 0 0 0 0.17 1" mode="trackcom"/>
      {trunk}
      {limbs}
    </body>
  </worldbody>
  <tendon>{tendons}
  </tendon>
  <actuator>
    {chr(10).join('    ' + a for a in acts)}
  </actuator>
</mujoco>
"""


def compile_lizard(spec: LizardSpec, edit=None) -> mujoco.MjModel:
    """Compile the MJCF and move the CoM marker site over the model's true centre of mass.
    ``edit``: optional callable on the ``mujoco.MjSpec`` before compiling (test rigs add their
    fixtures this way, e.g. a pinned digit tip)."""
    if edit is None:
        model = mujoco.MjModel.from_xml_string(spec.xml)
    else:
        mjspec = mujoco.MjSpec.from_string(spec.xml)
        edit(mjspec)
        model = mjspec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    trunk = model.body(C.TRUNK_BODY).id
    com_world = data.subtree_com[trunk].copy()
    site = model.site("CoM").id
    com_local = data.xmat[trunk].reshape(3, 3).T @ (com_world - data.xpos[trunk])
    model.site_pos[site][0] = com_local[0]
    model.site_pos[site][1] = 0.0
    return model
