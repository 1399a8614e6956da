"""The ``validate`` table as a reader sees it: the paper's own value (with its source) and the
accepted band in separate columns, in the console table, the markdown and the JSON rows. The
expected paper values are read from li2012.json here, never from the code under test."""
import math
import re
import textwrap

import pytest

from terrainrun.reference import load_li2012
from terrainrun.validation import report
from terrainrun.validation.foot_rotation import run_foot_rotation
from terrainrun.validation.hydrostatic import run_hydrostatic
from terrainrun.validation.stance_foot import run_stance_foot
from terrainrun.validation.tendon_geometry import run_tendon

# the rows compare MuJoCo and numpy output with bands: .ci/run runs these again on reduced SIMD paths
pytestmark = pytest.mark.numerics

REF = load_li2012()
TEN, GM, T3 = REF["tendon_model"], REF["granular_medium"], REF["energetics_table3"]
# check (start of its name) -> the paper's (mean, sd) in the row's SI unit, from li2012.json
PAPER_VALUES = {
    "hind-limb resilience R": tuple(TEN["hind_limb_resilience"]),
    "passive ankle torsional stiffness": (TEN["ankle_torsional_stiffness_anesthetized_Nm_per_rad"], None),
    "mid-stance load: maximal tendon stretch": (TEN["max_tendon_deformation_mm"] * 1e-3, None),
    "mid-stance load: maximal tendon tension": (TEN["max_tendon_tension_N"], None),
    "mid-stance load: E_storage / E_touchdown": tuple(T3["E_storage"][0]),
    "maximal foot depth": (REF["granular_foot_rotation_model"]["max_foot_depth_cm"] * 1e-2, None),
    "E_substrate / E_touchdown": tuple(T3["E_substrate"][1]),
    "tendon stiffness k": (TEN["tendon_stiffness_hyperextension_N_per_m"], None),
    "maximal tendon stress": (TEN["max_tendon_stress_MPa"] * 1e6, None),
    "sand / water vertical force": (GM["alpha_N_per_m3"] / GM["water_rho_g_N_per_m3"], None),
}
# checks the paper has no value for (model consistency, another paper's law): "-"
NO_PAPER_VALUE = ("mid-stance load: largest joint-limit violation", "granular_model rft: vertical stress",
                  "horizontal stress vs RFT")


def _shown(mean, sd):
    return f"{mean:.4g}" + (f" ± {sd:.4g}" if sd is not None else "")


@pytest.fixture(scope="module")
def rows():
    """Rows of the quick experiments (about a second); the plate rows are in test_validation_plate."""
    return report.build_rows({"foot_rotation": run_foot_rotation(n_steps=400), "tendon": run_tendon(n_poses=10),
                              "hydrostatic": run_hydrostatic(), "stance_foot": run_stance_foot()})


def _check(start: str) -> report.Check:
    (c,) = [c for c in report.CHECKS if c.check.startswith(start)]
    return c


@pytest.mark.parametrize("start", sorted(PAPER_VALUES))
def test_the_paper_column_holds_the_papers_value_and_its_source(start):
    mean, sd = PAPER_VALUES[start]
    c = _check(start)
    assert c.paper_value == pytest.approx(mean) and (c.paper_sd == pytest.approx(sd) if sd else c.paper_sd is None)
    shown = c.paper_shown()
    assert shown.startswith(_shown(mean, sd) + " (") and shown.endswith(f"{c.source})"), shown


@pytest.mark.parametrize("start", NO_PAPER_VALUE)
def test_a_check_without_a_paper_value_shows_a_dash(start):
    c = _check(start)
    assert c.paper_value is None and c.paper_shown() == "-"
    assert c.accepted_text(c.paper({})) == f"≤ {c.tol:g}"       # the threshold is in the accepted column


def test_a_threshold_is_not_shown_as_the_papers_value():
    """The plate's extraction row compares with a threshold of 0.1: the paper column says what the
    paper says (an order of magnitude smaller), the threshold is the accepted band."""
    (c,) = [c for c in report._plate_checks("plate", 0, "A1") if "extraction" in c.check]
    assert c.paper_value is None and "0.1" not in c.paper_shown() and "order of magnitude" in c.paper_shown()
    assert c.accepted_text(c.paper({})) == "≤ 0.1"


def test_console_table_has_separate_paper_and_accepted_columns(rows):
    text = report.text_table(rows)
    lines = text.splitlines()
    assert re.split(r"\s{2,}", lines[0].strip()) == ["check", "paper", "accepted", "simulated", "unit", "result"]
    start = {h: lines[0].index(h) for h in ("paper", "accepted", "simulated")}
    by_check = {r["check"]: r for r in rows}
    for name, (mean, sd) in PAPER_VALUES.items():
        matches = [k for k in by_check if k.startswith(name)]
        if not matches:          # the workloop rows: their experiment is not in the quick set
            continue
        r = by_check[matches[0]]
        # the row's first line: its paper cell opens with the paper's value, its accepted cell with the band
        first = textwrap.wrap(r["check"], report.TEXT_WIDTHS[0])[0]
        line = next(x for x in lines if x.startswith(first + " "))
        assert line[start["paper"]:start["accepted"]].startswith(_shown(mean, sd)), line
        accepted = line[start["accepted"]:start["simulated"]].strip()
        assert accepted.startswith("[") and r["accepted"].startswith(accepted), line
    # a wrapped cell breaks between words, never inside one
    tokens = set(text.split())
    for r in rows:
        assert all(w in tokens for w in r["check"].split()), r["check"]
        assert all(w in tokens for w in r["paper_shown"].split()), r["paper_shown"]
    assert lines[-1] == f"{sum(r['pass'] for r in rows)}/{len(rows)} checks pass"


def test_markdown_has_the_paper_and_accepted_columns(rows):
    md = report.markdown(rows, "terrainrun validate all --out docs/validation")
    assert "| check | paper | accepted | simulated | unit | result |" in md
    table = [x for x in md.splitlines() if x.startswith("| ") and not x.startswith("| check ")]
    assert len(table) == len(rows)
    by_check = {r["check"]: r for r in rows}
    for line in table:
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        assert len(cells) == 6, line
        r = by_check[cells[0].replace("\\|", "|")]
        assert cells[1].replace("\\|", "|") == r["paper_shown"] and cells[2] == r["accepted"]
    storage = by_check["mid-stance load: E_storage / E_touchdown"]
    mean, sd = T3["E_storage"][0]
    assert storage["paper_shown"] == f"{mean:g} ± {sd:g} (solid; Table 3, Fig. 9F)"
    assert storage["accepted"] == f"[{mean - sd:.4g}, {mean + sd:.4g}] (paper ± {sd:g} = 1 sd)"


def test_the_accepted_band_says_what_the_verdict_checks(rows):
    """Presentation only: a simulated value inside the shown band passes, outside it fails."""
    for r in rows:
        band = re.match(r"\[(\S+), (\S+)\]", r["accepted"])
        bound = re.match(r"([≤≥]) (\S+)$", r["accepted"])
        assert band or bound, r["accepted"]
        sim = r["simulated"]
        if band:
            lo, hi = float(band[1]), float(band[2])
            if min(abs(sim - lo), abs(sim - hi)) <= 1e-3 * max(abs(lo), abs(hi)):
                continue                   # at a bound the 4 shown digits cannot decide
            assert (lo <= sim <= hi) == r["pass"], r
        else:
            limit = float(bound[2])
            assert ((sim <= limit) if bound[1] == "≤" else (sim >= limit)) == r["pass"], r
        assert math.isfinite(sim)


def test_json_rows_keep_their_keys_and_add_the_papers_value(rows):
    for r in rows:
        assert {"check", "paper", "simulated", "tolerance", "pass", "source", "note"} <= set(r)
        assert {"paper_value", "paper_sd", "paper_shown", "accepted"} <= set(r)
    r = next(r for r in rows if r["check"].startswith("maximal foot depth"))
    assert r["paper_value"] == pytest.approx(0.01)            # the paper prints 1.0 cm ...
    assert r["paper"] == pytest.approx(0.01076, rel=1e-3)     # ... the check compares with its formula
    assert "(closed form ± 5%)" in r["accepted"]
