"""The spread of a report's figures over sets of individuals (analysis.spread), on hand-made documents."""
import pytest

from terrainrun.analysis.spread import compare_spreads, range_text, set_seeds, spread_sentence, summarize_sets


def _doc(within_overall: int, statuses: list[str], speed: float, speed_within: bool) -> dict:
    return {"agreement": {"overall": {"within": within_overall, "of": 56}, "table3": {"within": 3, "of": 12}},
            "headline_findings": [{"id": f"f{i}", "status": s} for i, s in enumerate(statuses)],
            "solid": {"mean_forward_speed_m_per_s": {"sim": [speed, 0.1], "paper": [1.2, 0.3],
                                                     "within_1sd": speed_within},
                      "heel_load_share_midstance": {"sim": [0.2, 0.1], "paper": None}},   # no paper value
            "granular": {}}


def test_ranges_flips_and_counts_over_sets():
    docs = [_doc(19, ["reproduced", "not reproduced"], 1.06, True),
            _doc(17, ["reproduced", "reproduced"], 0.85, False),
            _doc(21, ["reproduced", "not reproduced"], 1.13, True)]
    s = summarize_sets(docs, [0, 1000, 2000])
    assert s["agreement"]["overall"] == {"values": [19, 17, 21], "min": 17, "max": 21, "of": 56}
    assert s["agreement"]["table3"]["min"] == s["agreement"]["table3"]["max"] == 3
    assert s["findings_reproduced"] == {"values": [1, 2, 1], "min": 1, "max": 2, "of": 2}
    assert s["findings"]["f0"] == {"statuses": ["reproduced"] * 3, "flips": False}
    assert s["findings"]["f1"]["flips"] is True
    speed = s["entries"]["solid/mean_forward_speed_m_per_s"]
    assert speed["sim_mean"]["min"] == 0.85 and speed["sim_mean"]["max"] == 1.13
    assert speed["within"] == [True, False, True] and speed["flips"] is True
    heel = s["entries"]["solid/heel_load_share_midstance"]             # no paper value: a range, no verdict
    assert heel["sim_mean"]["min"] == 0.2 and "within" not in heel
    assert range_text(s["agreement"]["overall"]) == "17-21"
    assert range_text(s["agreement"]["table3"]) == "3"
    assert spread_sentence(s) == "17-21 over 3 sets of individuals (seeds 0, 1000, 2000)"


def test_one_set_says_no_spread_was_measured_and_mismatches_are_refused():
    s = summarize_sets([_doc(19, ["reproduced"], 1.0, True)], [0])
    assert "no spread measured" in spread_sentence(s)
    with pytest.raises(ValueError, match="2 documents for 1 seeds"):
        summarize_sets([_doc(1, [], 1.0, True)] * 2, [0])


def test_set_seeds_start_at_the_reports_seed_and_do_not_repeat():
    seeds = set_seeds(7, 5)
    assert seeds[0] == 7 and len(set(seeds)) == 5


def test_compare_spreads_agrees_on_overlapping_ranges_and_names_the_entries_apart():
    here = summarize_sets([_doc(19, ["reproduced"], 1.06, True), _doc(17, ["reproduced"], 1.10, True)], [0, 1000])
    there = summarize_sets([_doc(20, ["reproduced"], 1.20, True), _doc(22, ["not reproduced"], 1.25, True)],
                           [0, 1000])
    c = compare_spreads(here, there)
    figures = {name: (mine, ref, ok) for name, mine, ref, ok in c["headline"]}
    assert figures["Table 2/3 entries within 1 sd"] == ("17-19", "20-22", False)
    assert figures["findings reproduced"] == ("1", "0-1", True)
    assert figures["finding f0"] == ("reproduced", "not reproduced/reproduced", True)
    assert c["entries_apart"] == ["solid/mean_forward_speed_m_per_s"]      # 1.06-1.10 against 1.20-1.25
    assert c["entries_compared"] == 2                                      # the speed and the heel share
    assert abs(c["chance_apart"] - 2 * 2 * 2 / 24) < 1e-12                 # 2 (2!)^2 / 4!
