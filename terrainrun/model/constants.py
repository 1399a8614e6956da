"""Names of every MJCF element the code looks up. Ids are always found by name.

Sides: "R" (right, -y) and "L" (left, +y). Axes: +x forward, +y left, +z up (as the paper).
"""
from __future__ import annotations

SIDES = ("R", "L")
TRUNK_BODY = "trunk"
ROOT_JOINT = "root"

# The paper's nine markers (Fig. 1A). Hind-limb markers exist on both sides with a
# side suffix; the paper digitized the right side.
MIDLINE_MARKERS = ("N", "CoM", "P")
LIMB_MARKERS = ("H", "K", "A", "MP", "PP", "T")
PAPER_MARKERS = ("N", "CoM", "P", "H", "K", "A", "MP", "PP", "T")


def marker_site(marker: str, side: str = "R") -> str:
    """MJCF site name of a paper marker (``marker_site("K") == "K_R"``)."""
    if marker in MIDLINE_MARKERS:
        return marker
    if marker in LIMB_MARKERS:
        return f"{marker}_{side}"
    raise KeyError(f"unknown marker {marker!r}; allowed: {PAPER_MARKERS}")


# Hind limb: hip adduction (leg plane toward the body), then joints in the leg plane.
# Positive angles of knee, ankle, MP and PP stretch the ventral foot tendon.
HIND_JOINTS = ("hip_add", "hip_flex", "knee", "ankle", "mp", "pp")
# The hind limb's commands: servos on hip and knee, and the ankle command, which sets the
# lower-leg muscle strut (the tendon's slack length) and the target of a weak ankle servo that
# acts only in swing (builder.ANKLE_SWING_SERVO_KP, LizardSim.set_swing_servos).
HIND_ACTUATED = ("hip_add", "hip_flex", "knee", "ankle")   # each also has a servo (the ankle's swing-only)
STRUT_COMMAND = "ankle"
# Servos that act only in swing (LizardSim.set_swing_servos): the ankle's (target: the ankle
# command) and the toes' (target fixed, straight: the digital flexors hold the toes in swing).
TOE_SWING_SERVOED = ("mp", "pp")
SWING_SERVOS = ("ankle",) + TOE_SWING_SERVOED
TENDON_JOINTS = ("knee", "ankle", "mp", "pp")
FORE_JOINTS = ("shoulder_add", "shoulder_flex", "elbow")
FORE_ACTUATED = FORE_JOINTS


def joint(name: str, side: str) -> str:
    return f"{name}_{side}"


def actuator(name: str, side: str) -> str:
    return f"act_{name}_{side}"


def tendon(side: str) -> str:
    return f"foot_tendon_{side}"


def hind_foot_geoms(side: str) -> tuple[str, ...]:
    return (f"metatarsus_{side}_geom", f"phalanx_{side}_geom", f"toe_{side}_geom")


def fore_foot_geoms(side: str) -> tuple[str, ...]:
    return (f"forefoot_{side}_geom",)


def strut(side: str) -> str:
    return f"strut_{side}"


# MuJoCo's actuators (joint position servos), in the order of the model's ctrl vector.
ACTUATORS = tuple(actuator(j, s) for s in SIDES for j in HIND_ACTUATED) + tuple(
    actuator(j, s) for s in SIDES for j in FORE_ACTUATED) + tuple(
    actuator(j, s) for s in SIDES for j in TOE_SWING_SERVOED)
STRUTS = tuple(strut(s) for s in SIDES)   # the ledger books their work after the servos'
# The command vector (policy/oscillator order): per hind limb (R, L) hip_add, hip_flex, knee,
# strut; per fore limb shoulder_add, shoulder_flex, elbow. Entries are joint-style names.
COMMANDS = tuple(joint(j, s) for s in SIDES for j in HIND_ACTUATED) + tuple(
    joint(j, s) for s in SIDES for j in FORE_ACTUATED)
FLOOR_GEOM = "floor"
BED_BOTTOM_GEOM = "bed_bottom"

