"""The compiled kernels reproduce the pure NumPy reference implementation (to 1e-9)."""
import numpy as np
import pytest

from terrainrun.sim import LizardSim, standing_qpos

# floats through SIMD, BLAS and libm: .ci/run runs these again with numpy's CPU dispatch reduced
pytestmark = pytest.mark.numerics

TERRAINS = ["solid", "granular", "transition", "granular_rft"]


def _sim(terrain, backend):
    from terrainrun.sim import GranularParams
    if terrain == "granular_rft":     # the RFT vertical law (granular_model="rft")
        return LizardSim(terrain="granular", backend=backend, granular=GranularParams(model="rft"))
    # transition at x = 0: fore feet over the bed, hind feet on the board (both laws at once)
    return LizardSim(terrain=terrain, backend=backend, transition_x_m=0.0)


def _pair(terrain):
    sims = [_sim(terrain, b) for b in ("numpy", "numba")]
    q0 = standing_qpos(sims[0])
    v0 = np.zeros(sims[0].model.nv)
    v0[0] = 0.4
    for s in sims:
        s.reset_state(q0, v0)
    return sims


def _drive(sims, steps, seed=0):
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0, 2 * np.pi, sims[0].model.nu)
    lo, hi = sims[0].model.actuator_ctrlrange.T
    for k in range(steps):
        ctrl = 0.5 * (lo + hi) + 0.35 * (hi - lo) * np.sin(2 * np.pi * 7.0 * k * 5e-4 + phases)
        strut = 0.3 * np.sin(2 * np.pi * 5.0 * k * 5e-4 + phases[:2]) - 0.2   # rad, moving struts
        for s in sims:
            s.data.ctrl[:] = ctrl
            s.set_strut_command(strut)
            s.substep()


@pytest.mark.parametrize("terrain", TERRAINS)
def test_one_substep_from_many_states_matches_reference(terrain):
    """From identical states, one substep gives the same forces, state and work to 1e-9."""
    a, b = _pair(terrain)
    _drive([a], 400)
    bed_pushed = False
    for k in range(40):
        _drive([a], 10, seed=k)
        # copy a's full state (incl. the law's memories) into b, then step both once
        b.data.qpos[:], b.data.qvel[:], b.data.ctrl[:] = a.data.qpos, a.data.qvel, a.data.ctrl
        b.data.qacc_warmstart[:] = a.data.qacc_warmstart
        b.data.time = a.data.time
        b.frontier, b.anchor, b.coef_z = a.frontier.copy(), a.anchor.copy(), a.coef_z.copy()
        b.slider_anchor, b._prev_f_loss, b._prev_e_el = (a.slider_anchor.copy(), a._prev_f_loss.copy(),
                                                          a._prev_e_el.copy())
        b._pend_el_force = a._pend_el_force.copy()
        b.strut_slack_m, b.strut_target_m = a.strut_slack_m.copy(), a.strut_target_m.copy()
        b.model.tendon_lengthspring[:] = a.model.tendon_lengthspring
        la0, lb0 = a.ledger.snapshot(), b.ledger.snapshot()
        a.substep()
        b.substep()
        np.testing.assert_allclose(b.data.qpos, a.data.qpos, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.data.qvel, a.data.qvel, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(b.data.qfrc_applied, a.data.qfrc_applied, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(b.data.xfrc_applied, a.data.xfrc_applied, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(b.el_force, a.el_force, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(b.frontier, a.frontier, rtol=0, atol=1e-15)
        np.testing.assert_allclose(b.coef_z, a.coef_z, rtol=1e-9, atol=1e-15)
        bed_pushed |= bool(np.any(a.el_force[:, 2] > 0))
        la, lb = a.ledger.snapshot(), b.ledger.snapshot()
        for key in la:
            np.testing.assert_allclose(np.asarray(lb[key]) - np.asarray(lb0[key]),
                                       np.asarray(la[key]) - np.asarray(la0[key]),
                                       rtol=1e-9, atol=1e-15, err_msg=key)
    if terrain != "solid":
        assert a.ledger.substrate_J < 0 and bed_pushed


@pytest.mark.parametrize("terrain", TERRAINS)
def test_short_trajectories_agree(terrain):
    a, b = _pair(terrain)
    _drive([a, b], 300)



@pytest.mark.parametrize("terrain", TERRAINS)
def test_fused_control_step_equals_substeps(terrain):
    """The one-call control step (MuJoCo called from compiled code) is the same computation."""
    a, b = (_sim(terrain, "numba") for _ in range(2))
    q0 = standing_qpos(a)
    for s in (a, b):
        s.reset_state(q0, np.zeros(a.model.nv))
    rng = np.random.default_rng(1)
    lo, hi = a.model.actuator_ctrlrange.T
    for _ in range(30):
        ctrl = rng.uniform(lo, hi) * 0.5
        a.data.ctrl[:] = b.data.ctrl[:] = ctrl
        for _ in range(7):
            a.substep()
        assert b.control_step(7) == 7
    np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
    for key, val in a.ledger.snapshot().items():
        np.testing.assert_array_equal(b.ledger.snapshot()[key], val, err_msg=key)
    np.testing.assert_array_equal(a.el_force, b.el_force)


@pytest.mark.parametrize("env_id", ["terrainrun/LizardSolid-v5", "terrainrun/LizardGranular-v5"])
def test_env_fused_path_equals_python_path(env_id):
    """The env's one-call step (with in-kernel refresh and settle) gives the same observations,
    rewards and info as the per-substep Python path (taken when a substep hook is installed)."""
    import gymnasium as gym

    envs = [gym.make(env_id).unwrapped for _ in range(2)]
    envs[1].substep_hook = lambda env: None
    rng = np.random.default_rng(3)
    for e in envs:
        e.reset(seed=4)
    for _ in range(40):
        a = rng.uniform(-1, 1, envs[0].action_space.shape)
        out = [e.step(a) for e in envs]
        np.testing.assert_allclose(out[0][0], out[1][0], rtol=1e-10, atol=1e-12)
        assert out[0][1] == pytest.approx(out[1][1], rel=1e-10, abs=1e-12)
        for key in ("work_muscle_positive_J", "work_substrate_J", "work_tendon_elastic_J", "work_tendon_loss_J",
                    "mechanical_energy_J", "x_velocity"):
            np.testing.assert_allclose(out[0][4][key], out[1][4][key], rtol=1e-9, atol=1e-14, err_msg=key)
        if out[0][2]:
            break
