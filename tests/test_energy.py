"""Energy bookkeeping: the change of the model's mechanical energy (kinetic + gravitational +
spring potential, MuJoCo's own) equals the work of every non-conservative force, as reported
in ``info`` step by step."""
import gymnasium as gym
import numpy as np
import pytest

# floats through SIMD, BLAS and libm: .ci/run runs these again with numpy's CPU dispatch reduced
pytestmark = pytest.mark.numerics

WORK_KEYS = ("work_muscle_positive_J", "work_muscle_negative_J", "work_substrate_J",
             "work_contact_J", "work_tendon_loss_J", "work_damping_J")
TOLERANCE = 0.01   # of the gross work: the integrator's O(dt) error is ~1e-3 here


# The balance is checked on the hand-set oscillator prior (gentle motion) and on the registered
# tasks' tuned priors under large residuals, where servos often sit at their force limit (MuJoCo
# then drops their implicit damping term, which the ledger follows).
# v6: the muscles' work (gear -1 or +1, explicit force) balances the same way.
@pytest.mark.parametrize("terrain,prior,version", [("Solid", "handset", 5), ("Granular", "handset", 5),
                                                   ("Transition", "handset", 5), ("Solid", None, 5),
                                                   ("Granular", None, 5), ("Solid", None, 6), ("Granular", None, 6)])
def test_mechanical_energy_change_equals_work_of_all_forces(terrain, prior, version):
    # transition at x = 0: the lizard straddles the board and the bed
    kw = {"transition_distance_m": 0.0} if terrain == "Transition" else {}
    if prior is not None:
        kw["cpg_gait"] = prior                          # None: the registered task's prior
    env = gym.make(f"terrainrun/Lizard{terrain}-v{version}", max_episode_steps=None,
                   flip_cos_threshold=-1.0, **kw).unwrapped
    _, info = env.reset(seed=0)
    e0 = info["mechanical_energy_J"]
    rng = np.random.default_rng(0)
    phases = rng.uniform(0, 2 * np.pi, env.action_space.shape)
    total = dict.fromkeys(WORK_KEYS, 0.0)
    for k in range(300):   # 1.5 s, smooth actions
        _, _, term, _, info = env.step(0.8 * np.sin(2 * np.pi * 6.0 * k * env.dt + phases))
        assert not term
        for key in WORK_KEYS:
            total[key] += info[key]
    d_e = info["mechanical_energy_J"] - e0
    work = sum(total.values())
    gross = sum(abs(v) for v in total.values())
    assert gross > 10 * abs(d_e) or gross > 1e-3        # the check is not vacuous
    assert abs(d_e - work) < TOLERANCE * gross, (d_e, work, total)
    if terrain != "Solid":
        assert total["work_substrate_J"] < 0.0          # the sand dissipates
    else:
        assert total["work_substrate_J"] == 0.0
    assert total["work_tendon_loss_J"] <= 0.0


def test_tendon_elastic_work_is_minus_change_of_its_energy():
    """With the struts held, the joints alone stretch the tendons: their elastic work is minus
    the change of the tendons' elastic energy, exactly."""
    from terrainrun.sim import LizardSim, standing_qpos

    sim = LizardSim(terrain="solid")
    sim.reset_state(standing_qpos(sim), np.zeros(sim.model.nv))
    e0 = sim.tendon_energy_J().sum()
    rng = np.random.default_rng(2)
    lo, hi = sim.model.actuator_ctrlrange.T
    e_max = 0.0
    for _ in range(200):
        sim.data.ctrl[:] = rng.uniform(lo, hi)
        sim.control_step(10, settle=True)
        d_e = sim.tendon_energy_J().sum() - e0
        e_max = max(e_max, d_e)
        assert sim.ledger[0]["tendon_elastic_J"] == pytest.approx(-d_e, rel=1e-9, abs=1e-15)
    assert e_max > 1e-6                     # the tendons were stretched


def test_strut_work_is_the_elastic_energy_it_stores():
    """Shortening a held strut on a fixed foot stores 1/2 k dl^2 in the tendon, booked as the
    strut's positive muscle work (no joint moves: every joint clamped by zero velocity)."""
    from terrainrun.sim import LizardSim, standing_qpos

    sim = LizardSim(terrain="solid")
    sim.model.opt.gravity[:] = 0.0
    sim.reset_state(standing_qpos(sim, clearance_m=0.05), np.zeros(sim.model.nv))
    nu = sim.model.nu
    path0 = sim.tendon_path_m()[0]           # the joints at the start of the substep
    slack = sim.tendons["slack_m"]
    sim.set_strut_command(slack / sim.morphology.ankle_radius_m - [0.2, 0.0])
    sim.substep()                            # right strut shortens (the left one holds)
    positive = sim.ledger[0]["muscle_positive_J"]
    w_r = positive[nu]
    assert w_r > 0.0 and positive[nu + 1] == 0.0
    x = float(path0 - slack[0])
    assert w_r == pytest.approx(0.5 * sim.params[0]["tendon_spring_N_per_m"] * x * x, rel=1e-6)
