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
