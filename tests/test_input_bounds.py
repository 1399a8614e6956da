"""Type and size bounds at every entry point (training YAML, sweep YAML, an agent's config.yaml,
env keywords, nested gait and morphology mappings, ``--env-kwargs KEY=VALUE``), settings that are
impossible together, and stepping a terminated episode. Every refusal is one short line naming
the key, the value and what is allowed, raised before any work."""
import math
import time
import tracemalloc
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from test_training_config import GOOD  # a minimal valid training block

from terrainrun.config import MAX_ECHO_CHARS, ConfigError, short_repr
from terrainrun.envs import cpg
from terrainrun.envs.lizard import MIN_CONTROL_STEPS_PER_CYCLE, LizardEnv, check_joint_settings
from terrainrun.envs.registration import ENV_IDS, TASK_KWARGS, task_kwargs
from terrainrun.envs.task import TaskConfig
from terrainrun.training.checkpoints import CheckpointError
from terrainrun.training.config import (
    MAX_YAML_BYTES,
    load_config,
    load_yaml_mapping,
    parse_env_kwargs,
    validate_block,
)

SOLID = "terrainrun/LizardSolid-v5"
MAX_LINE = 1200           # every message below is one line at most this long


def _one_line(err) -> str:
    msg = str(err.value if hasattr(err, "value") else err)
    assert "\n" not in msg and len(msg) <= MAX_LINE, msg[:2000]
    return msg


def _refused(fn, *args, match: str, exc=ConfigError, **kwargs) -> str:
    with pytest.raises(exc, match=match) as err:
        fn(*args, **kwargs)
    return _one_line(err)


def _file(tmp_path, text: str, name: str = "c.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


# ---------------------------------------------------------------- short_repr: bounded echoes
def test_echoed_values_are_bounded_without_building_the_whole_repr():
    assert short_repr("x" * 10_000).endswith("... (10000 chars)") and len(short_repr("x" * 10_000)) < 240
    assert short_repr(10**5000) == "<an integer of about 5001 digits>"      # repr() itself would raise
    assert short_repr(10**400) == "<an integer of 401 digits>"
    assert short_repr([-10**50]) == "[-<an integer of 51 digits>]"
    big = [list(range(1000))] * 100_000                                      # 10**8 items as a repr
    t = time.perf_counter()
    assert len(short_repr(big)) <= MAX_ECHO_CHARS + 3 and time.perf_counter() - t < 0.5
    loop = []
    loop.append(loop)
    assert short_repr(loop) == "[[[[...]]]]"
    assert short_repr(1.5) == "1.5" and short_repr("a\nb") == "'a\\nb'"


# ---------------------------------------------------------------- one YAML loader: aliases, keys, size
def _bomb(depth: int, width: int = 10) -> str:
    """An alias bomb ("billion laughs") under env_kwargs: ``width ** depth`` strings as it expands."""
    lines = [f"{SOLID}:", "  n_timesteps: 1000", "  env_kwargs:", "    alpah:",
             "    - &a0 [" + ", ".join(["xxxxxxxx"] * width) + "]"]
    lines += [f"    - &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]" for i in range(1, depth + 1)]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("depth", [5, 6, 7, 30])
def test_an_alias_bomb_is_refused_at_once_in_bounded_memory(tmp_path, depth):
    """Every depth is refused in the loader, in well under a second and a few MB, with one line
    (a bomb of depth 6 would expand to a 136 MB error line; depth 7 runs out of memory)."""
    path = _file(tmp_path, _bomb(depth))
    tracemalloc.start()
    t = time.perf_counter()
    try:
        msg = _refused(load_config, path, SOLID, match="expands \\(its aliases resolved\\) to more than 100000 values")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert time.perf_counter() - t < 5 and peak < 20e6, (peak, msg)
    assert "allowed: at most that" in msg and "(line " in msg


def test_reused_anchors_and_merge_keys_within_the_budget_still_work(tmp_path):
    text = (f"{SOLID}:\n  n_timesteps: 1000\n  n_steps: 128\n  batch_size: 64\n"
            "  policy_kwargs: {net_arch: {pi: &layers [64, 64], vf: *layers}}\n"
            "  env_kwargs:\n    <<: &common {randomize_morphology: true}\n    alpha: 2.0e+5\n")
    cfg = load_config(_file(tmp_path, text), SOLID)
    assert cfg["policy_kwargs"]["net_arch"] == {"pi": [64, 64], "vf": [64, 64]}
    assert cfg["env_kwargs"] == {"randomize_morphology": True, "alpha": 2.0e5}


@pytest.mark.parametrize("text, fragment", [
    ("a: &a [*a]\n", "refers to a node that contains it"),
    ("a: " + "[" * 100 + "]" * 100 + "\n", "nested more than 64 deep"),
    ("a: " + "[" * 5000 + "]" * 5000 + "\n", "nested"),
    ("a: " + "9" * 500 + "\n", "an integer of 500 digits; allowed: at most 400 digits"),
    ("1: x\n", "key 1 of type int is not text; allowed: text keys \\(quote it: '1'\\)"),
    ("true: x\n", "key True of type bool is not text"),
    ("? [a, b]\n: x\n", "key \\['a', 'b'\\] of type list is not text"),
    ("a: 1\na: 2\n", "duplicate key 'a' \\(first at line 1\\)"),
])
def test_the_loader_refuses_with_one_line(tmp_path, text, fragment):
    _refused(load_yaml_mapping, _file(tmp_path, text), match=fragment)


def test_a_file_too_large_is_refused_before_it_is_read(tmp_path):
    path = _file(tmp_path, "a: [" + "0, " * (MAX_YAML_BYTES // 3 + 10) + "0]\n")
    _refused(load_yaml_mapping, path, match=f"allowed: at most {MAX_YAML_BYTES} bytes")


@pytest.mark.parametrize("text, fragment", [                      # non-text keys at each level of the file
    ("1: {n_timesteps: 1}\n", "key 1 of type int is not text"),
    (f"{SOLID}: {{n_timesteps: 1000, 5: 1}}\n", "key 5 of type int is not text"),
    (f"{SOLID}: {{n_timesteps: 1000, env_kwargs: {{null: 1}}}}\n", "key None of type NoneType is not text"),
    (f"{SOLID}: {{n_timesteps: 1000}}\nterrainrun: {{{SOLID}: {{1.5: 3}}}}\n", "key 1.5 of type float"),
    (f"{SOLID}: {{n_timesteps: 1000, env_kwargs: {{morphology: {{2: 0.01}}}}}}\n", "key 2 of type int"),
])
def test_non_text_keys_in_the_training_file(tmp_path, text, fragment):
    _refused(load_config, _file(tmp_path, text), SOLID, match=fragment)


# ---------------------------------------------------------------- numbers: too large, booleans, text
@pytest.mark.parametrize("block, fragment", [
    ({**GOOD, "n_timesteps": 10**400}, "'n_timesteps' has value <an integer of 401 digits>; allowed: .*1e12"),
    ({**GOOD, "n_timesteps": 10**13},
     "'n_timesteps' has value 10000000000000; allowed: a finite number in \\[1, 1e12\\]"),
    ({**GOOD, "env_kwargs": {"alpha": 10**400}}, "'alpha' has value <an integer of 401 digits>"),
    ({**GOOD, "env_kwargs": {"alpha": 10**350}}, "'alpha' has value <an integer"),
    ({**GOOD, "env_kwargs": {"alpha": float("1e400")}}, "'alpha' has value inf"),
    ({**GOOD, "env_kwargs": {"flip_cos_threshold": 10**400}}, "'flip_cos_threshold' has value <an integer"),
    ({**GOOD, "env_kwargs": {"cpg_duty_factor": -10**400}}, "'cpg_duty_factor' has value -<an integer"),
    ({**GOOD, "env_kwargs": {"morphology": {"mass_kg": 10**400}}}, "morphology key 'mass_kg' has value <an integer"),
    ({**GOOD, "ppo": {**GOOD["ppo"], "learning_rate": 10**400}}, "'learning_rate' has value <an integer"),
])
def test_numbers_too_large_for_a_float_are_clear_errors(block, fragment):
    _refused(validate_block, SOLID, block, "test", match=fragment)


@pytest.mark.parametrize("value", [
    {"solid": "1e3"}, {"solid": "1.0"}, {"solid": True}, {"solid": 1.0, "granular": False},
    {"solid": 10**400}, {"solid": 1e7}, {"solid": float("nan")}, {"solid": -1.0}, {"solid": 0.0},
    {1: 1.0}, {"sand": 1.0}, ["solid"], {"solid": [1.0]},
])
def test_course_weights_are_numbers_never_booleans_or_text(value):
    msg = _refused(gym.make, "terrainrun/LizardMultiTerrain-v5", course_weights=value,
                   match="key 'course_weights' has value .*; allowed: None .*not true/false or text")
    assert short_repr(value)[:40] in msg


@pytest.mark.parametrize("value", [
    (True, 1.0), [0.3, True], ["0.3", 1.0], (0.3, "1e3"), (0.3, 10**400), (0.3, 50.0), (0.3, 49.9, 1.0),
    (1.0, 0.3), (0.0, 1.0), [], "0.3,1.0",
])
def test_transition_ranges_are_numbers_within_the_track(value):
    _refused(gym.make, "terrainrun/LizardMultiTerrain-v5", transition_distance_range_m=value,
             match="key 'transition_distance_range_m' has value .*; allowed: \\(lo, hi\\), numbers .* hi < 50")


def test_a_range_just_inside_the_track_builds():
    env = gym.make("terrainrun/LizardMultiTerrain-v5", transition_distance_range_m=(0.3, 49.99))
    env.reset(seed=0)            # just inside: builds
    env.close()


# ---------------------------------------------------------------- gait mappings
def _gait(**changes):
    return {**cpg.load_gait("solid"), **changes}


def _joints(**changes):
    return _gait(joints={**cpg.load_gait("solid")["joints"], **changes})


@pytest.mark.parametrize("gait, fragment", [
    (_gait(frequency_hz=7.5), "unknown key 'frequency_hz' with value 7.5; allowed keys: frequency_Hz"),
    (_gait(comment="x"), "unknown key 'comment'"),
    ({**_gait(), 5: 1}, "unknown key 5 with value 1"),
    (_gait(frequency_Hz="7.5"), "has frequency_Hz '7.5'; allowed: a finite number in \\(0, 30\\] Hz"),
    (_gait(frequency_Hz=True), "has frequency_Hz True"),
    (_gait(frequency_Hz=10**400), "has frequency_Hz <an integer"),
    (_gait(frequency_Hz=31.0), "has frequency_Hz 31.0"),
    (_gait(duty_factor="0.5"), "key 'duty_factor' has value '0.5'; allowed: a number in \\(0, 1\\)"),
    (_gait(duty_factor=False), "key 'duty_factor' has value False"),
    (_gait(joints=[1, 2]), "key 'joints' has value \\[1, 2\\]; allowed: a mapping"),
    (_gait(joints="knee"), "key 'joints' has value 'knee'"),
    (_gait(source=3), "key 'source' has value 3; allowed: str"),
    (_gait(worst_residual=True), "key 'worst_residual' has value True"),
    (_joints(knee=[True, 0.0, 0.0]), "\\['knee'\\] has value \\[True, 0.0, 0.0\\]; allowed: .*not true/false or text"),
    (_joints(knee=["0.1", 0.0, 0.0]), "\\['knee'\\] has value \\['0.1', 0.0, 0.0\\]"),
    (_joints(knee=[1e3, 0.0, 0.0]), "\\['knee'\\] has value \\[1000.0, 0.0, 0.0\\]; allowed: .*6.283\\] rad"),
    (_joints(knee=[0.0, 0.0]), "\\['knee'\\] has value \\[0.0, 0.0\\]"),
    (_joints(knee="abc"), "\\['knee'\\] has value 'abc'"),
    (_joints(tail=[0.0, 0.0, 0.0]), "unknown \\[\"'tail'\"\\]"),
    ({k: v for k, v in _gait().items() if k != "joints"}, "missing key 'joints'"),
])
def test_gait_mappings_are_checked_key_by_key(gait, fragment):
    _refused(cpg.load_gait, gait, match=fragment, exc=ValueError)
    _refused(LizardEnv, cpg_gait=gait, match="key 'cpg_gait'")                   # and the env says so
    _refused(validate_block, SOLID, {**GOOD, "env_kwargs": {"cpg_gait": gait}}, "test", match="cpg_gait")


def test_every_preset_gait_loads_under_the_strict_check():
    for name in cpg.GAIT_PRESETS:
        cpg.load_gait(name)


# ---------------------------------------------------------------- morphology mappings
@pytest.mark.parametrize("morph, fragment", [
    ({1: 0.01}, "morphology key 1 of type int is not text"),
    ({"mass_kg": "0.011"}, "morphology key 'mass_kg' has value '0.011'; allowed: a finite number"),
    ({"mass_kg": True}, "morphology key 'mass_kg' has value True"),
    ({"mass_kg": 10**400}, "morphology key 'mass_kg' has value <an integer"),
    ({"x" * 5000: 1.0}, "unknown morphology key\\(s\\) \\[\"'xxxx"),
])
def test_morphology_mappings(morph, fragment):
    msg = _refused(gym.make, SOLID, morphology=morph, match=fragment)
    assert len(msg) < 1000


# ---------------------------------------------------------------- counts
@pytest.mark.parametrize("block, fragment", [
    ({**GOOD, "ppo": {**GOOD["ppo"], "n_epochs": 10**12}},
     "'n_epochs' has value 1000000000000; allowed: an integer in \\[1, 10000\\]"),
    ({**GOOD, "ppo": {"n_steps": 10**11, "batch_size": 64}},
     "'n_steps' has value 100000000000; allowed: an integer in \\[1, 1048576\\]"),
    ({**GOOD, "ppo": {"n_steps": 10**9, "batch_size": 64}}, "'n_steps' has value 1000000000"),
    ({**GOOD, "ppo": {"n_steps": 128, "batch_size": 10**9}},
     "'batch_size' has value 1000000000; allowed: an integer in \\[2, 1048576\\]"),
    ({**GOOD, "n_envs": 256, "ppo": {"n_steps": 8192, "batch_size": 64}},
     "= 2097152 steps per rollout; allowed: n_steps x n_envs <= 1048576"),
    ({**GOOD, "n_envs": 257}, "'n_envs' has value 257; allowed: an integer in \\[1, 256\\]"),
    ({**GOOD, "eval_freq": 10**13}, "'eval_freq' has value 10000000000000; allowed: an integer in \\[1, 1e12\\]"),
    ({**GOOD, "checkpoint_freq": 10**13}, "'checkpoint_freq' has value"),
    ({**GOOD, "n_eval_episodes": 1001}, "'n_eval_episodes' has value 1001; allowed: an integer in \\[1, 1000\\]"),
    ({**GOOD, "eval_episode_steps": 10**7},
     "'eval_episode_steps' has value 10000000; allowed: an integer in \\[1, 1e6\\]"),
    ({**GOOD, "episode_steps": 10**7}, "'episode_steps' has value 10000000; allowed: null .* \\[1, 1e6\\]"),
    ({**GOOD, "torch_threads": 10**4}, "'torch_threads' has value 10000; allowed: an integer in \\[1, 256\\]"),
    ({**GOOD, "ppo": {**GOOD["ppo"], "sde_sample_freq": 10**9}}, "'sde_sample_freq' has value 1000000000"),
    ({**GOOD, "policy_kwargs": {"net_arch": [64] * 17}}, "allowed: a list of at most 16 layer sizes"),
    ({**GOOD, "policy_kwargs": {"net_arch": {"pi": [10**6]}}}, "net_arch\\['pi'\\] has value \\[1000000\\]"),
    ({**GOOD, "n_envs": "2"}, "'n_envs' has value '2' of type str"),
    ({**GOOD, "n_envs": True}, "'n_envs' has value True of type bool"),
])
def test_counts_have_the_command_lines_limits(block, fragment):
    _refused(validate_block, SOLID, block, "test", match=fragment)


def test_every_shipped_training_file_is_within_the_bounds():
    from terrainrun.training.stages import load_stages, staged_env_ids

    paths = sorted((Path(__file__).resolve().parents[1] / "configs" / "ppo").glob("*.yaml"))
    assert len(paths) >= 2                                   # lizard.yaml and the multi-terrain stages
    staged = 0
    for path in paths:
        data = yaml.safe_load(path.read_text())
        for env_id in data:
            if env_id != "terrainrun":
                load_config(path, env_id)
        for env_id in staged_env_ids(path):                  # every stage within the same bounds
            staged += len(load_stages(path, env_id).stages)
    assert staged >= 8


# ---------------------------------------------------------------- settings impossible together
def test_the_control_rate_must_sample_the_oscillator():
    msg = _refused(gym.make, SOLID, frame_skip=100,
                   match="keys 'timestep_s' 0.0005 s x 'frame_skip' 100 give a 20 Hz control rate, 1.71 control"
                         " steps per cycle .*the 'cpg_gait' frequency_Hz 7.8 Hz .* allowed: at least 5 steps per cycle")
    assert "frame_skip <= 34" in msg
    _refused(gym.make, SOLID, cpg_frequency_Hz=30.0,                                 # 45 Hz at its fastest, 200 Hz
             match="4.44 control steps per cycle .*'cpg_frequency_Hz' 30 Hz")
    _refused(gym.make, SOLID, timestep_s=0.002, frame_skip=30, match="give a 16.67 Hz control rate")
    _refused(validate_block, SOLID, {**GOOD, "env_kwargs": {"frame_skip": 100}}, "test",
             match="env_kwargs \\(over terrainrun/LizardSolid-v5's task keywords\\): keys 'timestep_s'")
    _refused(validate_block, SOLID, {**GOOD, "env_kwargs": {"cpg_frequency_range": 0.9, "cpg_frequency_Hz": 25.0}},
             "test", match="control steps per cycle")
    gym.make(SOLID, frame_skip=100, action_mode="direct").close()     # direct: the oscillator drives nothing
    gym.make(SOLID, frame_skip=34).close()                           # 5.0 steps per cycle: allowed


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_every_registered_task_passes_the_joint_checks_with_margin(env_id):
    check_joint_settings(task_kwargs(env_id))
    kw = {**TaskConfig().kwargs(), **task_kwargs(env_id)}
    gait = cpg.load_gait(kw["cpg_gait"])
    dt = kw["timestep_s"] * kw["frame_skip"]
    assert 1 / (dt * gait["frequency_Hz"] * (1 + kw["cpg_frequency_range"])) > 3 * MIN_CONTROL_STEPS_PER_CYCLE


def test_a_fixed_morphology_with_randomize_morphology_is_refused():
    _refused(gym.make, SOLID, morphology={"mass_kg": 0.011}, randomize_morphology=True,
             match="key 'morphology' has value \\{'mass_kg': 0.011\\} with 'randomize_morphology' True")
    _refused(validate_block, SOLID, {**GOOD, "env_kwargs": {"randomize_morphology": True,
                                                             "morphology": {"mass_kg": 0.011}}}, "test",
             match="randomize_morphology")


def test_a_critic_warmup_as_long_as_the_run_is_refused():
    _refused(validate_block, SOLID, {**GOOD, "critic_warmup_timesteps": 1000}, "test",
             match="'critic_warmup_timesteps' has value 1000 with n_timesteps 1000: the policy would never train")
    validate_block(SOLID, {**GOOD, "critic_warmup_timesteps": 999}, "test")


def test_task_kwargs_overrides_must_be_a_mapping_of_text_keys():
    _refused(task_kwargs, SOLID, [("alpha", 1.0)], match="allowed: a mapping of keyword \\(text\\) -> value")
    _refused(task_kwargs, SOLID, {1: 2}, match="allowed: a mapping")
    assert task_kwargs(SOLID, {"alpha": 2e5})["alpha"] == 2e5 and TASK_KWARGS[SOLID].get("alpha") is None


# ---------------------------------------------------------------- --env-kwargs KEY=VALUE
@pytest.mark.parametrize("pairs, fragment", [
    (["alpha=2.0e+5", "alpha=3.0e+5"], "--env-kwargs key 'alpha' is given twice \\(item 1: 'alpha=2.0e\\+5', item 2"),
    (["frame_skip=10", "alpha=2.0e+5", " frame_skip =20"], "key 'frame_skip' is given twice"),
    (["=3"], "has no key"),
    (["alpha"], "is not of the form key=value"),
    (["course_weights={1: 2.0}"], "key 1 of type int is not text"),
    (["course_weights={solid: '1e3'}"], "'course_weights' has value \\{'solid': '1e3'\\}"),
    (["course_weights={solid: yes}"], "'course_weights' has value \\{'solid': True\\}"),
    (["alpha=" + "9" * 500], "an integer of 500 digits"),
    (["alpha=" + "9" * 350], "'alpha' has value <an integer of 350 digits>"),
    (["alpha=1.0e+400"], "'alpha' has value inf"),
    (["alpha=[&a [x,x,x,x,x,x,x,x,x,x], &b [*a,*a,*a,*a,*a,*a,*a,*a,*a,*a], &c [*b,*b,*b,*b,*b,*b,*b,*b,*b,*b],"
      " &d [*c,*c,*c,*c,*c,*c,*c,*c,*c,*c], &e [*d,*d,*d,*d,*d,*d,*d,*d,*d,*d], [*e,*e,*e,*e,*e,*e,*e,*e,*e]]"],
     "expands \\(its aliases resolved\\)"),
    (["alpha=" + "x" * 100_000], "has a value of 100000 characters; allowed: at most 65536"),
    ([f"k{i}=1" for i in range(300)], "has 300 items; allowed: at most 256"),
])
def test_cli_key_value_pairs(pairs, fragment):
    _refused(parse_env_kwargs, pairs, match=fragment)


def test_cli_duplicate_key_fails_before_any_work(tmp_path, capsys):
    from terrainrun.cli.main import main
    out = tmp_path / "runs"
    assert main(["train", "--env-kwargs", "alpha=2.0e+5", "alpha=3.0e+5", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "key 'alpha' is given twice" in err and "allowed: each key once" in err
    assert not out.exists()
    assert main(["train", "--env-kwargs", "frame_skip=100", "--out", str(out)]) == 2
    assert "control steps per cycle" in capsys.readouterr().err and not out.exists()


# ---------------------------------------------------------------- an agent's config.yaml
def _agent_cfg(tmp_path, text: str):
    d = tmp_path / "agent"
    d.mkdir(exist_ok=True)
    (d / "config.yaml").write_text(text.format(ENV=SOLID))
    return d


@pytest.mark.parametrize("text, fragment", [
    ("{ENV}: {{n_timesteps: 1000, normalize: 'no'}}\nseed: 0\n", "'normalize' has value 'no' of type str"),
    ("{ENV}: {{n_timesteps: 1000, normalize: 1}}\nseed: 0\n", "'normalize' has value 1 of type int"),
    ("{ENV}: {{n_timesteps: 1000, n_envs: '2'}}\nseed: 0\n", "'n_envs' has value '2' of type str"),
    ("{ENV}: {{n_timesteps: 1000, colour: blue}}\nseed: 0\n", "unknown key 'colour'"),
    ("{ENV}: {{n_timesteps: 1000, ppo: {{n_epochs: 1000000000000}}}}\nseed: 0\n", "'n_epochs' has value"),
    ("{ENV}: {{n_timesteps: 1000, env_kwargs: {{alpah: 1.0}}}}\nseed: 0\n", "unknown key 'alpah'"),
    ("{ENV}: {{n_timesteps: 1000, env_kwargs: {{frame_skip: 100}}}}\n", "control steps per cycle"),
    ("{ENV}: {{n_timesteps: 1000}}\nseed: '3'\n", "key 'seed' has value '3'; allowed: an integer"),
    ("{ENV}: {{n_timesteps: 1000}}\nseed: true\n", "key 'seed' has value True"),
    ("{ENV}: {{n_timesteps: 1000}}\nseed: 0\nnotes: hi\n", "unknown key 'notes' with value 'hi'"),
    ("{ENV}: {{n_timesteps: 1000}}\n7: 0\n", "key 7 of type int is not text"),
    ("{ENV}: {{n_timesteps: 1000, 3: x}}\n", "key 3 of type int is not text"),
])
def test_an_agents_config_is_checked_before_anything_is_loaded(tmp_path, text, fragment):
    from terrainrun.training.agents import inspect_agent
    d = _agent_cfg(tmp_path, text)            # no model.zip: the config fails first
    _refused(inspect_agent, d, match=fragment, exc=(ConfigError, CheckpointError))


def test_the_shipped_agents_configs_pass():
    from pathlib import Path

    from terrainrun.training.agents import _agent_block
    for d in sorted(Path("agents").iterdir()):
        if d.is_dir():
            assert _agent_block(d)[0] in ENV_IDS


# ---------------------------------------------------------------- sweep YAML
@pytest.mark.parametrize("raw, fragment", [
    ({"agent": "a", "morphology": {"hind_foot_area_m2": [True]}}, "has value \\[True\\]; allowed: .*not true/false"),
    ({"agent": "a", "morphology": {"hind_foot_area_m2": ["2"]}}, "has value \\['2'\\]"),
    ({"agent": "a", "morphology": {"hind_foot_area_m2": [10**400]}}, "has value \\[<an integer"),
    ({"agent": "a", "morphology": {"hind_foot_area_m2": [1e3]}}, "numbers in \\(0, 100\\]"),
    ({"agent": "a", "morphology": {5: [1.0]}}, "morphology key 5 is not a Morphology field"),
    ({"agent": "a", 5: 1}, "unknown key\\(s\\) 5"),
    ({"agent": "a", "n_timesteps": 1000},
     "key 'n_timesteps' has value 1000 with kind 'evaluate', which does not read it"),
    ({"kind": "train", "agent": "a"}, "key 'agent' has value 'a' with kind 'train'"),
    ({"kind": "train", "n_timesteps": 10**10},
     "'n_timesteps' has value 10000000000; allowed: an integer in \\[1, 1e9\\]"),
    ({"kind": "train", "n_timesteps": 10**400}, "'n_timesteps' has value <an integer"),
    ({"agent": "a", "seconds": 10**400}, "'seconds' has value <an integer"),
    ({"agent": "a", "terrains": [["solid"]]}, "'terrains' has value \\['solid'\\]; allowed: one of"),
    ({"agent": "x" * 10_000}, "'agent' is required .* got 'xxxx.*\\(10000 chars\\)"),
    ({"agent": "a", "morphology": {"mass_kg": [1, 1.0]}}, "has value \\[1, 1.0\\]; allowed: a non-empty list of"
                                                         " distinct numbers"),
])
def test_sweep_values(raw, fragment):
    from terrainrun.experiments.sweep import validate_sweep
    _refused(validate_sweep, raw, match=fragment)


def test_sweep_file_with_non_text_keys_or_an_alias_bomb(tmp_path):
    from terrainrun.experiments.sweep import load_sweep
    _refused(load_sweep, _file(tmp_path, "agent: a\n1: 2\n"), match="key 1 of type int is not text")
    bomb = "agent: a\nmorphology:\n  hind_foot_area_m2: [&a0 [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]"
    bomb += "".join(f", &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 8)) + "]\n"
    _refused(load_sweep, _file(tmp_path, bomb), match="expands")


# ---------------------------------------------------------------- a terminated episode
def _terminated_env(**kwargs):
    env = gym.make(SOLID, max_joint_speed_rad_per_s=1e-3, **kwargs)    # every step "diverges"
    env.reset(seed=0)
    _, _, term, trunc, info = env.step(np.zeros(env.action_space.shape))
    assert term and not trunc and info["sim_unstable"]
    return env


def test_stepping_a_terminated_episode_raises_until_reset():
    env = _terminated_env()
    for target in (env, env.unwrapped):
        with pytest.raises(gym.error.ResetNeeded, match="called after the episode terminated \\(the simulation became"
                                                         " unstable: joint .*\\) without reset\\(\\)") as err:
            target.step(np.zeros(env.action_space.shape))
        _one_line(err)
    env.reset(seed=1)
    _, _, term, _, info = env.step(np.zeros(env.action_space.shape))    # a new episode steps again (and,
    assert term and info["sim_unstable"]                                # at this speed limit, ends again)
    env.close()


def test_a_flip_terminates_and_the_next_step_raises():
    env = gym.make(SOLID).unwrapped
    env.reset(seed=0)
    q, v = env.data.qpos.copy(), env.data.qvel.copy()
    q[3:7] = [0.0, 1.0, 0.0, 0.0]                                       # upside down
    env.sim.reset_state(q, v)
    _, r, term, _, info = env.step(np.zeros(env.action_space.shape))
    assert term and info["flipped"] and info["reward_fall"] == -env.task.reward.scales.fall_penalty
    with pytest.raises(gym.error.ResetNeeded, match="terminated \\(the trunk flipped\\)"):
        env.step(np.zeros(env.action_space.shape))                     # no second fall penalty, silently
    import pickle
    pickle.loads(pickle.dumps(env)).close()                              # the episode is over: copying is allowed
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape))


def test_truncation_is_the_wrappers_and_the_env_may_go_on():
    env = gym.make(SOLID, max_episode_steps=2)
    env.reset(seed=0)
    flags = [env.step(np.zeros(env.action_space.shape))[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, True), (False, True)]
    env.close()


def test_vector_envs_reset_a_terminated_env_themselves():
    from stable_baselines3.common.vec_env import DummyVecEnv
    venv = DummyVecEnv([lambda: gym.make(SOLID, max_joint_speed_rad_per_s=1e-3)] * 2)
    venv.reset()
    for _ in range(3):
        _, _, dones, infos = venv.step(np.zeros((2, 15)))
        assert all(dones) and all(i["sim_unstable"] for i in infos)
    venv.close()
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(SOLID, max_joint_speed_rad_per_s=1e-3)] * 2)
    sync.reset(seed=0)
    for _ in range(4):           # next-step autoreset: a terminated sub-env is reset, not stepped
        sync.step(np.zeros((2, 15), np.float32))
    sync.close()


def test_the_docstring_says_so():
    doc = LizardEnv.__doc__
    assert "A terminated episode is over: ``step()`` after it raises ``gymnasium.error.ResetNeeded``" in doc
    assert "MIN_CONTROL_STEPS_PER_CYCLE" in doc and math.isclose(MIN_CONTROL_STEPS_PER_CYCLE, 5)


def test_env_kwargs_given_in_two_flags_are_one_list_and_a_repeated_key_is_refused(capsys, tmp_path):
    from terrainrun.cli.main import main

    argv = ["train", "--env", "terrainrun/LizardSolid-v5", "--n-timesteps", "10", "--out", str(tmp_path / "r"),
            "--env-kwargs", "alpha=3e5", "--env-kwargs", "fall_penalty=5", "alpha=4e5"]
    assert main(argv) == 2
    assert "--env-kwargs key 'alpha' is given twice" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_numeric_text_gets_the_hint_that_fits_it(tmp_path):
    """'1e5' is YAML 1.1's text for an exponent without a point; ' 5 ' (quoted) is just text."""
    from terrainrun.training.config import load_config
    head = f"{SOLID}:\n  n_timesteps: 256\n"
    msg = _refused(load_config, _file(tmp_path, head + "  gamma: ' 0.9 '\n"), SOLID, match="key 'gamma'")
    assert "text, not a number" in msg and "exponent" not in msg
    msg = _refused(load_config, _file(tmp_path, head + "  gamma: 9e-1\n"), SOLID, match="key 'gamma'")
    assert "exponent without a decimal point" in msg
