"""Strut-spring tendon (pure functions and the MuJoCo model) and the generated lizard model."""
import mujoco
import numpy as np
import pytest

from terrainrun.model import constants as C
from terrainrun.model.builder import build_lizard, compile_lizard
from terrainrun.model.morphology import (
    Morphology,
    MorphologyError,
    sample_individuals,
    sample_morphology,
    table1_mean_sd,
)
from terrainrun.physics import tendon as T
from terrainrun.sim import LizardSim

# floats through SIMD, BLAS and libm: .ci/run runs these again with numpy's CPU dispatch reduced
pytestmark = pytest.mark.numerics


def test_stretch_equals_sum_r_dtheta_for_prescribed_joint_angles():
    morph = Morphology()
    model = compile_lizard(build_lizard(morph, "solid"))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    radii = np.array(list(morph.joint_radii_m.values()))
    for _ in range(20):
        angles = rng.uniform(-0.8, 0.8, 4)
        data.qpos[:] = model.qpos0
        for side in C.SIDES:
            for jn, a in zip(C.TENDON_JOINTS, angles):
                data.qpos[model.jnt_qposadr[model.joint(C.joint(jn, side)).id]] = a
        mujoco.mj_forward(model, data)
        for side in C.SIDES:
            dl = data.ten_length[model.tendon(C.tendon(side)).id]
            assert dl == pytest.approx(T.tendon_stretch_m(angles, radii), abs=1e-12)
            assert dl == pytest.approx(float(np.dot(angles, radii)), abs=1e-12)


def test_tendon_force_zero_when_slack_and_k_dl_when_stretched():
    """The spring is stretch-only, and on a monotonic load spring + slider pull with the paper's
    k = T_max / dl_max (the loading branch), i.e. the spring alone with k / (1 + eta)."""
    morph = Morphology()
    model = compile_lizard(build_lizard(morph, "solid"))
    data = mujoco.MjData(model)
    knee = model.jnt_qposadr[model.joint("knee_R").id]
    dof = model.jnt_dofadr[model.joint("knee_R").id]
    eta = T.eta_for_resilience(morph.hind_limb_resilience)
    k_el = float(model.tendon_stiffness[model.tendon("foot_tendon_R").id])
    for angle, expect_slack in ((-0.3, True), (0.3, False)):
        data.qpos[:] = model.qpos0
        data.qpos[knee] = angle
        mujoco.mj_forward(model, data)
        tendon_torque = data.qfrc_spring[dof]
        if expect_slack:
            assert tendon_torque == 0.0
        else:
            stretch = morph.knee_radius_m * angle
            spring = -tendon_torque / morph.knee_radius_m
            slider, _ = T.slider_force_N(stretch, 0.0, k_el, eta)
            assert spring + slider == pytest.approx(morph.tendon_stiffness_N_per_m * stretch, rel=1e-9)
            assert spring == pytest.approx(morph.tendon_stiffness_N_per_m * stretch / (1 + eta), rel=1e-9)
    assert T.slider_force_N(-1e-4, 0.0, 4400.0, 0.6)[0] == 0.0


@pytest.mark.parametrize("resilience", [0.3, 0.44, 0.8, 1.0])
def test_slider_resilience_closed_form_and_numeric_loop(resilience):
    eta = T.eta_for_resilience(resilience)
    assert T.resilience_of_slider(eta) == pytest.approx(resilience, abs=1e-9)
    # integrate a quasi-static load-unload cycle numerically with the slider kernel
    k = 4400.0
    x = np.concatenate([np.linspace(0, 8e-4, 4001), np.linspace(8e-4, 0, 4001)[1:]])
    anchor, tension = 0.0, []
    for xi in x:
        f, anchor = T.slider_force_N(xi, anchor, k, eta)
        tension.append(T.tendon_elastic_force_N(xi, k) + f)
    tension = np.array(tension)
    w_in = np.trapezoid(tension[:4001], x[:4001])
    w_out = -np.trapezoid(tension[4000:], x[4000:])
    assert w_out / w_in == pytest.approx(resilience, abs=2e-3)


def test_paper_midstance_tension():
    assert T.midstance_tension_N(0.3, 0.014, 1.25e-3) == pytest.approx(3.36, abs=0.01)


def test_model_mass_sites_and_names():
    morph = Morphology()
    model = compile_lizard(build_lizard(morph, "granular"))
    assert model.body_mass.sum() == pytest.approx(morph.mass_kg, rel=1e-9)
    for marker in C.PAPER_MARKERS:
        for side in C.SIDES:
            model.site(C.marker_site(marker, side))  # raises KeyError if missing
    for kind, count in ((mujoco.mjtObj.mjOBJ_BODY, model.nbody), (mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
                        (mujoco.mjtObj.mjOBJ_GEOM, model.ngeom), (mujoco.mjtObj.mjOBJ_SITE, model.nsite),
                        (mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu), (mujoco.mjtObj.mjOBJ_TENDON, model.ntendon)):
        for i in range(1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0, count):
            assert mujoco.mj_id2name(model, kind, i), f"unnamed {kind} {i}"
    assert [model.actuator(i).name for i in range(model.nu)] == list(C.ACTUATORS)


def test_segment_lengths_follow_table1():
    morph = Morphology()
    sim = LizardSim(morph, "solid")
    d = sim.data
    mujoco.mj_forward(sim.model, d)

    def s(n):
        return d.site(n).xpos

    assert np.linalg.norm(s("K_R") - s("H_R")) == pytest.approx(morph.femur_length_m)
    assert np.linalg.norm(s("A_R") - s("K_R")) == pytest.approx(morph.tibia_length_m)
    assert np.linalg.norm(s("MP_R") - s("A_R")) == pytest.approx(morph.tarsals_metatarsals_length_m)
    assert np.linalg.norm(s("T_R") - s("MP_R")) == pytest.approx(morph.fourth_toe_length_m)
    assert np.linalg.norm(s("H_R") - s("H_L")) == pytest.approx(morph.pelvic_width_m)
    el = sim.elements
    foot_area = el["area_m2"][el["hind_side"] == 0].sum()
    assert foot_area == pytest.approx(morph.hind_foot_area_m2)


def test_individuals_are_reproducible_and_within_table1():
    a = sample_individuals(7, seed=3)
    b = sample_individuals(7, seed=3)
    assert a == b and a != sample_individuals(7, seed=4)
    for name, (mean, sd) in table1_mean_sd().items():
        vals = np.array([getattr(m, name) for m in a])
        assert np.all(np.abs(vals - mean) <= 2 * sd + 1e-15)


@pytest.mark.parametrize("r", [0.0, 0.35, 0.8, 0.95])
def test_sampled_dimensions_keep_table1_and_correlate_by_size_correlation(r):
    # wide clipping so the sample sd is Table 1's (at 2 sd it is 0.88 of it)
    inds = sample_individuals(4000, seed=17, clip_sd=3.0, size_correlation=r)
    names = list(table1_mean_sd())
    x = np.array([[getattr(m, n) for n in names] for m in inds])
    for j, n in enumerate(names):
        mean, sd = table1_mean_sd()[n]
        assert abs(x[:, j].mean() - mean) < 4 * sd / np.sqrt(len(inds)), n
        assert x[:, j].std() == pytest.approx(sd, rel=0.05), n
    corr = np.corrcoef(x.T)[np.triu_indices(len(names), 1)]
    assert np.all(np.abs(corr - r) < 0.06), corr


def test_independent_draws_are_the_earlier_sampler_bit_for_bit():
    """size_correlation=0 is v3's sampler: one standard normal per Table 1 field, clipped."""
    for seed in (0, 5, 123):
        rng = np.random.default_rng(seed)
        ref = {n: mean + float(np.clip(rng.standard_normal(), -2.0, 2.0)) * sd
               for n, (mean, sd) in table1_mean_sd().items()}
        got = sample_individuals(1, seed=seed, size_correlation=0.0)[0]
        assert {n: getattr(got, n) for n in ref} == ref
        assert got.tail_length_m == Morphology().tail_length_m * ref["svl_m"] / Morphology().svl_m


def test_sd_scale_draws_the_extremes_within_the_clip_more_often():
    """sd_scale 1 is Table 1's sampler bit for bit; 1.5 puts P(|N(0, 1)| > 2 / 1.5) = 18% of the
    draws at the 2-sd clip (Table 1's spread: P(|N| > 2) = 4.6%), each field still inside it."""
    def draw(n, **kw):
        rng = np.random.default_rng(11)
        return [sample_morphology(rng, **kw) for _ in range(n)]

    def table1_draw(rng, r=0.8, clip=2.0):          # the sampler before sd_scale, written out
        while True:
            size = rng.standard_normal()
            v = {n: mean + float(np.clip(np.sqrt(r) * size + np.sqrt(1 - r) * rng.standard_normal(), -clip, clip)) * sd
                 for n, (mean, sd) in table1_mean_sd().items()}
            if v["trunk_length_m"] < v["svl_m"]:
                return v
    rng = np.random.default_rng(11)
    assert [{n: getattr(m, n) for n in table1_mean_sd()} for m in draw(50, sd_scale=1.0)] == [
        table1_draw(rng) for _ in range(50)]
    mean, sd = table1_mean_sd()["mass_kg"]
    for scale, share in ((1.0, 0.0455), (1.5, 0.1824)):
        z = np.array([(m.mass_kg - mean) / sd for m in draw(3000, sd_scale=scale)])
        assert np.all(np.abs(z) <= 2.0 + 1e-12)
        assert np.mean(np.abs(z) >= 2.0 - 1e-9) == pytest.approx(share, abs=0.02)
    with pytest.raises(MorphologyError, match=r"sd_scale has value 0; allowed: a finite number in \(0, 3\]"):
        sample_morphology(np.random.default_rng(0), sd_scale=0)


@pytest.mark.parametrize("bad", [-0.1, 1.0, float("nan"), True, "0.8"])
def test_bad_size_correlation_names_the_key_and_the_range(bad):
    with pytest.raises(MorphologyError, match=r"size_correlation has value .*allowed: a finite number in \[0, 1\)"):
        sample_individuals(3, seed=0, size_correlation=bad)


@pytest.mark.parametrize("changes, key", [({"mass_kg": -1.0}, "mass_kg"), ({"svl": 0.07}, "svl"),
                                          ({"hind_limb_resilience": 1.5}, "hind_limb_resilience")])
def test_bad_morphology_names_key_and_value(changes, key):
    with pytest.raises(MorphologyError, match=key):
        Morphology.from_dict(changes)


@pytest.mark.parametrize("order, board_side", [("solid_to_granular", -1), ("granular_to_solid", 1)])
def test_transition_track_has_board_on_one_side_of_the_boundary(order, board_side):
    from terrainrun.sim import LizardSim
    sim = LizardSim(terrain="transition", transition_x_m=0.3, transition_order=order)
    m = sim.model
    floor = m.geom("floor")
    centre_x = m.geom_pos[floor.id][0]
    assert np.sign(centre_x - 0.3) == board_side
    assert m.geom_pos[floor.id][2] + m.geom_size[floor.id][2] == pytest.approx(0.0)   # top at z = 0
    lo, hi = sim.params[0]["bed_x_min_m"], sim.params[0]["bed_x_max_m"]
    assert (lo, hi) == ((0.3, np.inf) if order == "solid_to_granular" else (-np.inf, 0.3))


def test_bad_transition_order_is_named():
    from terrainrun.model.builder import build_lizard
    from terrainrun.model.morphology import Morphology
    with pytest.raises(ValueError, match="transition_order"):
        build_lizard(Morphology(), "transition", transition_order="sideways")
