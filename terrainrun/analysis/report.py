"""The report: every Table 2 and Table 3 number of Li, Hsieh & Goldman (2012) beside the
simulation's, measured the paper's way, with the headline findings judged by stated criteria.

One writer: :func:`write_report` builds one document (the metrics of both terrains, statistics,
agreement counts, headline findings, the transition track with the steps to adapt, the foot-area
experiment and, where the source is one policy, the specialists beside it) and
writes metrics.json, report.md and report.html from it (plus strides.csv and figures/*.png);
nothing is appended afterwards. The measurement is in :mod:`metrics`, the findings' criteria in
:mod:`findings`, the rendering in :mod:`render`.
"""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from terrainrun.analysis import figures
from terrainrun.analysis.findings import Evidence, headline_findings
from terrainrun.analysis.metrics import (
    DEFINITIONS,
    TERRAINS,
    agreement_counts,
    analyse_individual,
    build_metrics,
    constrained_by_terrain,
    reference_keys,
    run_statistics,
    sim_mean,
)
from terrainrun.analysis.recording import load_rollout
from terrainrun.analysis.render import render_blocks, report_blocks
from terrainrun.analysis.specialists import compare_specialists, specialist_blocks
from terrainrun.analysis.spread import summarize_sets
from terrainrun.analysis.transition import transition_blocks
from terrainrun.common import to_jsonable
from terrainrun.reference import load_li2012
from terrainrun.versions import package_versions

__all__ = ["analyse_individual", "build_document", "write_report", "report_from_rollouts"]


def muscle_work_ratio(metrics: dict) -> dict:
    """W_muscle granular / solid on the paper's definition, beside the paper's 0.31 / 0.11."""
    ref = load_li2012()["energetics_table3"]["W_muscle"]
    g, s = sim_mean(metrics, "granular", "W_muscle"), sim_mean(metrics, "solid", "W_muscle")
    out = {"sim": None, "paper": ref[1][0] / ref[0][0], "paper_granular": ref[1][0], "paper_solid": ref[0][0],
           "granular": g, "solid": s, "reason": None}
    if g is None or s is None:
        out["reason"] = "W_muscle missing on " + " and ".join(t for t, v in (("granular", g), ("solid", s))
                                                              if v is None)
    elif not s > 0:
        out["reason"] = f"solid W_muscle = {s:.3g} <= 0: no ratio"
    else:
        out["sim"] = g / s
    return out


def individuals_summary(results: dict) -> list[dict]:
    return [{"terrain": t, "label": i["label"], "svl_m": i["svl_m"], "seconds": i["seconds"],
             "strides": len(i["all_rows"]), "strides_used": len(i["rows"]), "fell": i["fell"],
             "notes": "; ".join(i["notes"])} for t, inds in results.items() for i in inds]


def build_document(results: dict, missing: dict, info: dict, foot_area: dict | None = None,
                   transition: dict | None = None, reasons: dict | None = None, notes: dict | None = None,
                   specialists: dict | None = None) -> dict:
    """Everything the report says, as JSON-ready data. ``reasons``/``notes``: {finding id: why its
    evidence is missing / how it was obtained} for the foot-area and transition findings (and
    ``reasons["specialists"]``: why no specialist table). ``specialists``: {"results": {terrain:
    [individuals]}, "missing": {terrain: reason}, "agents": {terrain: directory}} for the
    side-by-side table of a one-policy report, or None."""
    metrics = build_metrics(results, missing)
    ref = reference_keys()
    constrained = constrained_by_terrain(results, TERRAINS)
    present = tuple(t for t in TERRAINS if results.get(t))
    ev = Evidence(metrics, present, foot_area, transition, dict(reasons or {}), dict(notes or {}))
    return {**metrics, "statistics": run_statistics(results), "headline_findings": headline_findings(ev),
            "prior_constrained": constrained,
            "agreement": agreement_counts(metrics, ref["gait"], ref["energetics"], constrained),
            "w_muscle_ratio": muscle_work_ratio(metrics), "individuals": individuals_summary(results),
            "transition": transition, "transition_reason": (reasons or {}).get("transition"),
            "experiments": {"foot_area": foot_area, "foot_area_reason": (reasons or {}).get("foot_area")},
            "specialists": None if specialists is None else compare_specialists(
                results, specialists.get("results") or {}, specialists.get("missing"), specialists.get("agents")),
            "specialists_reason": (reasons or {}).get("specialists"),
            "missing": missing, "info": info, "definitions": DEFINITIONS}


def write_report(results: dict, out_dir: str | Path, missing: dict | None = None, info: dict | None = None,
                 foot_area: dict | None = None, transition: dict | None = None, reasons: dict | None = None,
                 notes: dict | None = None, specialists: dict | None = None,
                 other_sets: tuple[list, list] | None = None) -> dict:
    """Write metrics.json, strides.csv, figures, report.md and report.html from one document;
    returns the document (JSON-safe). ``other_sets`` = (the seed of every set of individuals, this
    one's first; the other sets' documents): the document's ``spread`` summarizes them all
    (:func:`terrainrun.analysis.spread.summarize_sets`); without it the spread is this set alone."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    info = {**(info or {})}
    info.setdefault("versions", package_versions())      # every number depends on these
    missing = dict(missing or {})
    for t in TERRAINS:
        if t not in results and t not in missing:
            missing[t] = f"no {t} rollout or agent"
    doc = to_jsonable(build_document(results, missing, info, foot_area, transition, reasons, notes, specialists))
    seeds, others = other_sets or ([info.get("seed")], [])
    doc["spread"] = summarize_sets([doc, *others], seeds)
    figs = figures.make_figures({t: v for t, v in results.items() if v}, out / "figures")
    blocks = report_blocks(doc, figs, transition_blocks(doc["transition"], doc["transition_reason"]),
                           specialist_blocks(doc["specialists"], doc["specialists_reason"]))
    (out / "metrics.json").write_text(json.dumps(doc, indent=1, allow_nan=False))
    rows = [{"terrain": t, "individual": i["label"], "svl_m": i["svl_m"], **r}
            for t, inds in results.items() for i in inds for r in i["all_rows"]]
    pd.DataFrame(rows).to_csv(out / "strides.csv", index=False)
    (out / "report.md").write_text(render_blocks(blocks, "md", out))
    (out / "report.html").write_text(render_blocks(blocks, "html", out))
    return doc


ROLLOUT_REASON = ("saved rollouts only: this experiment runs an agent (terrainrun report --agents DIR runs "
                  "it)")


def report_from_rollouts(paths: list, out_dir: str | Path, warmup_s: float = 1.0,
                         max_strides: int | None = None) -> dict:
    """The same analysis on saved rollout .npz files (terrain from each file's meta); the
    foot-area and transition findings need agents and are not assessed."""
    results: dict = {}
    for p in tqdm(paths, desc="analysing rollouts", unit="rollout"):
        arrays, meta = load_rollout(p)
        ind = analyse_individual(arrays, meta, Path(p).stem, warmup_s, max_strides)
        results.setdefault(ind["terrain"], []).append(ind)
    info = {"source": f"{len(paths)} saved rollout file(s)", "warmup_s": warmup_s, "max_strides": max_strides}
    reasons = {"foot_area": ROLLOUT_REASON, "transition": ROLLOUT_REASON}
    return write_report(results, out_dir, info=info, reasons=reasons)
