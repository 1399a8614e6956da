"""The report as a reader sees it: the findings and the agreement summary first, rows named as the
paper names them, one embedded stylesheet, whole console lines, and the paper's mean +- sd on the
figures. Measured on synthetic recordings (test_analysis.synthetic_rollout): seconds, no agent."""
import json
import re

import pytest
from test_analysis import synthetic_rollout

from terrainrun.analysis import figures
from terrainrun.analysis.labels import TABLE2_LABELS, TABLE3_LABELS
from terrainrun.analysis.metrics import analyse_individual, reference_keys
from terrainrun.analysis.report import write_report
from terrainrun.cli.main import main
from terrainrun.experiments import agent_report as R
from terrainrun.reference import load_li2012

REF = load_li2012()
SUMMARY = "Summary: headline findings and agreement with the paper"


def _results():
    results = {}
    for terrain in ("solid", "granular"):
        arrays, meta, _ = synthetic_rollout(terrain, n_strides=8)
        results[terrain] = [analyse_individual(arrays, meta, f"{terrain}_{k}", 0.1, 6) for k in range(2)]
    return results


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep")
    doc = write_report(_results(), out, info={"source": "synthetic recordings"})
    return doc, (out / "report.md").read_text(), (out / "report.html").read_text()


def test_findings_and_agreement_come_first(report):
    doc, md, page = report
    heads = [x for x in md.splitlines() if x.startswith("#")]
    assert heads[0].startswith("# terrainrun report")
    assert heads[1] == f"## {SUMMARY}" and heads[2] == "### Agreement with the paper"
    assert heads[3] == "## Table 2: gait and kinematics"
    # between the title and the summary: one source paragraph
    top = md.split(f"## {SUMMARY}")[0].split("\n\n")
    assert len([x for x in top if x.strip()]) == 2 and top[1].startswith("Source: synthetic recordings")
    summary = md.split(f"## {SUMMARY}")[1].split("## Table 2")[0]
    for f in doc["headline_findings"]:
        assert f"| {f['status']} | {f['finding']} |" in summary
    c = doc["agreement"]["overall"]
    assert f"| overall | {c['within']} | {c['of']} |" in summary
    assert f"{c['within']} of {c['of']} entries" in summary
    # the same order in the HTML page
    h2 = re.findall(r"<h2>(.*?)</h2>", page)
    assert h2[0] == SUMMARY and h2[1] == "Table 2: gait and kinematics"
    assert page.index("Agreement with the paper") < page.index("<h2>Table 2")


def test_rows_are_named_as_the_paper_names_them(report):
    doc, md, page = report
    ref = reference_keys()
    assert set(TABLE2_LABELS) == set(ref["gait"]) and set(TABLE3_LABELS) == set(ref["energetics"])
    rows = {line.split(" | ")[0][2:] for line in md.splitlines() if line.startswith("| ")}
    for key in ref["gait"] + ref["energetics"]:
        assert TABLE2_LABELS.get(key, TABLE3_LABELS.get(key)) in rows, key
        assert key not in rows                                 # no snake_case row name
        assert key in doc["solid"] and key in json.loads(json.dumps(doc))["granular"]   # keys unchanged
    for name in ("Stride frequency (Hz)", "Duty factor", "Average forward speed (m/s)",
                 "Elastic energy storage at mid-stance, E_storage / E_touchdown"):
        assert f"| {name} |" in md and f"<td>{name}</td>" in page


def test_html_has_one_embedded_stylesheet_and_no_external_resource(report):
    _, _, page = report
    head = page.split("</head>")[0]
    assert head.count("<style>") == 1
    style = head.split("<style>")[1].split("</style>")[0]
    for rule in ("font", "max-width", "border-collapse", "nth-child(even)", "img"):
        assert rule in style, rule
    assert re.search(r"img\s*\{[^}]*max-width:\s*100%", style)
    for external in ("<link", "<script", "@import", "url(", 'src="http', "src='http"):
        assert external not in page, external


def test_console_findings_are_whole_and_wrapped_on_word_boundaries(report, tmp_path, monkeypatch, capsys):
    doc, _, _ = report
    long = dict(doc, headline_findings=[dict(f, finding=f["finding"] + " " + "and-a-long-tail " * 9)
                                        for f in doc["headline_findings"]])
    lines = R.summary_lines(long, width=60)
    assert all(len(x) <= 60 for x in lines)
    expected = [w for f in long["headline_findings"] for w in f"[{f['status']}] {f['finding']}".split()]
    assert " ".join(lines).split()[:len(expected)] == expected     # every word, whole, in order
    # the command prints them so
    import terrainrun.analysis.report as AR
    monkeypatch.setattr(AR, "report_from_rollouts", lambda *a, **k: long)
    assert main(["report", "--rollout", "x.npz", "--out", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    assert all(len(x) <= R.CONSOLE_WIDTH for x in out.splitlines() if x.startswith("  "))
    printed = " ".join(x for x in out.splitlines() if x.startswith("  ")).split()
    assert printed[:len(expected)] == expected


def _paper_marks(fig) -> dict:
    """{label: artist} of the figure's paper marks (lines and error bars labelled PAPER_LABEL)."""
    marks = {}
    for ax in fig.axes:
        for artist in list(ax.lines) + list(ax.containers):
            lab = artist.get_label()
            if lab.startswith(figures.PAPER_LABEL):
                marks[(fig.axes.index(ax), lab)] = artist
    return marks


def test_figures_carry_the_papers_mean_and_sd(monkeypatch, tmp_path):
    captured, save_png = {}, figures._save

    def save(fig, path):
        captured[path.name] = _paper_marks(fig)
        return save_png(fig, path)
    monkeypatch.setattr(figures, "_save", save)
    figures.make_figures(_results(), tmp_path)
    assert set(captured) == {"fig4_gait.png", "fig5_com.png", "fig6_limb.png", "fig9_solid.png",
                             "fig11_granular.png"}
    assert all(captured.values()), {k: len(v) for k, v in captured.items()}
    t2, t3 = REF["gait_table2"], REF["energetics_table3"]
    # fig 5 B: the paper's average forward speed, per terrain, as a line at the mean and a band of 1 sd
    for i, terrain in enumerate(("solid", "granular")):
        line = captured["fig5_com.png"][(1, f"{figures.PAPER_LABEL}, {terrain}")]
        assert set(line.get_ydata()) == {t2["mean_forward_speed_m_per_s"][i][0]}
    # fig 4 A: a marker at (stride frequency, speed) with both sds as error bars
    bar = captured["fig4_gait.png"][(0, f"{figures.PAPER_LABEL}, granular")]
    x, y = bar.lines[0].get_data()
    assert (x[0], y[0]) == (t2["stride_frequency_Hz"][1][0], t2["mean_forward_speed_m_per_s"][1][0])
    # fig 9 F: the paper's E_storage at mid-stance
    bar = captured["fig9_solid.png"][(1, f"{figures.PAPER_LABEL}, solid: E_storage")]
    assert bar.lines[0].get_data()[1][0] == t3["E_storage"][0][0]
    # fig 11 D: E_substrate as a band
    line = captured["fig11_granular.png"][(2, f"{figures.PAPER_LABEL}, granular: E_substrate")]
    assert set(line.get_ydata()) == {t3["E_substrate"][1][0]}


def test_a_report_over_several_sets_shows_each_figures_range_and_marks_the_flips(tmp_path):
    """Two sets whose agreement and one verdict differ: the summary gives the range and names the
    finding that flips, and its table row says FLIPS; one set says no spread was measured."""
    results = _results()
    first = write_report(results, tmp_path / "a", info={"source": "synthetic recordings", "seed": 0})
    assert "no spread over sets was measured" in (tmp_path / "a" / "report.md").read_text()
    other = json.loads(json.dumps(first))
    other["agreement"]["overall"]["within"] = first["agreement"]["overall"]["within"] + 3
    flipped = other["headline_findings"][0]
    flipped["status"] = "reproduced" if flipped["status"] != "reproduced" else "not reproduced"
    doc = write_report(results, tmp_path / "b", info={"source": "synthetic recordings", "seed": 0},
                       other_sets=([0, 1000], [other]))
    md = (tmp_path / "b" / "report.md").read_text()
    w = first["agreement"]["overall"]["within"]
    assert f"Table 2/3 {w}-{w + 3} of 56 entries within 1 sd" in md
    assert f"findings whose verdict flips between sets: {flipped['id']}" in md
    assert "FLIPS: " in md and "sim solid mean over sets" in md
    assert doc["spread"]["seeds"] == [0, 1000] and doc["spread"]["findings"][flipped["id"]]["flips"]
    lines = R.summary_lines(doc)
    assert lines[-1].startswith("  over 2 sets of individuals (seeds 0, 1000)") and flipped["id"] in lines[-1]


@pytest.mark.parametrize("argv, message", [
    (["report", "--sets", "0"], "--sets has value 0"),
    (["report", "--rollout", "x.npz", "--sets", "3"], "saved rollouts (--rollout) are one set"),
    (["report", "--seed", "2147483000", "--sets", "5"], "its last set's seed"),
    (["report", "--against", "no/such/metrics.json"], "--against has value 'no/such/metrics.json'"),
])
def test_bad_sets_are_refused_before_any_work(argv, message, capsys, tmp_path):
    assert main(argv + ["--out", str(tmp_path / "r")]) == 2
    assert message in capsys.readouterr().err


def test_against_refuses_a_report_without_spread(tmp_path, capsys):
    (tmp_path / "m.json").write_text(json.dumps({"spread": {"n_sets": 1}}))
    assert main(["report", "--against", str(tmp_path / "m.json"), "--out", str(tmp_path / "r")]) == 2
    assert "no spread over sets of individuals" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()                 # refused before any work


def test_comparison_lines_say_what_agrees(tmp_path):
    results = _results()
    a = write_report(results, tmp_path / "a", info={"source": "synthetic", "seed": 0})
    other = json.loads(json.dumps(a))
    other["agreement"]["overall"]["within"] += 1
    doc = write_report(results, tmp_path / "b", info={"source": "synthetic", "seed": 0}, other_sets=([0, 1], [other]))
    far = json.loads(json.dumps(doc["spread"]))
    far["agreement"]["overall"].update(min=50, max=52)
    lines = R.comparison_lines(doc["spread"], far, "ref.json")
    assert lines[0].startswith("  against ref.json (2 sets; here 2)")
    assert any(x.startswith("    DIFFERS: Table 2/3 entries within 1 sd") for x in lines)
    assert any(x.startswith("    agrees: findings reproduced") for x in lines)
    assert "do not overlap: 0 of" in lines[-1]
