"""PPO training of the lizard (stable-baselines3), RL-Zoo conventions.

Run layout: ``<out>/ppo/<EnvName>_<n>/`` with ``config.yaml`` (resolved), ``meta.json`` (package
version, git commit, command, seed), ``tb/`` (TensorBoard), ``checkpoints/`` (model +
VecNormalize + timesteps, atomic), ``best/best_model.zip`` + ``best_vecnormalize.pkl``,
``evaluations.csv`` and, at the end, ``model.zip`` + ``vecnormalize.pkl``.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import torch
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

import terrainrun
from terrainrun.config import ConfigError
from terrainrun.training.callbacks import CheckpointEvery, LizardEvalCallback, ProgressBar, StopOnSignal
from terrainrun.training.checkpoints import (LATEST, CheckpointError, check_model_file, latest_checkpoint,
                                             load_vecnormalize_stats, save_checkpoint)
from terrainrun.training.config import validate_block

ACTIVATIONS = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh, "elu": torch.nn.ELU}


def git_commit() -> str | None:
    """HEAD of the source checkout, with "+dirty" if the package has uncommitted changes (so a
    run records that its code is not exactly that commit)."""
    here = Path(terrainrun.__file__).parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=here, timeout=10)
        head = out.stdout.strip()
        if not head:
            return None
        st = subprocess.run(["git", "status", "--porcelain", "--", str(here)], capture_output=True, text=True,
                            cwd=here, timeout=10)
        return head + ("+dirty" if st.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def new_run_dir(out: Path, env_id: str) -> Path:
    base = Path(out) / "ppo"
    base.mkdir(parents=True, exist_ok=True)
    name = env_id.split("/")[-1]
    n = 1 + max([int(p.name.rsplit("_", 1)[1]) for p in base.glob(f"{name}_*")
                 if p.name.rsplit("_", 1)[1].isdigit()] or [0])
    run = base / f"{name}_{n}"
    run.mkdir()
    return run


def make_envs(env_id: str, cfg: dict, seed: int):
    vec_cls = SubprocVecEnv if cfg["vec_env"] == "subproc" and cfg["n_envs"] > 1 else DummyVecEnv
    venv = make_vec_env(env_id, n_envs=cfg["n_envs"], seed=seed, vec_env_cls=vec_cls,
                        env_kwargs=cfg["env_kwargs"])
    eval_env = DummyVecEnv([lambda: Monitor(gym.make(env_id, max_episode_steps=cfg["eval_episode_steps"],
                                                     **cfg["env_kwargs"]))])
    eval_env.seed(seed + 10_000)
    norm = cfg["normalize"]
    if norm:
        kw = norm if isinstance(norm, dict) else {}
        venv = VecNormalize(venv, **kw)
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False,
                                **{k: v for k, v in kw.items() if k not in ("norm_reward",)})
    return venv, eval_env


def _policy_kwargs(cfg: dict) -> dict:
    pk = dict(cfg["policy_kwargs"])
    if "activation_fn" in pk:
        name = pk["activation_fn"]
        if name not in ACTIVATIONS:
            raise ConfigError(f"policy_kwargs key 'activation_fn' has value {name!r}; allowed: {sorted(ACTIVATIONS)}")
        pk["activation_fn"] = ACTIVATIONS[name]
    return pk


def _callbacks(run: Path, cfg: dict, eval_env, total: int):
    n_envs = cfg["n_envs"]
    eval_cb = LizardEvalCallback(eval_env, run / "evaluations.csv", run / "best",
                                 eval_freq=max(1, cfg["eval_freq"] // n_envs),
                                 n_eval_episodes=cfg["n_eval_episodes"], deterministic=True,
                                 log_path=str(run / "best"), verbose=0)
    stop = StopOnSignal()
    cbs = [stop, eval_cb, CheckpointEvery(run / "checkpoints", cfg["checkpoint_freq"]),
           ProgressBar(total, eval_cb)]
    return CallbackList(cbs), stop


def _learn(model, run: Path, cfg: dict, eval_env, total: int) -> dict:
    callbacks, stop = _callbacks(run, cfg, eval_env, total)
    t0 = time.time()
    remaining = total - model.num_timesteps
    try:
        if remaining > 0:
            model.learn(remaining, callback=callbacks, reset_num_timesteps=False, tb_log_name="tb")
    finally:
        # always leave a resumable checkpoint, also on Ctrl-C / SIGTERM or an exception
        save_checkpoint(model, model.get_vec_normalize_env(), run / "checkpoints",
                        f"checkpoint_{model.num_timesteps}")
    interrupted = stop.received is not None
    if not interrupted:
        model.save(run / "model.zip")
        vn = model.get_vec_normalize_env()
        if vn is not None:
            vn.save(str(run / "vecnormalize.pkl"))
    status = {"num_timesteps": int(model.num_timesteps), "total_timesteps": total,
              "interrupted_by_signal": stop.received, "wall_clock_s": round(time.time() - t0, 1)}
    (run / "status.json").write_text(json.dumps(status, indent=2))
    return status


def train(env_id: str, cfg: dict, seed: int, out: Path, command: list[str] | None = None,
          init_from: Path | None = None) -> Path:
    """Train from scratch, or fine-tune an existing agent (``init_from``: a directory with
    model.zip and vecnormalize.pkl, e.g. the other terrain's agent); returns the run directory."""
    cfg = validate_block(env_id, cfg, "training config")
    torch.set_num_threads(cfg["torch_threads"])
    run = new_run_dir(out, env_id)
    (run / "config.yaml").write_text(yaml.safe_dump({env_id: cfg, "seed": seed}, sort_keys=False))
    meta = {"terrainrun_version": terrainrun.__version__, "git_commit": git_commit(), "env_id": env_id,
            "seed": seed, "command": command or sys.argv, "python": sys.version.split()[0],
            "torch": torch.__version__, "init_from": str(init_from) if init_from else None}
    (run / "meta.json").write_text(json.dumps(meta, indent=2))
    venv, eval_env = make_envs(env_id, cfg, seed)
    if init_from is None:
        model = PPO(cfg["policy"], venv, seed=seed, verbose=0, tensorboard_log=str(run),
                    policy_kwargs=_policy_kwargs(cfg), **cfg["ppo"])
    else:
        init_from = Path(init_from)
        check_model_file(init_from / "model.zip")
        if isinstance(venv, VecNormalize) and (init_from / "vecnormalize.pkl").is_file():
            stats = load_vecnormalize_stats(init_from / "vecnormalize.pkl")
            stats.set_venv(venv.venv)
            stats.training = True
            venv = stats
        model = PPO.load(init_from / "model.zip", env=venv, tensorboard_log=str(run), seed=seed,
                         custom_objects={k: v for k, v in cfg["ppo"].items() if k in ("learning_rate", "clip_range")})
        model.num_timesteps = 0       # the fine-tuning budget is n_timesteps
    _learn_then_close(model, run, cfg, venv, eval_env)
    return run


def _learn_then_close(model, run: Path, cfg: dict, venv, eval_env) -> None:
    try:
        _learn(model, run, cfg, eval_env, cfg["n_timesteps"])
    finally:
        venv.close()
        eval_env.close()


def resume(run: Path) -> Path:
    """Continue an interrupted run to its configured total timesteps."""
    run = Path(run)
    cfg_file = run / "config.yaml"
    if not cfg_file.is_file():
        raise FileNotFoundError(f"{str(run)!r} is not a run directory (config.yaml missing)")
    raw = yaml.safe_load(cfg_file.read_text())
    seed = raw.pop("seed")
    (env_id, cfg), = raw.items()
    cfg = validate_block(env_id, cfg, str(cfg_file))
    torch.set_num_threads(cfg["torch_threads"])
    meta = latest_checkpoint(run / "checkpoints")
    check_model_file(meta["model"])
    venv, eval_env = make_envs(env_id, cfg, seed + meta["num_timesteps"])
    if meta.get("vecnormalize"):
        stats = load_vecnormalize_stats(meta["vecnormalize"])
        stats.set_venv(venv.venv if isinstance(venv, VecNormalize) else venv)
        venv = stats
        venv.training = True
    try:
        model = PPO.load(meta["model"], env=venv, tensorboard_log=str(run))
    except Exception as err:  # a zip that passes CRC but does not deserialize
        venv.close()
        eval_env.close()
        raise CheckpointError(f"checkpoint {meta['model']!r} could not be loaded: {err}") from err
    if model.num_timesteps != meta["num_timesteps"]:
        venv.close()
        eval_env.close()
        raise CheckpointError(f"checkpoint {meta['model']!r} holds {model.num_timesteps} timesteps,"
                              f" {LATEST} says {meta['num_timesteps']}")
    _learn_then_close(model, run, cfg, venv, eval_env)
    return run
