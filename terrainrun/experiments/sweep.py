"""Many evaluation (or short training) jobs over terrain x individual x seed x morphology, run on
Ray: locally by default, or on an existing cluster (``address``). Results come back as one table.

A sweep config (YAML, ``configs/sweep/<name>.yaml``)::

    kind: evaluate                 # evaluate | train
    agent: agents/LizardGranular-v0   # evaluate: the agent; train: the config block's env id comes from terrain
    terrains: [solid, granular]
    individuals: [0, 1, 2]         # indices into sample_individuals(n, individual_seed)
    individual_seed: 0
    seeds: [0]
    morphology:                    # Morphology field -> list of factors (x the individual's value)
      hind_foot_area_m2: [0.5, 1.0, 2.0]
    seconds: 2.0                   # evaluate: simulated time per job, s
    n_timesteps: 20000             # train: PPO steps per job
    config: configs/ppo/lizard.yaml   # train: hyperparameters
    num_cpus_per_job: 1

Every job is one grid point; its row carries the grid point and the measured forward speed (m/s),
muscle positive power (W), whether it fell, and (train) the final evaluation speed.
"""
from __future__ import annotations

import dataclasses
import itertools
import math
import time
from pathlib import Path

import yaml

from terrainrun.envs.registration import PURE_TERRAIN_ENV_ID

SWEEP_KEYS = {"kind", "agent", "terrains", "individuals", "individual_seed", "seeds", "morphology",
              "seconds", "n_timesteps", "config", "num_cpus_per_job"}


def load_sweep(path: str | Path) -> dict:
    """Read and validate a sweep YAML; errors name the key, the value and what is allowed."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"sweep config {str(p)!r} not found")
    raw = yaml.safe_load(p.read_text()) or {}
    return validate_sweep(raw, str(p))


def validate_sweep(raw: dict, where: str = "sweep") -> dict:
    from terrainrun.model.morphology import Morphology
    unknown = set(raw) - SWEEP_KEYS
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(SWEEP_KEYS)}")
    cfg = {"kind": "evaluate", "terrains": ["solid", "granular"], "individuals": [0], "individual_seed": 0,
           "seeds": [0], "morphology": {}, "seconds": 2.0, "n_timesteps": 20000,
           "config": "configs/ppo/lizard.yaml", "num_cpus_per_job": 1, **raw}
    if cfg["kind"] not in ("evaluate", "train"):
        raise ValueError(f"{where}: key 'kind' has value {cfg['kind']!r}; allowed: 'evaluate', 'train'")
    if cfg["kind"] == "evaluate" and not cfg.get("agent"):
        raise ValueError(f"{where}: key 'agent' is required for kind 'evaluate' (an agent directory)")
    for t in cfg["terrains"]:
        if t not in PURE_TERRAIN_ENV_ID:
            raise ValueError(f"{where}: key 'terrains' has value {t!r}; allowed: {list(PURE_TERRAIN_ENV_ID)}")
    for key in ("individuals", "seeds"):
        vals = cfg[key]
        if not isinstance(vals, list) or not vals or not all(isinstance(v, int) and v >= 0 for v in vals):
            raise ValueError(f"{where}: key {key!r} has value {vals!r}; allowed: a non-empty list of integers >= 0")
    fields = {f.name for f in dataclasses.fields(Morphology)}
    for name, factors in cfg["morphology"].items():
        if name not in fields:
            raise ValueError(f"{where}: morphology key {name!r} is not a Morphology field; allowed: {sorted(fields)}")
        if not isinstance(factors, list) or not factors or not all(
                isinstance(f, (int, float)) and math.isfinite(f) and f > 0 for f in factors):
            raise ValueError(f"{where}: morphology[{name!r}] has value {factors!r}; allowed: a list of numbers > 0")
    if not (isinstance(cfg["seconds"], (int, float)) and cfg["seconds"] > 0):
        raise ValueError(f"{where}: key 'seconds' has value {cfg['seconds']!r}; allowed: a number > 0 (s)")
    if not (isinstance(cfg["n_timesteps"], int) and cfg["n_timesteps"] > 0):
        raise ValueError(f"{where}: key 'n_timesteps' has value {cfg['n_timesteps']!r}; allowed: an integer > 0")
    return cfg


def expand_jobs(cfg: dict) -> list[dict]:
    """The grid: one job per terrain x individual x seed x morphology point."""
    names = sorted(cfg["morphology"])
    grids = [cfg["morphology"][n] for n in names] or [[]]
    points = list(itertools.product(*grids)) if names else [()]
    jobs = []
    for terrain, ind, seed, point in itertools.product(cfg["terrains"], cfg["individuals"], cfg["seeds"], points):
        jobs.append({"kind": cfg["kind"], "terrain": terrain, "individual": ind, "seed": seed,
                     "individual_seed": cfg["individual_seed"], "morphology_factors": dict(zip(names, point)),
                     "agent": cfg.get("agent"), "seconds": float(cfg["seconds"]),
                     "n_timesteps": int(cfg["n_timesteps"]), "config": cfg["config"]})
    return jobs


def _morphology(job: dict):
    from terrainrun.model.morphology import sample_individuals
    ind = sample_individuals(job["individual"] + 1, seed=job["individual_seed"])[job["individual"]]
    return dataclasses.replace(ind, **{k: f * getattr(ind, k) for k, f in job["morphology_factors"].items()})


def run_job(job: dict) -> dict:
    """Run one grid point in this process (what each Ray task calls)."""
    import gymnasium as gym

    t0 = time.time()
    row = {k: job[k] for k in ("kind", "terrain", "individual", "seed")}
    row.update({f"x_{k}": v for k, v in job["morphology_factors"].items()})
    morph = _morphology(job)
    if job["kind"] == "train":
        import tempfile

        from terrainrun.training.config import load_config, validate_block
        from terrainrun.training.train import train
        env_id = PURE_TERRAIN_ENV_ID[job["terrain"]]
        cfg = load_config(job["config"], env_id)
        cfg.update(n_timesteps=job["n_timesteps"], n_envs=1, eval_freq=max(job["n_timesteps"] // 2, 1000),
                   checkpoint_freq=job["n_timesteps"])
        cfg["env_kwargs"].update(morphology=morph.to_dict(), randomize_morphology=False)
        cfg = validate_block(env_id, cfg, "sweep job")
        with tempfile.TemporaryDirectory() as tmp:
            run_dir = train(env_id, cfg, job["seed"], Path(tmp), command=["terrainrun", "sweep"])
            import pandas as pd
            ev = pd.read_csv(run_dir / "evaluations.csv")
        row.update(final_eval_speed_m_per_s=float(ev["mean_forward_speed_m_per_s"].iloc[-1]),
                   final_eval_falls=int(ev["falls"].iloc[-1]))
    else:
        from terrainrun.training.agents import load_agent
        agent = load_agent(job["agent"])
        kwargs = dict(agent.env_kwargs, terrain=job["terrain"], morphology=morph, randomize_morphology=False)
        env = gym.make(PURE_TERRAIN_ENV_ID[job["terrain"]], max_episode_steps=None, **kwargs).unwrapped
        obs, _ = env.reset(seed=job["seed"])
        x0 = env.sim.com()[0]
        work0 = float(env.sim.ledger.actuator_positive_J.sum())
        n = int(round(job["seconds"] / env.dt))
        fell = False
        for k in range(n):
            obs, _, term, _, info = env.step(agent.act(obs))
            if term:
                fell = True
                break
        t = (k + 1) * env.dt
        row.update(forward_speed_m_per_s=float((env.sim.com()[0] - x0) / t), simulated_s=t, fell=fell,
                   muscle_positive_power_W=float((env.sim.ledger.actuator_positive_J.sum() - work0) / t))
        env.close()
    row["wall_s"] = time.time() - t0
    return row


def run_sweep(cfg: dict, address: str | None = None, num_cpus: int | None = None, log=print) -> list[dict]:
    """Run every job of ``cfg`` as a Ray task; rows in grid order."""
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
        task = ray.remote(num_cpus=cfg["num_cpus_per_job"])(run_job)
        refs = [task.remote(j) for j in jobs]
        rows = [None] * len(refs)
        pending = {r: i for i, r in enumerate(refs)}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            i = pending.pop(done[0])
            rows[i] = ray.get(done[0])
            log(f"job {i + 1}/{len(jobs)} done: {rows[i]}")
        return rows
    finally:
        if started_here:
            ray.shutdown()
