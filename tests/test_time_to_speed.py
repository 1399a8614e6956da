"""Time to a forward speed: ``stop_at_speed_m_per_s`` (the training's own setting, a normal end),
``first_time_to_speed`` on evaluations.csv, and ``terrainrun bench --time-to-speed`` /
``--time-to-speed-of``."""
import csv
import json
import re

import pytest
import yaml

from terrainrun.bench import SHIPPED_PPO_CONFIG
from terrainrun.cli.main import main
from terrainrun.config import ConfigError
from terrainrun.time_to_speed import (
    TIME_TO_SPEED_TARGET_S,
    first_time_to_speed,
    median_line,
    run_time_to_speed,
    runs_time_to_speed,
    time_to_speed_line,
)
from terrainrun.training.config import load_config, train_block, validate_block
from terrainrun.training.evaluations import EVAL_FIELDS

ENV_ID = "terrainrun/LizardSolid-v5"
# the file format: RL Zoo's block, and terrainrun's own settings under terrainrun:
TINY_ZOO = {"n_timesteps": 1024, "n_envs": 1, "policy": "MlpPolicy", "normalize": {"gamma": 0.98},
            "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}}, "n_steps": 128, "batch_size": 64, "n_epochs": 1}
TINY_OWN = {"eval_freq": 256, "n_eval_episodes": 1, "eval_episode_steps": 5, "checkpoint_freq": 256,
            "vec_env": "dummy"}


def _tiny_config(path, **own):
    path.write_text(yaml.safe_dump({ENV_ID: TINY_ZOO, "terrainrun": {ENV_ID: {**TINY_OWN, **own}}}))
    return path


def _write_csv(path, rows):
    """evaluations.csv with (timesteps, wall_clock_s, speed) rows, the other columns made up."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(EVAL_FIELDS)
        for t, s, v in rows:
            w.writerow([t, s, 1.0, 0.1, v, 0.2, 0.3, 400.0, 0])
    return path


# ---------------------------------------------------------------- first_time_to_speed
ROWS = [(25000, 30.2, 0.31), (50000, 61.0, 0.92),       # 50000: a segment lost (killed after its checkpoint)
        (50000, 60.4, 0.64), (75000, 91.7, float("nan")), (100000, 122.5, 0.81), (125000, 150.0, 0.95)]


def test_first_time_to_speed_of_a_hand_written_csv(tmp_path):
    path = _write_csv(tmp_path / "evaluations.csv", ROWS)
    r = first_time_to_speed(path, 0.8)
    assert r["reached"] and r["timesteps"] == 100000          # the lost segment's 0.92 does not count
    assert r["wall_clock_s"] == pytest.approx(122.5, abs=1e-9) and r["speed_m_per_s"] == pytest.approx(0.81)
    assert r["best_speed_m_per_s"] == pytest.approx(0.95) and r["evaluations"] == 5
    assert r["evaluated_timesteps"] == 125000 and r["evaluated_wall_clock_s"] == pytest.approx(150.0)
    assert first_time_to_speed(tmp_path, 0.8) == r            # a run directory holding it
    assert first_time_to_speed(path, 0.95)["timesteps"] == 125000          # >=, not >
    none = first_time_to_speed(path, 2.0)
    assert not none["reached"] and none["timesteps"] is None and none["wall_clock_s"] is None
    assert none["best_speed_m_per_s"] == pytest.approx(0.95)
    assert first_time_to_speed(path, 0.8, up_to_timesteps=75000)["reached"] is False


def test_first_time_to_speed_of_an_empty_or_broken_csv(tmp_path):
    empty = first_time_to_speed(_write_csv(tmp_path / "e.csv", []), 0.8)
    assert not empty["reached"] and empty["best_speed_m_per_s"] is None and empty["evaluations"] == 0
    with pytest.raises(FileNotFoundError, match="does not exist"):
        first_time_to_speed(tmp_path / "missing.csv", 0.8)
    (tmp_path / "cols.csv").write_text("timesteps,wall_clock_s\n1,2\n")
    with pytest.raises(ValueError, match="no column 'mean_forward_speed_m_per_s'"):
        first_time_to_speed(tmp_path / "cols.csv", 0.8)
    (tmp_path / "bad.csv").write_text(",".join(EVAL_FIELDS) + "\nx,1,1,1,0.5,1,1,1,0\n")
    with pytest.raises(ValueError, match="line 2 has timesteps 'x'.*allowed: numbers"):
        first_time_to_speed(tmp_path / "bad.csv", 0.8)


# ---------------------------------------------------------------- the setting
def test_the_setting_is_terrainruns_own_with_clear_errors(tmp_path):
    block = {"n_timesteps": 1000}
    assert validate_block(ENV_ID, block, "t")["stop_at_speed_m_per_s"] is None          # the default
    assert validate_block(ENV_ID, {**block, "stop_at_speed_m_per_s": -10}, "t")["stop_at_speed_m_per_s"] == -10
    for bad in (1e3, float("nan"), "fast", True):
        with pytest.raises(ConfigError, match=r"key 'stop_at_speed_m_per_s' has value .*; allowed: null \(train to"
                                              r" n_timesteps\) or a finite number in \[-100, 100\]"):
            validate_block(ENV_ID, {**block, "stop_at_speed_m_per_s": bad}, "t")
    path = tmp_path / "zoo.yaml"                                  # not in RL Zoo's block: Zoo would pass it to PPO
    path.write_text(yaml.safe_dump({ENV_ID: {**TINY_ZOO, "stop_at_speed_m_per_s": 0.8}}))
    with pytest.raises(ConfigError, match="key 'stop_at_speed_m_per_s' has value 0.8, a terrainrun train setting.*"
                                          "allowed: under 'terrainrun:'"):
        load_config(path, ENV_ID)
    assert load_config(_tiny_config(tmp_path / "own.yaml", stop_at_speed_m_per_s=0.5), ENV_ID)[
        "stop_at_speed_m_per_s"] == pytest.approx(0.5)


def test_train_block_is_the_shipped_block_with_the_overrides():
    base = load_config(SHIPPED_PPO_CONFIG, ENV_ID)
    cfg = train_block(SHIPPED_PPO_CONFIG, ENV_ID, n_timesteps=5e4, settings={"stop_at_speed_m_per_s": 0.8})
    assert cfg["n_timesteps"] == 50000 and cfg["stop_at_speed_m_per_s"] == pytest.approx(0.8)
    assert {k: v for k, v in cfg.items() if k not in ("n_timesteps", "stop_at_speed_m_per_s")} == \
        {k: v for k, v in base.items() if k not in ("n_timesteps", "stop_at_speed_m_per_s")}


@pytest.mark.integration
def test_a_stop_at_speed_is_a_normal_end_and_resume_keeps_it(tmp_path, capsys):
    """-10 m/s: the first evaluation (at 256 of 1024 steps) stops it; exit 0, the final model, no
    resume command; a resume without a total does nothing, one with a total trains on to it."""
    from terrainrun.training.train import read_status, resume

    config = _tiny_config(tmp_path / "tiny.yaml", stop_at_speed_m_per_s=-10.0)
    assert main(["train", "--config", str(config), "--env", ENV_ID, "--out", str(tmp_path / "runs")]) == 0
    out = capsys.readouterr().out
    run = tmp_path / "runs/ppo/LizardSolid-v5_1"
    assert "run finished" in out and "stopped at the first evaluation" in out and ">= stop_at_speed_m_per_s -10" in out
    status = read_status(run)
    assert status["stopped_at_speed"] is True and status["num_timesteps"] == 256 == status["stop_at_speed"]["timesteps"]
    assert status["total_timesteps"] == 1024 and status["interrupted_by_signal"] is None
    assert status["resume_command"] is None and "error" not in status and (run / "model.zip").is_file()
    assert status["stop_at_speed"]["threshold_m_per_s"] == pytest.approx(-10.0)
    assert len((run / "evaluations.csv").read_text().splitlines()) == 2          # header + the one evaluation
    said = []
    resume(run, log=said.append)
    assert "nothing to do" in said[-1] and read_status(run)["num_timesteps"] == 256
    resume(run, n_timesteps=768, log=said.append)                    # the speed was reached: it trains on
    after = read_status(run)
    assert after["num_timesteps"] == 768 and after["stopped_at_speed"] is False and after["resume_command"] is None
    assert [int(line.split(",")[0]) for line in (run / "evaluations.csv").read_text().splitlines()[1:]] == \
        [256, 512, 768]


# ---------------------------------------------------------------- bench
def _run_dir(path, rows, trained_s, env_id=ENV_ID, seed=0):
    path.mkdir(parents=True)
    _write_csv(path / "evaluations.csv", rows)
    (path / "config.yaml").write_text(yaml.safe_dump({env_id: {"n_timesteps": 10**6}, "seed": seed}))
    (path / "meta.json").write_text(json.dumps({"versions": {"cpu": "Test CPU (avx2)"}, "cpu_count": 2,
                                                "load_average_1min_at_start": 1.25}))
    (path / "status.json").write_text(json.dumps({"num_timesteps": rows[-1][0] if rows else 0,
                                                  "wall_clock_s": trained_s, "interrupted_by_signal": None}))
    return path


def test_time_to_speed_of_runs_and_their_median(tmp_path, capsys):
    a = _run_dir(tmp_path / "a", [(25000, 150.0, 0.5), (50000, 300.0, 0.85)], 300.0, seed=1)
    b = _run_dir(tmp_path / "b", [(25000, 250.0, 0.6), (50000, 500.0, 0.9)], 500.0, seed=2)
    c = _run_dir(tmp_path / "c", [(25000, 350.0, 0.4), (50000, 700.0, 0.7)], 700.0, seed=3)
    res = runs_time_to_speed([a, b, c], 0.8)
    ra = res["runs"][0]
    assert ra["reached"] and ra["wall_clock_s"] == pytest.approx(300.0) and ra["timesteps"] == 50000
    assert ra["env_id"] == ENV_ID and ra["seed"] == 1 and ra["met"] is True
    assert res["runs"][2]["met"] is False                        # trained past 600 s without reaching it
    assert res["median_s"] == pytest.approx(500.0) and res["median_timesteps"] == 50000 and res["met"] is True
    line = time_to_speed_line(ra)
    assert line.startswith(f"time to 0.8 m/s: {ENV_ID}, seed 1, CPU Test CPU (avx2), 2 cores, load average (1 min)"
                           " before 1.25: 300.0 s, 50000 timesteps")
    assert line.endswith(f"target <= {TIME_TO_SPEED_TARGET_S:.0f} s: met [{a}]")
    assert "not reached in 50000 timesteps, best 0.700 m/s" in time_to_speed_line(res["runs"][2])
    assert median_line(res) == ("median over 3 run(s): 500.0 s, 50000 timesteps (2 of 3 reached 0.8 m/s);"
                                " target <= 600 s: met")
    assert main(["bench", "--time-to-speed-of", str(a), str(b), str(c)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 4 and out[-1].startswith("median over 3 run(s): 500.0 s")
    assert main(["bench", "--time-to-speed-of", str(a), "--speed", "0.5", "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["runs"][0]["timesteps"] == 25000 and js["median_s"] == pytest.approx(150.0)


def test_the_verdict_of_runs_that_stopped_before_the_target(tmp_path):
    short = [_run_dir(tmp_path / n, [(25000, s, 0.3)], s) for n, s in (("a", 100.0), ("b", 200.0))]
    one = run_time_to_speed(short[0], 0.8)
    assert one["met"] is None and "not decided (the training stopped at 100.0 s" in time_to_speed_line(one)
    fast = _run_dir(tmp_path / "c", [(25000, 50.0, 0.9)], 50.0)
    res = runs_time_to_speed([*short, fast], 0.8)                # the median run did not reach it: undecided
    assert res["median_s"] is None and res["met"] is None and res["median_at_least_s"] == pytest.approx(100.0)
    assert "not reached (at least 100.0 s) (1 of 3 reached 0.8 m/s); target <= 600 s: not decided" in median_line(res)
    none = _run_dir(tmp_path / "d", [], 5.0)
    assert "best none (no evaluation ran)" in time_to_speed_line(run_time_to_speed(none))


@pytest.mark.parametrize("argv, fragment", [
    (["--time-to-speed", "terrainrun/Nope-v0"], "--time-to-speed has value 'terrainrun/Nope-v0'; allowed: an env id"
                                                " of lizard.yaml (terrainrun/LizardSolid-v5, "),
    (["--time-to-speed", ENV_ID, "--speed", "-0.5"], "--speed has value -0.5; allowed: a finite number in (0, 100]"
                                                     " m/s"),
    (["--time-to-speed", ENV_ID, "--speed", "nan"], "--speed has value nan; allowed: a finite number in (0, 100]"),
    (["--time-to-speed", ENV_ID, "--max-timesteps", "0"], "--max-timesteps has value 0.0; allowed: a whole number"
                                                          " in [1, 1e12]"),
    (["--time-to-speed", ENV_ID, "--max-timesteps", "10.5"], "--max-timesteps has value 10.5; allowed: a whole"),
    (["--time-to-speed", ENV_ID, "--seed", "-1"], "--seed has value -1; allowed: an integer in [0, "),
    (["--time-to-speed-of", "x", "--out", "y"], "--out cannot be combined with --time-to-speed-of"),
    (["--time-to-speed-of", "no/such/run"], "'no/such/run/evaluations.csv' does not exist"),
    (["--seed", "3"], "--seed only go with --time-to-speed ENV_ID"),
])
def test_option_errors_name_the_flag_the_value_and_what_is_allowed(argv, fragment, capsys):
    assert main(["bench", *argv]) == 2
    assert fragment in capsys.readouterr().err


@pytest.mark.integration
def test_bench_time_to_speed_trains_the_shipped_block_and_reports(tmp_path, monkeypatch, capsys):
    """The tiny file stands in for the shipped one: 256 steps, one evaluation, 50 m/s not reached;
    --out keeps the run, without it the temporary directory is deleted."""
    import tempfile

    import terrainrun.bench as bench

    monkeypatch.setattr(bench, "SHIPPED_PPO_CONFIG", _tiny_config(tmp_path / "tiny.yaml"))
    argv = ["bench", "--time-to-speed", ENV_ID, "--max-timesteps", "256", "--speed", "50", "--seed", "3"]
    assert main([*argv, "--out", str(tmp_path / "kept"), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["env_id"] == ENV_ID and res["seed"] == 3 and res["max_timesteps"] == 256 and not res["reached"]
    assert res["trained_timesteps"] == 256 and res["evaluations"] == 1 and res["met"] is None
    assert res["machine"]["cpu_count"] >= 1 and res["speed_target_m_per_s"] == pytest.approx(50.0)
    run = tmp_path / "kept/ppo/LizardSolid-v5_1"
    assert res["run_dir"] == str(run) and (run / "model.zip").is_file()
    assert yaml.safe_load((run / "config.yaml").read_text())[ENV_ID]["stop_at_speed_m_per_s"] == pytest.approx(50.0)
    temp = tmp_path / "temp"
    monkeypatch.setattr(tempfile, "mkdtemp", lambda prefix="": str(temp.mkdir() or temp))
    assert main(argv) == 0
    line = capsys.readouterr().out.strip()
    assert re.fullmatch(rf"time to 50 m/s: {ENV_ID}, seed 3, CPU .+, \d+ cores, load average \(1 min\) before"
                        r" \d+\.\d\d: not reached in 256 timesteps, best -?\d+\.\d{3} m/s; target <= 600 s: not"
                        r" decided \(the training stopped at \d+\.\d s without reaching the speed\)", line), line
    assert not temp.exists()
