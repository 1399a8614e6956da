"""The ground-force observation (v5, indices 55-66): what the mechanics decide, not the kernel."""
import math

import gymnasium as gym
import numpy as np
import pytest

# floats through SIMD, BLAS and libm: .ci/run runs these again with numpy's CPU dispatch reduced
pytestmark = pytest.mark.numerics


def _face_only_contacts(env):
    """(foot, yaw_rad) for each foot whose every rigid contact has a normal along x: the foot is
    against the board's vertical face (the board's top has vertical normals)."""
    d, sim = env.data, env.sim
    foot = np.where(sim.geom_fore_side >= 0, 2 + sim.geom_fore_side, sim.geom_hind_side)
    w, x, y, z = d.qpos[3:7]
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    out = []
    for k in range(4):
        cs = [i for i in range(d.ncon) if foot[d.contact.geom[i]].max() == k]
        if cs and all(abs(d.contact.frame[i][0]) > 0.9 for i in cs):
            out.append((k, yaw))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_board_face_pushes_a_foot_in_the_sand_backward(seed):
    """Sand to board with the edge 4 cm ahead, random actions: a foot whose only rigid contact is
    the board's face (normal along -x) is pushed backward, by the face and by the sand it moves
    through, so its world x force is negative, and along the heading too while the lizard faces +x."""
    env = gym.make("terrainrun/LizardTransition-v5", transition_order="granular_to_solid",
                   transition_distance_m=0.04, max_episode_steps=None).unwrapped
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(200):
        obs, _, term, _, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        for k, yaw in _face_only_contacts(env):
            hits += 1
            assert info["foot_force_vector_N"][k][0] < 0
            if abs(yaw) < math.radians(30):
                assert obs[55 + 2 * k] < 0
        if term:
            break
    assert hits > 0, "no foot met the board's face: the test did not test"


def test_fore_foot_channels_are_zero_in_flight_and_on_the_board_carry_load():
    """At reset the lizard is just above the ground (no contact): every force channel is 0 and
    the fore feet are above the surface; over a second of the prior's gait on the board the fore
    feet carry load some of the time, and the board stops them at z = 0 (depth at most MuJoCo's
    contact penetration)."""
    env = gym.make("terrainrun/LizardSolid-v5", max_episode_steps=None).unwrapped
    obs, info = env.reset(seed=0)
    assert env.data.ncon == 0
    np.testing.assert_array_equal(obs[55:65], 0.0)
    assert np.all(obs[65:67] < 0)
    fore_loaded, depths = 0, []
    for _ in range(200):
        obs, _, term, _, info = env.step(np.zeros(env.action_space.shape))
        fore_loaded += bool(np.any(obs[63:65] > 0.05))
        depths.append(obs[65:67])
        if term:
            break
    assert fore_loaded > 0
    assert np.max(depths) < 2e-3          # m: at most MuJoCo's contact penetration into the board
