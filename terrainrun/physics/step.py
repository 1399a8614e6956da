"""The fused control step: ``nsub`` physics substeps (strut, ``mj_step1``, tendon slider, granular
bed, ``mj_step2``, work bookkeeping) and the end-of-step refresh and settlement in one compiled
call, on the state groups of ``physics.state``.

MuJoCo's own C functions are called from compiled code, so no Python runs between substeps. They
are bound by symbol name (resolved when the library is loaded), so the compiled step is cached
on disk like the other kernels; the model and data are passed by their C pointers (the ``mj``
address group). ``LizardSim._substep_numpy`` is the same computation in NumPy (the reference).
"""
from __future__ import annotations

import glob
import math
import os

import llvmlite.binding as llvm
import mujoco
from numba import njit
from numba import types as nb_types

from terrainrun.physics import kernels as K
from terrainrun.physics import state as S


def _libmujoco_path() -> str:
    here = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco*.dll"):
        found = sorted(glob.glob(os.path.join(here, pattern)))
        if found:
            return found[0]
    raise ImportError(f"libmujoco not found next to {here}")


llvm.load_library_permanently(_libmujoco_path())
_MJ_SIG = nb_types.void(nb_types.intp, nb_types.intp)
_mj_step1 = nb_types.ExternalFunction("mj_step1", _MJ_SIG)
_mj_step2 = nb_types.ExternalFunction("mj_step2", _MJ_SIG)
_mj_kinematics = nb_types.ExternalFunction("mj_kinematics", _MJ_SIG)
_mj_comPos = nb_types.ExternalFunction("mj_comPos", _MJ_SIG)
_mj_comVel = nb_types.ExternalFunction("mj_comVel", _MJ_SIG)
_mj_subtreeVel = nb_types.ExternalFunction("mj_subtreeVel", _MJ_SIG)
_mj_tendon = nb_types.ExternalFunction("mj_tendon", _MJ_SIG)
_mj_energyPos = nb_types.ExternalFunction("mj_energyPos", _MJ_SIG)
_mj_energyVel = nb_types.ExternalFunction("mj_energyVel", _MJ_SIG)
# mj_contactForce(m, d, contact id, mjtNum result[6]): the contact's force in its frame
mj_contact_force = nb_types.ExternalFunction(
    "mj_contactForce", nb_types.void(nb_types.intp, nb_types.intp, nb_types.intc, nb_types.CPointer(nb_types.float64)))


@njit(cache=True)
def refresh_derived(mj):
    """Position- and velocity-derived quantities at the current qpos/qvel, without collision
    detection (as ``LizardSim.refresh_derived``): kinematics, CoM, tendon lengths, energies."""
    m, d = mj[S.MJ_MODEL_PTR], mj[S.MJ_DATA_PTR]
    _mj_kinematics(m, d)
    _mj_comPos(m, d)
    _mj_comVel(m, d)
    _mj_subtreeVel(m, d)
    _mj_tendon(m, d)
    _mj_energyPos(m, d)
    _mj_energyVel(m, d)


@njit(cache=True)
def finish_step(mj, el, eli, tn, tni, led, prm):
    """End of a control step: derived quantities at the final state and the ledger settled
    (``kernels.settle_pending_work``), so that observations and work are exact at this instant."""
    refresh_derived(mj)
    K.settle_pending_work(mj, el, eli, tn, tni, led, prm)


@njit(cache=True)
def _substep(mj, v, el, eli, tn, tni, act, act_dof, led, prm, v0):
    """One physics substep with the strut, the tendon slider, the bed and the work bookkeeping."""
    m, d = mj[S.MJ_MODEL_PTR], mj[S.MJ_DATA_PTR]
    dt = prm[S.P_DT]
    K.strut_substep(v, tn, tni, led, prm, act_dof.shape[0])
    _mj_step1(m, d)
    for j in range(v0.shape[0]):
        v0[j] = v.qvel[j]
    K.tendon_substep(v, tn, tni, led, prm)
    if prm[S.P_GRANULAR] != 0.0:
        K.granular_substep(v, el, eli, prm, led)
    _mj_step2(m, d)
    K.actuator_work(v, act, act_dof, v0, led, dt)
    K.generalized_work(v, v0, led, dt)


@njit(cache=True)
def control_step(mj, nsub, settle, el, eli, tn, tni, act, act_dof, led, prm, v0):
    """Run ``nsub`` substeps exactly as ``LizardSim._substep_numpy``; with ``settle`` then
    ``finish_step``. Returns the number of substeps run: fewer if the state became non-finite
    (NaN propagates, so the rest would be wasted; the settlement is skipped then)."""
    v = K.mj_views(mj)
    for s in range(nsub):
        _substep(mj, v, el, eli, tn, tni, act, act_dof, led, prm, v0)
        for j in range(v.qvel.shape[0]):
            if not math.isfinite(v.qvel[j]):
                return s + 1
    if settle:
        finish_step(mj, el, eli, tn, tni, led, prm)
    return nsub
