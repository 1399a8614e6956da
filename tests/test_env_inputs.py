"""Env-level inputs: numeric keywords finite and in range, morphologies that are animals,
non-finite observations / controls, action shape and dtype, reset options, step before reset,
pickling mid-episode, and the Gymnasium-MuJoCo ``model`` / ``data`` handles."""
import copy
import dataclasses
import math
import pickle

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from terrainrun.config import ConfigError
from terrainrun.envs.lizard import ENV_SCHEMA, LizardEnv
from terrainrun.model.morphology import (
    MAX_CLIP_SD,
    MORPHOLOGY_FIELDS,
    Morphology,
    MorphologyError,
    animal_ranges,
    sample_morphology,
    table1_mean_sd,
)

SOLID = "terrainrun/LizardSolid-v5"
NUMERIC_KEYS = sorted(k for k, s in ENV_SCHEMA.items()
                      if float in (s.type if isinstance(s.type, tuple) else (s.type,)))


# ---------------------------------------------------------------- numeric keywords
@pytest.mark.parametrize("key", NUMERIC_KEYS)
@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_every_numeric_keyword_rejects_non_finite_values(key, value):
    with pytest.raises(ConfigError) as err:
        LizardEnv(**{key: value})
    msg = str(err.value)
    assert f"key {key!r} has value {value!r}" in msg and "allowed: " in msg


@pytest.mark.parametrize("kwargs, allowed", [
    ({"cpg_frequency_Hz": 1e3}, "(0, 30] Hz"),
    ({"init_forward_speed_m_per_s": 1e6}, "[0, 5] m/s"),
    ({"init_forward_speed_m_per_s": 5.5}, "[0, 5] m/s"),
    ({"target_speed_m_per_s": 100.0}, "(0, 5] m/s"),
    ({"alpha": 1e12}, "(0, 1e+08] N/m^3"),
    ({"timestep_s": 1e-300}, "[1e-06, 0.002] s"),
    ({"frame_skip": 10**9}, "[1, 1000]"),
    ({"residual_scale": 1e6}, "(0, 10]"),
    ({"lateral_cost_weight": 1e300}, "[0, 1000]"),
    ({"work_baseline_cot": 1e9}, "(0, 100]"),
    ({"reset_noise_scale": 3.0}, "[0, 1] rad"),
    ({"max_joint_speed_rad_per_s": 1e9}, "(0, 1e+06] rad/s"),
    ({"width": 10**6}, "[1, 8192]"),
    ({"morphology_clip_sd": 3.5}, "(0, 3]"),
    ({"transition_distance_m": 1e6}, "(-50, 50) m"),
])
def test_numeric_keywords_have_a_physical_range(kwargs, allowed):
    (key, value), = kwargs.items()
    with pytest.raises(ConfigError) as err:
        gym.make(SOLID, **kwargs)
    assert f"key {key!r} has value {value!r}" in str(err.value) and allowed in str(err.value)


def test_a_gait_mappings_own_frequency_is_checked():
    from terrainrun.envs import cpg
    gait = dict(cpg.load_gait("solid"), frequency_Hz=math.inf)
    with pytest.raises(ConfigError, match="'cpg_gait'.* has frequency_Hz inf; allowed: .*\\(0, 30\\] Hz"):
        LizardEnv(cpg_gait=gait)


def test_training_yaml_env_kwargs_use_the_same_ranges():
    from terrainrun.training.config import validate_block
    with pytest.raises(ConfigError, match="'cpg_frequency_Hz' has value inf"):
        validate_block(SOLID, {"n_timesteps": 1000, "env_kwargs": {"cpg_frequency_Hz": math.inf}}, "test")


# ---------------------------------------------------------------- morphology: an animal
@pytest.mark.parametrize("changes, key", [
    ({"mass_kg": 11.0}, "mass_kg"),                          # 11 kg
    ({"mass_kg": 0.011e-6}, "mass_kg"),                      # x 1e-6 (was MuJoCo's raw inertia error)
    ({"svl_m": 7.0, "tail_length_m": 8.4}, "svl_m"),         # 7 m SVL
    ({"femur_length_m": 0.5}, "femur_length_m"),
    ({"hind_foot_area_m2": 1e-2}, "hind_foot_area_m2"),      # 100 x the paper's foot
    ({"tendon_stiffness_N_per_m": 1e2}, "tendon_stiffness_N_per_m"),
])
def test_morphology_outside_the_animal_range_names_key_value_and_range(changes, key):
    with pytest.raises(MorphologyError) as err:
        Morphology().replace(**changes)
    lo, hi, _ = animal_ranges()[key]
    msg = str(err.value)
    assert f"key {key!r} has value {changes[key]!r}; allowed: {lo:.6g} to {hi:.6g}" in msg
    assert "allow_unphysical=True" in msg
    with pytest.raises(ConfigError, match=f"'morphology'.*{key}"):     # the env says the same
        gym.make(SOLID, morphology=changes)


def test_animal_ranges_cover_every_sampled_individual_and_table1_to_six_sd():
    ranges = animal_ranges()
    assert set(ranges) == set(MORPHOLOGY_FIELDS) - {"hind_limb_resilience"}
    for name, (mean, sd) in table1_mean_sd().items():
        lo, hi, _ = ranges[name]
        assert lo >= mean - 6 * sd - 1e-12 and hi == pytest.approx(mean + 6 * sd) and lo > 0
    rng = np.random.default_rng(0)
    for _ in range(5000):             # clip_sd at its maximum: never outside, never raises
        sample_morphology(rng, MAX_CLIP_SD)


def test_allow_unphysical_lifts_the_ranges_but_not_the_hard_limits():
    big = Morphology(hind_foot_area_m2=1e-2, allow_unphysical=True)
    assert big == Morphology(hind_foot_area_m2=1e-2, allow_unphysical=True)
    assert Morphology.from_dict(big.to_dict()).allow_unphysical          # round trip keeps the flag
    assert "allow_unphysical" not in Morphology().to_dict()              # animals: unchanged dict
    assert big.replace(tendon_stiffness_N_per_m=10.0).allow_unphysical   # replace keeps it
    with pytest.raises(MorphologyError, match="'mass_kg' has value -1.0; allowed: a positive number"):
        Morphology(mass_kg=-1.0, allow_unphysical=True)
    with pytest.raises(MorphologyError, match="'hind_limb_resilience'"):
        Morphology(hind_limb_resilience=2.0, allow_unphysical=True)
    with pytest.raises(MorphologyError, match="'allow_unphysical' has value 'yes'; allowed: true or false"):
        Morphology(allow_unphysical="yes")
    env = gym.make(SOLID, morphology={"hind_foot_area_m2": 1e-2, "allow_unphysical": True})
    env.reset(seed=0)
    obs, *_ = env.step(np.zeros(env.action_space.shape))
    assert np.isfinite(obs).all() and env.unwrapped.morphology.hind_foot_area_m2 == 1e-2


def test_a_body_mujoco_cannot_compile_is_a_config_error():
    with pytest.raises(ConfigError) as err:
        LizardEnv(morphology=Morphology(mass_kg=1e-9, allow_unphysical=True))
    msg = str(err.value)
    assert "key 'morphology'" in msg and "mass_kg=1e-09" in msg and "MuJoCo cannot simulate" in msg
    assert "\n" not in msg


def test_morphology_experiments_scale_beyond_the_animal_on_purpose():
    from terrainrun.experiments.morphology import scaled_morphology, tendon_stiffness_prescribed
    base = Morphology()
    for experiment, field, factor in [("foot-area", "hind_foot_area_m2", 10.0),
                                      ("tendon-stiffness", "tendon_stiffness_N_per_m", 0.01)]:
        m = scaled_morphology(experiment, factor, base)
        assert getattr(m, field) == pytest.approx(factor * getattr(base, field)) and m.allow_unphysical
    rows = tendon_stiffness_prescribed([0.1, 10.0])["rows"]
    assert [r["factor"] for r in rows] == [0.1, 10.0]


def test_sweep_factors_leaving_the_animal_need_allow_unphysical():
    from terrainrun.experiments import sweep as S
    cfg = {"agent": "a", "individuals": [0], "morphology": {"mass_kg": [0.01]}}
    with pytest.raises(ConfigError, match="'mass_kg' has value .*allowed: .*allow_unphysical: true"):
        S.validate_sweep(cfg)
    job = S.expand_jobs(S.validate_sweep({**cfg, "allow_unphysical": True}))[0]
    assert S._morphology(job).allow_unphysical
    with pytest.raises(ConfigError, match="'allow_unphysical' has value 1; allowed: true or false"):
        S.validate_sweep({**cfg, "allow_unphysical": 1})
    with pytest.raises(ConfigError, match="'allow_unphysical' is not a Morphology field"):
        S.validate_sweep({"agent": "a", "morphology": {"allow_unphysical": [1.0]}})


def test_morphology_clip_sd_is_bounded_and_reset_never_raises():
    with pytest.raises(MorphologyError, match="clip_sd has value 3.5; allowed: a finite number in \\(0, 3\\]"):
        sample_morphology(np.random.default_rng(0), 3.5)
    env = gym.make(SOLID, randomize_morphology=True, morphology_clip_sd=MAX_CLIP_SD)
    for seed in range(12):
        obs, _ = env.reset(seed=seed)
        assert np.isfinite(obs).all()


def test_a_draw_with_the_trunk_longer_than_the_svl_is_drawn_again():
    order = list(table1_mean_sd())
    bad = [0.0] * len(order)
    bad[order.index("svl_m")], bad[order.index("trunk_length_m")] = -3.0, 3.0   # trunk 5.6 > SVL 5.4 cm

    class Rng:
        def __init__(self):
            self.z = bad + [0.5] * len(order)

        def standard_normal(self):
            return self.z.pop(0)

    m = sample_morphology(Rng(), 3.0, size_correlation=0.0)
    mean = table1_mean_sd()["svl_m"]
    assert m.svl_m == pytest.approx(mean[0] + 0.5 * mean[1]) and m.trunk_length_m < m.svl_m


# ---------------------------------------------------------------- non-finite observation / control
def test_non_finite_control_ends_the_episode_with_its_cause():
    env = gym.make(SOLID).unwrapped
    obs0, _ = env.reset(seed=0)
    env.cpg_frequency_Hz = math.inf          # what cpg_frequency_Hz=inf used to do every step
    obs, r, term, trunc, info = env.step(np.zeros(env.action_space.shape))
    assert term and not trunc and r == 0.0 and info["sim_unstable"]
    assert "non-finite control" in info["unstable_cause"]
    assert np.isfinite(obs).all() and np.isfinite(env.data.qpos).all()   # never reached MuJoCo


def test_non_finite_observation_ends_the_episode_with_its_cause():
    env = gym.make(SOLID, action_mode="direct").unwrapped    # the phase only enters the observation
    env.reset(seed=0)
    env.phase = math.nan
    obs, r, term, _, info = env.step(np.zeros(env.action_space.shape))
    assert term and r == 0.0 and info["sim_unstable"]
    assert info["unstable_cause"] == "non-finite observation at indices [53, 54]"
    assert np.isfinite(obs).all()


def test_each_divergence_names_its_cause_and_stable_steps_have_none():
    env = gym.make(SOLID).unwrapped
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(env.action_space.shape))
    assert info["sim_unstable"] is False and info["unstable_cause"] is None
    env.data.qvel[8] = np.inf
    _, _, term, _, info = env.step(np.zeros(env.action_space.shape))
    assert term and info["unstable_cause"] == "MuJoCo warning mjWARN_BADQVEL (MuJoCo reset the state)"
    env = gym.make(SOLID, max_joint_speed_rad_per_s=1e-3).unwrapped
    env.reset(seed=0)
    _, _, term, _, info = env.step(np.zeros(env.action_space.shape))
    assert term and "faster than max_joint_speed_rad_per_s 0.001" in info["unstable_cause"]


# ---------------------------------------------------------------- actions
@pytest.mark.parametrize("action, fragment", [
    (np.zeros((3, 5)), "action has shape (3, 5); allowed: exactly (15,)"),
    (np.zeros((15, 1)), "action has shape (15, 1); allowed: exactly (15,)"),
    (np.zeros(14), "action has shape (14,)"),
    (0.0, "action has shape ()"),
    (["0.1"] * 15, "action has dtype <U3"),
    (np.zeros(15, complex), "action has dtype complex128"),
    (np.array([None] * 15), "action has dtype object"),
    (np.zeros(15, bool), "action has dtype bool"),
    ([[0.0, 1.0], [2.0]], "is not an array of numbers"),
])
@pytest.mark.parametrize("wrapped", [False, True])
def test_actions_must_have_the_space_shape_and_real_numbers(action, fragment, wrapped):
    env = gym.make(SOLID)
    env.reset(seed=0)
    target = env if wrapped else env.unwrapped
    with pytest.raises(ValueError) as err:
        target.step(action)
    assert fragment in str(err.value) and "\n" not in str(err.value)


def test_integer_and_list_actions_of_the_right_shape_are_accepted():
    env = gym.make(SOLID).unwrapped
    env.reset(seed=0)
    for a in (np.zeros(15, np.int64), [0.0] * 15, np.zeros(15, np.float32)):
        obs, *_ = env.step(a)
        assert np.isfinite(obs).all()


# ---------------------------------------------------------------- reset / step order
def test_unknown_reset_options_raise():
    env = gym.make(SOLID)
    env.reset(seed=0, options={})
    env.reset(seed=0, options=None)
    with pytest.raises(ValueError, match="unknown option key\\(s\\) \\['morphology'\\] with value\\(s\\) \\[3\\];"
                                         " allowed keys: \\[\\]"):
        env.reset(options={"morphology": 3})
    with pytest.raises(ValueError, match="options has value 'fast' of type str; allowed: None or a mapping"):
        env.unwrapped.reset(options="fast")


def test_step_before_reset_is_a_clear_error():
    env = LizardEnv()
    with pytest.raises(gym.error.ResetNeeded, match="step\\(\\) called before reset\\(\\)"):
        env.step(np.zeros(env.action_space.shape))
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape))
    env.close()
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(env.action_space.shape))


# ---------------------------------------------------------------- pickling
@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_copy_mid_episode_raises_and_fresh_copies_work(how):
    dup = (lambda e: pickle.loads(pickle.dumps(e))) if how == "pickle" else copy.deepcopy
    env = gym.make(SOLID, alpha=2e5)
    clone = dup(env.unwrapped)                       # before reset: the keywords are enough
    assert clone.task.terrain.alpha == 2e5
    with pytest.raises(gym.error.ResetNeeded):       # the copy has no episode until reset
        clone.step(np.zeros(clone.action_space.shape))
    env.reset(seed=3)
    env.step(np.zeros(env.action_space.shape))
    for target in (env.unwrapped, env):
        with pytest.raises(TypeError, match="cannot pickle or deep-copy an env in the middle of an episode"):
            dup(target)
    env.close()
    again = dup(env.unwrapped)                       # close() ends the episode
    a, _ = again.reset(seed=3)
    b, _ = gym.make(SOLID, alpha=2e5).unwrapped.reset(seed=3)
    np.testing.assert_array_equal(a, b)


# ---------------------------------------------------------------- MuJoCo handles
def test_model_and_data_properties_are_the_current_mujoco_objects():
    env = gym.make(SOLID, randomize_morphology=True)
    env.reset(seed=0)
    u = env.unwrapped
    assert isinstance(u.model, mujoco.MjModel) and isinstance(u.data, mujoco.MjData)
    assert u.model is u.sim.model and u.data is u.sim.data
    first = u.model
    env.reset(seed=1)                                # a new individual: a new model
    assert u.model is u.sim.model and u.model is not first
    assert u.data.qpos.shape == (u.model.nq,)
    assert float(u.model.body_mass.sum()) == pytest.approx(u.morphology.mass_kg, rel=1e-6)
    with pytest.raises(AttributeError):
        u.model = first


def test_morphology_flag_is_not_a_dimension():
    assert "allow_unphysical" not in MORPHOLOGY_FIELDS
    assert "allow_unphysical" in {f.name for f in dataclasses.fields(Morphology)}


@pytest.mark.parametrize("key, value, reader", [("course_weights", {"solid": 1.0, "granular": 2.0}, "multi"),
                                                ("transition_distance_range_m", (0.4, 0.9), "multi"),
                                                ("transition_order", "granular_to_solid", "transition"),
                                                ("transition_distance_m", 0.7, "transition")])
@pytest.mark.parametrize("terrain", ["solid", "granular", "transition", "multi"])
def test_a_keyword_the_terrain_does_not_read_is_refused_not_ignored(terrain, key, value, reader):
    from terrainrun.config import ConfigError
    from terrainrun.envs.lizard import LizardEnv

    if terrain == reader:
        LizardEnv(terrain=terrain, **{key: value}).close()          # read there
        return
    with pytest.raises(ConfigError, match=rf"key '{key}' has value .* with terrain '{terrain}', which does not read"):
        LizardEnv(terrain=terrain, **{key: value})


def test_course_kwargs_drops_what_the_target_terrain_does_not_read():
    from terrainrun.envs.lizard import LizardEnv
    from terrainrun.envs.registration import TASK_KWARGS, course_kwargs

    multi = dict(TASK_KWARGS["terrainrun/LizardMultiTerrain-v5"], transition_distance_range_m=[0.3, 0.6])
    on_solid = course_kwargs(multi, "solid")
    assert on_solid["terrain"] == "solid" and "course_weights" not in on_solid
    assert "transition_distance_range_m" not in on_solid and "course_weights" in multi     # a new dict
    LizardEnv(**on_solid).close()
    assert course_kwargs(multi, "multi")["course_weights"] == multi["course_weights"]
    track = dict(TASK_KWARGS["terrainrun/LizardTransition-v5"], transition_order="granular_to_solid")
    assert course_kwargs(track, "transition")["transition_order"] == "granular_to_solid"
    on_bed = course_kwargs(track, "granular")
    assert "transition_order" not in on_bed and "transition_distance_m" not in on_bed
    LizardEnv(**on_bed).close()
