"""The zebra-tailed lizard running environment (solid or granular terrain)."""
from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from terrainrun.common import is_finite_number
from terrainrun.config import ConfigError, Setting, boolean, check_settings, int_in, number_in, one_of, short_repr
from terrainrun.envs import cpg
from terrainrun.envs import rewards as R
from terrainrun.envs import step_kernels as SK
from terrainrun.envs.step_state import DIVERGENCE_WARNINGS, REWARD_TERMS, StepBuffers, StepScalar
from terrainrun.model import constants as C
from terrainrun.model.builder import TRACK_HALF_LENGTH_M
from terrainrun.model.morphology import (
    MAX_CLIP_SD,
    MAX_SD_SCALE,
    SIZE_CORRELATION,
    Morphology,
    MorphologyError,
    sample_morphology,
)
from terrainrun.sim import GranularParams, LizardSim, standing_qpos

# Every numeric keyword is a finite number in a physical range (no inf, NaN or booleans).
_CPG_FREQUENCY_HZ = cpg.FREQUENCY_RANGE_HZ   # stride frequency: (0, 30] Hz; the presets are 7.4-12 Hz
# The control rate 1 / (timestep_s * frame_skip) must give the oscillator at its fastest
# (cpg_frequency_Hz * (1 + cpg_frequency_range), the frequency action at +1) at least this many
# control steps per cycle: the gaits' second harmonic (cos 2 psi, sin 2 psi) needs more than 4
# (Nyquist: twice 2 f), and with 5 a stance or swing of duty 0.45 / 0.55 still spans 2 steps.
# Every registered id has 17 (200 Hz, 7.8 Hz x 1.5). Only in cpg_residual mode: in direct mode
# the oscillator does not drive the joints (its phase does not advance).
MIN_CONTROL_STEPS_PER_CYCLE = 5
_HANDSET_GAIT = (7.5, 0.45)          # the hand-set prior's stride frequency (Hz) and duty factor
MAX_COURSE_WEIGHT = 1e6
_WEIGHT = number_in(0, 1000)         # reward weights (dimensionless, per control step)
# A hind foot carrying more than this fraction of body weight is in stance (the gait analysis's
# touchdown threshold): its ankle swing servo is off for the next control step.
SWING_LOAD_THRESHOLD_BW = 0.05

# terrain="multi": each episode draws one of these courses (weights ``course_weights``); a
# transition's boundary is drawn uniformly from ``transition_distance_range_m``.
COURSES = ("solid", "granular", "solid_to_granular", "granular_to_solid")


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


ENV_SCHEMA: dict[str, Setting] = {
    "terrain": one_of("solid", "granular", "transition", "multi"),
    "course_weights": Setting((dict, type(None)), "None (all courses equally likely) or a mapping"
                              " {course: weight} over 'solid', 'granular', 'solid_to_granular',"
                              " 'granular_to_solid', each weight a number in [0, 1e6] (not true/false or"
                              " text), with a positive sum",
                              lambda v: v is None or _valid_course_weights(v)),
    "transition_distance_range_m": Setting((tuple, list), f"(lo, hi), numbers (not true/false or text) with"
                                           f" 0 < lo <= hi < {TRACK_HALF_LENGTH_M:g} (the track's half"
                                           " length), m", _valid_range),
    "transition_distance_m": number_in(-50, 50, "m", lo_open=True, hi_open=True),
    "transition_order": one_of("solid_to_granular", "granular_to_solid"),
    "alpha": number_in(0, 1e8, "N/m^3 (glass beads: 3.5e5)", lo_open=True),
    "granular_horizontal": boolean(),
    "granular_model": one_of("paper", "rft"),
    "morphology": Setting((Morphology, dict, type(None)), "a Morphology, a mapping of Morphology fields, or None"),
    "randomize_morphology": boolean(),
    "morphology_clip_sd": number_in(0, MAX_CLIP_SD, "sd of Table 1", lo_open=True),
    "morphology_size_correlation": number_in(0, 1, "(correlation of any two Table 1 dimensions)", hi_open=True),
    "morphology_sd_scale": number_in(0, MAX_SD_SCALE, "times Table 1's sd (spread before the clip)", lo_open=True),
    "timestep_s": number_in(1e-6, 0.002, "s"),
    "frame_skip": int_in(1, 1000, "physics substeps per control step"),
    "action_mode": one_of("cpg_residual", "direct"),
    "cpg_gait": Setting((str, dict), "'animal', 'animal_lifted' (the paper's gait, two swings),"
                        " 'animal_refined', 'animal_lifted_refined', 'handset', 'solid', 'granular',"
                        " 'granular_diagonal' (presets) or a gait mapping",
                        lambda v: isinstance(v, dict) or v in cpg.GAIT_PRESETS),
    "cpg_frequency_Hz": number_in(*_CPG_FREQUENCY_HZ, "Hz", lo_open=True, optional="the gait's"),
    "cpg_frequency_range": number_in(0, 1, hi_open=True),
    "cpg_duty_factor": Setting((int, float, type(None)), "None (the gait's) or a number in (0, 1)",
                               lambda v: v is None or (is_finite_number(v) and 0 < v < 1)),
    "residual_scale": number_in(0, 10, "x each joint's half range", lo_open=True),
    "reward_mode": one_of(*R.REWARD_MODES),
    "forward_reward_weight": _WEIGHT,
    "work_cost_weight": _WEIGHT,
    "work_baseline_cot": number_in(0, 100, lo_open=True),
    "muscle_cost": one_of(*R.MUSCLE_COSTS),
    "lateral_cost_weight": _WEIGHT,
    "action_cost_weight": _WEIGHT,
    "alive_reward": _WEIGHT,
    "fall_penalty": _WEIGHT,
    "upright_cost_weight": _WEIGHT,
    "heading_cost_weight": _WEIGHT,
    "imitation_weight": _WEIGHT,
    # from 1 um: below it 1 / (10 sigma^2) leaves the floats (a tiny sigma underflows to 0)
    "imitation_length_scale_m": number_in(1e-6, 1, "m (rms marker error at which the term is 1/e of its weight)"),
    "target_speed_m_per_s": number_in(0, 5, "m/s (the animal's top speed is about 5 m/s)", lo_open=True),
    "init_forward_speed_m_per_s": number_in(0, 5, "m/s (the animal's top speed is about 5 m/s)"),
    "reset_noise_scale": number_in(0, 1, "rad (and rad/s)"),
    "flip_cos_threshold": Setting((int, float), "a number in [-1, 1)",
                                  lambda v: is_finite_number(v) and -1 <= v < 1),
    "max_joint_speed_rad_per_s": number_in(0, 1e6, "rad/s", lo_open=True),
    "render_mode": Setting((str, type(None)), "None, 'rgb_array' or 'depth_array'",
                           lambda v: v in (None, "rgb_array", "depth_array")),
    "width": int_in(1, 8192, "pixels"),
    "height": int_in(1, 8192, "pixels"),
    "camera_name": Setting(str, "a camera name of the model ('side')", lambda v: v == "side"),
}
RESET_OPTIONS: frozenset[str] = frozenset()    # reset(options=...) keys LizardEnv understands: none


def _short(value, n: int = 120) -> str:
    """One-line repr of ``value``, at most about ``n`` characters (for error messages)."""
    return short_repr(value, n)


def check_control_rate(timestep_s: float, frame_skip: int, frequency_Hz: float, frequency_range: float,
                       where: str = "LizardEnv", from_gait: bool = False) -> None:
    """The control rate gives the oscillator at its fastest at least MIN_CONTROL_STEPS_PER_CYCLE
    control steps per cycle, or a ConfigError naming the keys, their values and what is allowed
    (``from_gait``: the frequency is the ``cpg_gait``'s own, not ``cpg_frequency_Hz``)."""
    dt = timestep_s * frame_skip
    fastest = frequency_Hz * (1.0 + frequency_range)
    steps = 1.0 / (dt * fastest)
    if steps < MIN_CONTROL_STEPS_PER_CYCLE:
        max_skip = int(1.0 / (MIN_CONTROL_STEPS_PER_CYCLE * fastest * timestep_s))
        raise ConfigError(
            f"{where}: keys 'timestep_s' {timestep_s:g} s x 'frame_skip' {frame_skip} give a {1.0 / dt:.4g} Hz"
            f" control rate, {steps:.3g} control steps per cycle of the oscillator at its fastest ("
            + (f"the 'cpg_gait' frequency_Hz {frequency_Hz:g}" if from_gait else f"'cpg_frequency_Hz' {frequency_Hz:g}")
            + f" Hz x (1 + 'cpg_frequency_range' {frequency_range:g}) = {fastest:.4g} Hz); allowed:"
            f" at least {MIN_CONTROL_STEPS_PER_CYCLE} steps per cycle (a control rate >="
            f" {MIN_CONTROL_STEPS_PER_CYCLE * fastest:.4g} Hz: "
            + (f"frame_skip <= {max_skip} at this timestep_s" if max_skip >= 1 else "a smaller timestep_s")
            + ", or a lower cpg_frequency_Hz / cpg_frequency_range)")


def _check_fixed_morphology(morphology, randomize_morphology, where: str) -> None:
    if morphology is not None and randomize_morphology:
        raise ConfigError(f"{where}: key 'morphology' has value {short_repr(morphology, 80)} with"
                          " 'randomize_morphology' True, which draws a new individual at every reset (the"
                          " morphology would be ignored); allowed: one of them (randomize_morphology=False"
                          " to run this body)")


DEFAULT_TRANSITION_RANGE_M = (0.3, 1.0)     # LizardEnv's transition_distance_range_m default, m
# keywords only some terrains read, with their defaults: a course's draw on "multi", the track on
# "transition" (on "multi" each episode draws its own order and distance)
READ_ONLY_ON = {"course_weights": ("multi", None), "transition_distance_range_m": ("multi", DEFAULT_TRANSITION_RANGE_M),
                "transition_order": ("transition", "solid_to_granular"), "transition_distance_m": ("transition", 0.5)}
MULTI_COURSE_KEYS = tuple(k for k, (t, _) in READ_ONLY_ON.items() if t == "multi")


def _same(value, default) -> bool:
    if isinstance(default, tuple):
        return isinstance(value, (tuple, list)) and tuple(value) == default
    return value == default


def _check_terrain_keys(terrain, kwargs: dict, where: str) -> None:
    """A keyword the terrain does not read, set to other than its default, would be ignored: refused."""
    for key, (reader, default) in READ_ONLY_ON.items():
        if terrain != reader and key in kwargs and not _same(kwargs[key], default):
            raise ConfigError(f"{where}: key {key!r} has value {short_repr(kwargs[key], 80)} with terrain {terrain!r},"
                              f" which does not read it (only terrain={reader!r} does; the value would be ignored);"
                              " allowed: the default on this terrain (terrainrun.envs.registration.course_kwargs drops"
                              " such keys of an agent's keywords for another terrain)")


def check_joint_settings(kwargs: dict, where: str = "LizardEnv") -> None:
    """Settings each in range whose combination is impossible (``kwargs``: the keywords the env is
    built with, e.g. ``task_kwargs(env_id, overrides)``; the rest are LizardEnv's defaults):
    the control rate against the oscillator's fastest frequency (cpg_residual mode), and a fixed
    ``morphology`` with ``randomize_morphology`` (each reset would draw another individual)."""
    import inspect

    defaults = {k: p.default for k, p in inspect.signature(LizardEnv.__init__).parameters.items()
                if p.default is not inspect.Parameter.empty}
    kw = {**defaults, **kwargs}
    _check_fixed_morphology(kw["morphology"], kw["randomize_morphology"], where)
    _check_terrain_keys(kw["terrain"], kw, where)
    if kw["action_mode"] == "cpg_residual":
        f = kw["cpg_frequency_Hz"]
        if f is None:
            gait = cpg.load_gait(kw["cpg_gait"])
            f = _HANDSET_GAIT[0] if gait is None else gait["frequency_Hz"]
        check_control_rate(kw["timestep_s"], kw["frame_skip"], f, kw["cpg_frequency_range"], where,
                           from_gait=kw["cpg_frequency_Hz"] is None)


class LizardEnv(gym.Env, EzPickle):
    r"""
    ## Description
    An 11 g zebra-tailed lizard (*Callisaurus draconoides*; Li, Hsieh & Goldman 2012, J. Exp.
    Biol.) built from Table 1 of the paper runs on a rigid high-traction board (``terrain="solid"``)
    or on a 12 cm bed of loosely packed glass beads (``terrain="granular"``), or on a track that
    changes from one to the other at x = ``transition_distance_m`` (``terrain="transition"``,
    ``transition_order="solid_to_granular"`` or ``"granular_to_solid"``; the lizard starts at x = 0;
    both surfaces at z = 0, the bed's force law acts only past the boundary). The hind limbs carry
    the paper's strut-spring foot: an elastic tendon (k = 4.4e3 N/m, stretch only, resilience 0.44)
    whose stretch is sum_i r_i dtheta_i over the knee, ankle, MP and PP joints. On granular terrain
    the paper's penetration law F_z = alpha |z| A (penetration only) with a resistive-force-theory
    horizontal component acts every physics substep on every foot and body element below the surface.
    ``terrain="multi"`` draws the course at every reset: solid, granular, ``solid_to_granular`` or
    ``granular_to_solid`` (probabilities ``course_weights``, equal by default), a transition's
    boundary uniformly in ``transition_distance_range_m``; the observation does not say which
    (``info["course"]`` and ``info["transition_distance_m"]`` do, for analysis).
    ``granular_model="rft"`` replaces Eqn 1's vertical stress by resistive force theory's
    alpha_z(beta, gamma) (plate tilt and direction of motion; see ``physics.granular``).

    ## Action space
    ``Box(-1, 1, (15,))`` for ``action_mode="cpg_residual"`` (default), ``Box(-1, 1, (14,))`` for
    ``"direct"``. Out-of-range actions are clipped to [-1, 1]; NaN or infinite actions raise, and
    so does an action of another shape (no flattening of (3, 5) or (15, 1)) or one that is not
    real numbers (strings, booleans, complex, objects): ``ValueError`` naming the shape or dtype.

    | index | actuator (position servo, target angle) | joint range (rad) |
    |-------|------------------------------------------|-------------------|
    | 0-3   | right hind: hip adduction, hip flexion (protraction), knee extension (servo targets); | see   |
    |       | muscle strut (the ankle angle at which the foot tendon becomes taut)  | ``model.builder.JOINT_RANGE`` |
    | 4-7   | left hind, same order | |
    | 8-10  | right fore: shoulder adduction, shoulder flexion, elbow | |
    | 11-13 | left fore, same order | |
    | 14    | (cpg_residual only) oscillator frequency: f = cpg_frequency_Hz * (1 + cpg_frequency_range * a) | |

    ``direct``: target = centre + a * half-range of each joint. ``cpg_residual``: target =
    diagonal-gait oscillator reference (``envs.cpg``) + residual_scale * a * half-range, clipped to
    the joint range. The reference is ``cpg_gait``: ``"handset"`` (a hand-set shape; it barely
    moves the model), ``"solid"`` / ``"granular"`` (presets found by ``terrainrun gait-search``, an
    open-loop CMA-ES search on that terrain: one Fourier harmonic per joint in the stance-warped
    phase, with their own stride frequency and duty factor) or a gait mapping.
    ``cpg_frequency_Hz`` / ``cpg_duty_factor`` default to the gait's (7.5 Hz, 0.45 for handset).
    Servo gains and torque limits are scaled to an 11 g animal (max hip torque
    0.02 N m). In stance the ankle is held by the lower-leg muscle, the paper's strut in series
    with the foot tendon (Fig. 7B): the ankle command sets the tendon's slack length r_A * angle
    (the tendon is just taut at that ankle angle with straight toes); the strut follows with a
    10 ms time constant, at most 0.1 m/s, and yields above 10 N (``model.builder``), so the ground
    load passes through the tendon and the strut's work is muscle work. A weak ankle servo toward
    the same angle, and servos holding the toes straight, act only while that foot carried no
    load at the previous step (swing); servo targets stay 0.1 rad inside each joint's range.

    ## Observation space
    ``Box(-inf, inf, (67,), float64)``:

    | index | observation | unit |
    |-------|-------------|------|
    | 0 | trunk height (z of the trunk frame) | m |
    | 1-4 | trunk orientation quaternion (w, x, y, z) | - |
    | 5-22 | hinge angles: per hind limb (R, L) hip_add, hip_flex, knee, ankle, mp, pp; | rad |
    |      | per fore limb shoulder_add, shoulder_flex, elbow | |
    | 23-25 | trunk linear velocity (world frame) | m/s |
    | 26-28 | trunk angular velocity (trunk frame) | rad/s |
    | 29-46 | hinge angular velocities (order of 5-22) | rad/s |
    | 47-48 | foot tendon stretch R, L (0 when slack) | m |
    | 49-50 | vertical ground force on the hind foot R, L / body weight | - |
    | 51-52 | depth of the lowest hind-foot element R, L below the surface (negative above) | m |
    | 53-54 | sin, cos of the oscillator phase | - |
    | 55-62 | horizontal ground force on the hind R, hind L, fore R, fore L foot: forward and | - |
    |       | leftward components along the trunk's heading (its yaw), each / body weight | |
    | 63-64 | vertical ground force on the fore foot R, L / body weight | - |
    | 65-66 | depth of the lowest fore-foot element R, L below the surface (negative above) | m |

    The ground force on a foot is the bed's force on its elements plus the rigid contacts' normal
    and friction forces on its geoms (``info["foot_force_vector_N"]``, (4, 3), world frame); 49-50
    keep the hind feet's earlier measure, the bed's vertical force plus the vertical part of the
    contacts' normal forces, which differs from the whole vertical force only by friction on
    tilted contacts. The animal feels its ground through its feet (the only terrain signal in the
    observation): a foot inside the sand that meets the board's edge is pushed backward.

    ## Rewards
    ``reward = reward_forward + reward_work + reward_lateral + reward_action + reward_alive + reward_fall
    + reward_upright + reward_heading + reward_imitation``
    (each term is in ``info``; their sum equals the reward exactly):
    * ``reward_forward``: ``f = forward_reward_weight * v_x / 1.1 m/s`` (modes ``"efficiency"``,
      ``"additive"``, ``"forward"``) or ``forward_reward_weight * (1 - |v_x - v_t| / v_t)``
      (``"target_speed"``); v_x is the whole-body CoM forward speed over the control step.
    * ``reward_work`` with P the muscle cost per second of all actuators and struts: the metabolic
      power P+/0.25 + |P-|/1.2 (``muscle_cost="metabolic"``, default; Margaria 1968) or the positive
      mechanical power P+ (``"positive_work"``), and c = P / (m g 1.1 m/s) its cost of transport;
      ``work_baseline_cot`` defaults to 4.5, the minimum metabolic cost of transport of an 11 g
      animal (Taylor et al. 1982):
      ``"efficiency"`` (default, speed per unit work with a baseline): ``f / (1 + c / work_baseline_cot) - f``
      (``f * (1 + c / work_baseline_cot) - f`` when f < 0), so the reward is ``f / (1 + c / c0)``:
      0 when standing still, >= 0 when moving forward, always better with less work;
      ``"additive"``: ``-work_cost_weight * c``; 0 in ``"forward"`` and ``"target_speed"``.
    * ``reward_lateral``: ``-lateral_cost_weight * (v_y / 1.1 m/s)^2`` (run straight).
    * ``reward_action``: ``-action_cost_weight * |a|^2``; ``reward_alive``: ``alive_reward`` (default 0);
      ``reward_fall``: ``-fall_penalty`` on the step the lizard flips (default 0);
      ``reward_upright``: ``-upright_cost_weight * (1 - cos(trunk tilt))`` (default 0);
      ``reward_heading``: ``-heading_cost_weight * (1 - cos(yaw))``, yaw the angle between the
      trunk's forward axis, projected on the ground, and +x (default 0; keeps the path straight,
      which the v_y cost alone does not: a turned lizard runs straight along its new heading).
    * ``reward_imitation`` (optional, default 0; no registered id or shipped agent uses it): DeepMimic's
      end-effector reward on the prior's markers, ``imitation_weight * exp(-sum_e |p_e - p^_e|^2 /
      (10 imitation_length_scale_m^2))`` over the knees, ankles, MP joints and digit tips of the hind
      limbs and the fore feet, in the trunk frame, against the oscillator prior posed on the same
      model at the same phase (``envs.imitation``): for a lizard whose kinematics follow the prior.

    ## Episode end
    Terminates when the trunk flips (trunk z-axis' vertical component < ``flip_cos_threshold``,
    ``info["flipped"]``) or the simulation becomes unstable (non-finite control, state,
    observation or reward, a MuJoCo bad-qpos/qvel/qacc warning, or a joint faster than
    ``max_joint_speed_rad_per_s``; ``info["sim_unstable"]`` True and ``info["unstable_cause"]``
    saying which, None on other steps; reward 0 and the observation is then the last finite one).
    A terminated episode is over: ``step()`` after it raises ``gymnasium.error.ResetNeeded`` (naming
    why it terminated) until ``reset()``, as ``step()`` before the first ``reset()`` does; without
    it the lizard would go on from its flipped or diverged state and be charged the fall penalty
    again. SB3's and Gymnasium's vector envs reset a terminated env themselves, so training is
    unaffected. Truncation is the ``TimeLimit`` wrapper's, which the env does not see: after a
    truncation the env itself may be stepped on (``max_episode_steps=None`` runs without one).
    Registered ids truncate after 1000 steps (5 s at 200 Hz).

    ## Starting state
    The reference pose (straight feet, knees at 90 deg) with the lowest foot point 0.5 mm above the
    surface, joint angles perturbed by U(-reset_noise_scale, reset_noise_scale) rad, forward speed
    ``init_forward_speed_m_per_s`` (+-10% noise), a uniformly random oscillator phase; with
    ``randomize_morphology`` a new individual is drawn from Table 1 (mean +- sd, clipped at
    ``morphology_clip_sd`` <= 3 sd, any two dimensions correlated by
    ``morphology_size_correlation``, default 0.8: one shared size factor; a draw with the trunk not
    shorter than the SVL is drawn again, so reset never raises) each reset;
    ``morphology_sd_scale`` > 1 (default 1: Table 1) widens the spread before the clip, a training
    curriculum that draws the extreme individuals within the clip more often.
    ``reset(options=...)``: LizardEnv takes no options (``RESET_OPTIONS`` is empty); any key
    raises ``ValueError``. ``step()`` before the first ``reset()`` (or after ``close()``, or after a
    step that returned ``terminated=True``) raises ``gymnasium.error.ResetNeeded``.

    ## Info
    Per control step: CoM position and velocity, muscle work (positive, negative, per actuator, J),
    tendon stretch (m), elastic energy (J) and work (elastic and hysteretic loss, J), work of the
    granular bed (total and per hind foot) and of rigid contacts (J), CoM kinetic and potential
    energy and total mechanical energy (J), hind-foot vertical force (N), the ground-force vector
    on each foot (``foot_force_vector_N``: hind R, hind L, fore R, fore L; N, world frame), the
    reward terms.

    ## Arguments
    ``gym.make("terrainrun/LizardGranular-v5", alpha=3.5e5, ...)``; every keyword of ``__init__``
    is listed in ``ENV_SCHEMA`` with its allowed values: numbers are finite and in a physical
    range (e.g. ``cpg_frequency_Hz`` in (0, 30] Hz, ``init_forward_speed_m_per_s`` in [0, 5] m/s).
    ``morphology`` must be a zebra-tailed lizard (``Morphology``'s animal ranges, e.g. mass
    2.75-27.2 g) unless it sets ``allow_unphysical=True`` (``{"hind_foot_area_m2": 1e-3,
    "allow_unphysical": True}``); a body MuJoCo cannot compile is a ``ConfigError``. Headless
    rendering: set ``MUJOCO_GL=egl`` (or ``osmesa``) and ``render_mode="rgb_array"``.
    Keywords each in range are also checked together (``check_joint_settings``): in
    ``cpg_residual`` mode the control rate ``1 / (timestep_s * frame_skip)`` must give the
    oscillator at its fastest, ``cpg_frequency_Hz * (1 + cpg_frequency_range)``, at least
    ``MIN_CONTROL_STEPS_PER_CYCLE`` (5) control steps per cycle (the registered ids have 17), and a
    fixed ``morphology`` cannot be combined with ``randomize_morphology=True``. Every error is a
    ``ConfigError`` of one line naming the key, its value (at most 200 characters of it) and what
    is allowed.

    ``env.unwrapped.model`` / ``.data`` are the current ``mujoco.MjModel`` / ``MjData``, as in
    Gymnasium's MuJoCo envs (``env.unwrapped.sim`` holds the rest of the simulation state).
    Pickling / ``copy.deepcopy`` (EzPickle) rebuild the env from its keywords: allowed before
    ``reset()``, after a terminated episode and after ``close()``; mid-episode it raises
    ``TypeError`` rather than return a copy that silently lost the state.

    ## Version history
    * v5: the observation gains the ground-force vectors of all four feet (horizontal components
      of each foot and the fore feet's vertical force, indices 55-64) and the fore feet's depth
      (65-66); indices 0-54 are v4's. v4's policy sensed only the hind feet's vertical force, so
      a foot inside the sand that met the board's vertical face at the sand-to-board edge (a
      backward push) went unfelt. Dynamics, action space and reward unchanged.
    * v4: ``randomize_morphology`` draws individuals whose Table 1 dimensions share one size
      factor (``morphology_size_correlation``, default 0.8; ``model.morphology.SIZE_CORRELATION``);
      v3 drew each dimension independently (``morphology_size_correlation=0`` reproduces its
      draws), which made short-bodied animals on long legs that the v3 agents could not keep
      upright. The default (mean) animal, observation, action space and reward are unchanged.
    * v3: the prior's swing lifts the whole hind foot: ``cpg_gait="animal_lifted_refined"``
      (``envs.animal_gait`` with ``swing="lifted"``, refined on the task reward keeping half its
      swing clearance); open loop, v2's ``animal_refined`` had the foot back on the ground in
      about two thirds of its early swing (``training.prior_check``). Observation, action space,
      reward and foot unchanged.
    * v2: one prior and one reward for every task. The registered ids use the animal's gait
      (Table 2 by inverse kinematics, ``envs.animal_gait``, refined on the task reward) with
      residuals of 0.75 x each joint's half range and a stride frequency action of +-50%, and the
      metabolic muscle cost (W+/0.25 + |W-|/1.2, baseline 4.5) with an upright cost 1 and fall
      penalty 10 on every terrain. ``LizardEnv``'s defaults: ``muscle_cost="metabolic"``,
      ``work_baseline_cot=4.5`` (was positive work with 0.5); ``info["metabolic_energy_J"]``;
      Fourier gaits may carry a second harmonic. Later in v2: the optional ``imitation_weight``
      (default 0, so observations, rewards and info values are unchanged; ``info`` gains
      ``reward_imitation``, 0).
    * v1: the strut-spring foot. The ankle servo is replaced by the lower-leg muscle strut in
      series with the tendon (action indices 3 and 7 set the strut; the tendon's slack length
      follows it, dl = 0 in the starting pose; the strut is speed- and force-limited) and by
      swing-only servos on the ankle and toes; the tendon's spring constant is k / (1 + eta), so
      that spring + loss element load with the paper's k = T_max / dl_max; MP and PP flex by at
      most 0.05 rad; stiff joint limits (time constant two substeps, solimp 0.99-0.999); servo
      damping time constant 8 ms (was 2 ms), targets 0.1 rad inside the ranges, limb armature
      3e-8 kg m^2. Muscle work includes the struts' (``info`` per-muscle arrays: servos in
      ``model.constants.ACTUATORS`` order, then struts R, L).
    * v0: first release. Later in v0 (pre-1.0, no agents outside this repository): foot-joint
      damping set to 0 (work-loop validation); ``cpg_gait`` added. Passive flexion springs per
      foot joint (ankle, MP, PP) instead of one on MP + PP together, which let the foot fold in a
      zig-zag with the tendon unstretched; ``heading_cost_weight`` added.
    """

    metadata = {"render_modes": ["rgb_array", "depth_array"], "render_fps": 50}
    # attributes the compiled step reads each step (envs.step_state.StepScalar)
    cpg_frequency_Hz = StepScalar(SK.C_FREQ_HZ)
    cpg_frequency_range = StepScalar(SK.C_FREQ_RANGE)
    cpg_duty_factor = StepScalar(SK.C_DUTY)
    residual_scale = StepScalar(SK.C_RESIDUAL)
    target_speed = StepScalar(SK.C_TARGET_SPEED)
    work_baseline_cot = StepScalar(SK.C_BASELINE_COT)
    flip_cos_threshold = StepScalar(SK.C_FLIP_COS)
    max_joint_speed = StepScalar(SK.C_MAX_JOINT_SPEED)

    def __init__(self, terrain: str = "solid", alpha: float = 3.5e5, granular_horizontal: bool = True,
                 granular_model: str = "paper",
                 transition_distance_m: float = 0.5, transition_order: str = "solid_to_granular",
                 course_weights: dict | None = None,
                 transition_distance_range_m: tuple[float, float] = DEFAULT_TRANSITION_RANGE_M,
                 morphology: Morphology | dict | None = None, randomize_morphology: bool = False,
                 morphology_clip_sd: float = 2.0, morphology_size_correlation: float = SIZE_CORRELATION,
                 morphology_sd_scale: float = 1.0,
                 timestep_s: float = 5e-4, frame_skip: int = 10,
                 action_mode: str = "cpg_residual", cpg_gait: str | dict = "handset",
                 cpg_frequency_Hz: float | None = None,
                 cpg_frequency_range: float = 0.3, cpg_duty_factor: float | None = None,
                 residual_scale: float = 0.5, reward_mode: str = "efficiency",
                 forward_reward_weight: float = 1.0, work_cost_weight: float = 0.25,
                 work_baseline_cot: float = R.METABOLIC_BASELINE_COT, muscle_cost: str = "metabolic",
                 lateral_cost_weight: float = 0.5, action_cost_weight: float = 0.0,
                 alive_reward: float = 0.0, fall_penalty: float = 0.0, upright_cost_weight: float = 0.0,
                 heading_cost_weight: float = 0.0, imitation_weight: float = 0.0,
                 imitation_length_scale_m: float = 0.005, target_speed_m_per_s: float = 1.1,
                 init_forward_speed_m_per_s: float = 0.3, reset_noise_scale: float = 0.02,
                 flip_cos_threshold: float = 0.3, max_joint_speed_rad_per_s: float = 5000.0,
                 render_mode: str | None = None, width: int = 480, height: int = 360,
                 camera_name: str = "side", **unknown):
        kwargs = dict(locals())
        kwargs.pop("self")
        kwargs.pop("__class__", None)
        kwargs.pop("unknown")
        check_settings({**kwargs, **unknown}, ENV_SCHEMA, "LizardEnv")  # unknown keys raise here
        EzPickle.__init__(self, **kwargs)
        self.terrain = terrain
        self.transition_distance_m = float(transition_distance_m)
        self.transition_order = transition_order
        self.course_weights = dict(course_weights or {c: 1.0 for c in COURSES})
        self.transition_distance_range_m = tuple(float(x) for x in transition_distance_range_m)
        # the episode's course: fixed by the keywords, or (terrain="multi") drawn at each reset; the
        # model built before the first reset is the board's
        self.course = {"multi": "solid", "transition": transition_order}.get(terrain, terrain)
        self.alpha = float(alpha)
        self.granular_horizontal = granular_horizontal
        self.granular_model = granular_model
        try:
            self.base_morphology = (Morphology.from_dict(morphology) if isinstance(morphology, dict)
                                    else morphology or Morphology())
        except MorphologyError as err:
            raise ConfigError(f"LizardEnv: key 'morphology': {err}") from err
        self.randomize_morphology = randomize_morphology
        self.morphology_clip_sd = morphology_clip_sd
        self.morphology_size_correlation = morphology_size_correlation
        self.morphology_sd_scale = morphology_sd_scale
        self.timestep_s = float(timestep_s)
        self.frame_skip = int(frame_skip)
        self.action_mode = action_mode
        try:
            self._gait = cpg.load_gait(cpg_gait)
        except (ValueError, TypeError) as err:
            raise ConfigError(f"LizardEnv: key 'cpg_gait': {err}") from err
        gait_f, gait_df = (_HANDSET_GAIT if self._gait is None
                           else (self._gait["frequency_Hz"], self._gait["duty_factor"]))
        self.cpg_frequency_Hz = float(gait_f if cpg_frequency_Hz is None else cpg_frequency_Hz)
        # (a gait mapping's own frequency_Hz is range-checked by cpg.load_gait, the keyword by ENV_SCHEMA)
        self.cpg_frequency_range = float(cpg_frequency_range)
        _check_fixed_morphology(morphology, randomize_morphology, "LizardEnv")
        _check_terrain_keys(terrain, kwargs, "LizardEnv")
        if action_mode == "cpg_residual":
            check_control_rate(self.timestep_s, self.frame_skip, self.cpg_frequency_Hz, self.cpg_frequency_range,
                               from_gait=cpg_frequency_Hz is None)
        self.cpg_duty_factor = float(gait_df if cpg_duty_factor is None else cpg_duty_factor)
        self.residual_scale = float(residual_scale)
        self.reward_mode = reward_mode
        self.w = dict(forward=forward_reward_weight, work=work_cost_weight, lateral=lateral_cost_weight,
                      action=action_cost_weight, alive=alive_reward, fall=fall_penalty,
                      upright=upright_cost_weight, heading=heading_cost_weight, imitation=imitation_weight)
        self.imitation_length_scale_m = float(imitation_length_scale_m)
        if reward_mode in ("forward", "target_speed"):
            self.w["work"] = 0.0
        self.work_baseline_cot = float(work_baseline_cot)
        self.muscle_cost = muscle_cost
        self.target_speed = float(target_speed_m_per_s)
        self.init_speed = float(init_forward_speed_m_per_s)
        self.reset_noise_scale = float(reset_noise_scale)
        self.flip_cos_threshold = float(flip_cos_threshold)
        self.max_joint_speed = float(max_joint_speed_rad_per_s)
        self.render_mode = render_mode
        self.width, self.height, self.camera_name = width, height, camera_name
        self._renderer = None
        self.substep_hook = None    # optional callable(env) run after every physics substep (recording)
        self.sim: LizardSim | None = None
        self._needs_reset = True    # no episode yet: step() raises ResetNeeded, pickling is allowed
        self._terminated_by = None  # why the last episode terminated (step() then raises ResetNeeded)
        try:
            self._build(self.base_morphology)
        except ConfigError:
            raise
        except ValueError as err:   # MuJoCo refusing the model (e.g. an allow_unphysical body)
            detail = " ".join(str(err).split())
            raise ConfigError(f"LizardEnv: key 'morphology' has value {self.base_morphology!r}, which gives a"
                              f" model MuJoCo cannot simulate: {detail}; allowed: a body MuJoCo can"
                              " compile (within the animal ranges of Morphology unless allow_unphysical)"
                              ) from err
        self.dt = self.timestep_s * self.frame_skip
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / self.dt)))
        n_action = len(C.COMMANDS) + (1 if action_mode == "cpg_residual" else 0)
        self.action_space = spaces.Box(-1.0, 1.0, (n_action,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (SK.OBS_N,), np.float64)
        self.phase = 0.0
        self._last_obs = np.zeros(SK.OBS_N)

    # ------------------------------------------------------------------ model
    def _course_terrain(self) -> str:
        """The simulated terrain of the episode's course (LizardSim's ``terrain``)."""
        return self.course if self.course in ("solid", "granular") else "transition"

    def _draw_course(self) -> None:
        """terrain="multi": draw the episode's course and, for a transition, its boundary."""
        names = [c for c in COURSES if self.course_weights.get(c, 0.0) > 0]
        w = np.array([self.course_weights[c] for c in names], float)
        self.course = names[int(self.np_random.choice(len(names), p=w / w.sum()))]
        if self.course not in ("solid", "granular"):
            self.transition_order = self.course
            self.transition_distance_m = float(self.np_random.uniform(*self.transition_distance_range_m))

    def _build(self, morph: Morphology) -> None:
        self.sim = LizardSim(morph, self._course_terrain(), self.timestep_s,
                             GranularParams(alpha_N_per_m3=self.alpha, horizontal=self.granular_horizontal,
                                            model=self.granular_model),
                             transition_x_m=self.transition_distance_m, transition_order=self.transition_order)
        self.morphology = morph
        self._act_joint_names = list(C.COMMANDS)
        self._reference_gait = (cpg.ReferenceGait(self._act_joint_names) if self._gait is None
                                else cpg.FourierGait(self._act_joint_names, self._gait))
        phase = self._buf.ctl[SK.C_PHASE] if hasattr(self, "_buf") else 0.0
        # the compiled step's arrays: command table, indices, outputs (envs.step_state)
        self._buf = StepBuffers(self, self.sim, self._reference_gait, SWING_LOAD_THRESHOLD_BW)
        self._buf.ctl[SK.C_PHASE] = phase
        self._weight_N = self._buf.ctl[SK.C_WEIGHT_N].item()
        self._init_qpos = standing_qpos(self.sim)
        self._hinge_qpos = self._buf.idx[SK.I_HINGE_QPOS:SK.I_HINGE_QPOS + SK.N_HINGE]
        self._hinge_dof = self._buf.idx[SK.I_HINGE_DOF:SK.I_HINGE_DOF + SK.N_HINGE]
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    @property
    def phase(self) -> float:
        """The oscillator's phase, rad."""
        return self._buf.ctl[SK.C_PHASE].item()

    @phase.setter
    def phase(self, value: float) -> None:
        self._buf.ctl[SK.C_PHASE] = value

    @property
    def _foot_forces(self) -> np.ndarray:
        """Vertical ground force (N) on each hind foot (R, L) at the last observation."""
        return self._buf.foot_forces()

    # ------------------------------------------------------------------ MuJoCo handles
    @property
    def model(self) -> mujoco.MjModel:
        """The current ``mujoco.MjModel`` (Gymnasium MuJoCo envs' ``env.unwrapped.model``); with
        ``randomize_morphology`` each reset builds a new one."""
        return self.sim.model

    @property
    def data(self) -> mujoco.MjData:
        """The current ``mujoco.MjData`` (Gymnasium MuJoCo envs' ``env.unwrapped.data``)."""
        return self.sim.data

    # ------------------------------------------------------------------ pickling
    def __getstate__(self):
        """EzPickle: a pickle or deepcopy holds the constructor keywords and rebuilds a fresh env
        (which must be reset). Mid-episode that would silently lose the MuJoCo state, the tendon,
        strut and bed states, the oscillator phase and the time, so it raises instead."""
        if not self._needs_reset:
            raise TypeError(
                "LizardEnv: cannot pickle or deep-copy an env in the middle of an episode (after"
                " reset()): a copy is rebuilt from the constructor keywords and would lose the"
                " simulation state (qpos/qvel, tendon, strut and bed states, oscillator phase, time);"
                " allowed: pickle or copy the env before reset() or after close(), or build another"
                " with gymnasium.make(env.spec) and reset it with the same seed")
        return EzPickle.__getstate__(self)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if options is not None:
            if not isinstance(options, dict):
                raise ValueError(f"LizardEnv.reset: options has value {_short(options)} of type"
                                 f" {type(options).__name__}; allowed: None or a mapping with keys from"
                                 f" {sorted(RESET_OPTIONS)} (LizardEnv takes no reset options)")
            unknown = sorted(map(str, set(options) - RESET_OPTIONS))
            if unknown:
                raise ValueError(f"LizardEnv.reset: unknown option key(s) {_short(unknown)} with value(s)"
                                 f" {_short([options[k] for k in options if str(k) in unknown])}; allowed keys:"
                                 f" {sorted(RESET_OPTIONS)} (LizardEnv takes no reset options; set env"
                                 " keywords in gymnasium.make)")
        super().reset(seed=seed)
        if self.terrain == "multi":
            self._draw_course()
        if self.randomize_morphology:
            self._build(sample_morphology(self.np_random, self.morphology_clip_sd, self.morphology_size_correlation,
                                          self.morphology_sd_scale))
        elif self.terrain == "multi":
            self._build(self.base_morphology)
        m = self.sim.model
        qpos = self._init_qpos.copy()
        noise = self.reset_noise_scale
        qpos[self._hinge_qpos] += self.np_random.uniform(-noise, noise, len(self._hinge_qpos))
        qvel = np.zeros(m.nv)
        qvel[0] = self.init_speed * (1.0 + 0.1 * self.np_random.uniform(-1, 1))
        qvel[self._hinge_dof] += self.np_random.uniform(-noise, noise, len(self._hinge_dof))
        self.sim.reset_state(qpos, qvel)
        self.phase = float(self.np_random.uniform(0.0, 2 * math.pi))
        if self.w["imitation"] != 0.0:    # this individual's and this duty factor's reference
            self._buf.set_imitation_reference(m, self._reference_gait, self.cpg_duty_factor)
        self.time_s = 0.0
        self.sim.finish_step()
        b, sim = self._buf, self.sim
        SK.observe_reset(sim.mj, b.ctl, b.idx, b.out, b.lay, sim.elements, sim.element_index, sim.tendons,
                         sim.tendon_index, sim.params, b.geom_foot, *b.contacts(sim.data), b.board)
        obs = self._get_obs()
        self._last_obs = obs
        self._needs_reset = False
        self._terminated_by = None
        return obs, b.base_info(self, b.info.copy())

    def _check_action(self, action) -> np.ndarray:
        """The action as a float64 copy of exactly the action space's shape, or a ValueError naming it."""
        shape = self.action_space.shape
        try:
            a = np.asarray(action)
        except (ValueError, TypeError) as err:
            raise ValueError(f"action {_short(action)} is not an array of numbers ({err}); allowed: real"
                             f" numbers of shape {shape}") from err
        if a.dtype.kind not in "fiu":
            raise ValueError(f"action has dtype {a.dtype} ({_short(action)}); allowed: real numbers (a float"
                             f" or integer array of shape {shape}; not strings, booleans, complex or objects)")
        if a.shape != shape:
            raise ValueError(f"action has shape {a.shape}; allowed: exactly {shape}, the action space's shape"
                             " (arrays of other shapes are not flattened)")
        return a.astype(np.float64)

    def step(self, action):
        if self._needs_reset:
            if self._terminated_by is not None:
                raise gym.error.ResetNeeded(
                    f"LizardEnv.step() called after the episode terminated ({self._terminated_by}) without"
                    " reset(): call reset() first (terminated=True ends the episode; stepping on would"
                    " simulate a fallen or diverged lizard; SB3's and Gymnasium's vector envs reset for you)")
            raise gym.error.ResetNeeded(
                "LizardEnv.step() called before reset(): call reset() first (a new env, an unpickled"
                " or deep-copied one, or one after close() has no episode)")
        a, b, sim = self._check_action(action), self._buf, self.sim
        status = SK.command(a, b.ctl, b.cmd, b.idx, b.offsets)      # clips a in place
        if status == SK.BAD_ACTION:
            bad = np.where(~np.isfinite(a))[0].tolist()
            raise ValueError(f"action contains NaN or infinite values at indices {bad}: {a.tolist()};"
                             " allowed: finite numbers (clipped to [-1, 1]). Check the policy or"
                             " the observation normalization that produced it.")
        if status == SK.BAD_COMMAND:        # e.g. a non-finite oscillator phase: never reaches MuJoCo
            self.time_s += self.dt
            bad = np.where(~np.isfinite(b.cmd[:, SK.CMD_VALUE]))[0].tolist()
            return self._unstable_step(f"non-finite control (joint targets at command indices {bad},"
                                       f" oscillator phase {self.phase!r})")
        SK.begin_step(sim.mj, b.ctl, b.cmd, b.idx, b.out, b.lay, sim.actuators, sim.swing_servo_ids,
                      sim.swing_servo_gains, sim.tendons, sim.ledger.flat, b.warn)
        self._simulate()
        status, _, flipped = SK.finish(sim.mj, a, b.ctl, b.idx, b.out, b.lay, sim.elements, sim.element_index,
                                       sim.tendons, sim.tendon_index, sim.ledger.flat, sim.params, b.warn,
                                       b.geom_foot, *b.contacts(sim.data), b.board, b.imitation)
        self.time_s += self.dt
        if status != SK.OK:
            return self._unstable_step(self._unstable_cause(status))
        obs = self._get_obs()
        reward, reward_info = self._get_rew()
        self._last_obs = obs
        if flipped:
            self._end_episode("the trunk flipped")
        return obs, reward, flipped, False, self._get_info(reward_info, flipped)

    def _end_episode(self, why: str) -> None:
        """terminated=True: the next step() raises ResetNeeded until reset()."""
        self._needs_reset = True
        self._terminated_by = why

    def _simulate(self) -> None:
        """The control step's physics: one compiled call for all substeps, the final refresh and
        the ledger's settlement; with a substep hook (the 500 Hz recorder) substep by substep."""
        if self.substep_hook is None:
            self.sim.control_step(self.frame_skip, settle=True)
            return
        for _ in range(self.frame_skip):
            self.sim.substep()
            self.substep_hook(self)
        if np.isfinite(self.sim.data.qvel).all():
            self.sim.finish_step()

    def _get_obs(self) -> np.ndarray:
        """The observation the step (or reset) computed (``step_kernels.observe``), a copy."""
        return self._buf.obs()

    def _get_rew(self) -> tuple[float, dict]:
        """(reward, reward_info): the terms ``step_kernels.reward_terms`` computed and their sum."""
        terms = self._buf.reward_terms()
        return sum(terms), dict(zip(REWARD_TERMS, terms))

    def _get_info(self, reward_info: dict, flipped: bool) -> dict:
        b = self._buf
        info = b.info.copy()        # one copy per step; the dict's arrays are views of it
        out = b.base_info(self, info)
        out.update(reward_info)
        out.update(b.step_info(info))
        out.update(sim_unstable=False, unstable_cause=None, flipped=bool(flipped))
        return out

    def _unstable_cause(self, status: int) -> str:
        """Why ``step_kernels.finish`` refused the step, in words."""
        d, b = self.sim.data, self._buf
        if status == SK.BAD_STATE:
            return "non-finite state (qpos/qvel) after the physics step"
        if status == SK.BAD_WARNING:
            new = d.warning.number[b.idx[SK.I_WARN:SK.I_WARN + 3]] - b.idx[SK.I_WARN_COUNT:SK.I_WARN_COUNT + 3]
            names = [n for n, k in zip(DIVERGENCE_WARNINGS, new) if k]
            return f"MuJoCo warning {', '.join(names)} (MuJoCo reset the state)"
        if status == SK.BAD_JOINT_SPEED:
            j = int(b.idx[SK.I_FAST_DOF])
            name = self.sim.model.joint(int(self.sim.model.dof_jntid[j])).name
            return (f"joint {name!r} at {abs(d.qvel[j]):.4g} rad/s, faster than"
                    f" max_joint_speed_rad_per_s {self.max_joint_speed:g}")
        obs, (reward, reward_info) = self._get_obs(), self._get_rew()
        bad = np.where(~np.isfinite(obs))[0].tolist()
        return f"non-finite observation at indices {bad}" if bad else f"non-finite reward {reward!r} ({reward_info})"

    def _unstable_step(self, cause: str):
        """Terminate the episode: sim_unstable, the cause, reward 0, the last finite observation."""
        b, sim = self._buf, self.sim
        SK.base_info(sim.mj, b.ctl, b.idx, sim.tendons, sim.tendon_index, sim.params,
                     b.out[b.lay[SK.L_FOOT]:b.lay[SK.L_FOOT] + 2], b.info)
        info = b.base_info(self, b.info.copy())
        info.update(dict.fromkeys(REWARD_TERMS, 0.0), sim_unstable=True, unstable_cause=cause, flipped=False)
        self._end_episode(f"the simulation became unstable: {cause}")
        return self._last_obs.copy(), 0.0, True, False, info

    # ------------------------------------------------------------------ rendering
    def render(self):
        """The "side" camera's frame (``width`` x ``height`` pixels): RGB (uint8) or the raw depth
        buffer, through Gymnasium's ``MujocoRenderer``. The clip planes and the model's visual
        scale are the builder's (``model.builder.VIEW_EXTENT_M`` and after), in metres."""
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer
            self._renderer = MujocoRenderer(self.sim.model, self.sim.data, None, self.width,
                                            self.height, camera_name=self.camera_name)
        elif self._renderer.viewer is not None:
            # MujocoRenderer makes its OpenGL context current only when it is made (or holds
            # several viewers): another env's renderer, or a mujoco.Renderer closed since, would
            # leave this frame drawn in the wrong context (another model's frame, or black)
            self._renderer.viewer.make_context_current()
        return self._renderer.render(self.render_mode)

    def close(self):
        self._needs_reset = True      # the episode is over: step() needs reset(), pickling is allowed
        self._terminated_by = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
