"""The compiled laws and step agree with an independent NumPy implementation (tests/reference_physics.py)
from identical states, to 1e-9 relative (the operations run in another order, so not bitwise)."""
import numpy as np
import pytest
import reference_physics as REF

from terrainrun.physics import granular as G
from terrainrun.physics import tendon as T
from terrainrun.physics.state import ledger_snapshot
from terrainrun.sim import LizardSim, standing_qpos

# floats through SIMD, BLAS and libm: .ci/run runs these again with numpy's CPU dispatch reduced
pytestmark = pytest.mark.numerics

TERRAINS = ["solid", "granular", "transition", "granular_rft", "granular_muscle"]
RTOL = 1e-9       # relative tolerance of every comparison with the reference


def _sim(terrain):
    if terrain == "granular_rft":     # the RFT vertical law (granular_model="rft")
        return LizardSim(terrain="granular", granular_model="rft")
    if terrain == "granular_muscle":  # the muscles (actuation="muscle", v6): reflexes, activations, gears, heat
        return LizardSim(terrain="granular", actuation="muscle")
    # transition at x = 0: fore feet over the bed, hind feet on the board (both laws at once)
    return LizardSim(terrain=terrain, transition_x_m=0.0)


def _pair(terrain):
    sims = [_sim(terrain) for _ in range(2)]
    q0 = standing_qpos(sims[0])
    v0 = np.zeros(sims[0].model.nv)
    v0[0] = 0.4
    for s in sims:
        s.reset_state(q0, v0)
    return sims


def _drive(sim, steps, seed=0, step=None):
    """Sinusoidal servo and strut commands, ``steps`` substeps (``step``: the reference's, else the sim's)."""
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0, 2 * np.pi, sim.model.nu)
    lo, hi = sim.model.actuator_ctrlrange.T
    for k in range(steps):
        sim.data.ctrl[:] = 0.5 * (lo + hi) + 0.35 * (hi - lo) * np.sin(2 * np.pi * 7.0 * k * 5e-4 + phases)
        # a muscle's reflex target (its joint's range; the reflex sets its ctrl), rad
        sim.actuators["target_rad"] = 0.7 * np.sin(2 * np.pi * 7.0 * k * 5e-4 + phases)
        sim.set_strut_command(0.3 * np.sin(2 * np.pi * 5.0 * k * 5e-4 + phases[:2]) - 0.2)   # rad, moving struts
        (step or LizardSim.substep)(sim)


def _copy_state(a, b):
    """b takes a's full state, the laws' memories included."""
    b.data.qpos[:], b.data.qvel[:], b.data.ctrl[:] = a.data.qpos, a.data.qvel, a.data.ctrl
    b.data.act[:] = a.data.act
    b.data.qacc_warmstart[:] = a.data.qacc_warmstart
    b.data.time = a.data.time
    for name in ("elements", "tendons", "actuators", "ledger"):
        getattr(b, name)[...] = getattr(a, name)
    b.model.tendon_lengthspring[:] = a.model.tendon_lengthspring
    b.model.actuator_gainprm[:], b.model.actuator_biasprm[:] = a.model.actuator_gainprm, a.model.actuator_biasprm


def _assert_ledgers_close(got, want, atol=1e-15):
    for key, val in ledger_snapshot(want).items():
        np.testing.assert_allclose(ledger_snapshot(got)[key], val, rtol=RTOL, atol=atol, err_msg=key)


@pytest.mark.parametrize("terrain", TERRAINS)
def test_one_substep_from_many_states_matches_reference(terrain):
    """From identical states, one substep gives the same forces, state and work."""
    a, b = _pair(terrain)
    _drive(a, 400, step=REF.substep)
    bed_pushed = False
    for k in range(40):
        _drive(a, 10, seed=k, step=REF.substep)
        _copy_state(a, b)
        REF.substep(a)
        b.substep()
        np.testing.assert_allclose(b.data.qpos, a.data.qpos, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.data.qvel, a.data.qvel, rtol=RTOL, atol=1e-9)
        np.testing.assert_allclose(b.data.qfrc_applied, a.data.qfrc_applied, rtol=RTOL, atol=1e-15)
        np.testing.assert_allclose(b.data.xfrc_applied, a.data.xfrc_applied, rtol=RTOL, atol=1e-15)
        for field in ("force_N", "frontier_m", "coef_z", "anchor_m", "world_pos_m"):
            np.testing.assert_allclose(b.elements[field], a.elements[field], rtol=RTOL, atol=1e-15, err_msg=field)
        for field in ("slack_m", "slider_anchor_m", "prev_slider_force_N", "prev_elastic_energy_J"):
            np.testing.assert_allclose(b.tendons[field], a.tendons[field], rtol=RTOL, atol=1e-18, err_msg=field)
        bed_pushed |= bool(np.any(a.elements["force_N"][:, 2] > 0))
        _assert_ledgers_close(b.ledger, a.ledger)
    if terrain != "solid":
        assert a.ledger[0]["substrate_J"] < 0 and bed_pushed


@pytest.mark.parametrize("terrain", TERRAINS)
def test_short_trajectories_agree(terrain):
    """300 substeps from the same start: the compiled and the reference trajectories stay within 1e-8."""
    a, b = _pair(terrain)
    _drive(a, 300, step=REF.substep)
    _drive(b, 300)
    scale = np.abs(a.data.qvel).max()
    np.testing.assert_allclose(b.data.qpos, a.data.qpos, rtol=0, atol=1e-8)
    np.testing.assert_allclose(b.data.qvel, a.data.qvel, rtol=0, atol=1e-8 * scale)


@pytest.mark.parametrize("terrain", ["solid", "granular", "transition"])
def test_settlement_matches_reference(terrain):
    a, b = _pair(terrain)
    _drive(a, 200, step=REF.substep)
    _copy_state(a, b)
    for s in (a, b):
        s.refresh_derived()
    assert np.any(a.tendons["prev_slider_force_N"] != 0) or terrain == "solid"
    if terrain != "solid":
        assert np.any(a.elements["pending_force_N"] != 0)          # there is pending bed work to book
    before = a.ledger.copy()
    REF.settle(a)
    b.settle()                                                     # kernels.settle_pending_work
    assert a.ledger.tobytes() != before.tobytes()
    _assert_ledgers_close(b.ledger, a.ledger, atol=1e-18)
    np.testing.assert_array_equal(b.elements["pending_force_N"], 0.0)
    np.testing.assert_allclose(b.tendons["prev_elastic_energy_J"], a.tendons["prev_elastic_energy_J"], rtol=1e-12)
    np.testing.assert_allclose(b.elements["world_pos_m"], a.elements["world_pos_m"], rtol=0, atol=1e-15)
    again = b.ledger.copy()
    b.settle()                                                     # idempotent until the next substep
    assert b.ledger.tobytes() == again.tobytes()


def test_state_records_are_the_memory_the_kernels_use():
    sim = LizardSim(terrain="granular")
    sim.reset_state(standing_qpos(sim), np.zeros(sim.model.nv))
    tn = sim.tendons
    tn[0]["target_slack_m"] = tn[0]["slack_m"] - 1e-4       # an in-place write reaches the kernel
    s0 = float(tn[0]["slack_m"])
    sim.substep()
    assert tn[0]["slack_m"] < s0
    x = float(sim.tendon_stretch_m()[0])
    assert x > 0
    sim.params[0]["tendon_spring_N_per_m"] *= 2.0             # a rig changing a constant
    assert sim.tendon_energy_J()[0] == pytest.approx(sim.params[0]["tendon_spring_N_per_m"] * x * x / 2, rel=1e-12)


@pytest.mark.parametrize("model", G.GRANULAR_MODELS)
@pytest.mark.parametrize("horizontal", [True, False])
def test_bed_law_matches_reference_on_random_elements(model, horizontal):
    """The compiled law (``granular_forces``) and the reference's, on random element states and memories."""
    rng = np.random.default_rng([G.GRANULAR_MODELS.index(model), int(horizontal)])
    n = 400
    pos = rng.uniform([-0.02, -0.02, -0.03], [0.02, 0.02, 0.005], (n, 3))
    nrm = rng.normal(size=(n, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    vel = rng.normal(scale=0.3, size=(n, 3))
    vel[::7, :2] = 0.0                                        # no horizontal velocity: e_r from the normal
    area = rng.uniform(1e-6, 1e-4, n)
    frontier = np.where(rng.random(n) < 0.5, rng.uniform(0, 0.03, n), 0.0)
    anchor = np.where(rng.random((n, 1)) < 0.5, pos[:, :2] + rng.normal(scale=1e-3, size=(n, 2)), np.nan)
    coef = rng.uniform(0, 1, n)
    kw = dict(surface_z_m=0.0, bed_x_range_m=(-0.01, np.inf), horizontal=horizontal, model=model, coef_z=coef)
    got = G.granular_forces(pos, nrm, vel, area, 3.5e5, frontier, anchor, **kw)
    want = REF.granular_forces(pos, nrm, vel, area, 3.5e5, frontier, anchor, **kw)
    assert np.count_nonzero(want[0][:, 2]) > n // 4            # many elements in the bed
    for g, w in zip(got, want):
        np.testing.assert_allclose(g, w, rtol=RTOL, atol=1e-18)


def test_tendon_laws_match_reference_on_random_inputs():
    rng = np.random.default_rng(0)
    x, anchor = rng.uniform(-1e-3, 1e-3, 200), rng.uniform(-1e-3, 1e-3, 200)
    for g, w in zip(T.slider_force_N(x, anchor, 4400.0, 0.3, 8.0), REF.slider_force_N(x, anchor, 4400.0, 0.3, 8.0)):
        np.testing.assert_allclose(g, w, rtol=RTOL, atol=1e-18)
    np.testing.assert_allclose(T.tendon_elastic_energy_J(x, 4400.0), REF.tendon_elastic_energy_J(x, 4400.0),
                               rtol=RTOL, atol=0)
    L, s0, target, f = (rng.uniform(-1e-3, 1e-3, 200) for _ in range(4))
    for i in range(200):
        got = T.strut_slack_step(L[i], s0[i], target[i], 0.1, 4400.0, f[i], 0.5, 2e-5)
        want = REF.strut_slack_step(L[i], s0[i], target[i], 0.1, 4400.0, f[i], 0.5, 2e-5)
        np.testing.assert_allclose(got, want, rtol=RTOL, atol=1e-18)


@pytest.mark.parametrize("terrain", TERRAINS)
def test_fused_control_step_equals_substeps(terrain):
    """The one-call control step (MuJoCo called from compiled code) is the same computation."""
    a, b = (_sim(terrain) for _ in range(2))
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
    assert a.ledger.tobytes() == b.ledger.tobytes()
    np.testing.assert_array_equal(a.elements["force_N"], b.elements["force_N"])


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
