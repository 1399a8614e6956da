"""Training and resume never lose data: best model, evaluation history and schedule, wall clock,
lock, stale temp files, broken newest checkpoint, extension with --n-timesteps."""
import hashlib
import json
import shutil

import numpy as np
import pytest
import yaml

from terrainrun.config import ConfigError
from terrainrun.envs.registration import ENV_IDS
from terrainrun.training.checkpoints import CheckpointError
from terrainrun.training.runlock import RunLock, RunLockedError
from terrainrun.training.train import read_status, resume, train

ENV_ID = next(iter(ENV_IDS))
TINY = {"n_timesteps": 512, "n_envs": 1, "vec_env": "dummy", "normalize": {"gamma": 0.98},
        "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}},
        "ppo": {"n_steps": 128, "batch_size": 64, "n_epochs": 1},
        "eval_freq": 256, "n_eval_episodes": 1, "eval_episode_steps": 5, "checkpoint_freq": 256}


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A finished 512-step run (evaluations and checkpoints at 256 and 512)."""
    return train(ENV_ID, dict(TINY), 0, tmp_path_factory.mktemp("runs"))


@pytest.fixture
def run(finished_run, tmp_path):
    dst = tmp_path / finished_run.name
    shutil.copytree(finished_run, dst)
    return dst


def _csv_timesteps(run):
    return [int(line.split(",")[0]) for line in (run / "evaluations.csv").read_text().splitlines()[1:]]


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_resume_keeps_best_history_schedule_and_wall_clock(run):
    before = read_status(run)
    (run / "best" / "best.json").write_text(json.dumps({"mean_reward": 1e9, "num_timesteps": 512}))
    best_sha = _sha(run / "best" / "best_model.zip")
    resume(run, n_timesteps=1024, log=lambda s: None)
    assert _csv_timesteps(run) == [256, 512, 768, 1024]          # by num_timesteps, across the resume
    with np.load(run / "best" / "evaluations.npz") as d:
        assert list(d["timesteps"]) == [256, 512, 768, 1024]     # earlier entries kept
    assert _sha(run / "best" / "best_model.zip") == best_sha      # a worse model never replaces the best
    assert json.loads((run / "best" / "best.json").read_text())["mean_reward"] == 1e9
    after = read_status(run)
    assert after["num_timesteps"] == after["total_timesteps"] == 1024
    assert after["wall_clock_s"] > before["wall_clock_s"] > 0    # summed over segments
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    assert cfg[ENV_ID]["n_timesteps"] == 1024                    # the extension is recorded
    assert json.loads((run / "meta.json").read_text())["resumes"][0]["from_timesteps"] == 512


def test_resume_replaces_best_only_when_better(run):
    (run / "best" / "best.json").write_text(json.dumps({"mean_reward": -1e9, "num_timesteps": 512}))
    best_sha = _sha(run / "best" / "best_model.zip")
    resume(run, n_timesteps=768, log=lambda s: None)
    best = json.loads((run / "best" / "best.json").read_text())
    assert best["num_timesteps"] == 768 and best["mean_reward"] > -1e9
    assert _sha(run / "best" / "best_model.zip") != best_sha


def test_best_score_without_best_json_comes_from_the_history(run):
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    from terrainrun.training.callbacks import LizardEvalCallback

    (run / "best" / "best.json").unlink()
    rows = [line.split(",") for line in (run / "evaluations.csv").read_text().splitlines()[1:]]
    cb = LizardEvalCallback(DummyVecEnv([lambda: gym.make("CartPole-v1")]), run / "evaluations.csv",
                            run / "best", eval_every_timesteps=256)
    assert cb.best_mean_reward == pytest.approx(max(float(r[2]) for r in rows))
    assert cb.evaluations_timesteps == [256, 512]


def test_finished_run_resumed_without_n_timesteps_changes_nothing(run):
    status = (run / "status.json").read_text()
    msgs = []
    resume(run, log=msgs.append)
    assert "nothing to do" in msgs[-1] and (run / "status.json").read_text() == status


def test_run_stopped_at_its_last_step_is_finalized_by_resume(run):
    (run / "model.zip").unlink()
    status = read_status(run)
    (run / "status.json").write_text(json.dumps({**status, "interrupted_by_signal": 15}))
    resume(run, log=lambda s: None)
    assert (run / "model.zip").is_file() and read_status(run)["interrupted_by_signal"] is None
    assert read_status(run)["wall_clock_s"] >= status["wall_clock_s"]


def test_missing_newest_checkpoint_falls_back(run):
    (run / "checkpoints" / "checkpoint_512.zip").unlink()
    resume(run, n_timesteps=768, log=lambda s: None)
    assert json.loads((run / "meta.json").read_text())["resumes"][0]["from_timesteps"] == 256


def test_n_timesteps_below_the_run_is_a_clear_error(run):
    with pytest.raises(ConfigError, match=r"--n-timesteps has value 300.*allowed: a new total >= 512"):
        resume(run, n_timesteps=300, log=lambda s: None)


def test_broken_newest_checkpoint_falls_back_to_the_previous_valid_one(run):
    ckpt = run / "checkpoints" / "checkpoint_512.zip"
    ckpt.write_bytes(ckpt.read_bytes()[:1000])
    (run / "checkpoints" / ".checkpoint_768.tmp4242.zip").write_bytes(b"half a zip")   # a killed writer's
    msgs = []
    resume(run, n_timesteps=768, log=msgs.append)
    assert any("skipping broken checkpoint" in m and "checkpoint_512.zip" in m for m in msgs)
    assert any("removed stale temp file" in m for m in msgs)
    assert not (run / "checkpoints" / ".checkpoint_768.tmp4242.zip").exists()
    assert json.loads((run / "meta.json").read_text())["resumes"][0]["from_timesteps"] == 256
    assert read_status(run)["num_timesteps"] == 768


def test_corrupt_pointer_uses_the_newest_checkpoint_file(run):
    (run / "checkpoints" / "latest_checkpoint.json").write_text("{not json")
    msgs = []
    resume(run, n_timesteps=768, log=msgs.append)
    assert any("corrupt" in m for m in msgs)
    assert json.loads((run / "meta.json").read_text())["resumes"][0]["from_timesteps"] == 512


def test_no_usable_checkpoint_names_each_problem(run):
    for p in (run / "checkpoints").glob("checkpoint_*.zip"):
        p.write_bytes(b"junk")
    with pytest.raises(CheckpointError, match=r"no usable checkpoint.*checkpoint_512.zip.*checkpoint_256.zip"):
        resume(run, n_timesteps=768, log=lambda s: None)


def test_second_writer_is_refused_by_the_lock(run):
    with RunLock(run):
        with pytest.raises(RunLockedError, match="in use by another training process"):
            resume(run, n_timesteps=768, log=lambda s: None)
    with RunLock(run):       # released: the lock can be taken again
        pass


def test_run_config_problems_are_clear_errors(run):
    raw = yaml.safe_load((run / "config.yaml").read_text())
    raw.pop("seed")
    (run / "config.yaml").write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match="key 'seed' has value None"):
        resume(run)
    (run / "config.yaml").write_text("- a\n- list\n")
    with pytest.raises(ConfigError, match="expected a mapping"):
        resume(run)


def test_cli_refuses_new_run_options_with_resume(run, capsys):
    from terrainrun.cli.main import main
    assert main(["train", "--resume", str(run), "--n-envs", "2"]) == 2
    assert "--n-envs cannot be combined with --resume" in capsys.readouterr().err
    assert main(["train", "--resume", str(run), "--n-timesteps", "inf"]) == 2
    assert "--n-timesteps has value inf" in capsys.readouterr().err


# ---------------------------------------------------------------- resume cannot become another run
def test_a_config_total_below_an_unfinished_runs_checkpoint_is_a_clear_error(run):
    """An interrupted run (at 512 of 512, model.zip gone) whose config.yaml lowers n_timesteps
    below its checkpoint would end at "512 of 300": refused, naming the file's key."""
    (run / "model.zip").unlink()
    (run / "status.json").write_text(json.dumps({**read_status(run), "interrupted_by_signal": 15}))
    _edit_config(run, _set("n_timesteps", value=300))
    with pytest.raises(ConfigError, match=r"config.yaml: key 'n_timesteps' has value 300, less than the 512.*"
                                          r"allowed: a total >= 512"):
        resume(run, log=lambda s: None)
    assert not (run / "model.zip").exists()


def _edit_config(run, edit):
    raw = yaml.safe_load((run / "config.yaml").read_text())
    edit(raw)
    (run / "config.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))


def _set(*path, value):
    """An edit of config.yaml: the block's key at ``path`` (the file's top level for ``seed``) set to ``value``."""
    def edit(raw):
        d = raw if path == ("seed",) else raw[ENV_ID]
        for k in path[:-1]:
            d = d.setdefault(k, {})
        d[path[-1]] = value
    return edit


@pytest.mark.parametrize("edit, key, old, new", [
    # the normalization
    (_set("normalize", value=False), "normalize", "{'gamma': 0.98}", "False"),
    (_set("normalize", value=True), "normalize.gamma", "0.98", "not set (the default, 0.99)"),
    (_set("normalize", "norm_reward", value=False), "normalize.norm_reward", "not set (the default, True)", "False"),
    (_set("normalize", "clip_obs", value=5.0), "normalize.clip_obs", "not set (the default, 10.0)", "5.0"),
    # the model
    (_set("policy_kwargs", "net_arch", value={"pi": [32], "vf": [16]}), "policy_kwargs.net_arch.pi", "[16]", "[32]"),
    (_set("policy_kwargs", "net_arch", value=[32]), "policy_kwargs.net_arch.pi", "[16]", "[32]"),
    (_set("policy_kwargs", "net_arch", value={"pi": [16]}), "policy_kwargs.net_arch.vf", "[16]",
     "not set (the default, [])"),
    (_set("policy_kwargs", "log_std_init", value=-1.0), "policy_kwargs.log_std_init", "not set (the default, 0.0)",
     "-1.0"),
    (_set("policy_kwargs", "activation_fn", value="relu"), "policy_kwargs.activation_fn",
     "not set (the default, 'tanh')", "'relu'"),
    (_set("policy_kwargs", "ortho_init", value=False), "policy_kwargs.ortho_init", "not set (the default, True)",
     "False"),
    # PPO's hyperparameters (PPO.load restores the checkpoint's: an edit would not be applied)
    (_set("ppo", "learning_rate", value=1e-3), "ppo.learning_rate", "not set (the default, 0.0003)", "0.001"),
    (_set("ppo", "n_epochs", value=2), "ppo.n_epochs", "1", "2"),
    (_set("ppo", "n_steps", value=64), "ppo.n_steps", "128", "64"),
    (_set("ppo", "gamma", value=0.9), "ppo.gamma", "not set (the default, 0.99)", "0.9"),
    (_set("ppo", "ent_coef", value=0.01), "ppo.ent_coef", "not set (the default, 0.0)", "0.01"),
    (_set("ppo", "clip_range", value=0.1), "ppo.clip_range", "not set (the default, 0.2)", "0.1"),
    # the task
    (_set("env_kwargs", "terrain", value="granular"), "env_kwargs.terrain", "not set (the default, 'solid')",
     "'granular'"),
    (_set("env_kwargs", "fall_penalty", value=5.0), "env_kwargs.fall_penalty", "not set (the default, 10.0)", "5.0"),
    (_set("env_kwargs", "randomize_morphology", value=True), "env_kwargs.randomize_morphology",
     "not set (the default, False)", "True"),
    (_set("env_kwargs", "alpha", value=2e5), "env_kwargs.alpha", "not set (the default, 350000.0)", "200000.0"),
    (_set("env_kwargs", "work_baseline_cot", value=3.0), "env_kwargs.work_baseline_cot",
     "not set (the default, 4.5)", "3.0"),
    (_set("episode_steps", value=50), "episode_steps", "None", "50"),
    (_set("critic_warmup_timesteps", value=100), "critic_warmup_timesteps", "0", "100"),
    # the env count and the seed
    (_set("n_envs", value=2), "n_envs", "1", "2"),
    (_set("seed", value=1), "seed", "0", "1"),
    # how it is evaluated (best/ compares scores across segments)
    (_set("eval_episode_steps", value=10), "eval_episode_steps", "5", "10"),
    (_set("n_eval_episodes", value=2), "n_eval_episodes", "1", "2"),
    (_set("eval_freq", value=128), "eval_freq", "256", "128"),
])
def test_resume_refuses_a_config_that_changes_the_run(run, edit, key, old, new):
    _edit_config(run, edit)
    before = {p.name: p.stat().st_mtime_ns for p in run.rglob("*") if p.is_file()}
    with pytest.raises(ConfigError) as err:
        resume(run, n_timesteps=768, log=lambda s: None)
    msg = str(err.value)
    assert f"key {key!r} was {old} and is now {new}" in msg, msg
    assert "allowed: a resume changes only n_timesteps, checkpoint_freq, torch_threads, vec_env" in msg
    assert "\n" not in msg and len(msg) < 1000
    assert {p.name: p.stat().st_mtime_ns for p in run.rglob("*") if p.is_file()} == before   # nothing written


def test_resume_refuses_another_env_id_and_names_every_change(run):
    other = [e for e in ENV_IDS if e != ENV_ID][0]
    raw = yaml.safe_load((run / "config.yaml").read_text())
    block = raw.pop(ENV_ID)
    block["n_envs"] = 2
    block["ppo"]["n_epochs"] = 3
    (run / "config.yaml").write_text(yaml.safe_dump({other: block, "seed": raw["seed"]}))
    with pytest.raises(ConfigError, match=rf"key 'env id' was '{ENV_ID}' and is now '{other}'.*key 'n_envs'"
                                          r".*key 'ppo.n_epochs'"):
        resume(run, log=lambda s: None)


def test_resume_allows_the_total_and_settings_that_do_not_change_the_run(run):
    def edit(raw):
        b = raw[ENV_ID]
        b.update(n_timesteps=768, checkpoint_freq=512, torch_threads=2, vec_env="subproc")
        b["normalize"]["norm_obs"] = True                 # an explicit default is no change
        b["ppo"]["learning_rate"] = 3e-4
        b["env_kwargs"]["terrain"] = "solid"
        # explicit defaults of the policy and the env, and the same layers written as one list, change nothing
        b["policy_kwargs"] = {"net_arch": [16], "activation_fn": "tanh", "ortho_init": True, "log_std_init": 0.0}
        b["env_kwargs"].update(alpha=3.5e5, randomize_morphology=False, transition_distance_range_m=[0.3, 1.0])
    _edit_config(run, edit)
    resume(run, log=lambda s: None)
    assert read_status(run)["num_timesteps"] == 768


def test_resume_of_a_run_without_the_record_checks_meta_and_records(run):
    (run / "trained_config.json").unlink()              # a run without the record of what it trained with
    _edit_config(run, _set("env_kwargs", "terrain", value="granular"))
    with pytest.raises(ConfigError, match=r"\(meta.json\): key 'env_kwargs.terrain' was not set .* is now 'granular'"):
        resume(run, log=lambda s: None)
    _edit_config(run, lambda raw: raw[ENV_ID]["env_kwargs"].pop("terrain"))
    msgs = []
    resume(run, n_timesteps=768, log=msgs.append)
    assert any("has no trained_config.json" in m for m in msgs)
    assert json.loads((run / "trained_config.json").read_text())["block"]["n_timesteps"] == 768
    _edit_config(run, _set("n_envs", value=2))
    with pytest.raises(ConfigError, match="key 'n_envs' was 1 and is now 2"):
        resume(run, n_timesteps=1024, log=lambda s: None)


def test_unreadable_record_is_a_clear_error(run):
    (run / "trained_config.json").write_text("{half")
    with pytest.raises(ConfigError, match="trained_config.json is unreadable"):
        resume(run, log=lambda s: None)


def test_cli_refuses_a_changed_config_with_exit_2(run, capsys):
    from terrainrun.cli.main import main
    _edit_config(run, _set("normalize", value=False))
    assert main(["train", "--resume", str(run), "--n-timesteps", "1024"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("terrainrun train: error: ") and "key 'normalize' was" in err and "\n" not in err


# ---------------------------------------------------------------- agent loading
@pytest.fixture
def agents(finished_run, tmp_path):
    """``<tmp>/agents/Tiny/`` with the finished run's model.zip, vecnormalize.pkl and config.yaml."""
    d = tmp_path / "agents" / "Tiny"
    d.mkdir(parents=True)
    for f in ("model.zip", "vecnormalize.pkl", "config.yaml"):
        shutil.copyfile(finished_run / f, d / f)
    return d


def test_missing_vecnormalize_is_an_error_when_the_agent_normalized(agents, tmp_path):
    from terrainrun.training.agents import load_agent
    (agents / "vecnormalize.pkl").unlink()
    with pytest.raises(CheckpointError, match=r"vecnormalize.pkl' is missing.*normalize: \{'gamma': 0.98\}"):
        load_agent(agents, log=lambda s: None)
    out = tmp_path / "out"
    with pytest.raises(CheckpointError, match="vecnormalize.pkl' is missing"):      # --init-from, before any file
        train(ENV_ID, dict(TINY), 0, out, init_from=agents)
    assert not out.exists()


def test_manifest_covers_agent_and_catches_changed_files(agents):
    from terrainrun.training.agents import load_agent
    from terrainrun.training.manifest import write_manifest

    notices = []
    load_agent(agents, log=notices.append)
    load_agent(agents, log=notices.append)
    assert len(notices) == 1 and "pickles that can run code" in notices[0]     # once, one line
    path = write_manifest(agents.parent)
    assert sorted(line.split()[1] for line in path.read_text().splitlines()) == \
        ["Tiny/config.yaml", "Tiny/model.zip", "Tiny/vecnormalize.pkl"]
    copy = agents.parent / "Copy"
    shutil.copytree(agents, copy)
    write_manifest(agents.parent, only=["Copy"])          # keeps Tiny's entries
    assert len(path.read_text().splitlines()) == 6
    notices.clear()
    load_agent(copy, log=notices.append)
    assert notices == []                                  # covered: no notice
    data = bytearray((copy / "vecnormalize.pkl").read_bytes())
    data[-2] ^= 1
    (copy / "vecnormalize.pkl").write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match=r"vecnormalize.pkl' has sha256 .*SHA256SUMS lists"):
        load_agent(copy, log=notices.append)
    (copy / "vecnormalize.pkl").unlink()
    with pytest.raises(CheckpointError, match="missing"):
        load_agent(copy, log=notices.append)


@pytest.mark.parametrize("text, fragment", [
    ("- a\n- b\n", "expected a mapping"),
    ("{ENV}: 3\nseed: 0\n", "allowed: a mapping"),
    ("{ENV}: {{n_timesteps: 1, env_kwargs: [1, 2]}}\n", "'env_kwargs' has value \\[1, 2\\]"),
    ("{ENV}: {{n_timesteps: 1}}\n{ENV}: {{n_timesteps: 2}}\n", "duplicate key"),
    ("seed: 0\n", "expected exactly one env id block"),
    ("{ENV}: [unclosed\n", "not valid YAML"),
])
def test_malformed_agent_config_is_a_clear_error(agents, text, fragment):
    from terrainrun.training.agents import load_agent
    (agents / "config.yaml").write_text(text.format(ENV=ENV_ID))
    with pytest.raises((CheckpointError, ConfigError), match=fragment):
        load_agent(agents, log=lambda s: None)


def test_bad_agent_pickles_are_clear_errors(agents):
    import pickle
    import zipfile

    from terrainrun.training.agents import load_agent

    (agents / "vecnormalize.pkl").write_bytes(pickle.dumps({"not": "stats"}))
    with pytest.raises(CheckpointError, match="hold a dict, not a stable_baselines3 VecNormalize"):
        load_agent(agents, log=lambda s: None)
    (agents / "vecnormalize.pkl").unlink()
    (agents / "vecnormalize.pkl").mkdir()
    with pytest.raises(CheckpointError, match="is missing \\(it is a directory\\)"):
        load_agent(agents, log=lambda s: None)
    with zipfile.ZipFile(agents / "model.zip", "w") as zf:
        zf.writestr("data", "{junk")
        zf.writestr("policy.pth", b"junk")
    (agents / "vecnormalize.pkl").rmdir()
    cfg = yaml.safe_load((agents / "config.yaml").read_text())
    cfg[ENV_ID]["normalize"] = False
    (agents / "config.yaml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(CheckpointError, match="model.zip' could not be loaded"):
        load_agent(agents, log=lambda s: None)


def test_manifest_command_writes_and_checks(agents, capsys):
    from terrainrun.cli.main import main
    assert main(["manifest", str(agents.parent)]) == 0
    assert main(["manifest", str(agents.parent), "--check"]) == 0
    assert "Tiny: ok" in capsys.readouterr().out
    (agents / "config.yaml").write_text((agents / "config.yaml").read_text() + "\n")
    assert main(["manifest", str(agents.parent), "--check"]) == 2
    assert "config.yaml' has sha256" in capsys.readouterr().err


def test_init_from_an_agent_for_other_spaces_fails_before_any_file(tmp_path):
    import gymnasium as gym
    from stable_baselines3 import PPO

    agent = tmp_path / "cartpole"
    agent.mkdir()
    PPO("MlpPolicy", gym.make("CartPole-v1"), n_steps=64, batch_size=32).save(agent / "model.zip")
    (agent / "config.yaml").write_text(yaml.safe_dump({ENV_ID: {"n_timesteps": 1, "normalize": False}}))
    out = tmp_path / "out"
    with pytest.raises(CheckpointError, match=r"takes observations \(4,\) and gives actions \(\).*env to train has"):
        train(ENV_ID, dict(TINY), 0, out, init_from=agent)
    assert not out.exists()


def test_init_from_a_checked_agent_fine_tunes(agents, tmp_path):
    run = train(ENV_ID, {**TINY, "n_timesteps": 256}, 1, tmp_path / "out", init_from=agents)
    assert read_status(run)["num_timesteps"] == 256 and (run / "vecnormalize.pkl").is_file()
    assert json.loads((run / "meta.json").read_text())["init_from"] == str(agents)
