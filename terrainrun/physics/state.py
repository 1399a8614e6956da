"""The simulation's state as a few preallocated arrays: what the compiled step reads and writes.

``LizardSim`` keeps every quantity the per-substep physics needs in one of these groups, so the
compiled kernels take a handful of arrays instead of dozens of arguments, and Python's views of
them (``sim.frontier``, ``sim.strut_slack_m``, ``sim.ledger.tendon`` ...) are the same memory:
writing one in place (``sim.act_kv[:] = 0``) is what the next compiled call sees.

Groups (rows x named columns; the column constants are used by Python and by the kernels alike):

* ``elements`` (n_el, EL_NCOL) float64: each granular element's geometry in its body frame
  (position m, unit normal, area m^2), the bed law's memory (frontier depth m, RFT vertical
  coefficient, horizontal anchor m), the bed force whose second half-step work is still to be
  booked (N), the last bed force (N) and its world position (m), velocity (m/s) and normal;
  ``element_index`` (n_el, ELI_NCOL) int64: body, root body (whose subtree CoM ``cvel`` refers
  to), hind-foot side (0 R, 1 L, -1 none), fore-foot side.
* ``tendons`` (2, TN_NCOL) float64 per foot tendon (R, L): moment arms (m), slack length set by
  the strut and its command (m), slider anchor (m), slider force of the last substep (N), elastic
  energy at the last booking (J); ``tendon_index`` (2, TNI_NCOL) int64: MuJoCo tendon id, the four
  joints' dof and qpos addresses.
* ``actuators`` (nu, ACT_NCOL) float64: implicit velocity gain kv (N m s/rad; 0 while a swing servo
  is off) and force limit (N m); ``actuator_dof`` (nu,) int64.
* ``ledger`` (LED_MUSCLE_POS + 2 n_muscles,) float64: the energy flows of ``WorkLedger``.
* ``params`` (P_N,) float64: the scalar constants of the laws and the terrain flags (0/1).
* ``mj`` (MJ_N,) int64: addresses of the MjData/MjModel arrays the kernels use and the model's
  sizes; the kernels view MuJoCo's memory through them (``kernels.mj_views``). MuJoCo allocates
  those arrays once per MjData/MjModel, so the addresses hold for the life of the sim.
"""
from __future__ import annotations

import numpy as np

# ---- elements: columns of ``elements`` ------------------------------------------------------
EL_POS = 0            # 3: position in the body frame, m
EL_NORMAL = 3         # 3: unit normal in the body frame
EL_AREA = 6           # full plate area, m^2
EL_FRONTIER = 7       # deepest depth since entering the bed, m (0: none)
EL_COEF_Z = 8         # RFT vertical coefficient at the last yield (model "rft"), dimensionless
EL_ANCHOR = 9         # 2: horizontal frictional anchor, m (NaN: none)
EL_PENDING = 11       # 3: bed force whose second half-step work is pending, N
EL_FORCE = 14         # 3: bed force of the last substep, N
EL_WORLD_POS = 17     # 3: world position, m
EL_WORLD_VEL = 20     # 3: world velocity, m/s
EL_WORLD_NRM = 23     # 3: world unit normal
EL_NCOL = 26
# columns of ``element_index``
ELI_BODY, ELI_ROOT, ELI_HIND_SIDE, ELI_FORE_SIDE, ELI_NCOL = 0, 1, 2, 3, 4

# ---- tendons: columns of ``tendons`` (rows R, L) --------------------------------------------
TN_COEF = 0           # 4: moment arms r_K, r_A, r_MP, r_PP, m
TN_SLACK = 4          # slack length set by the strut, m
TN_TARGET = 5         # the strut's commanded slack length, m
TN_SLIDER_ANCHOR = 6  # slider anchor, m
TN_PREV_F_LOSS = 7    # slider force applied at the last substep, N
TN_PREV_E_EL = 8      # elastic energy at the last booking, J
TN_NCOL = 9
# columns of ``tendon_index``
TNI_ID, TNI_DOF, TNI_QPOS, TNI_NCOL = 0, 1, 5, 9

# ---- actuators: columns of ``actuators`` ----------------------------------------------------
ACT_KV, ACT_FMAX, ACT_NCOL = 0, 1, 2

# ---- ledger: offsets in ``ledger`` ----------------------------------------------------------
LED_TENDON = 0        # 4: slider loss, elastic, positive R, positive L (J)
LED_SUBSTRATE = 4     # 3: granular bed total, hind foot R, hind foot L (J)
LED_GENERALIZED = 7   # 2: rigid contacts + joint limits, passive joint damping (J)
LED_MUSCLE_POS = 9    # n_muscles positive work per muscle (servos, then struts R, L), then negative

# ---- params ---------------------------------------------------------------------------------
P_DT = 0              # physics timestep, s
P_K_TENDON = 1        # elastic spring constant, N/m
P_ETA = 2             # slider bound
P_SLIDER_RATIO = 3    # slider stiffness / k
P_STRUT_GAIN = 4      # strut first-order step gain
P_STRUT_MAX_STEP = 5  # strut's largest slack-length change per substep, m
P_STRUT_F_MAX = 6     # strut strength, N
P_ALPHA = 7           # bed stress per depth, N/m^3
P_SURFACE_Z = 8       # bed surface, m
P_BED_X_MIN = 9       # bed extent along the track, m
P_BED_X_MAX = 10
P_GRANULAR = 11       # flags (0/1): the bed law runs, the tendon slider acts, RFT horizontal
P_TENDON_LOSS = 12    # component, RFT vertical law
P_HORIZONTAL = 13
P_RFT = 14
P_N = 15

# ---- mj: addresses of MuJoCo arrays and the model's sizes -----------------------------------
MJ_FIELDS = ("qpos", "qvel", "xpos", "xmat", "xipos", "cvel", "subtree_com", "xfrc_applied",
             "qfrc_applied", "ten_length", "ten_velocity", "actuator_force", "qfrc_constraint",
             "qfrc_damper", "subtree_linvel", "energy", "ctrl")
MJ_MODEL_FIELDS = ("dof_damping", "tendon_lengthspring", "actuator_gainprm", "actuator_biasprm")
(MJ_QPOS, MJ_QVEL, MJ_XPOS, MJ_XMAT, MJ_XIPOS, MJ_CVEL, MJ_SUBTREE_COM, MJ_XFRC, MJ_QFRC_APPLIED,
 MJ_TEN_LENGTH, MJ_TEN_VELOCITY, MJ_ACT_FORCE, MJ_QFRC_CONSTRAINT, MJ_QFRC_DAMPER, MJ_SUBTREE_LINVEL,
 MJ_ENERGY, MJ_CTRL, MJ_DOF_DAMPING, MJ_LENGTHSPRING, MJ_GAINPRM, MJ_BIASPRM) = range(21)
MJ_MODEL_PTR, MJ_DATA_PTR, MJ_NQ, MJ_NV, MJ_NBODY, MJ_NTENDON, MJ_NU = range(21, 28)
MJ_N = 28


def mj_addresses(model, data) -> np.ndarray:
    """The ``mj`` group of ``model``/``data``: array addresses, the C pointers and the sizes."""
    arrays = [getattr(data, f) for f in MJ_FIELDS] + [getattr(model, f) for f in MJ_MODEL_FIELDS]
    for name, arr in zip(MJ_FIELDS + MJ_MODEL_FIELDS, arrays):
        if not (arr.dtype == np.float64 and arr.flags["C_CONTIGUOUS"]):
            raise TypeError(f"MuJoCo array {name} is not C-contiguous float64; the kernels cannot view it")
    out = np.zeros(MJ_N, dtype=np.int64)
    out[:len(arrays)] = [a.ctypes.data for a in arrays]
    out[MJ_MODEL_PTR], out[MJ_DATA_PTR] = model._address, data._address
    out[MJ_NQ:] = model.nq, model.nv, model.nbody, model.ntendon, model.nu
    return out


class WorkLedger:
    """Energy flows (J) accumulated since the last ``reset``; positive = work done on the lizard.

    Views of one flat array (``flat``), which the compiled kernels accumulate into in place.
    """

    def __init__(self, n_muscles: int):
        self.flat = np.zeros(LED_MUSCLE_POS + 2 * n_muscles)
        self.tendon = self.flat[LED_TENDON:LED_TENDON + 4]          # loss, elastic, positive R, L
        self.substrate = self.flat[LED_SUBSTRATE:LED_SUBSTRATE + 3]  # bed total, hind foot R, L
        self.generalized = self.flat[LED_GENERALIZED:LED_GENERALIZED + 2]   # contacts+limits, damping
        # per muscle: MuJoCo's servos (model actuator order), then the two struts (R, L)
        self.actuator_positive_J = self.flat[LED_MUSCLE_POS:LED_MUSCLE_POS + n_muscles]
        self.actuator_negative_J = self.flat[LED_MUSCLE_POS + n_muscles:]

    def reset(self) -> None:
        self.flat[:] = 0.0

    tendon_loss_J = property(lambda self: float(self.tendon[0]), doc="hysteretic tendon loss (<= 0)")
    tendon_elastic_J = property(lambda self: float(self.tendon[1]), doc="work of the tendon springs")
    tendon_positive_J = property(lambda self: self.tendon[2:4], doc="positive work of each tendon (recoil)")
    substrate_J = property(lambda self: float(self.substrate[0]), doc="work of the granular bed (<= 0)")
    hind_substrate_J = property(lambda self: self.substrate[1:3], doc="bed work on each hind foot")
    contact_J = property(lambda self: float(self.generalized[0]), doc="work of rigid contacts and limits")
    damping_J = property(lambda self: float(self.generalized[1]), doc="passive joint damping work")

    def snapshot(self) -> dict:
        return {"actuator_positive_J": self.actuator_positive_J.copy(),
                "actuator_negative_J": self.actuator_negative_J.copy(),
                "substrate_J": self.substrate_J, "contact_J": self.contact_J,
                "tendon_elastic_J": self.tendon_elastic_J, "tendon_loss_J": self.tendon_loss_J,
                "damping_J": self.damping_J, "hind_substrate_J": self.hind_substrate_J.copy(),
                "tendon_positive_J": self.tendon_positive_J.copy()}


class InPlace:
    """A named view of a state group that assignment fills in place (``sim.frontier = x`` copies
    x into the group), so the arrays the compiled kernels hold stay the ones Python sees."""

    def __init__(self, group: str, columns, doc: str = ""):
        self.group, self.columns, self.__doc__ = group, columns, doc

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, obj, objtype=None):
        if obj is None:
            return self
        return getattr(obj, self.group)[self.columns]

    def __set__(self, obj, value):
        getattr(obj, self.group)[self.columns] = value


class Param:
    """A scalar of the ``params`` group as an attribute (read as ``kind``, written in place), so a
    rig that changes e.g. ``sim.k_tendon`` after construction changes what the kernels use."""

    def __init__(self, index: int, kind=float, doc: str = ""):
        self.index, self.kind, self.__doc__ = index, kind, doc

    def __get__(self, obj, objtype=None):
        if obj is None:
            return self
        return self.kind(obj.params[self.index])

    def __set__(self, obj, value):
        obj.params[self.index] = value
