"""The spread of a report's stochastic figures over sets of individuals.

A report measures one set of sampled individuals (``--seed``); its agreement counts, finding
verdicts and simulated means are one draw. ``terrainrun report --sets N`` measures N sets (seeds
``seed + SET_SEED_STRIDE * i``) and this module summarizes them: for each figure the value of
every set, its range, and whether a verdict flips between sets. The range is also what another
machine's report can be compared with: the last-bit differences between CPUs (SIMD paths of
numpy, numba, OpenBLAS and torch) grow over a rollout like a change of individual does, so a
regenerated report agrees with a committed one when its figures fall within this spread.
"""
from __future__ import annotations

import math

from terrainrun.common import is_finite_number

SET_SEED_STRIDE = 1000     # seeds of the sets: seed, seed + 1000, ... (individuals drawn independently)


def set_seeds(seed: int, n_sets: int) -> list[int]:
    """The seeds of ``n_sets`` sets of individuals, the first being the report's own ``seed``."""
    return [seed + SET_SEED_STRIDE * i for i in range(n_sets)]


def _range(values: list) -> dict:
    """``{"values", "min", "max"}`` over the finite values (None where there is none)."""
    finite = [v for v in values if is_finite_number(v)]
    return {"values": values, "min": min(finite) if finite else None, "max": max(finite) if finite else None}


def _entries(doc: dict) -> dict:
    """``{"terrain/variable": entry}`` for every measured entry (with or without a paper value)."""
    out = {}
    for terrain in ("solid", "granular"):
        for name, e in (doc.get(terrain) or {}).items():
            if isinstance(e, dict) and "sim" in e:
                out[f"{terrain}/{name}"] = e
    return out


def _sim_mean(entry: dict | None):
    sim = (entry or {}).get("sim")
    return sim[0] if isinstance(sim, list) and sim else None


def summarize_sets(docs: list[dict], seeds: list[int]) -> dict:
    """Summarize the metrics documents of several sets of individuals (the first is the report's).

    Returns ``{"seeds", "n_sets", "agreement": {group: range of "within"}, "findings_reproduced":
    range, "findings": {id: {"statuses", "flips"}}, "entries": {"terrain/variable": {"sim_mean":
    range, and where the paper has a value "within": [...], "flips"}}}``. A verdict *flips* when
    the sets do not all give the same one.
    """
    if len(docs) != len(seeds) or not docs:
        raise ValueError(f"summarize_sets: {len(docs)} documents for {len(seeds)} seeds (need the same, >= 1)")
    groups = docs[0]["agreement"].keys()
    agreement = {g: {**_range([d["agreement"][g]["within"] for d in docs]), "of": docs[0]["agreement"][g]["of"]}
                 for g in groups}
    findings = {}
    for f in docs[0]["headline_findings"]:
        statuses = [next((g["status"] for g in d["headline_findings"] if g["id"] == f["id"]), None) for d in docs]
        findings[f["id"]] = {"statuses": statuses, "flips": len(set(statuses)) > 1}
    reproduced = _range([sum(f["status"] == "reproduced" for f in d["headline_findings"]) for d in docs])
    per_set = [_entries(d) for d in docs]
    entries = {}
    for key, first in per_set[0].items():
        entry = {"sim_mean": _range([_sim_mean(s.get(key)) for s in per_set])}
        if first.get("paper") is not None:                 # judged against the paper: its verdict per set
            within = [bool((s.get(key) or {}).get("within_1sd")) for s in per_set]
            entry.update(within=within, flips=len(set(within)) > 1)
        entries[key] = entry
    return {"seeds": list(seeds), "n_sets": len(docs), "agreement": agreement,
            "findings_reproduced": {**reproduced, "of": len(docs[0]["headline_findings"])},
            "findings": findings, "entries": entries}


def range_text(r: dict, fmt: str = "{:g}") -> str:
    """``"17-21"`` (or ``"19"`` when every set agrees; ``"-"`` with no finite value)."""
    if r["min"] is None:
        return "-"
    lo, hi = fmt.format(r["min"]), fmt.format(r["max"])
    return lo if lo == hi else f"{lo}-{hi}"


def spread_sentence(spread: dict | None, group: str = "overall") -> str:
    """One line for a figure's spread, e.g. ``"17-21 over 5 sets of individuals (seeds 0, 1000, ...)"``."""
    if not spread or spread["n_sets"] < 2:
        return "one set of individuals: no spread measured (terrainrun report --sets N)"
    seeds = ", ".join(str(s) for s in spread["seeds"])
    return f"{range_text(spread['agreement'][group])} over {spread['n_sets']} sets of individuals (seeds {seeds})"


def _overlap(a: dict, b: dict) -> bool | None:
    if a["min"] is None or b["min"] is None:
        return None
    return a["min"] <= b["max"] and b["min"] <= a["max"]


def compare_spreads(mine: dict, reference: dict) -> dict:
    """How a report's spread agrees with a reference report's (e.g. a committed one from another machine).

    Two sets of ranges from the same distribution overlap unless one lies wholly beyond the other:
    for n sets each that happens by chance with probability 2 (n!)^2 / (2n)! (0.8% for 5 and 5).
    Returns ``{"headline": [(figure, mine, reference, agrees)], "entries_compared", "entries_apart":
    [keys whose ranges do not overlap], "chance_apart": that probability}``; a headline figure
    agrees when the ranges overlap (a count) or some set gives the same verdict (a finding).
    """
    headline = [("Table 2/3 entries within 1 sd", range_text(mine["agreement"]["overall"]),
                 range_text(reference["agreement"]["overall"]),
                 _overlap(mine["agreement"]["overall"], reference["agreement"]["overall"])),
                ("findings reproduced", range_text(mine["findings_reproduced"]),
                 range_text(reference["findings_reproduced"]),
                 _overlap(mine["findings_reproduced"], reference["findings_reproduced"]))]
    for fid, f in mine["findings"].items():
        ref = reference["findings"].get(fid)
        if ref is not None:
            headline.append((f"finding {fid}", "/".join(sorted(set(f["statuses"]))),
                             "/".join(sorted(set(ref["statuses"]))), bool(set(f["statuses"]) & set(ref["statuses"]))))
    pairs = {k: _overlap(e["sim_mean"], reference["entries"][k]["sim_mean"])
             for k, e in mine["entries"].items() if k in reference["entries"]}
    n, m = mine["n_sets"], reference["n_sets"]
    chance = 2 * math.factorial(n) * math.factorial(m) / math.factorial(n + m)
    return {"headline": headline, "entries_compared": sum(v is not None for v in pairs.values()),
            "entries_apart": sorted(k for k, v in pairs.items() if v is False), "chance_apart": chance}
