"""Speed benchmark: the environment against MuJoCo's own stepping of the same model.

All numbers of one run are measured in one process and interleaved (raw, env, raw, env, ...),
and the reported ratios use the median of the rounds, so they hold on a noisy shared machine.
"""
from __future__ import annotations

import json
import statistics
import time
from functools import partial
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

from terrainrun.envs.registration import ENV_IDS, PURE_TERRAIN_ENV_ID
from terrainrun.sim import LizardSim, standing_qpos
from terrainrun.training.evaluations import first_time_to_speed

# PPO throughput is measured on the two pure-terrain ids and MuJoCo's HalfCheetah-v5 (the
# transition and multi-terrain ids step the same physics; measuring them too doubles the run).
HALFCHEETAH = "HalfCheetah-v5"
PPO_ENV_IDS = (*PURE_TERRAIN_ENV_ID.values(), HALFCHEETAH)
# The shipped training settings (every lizard id's block is the same PPO); HalfCheetah-v5 runs
# PPO_SETTINGS_ID's block, and the targets of issue 29 (item 8) are ratios of one run.
SHIPPED_PPO_CONFIG = Path(__file__).resolve().parents[1] / "configs" / "ppo" / "lizard.yaml"
PPO_SETTINGS_ID = PURE_TERRAIN_ENV_ID["solid"]
PPO_TARGETS = {"lizard_vs_halfcheetah": 0.9, "two_envs_vs_one": 1.2}
# Gymnasium's own MuJoCo envs, measured as the lizard is (env step / frame_skip over their model's
# raw mj_step): what the overhead ratio of a well-kept Python env is on the same CPU.
GYMNASIUM_REFERENCE_IDS = (HALFCHEETAH, "Ant-v5", "Hopper-v5")


def _raw_substep_s(terrain: str, n: int, actuation: str = "servo") -> float:
    """Seconds per ``mj_step`` of the compiled lizard model with ``actuation``'s actuators (a
    muscle model's activations integrated too), no Python in the loop (granular law off)."""
    sim = LizardSim(terrain=terrain, actuation=actuation)
    sim.reset_state(standing_qpos(sim), np.zeros(sim.model.nv))
    sim.data.qvel[0] = 0.5
    mujoco.mj_step(sim.model, sim.data, nstep=50)
    t = time.perf_counter()
    mujoco.mj_step(sim.model, sim.data, nstep=n)
    return (time.perf_counter() - t) / n


def _env_step_s(env, n: int, rng) -> float:
    env.reset(seed=0)
    actions = rng.uniform(-1, 1, (n,) + env.action_space.shape).astype(np.float32)
    t = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return (time.perf_counter() - t) / n


def _interleaved(raw, env, rounds: int, env_steps: int, rng) -> tuple[float, float]:
    """Medians over ``rounds`` of ``raw()`` (s per substep) and of ``env``'s step (s), alternated."""
    raws, steps = [], []
    for _ in range(rounds):
        raws.append(raw())
        steps.append(_env_step_s(env, env_steps, rng))
    return statistics.median(raws), statistics.median(steps)


def measure_env(rounds: int = 5, env_steps: int = 400, raw_steps: int = 4000, gymnasium_steps: int = 1000) -> dict:
    rng = np.random.default_rng(0)
    out = {}
    for env_id in ENV_IDS:
        terrain = "granular" if "Granular" in env_id else "solid"
        env = gym.make(env_id)
        frame_skip = env.unwrapped.frame_skip
        dt = env.unwrapped.dt
        actuation = env.unwrapped.task.body.actuation
        _env_step_s(env, 20, rng)               # warm-up (compiled kernels load from cache)
        r, e = _interleaved(partial(_raw_substep_s, terrain, raw_steps, actuation), env, rounds, env_steps, rng)
        out[env_id] = {"raw_steps_per_s": 1.0 / r, "env_steps_per_s": 1.0 / e,
                       "overhead_ratio": (e / frame_skip) / r, "realtime_factor": dt / e,
                       "frame_skip": frame_skip}
        env.close()
    try:
        out["gymnasium"] = {env_id: _measure_gymnasium(env_id, rounds, rng, gymnasium_steps, raw_steps)
                            for env_id in GYMNASIUM_REFERENCE_IDS}
        out["halfcheetah_env_steps_per_s"] = out["gymnasium"][HALFCHEETAH]["env_steps_per_s"]
    except Exception as err:  # gymnasium[mujoco] assets missing
        out["gymnasium"], out["halfcheetah_env_steps_per_s"] = {}, None
        out["halfcheetah_error"] = repr(err)
    return out


def _measure_gymnasium(env_id: str, rounds: int, rng, env_steps: int = 1000, raw_steps: int = 4000) -> dict:
    """A Gymnasium MuJoCo env's steps/s and overhead ratio, measured as ``measure_env`` measures the
    lizard's (raw: ``mj_step`` of its model from a reset state, no Python in the loop)."""
    env = gym.make(env_id)
    env.reset(seed=0)
    model, frame_skip = env.unwrapped.model, env.unwrapped.frame_skip
    start = env.unwrapped.data.qpos.copy()

    def raw() -> float:
        data = mujoco.MjData(model)
        data.qpos[:] = start
        mujoco.mj_step(model, data, nstep=50)
        t = time.perf_counter()
        mujoco.mj_step(model, data, nstep=raw_steps)
        return (time.perf_counter() - t) / raw_steps

    _env_step_s(env, 50, rng)
    r, e = _interleaved(raw, env, rounds, env_steps, rng)
    env.close()
    return {"raw_steps_per_s": 1.0 / r, "env_steps_per_s": 1.0 / e, "overhead_ratio": (e / frame_skip) / r,
            "frame_skip": frame_skip}


class _PhaseClock:
    """Wall time of a PPO run's rollouts (SB3's on_rollout_start .. on_rollout_end) and of its vec
    env's ``step`` calls (what PPO waits for: the envs, their wrappers, VecNormalize, the pipes)."""

    def __init__(self, venv):
        from stable_baselines3.common.callbacks import BaseCallback

        self.rollout_s = self.step_s = 0.0
        clock, step = self, venv.step

        def timed_step(actions):
            t = time.perf_counter()
            out = step(actions)
            clock.step_s += time.perf_counter() - t
            return out

        venv.step = timed_step

        class Hooks(BaseCallback):
            def _on_rollout_start(self):
                clock._t = time.perf_counter()

            def _on_rollout_end(self):
                clock.rollout_s += time.perf_counter() - clock._t

            def _on_step(self):
                return True

        self.callback = Hooks()


def shipped_ppo_config(env_id: str, path=SHIPPED_PPO_CONFIG) -> dict:
    """The resolved training block ``terrainrun train`` runs for ``env_id`` (``configs/ppo/lizard.yaml``);
    an id that is not terrainrun's (HalfCheetah-v5) gets ``PPO_SETTINGS_ID``'s block without its
    env_kwargs (the lizard's keywords): the same PPO, network, normalization, vec env and threads."""
    from terrainrun.training.config import load_config

    cfg = load_config(path, env_id if env_id in ENV_IDS else PPO_SETTINGS_ID)
    return cfg if env_id in ENV_IDS else {**cfg, "env_kwargs": {}}


def _ppo_run(env_id: str, n_envs: int, ppo_overrides: dict):
    """(model, callbacks, clock) built as ``terrainrun train`` builds them (``train.make_envs``, the
    policy keywords, ``runtime.RolloutUpdateThreads``), with ``n_envs`` envs."""
    from stable_baselines3 import PPO

    from terrainrun.training import runtime
    from terrainrun.training.train import _policy_kwargs, make_envs

    cfg = shipped_ppo_config(env_id)
    cfg = {**cfg, "n_envs": n_envs, "ppo": {**cfg["ppo"], **ppo_overrides}}
    venv, eval_env = make_envs(env_id, cfg, seed=0)
    eval_env.close()
    model = PPO(cfg["policy"], venv, seed=0, verbose=0, device="cpu", policy_kwargs=_policy_kwargs(cfg), **cfg["ppo"])
    clock = _PhaseClock(venv)
    return model, [runtime.RolloutUpdateThreads(cfg["torch_threads"]), clock.callback], clock


def _ppo_round(model, callbacks, clock, iterations: int) -> dict:
    """One timed stretch of ``iterations`` PPO iterations (rollout + update): steps/s and the us per
    env step of the vec env's steps, of the rest of the rollout (policy forward, buffer) and of the update."""
    clock.rollout_s = clock.step_s = 0.0
    n0, t = model.num_timesteps, time.perf_counter()
    model.learn(iterations * model.n_steps * model.n_envs, callback=callbacks, reset_num_timesteps=False)
    wall, n = time.perf_counter() - t, model.num_timesteps - n0
    us = 1e6 / n
    return {"steps_per_s": n / wall, "env_step_us": clock.step_s * us,
            "rollout_rest_us": (clock.rollout_s - clock.step_s) * us, "update_us": (wall - clock.rollout_s) * us}


def measure_ppo(n_envs_list=(1, 2), timesteps: int = 2048, env_ids=PPO_ENV_IDS, rounds: int = 3,
                ppo_overrides: dict | None = None) -> dict:
    """PPO with the shipped settings (``shipped_ppo_config``), every (env id, n_envs) built first,
    then timed in interleaved rounds (a warm-up round first, not counted): each round runs whole
    PPO iterations, at least ``timesteps`` env steps. ``{env_id: {str(n_envs): {"rounds": [per
    round: steps_per_s, env_step_us, rollout_rest_us, update_us], ...their medians}}}``.
    ``ppo_overrides`` (tests only) replace PPO keywords, e.g. a short n_steps."""
    runs = {(e, n): _ppo_run(e, n, ppo_overrides or {}) for e in env_ids for n in n_envs_list}
    out = {e: {str(n): {"rounds": []} for n in n_envs_list} for e in env_ids}
    try:
        for r in range(rounds + 1):
            for (e, n), (model, callbacks, clock) in runs.items():
                iterations = max(1, -(-timesteps // (model.n_steps * n)))
                row = _ppo_round(model, callbacks, clock, iterations)
                if r:
                    out[e][str(n)]["rounds"].append(row)
    finally:
        for model, _, _ in runs.values():
            model.get_env().close()
    for per in out.values():
        for res in per.values():
            res.update({k: statistics.median(row[k] for row in res["rounds"]) for k in res["rounds"][0]})
    return out


def _spread(values, target: float) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "target": target,
            "met": statistics.median(values) >= target}


def _budget(rounds, reference_rounds, target: float) -> dict:
    """The longest vec env step (us per env step) that meets ``target`` x the reference's steps/s
    with the rest of PPO (policy, buffer, update) as measured, per round, and the measured one."""
    most = [1e6 / ref["steps_per_s"] / target - (1e6 / r["steps_per_s"] - r["env_step_us"])
            for r, ref in zip(rounds, reference_rounds)]
    return {"env_step_us": statistics.median(r["env_step_us"] for r in rounds),
            "max_env_step_us": statistics.median(most)}


def ppo_ratios(ppo: dict) -> dict:
    """The targets of issue 29 from one ``measure_ppo`` result, each ratio taken per round (the
    numbers of a round ran minutes apart at most) and summarized as median, min and max:
    ``lizard_vs_halfcheetah`` (a lizard id's steps/s / HalfCheetah-v5's, one env each) and
    ``two_envs_vs_one`` (every id), against ``PPO_TARGETS``; and, for each lizard id, the env step
    each target implies (``budget``: the longest vec env step per env step, as PPO sees it, that
    meets it with the rest of PPO as measured, against the measured one)."""
    lizard_target, two_target = PPO_TARGETS["lizard_vs_halfcheetah"], PPO_TARGETS["two_envs_vs_one"]
    out = {"lizard_vs_halfcheetah": {}, "two_envs_vs_one": {}, "budget": {}}
    hc = ppo.get(HALFCHEETAH, {}).get("1")
    for env_id, per in ppo.items():
        one, two = per.get("1"), per.get("2")
        if one is None:
            continue
        if hc is not None and env_id != HALFCHEETAH:
            out["lizard_vs_halfcheetah"][env_id] = _spread(
                [a["steps_per_s"] / b["steps_per_s"] for a, b in zip(one["rounds"], hc["rounds"])], lizard_target)
            out["budget"][f"{env_id} n_envs=1 vs {HALFCHEETAH}"] = {
                **_budget(one["rounds"], hc["rounds"], lizard_target), "env_id": env_id}
        if two is not None:
            out["two_envs_vs_one"][env_id] = _spread(
                [a["steps_per_s"] / b["steps_per_s"] for a, b in zip(two["rounds"], one["rounds"])], two_target)
            if env_id != HALFCHEETAH:
                out["budget"][f"{env_id} n_envs=2 vs n_envs=1"] = {
                    **_budget(two["rounds"], one["rounds"], two_target), "env_id": env_id}
    return out


def ppo_report_lines(res: dict) -> list[str]:
    """What ``terrainrun bench`` prints of the PPO part of ``run_bench``'s result."""
    s, ppo = res["ppo_settings"], res["ppo"]
    lines = [f"PPO with the shipped settings of {s['source']}: n_steps {s['n_steps']} per env, batch {s['batch_size']},"
             f" {s['n_epochs']} epochs, net_arch {s['net_arch']}, VecNormalize {s['normalize']};",
             f"  torch threads: rollout {s['rollout_threads']}, update {s['update_threads']};"
             f" vec env: {s['vec_env']}; {HALFCHEETAH} with the same settings",
             f"  {s['rounds']} interleaved rounds, median [min-max]; the last three columns in us per env step",
             f"{'env':34s}{'n_envs':>7s}{'steps/s':>20s}{'vec env step':>14s}{'rest of rollout':>17s}{'update':>9s}"]
    for env_id, per in ppo.items():
        for n, r in per.items():
            sps = [x["steps_per_s"] for x in r["rounds"]]
            lines.append(f"{env_id:34s}{n:>7s}{r['steps_per_s']:9.0f} [{min(sps):.0f}-{max(sps):.0f}]".ljust(61)
                         + f"{r['env_step_us']:14.0f}{r['rollout_rest_us']:17.0f}{r['update_us']:9.0f}")
    ratios = res["ppo_ratios"]
    for key, what in (("lizard_vs_halfcheetah", f"PPO steps/s / {HALFCHEETAH}'s, one env each"),
                      ("two_envs_vs_one", "PPO steps/s with two envs / with one env")):
        for env_id, q in ratios[key].items():
            lines.append(f"ratio {what}, {env_id}: {q['median']:.2f} [{q['min']:.2f}-{q['max']:.2f}]"
                         f" (target >= {q['target']:.2f}: {'met' if q['met'] else 'missed'})")
    for what, b in ratios["budget"].items():
        floor = b.get("physics_us")
        lines.append(f"budget, {what}: the target needs the vec env step <= {b['max_env_step_us']:.0f} us per env"
                     f" step with the rest of PPO as measured; it is {b['env_step_us']:.0f} us"
                     + ("" if floor is None else f"; MuJoCo alone steps the model in {floor:.0f} us per env step"
                        + (" (the target needs less than MuJoCo's own step)" if b["max_env_step_us"] < floor else "")))
    return lines


def ppo_settings(rounds: int) -> dict:
    """What ``measure_ppo`` runs, for the report: the shipped block's PPO keywords and runtime."""
    from terrainrun.training import runtime

    cfg = shipped_ppo_config(PPO_SETTINGS_ID)
    n = runtime.IN_PROCESS_MAX_ENVS
    vec_env = ", ".join(f"n_envs {k}: {runtime.in_process_vec_env_cls({**cfg, 'n_envs': k}).__name__}"
                        for k in range(1, n + 1))
    if cfg["vec_env"] == "subproc":
        vec_env += f", more: SubprocVecEnv ({runtime.SUBPROC_START_METHOD})"
    return {"source": f"{SHIPPED_PPO_CONFIG.parent.parent.name}/{SHIPPED_PPO_CONFIG.parent.name}/"
                      f"{SHIPPED_PPO_CONFIG.name} {PPO_SETTINGS_ID}",
            **{k: cfg["ppo"][k] for k in ("n_steps", "batch_size", "n_epochs", "learning_rate")},
            "net_arch": cfg["policy_kwargs"].get("net_arch"), "normalize": cfg["normalize"],
            "rollout_threads": runtime.ROLLOUT_THREADS, "update_threads": cfg["torch_threads"],
            "vec_env": vec_env,
            "rounds": rounds}


def machine_description() -> dict:
    import os
    import platform

    from terrainrun.versions import cpu_description

    return {"cpu": cpu_description(), "cpu_count": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "mujoco": mujoco.__version__,
            "load_average_1min_at_start": os.getloadavg()[0] if hasattr(os, "getloadavg") else None}


def machine_line(m: dict) -> str:
    load = m.get("load_average_1min_at_start")
    return (f"CPU: {m['cpu']}, {m['cpu_count']} cores; load average (1 min) before the run: "
            + ("unknown" if load is None else f"{load:.2f}" + (" (shared: other processes were running)"
                                                               if load >= 0.5 else "")))


def run_bench(rounds: int = 5, ppo: bool = True, ppo_timesteps: int = 2048, ppo_rounds: int = 3) -> dict:
    machine = machine_description()          # the load average before this run adds its own
    env = measure_env(rounds=rounds)
    result = {
        "raw_steps_per_s": {k: v["raw_steps_per_s"] for k, v in env.items() if k in ENV_IDS},
        "env_steps_per_s": {k: v["env_steps_per_s"] for k, v in env.items() if k in ENV_IDS},
        "overhead_ratio": {k: v["overhead_ratio"] for k, v in env.items() if k in ENV_IDS},
        "realtime_factor": {k: v["realtime_factor"] for k, v in env.items() if k in ENV_IDS},
        "halfcheetah_env_steps_per_s": env["halfcheetah_env_steps_per_s"],
        "gymnasium": env["gymnasium"],
        **({"halfcheetah_error": env["halfcheetah_error"]} if "halfcheetah_error" in env else {}),
        "frame_skip": {k: v["frame_skip"] for k, v in env.items() if k in ENV_IDS},
        "machine": machine,
        "rounds": rounds,
    }
    if ppo:
        result["ppo_settings"] = ppo_settings(ppo_rounds)
        result["ppo"] = measure_ppo(timesteps=ppo_timesteps, rounds=ppo_rounds)
        result["ppo_steps_per_s"] = {e: {n: r["steps_per_s"] for n, r in per.items()}
                                     for e, per in result["ppo"].items()}
        result["ppo_ratios"] = ppo_ratios(result["ppo"])
        add_physics_floor(result)
    return result


def add_physics_floor(result: dict) -> None:
    """Beside each lizard budget, MuJoCo's own time for one env step of that id (``frame_skip`` x
    its raw ``mj_step``, us; ``physics_us``): a budget below it cannot be met by any code around
    MuJoCo, only by less physics per control step."""
    for b in result["ppo_ratios"]["budget"].values():
        raw = result["raw_steps_per_s"].get(b["env_id"])
        if raw:
            b["physics_us"] = result["frame_skip"][b["env_id"]] * 1e6 / raw


# ---------------------------------------------------------------- time to a forward speed
# The target: the shipped config's first evaluation at >= 0.8 m/s within 10 minutes of
# training on the 2-core machine (the docs quote the median over 3 seeds).
TIME_TO_SPEED_M_PER_S = 0.8
TIME_TO_SPEED_TARGET_S = 600.0


def check_time_to_speed_options(env_id: str | None = None, seed=None, max_timesteps=None, speed=None) -> None:
    """The options of ``bench --time-to-speed``, each error naming the flag, the value and what is
    allowed (a ConfigError); None passes (a default)."""
    from terrainrun.common import is_finite_number
    from terrainrun.config import ConfigError, check_number, check_seed, short_repr
    from terrainrun.training.config import MAX_STOP_SPEED_M_PER_S, MAX_TIMESTEPS

    if env_id is not None and env_id not in ENV_IDS:
        raise ConfigError(f"--time-to-speed has value {short_repr(env_id, 80)}; allowed: an env id of"
                          f" {SHIPPED_PPO_CONFIG.name} ({', '.join(ENV_IDS)})")
    check_seed("--seed", seed)
    if max_timesteps is not None and not (is_finite_number(max_timesteps) and float(max_timesteps).is_integer()
                                          and 1 <= max_timesteps <= MAX_TIMESTEPS):
        raise ConfigError(f"--max-timesteps has value {short_repr(max_timesteps, 80)}; allowed: a whole number in"
                          " [1, 1e12] (the total timesteps)")
    check_number("--speed", speed, 0, MAX_STOP_SPEED_M_PER_S, lo_open=True, unit="m/s")


def time_to_speed(env_id: str, seed: int = 0, max_timesteps=None, speed: float = TIME_TO_SPEED_M_PER_S,
                  out=None, config=None) -> dict:
    """Train ``env_id`` with its block of the shipped config (``config``: another training file,
    for tests), resolved as ``terrainrun train --env ENV_ID`` resolves it, with ``n_timesteps``
    ``max_timesteps`` (default: the block's) and ``stop_at_speed_m_per_s`` ``speed``, into ``out``
    (default: a temporary directory, deleted afterwards); then ``run_time_to_speed`` of the run,
    with the machine and its load average from before the training."""
    import shutil
    import sys
    import tempfile

    from terrainrun.training.config import train_block
    from terrainrun.training.train import train

    check_time_to_speed_options(env_id, seed, max_timesteps, speed)
    cfg = train_block(SHIPPED_PPO_CONFIG if config is None else config, env_id, n_timesteps=max_timesteps,
                      settings={"stop_at_speed_m_per_s": speed}, where="bench --time-to-speed")
    machine = machine_description()          # before the training adds its own load
    root = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="terrainrun-bench-"))
    t = time.perf_counter()
    try:
        run = train(env_id, cfg, seed, root, command=sys.argv)
        res = run_time_to_speed(run, speed, machine=machine)
    finally:
        if out is None:
            shutil.rmtree(root, ignore_errors=True)
    res.update({"bench_wall_s": round(time.perf_counter() - t, 1), "max_timesteps": cfg["n_timesteps"],
                "run_dir": str(run) if out is not None else None})
    return res


def _json_file(path: Path) -> dict:
    """A run's status.json or meta.json ({} when absent or unreadable)."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _run_identity(run: Path) -> dict:
    """env id and seed from a run's config.yaml, CPU and load from its meta.json (None where absent)."""
    from terrainrun.training.config import load_yaml_mapping

    out = {"env_id": None, "seed": None, "machine": {}}
    try:
        raw = load_yaml_mapping(run / "config.yaml")
        out["seed"] = raw.get("seed")
        out["env_id"] = next((k for k in raw if k != "seed"), None)
    except (OSError, ValueError):
        pass
    meta = _json_file(run / "meta.json")
    versions = meta.get("versions") if isinstance(meta.get("versions"), dict) else {}
    out["machine"] = {"cpu": versions.get("cpu"), "cpu_count": meta.get("cpu_count"),
                      "load_average_1min_at_start": meta.get("load_average_1min_at_start")}
    return out


def run_time_to_speed(run, speed: float = TIME_TO_SPEED_M_PER_S, machine: dict | None = None) -> dict:
    """The time to ``speed`` of a run directory (trained here or elsewhere): ``first_time_to_speed``
    of its evaluations.csv with its env id, seed and machine (``machine``, else what its meta.json
    recorded), its trained timesteps and training clock (status.json, else the last evaluation's)
    and the verdict against ``TIME_TO_SPEED_TARGET_S`` (``met``: True, False, or None when the run
    ended before the target without reaching the speed)."""
    check_time_to_speed_options(speed=speed)
    run = Path(run)
    first = first_time_to_speed(run / "evaluations.csv", speed)
    ident = _run_identity(run)
    status = _json_file(run / "status.json")
    trained_s = status.get("wall_clock_s") if isinstance(status.get("wall_clock_s"), (int, float)) else None
    res = {**ident, "run_dir": str(run), "machine": machine if machine is not None else ident["machine"], **first,
           "trained_timesteps": status.get("num_timesteps", first["evaluated_timesteps"]),
           "training_wall_clock_s": trained_s, "interrupted_by_signal": status.get("interrupted_by_signal"),
           "error": status.get("error"), "target_s": TIME_TO_SPEED_TARGET_S}
    res["met"] = _verdict([_bounds(res)])[2]
    return res


def _bounds(res: dict) -> tuple[float, float]:
    """(lower, upper) bound of a run's time to the speed: the time itself when reached, else
    (the training clock it ran without reaching it, infinity)."""
    if res["reached"]:
        return res["wall_clock_s"], res["wall_clock_s"]
    known = [t for t in (res.get("training_wall_clock_s"), res.get("evaluated_wall_clock_s")) if t is not None]
    return max(known, default=0.0), float("inf")


def _verdict(bounds: list[tuple[float, float]]) -> tuple[float, float, bool | None]:
    """(lower, upper) bound of the median time and whether it meets the target (None: undecided,
    some runs stopped before the target without reaching the speed)."""
    lo = statistics.median(b[0] for b in bounds)
    hi = statistics.median(b[1] for b in bounds)
    met = True if hi <= TIME_TO_SPEED_TARGET_S else False if lo > TIME_TO_SPEED_TARGET_S else None
    return lo, hi, met


def _verdict_text(met: bool | None, trained_s=None) -> str:
    text = {True: "met", False: "missed", None: "not decided"}[met]
    if met is None and trained_s is not None:
        text += f" (the training stopped at {trained_s:.1f} s without reaching the speed)"
    return f"target <= {TIME_TO_SPEED_TARGET_S:.0f} s: {text}"


def _machine_text(m: dict) -> str:
    cpu = m.get("cpu") or "not recorded"
    cores = f", {m['cpu_count']} cores" if m.get("cpu_count") else ""
    load = m.get("load_average_1min_at_start")
    return f"CPU {cpu}{cores}, load average (1 min) before {'not recorded' if load is None else f'{load:.2f}'}"


def time_to_speed_line(res: dict) -> str:
    """One line: env id, seed, CPU, load average before, the first evaluation at >= the speed (the
    training's clock, evaluations included, and its timesteps) or the best speed, the target."""
    head = (f"time to {res['speed_target_m_per_s']:g} m/s: {res.get('env_id') or 'env id not recorded'},"
            f" seed {res.get('seed')}, {_machine_text(res.get('machine') or {})}: ")
    if res["reached"]:
        body = (f"{res['wall_clock_s']:.1f} s, {res['timesteps']} timesteps (the first evaluation at >="
                f" {res['speed_target_m_per_s']:g} m/s: {res['speed_m_per_s']:.3f} m/s; the training's clock,"
                " evaluations included)")
    else:
        best = res["best_speed_m_per_s"]
        body = (f"not reached in {res['trained_timesteps']} timesteps, best "
                + ("none (no evaluation ran)" if best is None else f"{best:.3f} m/s"))
    if res.get("interrupted_by_signal") is not None or res.get("error"):
        from terrainrun.training.signals import signal_name

        why = res.get("error") or signal_name(res["interrupted_by_signal"])
        body += f" (the training stopped early: {why})"
    trained_s = None if res["reached"] else _bounds(res)[0]
    where = f" [{res['run_dir']}]" if res.get("run_dir") else ""
    return f"{head}{body}; {_verdict_text(res['met'], trained_s)}{where}"


def runs_time_to_speed(runs, speed: float = TIME_TO_SPEED_M_PER_S) -> dict:
    """``run_time_to_speed`` of each run directory and the median over them (``median_s`` /
    ``median_timesteps``: None when the median run did not reach the speed; the verdict takes the
    runs that did not as at least their training clock)."""
    results = [run_time_to_speed(r, speed) for r in runs]
    lo, hi, met = _verdict([_bounds(r) for r in results])
    steps = statistics.median(r["timesteps"] if r["reached"] else float("inf") for r in results)
    return {"runs": results, "speed_target_m_per_s": float(speed), "target_s": TIME_TO_SPEED_TARGET_S,
            "median_s": hi if hi != float("inf") else None,
            "median_timesteps": steps if steps != float("inf") else None,
            "median_at_least_s": lo, "reached": sum(r["reached"] for r in results), "met": met}


def median_line(res: dict) -> str:
    n, k, speed = len(res["runs"]), res["reached"], res["speed_target_m_per_s"]
    if res["median_s"] is None:
        text = f"not reached (at least {res['median_at_least_s']:.1f} s)"
    else:
        text = f"{res['median_s']:.1f} s, {res['median_timesteps']:.0f} timesteps"
    return f"median over {n} run(s): {text} ({k} of {n} reached {speed:g} m/s); {_verdict_text(res['met'])}"
