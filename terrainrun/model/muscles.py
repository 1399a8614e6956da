"""Muscle actuation (``actuation="muscle"``, the v6 lizard): each servoed joint (hip adduction and
flexion, knee, shoulder adduction and flexion, elbow) is driven by a pair of MuJoCo ``muscle``
actuators, one pulling the joint toward each end of its range, with MuJoCo's activation dynamics
and force-length-velocity curves; the policy's targets reach them through a stretch reflex.

Why MuJoCo's own muscle (``dyntype``/``gaintype`` muscle, ``data.act``) and not the same model in
the compiled step: MuJoCo integrates the activation state with the rest of the state in its own
step (it is reset by ``mj_resetData`` and saved with the state), its curves are a maintained and
documented law (MuJoCo's "Muscles" section, ``mju_muscleGain`` / ``mju_muscleDynamics``), and
the activations are ``data.act``, as in MyoSuite. The compiled step only sets each muscle's
excitation (``ctrl``) at every substep from its reflex (``physics.kernels.muscle_reflex``).

**What the policy controls.** As in v5, each joint's target angle (the prior's plus the
residual). The reflex turns it into excitations: tau = kp (target - q) - kv qdot (the v5
servo's gains, ``body.ACTUATOR_GAINS`` and ``SERVO_TIME_CONSTANT_S``, times ``reflex_gain``), u_up = clip(tau /
tau_max, 0, 1) for the muscle that turns the joint toward its upper limit and u_down =
clip(-tau / tau_max, 0, 1) for its antagonist, tau_max the v5 servo's force limit. The joint's
torque is then what the muscles make: activation a(t) follows u with MuJoCo's first-order
dynamics (time constant ``ACTIVATION_TIME_CONSTANT_S`` (0.5 + 1.5 a) while rising,
``DEACTIVATION_TIME_CONSTANT_S`` / (0.5 + 1.5 a) while falling) and the torque is
a tau_max FL(L) FV(V): no force without activation, none above ``MAX_SHORTENING_SPEED_L0_PER_S``.

**Lengths.** With a joint transmission (gear +-1) a muscle's length is the joint angle (rad), so
its optimal fibre length L0 is an angle: MuJoCo maps the joint's range onto ``OPERATING_RANGE_L0``
(0.75-1.05 L0, MuJoCo's default), i.e. L0 = range / 0.3 rad, and a shortening speed of one L0/s
is L0 rad/s of joint speed (hip flexion, range 2.4 rad: vmax 10 L0/s is 80 rad/s).

**Muscle mass** (for the activation heat, ``physics.muscle_heat``): the volume a muscle of peak
isometric stress sigma needs to make tau_max over fibres of L0, m = rho tau_max L0 / sigma (the
moment arm cancels: force tau_max / r over a fibre of r L0).
"""
from __future__ import annotations

import mujoco

from terrainrun.model import constants as C
from terrainrun.model._precision import sig
from terrainrun.model.morphology import Morphology

ACTUATIONS = ("servo", "muscle")
# Joints a muscle pair drives (the others: the ankle's strut and the swing servos of ankle and toes)
MUSCLE_JOINTS = ("hip_add", "hip_flex", "knee", "shoulder_add", "shoulder_flex", "elbow")
DIRECTIONS = (("up", 1.0), ("down", -1.0))    # toward the range's upper / lower end
# Activation and deactivation time constants, s (MuJoCo's ``timeconst``; its effective constants
# are these x (0.5 + 1.5 a) rising and / (0.5 + 1.5 a) falling). Fast-glycolytic iliofibularis of
# Sceloporus occidentalis at 35 C: time to peak twitch 7.0 +- 0.3 ms, peak to half relaxation
# 8.2 +- 0.3 ms (Marsh & Bennett 1986, J Exp Biol 126:63): tau_act = 7 ms, tau_deact = 8.2 ms /
# ln 2 = 12 ms. Running lizards are at 35-40 C and the times shorten with temperature (Q10 > 1.9),
# so these are the slower end. (MuJoCo's and MyoSuite's human defaults: 10 and 40 ms.)
ACTIVATION_TIME_CONSTANT_S = 0.007
DEACTIVATION_TIME_CONSTANT_S = 0.012
# Largest shortening speed, optimal fibre lengths per second (FV = 0 there): fast (white) fibres of
# Dipsosaurus dorsalis at 40 C, 16.1 +- 1.1 L0/s (Johnston & Gleeson 1984, J Exp Biol 113:123);
# Sceloporus bundles at 35 C: 21.9 L0/s (Marsh & Bennett 1986). MuJoCo's curve, FV = (1 + V)^2 for
# shortening, has a peak power of 4/27 = 0.15 Vmax P0 against the lizard's measured 0.11.
MAX_SHORTENING_SPEED_L0_PER_S = 16.0
OPERATING_RANGE_L0 = (0.75, 1.05)     # the joint's range mapped onto these fibre lengths (MuJoCo's default)
FORCE_LENGTH_RANGE_L0 = (0.5, 1.6)    # MuJoCo's lmin, lmax: force-length curve zero outside
PASSIVE_FORCE_AT_LMAX = 1.3           # MuJoCo's fpmax (passive force only beyond L0; here < 0.002 tau_max)
ECCENTRIC_FORCE_MAX = 1.2             # MuJoCo's fvmax: force while lengthening fast, x tau_max
# Peak isometric stress of lizard muscle, Pa: 18.7 N/cm^2 (Sceloporus bundles, 35 C, Marsh &
# Bennett 1986) to 33 N/cm^2 (Dipsosaurus skinned white fibres, 40 C, Johnston & Gleeson 1984);
# the middle. Muscle density, kg/m^3 (1059.7 in OpenSim's energetics probes).
MUSCLE_STRESS_PA = 2.5e5
MUSCLE_DENSITY_KG_PER_M3 = 1060.0
# The strut's fibres (the lower-leg muscle in series with the foot tendon), m: ~1 cm (as
# ``body.STRUT_MAX_SPEED_M_PER_S`` assumes).
STRUT_FIBRE_LENGTH_M = 0.01
# The stretch reflex's gains (``reflex_gain``), x the v5 servo's kp and kv: not measured in an
# animal. At x1 activation dynamics leave a joint lagging its target, and the open-loop prior runs
# 0.14 +- 0.24 m/s on the board; x2 runs it at 0.26 +- 0.05. Trained, x2 was no faster to learn
# (seeds 11-13, 500-600k steps: best evaluations 0.56-0.68 m/s against x1's 0.60-0.72), stored less (E_storage
# 0.032-0.034 E_td in every seed against 0.040-0.067) and cost more per metre (force-aware 3.0-3.4
# J/m against 2.1-2.6): v6 keeps x1 (docs/physics.md, "Reflex gain").
REFLEX_GAIN = 1.0


def muscle_name(joint: str, side: str, direction: str) -> str:
    return f"mus_{joint}_{direction}_{side}"


def fibre_length_rad(joint_range_rad: tuple[float, float]) -> float:
    """L0 of a muscle whose length is the joint angle: the range over ``OPERATING_RANGE_L0``'s span, rad."""
    lo, hi = joint_range_rad
    return (hi - lo) / (OPERATING_RANGE_L0[1] - OPERATING_RANGE_L0[0])


def muscle_mass_kg(max_torque_Nm: float, fibre_length: float) -> float:
    """rho tau_max L0 / sigma, kg (``fibre_length`` in rad for a joint muscle, or a strut's force
    limit in N times its fibre length in m: the same product, J)."""
    return MUSCLE_DENSITY_KG_PER_M3 * max_torque_Nm * fibre_length / MUSCLE_STRESS_PA


def add_muscle_pair(spec: mujoco.MjSpec, joint: str, side: str, joint_range_rad, max_torque_Nm: float) -> None:
    """The two muscles of ``joint`` on ``side``: gear -1 pulls toward the upper end (its length
    -q shortens as q grows), gear +1 toward the lower end."""
    lo, hi = joint_range_rad
    for direction, sign in DIRECTIONS:
        gear = -sign
        act = spec.add_actuator(name=muscle_name(joint, side, direction), target=C.joint(joint, side),
                                trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gear = [gear, 0, 0, 0, 0, 0]
        act.set_to_muscle(timeconst=[ACTIVATION_TIME_CONSTANT_S, DEACTIVATION_TIME_CONSTANT_S], tausmooth=0.0,
                          range=list(OPERATING_RANGE_L0), force=sig(max_torque_Nm, 6), scale=1.0,
                          lmin=FORCE_LENGTH_RANGE_L0[0], lmax=FORCE_LENGTH_RANGE_L0[1],
                          vmax=MAX_SHORTENING_SPEED_L0_PER_S, fpmax=PASSIVE_FORCE_AT_LMAX, fvmax=ECCENTRIC_FORCE_MAX)
        act.lengthrange = sorted((gear * lo, gear * hi))
        act.ctrlrange = [0.0, 1.0]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE


def add_muscles(spec: mujoco.MjSpec, m: Morphology, joint_range: dict, max_torque_Nm: dict) -> None:
    """Every muscle pair (``MUSCLE_JOINTS`` per side, in ``constants.SIDES`` order); ``joint_range``
    (rad) and ``max_torque_Nm`` (the v5 servo's force limit at this mass) by joint name."""
    for side in C.SIDES:
        for joint in MUSCLE_JOINTS:
            add_muscle_pair(spec, joint, side, joint_range[joint], max_torque_Nm[joint])
