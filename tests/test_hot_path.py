"""The compiled hot path: state groups, one settlement, the step's outputs, and its speed shape.

Every compiled kernel is checked against its pure NumPy reference from identical states (the
substep laws in tests/test_kernels.py; here the settlement, the gait and the step outputs).
"""
import numpy as np
import pytest

from terrainrun.sim import GranularParams, LizardSim, standing_qpos


def _driven_pair(terrain: str, steps: int = 200):
    """A numpy-backend sim and a numba-backend copy of its exact state, mid-motion."""
    kw = {"granular": GranularParams()} if terrain != "solid" else {}
    a = LizardSim(terrain=terrain, backend="numpy", transition_x_m=0.0, **kw)
    b = LizardSim(terrain=terrain, backend="numba", transition_x_m=0.0, **kw)
    v0 = np.zeros(a.model.nv)
    v0[0] = 0.4
    a.reset_state(standing_qpos(a), v0)
    lo, hi = a.model.actuator_ctrlrange.T
    rng = np.random.default_rng(5)
    for _ in range(steps):
        a.data.ctrl[:] = rng.uniform(lo, hi)
        a.set_strut_command(rng.uniform(-0.5, 0.3, 2))
        a.substep()
    b.reset_state(a.data.qpos, a.data.qvel)
    for name in ("elements", "tendons", "actuators"):
        getattr(b, name)[:] = getattr(a, name)
    b.ledger.flat[:] = a.ledger.flat
    b.model.tendon_lengthspring[:] = a.model.tendon_lengthspring
    b.data.qpos[:], b.data.qvel[:] = a.data.qpos, a.data.qvel
    for s in (a, b):
        s.refresh_derived()
    return a, b


@pytest.mark.parametrize("terrain", ["solid", "granular", "transition"])
def test_compiled_settlement_equals_the_numpy_reference(terrain):
    a, b = _driven_pair(terrain)
    assert np.any(a._prev_f_loss != 0) or terrain == "solid"
    if terrain != "solid":
        assert np.any(a._pend_el_force != 0)          # there is pending bed work to book
    before = a.ledger.flat.copy()
    a.settle()                                        # NumPy reference
    b.settle()                                        # kernels.settle_pending_work
    assert not np.array_equal(a.ledger.flat, before)
    np.testing.assert_allclose(b.ledger.flat, a.ledger.flat, rtol=1e-12, atol=1e-18)
    np.testing.assert_array_equal(b._pend_el_force, 0.0)
    np.testing.assert_array_equal(a._pend_el_force, 0.0)
    np.testing.assert_allclose(b._prev_e_el, a._prev_e_el, rtol=1e-12, atol=0)
    np.testing.assert_allclose(b.el_world_pos, a.el_world_pos, rtol=0, atol=1e-15)
    again = b.ledger.flat.copy()
    b.settle()                                        # idempotent until the next substep
    np.testing.assert_array_equal(b.ledger.flat, again)


def test_state_views_are_the_groups_the_kernels_use():
    sim = LizardSim(terrain="granular")
    sim.reset_state(standing_qpos(sim), np.zeros(sim.model.nv))
    sim.strut_target_m[0] = sim.strut_slack_m[0] - 1e-4      # an in-place write reaches the kernel
    s0 = float(sim.strut_slack_m[0])
    sim.substep()
    assert sim.strut_slack_m[0] < s0
    sim.k_tendon = 2.0 * sim.k_tendon                          # a rig changing a constant
    from terrainrun.physics.state import P_K_TENDON
    assert sim.params[P_K_TENDON] == sim.k_tendon
    with pytest.raises(ValueError):
        sim.frontier = np.zeros(3)                             # wrong shape: refused, not rebound
