"""Straight running in ``terrainrun evaluate``: lateral drift and heading per episode, their spread
per course and the drift bar (``LATERAL_DRIFT_BAR_M``), on synthetic episodes with known values and
on a short run of the envs with a scripted (zero-action) agent."""
from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

import terrainrun.analysis.evaluation as E

EPISODE_KEYS = ("lateral_drift_m", "abs_lateral_drift_m", "final_heading_deg", "max_abs_heading_deg", "seconds")
COURSE_KEYS = ("mean_abs_lateral_drift_cm", "sd_abs_lateral_drift_cm", "max_abs_lateral_drift_cm",
               "lateral_drift_cm_per_m",
               "mean_abs_final_heading_deg", "sd_abs_final_heading_deg", "max_abs_final_heading_deg",
               "lateral_drift_bar_m", "lateral_drift_bar_exceeded", "meets_lateral_drift_bar")


def _qpos(yaw_deg: float, pitch_deg: float = 0.0) -> np.ndarray:
    """A free joint's qpos (x, y, z, w, x, y, z) turned by yaw about z, then pitched about the trunk's y."""
    h, p = math.radians(yaw_deg) / 2, math.radians(pitch_deg) / 2
    quat = [math.cos(h) * math.cos(p), -math.sin(h) * math.sin(p), math.cos(h) * math.sin(p), math.sin(h) * math.cos(p)]
    return np.array([0.3, -0.1, 0.05, *quat])


@pytest.mark.parametrize(("yaw", "pitch"), [(0.0, 0.0), (30.0, 0.0), (-40.0, 20.0), (170.0, -10.0), (-120.0, 35.0)])
def test_trunk_yaw_from_the_quaternion(yaw, pitch):
    assert E.trunk_yaw_deg(_qpos(yaw, pitch)) == pytest.approx(yaw, abs=1e-9)


def test_straightness_of_a_synthetic_episode():
    """CoM y 2 cm at reset, -13 cm at the end: 15 cm to the right; yaw 1, 5, -12, 8 deg."""
    s = E.straightness(0.02, -0.13, [1.0, 5.0, -12.0, 8.0])
    assert s["lateral_drift_m"] == pytest.approx(-0.15, abs=1e-12)
    assert s["abs_lateral_drift_m"] == pytest.approx(0.15, abs=1e-12)
    assert s["final_heading_deg"] == pytest.approx(8.0, abs=1e-12)
    assert s["max_abs_heading_deg"] == pytest.approx(12.0, abs=1e-12)


def _row(drift_m: float, heading_deg: float, speed_m_per_s: float = 0.5) -> dict:
    return {"lateral_drift_m": drift_m, "abs_lateral_drift_m": abs(drift_m), "final_heading_deg": heading_deg,
            "max_abs_heading_deg": abs(heading_deg), "seconds": 4.0, "speed_m_per_s": speed_m_per_s}


def test_straightness_summary_and_drift_bar():
    """|drift| 3, 15, 6 cm: mean 8, sd sqrt(26) (over the episodes, as the speeds'), max 15, one
    above 10 cm; |heading| 10, 20, 4 deg: mean 34/3, sd sqrt(392/9), max 20."""
    s = E.straightness_summary([_row(0.03, 10.0), _row(-0.15, -20.0), _row(0.06, 4.0)])
    assert s["mean_abs_lateral_drift_cm"] == pytest.approx(8.0, abs=1e-9)
    assert s["sd_abs_lateral_drift_cm"] == pytest.approx(math.sqrt(26.0), abs=1e-9)
    assert s["max_abs_lateral_drift_cm"] == pytest.approx(15.0, abs=1e-9)
    assert s["lateral_drift_cm_per_m"] == pytest.approx(24.0 / 6.0, abs=1e-9)     # 24 cm over 3 x 2 m
    assert s["mean_abs_final_heading_deg"] == pytest.approx(34.0 / 3, abs=1e-9)
    assert s["sd_abs_final_heading_deg"] == pytest.approx(math.sqrt(392.0 / 9), abs=1e-9)
    assert s["max_abs_final_heading_deg"] == pytest.approx(20.0, abs=1e-9)
    assert s["lateral_drift_bar_m"] == pytest.approx(0.10)
    assert s["lateral_drift_bar_exceeded"] == 1 and s["meets_lateral_drift_bar"] is False
    slow = E.straightness_summary([_row(0.03, 0.0, 0.25), _row(0.03, 0.0, -0.1)])     # backwards runs no distance
    assert slow["lateral_drift_cm_per_m"] == pytest.approx(6.0 / 1.0, abs=1e-9)
    assert math.isnan(E.straightness_summary([_row(0.03, 0.0, 0.0)])["lateral_drift_cm_per_m"])
    at_bar = E.straightness_summary([_row(0.10, 0.0), _row(-0.099, 0.0)])     # 10 cm meets it
    assert at_bar["lateral_drift_bar_exceeded"] == 0 and at_bar["meets_lateral_drift_bar"] is True


def test_console_prints_the_drift_bar_beside_the_one_verdict():
    """The drift bar is a line per course, MET / not met as the speed bar; the verdict stays the
    shipping bar's (speed with no fall)."""
    rows = [_row(0.03, 10.0), _row(-0.15, -20.0), _row(0.06, 4.0)]
    rows = [dict(r, speed_m_per_s=1.0, fell=False, periodic=True) for r in rows]
    course = {"own_terrain": True, "mean_forward_speed_m_per_s": 1.0, "sd_forward_speed_m_per_s": 0.0, "falls": 0,
              "fall_rate_ci95": [0.0, 0.56], "bar_m_per_s": 0.8, "meets_bar": True,
              **E.straightness_summary(rows), "episodes": rows}
    lines = E.result_lines({"courses": ["solid"], "own_courses": ["solid"], "solid": course})
    # 24 cm of drift over 3 episodes x 1 m/s x 4 s = 12 m: 2.0 cm per metre run
    assert ("  straight: |drift| 8.0 +- 5.1 cm (max 15.0 cm; 2.0 cm per metre run), |heading| 11 +- 7 deg"
            " (max 20 deg)") in lines
    assert "  drift bar: lateral drift <= 10 cm over the episode, 1/3 episodes exceed it, not met" in lines
    assert any("drift -15.0 cm in 4.00 s  heading -20 deg (max 20)" in line for line in lines)
    assert lines[-1] == "verdict: meets the shipping bar on 1/1 own course"
    assert sum(line.startswith("verdict:") for line in lines) == 1


@pytest.fixture(scope="module")
def scripted_run():
    """Two 0.05 s episodes per course of a zero-action agent on the solid id's courses."""
    agent = SimpleNamespace(env_id="terrainrun/LizardSolid-v5", env_kwargs={}, act=lambda obs: np.zeros(15))
    return E.evaluate_agent("scripted", E.EvaluateOptions(episodes=2, seconds=0.05, seed=1000), agent=agent)


def test_a_run_of_the_envs_gives_finite_straightness(scripted_run):
    for course in scripted_run["courses"]:
        r = scripted_run[course]
        assert all(math.isfinite(r[k]) for k in COURSE_KEYS[:7]), r
        over = sum(e["abs_lateral_drift_m"] > 0.10 for e in r["episodes"])
        assert r["lateral_drift_bar_exceeded"] == over and r["meets_lateral_drift_bar"] == (over == 0)
        for e in r["episodes"]:
            assert all(math.isfinite(e[k]) for k in EPISODE_KEYS), e
            assert e["abs_lateral_drift_m"] == pytest.approx(abs(e["lateral_drift_m"]), abs=1e-12)
            assert e["max_abs_heading_deg"] >= abs(e["final_heading_deg"]) - 1e-12
            assert 0 < e["seconds"] <= 0.05 + 1e-9


def test_json_has_the_straightness_keys(scripted_run, monkeypatch, capsys):
    import terrainrun.cli.evaluate as cli
    from terrainrun.cli.main import main

    monkeypatch.setattr(cli, "evaluate_agent", lambda agent_dir, options: scripted_run)
    assert main(["evaluate", "scripted", "--episodes", "2", "--seconds", "0.05", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for course in doc["courses"]:
        assert set(COURSE_KEYS) <= set(doc[course]), course
        assert doc[course]["lateral_drift_bar_m"] == pytest.approx(0.10)
        for e in doc[course]["episodes"]:
            assert set(EPISODE_KEYS) <= set(e)
