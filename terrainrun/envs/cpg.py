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


def stance_phase(phase_rad: float, duty_factor: float) -> float:
    """Map the oscillator phase to psi in [0, 2pi): psi in [0, pi) is stance, occupying the
    first ``duty_factor`` of the cycle; [pi, 2pi) is swing."""
    p = (phase_rad % (2 * math.pi)) / (2 * math.pi)
    if p < duty_factor:
        return math.pi * p / duty_factor
    return math.pi + math.pi * (p - duty_factor) / (1.0 - duty_factor)


def reference_targets(phase_rad: float, duty_factor: float = 0.45) -> dict[str, float]:
    """Reference target angle (rad) for every actuated joint name (``"knee_R"`` ...)."""
    out: dict[str, float] = {}
    for (limb, side), offset in LIMB_PHASE_OFFSET_RAD.items():
        psi = stance_phase(phase_rad + offset, duty_factor)
        s = math.sin(psi)
        stance_push = max(0.0, s)      # > 0 in stance
        swing = max(0.0, -s)           # > 0 in swing
        hip = math.cos(psi)            # +1 protracted at touchdown, -1 retracted at takeoff
        if limb == "hind":
            out[C.joint("hip_flex", side)] = HIND_HIP_SWING_RAD * hip
            out[C.joint("hip_add", side)] = -HIND_LIFT_RAD * swing + HIND_PRESS_RAD * stance_push
            out[C.joint("knee", side)] = (HIND_KNEE_PUSH_RAD * stance_push * (psi / math.pi)
                                          - HIND_KNEE_SWING_RAD * swing)
            out[C.joint("ankle", side)] = HIND_ANKLE_PUSH_RAD * stance_push * (psi / math.pi)
        else:
            out[C.joint("shoulder_flex", side)] = FORE_SHOULDER_SWING_RAD * hip
            out[C.joint("shoulder_add", side)] = -FORE_LIFT_RAD * swing + FORE_PRESS_RAD * stance_push
            out[C.joint("elbow", side)] = -FORE_ELBOW_SWING_RAD * swing
    return out


def reference_vector(phase_rad: float, actuator_joints: list[str], duty_factor: float = 0.45) -> np.ndarray:
    ref = reference_targets(phase_rad, duty_factor)
    return np.array([ref[j] for j in actuator_joints])


class ReferenceGait:
    """Vectorized ``reference_vector`` for a fixed actuator order (built once per env)."""

    _LIMBS = list(LIMB_PHASE_OFFSET_RAD.items())

    def __init__(self, actuator_joints: list[str]):
        # per actuator: limb index, and coefficients on (hip=cos psi, swing, push*psi/pi)
        self.limb = np.zeros(len(actuator_joints), dtype=int)
        self.coef = np.zeros((len(actuator_joints), 4))
        for i, name in enumerate(actuator_joints):
            joint, side = name.rsplit("_", 1)
            for li, ((limb, s), _) in enumerate(self._LIMBS):
                if s == side and (joint in C.HIND_ACTUATED) == (limb == "hind"):
                    self.limb[i] = li
            self.coef[i] = {   # coefficients on (cos psi, swing, stance * psi/pi, stance)
                "hip_flex": (HIND_HIP_SWING_RAD, 0, 0, 0), "hip_add": (0, -HIND_LIFT_RAD, 0, HIND_PRESS_RAD),
                "knee": (0, -HIND_KNEE_SWING_RAD, HIND_KNEE_PUSH_RAD, 0), "ankle": (0, 0, HIND_ANKLE_PUSH_RAD, 0),
                "shoulder_flex": (FORE_SHOULDER_SWING_RAD, 0, 0, 0),
                "shoulder_add": (0, -FORE_LIFT_RAD, 0, FORE_PRESS_RAD),
                "elbow": (0, -FORE_ELBOW_SWING_RAD, 0, 0)}[joint]
        self.offsets = np.array([off for _, off in self._LIMBS])
        self._offsets_list = [float(o) for o in self.offsets]

    def __call__(self, phase_rad: float, duty_factor: float = 0.45) -> np.ndarray:
        two_pi = 2 * math.pi
        feats = []
        for off in self._offsets_list:       # 4 limbs: scalar math is faster than tiny arrays
            p = ((phase_rad + off) % two_pi) / two_pi
            psi = (math.pi * p / duty_factor if p < duty_factor
                   else math.pi + math.pi * (p - duty_factor) / (1.0 - duty_factor))
            s = math.sin(psi)
            push = s if s > 0.0 else 0.0
            feats.append((math.cos(psi), -s if s < 0.0 else 0.0, push * psi / math.pi, push))
        return np.einsum("ij,ij->i", self.coef, np.array(feats)[self.limb])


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


def load_gait(spec) -> dict | None:
    """Resolve a ``cpg_gait`` value: ``"handset"`` -> None (the hand-set shape above), a preset
    name -> its JSON, a mapping -> validated copy. Raises ValueError naming the bad key."""
    import json
    if spec == "handset":
        return None
    if spec in ("animal", "animal_lifted"):      # computed: the inverse kinematics of envs.animal_gait
        from terrainrun.envs.animal_gait import animal_gait
        return load_gait(animal_gait(swing="mid" if spec == "animal" else "lifted"))
    if isinstance(spec, str):
        if spec not in GAIT_PRESETS:
            raise ValueError(f"cpg_gait has value {spec!r}; allowed: {GAIT_PRESETS} or a mapping")
        return load_gait(json.loads((_gait_dir() / f"{spec}.json").read_text()))
    if not isinstance(spec, dict):
        raise ValueError(f"cpg_gait has value {spec!r}; allowed: {GAIT_PRESETS} or a mapping")
    for key in ("frequency_Hz", "duty_factor", "joints"):
        if key not in spec:
            raise ValueError(f"cpg_gait: missing key {key!r}; a gait needs frequency_Hz, duty_factor, joints")
    joints = spec["joints"]
    missing = set(GAIT_JOINTS) - set(joints)
    unknown = set(joints) - set(GAIT_JOINTS)
    if missing or unknown:
        raise ValueError(f"cpg_gait['joints']: missing {sorted(missing)}, unknown {sorted(unknown)};"
                         f" allowed joints: {GAIT_JOINTS}")
    for name, coef in joints.items():
        if len(coef) not in (3, 5) or not all(math.isfinite(float(x)) for x in coef):
            raise ValueError(f"cpg_gait['joints'][{name!r}] has value {coef!r}; allowed: [c, a, b] or"
                             " [c, a, b, a2, b2], finite (rad)")
    f, df = float(spec["frequency_Hz"]), float(spec["duty_factor"])
    if not f > 0:
        raise ValueError(f"cpg_gait['frequency_Hz'] has value {f!r}; allowed: > 0 Hz")
    if not 0 < df < 1:
        raise ValueError(f"cpg_gait['duty_factor'] has value {df!r}; allowed: in (0, 1)")
    out = {k: v for k, v in spec.items() if k != "joints"}
    out.update(frequency_Hz=f, duty_factor=df,
               joints={k: [float(x) for x in joints[k]] + [0.0] * (5 - len(joints[k])) for k in GAIT_JOINTS})
    return out


def fourier_basis(psis) -> np.ndarray:
    """Rows (1, cos psi, sin psi, cos 2psi, sin 2psi) at ``psis`` (rad): a Fourier gait's joint
    targets at those phases are ``fourier_basis(psis) @ coef``."""
    psis = np.asarray(psis, float)
    return np.stack([np.ones_like(psis), np.cos(psis), np.sin(psis), np.cos(2 * psis), np.sin(2 * psis)], axis=-1)


class FourierGait:
    """Reference targets of a tuned gait (see ``load_gait``) for a fixed actuator order."""

    def __init__(self, actuator_joints: list[str], gait: dict):
        self.gait = gait
        self.limb = np.zeros(len(actuator_joints), dtype=int)
        self.coef = np.zeros((len(actuator_joints), 5))
        limbs = list(LIMB_PHASE_OFFSET_RAD)
        for i, name in enumerate(actuator_joints):
            joint, side = name.rsplit("_", 1)
            self.limb[i] = limbs.index(("hind" if joint in C.HIND_ACTUATED else "fore", side))
            coef = gait["joints"][joint]
            self.coef[i, :len(coef)] = coef
        self._offsets_list = [float(o) for o in LIMB_PHASE_OFFSET_RAD.values()]

    def __call__(self, phase_rad: float, duty_factor: float) -> np.ndarray:
        feats = []
        for off in self._offsets_list:
            psi = stance_phase(phase_rad + off, duty_factor)
            feats.append((1.0, math.cos(psi), math.sin(psi), math.cos(2 * psi), math.sin(2 * psi)))
        return np.einsum("ij,ij->i", self.coef, np.array(feats)[self.limb])
