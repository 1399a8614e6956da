"""Failure modes: bad config, unstable physics, interrupted training, corrupt checkpoints, soak."""
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from env_ids import TESTED_IDS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from terrainrun.config import ConfigError
from terrainrun.envs.lizard import ENV_SCHEMA
from terrainrun.model.morphology import sample_morphology
from terrainrun.training.checkpoints import latest_checkpoint
from terrainrun.training.config import load_config, validate_block
from terrainrun.training.files import CheckpointError, check_model_file

IDS = TESTED_IDS


# ---------------------------------------------------------------- configuration
@pytest.mark.parametrize("kwargs, fragment", [
    ({"alpha": -3.5e5}, "'alpha' has value -350000.0"),
    ({"timestep_s": 0.0}, "'timestep_s' has value 0.0"),
    ({"terrain": "mud"}, "'terrain' has value 'mud'; allowed: one of 'solid', 'granular'"),
    ({"cpg_duty_factor": 1.2}, "'cpg_duty_factor' has value 1.2; allowed: None (the gait's) or a number in (0, 1)"),
    ({"frame_skip": 2.5}, "'frame_skip' has value 2.5"),
    ({"morphology": {"mass_kg": -0.01}}, "mass_kg"),
    ({"randomize_morphology": "yes"}, "'randomize_morphology' has value 'yes'"),
])
def test_env_kwargs_are_validated(kwargs, fragment):
    with pytest.raises(ConfigError) as err:
        gym.make("terrainrun/LizardSolid-v5", **kwargs)
    assert fragment in str(err.value)


def test_training_yaml_rejects_unknown_and_nonphysical_keys(tmp_path):
    good = {"n_timesteps": 1000, "env_kwargs": {"alpha": 2e5}}
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"terrainrun/LizardGranular-v5": good}))
    assert load_config(path, "terrainrun/LizardGranular-v5")["env_kwargs"]["alpha"] == 2e5
    for block, fragment in [({**good, "n_timestep": 5}, "unknown key 'n_timestep'"),
                            ({**good, "ppo": {"gama": 0.9}}, "unknown key 'gama'"),
                            ({**good, "ppo": {"gamma": 1.5}}, "'gamma' has value 1.5"),
                            ({**good, "env_kwargs": {"alpha": 0}}, "'alpha' has value 0"),
                            ({"n_envs": 2}, "'n_timesteps' is required")]:
        with pytest.raises(ConfigError, match=fragment.replace("(", r"\(")):
            validate_block("terrainrun/LizardGranular-v5", block, "test")
    path.write_text(yaml.safe_dump({"terrainrun/LizardSnow-v0": good}))
    with pytest.raises(ConfigError, match="unknown env id 'terrainrun/LizardSnow-v0'"):
        load_config(path, "terrainrun/LizardGranular-v5")


_values = st.one_of(st.none(), st.booleans(), st.integers(-10, 10), st.floats(allow_nan=True),
                    st.text(max_size=8), st.lists(st.integers(), max_size=2))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(st.sampled_from(sorted(ENV_SCHEMA) + ["alpah", "terrian", "mass"]), _values, max_size=3))
def test_config_fuzz_either_valid_or_clear_error(kwargs):
    kwargs.pop("render_mode", None)
    try:
        env = gym.make("terrainrun/LizardSolid-v5", **kwargs)
    except ConfigError as err:
        msg = str(err)
        assert any(repr(k) in msg for k in kwargs)          # names the key
        return
    obs, _ = env.reset(seed=0)
    assert np.all(np.isfinite(obs))


# ---------------------------------------------------------------- physics
@pytest.mark.parametrize("env_id", IDS)
def test_divergence_terminates_with_sim_unstable_and_reset_recovers(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    env.unwrapped.sim.data.qvel[8] = np.inf            # provoke a blow-up on purpose
    obs2, r, term, trunc, info = env.step(np.zeros(env.action_space.shape))
    assert term and info["sim_unstable"] and np.all(np.isfinite(obs2)) and r == 0.0
    obs3, _ = env.reset(seed=1)
    assert np.all(np.isfinite(obs3))
    _, _, term, _, info = env.step(np.zeros(env.action_space.shape))
    assert not info["sim_unstable"]


@pytest.mark.integration
def test_unstable_episode_inside_subproc_vec_env_does_not_raise():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env("terrainrun/LizardSolid-v5", n_envs=2, vec_env_cls=SubprocVecEnv,
                        env_kwargs={"max_joint_speed_rad_per_s": 1e-3})   # every step "diverges"
    venv.reset()
    for _ in range(3):
        _, _, dones, infos = venv.step(np.zeros((2,) + venv.action_space.shape))
        assert all(dones) and all(i["sim_unstable"] for i in infos)
    venv.close()


def test_nan_action_error_names_the_source():
    env = gym.make("terrainrun/LizardGranular-v5")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or infinite.*policy"):
        env.step(np.full(env.action_space.shape, np.inf))


# ---------------------------------------------------------------- training
OWN_KEYS = ("eval_freq", "n_eval_episodes", "eval_episode_steps", "checkpoint_freq")
# 3 envs: subprocess workers (up to training.runtime.IN_PROCESS_MAX_ENVS step in the main process)
TINY = {"n_timesteps": 1024, "n_envs": 3, "normalize": {"gamma": 0.98},
        "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}},
        "ppo": {"n_steps": 128, "batch_size": 64, "n_epochs": 1},
        "eval_freq": 100000, "n_eval_episodes": 1, "eval_episode_steps": 20, "checkpoint_freq": 256}


@pytest.mark.integration
def test_sigterm_saves_checkpoint_and_resume_completes(tmp_path):
    import os

    cfg = tmp_path / "tiny.yaml"
    zoo = {k: v for k, v in TINY.items() if k != "ppo" and k not in OWN_KEYS} | TINY["ppo"]
    own = {k: v for k, v in TINY.items() if k in OWN_KEYS}     # the file format: RL Zoo's block + terrainrun:
    cfg.write_text(yaml.safe_dump({"terrainrun/LizardSolid-v5": zoo, "terrainrun": {"terrainrun/LizardSolid-v5": own}}))
    out = tmp_path / "runs"
    cmd = [sys.executable, "-m", "terrainrun.cli.main", "train", "--config", str(cfg), "--out", str(out)]
    # its own process group, signalled as a whole (the subprocess env workers too), as kill -TERM -PGID does
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGTERM, signal.SIG_DFL))
    run = out / "ppo" / "LizardSolid-v5_1"
    deadline = time.time() + 180
    while time.time() < deadline and not (run / "checkpoints" / "latest_checkpoint.json").exists():
        time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()
    os.killpg(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err                 # interrupted: non-zero, and says how to resume
    assert "Traceback" not in err, err
    assert f"interrupted, resume with: terrainrun train --resume {run}" in err
    status = json.loads((run / "status.json").read_text())
    assert status["interrupted_by_signal"] == signal.SIGTERM
    assert status["resume_command"] == f"terrainrun train --resume {run}"
    meta = latest_checkpoint(run / "checkpoints")
    assert 0 < meta["num_timesteps"] < TINY["n_timesteps"]
    check_model_file(meta["model"])
    assert Path(meta["vecnormalize"]).is_file()
    assert not (run / "model.zip").exists()          # not finished: no final model
    # resume continues to the configured total
    res = subprocess.run(cmd[:4] + ["--resume", str(run)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    status = json.loads((run / "status.json").read_text())
    assert status["num_timesteps"] >= TINY["n_timesteps"] and status["interrupted_by_signal"] is None
    from stable_baselines3 import PPO
    assert PPO.load(run / "model.zip").num_timesteps == status["num_timesteps"]
    assert (run / "vecnormalize.pkl").is_file() and (run / "config.yaml").is_file()
    assert json.loads((run / "meta.json").read_text())["terrainrun_version"]


def test_truncated_checkpoint_gives_clear_error(tmp_path):
    from stable_baselines3 import PPO

    from terrainrun.training.checkpoints import save_checkpoint

    model = PPO("MlpPolicy", gym.make("terrainrun/LizardSolid-v5"), n_steps=64, batch_size=32)
    path = save_checkpoint(model, None, tmp_path, "ckpt")
    check_model_file(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        check_model_file(path)
    (tmp_path / "latest_checkpoint.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="corrupt"):
        latest_checkpoint(tmp_path)
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())   # no temp files left


def test_mismatched_agent_gives_clear_error(tmp_path):
    from stable_baselines3 import PPO

    from terrainrun.training.agents import load_agent

    model = PPO("MlpPolicy", gym.make("CartPole-v1"), n_steps=64, batch_size=32)
    model.save(tmp_path / "model.zip")
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({IDS[0]: {"n_timesteps": 1, "normalize": False}}))
    with pytest.raises(CheckpointError, match="expects observations of shape"):
        load_agent(tmp_path)
    with pytest.raises(CheckpointError, match="does not exist"):
        load_agent(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(CheckpointError, match="no config.yaml"):
        load_agent(tmp_path / "empty")


# ---------------------------------------------------------------- soak
def _soak(env_id, seconds, seed):
    rng = np.random.default_rng(seed)
    env = gym.make(env_id, max_episode_steps=None, flip_cos_threshold=-1.0).unwrapped
    t = 0.0
    while t < seconds:
        env.base_morphology = sample_morphology(rng)
        env._build(env.base_morphology)
        env.reset(seed=int(rng.integers(1 << 30)))
        for _ in range(200):
            obs, _, term, _, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
            assert np.all(np.isfinite(obs)) and not info["sim_unstable"]
            assert not term
        t += 200 * env.dt


@pytest.mark.parametrize("env_id", IDS)
def test_random_morphology_soak_short(env_id):
    _soak(env_id, seconds=5.0, seed=0)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", IDS)
def test_random_morphology_soak_long(env_id):
    _soak(env_id, seconds=120.0, seed=1)
