"""A phase oscillator with a diagonal (trot-like) gait prior, for residual actions.

The policy's action in ``action_mode="cpg_residual"`` is added to these reference joint
targets (rad); one extra action dimension scales the oscillator frequency. Diagonal pairs
(right hind + left fore, left hind + right fore) are in phase, the pairs half a cycle apart,
as in the lizard's footfall pattern (paper Fig. 5A). The prior only has to get a gait
started: it is a smooth, hand-set shape, not fitted to the paper's kinematics.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from terrainrun.model import constants as C

# limb -> phase offset (rad). RH leads; LF with it; LH and RF half a cycle later.
LIMB_PHASE_OFFSET_RAD = {("hind", "R"): 0.0, ("fore", "L"): 0.0,
                         ("hind", "L"): math.pi, ("fore", "R"): math.pi}

# Amplitudes of the reference, rad.
HIND_HIP_SWING_RAD = 0.55
HIND_LIFT_RAD = 0.30          # hip abduction during swing (raises the foot)
HIND_PRESS_RAD = 0.20         # hip adduction during stance (presses the foot down, lifts the body)
FORE_PRESS_RAD = 0.15
HIND_KNEE_PUSH_RAD = 0.45     # knee extension during stance
HIND_KNEE_SWING_RAD = 0.45    # knee flexion during swing
HIND_ANKLE_PUSH_RAD = -0.30   # plantarflexion at push-off
FORE_SHOULDER_SWING_RAD = 0.45
FORE_LIFT_RAD = 0.25
FORE_ELBOW_SWING_RAD = 0.35


@njit(cache=True)
def stance_phase(phase_rad, duty_factor):
    """Map the oscillator phase to psi in [0, 2pi): psi in [0, pi) is stance, occupying the
    first ``duty_factor`` of the cycle; [pi, 2pi) is swing."""
    p = (phase_rad % (2 * math.pi)) / (2 * math.pi)
    if p < duty_factor:
        return math.pi * p / duty_factor
    return math.pi + math.pi * (p - duty_factor) / (1.0 - duty_factor)


@njit(cache=True)
def gait_targets(phase_rad, duty_factor, fourier, coef, limb, offsets_rad, out):
    """The reference targets (rad) of every command at the oscillator's ``phase_rad`` into ``out``.
    Each limb's features at its stance-warped phase psi (``stance_phase`` of phase + its offset):
    a Fourier gait's (1, cos psi, sin psi, cos 2psi, sin 2psi), or the hand-set shape's (cos psi,
    swing = max(-sin psi, 0), push psi / pi, push = max(sin psi, 0), 0); command i's target is
    ``coef[i] . features[limb[i]]``."""
    feats = np.empty((4, 5))
    for k in range(4):
        psi = stance_phase(phase_rad + offsets_rad[k], duty_factor)
        if fourier:
            feats[k, 0], feats[k, 1], feats[k, 2] = 1.0, math.cos(psi), math.sin(psi)
            feats[k, 3], feats[k, 4] = math.cos(2 * psi), math.sin(2 * psi)
        else:
            s = math.sin(psi)
            push = s if s > 0.0 else 0.0
            feats[k, 0], feats[k, 1] = math.cos(psi), -s if s < 0.0 else 0.0
            feats[k, 2], feats[k, 3], feats[k, 4] = push * psi / math.pi, push, 0.0
    for i in range(coef.shape[0]):
        f = feats[limb[i]]
        p0, p1, p2, p3 = coef[i, 0] * f[0], coef[i, 1] * f[1], coef[i, 2] * f[2], coef[i, 3] * f[3]
        out[i] = ((p0 + p2) + coef[i, 4] * f[4]) + (p1 + p3)


LIMB_OFFSETS_RAD = np.array([float(o) for o in LIMB_PHASE_OFFSET_RAD.values()])


class Gait:
    """A gait's table for a fixed command order: each command's limb (its phase offset) and its
    coefficients on the features of ``gait_targets``; calling it gives the targets (rad)."""

    fourier = True

    def __init__(self, actuator_joints: list[str]):
        limbs = list(LIMB_PHASE_OFFSET_RAD)
        self.limb = np.zeros(len(actuator_joints), dtype=np.int64)
        self.coef = np.zeros((len(actuator_joints), 5))
        for i, name in enumerate(actuator_joints):
            joint, side = name.rsplit("_", 1)
            self.limb[i] = limbs.index(("hind" if joint in C.HIND_ACTUATED else "fore", side))
        self.offsets = LIMB_OFFSETS_RAD

    def __call__(self, phase_rad: float, duty_factor: float) -> np.ndarray:
        out = np.empty(len(self.limb))
        gait_targets(float(phase_rad), float(duty_factor), self.fourier, self.coef, self.limb, self.offsets, out)
        return out


class ReferenceGait(Gait):
    """The hand-set shape (amplitudes above) for a fixed command order."""

    fourier = False
    # per joint: coefficients on (cos psi, swing, stance * psi/pi, stance)
    COEF = {"hip_flex": (HIND_HIP_SWING_RAD, 0, 0, 0), "hip_add": (0, -HIND_LIFT_RAD, 0, HIND_PRESS_RAD),
            "knee": (0, -HIND_KNEE_SWING_RAD, HIND_KNEE_PUSH_RAD, 0), "ankle": (0, 0, HIND_ANKLE_PUSH_RAD, 0),
            "shoulder_flex": (FORE_SHOULDER_SWING_RAD, 0, 0, 0), "shoulder_add": (0, -FORE_LIFT_RAD, 0, FORE_PRESS_RAD),
            "elbow": (0, -FORE_ELBOW_SWING_RAD, 0, 0)}

    def __init__(self, actuator_joints: list[str]):
        super().__init__(actuator_joints)
        for i, name in enumerate(actuator_joints):
            self.coef[i, :4] = self.COEF[name.rsplit("_", 1)[0]]


def reference_targets(phase_rad: float, duty_factor: float = 0.45) -> dict[str, float]:
    """The hand-set shape's target angle (rad) for every actuated joint name (``"knee_R"`` ...)."""
    names = [C.joint(j, side) for side in C.SIDES for j in C.HIND_ACTUATED + C.FORE_ACTUATED]
    return dict(zip(names, ReferenceGait(names)(phase_rad, duty_factor).tolist()))


# ---------------------------------------------------------------------------------------
# Fourier gaits: one or two harmonics per joint in the stance-warped phase psi
#   target_j(psi) = c_j + a_j cos(psi) + b_j sin(psi) [+ a2_j cos(2 psi) + b2_j sin(2 psi)]   (rad)
# shared by the limbs of a pair (left and right joint axes are mirrored in the model, so the
# same angles give mirror-image motion). The ``animal`` and ``animal_lifted`` presets are built from
# the paper's kinematics by inverse kinematics on the model (``envs.animal_gait``, its "mid" and
# "lifted" swings), ``*_refined`` are them tuned on the task reward (``gait_search.refine``); the
# speed-searched presets were found
# by ``terrainrun gait-search`` (an open-loop CMA-ES search, ``terrainrun.training.gait_search``)
# and are stored as JSON beside this module. A gait is a mapping
# {"frequency_Hz", "duty_factor", "joints": {joint: [c, a, b] or [c, a, b, a2, b2]}}.
GAIT_JOINTS = C.HIND_ACTUATED + C.FORE_ACTUATED
# granular_diagonal: the granular preset searched on with --diagonal-penalty 1, whose
# fore feet land with the diagonal hind foot; "granular" (speed only) is kept for its agent.
GAIT_PRESETS = ("handset", "animal", "animal_refined", "animal_lifted", "animal_lifted_refined", "solid", "granular",
                "granular_diagonal")


def _gait_dir():
    from pathlib import Path
    return Path(__file__).with_name("gaits")


# A gait mapping's keys: the three the oscillator reads, and the records the search, the refinement
# and the inverse kinematics keep beside them (carried, not read). Any other key is refused (a
# misspelled "frequency_hz" would otherwise be ignored silently).
GAIT_KEYS = ("frequency_Hz", "duty_factor", "joints")
GAIT_RECORD_KEYS = {"source": (str,), "provenance": (str, dict), "search": (dict,), "refine": (dict,),
                    "keyframes": (dict,), "worst_residual": (int, float)}
FREQUENCY_RANGE_HZ = (0.0, 30.0)         # stride frequency, Hz (the presets: 7.4-12)
# A joint's whole range is within +-pi, so a coefficient beyond 2 pi rad means no gait (and far
# larger ones overflow the reference to inf - inf = NaN).
MAX_GAIT_COEFFICIENT_RAD = 2 * math.pi


def _gait_error(key: str, value, allowed: str) -> ValueError:
    from terrainrun.config import short_repr
    return ValueError(f"cpg_gait key {key} has value {short_repr(value)}; allowed: {allowed}")


def _gait_number(v) -> bool:
    from terrainrun.common import is_finite_number
    return is_finite_number(v)


def load_gait(spec) -> dict | None:
    """Resolve a ``cpg_gait`` value: ``"handset"`` -> None (the hand-set shape above), a preset
    name -> its JSON, a mapping -> validated copy. Raises ValueError naming the bad key, its value
    (at most 200 characters of it) and what is allowed: every key of the mapping is a known one
    (``GAIT_KEYS``, ``GAIT_RECORD_KEYS``), numbers are numbers (not booleans or text), in range."""
    import json

    from terrainrun.config import short_repr
    if isinstance(spec, str):
        if spec == "handset":
            return None
        if spec in ("animal", "animal_lifted"):      # computed: the inverse kinematics of envs.animal_gait
            from terrainrun.envs.animal_gait import animal_gait
            return load_gait(animal_gait(swing="mid" if spec == "animal" else "lifted"))
        if spec not in GAIT_PRESETS:
            raise ValueError(f"cpg_gait has value {short_repr(spec)}; allowed: {GAIT_PRESETS} or a mapping")
        return load_gait(json.loads((_gait_dir() / f"{spec}.json").read_text()))
    if not isinstance(spec, dict):
        raise ValueError(f"cpg_gait has value {short_repr(spec)} of type {type(spec).__name__}; allowed:"
                         f" {GAIT_PRESETS} or a mapping")
    allowed_keys = f"{', '.join(GAIT_KEYS)} (required) and {', '.join(GAIT_RECORD_KEYS)} (records)"
    for key in spec:
        if not isinstance(key, str) or (key not in GAIT_KEYS and key not in GAIT_RECORD_KEYS):
            raise ValueError(f"cpg_gait: unknown key {short_repr(key, 80)} with value {short_repr(spec[key])};"
                             f" allowed keys: {allowed_keys}")
    for key in GAIT_KEYS:
        if key not in spec:
            raise ValueError(f"cpg_gait: missing key {key!r}; a gait needs frequency_Hz, duty_factor, joints")
    for key, types in GAIT_RECORD_KEYS.items():
        v = spec.get(key)
        if key in spec and (not isinstance(v, types) or isinstance(v, bool)
                            or (types == (int, float) and not _gait_number(v))):
            raise _gait_error(repr(key), v, f"{' or '.join(t.__name__ for t in types)} (a record, not read)")
    f, df = spec["frequency_Hz"], spec["duty_factor"]
    lo, hi = FREQUENCY_RANGE_HZ
    if not (_gait_number(f) and lo < f <= hi):
        raise ValueError(f"cpg_gait has frequency_Hz {short_repr(f)}; allowed: a finite number in ({lo:g}, {hi:g}]"
                         " Hz (not true/false or text)")
    if not (_gait_number(df) and 0 < df < 1):
        raise _gait_error("'duty_factor'", df, "a number in (0, 1) (not true/false or text)")
    joints = spec["joints"]
    if not isinstance(joints, dict):
        raise _gait_error("'joints'", joints, f"a mapping of each of {GAIT_JOINTS} to its coefficients")
    missing = [j for j in GAIT_JOINTS if j not in joints]
    unknown = [short_repr(j, 40) for j in joints if j not in GAIT_JOINTS]
    if missing or unknown:
        raise ValueError(f"cpg_gait['joints']: missing {missing}, unknown {unknown[:5]}; allowed joints: {GAIT_JOINTS}")
    joints = {name: coef.tolist() if isinstance(coef, np.ndarray) and coef.ndim == 1 else coef
              for name, coef in joints.items()}
    for name, coef in joints.items():
        if (not isinstance(coef, (list, tuple)) or len(coef) not in (3, 5)
                or not all(_gait_number(x) and abs(x) <= MAX_GAIT_COEFFICIENT_RAD for x in coef)):
            raise ValueError(f"cpg_gait['joints'][{name!r}] has value {short_repr(coef)}; allowed: [c, a, b] or"
                             f" [c, a, b, a2, b2], numbers (not true/false or text) in"
                             f" [-{MAX_GAIT_COEFFICIENT_RAD:.4g}, {MAX_GAIT_COEFFICIENT_RAD:.4g}] rad")
    out = {k: v for k, v in spec.items() if k != "joints"}
    out.update(frequency_Hz=float(f), duty_factor=float(df),
               joints={k: [float(x) for x in joints[k]] + [0.0] * (5 - len(joints[k])) for k in GAIT_JOINTS})
    return out


class FourierGait(Gait):
    """Reference targets of a tuned gait (see ``load_gait``) for a fixed command order."""

    def __init__(self, actuator_joints: list[str], gait: dict):
        super().__init__(actuator_joints)
        self.gait = gait
        for i, name in enumerate(actuator_joints):
            coef = gait["joints"][name.rsplit("_", 1)[0]]
            self.coef[i, :len(coef)] = coef
