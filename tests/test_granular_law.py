"""The granular force law as a pure function: Eqn 1 of the paper, and its RFT horizontal part."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from terrainrun.physics import granular as G

# floats through SIMD, BLAS and libm: .ci/run runs these again with numpy's CPU dispatch reduced
pytestmark = pytest.mark.numerics

ALPHA = 3.5e5


def plate(depth, v_z, area=1e-4, normal=(0, 0, 1), vx=0.0):
    pos = np.array([[0.0, 0.0, -depth]])
    vel = np.array([[vx, 0.0, v_z]])
    return pos, np.array([normal], float), vel, np.array([area])


def step(pos, nrm, vel, area, frontier=None, anchor=None, alpha=ALPHA, horizontal=True):
    frontier = np.zeros(len(pos)) if frontier is None else frontier
    anchor = np.full((len(pos), 2), np.nan) if anchor is None else anchor
    return G.granular_forces(pos, nrm, vel, area, alpha, frontier, anchor, horizontal=horizontal)[:3]


def test_rft_coefficients_match_eqn1_for_horizontal_plate_moving_down():
    c = G.rft_coefficients()
    assert G.rft_alpha_z(0.0, np.pi / 2, c) == pytest.approx(1.0, abs=1e-12)
    assert G.rft_alpha_x(0.0, np.pi / 2, c) == pytest.approx(0.0, abs=1e-12)
    # extraction in RFT is weaker and downward (Eqn 1 neglects it)
    assert G.rft_alpha_z(0.0, -np.pi / 2, c) == pytest.approx(-0.25, abs=1e-3)
    assert abs(G.rft_alpha_x(np.pi / 2, 0.0, c)) == pytest.approx(0.37, abs=0.01)


def test_zero_above_the_surface():
    f, front, _ = step(*plate(-0.01, -0.1))
    assert np.all(f == 0.0) and front[0] == 0.0


def test_horizontal_plate_pushed_down_is_exactly_eqn1():
    for depth in (0.001, 0.01, 0.05):
        for area in (1e-4, 1.9e-3):
            f, front, _ = step(*plate(depth, -0.01, area))
            assert f[0, 2] == pytest.approx(ALPHA * depth * area, rel=1e-12)
            assert f[0, 0] == f[0, 1] == 0.0
            assert front[0] == pytest.approx(depth)


def test_scaling_with_area_depth_and_alpha():
    f1 = step(*plate(0.01, -0.01, 1e-4))[0][0, 2]
    assert step(*plate(0.02, -0.01, 1e-4))[0][0, 2] == pytest.approx(2 * f1)
    assert step(*plate(0.01, -0.01, 2e-4))[0][0, 2] == pytest.approx(2 * f1)
    assert step(*plate(0.01, -0.01, 1e-4), alpha=2 * ALPHA)[0][0, 2] == pytest.approx(2 * f1)


def test_projected_area_of_a_tilted_plate():
    tilt = np.deg2rad(60)
    nrm = (np.sin(tilt), 0.0, np.cos(tilt))
    f = step(*plate(0.01, -0.01, 1e-4, normal=nrm), horizontal=False)[0]
    assert f[0, 2] == pytest.approx(ALPHA * 0.01 * 1e-4 * np.cos(tilt))


def test_zero_while_extracting():
    pos, nrm, vel, area = plate(0.02, +0.01)
    # the element reached 2.2 cm before and is now 2 mm higher: extraction
    f, front, _ = step(pos, nrm, vel, area, frontier=np.array([0.022]))
    assert f[0, 2] == 0.0
    assert front[0] == pytest.approx(0.022)


def test_reentry_into_own_hole_is_free_until_fresh_grains():
    pos, nrm, vel, area = plate(0.01, -0.05)
    f, _, _ = step(pos, nrm, vel, area, frontier=np.array([0.015]))
    assert f[0, 2] == 0.0
    f, _, _ = step(*plate(0.015, -0.05), frontier=np.array([0.015]))
    assert f[0, 2] == pytest.approx(ALPHA * 0.015 * 1e-4)


def test_memory_clears_when_the_element_leaves_the_bed():
    _, front, anchor = step(*plate(-0.001, 0.1), frontier=np.array([0.02]), anchor=np.array([[0.0, 0.0]]))
    assert front[0] == 0.0 and np.isnan(anchor[0, 0])


def test_horizontal_resistance_opposes_sliding_and_saturates():
    pos, nrm, vel, area = plate(0.01, 0.0, normal=(1.0, 0.0, 0.0), vx=0.5)   # vertical plate moving +x
    anchor = np.array([[-0.01, 0.0]])     # slid 1 cm past its anchor: plastic flow
    f, _, new_anchor = step(pos, nrm, vel, area, anchor=anchor)
    f_max = abs(G.rft_alpha_x(np.pi / 2, 0.0, G.rft_coefficients())) * ALPHA * 0.01 * 1e-4
    assert f[0, 0] == pytest.approx(-f_max)
    assert new_anchor[0, 0] == pytest.approx(-G.ELASTIC_SLIP_M)


finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(depth=st.floats(-0.05, 0.12), vz=finite, vx=finite, vy=finite,
       nx=st.floats(-1, 1), ny=st.floats(-1, 1), nz=st.floats(-1, 1),
       area=st.floats(1e-6, 1e-2), front=st.floats(0, 0.12),
       ax=st.floats(-0.1, 0.1), alpha=st.floats(1e3, 1e7))
def test_properties(depth, vz, vx, vy, nx, ny, nz, area, front, ax, alpha):
    n = np.array([nx, ny, nz])
    if np.linalg.norm(n) < 1e-3:
        n = np.array([0.0, 0.0, 1.0])
    n = n / np.linalg.norm(n)
    pos = np.array([[0.0, 0.0, -depth]])
    vel = np.array([[vx, vy, vz]])
    args = (pos, n[None], vel, np.array([area]))
    fr, an = np.array([front]), np.array([[ax, 0.0]])
    f, front2, _ = step(*args, frontier=fr, anchor=an, alpha=alpha)
    assert np.all(np.isfinite(f))
    assert f[0, 2] >= 0.0                       # never pulls the foot down
    if depth <= 0:
        assert np.all(f == 0.0)
    bound = alpha * max(depth, 0.0) * area
    assert f[0, 2] <= bound * (1 + 1e-12) + 1e-300  # at most Eqn 1 at this depth
    if depth > 0 and front2[0] - depth > G.ELASTIC_DEPTH_M:
        assert f[0, 2] == 0.0                   # extracted above the elastic zone: no push
    f2, _, _ = step(*args, frontier=fr, anchor=an, alpha=2 * alpha)
    np.testing.assert_allclose(f2, 2 * f, rtol=1e-9, atol=1e-300)   # linear in alpha
    area_args = (pos, n[None], vel, np.array([2 * area]))
    f3, _, _ = step(*area_args, frontier=fr, anchor=an, alpha=alpha)
    np.testing.assert_allclose(f3, 2 * f, rtol=1e-9, atol=1e-300)   # linear in area


def test_no_grains_outside_the_bed_extent():
    """Transition track: an element over the board (outside ``bed_x_range_m``) feels nothing and
    keeps no memory; the same element over the bed feels Eqn 1."""
    from terrainrun.physics.granular import granular_forces
    pos = np.array([[-0.01, 0.0, -0.005], [0.01, 0.0, -0.005]])
    nrm = np.array([[0.0, 0.0, 1.0]] * 2)
    vel = np.array([[0.0, 0.0, -0.01]] * 2)
    area = np.array([1e-4, 1e-4])
    f, front, anchor, _ = granular_forces(pos, nrm, vel, area, 3.5e5, np.zeros(2), np.full((2, 2), np.nan),
                                          bed_x_range_m=(0.0, np.inf))
    assert f[0].tolist() == [0.0, 0.0, 0.0] and front[0] == 0.0 and np.isnan(anchor[0]).all()
    assert f[1, 2] == pytest.approx(3.5e5 * 0.005 * 1e-4)


def _one(normal, vel, depth, model, frontier=0.0, coef=0.0):
    pos = np.array([[0.0, 0.0, -depth]])
    out = G.granular_forces(pos, np.array([normal], float), np.array([vel], float), np.array([1e-4]), 3.5e5,
                            np.array([frontier]), np.full((1, 2), np.nan), model=model, coef_z=np.array([coef]))
    return out


def test_rft_equals_eqn1_for_a_horizontal_plate_pushed_down():
    f_paper = _one([0, 0, 1], [0, 0, -0.01], 0.02, "paper")[0]
    f_rft = _one([0, 0, 1], [0, 0, -0.01], 0.02, "rft")[0]
    assert f_rft[0, 2] == pytest.approx(3.5e5 * 0.02 * 1e-4, rel=1e-3)   # alpha_z(0, pi/2) = 1.000
    assert f_rft[0, 2] == pytest.approx(f_paper[0, 2], rel=1e-3)


@pytest.mark.parametrize("beta_deg", [-60, -30, 30, 60])
def test_rft_vertical_stress_of_a_tilted_plate_follows_alpha_z(beta_deg):
    b = np.radians(beta_deg)
    # plate tilted by beta in the x-z plane, moving straight down: gamma = pi/2
    normal = [-np.sin(b), 0.0, np.cos(b)]
    fz = _one(normal, [0, 0, -0.01], 0.02, "rft")[0][0, 2]
    beta, gamma = G.attack_and_intrusion_angles(np.array(normal, float), np.array([0, 0, -0.01]))
    assert fz == pytest.approx(3.5e5 * 0.02 * 1e-4 * max(G.rft_alpha_z(beta, gamma, G.rft_coefficients()), 0.0),
                               rel=1e-9)
    f_paper = _one(normal, [0, 0, -0.01], 0.02, "paper")[0][0, 2]
    assert f_paper == pytest.approx(3.5e5 * 0.02 * 1e-4 * np.cos(b), rel=1e-9)   # Eqn 1 on the projected area


def test_rft_coefficient_is_kept_while_unloading():
    # yield while moving sideways and down, then rise 0.25 mm: the stored coefficient, half the force
    f1, front, _, cz = _one([0, 0, 1], [0.1, 0, -0.05], 0.02, "rft")
    rising = G.granular_forces(np.array([[0.0, 0.0, -0.01975]]), np.array([[0, 0, 1.0]]), np.array([[0.0, 0, 0.1]]),
                               np.array([1e-4]), 3.5e5, front, np.full((1, 2), np.nan), model="rft", coef_z=cz)
    assert rising[3][0] == cz[0]
    assert rising[0][0, 2] == pytest.approx(3.5e5 * 0.01975 * 1e-4 * cz[0] * 0.5, rel=1e-9)


def test_unknown_granular_model_is_named():
    with pytest.raises(ValueError, match="model"):
        _one([0, 0, 1], [0, 0, -0.01], 0.02, "dem")
