"""A training in stages as one file (``terrainrun.training.stages``): configs/ppo/multiterrain.yaml's
stages resolve to the settings each stage of the shipped agent trained with, its dry run lists
them, bad stages are one-line errors before any work, and a sequence skips its finished stages
and resumes the others."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from terrainrun.cli.main import main
from terrainrun.training.stages import PREVIOUS, load_stages

ROOT = Path(__file__).resolve().parents[1]
FILE = "configs/ppo/multiterrain.yaml"
ENV_ID = "terrainrun/LizardMultiTerrain-v5"


@pytest.fixture
def at_root(monkeypatch):
    """The stages' paths (the config, agents/) are relative to the repository root, as the CLI's."""
    monkeypatch.chdir(ROOT)


def _resolved(n_timesteps, ppo, env_kwargs, **own):
    return {"n_envs": 2, "normalize": {"gamma": 0.995}, "policy": "MlpPolicy",
            "policy_kwargs": {"log_std_init": -1.5, "net_arch": {"pi": [256, 256], "vf": [256, 256]}},
            "ppo": {"gamma": 0.995, "gae_lambda": 0.95, "n_epochs": 10, "clip_range": 0.2, **ppo},
            "env_kwargs": env_kwargs, "vec_env": "subproc", "torch_threads": 1, "critic_warmup_timesteps": 0,
            "episode_steps": None, "stop_at_speed_m_per_s": None, "n_timesteps": n_timesteps, "n_eval_episodes": 8,
            "eval_episode_steps": 800, **own}


_RANDOM = {"randomize_morphology": True}
_MIX2 = {"solid": 1.0, "granular": 1.0, "solid_to_granular": 1.0, "granular_to_solid": 2.0}
_MIX4 = {"solid": 1.0, "granular": 1.0, "solid_to_granular": 1.0, "granular_to_solid": 4.0}
_SLOW = {"n_steps": 2048, "batch_size": 256, "learning_rate": 1.0e-4}
_FAST = {"n_steps": 4096, "batch_size": 512, "learning_rate": 5.0e-5}
# Literal values copied from the per-stage files this file replaced (configs/ppo/multiterrain_<stage>.yaml,
# each resolved by load_config), with what the stage script passed on the command line: --n-envs 2 for
# every stage (n_envs 2 above) and --n-timesteps 752000 for the edge stage (its file said 1000000).
STAGE_BLOCKS = {
    "crossing": _resolved(500000, _SLOW, {**_RANDOM, "course_weights": {"granular_to_solid": 1.0}},
                          eval_freq=25000, checkpoint_freq=50000, critic_warmup_timesteps=100000),
    "edge": _resolved(752000, _SLOW, {**_RANDOM, "course_weights": {"granular_to_solid": 1.0},
                                      "transition_distance_range_m": [0.3, 0.6]},
                      episode_steps=240, eval_freq=50000, checkpoint_freq=125000, critic_warmup_timesteps=50000),
    "all": _resolved(300000, _SLOW, _RANDOM, eval_freq=50000, checkpoint_freq=100000, critic_warmup_timesteps=50000),
    "speed": _resolved(800000, _FAST, {**_RANDOM, "course_weights": _MIX2},
                       eval_freq=100000, checkpoint_freq=100000, critic_warmup_timesteps=50000),
    "wide": _resolved(600000, _FAST, {**_RANDOM, "course_weights": _MIX2, "morphology_sd_scale": 1.5},
                      eval_freq=100000, checkpoint_freq=100000, critic_warmup_timesteps=50000),
    "wide_edge": _resolved(400000, _FAST, {**_RANDOM, "course_weights": _MIX4, "morphology_sd_scale": 1.5,
                                           "transition_distance_range_m": [0.3, 0.6]},
                           eval_freq=100000, checkpoint_freq=100000, critic_warmup_timesteps=50000),
    "polish": _resolved(400000, {"n_steps": 8192, "batch_size": 1024, "learning_rate": 2.0e-5},
                        {**_RANDOM, "course_weights": _MIX4, "morphology_sd_scale": 1.5,
                         "transition_distance_range_m": [0.3, 0.6]},
                        eval_freq=100000, checkpoint_freq=100000, critic_warmup_timesteps=0),
}
# (name, seed, init_from, the model it passes on, optional): the stage script's order, seeds and
# `evaluate --ship --which` of each stage, and docs/training.md's eighth stage (from the shipped agent)
SEQUENCE = [("student", 2, None, "final", False), ("crossing", 59, PREVIOUS, "final", False),
            ("edge", 67, PREVIOUS, "best", False), ("all", 73, PREVIOUS, "final", False),
            ("speed", 91, PREVIOUS, "checkpoint_500000", False), ("wide", 95, PREVIOUS, "checkpoint_200000", False),
            ("wide_edge", 97, PREVIOUS, "final", False),
            ("polish", 99, "agents/LizardMultiTerrain-v5", "final", True)]


@pytest.mark.parametrize("name", list(STAGE_BLOCKS))
def test_each_stage_resolves_to_the_settings_it_trained_with(name):
    assert load_stages(ROOT / FILE).stage(name).block == STAGE_BLOCKS[name]


def test_the_stages_order_seeds_starts_and_models():
    family = load_stages(ROOT / FILE)
    assert family.env_id == ENV_ID
    assert [(s.name, s.seed, s.init_from, s.passes_on, s.optional) for s in family.stages] == SEQUENCE
    student = family.stage("student")
    assert student.kind == "distill" and student.distill == {"iterations": 6, "episodes": 32}
    assert [s.name for s in family.sequence()] == [s[0] for s in SEQUENCE if not s[4]]


def test_the_last_stage_trains_the_shipped_agents_block():
    from terrainrun.training.config import validate_block

    shipped = yaml.safe_load((ROOT / "agents/LizardMultiTerrain-v5/config.yaml").read_text())
    assert shipped["seed"] == 97
    assert load_stages(ROOT / FILE).stage("wide_edge").block == validate_block(ENV_ID, shipped[ENV_ID], "agent")


def test_the_block_without_stages_is_what_rl_zoo_and_plain_train_read():
    from terrainrun.training.config import load_config, zoo_hyperparameters

    cfg = load_config(ROOT / FILE, ENV_ID)
    assert cfg == STAGE_BLOCKS["all"] and "stages" not in cfg
    raw = yaml.safe_load((ROOT / FILE).read_text())
    assert zoo_hyperparameters(cfg) == raw[ENV_ID]           # Zoo's block, as written


# ---------------------------------------------------------------- the dry run
def test_dry_run_prints_each_stage_and_writes_nothing(at_root, tmp_path, capsys):
    """Every stage of the sequence: its one-stage command (which parses), state, start, changes and
    resolved block; the optional stage named; nothing written."""
    from terrainrun.cli.main import build_parser

    out = tmp_path / "work"
    assert main(["train", "--config", FILE, "--stages", "--dry-run", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert not out.exists()
    assert lines[0].startswith(f"terrainrun train: 7 stage(s) of {ENV_ID} from {FILE} into {out}")
    heads = [line for line in lines if line.startswith("stage ")]
    assert [h.split()[2].rstrip(":") for h in heads] == [s[0] for s in SEQUENCE]
    assert heads[-1] == "stage 8/8 polish: optional, not in the sequence (--stage polish runs it)"
    commands = [h.split(": to run: ", 1)[1].split() for h in heads[:-1]]
    assert commands[0] == ["terrainrun", "distill", "--env", ENV_ID, "--iterations", "6", "--episodes", "32",
                           "--seed", "2", "--out", str(out / "1_student")]
    for (name, *_), cmd in zip(SEQUENCE[1:7], commands[1:]):
        assert cmd == ["terrainrun", "train", "--config", FILE, "--stage", name, "--out", str(out)]
        build_parser().parse_args(cmd[1:])
    text = "\n".join(lines)
    assert f"  init from: {out}/2_crossing_agent/LizardMultiTerrain-v5 (the final model of stage crossing)" in text
    assert f"  init from: {out}/3_edge_agent/LizardMultiTerrain-v5 (the best model of stage edge)" in text
    assert f"  passes on: checkpoint_500000 -> {out}/5_speed_agent/LizardMultiTerrain-v5" in text
    assert "  changes: none (the block as it is)" in text                      # the stage `all`
    configs = [yaml.safe_load(line.split("config: ", 1)[1]) for line in lines if line.startswith("  config: ")]
    assert configs == [STAGE_BLOCKS[s[0]] for s in SEQUENCE[1:7]]
    assert lines[-1] == f"the agent: {out}/7_wide_edge_agent/LizardMultiTerrain-v5"


def test_dry_run_of_one_stage_needs_the_agent_it_starts_from(at_root, tmp_path, capsys):
    out = tmp_path / "work"
    assert main(["train", "--config", FILE, "--stage", "polish", "--dry-run", "--out", str(out)]) == 0
    assert "init from: agents/LizardMultiTerrain-v5" in capsys.readouterr().out
    assert main(["train", "--config", FILE, "--stage", "edge", "--dry-run", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "init_from 'previous' is the agent of stage 'crossing'" in err[0]
    assert "which does not exist; allowed: run the stages before it first" in err[0] and not out.exists()


def test_dry_run_of_a_plain_training_prints_its_block(at_root, tmp_path, capsys):
    out = tmp_path / "runs"
    assert main(["train", "--env", "terrainrun/LizardSolid-v5", "--seed", "3", "--dry-run", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"terrainrun train: would train terrainrun/LizardSolid-v5, seed 3, into {out}/ppo")
    from terrainrun.training.config import load_config
    assert yaml.safe_load(lines[1].split("config: ", 1)[1]) == load_config("configs/ppo/lizard.yaml",
                                                                           "terrainrun/LizardSolid-v5")
    assert not out.exists()


# ---------------------------------------------------------------- bad input: one line, before any work
BASE = {"n_timesteps": 256, "n_envs": 1, "policy": "MlpPolicy", "n_steps": 128, "batch_size": 64}


def _family(tmp_path, stages, env_id="terrainrun/LizardSolid-v5", **own) -> str:
    path = tmp_path / "family.yaml"
    path.write_text(yaml.safe_dump({env_id: BASE, "terrainrun": {env_id: {"eval_freq": 128, **own,
                                                                          "stages": stages}}}, sort_keys=False))
    return str(path)


@pytest.mark.parametrize("stages, fragment", [
    ([{"name": "a", "seed": 1, "lerning_rate": 1.0e-3}],
     r"stage 'a': unknown key 'lerning_rate' with value 0.001 \(did you mean 'learning_rate'\?\); allowed: the"
     r" stage's name, seed, init_from, passes_on, distill, optional, or a key of the block it changes \(.*n_steps"),
    ([{"name": "a", "seed": 1, "init_from": 3}],
     r"stage 'a': key 'init_from' has value 3; allowed: 'previous' \(the agent the stage before passes on\) or the"
     r" path of an agent directory"),
    ([{"name": "a", "seed": 1, "init_from": PREVIOUS}],
     r"stage 'a' key 'init_from' has value 'previous', but no stage of the sequence comes before it; allowed: an"
     r" agent directory"),
    ([{"name": "a", "seed": 1}, {"name": "a", "seed": 2}],
     r"stage 2 key 'name' has value 'a', the name of stage 1; allowed: a name no other stage has"),
    ([{"name": "A b", "seed": 1}], r"stage 1 key 'name' has value 'A b'; allowed: a directory name"),
    ([{"name": "a"}], r"stage 'a': key 'seed' has value None \(required\); allowed: an integer in \[0, 2147483647\]"),
    ([{"name": "a", "seed": 1, "passes_on": "last"}],
     r"stage 'a': key 'passes_on' has value 'last'; allowed: final, best or checkpoint_<timesteps>"),
    ([{"name": "a", "seed": 1, "passes_on": "checkpoint_100"}],
     r"key 'passes_on' has value 'checkpoint_100', a checkpoint the run does not write \(every 50000 steps"),
    ([{"name": "a", "seed": 1, "learning_rate": 2}],
     r"stage 'a': key 'learning_rate' has value 2; allowed: a finite number in \(0, 1\]"),
    ([{"name": "a", "seed": 1, "env_kwargs": {"alpah": 3}}], r"stage 'a': env_kwargs: unknown key 'alpah'"),
    ([{"name": "a", "seed": 1, "env_kwargs": [1]}], r"stage 'a': key 'env_kwargs' has value \[1\]; allowed: a mapping"),
    ([{"name": "a", "seed": 1, "distill": {"iterations": 2}, "n_timesteps": 5}],
     r"stage 'a': key 'n_timesteps' has value 5 in a distill stage, which trains no PPO"),
    ([{"name": "a", "seed": 1, "distill": {"iteration": 2}}], r"stage 'a': distill: unknown key 'iteration'"),
    ({"name": "a"}, r"stages\]: has value .*; allowed: a list of 1 to 64 stages"),
])
def test_bad_stages_are_one_line_errors_before_any_work(tmp_path, capsys, stages, fragment):
    import re

    out = tmp_path / "work"
    path = _family(tmp_path, stages)
    assert main(["train", "--config", path, "--stages", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("terrainrun train: error: "), err
    assert re.search(fragment, err[0]), err[0]
    assert not out.exists()


def test_a_missing_init_from_agent_is_refused_before_any_work(tmp_path, capsys):
    out = tmp_path / "work"
    path = _family(tmp_path, [{"name": "a", "seed": 1}, {"name": "b", "seed": 2, "init_from": "no/such/agent"}])
    assert main(["train", "--config", path, "--stages", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert ("[stage 'b']: key 'init_from' has value 'no/such/agent', which is neither 'previous' nor an agent"
            " directory (it does not exist); allowed: 'previous' or the path of an agent directory") in err
    assert not out.exists()


@pytest.mark.parametrize("argv, fragment", [
    (["--stage", "nope"], r"--stage has value 'nope'; allowed: a stage of .* student, crossing, edge, all, speed,"
                          r" wide, wide_edge, polish"),
    (["--stages", "--seed", "3"], r"--seed cannot be combined with --stages / --stage"),
    (["--stages", "--init-from", "agents/LizardSolid-v5"], r"--init-from cannot be combined with --stages"),
    (["--stages", "--env", "terrainrun/LizardSolid-v5"],
     r"--env 'terrainrun/LizardSolid-v5' has no stages in the file; allowed: terrainrun/LizardMultiTerrain-v5"),
])
def test_bad_stage_options_are_one_line_errors(at_root, capsys, argv, fragment):
    import re

    assert main(["train", "--config", FILE, *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(fragment, err[0]), err


def test_a_file_without_stages_is_refused(at_root, capsys):
    assert main(["train", "--config", "configs/ppo/lizard.yaml", "--stages", "--dry-run"]) == 2
    assert "configs/ppo/lizard.yaml: has no stages" in capsys.readouterr().err


# ---------------------------------------------------------------- running: skip finished, resume
TINY = {"n_timesteps": 256, "n_envs": 1, "policy": "MlpPolicy", "normalize": {"gamma": 0.98},
        "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}}, "env_kwargs": {"randomize_morphology": True},
        "n_steps": 128, "batch_size": 64, "n_epochs": 1}
TINY_OWN = {"eval_freq": 128, "n_eval_episodes": 1, "eval_episode_steps": 5, "checkpoint_freq": 128,
            "vec_env": "dummy"}
SOLID = "terrainrun/LizardSolid-v5"


def _tiny(path: Path, second: dict) -> str:
    stages = [{"name": "first", "seed": 1, "passes_on": "checkpoint_128"},
              {"name": "second", "seed": 2, "init_from": PREVIOUS, "learning_rate": 1.0e-4, **second}]
    path.write_text(yaml.safe_dump({SOLID: TINY, "terrainrun": {SOLID: {**TINY_OWN, "stages": stages}}}))
    return str(path)


@pytest.mark.integration
def test_a_sequence_skips_finished_stages_and_resumes_the_others(tmp_path, capsys):
    out = tmp_path / "work"
    config = _tiny(tmp_path / "family.yaml", {})
    argv = ["train", "--config", config, "--stages", "--out", str(out)]
    assert main(argv) == 0
    first, second = out / "1_first/ppo/LizardSolid-v5_1", out / "2_second/ppo/LizardSolid-v5_1"
    agent1, agent2 = out / "1_first_agent/LizardSolid-v5", out / "2_second_agent/LizardSolid-v5"
    assert (first / "model.zip").is_file() and (second / "model.zip").is_file()
    assert json.loads((agent1 / "shipped.json").read_text())["which"] == "checkpoint_128"
    assert (agent2 / "model.zip").read_bytes() == (second / "model.zip").read_bytes()
    meta = json.loads((second / "meta.json").read_text())
    assert meta["init_from"] == str(agent1) and meta["seed"] == 2
    assert meta["command"] == ["terrainrun", "train", "--config", config, "--stage", "second", "--out", str(out)]
    assert yaml.safe_load((second / "config.yaml").read_text())[SOLID]["ppo"]["learning_rate"] == 1.0e-4
    capsys.readouterr()

    before = {p: p.stat().st_mtime_ns for p in (first / "status.json", second / "status.json", agent2 / "model.zip")}
    assert main(argv) == 0                                       # again: both finished, nothing trained
    err = capsys.readouterr().err
    assert "stage 1 first: finished (" in err and "sha256 checked): skipped" in err
    assert "stage 2 second: finished (" in err
    assert {p: p.stat().st_mtime_ns for p in before} == before
    assert sorted(p.name for p in (out / "2_second/ppo").iterdir()) == ["LizardSolid-v5_1"]

    _tiny(tmp_path / "family.yaml", {"n_timesteps": 384})       # a longer second stage: its run resumes
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "stage 1 first: finished" in err and f"stage 2 second: resuming {second}" in err
    assert json.loads((second / "status.json").read_text())["total_timesteps"] == 384
    assert len(json.loads((second / "meta.json").read_text())["resumes"]) == 1

    _tiny(tmp_path / "family.yaml", {"n_timesteps": 384, "learning_rate": 2.0e-4})   # not what it trained
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert (f"its run {str(second)!r} was started with other settings: key 'ppo.learning_rate' was 0.0001 and is"
            " now 0.0002") in err

    _tiny(tmp_path / "family.yaml", {"n_timesteps": 384})
    with open(first / "model.zip", "ab") as fh:                 # a finished model changed after its run
        fh.write(b"\0")
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "model.zip" in err[0] and "was changed after the run wrote it" in err[0]


@pytest.mark.parametrize("distill, fragment", [
    ({"iterations": 1}, "distill key 'solid' has value 'agents/LizardSolid-v5', an agent of"
                        " terrainrun/LizardSolid-v5; allowed: an agent of terrainrun/LizardSolid-v6 (the version of"
                        " terrainrun/LizardMultiTerrain-v6)"),
    ({"iterations": 1, "solid": "agents/LizardGranular-v5"}, "distill key 'solid' has value"
     " 'agents/LizardGranular-v5', an agent of terrainrun/LizardGranular-v5; allowed: an agent of"
     " terrainrun/LizardSolid-v6"),
])
def test_a_distill_stage_takes_teachers_of_its_own_version(tmp_path, capsys, at_root, distill, fragment):
    """A v6 student distilled from v5's shipped teachers would learn servo actions for a 67-value
    observation: refused before any work, naming the teacher and the id it must be an agent of."""
    out = tmp_path / "work"
    path = _family(tmp_path, [{"name": "s", "seed": 1, "distill": distill}], env_id="terrainrun/LizardMultiTerrain-v6")
    assert main(["train", "--config", path, "--stages", "--out", str(out), "--dry-run"]) == 2
    assert fragment in capsys.readouterr().err
    assert not out.exists()


def test_a_teacher_is_an_agent_of_the_students_version():
    """The rule the CLI and a stages file's plan share (``wrong_teacher``): a surface's teacher is
    that surface's id at the student's version, a crossing teacher any id of that version."""
    from terrainrun.training.stages import wrong_teacher
    v6 = "terrainrun/LizardMultiTerrain-v6"
    assert wrong_teacher(v6, "solid", "terrainrun/LizardSolid-v6") is None
    assert wrong_teacher(v6, "solid", "terrainrun/LizardSolid-v5") == "terrainrun/LizardSolid-v6"
    assert wrong_teacher(v6, "granular", "terrainrun/LizardSolid-v6") == "terrainrun/LizardGranular-v6"
    assert wrong_teacher(v6, "crossing", "terrainrun/LizardTransition-v6") is None
    assert wrong_teacher(v6, "crossing", "terrainrun/LizardGranular-v5") == "any v6 id"
    assert wrong_teacher("terrainrun/LizardTransition-v5", "solid", "terrainrun/LizardSolid-v5") is None
