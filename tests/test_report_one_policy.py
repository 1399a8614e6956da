"""The report on one policy: which source a report takes, the one agent on every course, the
specialists beside it (known numbers, and the table in report.md, report.html and metrics.json)
and the mechanical cost of transport. Recordings are replaced by synthetic ones: nothing here
needs a trained agent (the one test that runs the shipped multi-terrain agent skips without it)."""
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from test_report_findings import _fake_record

from terrainrun.analysis.energetics import cost_of_transport
from terrainrun.analysis.metrics import paper_value
from terrainrun.analysis.specialists import COMPARE_KEYS, compare_specialists, specialist_blocks
from terrainrun.analysis.transition import ADAPT_VARIABLES, LABELS
from terrainrun.cli.checks import options_from_args
from terrainrun.cli.main import build_parser, main
from terrainrun.config import ConfigError
from terrainrun.envs.registration import PURE_TERRAIN_ENV_ID, TERRAIN_ENV_ID, task_kwargs
from terrainrun.experiments import agent_report as R
from terrainrun.training.agents import Agent

MULTI_ID = TERRAIN_ENV_ID["multi"]


def _args(*argv):
    """The report's options as the command line builds them."""
    return options_from_args(R.ReportOptions, build_parser().parse_args(["report", *argv]))


# ------------------------------------------------------------------ source selection
def test_the_multi_terrain_agent_is_the_default_source_where_it_exists(tmp_path):
    agents = tmp_path / "agents"
    (agents / "LizardSolid-v5").mkdir(parents=True)
    assert R.report_source(_args("--agents", str(agents))) == ("specialists", None)      # no generalist yet
    (agents / R.MULTI_DIR).mkdir()
    assert R.MULTI_DIR == "LizardMultiTerrain-v5"
    assert R.report_source(_args("--agents", str(agents))) == ("agent", agents / R.MULTI_DIR)
    assert R.report_source(_args("--agents", str(agents), "--specialists")) == ("specialists", None)
    other = tmp_path / "elsewhere"
    assert R.report_source(_args("--agents", str(agents), "--agent", str(other))) == ("agent", other)
    assert R.report_source(_args("--rollout", "a.npz")) == ("rollouts", None)


def test_conflicting_sources_are_refused_before_any_work(tmp_path, capsys):
    with pytest.raises(ConfigError, match="--agent has value 'x'; allowed: without --specialists"):
        R.report_source(_args("--agent", "x", "--specialists"))
    with pytest.raises(ConfigError, match="--rollout has value"):
        R.report_source(_args("--rollout", "a.npz", "--agent", "x"))
    assert main(["report", "--agent", "x", "--specialists", "--out", str(tmp_path / "o")]) == 2
    assert "allowed: without --specialists" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_on_course_and_same_policy():
    a = Agent(MULTI_ID, task_kwargs(MULTI_ID, {"residual_scale": 0.6}), None, None, 10.0, 1e-8, Path("agents/m"))
    track = R.track_keywords("granular_to_solid")
    assert track == {"terrain": "transition", "transition_order": "granular_to_solid", "transition_distance_m": 0.5}
    on_track, on_sand = R.on_course(a, "transition", track), R.on_course(a, "granular")
    assert on_track.env_kwargs["terrain"] == "transition" and on_sand.env_kwargs["terrain"] == "granular"
    assert a.env_kwargs["terrain"] == "multi"                            # the agent itself is unchanged
    assert "course_weights" not in on_track.env_kwargs                   # the track does not read it
    course = {"terrain", "course_weights", "transition_distance_range_m", "transition_order", "transition_distance_m"}
    assert all(on_track.env_kwargs[k] == v for k, v in a.env_kwargs.items() if k not in course)   # the policy's own
    assert on_track.env_kwargs["residual_scale"] == 0.6                 # task keywords stay
    assert R.same_policy(on_track, on_sand)
    assert not R.same_policy(on_track, R.on_course(a, "granular", granular_model="rft"))
    assert not R.same_policy(on_track, dataclasses.replace(on_sand, path=Path("agents/other")))


def test_specialists_that_are_missing_unloadable_or_the_source_itself_are_named(tmp_path):
    agents = tmp_path / "agents"
    (agents / "LizardSolid-v5").mkdir(parents=True)                      # no files: cannot be loaded
    source = Agent(MULTI_ID, task_kwargs(MULTI_ID), None, None, 10.0, 1e-8, agents / R.MULTI_DIR)
    res, why = R.run_specialists(_args("--agents", str(agents)), source, tmp_path / "out")
    assert res is None and why.startswith("no specialist agent: ")
    assert "solid: " in why and "could not be loaded" in why and "has no config.yaml" in why
    assert f"granular: no agent directory {str(agents / 'LizardGranular-v5')!r}" in why
    itself = dataclasses.replace(source, path=agents / "LizardSolid-v5")
    assert "is the report's agent itself" in R.run_specialists(_args("--agents", str(agents)), itself, tmp_path)[1]
    assert R.run_specialists(_args("--specialist-individuals", "0"), source, tmp_path) == \
        (None, "skipped (--specialist-individuals 0)")


# ------------------------------------------------------------------ the comparison's numbers
def _ind(label, terrain, speed, cot):
    rows = [{"mean_forward_speed_m_per_s": v, "cost_of_transport": c, "W_muscle": 0.1, "E_storage": 0.2,
             "E_substrate": 0.0} for v, c in zip(speed, cot)]
    return {"label": label, "terrain": terrain, "rows": rows, "notes": []}


def test_specialists_beside_the_generalist_known_numbers():
    spec = {"solid": [_ind("solid_ind0", "solid", [1.0, 1.2], [3.0, 3.0]), _ind("solid_ind1", "solid", [1.2], [5.0])]}
    gen = {"solid": [_ind(f"solid_ind{k}", "solid", [v], [c]) for k, (v, c) in enumerate(((0.8, 2.0), (0.9, 4.0),
                                                                                        (2.0, 9.0)))],
           "granular": [_ind("granular_ind0", "granular", [0.5], [6.0])]}
    res = compare_specialists(gen, spec, {"granular": "no agent directory 'agents/LizardGranular-v5'"},
                              {"solid": "agents/LizardSolid-v5"})
    solid = res["terrains"]["solid"]
    assert solid["individuals"] == ["solid_ind0", "solid_ind1"] and solid["generalist_individuals"] == 3
    rows = {r["variable"]: r for r in solid["rows"]}
    assert list(rows) == list(COMPARE_KEYS)
    speed = rows["mean_forward_speed_m_per_s"]
    assert speed["specialist"]["sim"][0] == pytest.approx(1.15)           # individuals 1.1 and 1.2
    assert speed["generalist_paired"]["sim"][0] == pytest.approx(0.85)    # the same two individuals
    assert speed["generalist_all"]["sim"][0] == pytest.approx(3.7 / 3)
    assert speed["generalist_minus_specialist"] == pytest.approx(-0.3)
    assert speed["paper"] == paper_value("mean_forward_speed_m_per_s", "solid") is not None
    assert rows["cost_of_transport"]["specialist"]["sim"] == [pytest.approx(4.0), pytest.approx(2 ** 0.5)]
    assert rows["cost_of_transport"]["paper"] is None                     # not in the paper
    assert res["terrains"]["granular"]["rows"] == []
    assert "LizardGranular-v5" in res["terrains"]["granular"]["reason"]
    blocks = specialist_blocks(res)
    assert blocks[0] == ("h2", "Specialists beside the one policy")
    assert ("p", "Not measured: no agent directory 'agents/LizardGranular-v5'") in blocks
    assert specialist_blocks(None) == [] and specialist_blocks(None, "skipped")[-1] == ("p", "Not run: skipped")


def test_cost_of_transport_is_positive_work_over_weight_times_distance():
    row = {"W_actuator_positive_stride_J": 0.05, "stride_length_m": 0.1}
    assert cost_of_transport(row, 0.01) == pytest.approx(0.05 / (0.01 * 9.81 * 0.1))
    assert np.isnan(cost_of_transport({**row, "stride_length_m": -0.01}, 0.01))     # did not move forward
    assert np.isnan(cost_of_transport({"stride_length_m": 0.1}, 0.01))


# ------------------------------------------------------------------ the one-agent report, plumbing
@dataclasses.dataclass
class ScriptedAgent(Agent):
    """An agent without a model whose 'action' tells the fake recording how fast it runs."""
    speed_factor: float = 1.0

    def act(self, obs):
        return self.speed_factor


def _fast_record(env, policy, seconds, seed, **kw):
    """``_fake_record`` with every forward (x) coordinate and speed scaled by the agent's factor."""
    arrays, meta = _fake_record(env, policy, seconds, seed)
    f = policy(None)
    for k, v in arrays.items():
        if k.startswith("marker_") or k in ("com_m", "com_velocity_m_per_s"):
            arrays[k] = v.copy()
            arrays[k][:, 0] *= f
    return arrays, meta


def test_one_agent_report_runs_it_everywhere_with_the_specialists_beside_it(tmp_path, monkeypatch):
    from terrainrun.analysis import recording
    from terrainrun.training import agents as agents_mod

    agents = tmp_path / "agents"
    for name in (R.MULTI_DIR, *R.AGENT_DIRS.values()):
        (agents / name).mkdir(parents=True)
    multi = ScriptedAgent(MULTI_ID, task_kwargs(MULTI_ID), None, None, 10.0, 1e-8, agents / R.MULTI_DIR)
    specialists = {agents / n: ScriptedAgent(PURE_TERRAIN_ENV_ID[t], task_kwargs(PURE_TERRAIN_ENV_ID[t]), None, None,
                                             10.0, 1e-8, agents / n, speed_factor=2.0)
                   for t, n in R.AGENT_DIRS.items()}
    monkeypatch.setattr(recording, "record_policy", _fast_record)
    monkeypatch.setattr(R, "load_source_agent", lambda d: multi)
    monkeypatch.setattr(agents_mod, "load_agent", lambda d: specialists[Path(d)])
    out = tmp_path / "rep"
    assert main(["report", "--agents", str(agents), "--individuals", "2", "--strides", "3",
                 "--foot-area-individuals", "1", "--specialist-individuals", "1", "--out", str(out)]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["info"]["source"].startswith(f"one agent on every course: {multi.path}")
    assert {i["terrain"] for i in doc["individuals"]} == {"solid", "granular"} and len(doc["individuals"]) == 4
    assert doc["transition"]["agent"] == f"the report's agent {multi.path} on the transition track"
    assert doc["transition"]["steady_source"].startswith("the report's own strides of the same agent on pure granular")
    assert doc["experiments"]["foot_area"]["agent"] == str(multi.path)
    # the specialists (1 individual, twice as fast in the fake) beside the one agent on the same individual
    for t in ("solid", "granular"):
        e = doc["specialists"]["terrains"][t]
        assert e["individuals"] == [f"{t}_ind0"] and e["specialist_agent"] == str(agents / R.AGENT_DIRS[t])
        rows = {r["variable"]: r for r in e["rows"]}
        s, g = (rows["mean_forward_speed_m_per_s"][c]["sim"][0] for c in ("specialist", "generalist_paired"))
        assert s == pytest.approx(2 * g)
        cs, cg = (rows["cost_of_transport"][c]["sim"][0] for c in ("specialist", "generalist_paired"))
        assert cs == pytest.approx(cg / 2)                                 # same work, twice the distance
    md, page = (out / "report.md").read_text(), (out / "report.html").read_text()
    for text in (md, page.replace("&gt;", ">")):
        assert "Specialists beside the one policy" in text and "solid: specialist " in text
        assert "one policy, paired (n=1)" in text and "cost of transport" in text
        assert "Steps to adapt, per individual" in text and "touchdown foot angle MP->T (deg)" in text
    # steps to adapt: one row per individual and variable, the same numbers in report.md as in metrics.json
    adapt = doc["transition"]["adaptation"]
    assert len(adapt) == 2 * len(ADAPT_VARIABLES) and {r["variable"] for r in adapt} == set(ADAPT_VARIABLES)
    lines = md.splitlines()
    for r in adapt:
        line = next(x for x in lines if x.startswith(f"| {r['individual']} | {LABELS[r['variable']]} |"))
        last = line.rstrip(" |").rsplit("| ", 1)[1]
        assert last == (str(r["steps_to_adapt"]) if r["steps_to_adapt"] is not None else f"- ({r['reason']})")


def test_specialist_report_has_no_side_by_side_table(tmp_path, monkeypatch):
    """The specialists as the source (no multi-terrain agent): today's report, without the table."""
    from terrainrun.analysis import recording

    agents = {t: Agent(env_id, task_kwargs(env_id), None, None, 10.0, 1e-8, Path(f"scripted-{t}"))
              for t, env_id in PURE_TERRAIN_ENV_ID.items()}
    monkeypatch.setattr(recording, "record_policy", _fake_record)
    monkeypatch.setattr(R, "find_agents", lambda d, version: ({t: d for t in agents}, {}))
    monkeypatch.setattr(R, "load_agents", lambda found, version: agents)
    out = tmp_path / "rep"
    assert main(["report", "--agents", str(tmp_path), "--individuals", "2", "--strides", "3",
                 "--foot-area-individuals", "0", "--transition", "none", "--out", str(out)]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["specialists"] is None and doc["specialists_reason"] is None
    assert "Specialists beside the one policy" not in (out / "report.md").read_text()


@pytest.mark.integration
def test_the_shipped_multi_terrain_agent_reports_on_one_lizard(tmp_path):
    d = Path(__file__).resolve().parents[1] / "agents" / R.MULTI_DIR
    if not d.is_dir():
        pytest.skip(f"no {d} (the multi-terrain agent is not shipped yet)")
    out = tmp_path / "rep"
    assert main(["report", "--agent", str(d), "--agents", str(d.parent), "--individuals", "1", "--strides", "2",
                 "--foot-area-individuals", "0", "--specialist-individuals", "1", "--transition-seconds", "1.5",
                 "--out", str(out)]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["info"]["source"].startswith("one agent on every course") and doc["specialists"] is not None
