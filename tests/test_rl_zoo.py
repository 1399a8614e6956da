"""RL Zoo on the project's files: ``rl_zoo3.train --conf-file configs/ppo/lizard.yaml`` trains the
blocks' settings, and ``rl_zoo3.enjoy`` runs a Zoo run and a shipped agent laid out by
``terrainrun.training.zoo``. The Zoo tests are integration tests, skipped without ``rl_zoo3``
(the ``zoo`` extra); the layout itself is tested without it."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from terrainrun.envs.registration import ENV_IDS
from terrainrun.training.config import load_config, zoo_hyperparameters

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs/ppo/lizard.yaml"
ENV_ID = "terrainrun/LizardSolid-v5"
NAME = "terrainrun-LizardSolid-v5"          # Zoo's name of the id in paths
AGENT = ROOT / "agents/LizardSolid-v5"


@pytest.fixture(scope="module")
def zoo():
    return pytest.importorskip("rl_zoo3")


def _zoo(module: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", module, "--algo", "ppo", "--env", ENV_ID, "--gym-packages", "terrainrun", *args]
    out = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=cwd)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return out


# ---------------------------------------------------------------- what Zoo reads from the file
@pytest.mark.integration
@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_zoo_reads_the_blocks_terrainrun_trains(zoo, env_id, tmp_path):
    """Zoo's own reading of configs/ppo/lizard.yaml (its ExperimentManager, as rl_zoo3.train uses
    it) gives PPO the keywords, VecNormalize the statistics' settings and the training envs the
    env_kwargs that terrainrun train resolves from the same file."""
    from argparse import Namespace

    from rl_zoo3.exp_manager import ExperimentManager

    cfg = load_config(CONFIG, env_id)
    em = ExperimentManager(Namespace(), "ppo", env_id, str(tmp_path), config=str(CONFIG), verbose=0)
    hyperparams, _ = em.read_hyperparameters()
    ppo_kwargs, env_wrapper, callbacks, vec_env_wrapper = em._preprocess_hyperparams(hyperparams)
    schedules = {k: ppo_kwargs.pop(k)(1.0) for k in ("learning_rate", "clip_range") if k in ppo_kwargs}
    assert {**ppo_kwargs, **schedules} == {"policy": cfg["policy"], "policy_kwargs": cfg["policy_kwargs"], **cfg["ppo"]}
    assert em.normalize and em.normalize_kwargs == cfg["normalize"]
    assert em.env_kwargs == cfg["env_kwargs"] == {"randomize_morphology": True}
    assert (em.n_envs, em.n_timesteps) == (cfg["n_envs"], cfg["n_timesteps"])
    assert env_wrapper is None and vec_env_wrapper is None and callbacks == []


@pytest.mark.integration
def test_zoo_reads_the_stage_files_block_and_ignores_its_stages(zoo, tmp_path):
    """configs/ppo/multiterrain.yaml: Zoo's loader takes the block (the stages' shared settings,
    what terrainrun train resolves from it) and leaves terrainrun's section with the stages alone."""
    from argparse import Namespace

    from rl_zoo3.exp_manager import ExperimentManager

    config, env_id = ROOT / "configs/ppo/multiterrain.yaml", "terrainrun/LizardMultiTerrain-v5"
    assert "stages" in yaml.safe_load(config.read_text())["terrainrun"][env_id]
    cfg = load_config(config, env_id)
    em = ExperimentManager(Namespace(), "ppo", env_id, str(tmp_path), config=str(config), verbose=0)
    hyperparams, _ = em.read_hyperparameters()
    assert hyperparams == zoo_hyperparameters(cfg)
    ppo_kwargs, env_wrapper, callbacks, vec_env_wrapper = em._preprocess_hyperparams(hyperparams)
    schedules = {k: ppo_kwargs.pop(k)(1.0) for k in ("learning_rate", "clip_range") if k in ppo_kwargs}
    assert {**ppo_kwargs, **schedules} == {"policy": cfg["policy"], "policy_kwargs": cfg["policy_kwargs"], **cfg["ppo"]}
    assert em.env_kwargs == cfg["env_kwargs"] and (em.n_envs, em.n_timesteps) == (cfg["n_envs"], cfg["n_timesteps"])


# ---------------------------------------------------------------- train and enjoy
@pytest.fixture(scope="module")
def zoo_run(zoo, tmp_path_factory):
    """The README's rl_zoo3.train command on the shipped file, cut to 128 steps (rollouts of 64,
    no evaluation)."""
    logs = tmp_path_factory.mktemp("zoo") / "logs"
    _zoo("rl_zoo3.train", "--conf-file", str(CONFIG), "-n", "128", "--seed", "0", "--log-folder", str(logs),
         "--eval-freq", "-1", "--vec-env", "dummy", "-params", "n_steps:64", "batch_size:32", "n_epochs:1",
         cwd=logs.parent)
    return logs


@pytest.mark.integration
def test_the_zoo_command_trains_the_shipped_settings(zoo_run):
    from stable_baselines3 import PPO

    from terrainrun.training.checkpoints import load_vecnormalize_stats

    run = zoo_run / "ppo" / f"{NAME}_1"
    model = PPO.load(run / f"{NAME}.zip", device="cpu")
    cfg = load_config(CONFIG, ENV_ID)
    assert model.num_timesteps == 128 and (model.n_steps, model.batch_size, model.n_epochs) == (64, 32, 1)
    assert (model.gamma, model.gae_lambda) == (cfg["ppo"]["gamma"], cfg["ppo"]["gae_lambda"])
    assert model.policy.net_arch == cfg["policy_kwargs"]["net_arch"]
    assert load_vecnormalize_stats(run / NAME / "vecnormalize.pkl").gamma == cfg["normalize"]["gamma"]
    saved = yaml.unsafe_load((run / NAME / "config.yml").read_text())      # Zoo's file (an OrderedDict)
    assert saved["env_kwargs"] == {"randomize_morphology": True}


@pytest.mark.integration
def test_zoo_enjoy_runs_the_zoo_run(zoo_run):
    out = _zoo("rl_zoo3.enjoy", "-f", str(zoo_run), "-n", "50", "--no-render", cwd=zoo_run.parent)
    assert f"{NAME}_1/{NAME}.zip" in out.stdout and "Loading running average" in out.stdout


@pytest.mark.integration
def test_zoo_enjoy_runs_a_shipped_agent(zoo, tmp_path):
    """The README's two commands: the agent laid out as a Zoo run, then enjoy on it (deterministic,
    with the agent's statistics and env_kwargs)."""
    out = subprocess.run([sys.executable, "-m", "terrainrun.training.zoo", str(AGENT), "--folder", "logs"],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [str(Path("logs") / "ppo" / f"{NAME}_1")]
    out = _zoo("rl_zoo3.enjoy", "-f", "logs", "-n", "50", "--no-render", cwd=tmp_path)
    assert "Loading running average" in out.stdout and "Traceback" not in out.stderr


# ---------------------------------------------------------------- the layout (no rl_zoo3 needed)
def test_an_agent_is_laid_out_as_zoo_reads_a_run(tmp_path):
    from terrainrun.training.agents import inspect_agent
    from terrainrun.training.zoo import lay_out

    run = lay_out(AGENT, tmp_path / "logs")
    assert run == tmp_path / "logs" / "ppo" / f"{NAME}_1"
    assert sorted(str(p.relative_to(run)) for p in run.rglob("*")) == [
        NAME, f"{NAME}.zip", f"{NAME}/config.yml", f"{NAME}/vecnormalize.pkl"]
    assert (run / f"{NAME}.zip").read_bytes() == (AGENT / "model.zip").read_bytes()
    assert (run / NAME / "vecnormalize.pkl").read_bytes() == (AGENT / "vecnormalize.pkl").read_bytes()
    hyper = yaml.safe_load((run / NAME / "config.yml").read_text())
    block = inspect_agent(AGENT).block
    assert hyper == zoo_hyperparameters(block)
    assert hyper["normalize"] == block["normalize"] and hyper["env_kwargs"] == block["env_kwargs"]
    assert "ppo" not in hyper and hyper["n_steps"] == block["ppo"]["n_steps"]
    assert lay_out(AGENT, tmp_path / "logs") == tmp_path / "logs" / "ppo" / f"{NAME}_2"    # enjoy's latest


def test_layout_of_a_missing_agent_fails_with_its_path(tmp_path, capsys):
    from terrainrun.training.zoo import main

    assert main([str(tmp_path / "nope"), "--folder", str(tmp_path / "logs")]) == 2
    assert f"agent directory {str(tmp_path / 'nope')!r} does not exist" in capsys.readouterr().err
    assert not (tmp_path / "logs").exists()
