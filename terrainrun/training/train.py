"""PPO training of the lizard (stable-baselines3), RL-Zoo conventions.

Run layout: ``<out>/ppo/<EnvName>_<n>/`` with ``config.yaml`` (resolved), ``meta.json`` (package
version, git commit, command, seed, resumes), ``tb/`` (TensorBoard), ``checkpoints/`` (model +
VecNormalize + timesteps + wall clock, atomic), ``best/best_model.zip`` + ``best_vecnormalize.pkl``
+ ``best.json`` + ``evaluations.npz``, ``evaluations.csv``, ``status.json`` and, at the end,
``model.zip`` + ``vecnormalize.pkl``. ``.lock`` keeps a second process from writing to the run.

Everything the run needs is checked before the run directory is created: the config block
(``training.config``), the environment built once from its ``env_kwargs``, the ``--init-from``
agent's files and the output directory.
"""
from __future__ import annotations

import json
import subprocess
import sys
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
from terrainrun.common import to_jsonable
from terrainrun.config import ConfigError
from terrainrun.outputs import check_output_dir
from terrainrun.training.callbacks import CheckpointEvery, CriticWarmup, LizardEvalCallback, ProgressBar, StopOnSignal
from terrainrun.training.checkpoints import (
    CheckpointError,
    atomic_write_json,
    check_checkpoint,
    checkpoint_candidates,
    load_vecnormalize_stats,
    remove_stale_temp_files,
    save_checkpoint,
)
from terrainrun.training.config import check_env_builds, validate_block
from terrainrun.training.runlock import RunLock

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


def new_run_dir(out: Path, env_id: str, kind: str = "ppo") -> Path:
    """The next free ``<out>/<kind>/<EnvName>_<n>`` (created; safe against a concurrent ``train``)."""
    base = Path(out) / kind
    base.mkdir(parents=True, exist_ok=True)
    name = env_id.split("/")[-1]
    n = max([int(p.name.rsplit("_", 1)[1]) for p in base.glob(f"{name}_*")
             if p.name.rsplit("_", 1)[1].isdigit()] or [0])
    while True:
        n += 1
        try:
            (base / f"{name}_{n}").mkdir()
            return base / f"{name}_{n}"
        except FileExistsError:
            continue


def make_envs(env_id: str, cfg: dict, seed: int):
    vec_cls = SubprocVecEnv if cfg["vec_env"] == "subproc" and cfg["n_envs"] > 1 else DummyVecEnv
    # episode_steps: gym.make's time limit of the training episodes (truncation: PPO bootstraps)
    limit = {} if cfg["episode_steps"] is None else {"max_episode_steps": cfg["episode_steps"]}
    venv = make_vec_env(env_id, n_envs=cfg["n_envs"], seed=seed, vec_env_cls=vec_cls,
                        env_kwargs={**cfg["env_kwargs"], **limit})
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
        pk["activation_fn"] = ACTIVATIONS[pk["activation_fn"]]
    return pk


def _callbacks(run: Path, cfg: dict, eval_env, total: int, wall_clock_offset_s: float):
    eval_cb = LizardEvalCallback(eval_env, run / "evaluations.csv", run / "best",
                                 eval_every_timesteps=cfg["eval_freq"], wall_clock_offset_s=wall_clock_offset_s,
                                 n_eval_episodes=cfg["n_eval_episodes"], deterministic=True, verbose=0)
    stop = StopOnSignal()
    cbs = [stop, eval_cb, CheckpointEvery(run / "checkpoints", cfg["checkpoint_freq"], clock=eval_cb.wall_clock_s),
           ProgressBar(total, eval_cb)]
    if cfg["critic_warmup_timesteps"]:
        cbs.insert(0, CriticWarmup(cfg["critic_warmup_timesteps"]))
    return CallbackList(cbs), stop, eval_cb


def _learn(model, run: Path, cfg: dict, eval_env, total: int, wall_clock_offset_s: float = 0.0) -> dict:
    callbacks, stop, eval_cb = _callbacks(run, cfg, eval_env, total, wall_clock_offset_s)
    remaining = total - model.num_timesteps
    try:
        if remaining > 0:
            model.learn(remaining, callback=callbacks, reset_num_timesteps=False, tb_log_name="tb")
    finally:
        # always leave a resumable checkpoint, also on Ctrl-C / SIGTERM or an exception
        save_checkpoint(model, model.get_vec_normalize_env(), run / "checkpoints",
                        f"checkpoint_{model.num_timesteps}", {"wall_clock_s": round(eval_cb.wall_clock_s(), 1)})
    interrupted = stop.received is not None
    if not interrupted:
        import pickle

        from terrainrun.training.checkpoints import atomic_save_model, atomic_write_bytes

        atomic_save_model(model, run / "model.zip")
        vn = model.get_vec_normalize_env()
        if vn is not None:
            atomic_write_bytes(run / "vecnormalize.pkl", pickle.dumps(vn))
    status = {"num_timesteps": int(model.num_timesteps), "total_timesteps": total,
              "interrupted_by_signal": stop.received, "wall_clock_s": round(eval_cb.wall_clock_s(), 1)}
    atomic_write_json(run / "status.json", status)
    return status


def read_status(run: Path) -> dict:
    """``status.json`` of a run ({} if it has none or it is unreadable)."""
    try:
        status = json.loads((Path(run) / "status.json").read_text())
    except (OSError, ValueError):
        return {}
    return status if isinstance(status, dict) else {}


def _init_from_files(init_from: Path, cfg: dict, shapes: tuple[tuple, tuple]):
    """Check the agent to fine-tune: its files (model, and its statistics when it normalized
    observations), and that its observation and action shapes are those of the env to train."""
    from terrainrun.training.agents import inspect_agent, load_model

    files = inspect_agent(init_from)
    if files.normalized and not cfg["normalize"]:
        raise ConfigError(f"--init-from {str(init_from)!r}: the agent was trained on normalized observations"
                          f" ({files.vecnormalize}) but the training config has normalize: false;"
                          " allowed: normalize true (or a mapping) for this agent")
    model = load_model(files.model)
    got = (model.observation_space.shape, model.action_space.shape)
    if got != shapes:
        raise CheckpointError(f"--init-from {str(init_from)!r}: the agent takes observations {got[0]} and gives actions"
                              f" {got[1]}, the env to train has {shapes[0]} and {shapes[1]}")
    return files


def train(env_id: str, cfg: dict, seed: int, out: Path, command: list[str] | None = None,
          init_from: Path | None = None) -> Path:
    """Train from scratch, or fine-tune an existing agent (``init_from``: a directory with
    model.zip, config.yaml and, if it normalized observations, vecnormalize.pkl; e.g. the other
    terrain's agent); returns the run directory."""
    cfg = validate_block(env_id, cfg, "training config")
    shapes = check_env_builds(env_id, cfg["env_kwargs"], "training config")
    files = _init_from_files(Path(init_from), cfg, shapes) if init_from is not None else None
    check_output_dir(out, "--out")
    warn_no_evaluation(cfg["n_timesteps"], cfg["eval_freq"])
    torch.set_num_threads(cfg["torch_threads"])
    run = new_run_dir(out, env_id)
    with RunLock(run):
        (run / "config.yaml").write_text(yaml.safe_dump({env_id: cfg, "seed": seed}, sort_keys=False))
        meta = run_meta(env_id, cfg, seed, command, init_from)
        atomic_write_json(run / "meta.json", meta)
        venv, eval_env = make_envs(env_id, cfg, seed)
        try:
            model = _new_model(cfg, venv, run, seed) if files is None else _finetune_model(files, cfg, venv, run, seed)
        except BaseException:
            venv.close()
            eval_env.close()
            raise
        _learn_then_close(model, run, cfg, model.get_env(), eval_env, cfg["n_timesteps"])
    return run


def warn_no_evaluation(n_timesteps: int, eval_freq: int, log=None) -> bool:
    """Say so when a run is too short for one evaluation (its best/ would stay empty)."""
    if n_timesteps >= eval_freq:
        return False
    log = log or (lambda s: print(s, file=sys.stderr))
    log(f"terrainrun train: warning: n_timesteps {n_timesteps} is below eval_freq {eval_freq}: no evaluation"
        " will run, so best/ stays empty and evaluations.csv has no rows (lower eval_freq in the config, or"
        " ship the final model: terrainrun evaluate --ship RUN_DIR --which final)")
    return True


def run_meta(env_id: str, cfg: dict, seed: int, command=None, init_from=None) -> dict:
    """``meta.json`` of a new run (``training_meta.json`` of a shipped agent): the env id and the
    full keywords its env was made with (registered task keywords + the config's overrides), so
    ``gym.make(env_id, **overrides)`` rebuilds it, and the version of every numerical package."""
    from terrainrun.envs.registration import task_kwargs
    from terrainrun.versions import package_versions

    versions = package_versions()
    return {"terrainrun_version": terrainrun.__version__, "git_commit": git_commit(), "env_id": env_id,
            "env_kwargs": to_jsonable(task_kwargs(env_id, cfg["env_kwargs"])),
            "env_kwargs_overrides": to_jsonable(cfg["env_kwargs"]),
            "seed": seed, "command": command or sys.argv, "python": versions["python"],
            "torch": torch.__version__, "versions": versions, "init_from": str(init_from) if init_from else None}


def _new_model(cfg: dict, venv, run: Path, seed: int):
    return PPO(cfg["policy"], venv, seed=seed, verbose=0, tensorboard_log=str(run),
               policy_kwargs=_policy_kwargs(cfg), **cfg["ppo"])


def _finetune_model(files, cfg: dict, venv, run: Path, seed: int):
    if isinstance(venv, VecNormalize) and files.vecnormalize is not None:
        stats = load_vecnormalize_stats(files.vecnormalize)
        stats.set_venv(venv.venv)
        stats.training = True
        venv = stats
    model = PPO.load(files.model, env=venv, tensorboard_log=str(run), seed=seed,
                     custom_objects={k: v for k, v in cfg["ppo"].items() if k in ("learning_rate", "clip_range")})
    model.num_timesteps = 0       # the fine-tuning budget is n_timesteps
    return model


def _learn_then_close(model, run: Path, cfg: dict, venv, eval_env, total: int,
                      wall_clock_offset_s: float = 0.0) -> dict:
    try:
        return _learn(model, run, cfg, eval_env, total, wall_clock_offset_s)
    finally:
        venv.close()
        eval_env.close()


# ---------------------------------------------------------------- resume
def read_run_config(run: Path) -> tuple[str, dict, int]:
    """env id, validated block and seed of a run directory's ``config.yaml``, or a clear error."""
    from terrainrun.training.config import load_yaml_mapping

    cfg_file = Path(run) / "config.yaml"
    if not cfg_file.is_file():
        raise FileNotFoundError(f"{str(run)!r} is not a run directory (config.yaml missing)")
    raw = dict(load_yaml_mapping(cfg_file))
    seed = raw.pop("seed", None)
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise ConfigError(f"{cfg_file}: key 'seed' has value {seed!r}; allowed: an integer (the run's seed)")
    if len(raw) != 1:
        raise ConfigError(f"{cfg_file}: expected one env id block besides 'seed', got keys {sorted(map(str, raw))}")
    (env_id, cfg), = raw.items()
    return env_id, validate_block(env_id, cfg, str(cfg_file)), seed


def _check_new_total(run: Path, n_timesteps, have: int) -> int:
    total = int(n_timesteps)
    if total < have:
        raise ConfigError(f"--n-timesteps has value {n_timesteps!r}, less than the {have} timesteps run"
                          f" {str(run)!r} already has; allowed: a new total >= {have} (it is the total,"
                          " not an increment)")
    return total


def _load_checkpoint(meta: dict, env_id: str, cfg: dict, seed: int, run: Path):
    """(model, venv, eval_env) from one checkpoint, or CheckpointError (envs closed)."""
    check_checkpoint(meta, bool(cfg["normalize"]))
    venv, eval_env = make_envs(env_id, cfg, seed + meta["num_timesteps"])
    try:
        if meta.get("vecnormalize") and cfg["normalize"]:
            stats = load_vecnormalize_stats(meta["vecnormalize"])
            stats.set_venv(venv.venv)
            stats.training = True
            venv = stats
        try:
            model = PPO.load(meta["model"], env=venv, tensorboard_log=str(run))
        except Exception as err:  # noqa: BLE001  a zip that passes CRC but does not deserialize
            raise CheckpointError(f"checkpoint {meta['model']!r} could not be loaded:"
                                  f" {type(err).__name__}: {err}") from err
        if model.num_timesteps != meta["num_timesteps"]:
            raise CheckpointError(f"checkpoint {meta['model']!r} holds {model.num_timesteps} timesteps,"
                                  f" its metadata says {meta['num_timesteps']}")
    except BaseException:
        venv.close()
        eval_env.close()
        raise
    return model, venv, eval_env


def _latest_valid(run: Path, env_id: str, cfg: dict, seed: int, log):
    """The newest checkpoint that loads; says which broken ones it skipped."""
    candidates, problems = checkpoint_candidates(run / "checkpoints")
    for p in problems:
        log(f"terrainrun train: warning: {p}")
    for meta in candidates:
        try:
            return (*_load_checkpoint(meta, env_id, cfg, seed, run), meta)
        except CheckpointError as err:
            problems.append(str(err))
            log(f"terrainrun train: warning: skipping broken checkpoint: {err}")
    raise CheckpointError(f"no usable checkpoint in {str(run / 'checkpoints')!r}: "
                          + "; ".join(problems or ["none written"]))


def _wall_clock_before(run: Path, meta: dict) -> float:
    """Training time (s) spent before the resumed checkpoint: its own record, or the run's
    status.json when that describes the same timesteps (the status is written after the final
    checkpoint and the model files, so it is the larger; checkpoints written before wall clocks
    were recorded have only the status)."""
    times = []
    if isinstance(meta.get("wall_clock_s"), (int, float)):
        times.append(float(meta["wall_clock_s"]))
    status = read_status(run)
    if status.get("num_timesteps") == meta["num_timesteps"] and isinstance(status.get("wall_clock_s"), (int, float)):
        times.append(float(status["wall_clock_s"]))
    return max(times, default=0.0)


def _record_resume(run: Path, env_id: str, cfg: dict, seed: int, meta: dict, total: int, command) -> None:
    if total != cfg["n_timesteps"]:
        cfg = {**cfg, "n_timesteps": total}
        (run / "config.yaml").write_text(yaml.safe_dump({env_id: cfg, "seed": seed}, sort_keys=False))
    try:
        run_meta = json.loads((run / "meta.json").read_text())
    except (OSError, ValueError):
        run_meta = {}
    run_meta.setdefault("resumes", []).append({"from_timesteps": meta["num_timesteps"],
                                               "checkpoint": Path(meta["model"]).name,
                                               "total_timesteps": total, "command": command or sys.argv,
                                               "git_commit": git_commit()})
    atomic_write_json(run / "meta.json", run_meta)


def _finished(run: Path) -> bool:
    """The run wrote its final model (a run stopped at its last step has not: resuming finalizes it)."""
    return (run / "model.zip").is_file() and not read_status(run).get("interrupted_by_signal")


def resume(run: Path, n_timesteps: float | None = None, command: list[str] | None = None, log=None) -> Path:
    """Continue a run from its newest valid checkpoint to its configured total timesteps, or to
    ``n_timesteps`` (a new total, >= what the run has; recorded in config.yaml). Keeps the best
    model, the evaluation history and schedule, and sums the wall clock over segments."""
    log = log or (lambda s: print(s, file=sys.stderr))
    run = Path(run)
    env_id, cfg, seed = read_run_config(run)
    with RunLock(run):
        for d in (run, run / "checkpoints", run / "best"):
            for p in remove_stale_temp_files(d):
                log(f"terrainrun train: removed stale temp file {p}")
        torch.set_num_threads(cfg["torch_threads"])
        model, venv, eval_env, meta = _latest_valid(run, env_id, cfg, seed, log)
        try:
            total = (cfg["n_timesteps"] if n_timesteps is None
                     else _check_new_total(run, n_timesteps, model.num_timesteps))
            if model.num_timesteps >= total and _finished(run):
                log(f"terrainrun train: {run} already has {model.num_timesteps} of {total} timesteps; nothing to do"
                    " (--n-timesteps TOTAL with --resume extends it)")
                venv.close()
                eval_env.close()
                return run
            _record_resume(run, env_id, cfg, seed, meta, total, command)
        except BaseException:
            venv.close()
            eval_env.close()
            raise
        _learn_then_close(model, run, {**cfg, "n_timesteps": total}, venv, eval_env, total,
                          _wall_clock_before(run, meta))
    return run
