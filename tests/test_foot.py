"""The v1 strut-spring foot: load path, collapse modes, joint limits, swing servos.

Experiments whose outcome the mechanics decide: the foot is loaded and what it does is
measured; nothing is compared with a value the code computes from the same formula.
"""
import gymnasium as gym
import mujoco
import numpy as np
import pytest

from terrainrun.model import builder as B
from terrainrun.model import constants as C
from terrainrun.sim import LizardSim, standing_qpos
from terrainrun.validation.stance_foot import StanceFootRig, run_stance_foot

# floats through SIMD, BLAS and libm: .ci/run runs these again with numpy's CPU dispatch reduced
pytestmark = pytest.mark.numerics

BODY_WEIGHT_N = 0.011 * 9.81


@pytest.fixture(scope="module")
def stance():
    return run_stance_foot()


def test_stance_load_passes_through_the_tendon(stance):
    """At every loaded instant of the stance rig the ankle's only torque is the tendon's: the
    board's moment about the ankle equals T r_A (no servo or other element in parallel)."""
    rig = StanceFootRig()
    m, d = rig.model, rig.data
    r_a = rig.sim.morphology.ankle_radius_m
    a_site, ankle = rig.site["A"], m.joint("ankle_R").id
    k_flex = 700.0 * r_a ** 2
    worst = []
    orig = rig.sim.substep

    def substep():
        orig()
        f = rig.board_force_N()
        if f @ rig.load_direction() < 0.1:      # loaded part of the stance only
            return
        mujoco.mj_rnePostConstraint(m, d)
        moment = 0.0
        for b in rig.foot_bodies:               # board forces act on the foot bodies
            frc = d.cfrc_ext[b]
            # cfrc_ext is at the subtree CoM of body 0's frame (world origin-based c-frame)
            point = d.subtree_com[m.body_rootid[b]]
            moment += float((frc[:3] + np.cross(point - d.site_xpos[a_site], frc[3:])) @ d.xaxis[ankle])
        tension = float(rig.sim.tendon_tension_N()[0])
        flex = k_flex * max(-d.qpos[rig.free_q["ankle"]], 0.0)     # passive flexion spring
        worst.append(abs(abs(moment) - (tension * r_a - flex)) / (tension * r_a))

    rig.sim.substep = substep
    rig.run()
    assert len(worst) > 50
    assert np.median(worst) < 0.1


def test_stance_toes_bend_into_the_c_shape_and_the_tendon_returns_r(stance):
    assert stance["mp_angle_max_rad"] > 0.2                       # MP hyperextends
    assert stance["E_return_fraction_of_E_storage"] == pytest.approx(0.44, abs=0.05)
    assert stance["tendon_stretch_max_m"] > 0.0 and stance["ground_force_max_N"] > 0.25


def _clamped_foot_sim():
    """A right hind limb held in the reference pose in the air, gravity off: only the ankle,
    MP and PP move."""
    sim = LizardSim(terrain="solid")
    m = sim.model
    m.opt.gravity[:] = 0.0
    m.geom_contype[:] = 0
    m.actuator_gainprm[:] = 0.0
    m.actuator_biasprm[:] = 0.0
    sim.actuators["kv"] = 0.0
    q0 = standing_qpos(sim, clearance_m=0.05)
    free = {m.jnt_dofadr[m.joint(C.joint(j, "R")).id] for j in ("ankle", "mp", "pp")}
    free_q = {m.jnt_qposadr[m.joint(C.joint(j, "R")).id] for j in ("ankle", "mp", "pp")}
    clamp_d = [i for i in range(m.nv) if i not in free]
    clamp_q = [i for i in range(m.nq) if i not in free_q]
    m.dof_armature[clamp_d] = 1e3
    sim.reset_state(q0, np.zeros(m.nv))
    return sim, q0, clamp_q, clamp_d


def _foot_limit_violation_rad(sim) -> float:
    m, q = sim.model, sim.data.qpos
    worst = 0.0
    for j in ("ankle", "mp", "pp"):
        jid = m.joint(C.joint(j, "R")).id
        lo, hi = m.jnt_range[jid]
        v = q[m.jnt_qposadr[jid]]
        worst = max(worst, lo - v, v - hi)
    return worst


def test_joint_limits_hold_the_paper_tension_plus_two_body_weights():
    """The tendon pulled to the paper's 3.4 N (strut shortened) flexes the toes onto their
    stops, and a 2-body-weight load pressing the digit tip toward flexion adds to it: no foot
    joint goes past its range by more than 0.02 rad once the foot has settled."""
    sim, q0, clamp_q, clamp_d = _clamped_foot_sim()
    m, d = sim.model, sim.data
    loading_k = sim.morphology.tendon_stiffness_N_per_m
    tn = sim.tendons
    tn[0]["target_slack_m"] = tn[0]["slack_m"] - 3.4 / loading_k * 1.5   # enough for >= 3.4 N
    toe, tip = m.body("toe_R").id, m.site("T_R").id
    seen_tension = 0.0
    late = []
    for k in range(800):                                   # 0.4 s
        d.qpos[clamp_q], d.qvel[clamp_d] = q0[clamp_q], 0.0
        mujoco.mj_kinematics(m, d)
        # 2 body weights at the tip, perpendicular to the toe, toward flexion (plantar side)
        axis = d.xaxis[m.joint("pp_R").id]
        along = d.xmat[toe].reshape(3, 3) @ np.array([1.0, 0.0, 0.0])
        push = np.cross(axis, along)
        push *= 2 * BODY_WEIGHT_N / np.linalg.norm(push)
        d.xfrc_applied[toe, :3] = push
        d.xfrc_applied[toe, 3:] = np.cross(d.site_xpos[tip] - d.xipos[toe], push)
        sim.substep()
        seen_tension = max(seen_tension, float(sim.tendon_tension_N()[0]))
        if k >= 400:
            late.append(_foot_limit_violation_rad(sim))
    assert seen_tension >= 3.4
    assert max(late) <= 0.02


def test_swing_servos_act_only_in_the_air():
    env = gym.make("terrainrun/LizardSolid-v5").unwrapped
    env.reset(seed=0)
    sim, m = env.sim, env.sim.model
    ids = [m.actuator(C.actuator(j, "R")).id for j in C.SWING_SERVOS]
    sim.set_swing_servos([True, False])
    assert np.all(m.actuator_gainprm[ids, 0] == 0.0) and np.all(sim.actuators["kv"][ids] == 0.0)
    left = [m.actuator(C.actuator(j, "L")).id for j in C.SWING_SERVOS]
    assert np.all(m.actuator_gainprm[left, 0] > 0.0)
    sim.set_swing_servos([False, False])
    assert m.actuator_gainprm[ids[0], 0] == pytest.approx(B.ANKLE_SWING_SERVO_KP, rel=0.3)
    # a foot standing on the board switches its servos off at the next step
    for _ in range(40):
        env.step(np.zeros(env.action_space.shape))
    loaded = env._arrays.base[0]["hind_foot_force_N"] > 0.05 * env.weight_N
    for s, side in enumerate(C.SIDES):
        gains = m.actuator_gainprm[[m.actuator(C.actuator(j, side)).id for j in C.SWING_SERVOS], 0]
        assert np.all(gains == 0.0) == bool(loaded[s])
    env.close()


def test_strut_is_strength_and_speed_limited():
    sim, q0, clamp_q, clamp_d = _clamped_foot_sim()
    tn, p = sim.tendons, sim.params[0]
    s0 = float(tn[0]["slack_m"])
    tn[0]["target_slack_m"] = s0 - 0.01             # 1 cm shorter: far beyond its strength
    for _ in range(10):
        sim.data.qpos[clamp_q], sim.data.qvel[clamp_d] = q0[clamp_q], 0.0
        sim.substep()
    moved = s0 - float(tn[0]["slack_m"])
    assert moved <= B.STRUT_MAX_SPEED_M_PER_S * 10 * p["timestep_s"] + 1e-12       # speed bound
    for _ in range(2000):
        sim.data.qpos[clamp_q], sim.data.qvel[clamp_d] = q0[clamp_q], 0.0
        sim.substep()
    # it yields at F_max (checked at the start of each substep; the free foot moves within one)
    x = float(sim.tendon_path_m()[0] - tn[0]["slack_m"])
    assert B.STRUT_MAX_FORCE_N * 0.99 <= p["tendon_spring_N_per_m"] * x <= B.STRUT_MAX_FORCE_N * 1.001


# Measured at the task's residual (0.75 half-ranges), seeds 11-15, both terrains, both the v2 and
# the v3 prior: bang-bang strut commands at the bottom of the ankle's range pre-stretch the
# tendon, which snaps the unloaded foot toward the bony stop at 150-330 rad/s, i.e. 0.08-0.17 rad
# per 0.5 ms substep, more than the stiff limit can stop within one substep. The ankle then runs
# up to 0.111 rad past its range, in at most 10 of 6000 substeps; the toes stay within 0.056 rad
# and every other hinge within 0.05 (docs/physics.md).
LIMIT_OVERSHOOT_RAD = {"ankle": 0.12, "mp": 0.06, "pp": 0.06}


@pytest.mark.parametrize("seed", [11, 13])
@pytest.mark.parametrize("terrain", ["Solid", "Granular"])
def test_random_and_bang_bang_actions_keep_hinges_near_their_ranges(terrain, seed):
    env = gym.make(f"terrainrun/Lizard{terrain}-v5", max_episode_steps=None, flip_cos_threshold=-1.0).unwrapped
    env.reset(seed=seed)
    m, d = env.sim.model, env.sim.data
    hinges = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    worst = {m.joint(j).name.rsplit("_", 1)[0]: 0.0 for j in hinges}
    ankle_past = [0, 0]          # substeps with the ankle > 0.05 rad past its range, substeps

    def hook(e):
        ankle_past[1] += 1
        for j in hinges:
            lo, hi = m.jnt_range[j]
            v = d.qpos[m.jnt_qposadr[j]]
            name = m.joint(j).name.rsplit("_", 1)[0]
            worst[name] = max(worst[name], lo - v, v - hi)
            ankle_past[0] += name == "ankle" and max(lo - v, v - hi) > 0.05

    env.substep_hook = hook
    rng = np.random.default_rng(seed + 1)
    for k in range(600):      # 3 s: random, then bang-bang
        a = rng.uniform(-1, 1, env.action_space.shape)
        _, _, term, _, _ = env.step(np.sign(a) if k >= 300 else a)
        if term:
            env.reset(seed=k)
    env.close()
    for name, past in worst.items():
        assert past <= LIMIT_OVERSHOOT_RAD.get(name, 0.05), (name, past)
    assert ankle_past[0] <= 0.005 * ankle_past[1]
