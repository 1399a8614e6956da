"""Time to a forward speed: how long the shipped training config takes to its first evaluation at
0.8 m/s (``terrainrun bench --time-to-speed``), for a new run or runs trained before."""
from __future__ import annotations

import json
import statistics
import time
from pathlib import Path

from terrainrun import bench
from terrainrun.envs.registration import ENV_IDS
from terrainrun.training.evaluations import first_time_to_speed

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
                          f" {bench.SHIPPED_PPO_CONFIG.name} ({', '.join(ENV_IDS)})")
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
    cfg = train_block(bench.SHIPPED_PPO_CONFIG if config is None else config, env_id, n_timesteps=max_timesteps,
                      settings={"stop_at_speed_m_per_s": speed}, where="bench --time-to-speed")
    machine = bench.machine_description()          # before the training adds its own load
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
