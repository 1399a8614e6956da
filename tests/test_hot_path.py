"""The compiled hot path: state groups, one settlement, the step's outputs, Python's share of a step.

Every compiled kernel is checked against its pure NumPy reference from identical states (the
substep laws in tests/test_kernels.py; here the settlement, the gait and the step outputs).
"""
import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from terrainrun.envs import imitation as IM
from terrainrun.envs import rewards as R
from terrainrun.envs import step_kernels as SK
from terrainrun.model import constants as C
from terrainrun.sim import GranularParams, LizardSim, standing_qpos

# floats through SIMD, BLAS and libm: .ci/run runs these again with numpy's CPU dispatch reduced
pytestmark = pytest.mark.numerics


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


# ---------------------------------------------------------------- the env's compiled step




@pytest.mark.parametrize("gait", ["handset", "animal_refined", "solid", "granular_diagonal"])
def test_compiled_gait_equals_cpg(gait):
    env = gym.make("terrainrun/LizardSolid-v5", cpg_gait=gait).unwrapped
    b, ref = env._buf, env._reference_gait
    out = np.empty(len(C.COMMANDS))
    for phase in np.linspace(-7.0, 13.0, 301):
        b.ctl[SK.C_PHASE] = phase
        SK.gait_reference(b.ctl, b.cmd, b.idx, b.offsets, out)
        # NumPy's einsum order depends on the machine's SIMD width: equal to rounding, not bitwise
        np.testing.assert_allclose(out, ref(phase, env.cpg_duty_factor), rtol=0, atol=1e-15)


def _reference_terms(env, info, a, up_z, ax, ay):
    """The reward terms from rewards.py's functions (the reference) and the step's info."""
    w, vx, vy = env.w, info["x_velocity"], info["y_velocity"]
    fwd = (R.reward_target_speed(vx, w["forward"], env.target_speed) if env.reward_mode == "target_speed"
           else R.reward_forward(vx, w["forward"]))
    cost = info["metabolic_energy_J"] if env.muscle_cost == "metabolic" else info["work_muscle_positive_J"]
    if env.reward_mode == "efficiency":
        work = R.cost_muscle_work_efficiency(fwd, R.muscle_power_ratio(cost, env.dt, info["mass_kg"]),
                                             env.work_baseline_cot)
    else:
        work = R.cost_muscle_work(cost, env.dt, info["mass_kg"], w["work"])
    flipped = up_z < env.flip_cos_threshold
    return [fwd, work, R.cost_lateral(vy, w["lateral"]), R.cost_action(float(a @ a), w["action"]),
            R.reward_alive(w["alive"]), -w["fall"] if flipped else 0.0, -w["upright"] * (1.0 - up_z),
            R.cost_heading(ax, ay, w["heading"]), _reference_imitation(env)]


def _reference_imitation(env):
    """The imitation term from MuJoCo's site positions and ``imitation.marker_error_m2``."""
    d, trunk = env.data, env.sim.trunk_id
    sites = IM.marker_site_ids(env.model)
    markers = (d.site_xpos[sites] - d.xpos[trunk]) @ d.xmat[trunk].reshape(3, 3)
    table = env._buf.imitation[1:]
    return R.reward_imitation(IM.marker_error_m2(table, env.phase, markers), len(sites), env.w["imitation"],
                              env.imitation_length_scale_m)


@pytest.mark.parametrize("mode", R.REWARD_MODES)
@pytest.mark.parametrize("muscle_cost", R.MUSCLE_COSTS)
def test_compiled_reward_terms_equal_rewards_py(mode, muscle_cost):
    env = gym.make("terrainrun/LizardGranular-v5", reward_mode=mode, muscle_cost=muscle_cost,
                   action_cost_weight=0.01, alive_reward=0.1, upright_cost_weight=0.5, heading_cost_weight=0.5,
                   lateral_cost_weight=0.3, fall_penalty=2.0, imitation_weight=0.7).unwrapped
    env.reset(seed=1)
    rng = np.random.default_rng(2)
    for _ in range(30):
        a = rng.uniform(-1.5, 1.5, env.action_space.shape)
        _, r, term, _, info = env.step(a)
        m = env.data.xmat[env.sim.trunk_id]
        expected = _reference_terms(env, info, np.clip(a, -1, 1), m[8], m[0], m[3])
        got = [info[k] for k in ("reward_forward", "reward_work", "reward_lateral", "reward_action",
                                 "reward_alive", "reward_fall", "reward_upright", "reward_heading",
                                 "reward_imitation")]
        np.testing.assert_allclose(got, expected, rtol=1e-14, atol=1e-17)
        assert r == sum(got)
        if term:
            break


def _reference_foot_force_vectors(env):
    """(4, 3) ground-force vectors (N, world) on hind R, L and fore R, L: the bed's element forces
    plus every rigid contact's 6D force turned into the world frame, signed onto the foot."""
    sim, d = env.sim, env.data
    F = np.zeros((4, 3))
    if sim.is_granular:
        f = sim.el_force
        for s in (0, 1):
            F[s] += f[sim.el_hind_side == s].sum(0)
            F[2 + s] += f[sim.el_fore_side == s].sum(0)
    if sim.terrain != "granular":
        foot = np.where(sim._geom_fore_side >= 0, 2 + sim._geom_fore_side, sim._geom_hind_side)
        f6 = np.zeros(6)
        for i in range(d.ncon):
            g1, g2 = d.contact.geom[i]
            k, sign = (foot[g2], 1.0) if foot[g2] >= 0 else (foot[g1], -1.0)
            if k < 0:
                continue
            mujoco.mj_contactForce(sim.model, d, i, f6)
            F[k] += sign * d.contact.frame[i].reshape(3, 3).T @ f6[:3]
    return F


def _assert_obs(obs, ref):
    """v4's entries to the last bits; the force vectors' sums run in another order than NumPy's."""
    np.testing.assert_allclose(obs[:55], ref[:55], rtol=1e-15, atol=1e-18)
    np.testing.assert_allclose(obs[55:], ref[55:], rtol=1e-13, atol=1e-15)


def _reference_obs(env):
    """The observation from LizardEnv's docstring, with NumPy on the MuJoCo data."""
    sim, d = env.sim, env.data
    m = sim.model
    hinge = [j for j in range(m.njnt) if m.jnt_type[j] == 3]      # mjJNT_HINGE
    depth = sim.granular.surface_z_m - sim.el_world_pos[:, 2]
    deepest = [depth[sim.el_hind_side == s].max() for s in (0, 1)]
    fore_deepest = [depth[sim.el_fore_side == s].max() for s in (0, 1)]
    w, x, y, z = d.qpos[3:7]
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    F = _reference_foot_force_vectors(env) / env._weight_N
    heading = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    horizontal = (F[:, :2] @ heading.T).ravel()
    return np.concatenate([d.qpos[2:7], d.qpos[m.jnt_qposadr[hinge]], d.qvel[0:6], d.qvel[m.jnt_dofadr[hinge]],
                           np.maximum(sim.tendon_stretch_m(), 0.0), sim.hind_foot_forces_N() / env._weight_N,
                           deepest, [math.sin(env.phase), math.cos(env.phase)], horizontal, F[2:, 2], fore_deepest])


@pytest.mark.parametrize("env_id", ["terrainrun/LizardSolid-v5", "terrainrun/LizardGranular-v5",
                                    "terrainrun/LizardTransition-v5"])
def test_compiled_observation_and_info_equal_the_numpy_reference(env_id):
    env = gym.make(env_id, transition_distance_m=0.02).unwrapped if "Transition" in env_id else \
        gym.make(env_id).unwrapped
    obs, info = env.reset(seed=0)
    _assert_obs(obs, _reference_obs(env))
    rng = np.random.default_rng(0)
    loaded_seen = fore_seen = False
    for _ in range(60):
        obs, _, term, _, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        _assert_obs(obs, _reference_obs(env))
        np.testing.assert_allclose(info["foot_force_vector_N"], _reference_foot_force_vectors(env),
                                   rtol=1e-13, atol=1e-15)
        sim, d = env.sim, env.data
        com = d.subtree_com[sim.trunk_id]
        np.testing.assert_array_equal(info["com_position_m"], com)
        v = d.subtree_linvel[sim.trunk_id]
        assert info["com_kinetic_energy_J"] == pytest.approx(0.5 * info["mass_kg"] * v @ v, rel=1e-14)
        assert info["com_potential_energy_J"] == pytest.approx(info["mass_kg"] * 9.81 * com[2], rel=1e-14)
        np.testing.assert_allclose(info["tendon_elastic_energy_J"], sim.tendon_energy_J(), rtol=1e-14)
        np.testing.assert_allclose(info["hind_foot_force_N"], sim.hind_foot_forces_N(), rtol=1e-14)
        loaded_seen |= bool(np.any(info["hind_foot_force_N"] > 0))
        fore_seen |= bool(np.any(np.abs(obs[59:65]) > 0))          # fore horizontal and vertical
        assert info["work_muscle_positive_J"] == pytest.approx(info["work_muscle_positive_per_actuator_J"].sum(),
                                                               rel=1e-14, abs=1e-20)
        if term:
            break
    assert loaded_seen and fore_seen                  # the feet carried load: the force paths ran


@pytest.mark.parametrize("n", [1, 5, 8, 13, 20, 40])
def test_numpy_order_sum(n):
    x = np.random.default_rng(n).normal(size=n) * 1e-3
    assert SK._np_sum(x) == pytest.approx(x.sum(), rel=1e-15, abs=0)


@pytest.mark.parametrize("env_id", ["terrainrun/LizardSolid-v5", "terrainrun/LizardGranular-v5"])
def test_a_step_is_a_few_python_calls(env_id):
    """Python does only Gymnasium's bookkeeping per step: the command, the physics and the outputs
    are three compiled calls (the earlier step made ~100 Python calls; this counts them, so it
    does not depend on the machine's speed)."""
    import sys

    env = gym.make(env_id)
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    for _ in range(3):      # past Gymnasium's passive checks of the first steps
        env.step(a)
    calls = []

    def count(frame, event, arg):
        if event == "call":
            calls.append(frame.f_code.co_name)

    sys.setprofile(count)
    try:
        env.step(a)
    finally:
        sys.setprofile(None)
    assert {"command", "begin_step", "control_step", "finish"} <= set(calls)
    assert len(calls) <= 30, " ".join(calls)
