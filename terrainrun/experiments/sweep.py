"""Many evaluation (or short training) jobs over terrain x individual x seed x morphology, run on
Ray: locally by default, or on an existing cluster (``address``). Results come back as one table.

A sweep config (YAML, ``configs/sweep/<name>.yaml``)::

    kind: evaluate                 # evaluate | train
    agent: agents/LizardGranular-v5   # evaluate: the agent; train: the config block's env id comes from terrain
    terrains: [solid, granular]
    individuals: [0, 1, 2]         # indices into sample_individuals(n, individual_seed)
    individual_seed: 0
    seeds: [0]
    morphology:                    # Morphology field -> list of factors (x the individual's value)
      hind_foot_area_m2: [0.5, 1.0, 2.0]
    allow_unphysical: false        # true: scaled bodies may leave Morphology's animal ranges
    seconds: 2.0                   # evaluate: simulated time per job, s
    n_timesteps: 20000             # train: PPO steps per job
    config: configs/ppo/lizard.yaml   # train: hyperparameters
    num_cpus_per_job: 1

Every job is one grid point; its row carries the grid point and the measured forward speed (m/s),
muscle positive power (W), whether it fell, and (train) the final evaluation speed.

The whole config is checked before any job starts (``validate_sweep``: every key's type and
range, and every morphology of the grid built for every individual; ``check_sweep_inputs``: the
agent's files, or the training config for each terrain). A job that fails does not stop the
others: ``run_sweep`` reports each result and each failure (with its error) as it arrives.

Imports kept inside functions: ray (an optional dependency, seconds) in ``run_sweep``;
``terrainrun.training.train`` (torch and stable-baselines3) and pandas in the jobs and the
tables: the command line imports this module for ``terrainrun --help``.
"""
from __future__ import annotations

import dataclasses
import itertools
import json
import math
import tempfile
import time
from pathlib import Path

import gymnasium as gym

from terrainrun.common import is_finite_number
from terrainrun.config import ConfigError, short_repr
from terrainrun.envs.registration import PURE_TERRAIN_ENV_ID, course_kwargs
from terrainrun.model.morphology import MORPHOLOGY_FIELDS, MorphologyError, sample_individuals
from terrainrun.training.agents import inspect_agent, load_agent
from terrainrun.training.config import check_env_builds, load_config, load_yaml, validate_block

SWEEP_KEYS = {"kind", "agent", "terrains", "individuals", "individual_seed", "seeds", "morphology",
              "allow_unphysical", "seconds", "n_timesteps", "config", "num_cpus_per_job"}
MAX_INDIVIDUAL = 999            # individuals are indices into sample_individuals(n): n <= 1000
MAX_SEED = 2**31 - 1
MAX_SECONDS = 3600.0            # simulated seconds per evaluation job
MAX_JOBS = 100_000
MAX_N_TIMESTEPS = 10**9         # train: PPO steps per job
MAX_FACTOR = 100.0              # morphology factors: (0, 100] x the individual's value
MAX_PATH_CHARS = 4096
# keys that only one kind reads: given with the other kind, they would be ignored silently
KIND_KEYS = {"evaluate": ("agent", "seconds"), "train": ("n_timesteps", "config")}


def load_sweep(path: str | Path) -> dict:
    """Read and validate a sweep YAML; errors name the key, the value and what is allowed."""
    raw = load_yaml(path, "sweep config")
    return validate_sweep({} if raw is None else raw, str(path))


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return is_finite_number(v)         # not a bool, not text, not an integer too large for a float


def _is_path(v) -> bool:
    return isinstance(v, str) and 0 < len(v) <= MAX_PATH_CHARS and "\0" not in v


def _bad(where: str, key: str, value, allowed: str) -> ConfigError:
    return ConfigError(f"{where}: key {key!r} has value {short_repr(value)}; allowed: {allowed}")


def _check_int_list(cfg: dict, key: str, hi: int, where: str) -> None:
    vals = cfg[key]
    if not isinstance(vals, list) or not vals or len(vals) > MAX_JOBS \
            or not all(_is_int(v) and 0 <= v <= hi for v in vals) or len(set(vals)) != len(vals):
        raise _bad(where, key, vals, f"a non-empty list of distinct integers in [0, {hi}] (at most {MAX_JOBS})")


def _check_scalars(cfg: dict, where: str) -> None:
    if not isinstance(cfg["kind"], str) or cfg["kind"] not in ("evaluate", "train"):
        raise _bad(where, "kind", cfg["kind"], "'evaluate', 'train'")
    if cfg["kind"] == "evaluate" and not _is_path(cfg.get("agent")):
        raise ConfigError(f"{where}: key 'agent' is required for kind 'evaluate' (an agent directory: a path of at"
                          f" most {MAX_PATH_CHARS} characters), got {short_repr(cfg.get('agent'))}")
    if not (_is_int(cfg["individual_seed"]) and 0 <= cfg["individual_seed"] <= MAX_SEED):
        raise _bad(where, "individual_seed", cfg["individual_seed"], f"an integer in [0, {MAX_SEED}]")
    if not (_is_number(cfg["seconds"]) and 0 < cfg["seconds"] <= MAX_SECONDS):
        raise _bad(where, "seconds", cfg["seconds"], f"a finite number in (0, {MAX_SECONDS:g}] (simulated s)")
    if not (_is_int(cfg["n_timesteps"]) and 1 <= cfg["n_timesteps"] <= MAX_N_TIMESTEPS):
        raise _bad(where, "n_timesteps", cfg["n_timesteps"], "an integer in [1, 1e9]")
    if not (_is_number(cfg["num_cpus_per_job"]) and 0 < cfg["num_cpus_per_job"] <= 1024):
        raise _bad(where, "num_cpus_per_job", cfg["num_cpus_per_job"],
                   "a finite number in (0, 1024] (Ray CPUs per job)")
    if not _is_path(cfg["config"]):
        raise _bad(where, "config", cfg["config"], f"a path to a training YAML (at most {MAX_PATH_CHARS} characters)")
    if not isinstance(cfg["allow_unphysical"], bool):
        raise _bad(where, "allow_unphysical", cfg["allow_unphysical"],
                   "true or false (true lets the scaled bodies leave Morphology's animal ranges)")


def _check_lists(cfg: dict, where: str) -> None:
    terrains = cfg["terrains"]
    if not isinstance(terrains, list) or not terrains or len(terrains) > len(PURE_TERRAIN_ENV_ID) \
            or len(set(map(short_repr, terrains))) != len(terrains):
        raise _bad(where, "terrains", terrains,
                   f"a non-empty list of distinct terrains from {list(PURE_TERRAIN_ENV_ID)}")
    for t in terrains:
        if not isinstance(t, str) or t not in PURE_TERRAIN_ENV_ID:
            raise _bad(where, "terrains", t, f"one of {list(PURE_TERRAIN_ENV_ID)}")
    _check_int_list(cfg, "individuals", MAX_INDIVIDUAL, where)
    _check_int_list(cfg, "seeds", MAX_SEED, where)


def _check_morphology_fields(cfg: dict, where: str) -> None:
    grid = cfg["morphology"]
    if not isinstance(grid, dict):
        raise _bad(where, "morphology", grid, "a mapping of Morphology field -> list of factors ({} for none)")
    fields = set(MORPHOLOGY_FIELDS)
    for name, factors in grid.items():
        if not isinstance(name, str) or name not in fields:
            raise ConfigError(f"{where}: morphology key {short_repr(name, 80)} is not a Morphology field; allowed:"
                              f" {sorted(fields)}")
        if not isinstance(factors, list) or not factors or len(factors) > MAX_JOBS \
                or not all(_is_number(f) and 0 < f <= MAX_FACTOR for f in factors) \
                or len({float(f) for f in factors}) != len(factors):
            raise ConfigError(f"{where}: morphology[{name!r}] has value {short_repr(factors)}; allowed: a non-empty"
                              f" list of distinct numbers in (0, {MAX_FACTOR:g}] (factors of the individual's value;"
                              " not true/false or text; a factor given twice would repeat its jobs)")


def _check_morphology_grid(cfg: dict, where: str) -> None:
    """Every individual x morphology point builds a valid Morphology (as the jobs will)."""
    inds = sample_individuals(max(cfg["individuals"]) + 1, seed=cfg["individual_seed"])
    names = sorted(cfg["morphology"])
    for point in itertools.product(*[cfg["morphology"][n] for n in names]):
        factors = dict(zip(names, point))
        for i in cfg["individuals"]:
            try:
                _scaled(inds[i], factors, cfg["allow_unphysical"])
            except MorphologyError as err:
                raise ConfigError(f"{where}: morphology factors {factors} give individual {i} an invalid"
                                  f" morphology: {err} (in a sweep: allow_unphysical: true)") from err


def _n_jobs(cfg: dict) -> int:
    return (len(cfg["terrains"]) * len(cfg["individuals"]) * len(cfg["seeds"])
            * math.prod(len(v) for v in cfg["morphology"].values()))


def validate_sweep(raw: dict, where: str = "sweep") -> dict:
    """The sweep config merged over the defaults, every value checked (no file is read here)."""
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: expected a mapping of sweep keys, got {type(raw).__name__} {short_repr(raw, 80)}")
    unknown = [k for k in raw if not isinstance(k, str) or k not in SWEEP_KEYS]
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(short_repr(k, 60) for k in unknown[:5])}; allowed:"
                          f" {sorted(SWEEP_KEYS)}")
    kind = raw.get("kind", "evaluate")
    for other, keys in KIND_KEYS.items():
        for key in keys:
            if key in raw and isinstance(kind, str) and kind in KIND_KEYS and kind != other:
                raise ConfigError(f"{where}: key {key!r} has value {short_repr(raw[key])} with kind {kind!r}, which"
                                  f" does not read it (only kind {other!r} does); allowed: remove it, or kind: {other}")
    cfg = {"kind": "evaluate", "terrains": ["solid", "granular"], "individuals": [0], "individual_seed": 0,
           "seeds": [0], "morphology": {}, "allow_unphysical": False, "seconds": 2.0, "n_timesteps": 20000,
           "config": "configs/ppo/lizard.yaml", "num_cpus_per_job": 1, **raw}
    _check_scalars(cfg, where)
    _check_lists(cfg, where)
    _check_morphology_fields(cfg, where)
    if _n_jobs(cfg) > MAX_JOBS:
        raise ConfigError(f"{where}: the grid has {_n_jobs(cfg)} jobs; allowed: at most {MAX_JOBS}")
    _check_morphology_grid(cfg, where)
    return cfg


def check_sweep_inputs(cfg: dict, where: str = "sweep") -> None:
    """The files the jobs will read, checked here before any job starts: the agent (config,
    model, VecNormalize statistics, manifest) or, for training, each terrain's config block with
    the job's overrides (and the env it builds)."""
    if cfg["kind"] == "evaluate":
        inspect_agent(cfg["agent"])
        return
    jobs = expand_jobs(cfg)
    for terrain in cfg["terrains"]:
        env_id = PURE_TERRAIN_ENV_ID[terrain]
        job = next(j for j in jobs if j["terrain"] == terrain)
        block = _train_block(load_config(cfg["config"], env_id), job)
        validate_block(env_id, block, f"{where}: config {cfg['config']} [{env_id}] with the job's overrides")
        check_env_builds(env_id, block["env_kwargs"], f"{where}: {terrain} job")


def expand_jobs(cfg: dict) -> list[dict]:
    """The grid: one job per terrain x individual x seed x morphology point."""
    names = sorted(cfg["morphology"])
    grids = [cfg["morphology"][n] for n in names] or [[]]
    points = list(itertools.product(*grids)) if names else [()]
    jobs = []
    for terrain, ind, seed, point in itertools.product(cfg["terrains"], cfg["individuals"], cfg["seeds"], points):
        jobs.append({"kind": cfg["kind"], "terrain": terrain, "individual": ind, "seed": seed,
                     "individual_seed": cfg["individual_seed"], "morphology_factors": dict(zip(names, point)),
                     "allow_unphysical": cfg["allow_unphysical"],
                     "agent": cfg.get("agent"), "seconds": float(cfg["seconds"]),
                     "n_timesteps": int(cfg["n_timesteps"]), "config": cfg["config"]})
    return jobs


def _scaled(individual, factors: dict, allow_unphysical: bool = False):
    """The individual with each field times its factor; ``allow_unphysical`` lifts the animal ranges."""
    return dataclasses.replace(individual, allow_unphysical=allow_unphysical or individual.allow_unphysical,
                               **{k: f * getattr(individual, k) for k, f in factors.items()})


def _morphology(job: dict):
    ind = sample_individuals(job["individual"] + 1, seed=job["individual_seed"])[job["individual"]]
    return _scaled(ind, job["morphology_factors"], job.get("allow_unphysical", False))


def _train_block(block: dict, job: dict) -> dict:
    """A training job's block: the config's, one env, this individual's morphology fixed."""
    block = {**block, "n_timesteps": job["n_timesteps"], "n_envs": 1,
             "eval_freq": max(job["n_timesteps"] // 2, 1000), "checkpoint_freq": job["n_timesteps"]}
    block["env_kwargs"] = {**block["env_kwargs"], "morphology": _morphology(job).to_dict(),
                           "randomize_morphology": False}
    return block


def _train_job(job: dict) -> dict:
    import pandas as pd

    from terrainrun.training.train import read_status, train
    env_id = PURE_TERRAIN_ENV_ID[job["terrain"]]
    block = _train_block(load_config(job["config"], env_id), job)
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = train(env_id, block, job["seed"], Path(tmp), command=["terrainrun", "sweep"])
        status = read_status(run_dir)
        if status.get("interrupted_by_signal") or status.get("error"):     # a partial run is no result
            raise RuntimeError(f"training stopped early ({status.get('interrupted_by_signal') or status['error']}) "
                               f"at {status.get('num_timesteps')} timesteps: the job has no result")
        ev = pd.read_csv(run_dir / "evaluations.csv")
    return {"final_eval_speed_m_per_s": float(ev["mean_forward_speed_m_per_s"].iloc[-1]),
            "final_eval_falls": int(ev["falls"].iloc[-1])}


def _evaluate_job(job: dict) -> dict:
    agent = load_agent(job["agent"], log=lambda s: None)     # the driver printed the notice once
    kwargs = dict(course_kwargs(agent.env_kwargs, job["terrain"]), morphology=_morphology(job),
                  randomize_morphology=False)
    env = gym.make(PURE_TERRAIN_ENV_ID[job["terrain"]], max_episode_steps=None, **kwargs).unwrapped
    try:
        obs, _ = env.reset(seed=job["seed"])
        x0 = env.sim.com()[0]
        work0 = float(env.sim.ledger[0]["muscle_positive_J"].sum())
        n = max(1, int(round(job["seconds"] / env.dt)))
        fell, steps = False, 0
        for _ in range(n):
            obs, _, term, _, info = env.step(agent.act(obs))
            steps += 1
            if term:
                fell = True
                break
        t = steps * env.dt
        return {"forward_speed_m_per_s": float((env.sim.com()[0] - x0) / t), "simulated_s": t, "fell": fell,
                "muscle_positive_power_W": float((env.sim.ledger[0]["muscle_positive_J"].sum() - work0) / t)}
    finally:
        env.close()


def job_point(job: dict) -> dict:
    """The grid point of a job, as its result row names it."""
    row = {k: job[k] for k in ("kind", "terrain", "individual", "seed")}
    row.update({f"x_{k}": v for k, v in job["morphology_factors"].items()})
    return row


def run_job(job: dict) -> dict:
    """Run one grid point in this process (what each Ray task calls)."""
    t0 = time.time()
    row = job_point(job)
    row.update(_train_job(job) if job["kind"] == "train" else _evaluate_job(job))
    row["wall_s"] = time.time() - t0
    return row


def error_text(err: BaseException) -> str:
    """One line for a failed job: the worker's own exception when Ray wrapped it."""
    cause = getattr(err, "cause", None) or err
    first = (str(cause).strip().splitlines() or [""])[0]
    return f"{type(cause).__name__}: {first}"[:500]


def run_sweep(cfg: dict, address: str | None = None, num_cpus: int | None = None, log=print,
              on_result=None, job_fn=None) -> tuple[list[dict], list[dict]]:
    """Run every job of ``cfg`` as a Ray task. Returns (rows of the finished jobs in grid order,
    failures ``{job, <grid point>, error}``); ``on_result(row_or_failure, ok)`` is called for each
    job as it ends, so a caller can write results before the sweep is over. A failed job never
    stops the others."""
    try:
        import ray
    except ImportError as err:
        raise RuntimeError("terrainrun sweep needs Ray: pip install -e '.[ray]'") from err
    jobs = expand_jobs(cfg)
    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=cfg["num_cpus_per_job"], max_retries=0)(job_fn or run_job)
        pending = {task.remote(j): i for i, j in enumerate(jobs)}
        rows, failures = [None] * len(jobs), []
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            i = pending.pop(done[0])
            try:
                rows[i] = ray.get(done[0])
            except Exception as err:  # noqa: BLE001  RayTaskError, WorkerCrashedError, ...
                failures.append({"job": i + 1, **job_point(jobs[i]), "error": error_text(err)})
                log(f"job {i + 1}/{len(jobs)} FAILED: {failures[-1]['error']}")
                if on_result:
                    on_result(failures[-1], False)
                continue
            log(f"job {i + 1}/{len(jobs)} done: {rows[i]}")
            if on_result:
                on_result(rows[i], True)
        return [r for r in rows if r is not None], sorted(failures, key=lambda f: f["job"])
    finally:
        if started_here:
            ray.shutdown()


# ---------------------------------------------------------------- the result tables
def markdown_table(df) -> str:
    """A pandas DataFrame as a Markdown table (floats to 3 decimals)."""
    def cell(v):
        return f"{v:.3f}" if isinstance(v, float) else str(v)
    lines = ["| " + " | ".join(map(str, df.columns)) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(lines)


class JsonLines:
    """Append one JSON object per finished job, flushed at once (survives a crash of the driver)."""

    def __init__(self, path: Path):
        self.path = path
        path.write_text("")

    def __call__(self, record: dict, ok: bool) -> None:
        with open(self.path, "a") as fh:
            fh.write(json.dumps({"status": "ok" if ok else "failed", **record}, default=str) + "\n")


def write_tables(out: Path, name: str, cfg: dict, rows: list, failures: list) -> str | None:
    """``<out>/<name>.json`` (config, rows, failures) and, where a job finished, ``<name>.csv`` and
    ``<name>.md`` (the measured value's mean over individuals and seeds per grid point); returns
    that summary as text, or None without rows."""
    import pandas as pd

    (out / f"{name}.json").write_text(json.dumps({"config": cfg, "rows": rows, "failures": failures},
                                                 indent=1, default=str) + "\n")
    if not rows:
        return None
    df = pd.DataFrame(rows)
    df.to_csv(out / f"{name}.csv", index=False)
    factors = [c for c in df.columns if c.startswith("x_")]
    value = "forward_speed_m_per_s" if cfg["kind"] == "evaluate" else "final_eval_speed_m_per_s"
    summary = df.groupby(["terrain", *factors])[value].agg(["mean", "std", "count"]).reset_index()
    failed = f"; {len(failures)} failed (see {name}.json)" if failures else ""
    (out / f"{name}.md").write_text(f"# Sweep {name} ({cfg['kind']}, {len(rows)} jobs{failed})\n\n"
                                    f"{value}, mean over individuals and seeds:\n\n" + markdown_table(summary) + "\n")
    return summary.to_string(index=False)
