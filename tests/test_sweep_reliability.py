"""Sweeps: the whole config is checked before any job starts; a failed job never discards the
finished ones, results are written as they arrive, failures are reported with their error."""
import json

import pytest

from terrainrun.config import ConfigError
from terrainrun.experiments import sweep as S

A = {"agent": "a"}


@pytest.mark.parametrize("raw, fragment", [
    ({**A, "seconds": float("inf")}, "'seconds' has value inf"),
    ({**A, "seconds": True}, "'seconds' has value True"),
    ({**A, "seconds": 0}, "'seconds' has value 0"),
    ({**A, "num_cpus_per_job": -1}, "'num_cpus_per_job' has value -1"),
    ({**A, "num_cpus_per_job": "a"}, "'num_cpus_per_job' has value 'a'"),
    ({**A, "individuals": [10**9]}, "'individuals' has value \\[1000000000\\]; allowed: .* integers in \\[0, 999\\]"),
    ({**A, "individuals": [True]}, "'individuals' has value \\[True\\]"),
    ({**A, "individuals": [0, 0]}, "distinct"),
    ({**A, "individuals": 3}, "'individuals' has value 3"),
    ({**A, "seeds": [-1]}, "'seeds' has value \\[-1\\]"),
    ({**A, "individual_seed": 1.5}, "'individual_seed' has value 1.5"),
    ({**A, "morphology": None}, "'morphology' has value None; allowed: a mapping"),
    ({**A, "morphology": {"hind_foot_area_m2": []}}, "morphology\\['hind_foot_area_m2'\\] has value \\[\\]"),
    ({**A, "morphology": {"hind_foot_area_m2": [float("nan")]}}, "has value \\[nan\\]"),
    ({**A, "morphology": {"trunk_length_m": [10.0]}}, "give individual 0 an invalid morphology: .*trunk_length_m"),
    ({**A, "morphology": {"hind_limb_resilience": [5.0]}}, "invalid morphology: .*hind_limb_resilience"),
    ({**A, "terrains": []}, "'terrains' has value \\[\\]"),
    ({**A, "terrains": ["solid", "solid"]}, "distinct"),
    ({**A, "terrains": "solid"}, "'terrains' has value 'solid'"),
    ({**A, "n_timesteps": 1.5}, "'n_timesteps' has value 1.5"),
    ({**A, "config": None}, "'config' has value None"),
    ({"agent": 5}, "'agent' is required"),
    ({**A, "individuals": list(range(1000)), "seeds": list(range(101))}, "the grid has 202000 jobs"),
])
def test_bad_sweep_values_fail_before_any_job(raw, fragment):
    with pytest.raises(ConfigError, match=fragment):
        S.validate_sweep(raw)


def test_sweep_file_problems(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("- a list\n")
    with pytest.raises(ConfigError, match="expected a mapping"):
        S.load_sweep(p)
    p.write_text("agent: a\nseconds: 1.0\nseconds: 2.0\n")
    with pytest.raises(ConfigError, match="duplicate key 'seconds'"):
        S.load_sweep(p)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        S.load_sweep(tmp_path / "none.yaml")


def test_inputs_are_checked_before_any_job(tmp_path):
    from terrainrun.training.checkpoints import CheckpointError
    with pytest.raises(CheckpointError, match="does not exist"):
        S.check_sweep_inputs(S.validate_sweep({"agent": str(tmp_path / "no_agent")}))
    with pytest.raises(FileNotFoundError, match="does not exist"):
        S.check_sweep_inputs(S.validate_sweep({"kind": "train", "config": str(tmp_path / "none.yaml")}))


def test_cli_writes_each_result_as_it_arrives_and_fails_at_the_end(tmp_path, monkeypatch, capsys):
    from terrainrun.cli.main import main

    cfg_path = tmp_path / "grid.yaml"
    cfg_path.write_text("agent: a\nterrains: [solid, granular]\n")
    seen_on_disk = []

    def fake_run_sweep(cfg, address=None, num_cpus=None, log=print, on_result=None, job_fn=None):
        jobs = S.expand_jobs(cfg)
        ok = {**S.job_point(jobs[0]), "forward_speed_m_per_s": 0.5}
        bad = {"job": 2, **S.job_point(jobs[1]), "error": "RuntimeError: boom"}
        on_result(ok, True)
        seen_on_disk.append((tmp_path / "out" / "grid.jsonl").read_text())   # before the sweep ends
        on_result(bad, False)
        return [ok], [bad]

    monkeypatch.setattr(S, "check_sweep_inputs", lambda cfg, where="": None)
    monkeypatch.setattr(S, "run_sweep", fake_run_sweep)
    assert main(["sweep", "--config", str(cfg_path), "--out", str(tmp_path / "out")]) == 1
    assert '"status": "ok"' in seen_on_disk[0]
    lines = [json.loads(x) for x in (tmp_path / "out" / "grid.jsonl").read_text().splitlines()]
    assert [x["status"] for x in lines] == ["ok", "failed"] and lines[1]["error"] == "RuntimeError: boom"
    doc = json.loads((tmp_path / "out" / "grid.json").read_text())
    assert len(doc["rows"]) == 1 and doc["failures"][0]["job"] == 2
    assert (tmp_path / "out" / "grid.csv").is_file()
    assert "1 of 2 jobs failed" in capsys.readouterr().err


def test_cli_checks_out_before_any_job(tmp_path, monkeypatch, capsys):
    from terrainrun.cli.main import main
    cfg_path = tmp_path / "grid.yaml"
    cfg_path.write_text("agent: a\n")
    monkeypatch.setattr(S, "check_sweep_inputs", lambda cfg, where="": None)
    monkeypatch.setattr(S, "run_sweep", lambda *a, **k: pytest.fail("a job started"))
    (tmp_path / "file").write_text("x")
    assert main(["sweep", "--config", str(cfg_path), "--out", str(tmp_path / "file")]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err


@pytest.mark.integration
def test_failed_ray_job_does_not_discard_the_others():
    pytest.importorskip("ray", reason="Ray is the optional extra terrainrun[ray] (part of [dev])")
    cfg = S.validate_sweep({"agent": "a", "terrains": ["solid", "granular"], "seeds": [0, 1]})

    def job(j):                          # local: Ray ships it by value
        if j["terrain"] == "granular" and j["seed"] == 1:
            raise RuntimeError("boom in the worker")
        return {"terrain": j["terrain"], "seed": j["seed"]}

    arrived = []
    rows, failures = S.run_sweep(cfg, num_cpus=2, log=lambda s: None, job_fn=job,
                                 on_result=lambda r, ok: arrived.append(ok))
    assert sorted((r["terrain"], r["seed"]) for r in rows) == [("granular", 0), ("solid", 0), ("solid", 1)]
    assert len(failures) == 1 and failures[0]["job"] == 4
    assert failures[0]["error"] == "RuntimeError: boom in the worker"
    assert sorted(arrived) == [False, True, True, True]
