"""Muscle actuation (``actuation="muscle"``, v6) and the activation heat: the model's muscle pairs,
the reflex, MuJoCo's activation dynamics and force-velocity curve as ``model.muscles`` states them,
the heat law, the ledger, the force-aware cost and the v6 observation. Expected values are written
from the formulas of the docstrings, not taken from the code under test."""
import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from terrainrun.model import muscles as MU
from terrainrun.model.builder import ACTUATOR_GAINS, JOINT_RANGE, SERVO_TIME_CONSTANT_S
from terrainrun.physics import muscle_heat as MH
from terrainrun.sim import LizardSim, standing_qpos

DT = 5e-4


@pytest.fixture(scope="module")
def sim():
    return LizardSim(terrain="solid", actuation="muscle")


def _muscle(sim, joint="hip_flex", side="R", direction="up"):
    return sim.model.actuator(MU.muscle_name(joint, side, direction)).id


def test_every_muscle_joint_has_a_pair_with_its_range_as_lengths(sim):
    m = sim.model
    assert m.na == 2 * 2 * len(MU.MUSCLE_JOINTS) == 24
    for joint in MU.MUSCLE_JOINTS:
        lo, hi = JOINT_RANGE[joint]
        up, down = _muscle(sim, joint, "L", "up"), _muscle(sim, joint, "L", "down")
        assert m.actuator_dyntype[up] == mujoco.mjtDyn.mjDYN_MUSCLE
        assert m.actuator_gear[up, 0] == -1.0 and m.actuator_gear[down, 0] == 1.0
        np.testing.assert_allclose(m.actuator_lengthrange[up], (-hi, -lo))
        np.testing.assert_allclose(m.actuator_lengthrange[down], (lo, hi))
        np.testing.assert_allclose(m.actuator_dynprm[up, :2], (0.007, 0.012))
        assert m.actuator_gainprm[up, 2] == pytest.approx(ACTUATOR_GAINS[joint][1], rel=1e-5)   # tau_max, N m
    # the ankle and toes keep their swing servos; no servo remains on a muscle joint
    names = [m.actuator(i).name for i in range(m.nu)]
    assert "act_ankle_R" in names and "act_pp_L" in names and "act_hip_flex_R" not in names


def test_the_reflex_sets_the_excitations_of_the_pair(sim):
    """u_up = clip(tau / tau_max, 0, 1), u_down = clip(-tau / tau_max, 0, 1), tau = kp (target - q) - kv qdot."""
    sim.reset_state(standing_qpos(sim), np.zeros(sim.model.nv))
    up, down = _muscle(sim), _muscle(sim, direction="down")
    jnt = sim.model.joint("hip_flex_R")
    q = float(sim.data.qpos[jnt.qposadr[0]])
    sim.actuators["target_rad"][[up, down]] = q + 0.1
    kp = ACTUATOR_GAINS["hip_flex"][0] * MU.REFLEX_GAIN       # the mean animal: mass scale 1
    tau_max = ACTUATOR_GAINS["hip_flex"][1]
    sim.control_step(1)
    assert sim.data.ctrl[up] == pytest.approx(min(kp * 0.1 / tau_max, 1.0), rel=1e-9)   # qvel 0 at the start
    assert sim.data.ctrl[down] == 0.0
    assert sim.actuators[up]["kv_Nms_per_rad"] == pytest.approx(kp * SERVO_TIME_CONSTANT_S)


@pytest.mark.parametrize("gain", [0.5, 3.0])
def test_reflex_gain_scales_the_servos_kp_and_kv(gain):
    sim = LizardSim(terrain="solid", actuation="muscle", reflex_gain=gain)
    for joint in MU.MUSCLE_JOINTS:
        a = sim.actuators[_muscle(sim, joint, "L", "down")]
        assert a["kp_Nm_per_rad"] == pytest.approx(gain * ACTUATOR_GAINS[joint][0], rel=1e-12)
        assert a["kv_Nms_per_rad"] == pytest.approx(gain * ACTUATOR_GAINS[joint][0] * SERVO_TIME_CONSTANT_S, rel=1e-12)


def test_a_reflex_gain_without_muscles_is_refused_naming_both_keys():
    from terrainrun.config import ConfigError
    with pytest.raises(ConfigError, match="key 'reflex_gain' has value 3.*'actuation' 'servo'"):
        gym.make("terrainrun/LizardSolid-v5", reflex_gain=3.0)
    with pytest.raises(ConfigError, match="reflex_gain"):
        gym.make("terrainrun/LizardSolid-v6", reflex_gain=0.0)
    assert gym.make("terrainrun/LizardSolid-v5", reflex_gain=MU.REFLEX_GAIN).unwrapped.sim.actuation == "servo"


def test_activation_follows_mujocos_first_order_dynamics(sim):
    """da/dt = (u - a) / (tau_act (0.5 + 1.5 a)) while rising (MuJoCo's muscle dynamics, Euler)."""
    m, d = sim.model, sim.data
    mujoco.mj_resetData(m, d)
    up = _muscle(sim)
    adr = m.actuator_actadr[up]
    d.ctrl[:] = 0.0
    d.ctrl[up] = 1.0
    a = 0.0
    for _ in range(20):                    # 10 ms
        mujoco.mj_step(m, d)
        a += DT * (1.0 - a) / (0.007 * (0.5 + 1.5 * a))
    assert d.act[adr] == pytest.approx(a, rel=1e-6)
    assert 0.5 < a < 1.0


def test_force_vanishes_at_the_largest_shortening_speed_and_is_tau_max_isometric_at_L0(sim):
    m, d = sim.model, sim.data
    up = _muscle(sim)
    jnt = m.joint("hip_flex_R")
    lo, hi = JOINT_RANGE["hip_flex"]
    L0 = (hi - lo) / 0.3                    # rad (the range over 0.75-1.05 L0)
    for qdot, fv in ((0.0, 1.0), (MU.MAX_SHORTENING_SPEED_L0_PER_S * L0, 0.0),
                     (0.5 * MU.MAX_SHORTENING_SPEED_L0_PER_S * L0, 0.25)):
        mujoco.mj_resetData(m, d)
        # length -q at L0: L = 0.75 + (-q - (-hi)) / L0 = 1  ->  q = hi - 0.25 L0
        d.qpos[jnt.qposadr[0]] = hi - 0.25 * L0
        d.qvel[jnt.dofadr[0]] = qdot          # q grows: the "up" muscle shortens
        d.act[m.actuator_actadr[up]] = 1.0
        mujoco.mj_forward(m, d)
        torque = m.actuator_gear[up, 0] * d.actuator_force[up]
        assert torque == pytest.approx(ACTUATOR_GAINS["hip_flex"][1] * fv, rel=1e-6, abs=1e-12)


def test_activation_heat_law():
    """h m a^0.6 dt, a clipped to [0, 1] (Umberger et al. 2003 with h = 153 W/kg)."""
    assert MH.activation_heat_J(2e-4, 0.5, 1e-3, 153.0) == pytest.approx(153.0 * 2e-4 * 0.5 ** 0.6 * 1e-3)
    assert MH.activation_heat_J(2e-4, 0.0, 1e-3, 153.0) == 0.0
    assert MH.activation_heat_J(2e-4, 3.0, 1e-3, 153.0) == pytest.approx(153.0 * 2e-4 * 1e-3)
    assert MH.activation_heat_J(2e-4, -1.0, 1e-3, 153.0) == 0.0


def test_muscle_mass_is_the_volume_for_tau_max_over_its_fibres():
    lo, hi = JOINT_RANGE["knee"]
    L0 = (hi - lo) / 0.3
    assert MU.fibre_length_rad((lo, hi)) == pytest.approx(L0)
    assert MU.muscle_mass_kg(0.008, L0) == pytest.approx(1060.0 * 0.008 * L0 / 2.5e5)


def test_the_ledger_charges_each_muscle_its_heat_at_its_activation(sim):
    sim.reset_state(standing_qpos(sim), np.zeros(sim.model.nv))
    m = sim.model
    rng = np.random.default_rng(1)
    sim.actuators["target_rad"] += rng.uniform(-0.3, 0.3, m.nu) * sim.actuators["reflex"]
    want = np.zeros(m.nu)
    mass = sim.actuators["mass_kg"]
    for _ in range(40):
        sim.control_step(1)
        for i in range(m.nu):
            adr = m.actuator_actadr[i]
            a = sim.data.act[adr] if adr >= 0 else abs(sim.data.actuator_force[i]) / sim.actuators[i]["force_max_Nm"]
            want[i] += 153.0 * mass[i] * min(max(a, 0.0), 1.0) ** 0.6 * DT
    got = sim.ledger[0]["activation_heat_J"][:m.nu]
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-18)
    assert got[sim.actuators["reflex"]].sum() > 0.0


@pytest.mark.parametrize("env_id", ["terrainrun/LizardSolid-v6", "terrainrun/LizardGranular-v6"])
def test_v6_observation_holds_the_activations_and_the_reward_charges_the_heat(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=3)
    lizard = env.unwrapped
    assert env.observation_space.shape == (91,) and obs.shape == (91,)
    rng = np.random.default_rng(3)
    for _ in range(5):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
    np.testing.assert_array_equal(obs[67:], lizard.data.act)
    total = info["metabolic_energy_J"] + info["activation_heat_J"]
    assert info["metabolic_energy_force_aware_J"] == pytest.approx(total, rel=1e-12)
    assert info["activation_heat_J"] > 0.0
    # the efficiency reward's work term with the force-aware power (envs.rewards)
    v = info["x_velocity"] / 1.1
    p = info["metabolic_energy_force_aware_J"] / lizard.dt / (lizard.weight_N * 1.1)
    want = v / (1 + p / 4.5) - v if v >= 0 else v * (1 + p / 4.5) - v
    assert info["reward_work"] == pytest.approx(want, rel=1e-9, abs=1e-15)
    assert sum(info[k] for k in info if k.startswith("reward_")) == pytest.approx(r, rel=1e-12, abs=1e-15)
    env.close()


def test_bad_actuation_is_refused_naming_the_key():
    from terrainrun.config import ConfigError
    with pytest.raises(ConfigError, match="actuation.*'servo', 'muscle'"):
        gym.make("terrainrun/LizardSolid-v6", actuation="hill")


def test_a_servo_model_is_unchanged_by_the_muscle_option():
    """actuation="servo" builds v5's actuators (names, gains) and no activation states."""
    m = LizardSim(terrain="solid").model
    assert m.na == 0 and m.nu == 18
    assert math.isclose(m.actuator_gainprm[m.actuator("act_hip_flex_R").id, 0], ACTUATOR_GAINS["hip_flex"][0],
                        rel_tol=1e-6)


@pytest.mark.parametrize("env_id", ["terrainrun/LizardSolid-v6", "terrainrun/LizardGranular-v6"])
def test_v6_joints_stay_within_their_ranges_under_bang_bang_actions(env_id):
    """Every hinge, sampled at every substep, within 0.05 rad of its range (the stiff limits'
    design bound, tests/test_foot.py) under full actions of random sign, new every 1, 2 or 5
    control steps (in a diagnostic run v5's ankle went up to 0.2 rad past its limit on the bed under such actions)."""
    env = gym.make(env_id, max_episode_steps=None, flip_cos_threshold=-1.0)
    lizard = env.unwrapped
    m, d = lizard.model, lizard.data
    hinges = np.array([j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE])
    adr, (lo, hi) = m.jnt_qposadr[hinges], m.jnt_range[hinges].T
    over = np.zeros(len(hinges))
    lizard.substep_hook = lambda _: np.maximum(over, np.maximum(lo - d.qpos[adr], d.qpos[adr] - hi), out=over)
    for seed, every in ((1, 1), (2, 2), (3, 5)):
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        for i in range(150):
            if i % every == 0:
                a = rng.choice([-1.0, 1.0], env.action_space.shape)
            if env.step(a)[2]:
                env.reset(seed=seed + 100 + i)
    worst = int(np.argmax(over))
    assert over[worst] < 0.05, (m.joint(int(hinges[worst])).name, over[worst])


def test_the_report_books_each_muscle_to_its_joint():
    from terrainrun.analysis.energetics import actuator_joint
    assert [actuator_joint(n) for n in ("act_knee_R", "mus_hip_add_up_R", "mus_shoulder_flex_down_L", "act_pp_L")] \
        == ["knee", "hip_add", "shoulder_flex", "pp"]
