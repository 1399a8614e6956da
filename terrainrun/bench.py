"""Speed benchmark: the environment against MuJoCo's own stepping of the same model.

All numbers of one run are measured in one process and interleaved (raw, env, raw, env, ...),
and the reported ratios use the median of the rounds, so they hold on a noisy shared machine.
"""
from __future__ import annotations

import statistics
import time
from functools import partial
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

from terrainrun.envs.registration import ENV_IDS, PURE_TERRAIN_ENV_ID, TERRAIN_ENV_ID
from terrainrun.sim import LizardSim, standing_qpos

# PPO throughput is measured on the two pure-terrain ids and MuJoCo's HalfCheetah-v5 (the
# transition and multi-terrain ids step the same physics; measuring them too doubles the run).
HALFCHEETAH = "HalfCheetah-v5"
PPO_ENV_IDS = (*PURE_TERRAIN_ENV_ID.values(), HALFCHEETAH)
# The shipped training settings (every lizard id's block is the same PPO); HalfCheetah-v5 runs
# PPO_SETTINGS_ID's block, and the targets of issue 29 (item 8) are ratios of one run.
SHIPPED_PPO_CONFIG = Path(__file__).resolve().parents[1] / "configs" / "ppo" / "lizard.yaml"
PPO_SETTINGS_ID = PURE_TERRAIN_ENV_ID["solid"]
PPO_TARGETS = {"lizard_vs_halfcheetah": 0.9, "two_envs_vs_one": 1.2}
# Issue 29's env/raw overhead targets, on the v5 task's ids
OVERHEAD_TARGETS = {TERRAIN_ENV_ID["solid"]: 1.10, TERRAIN_ENV_ID["granular"]: 1.25,
                    TERRAIN_ENV_ID["multi"]: 1.25}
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


MAX_STATE_EPISODES = 100      # episodes _visited_states tries for one long enough


def _visited_states(env, rng, n: int, every: int = 20) -> list[np.ndarray]:
    """``n`` MuJoCo integration states (controls and applied forces included) that ``env`` visits
    under random actions, all within one episode (a multi-terrain reset builds another model)."""
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    states, episodes = [], 1
    env.reset(seed=0)
    while len(states) < n:
        for _ in range(every):
            _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
            if term or trunc:
                if episodes == MAX_STATE_EPISODES:
                    raise RuntimeError(f"{env.spec.id if env.spec else env}: {episodes} episodes under random actions"
                                       f" all ended within {n * every} steps; the compiled step is timed on {n}"
                                       f" states {every} steps apart in one episode")
                env.reset()
                states.clear()
                episodes += 1
        model, data = env.unwrapped.sim.model, env.unwrapped.sim.data
        s = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, data, s, spec)
        states.append(s)
    return states


def compiled_physics_ratio(env, rounds: int, rng, n_states: int = 10, repeats: int = 4) -> dict:
    """The lizard's compiled control step alone (``LizardEnv.physics_step``) against ``frame_skip``
    raw ``mj_step`` from the same visited states, each pair timed back to back: the overhead ratio
    with no Python around the compiled step, i.e. the floor that code outside it cannot go below
    (``ratio``, the median over the pairs), and the median raw time per env step (``raw_us``, us)."""
    u = env.unwrapped
    states = _visited_states(env, rng, n_states)
    m, d, spec = u.sim.model, u.sim.data, mujoco.mjtState.mjSTATE_INTEGRATION
    action = np.zeros(env.action_space.shape)
    def raw() -> None:
        mujoco.mj_step(m, d, nstep=u.frame_skip)

    def compiled() -> None:
        u.physics_step(action)

    raws, ratios = [], []
    for k in range(rounds * repeats):
        for s in states:
            pair = {}
            for f in (raw, compiled) if k % 2 else (compiled, raw):     # each first half the time
                mujoco.mj_setState(m, d, s, spec)
                t = time.perf_counter()
                f()
                pair[f] = time.perf_counter() - t
            raws.append(pair[raw])
            ratios.append(pair[compiled] / pair[raw])
    env.reset(seed=0)                     # the env's own state was stepped past the visited ones
    return {"ratio": statistics.median(ratios), "raw_us": statistics.median(raws) * 1e6}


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
                       "frame_skip": frame_skip, "compiled_physics": compiled_physics_ratio(env, rounds, rng)}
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
        "compiled_physics": {k: v["compiled_physics"] for k, v in env.items() if k in ENV_IDS},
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


def overhead_target_lines(result: dict) -> list[str]:
    """Per id of ``OVERHEAD_TARGETS``: the overhead against its target, and what the target leaves
    for the code around the compiled step (the env's checks, observation, reward and info,
    Gymnasium's wrappers) beside what that code takes now, both in us per env step of this run's
    raw step: (target - compiled-physics ratio) and (overhead - compiled-physics ratio) x raw."""
    lines = []
    for env_id, target in OVERHEAD_TARGETS.items():
        if env_id not in result["overhead_ratio"]:
            continue
        over, floor = result["overhead_ratio"][env_id], result["compiled_physics"][env_id]["ratio"]
        raw_us = result["frame_skip"][env_id] * 1e6 / result["raw_steps_per_s"][env_id]
        room = (f"so the target leaves {(target - floor) * raw_us:.0f} us per env step for the code around it"
                if floor < target else "above the target: no code around it can meet it")
        verdict = "met" if over <= target else "missed"
        lines.append(f"overhead, {env_id}: {over:.2f} (target <= {target:.2f}: {verdict});"
                     f" the compiled step alone is {floor:.2f}x raw mj_step, {room}; the code around it takes"
                     f" {(over - floor) * raw_us:.0f} us per env step")
    return lines


def add_physics_floor(result: dict) -> None:
    """Beside each lizard budget, MuJoCo's own time for one env step of that id (``frame_skip`` x
    its raw ``mj_step``, us; ``physics_us``): a budget below it cannot be met by any code around
    MuJoCo, only by less physics per control step."""
    for b in result["ppo_ratios"]["budget"].values():
        raw = result["raw_steps_per_s"].get(b["env_id"])
        if raw:
            b["physics_us"] = result["frame_skip"][b["env_id"]] * 1e6 / raw
