"""The report's document as blocks, and the one renderer of blocks to Markdown and HTML.

A block is a tuple: ("h1" | "h2" | "h3", text), ("p", text), ("ul", [items]),
("table", header, rows) or ("img", caption, path). :func:`report_blocks` builds the whole
document from the report's data (the same data metrics.json holds), so report.md and report.html
say the same. The document opens with the headline findings' verdicts and the agreement summary
(after the title and one source paragraph); the tables, the evidence and the method follow. Rows
are named as the paper names them, with units (:mod:`labels`); metrics.json keeps its keys. The
HTML page is self-contained: one embedded stylesheet (``STYLE``), figures inlined.
"""
from __future__ import annotations

import base64
import html
from pathlib import Path

from terrainrun.analysis.labels import label
from terrainrun.analysis.metrics import DEFINITIONS, TERRAINS, metric_keys
from terrainrun.analysis.spread import range_text
from terrainrun.reference import load_li2012

STATUSES = ("reproduced", "not reproduced", "not assessed")
# the page's one stylesheet: no external resources (fonts, scripts, images)
STYLE = """
:root { color-scheme: light; }
body { font: 15px/1.55 -apple-system, BlinkMacSystemFont, "Segoe UI", Roboto, "Helvetica Neue", Arial,
       sans-serif; color: #1f2328; background: #fff; max-width: 1100px; margin: 0 auto; padding: 1.5em 1.25em 4em; }
h1 { font-size: 1.6em; line-height: 1.25; margin: 0.3em 0 0.5em; }
h2 { font-size: 1.3em; margin: 2.2em 0 0.6em; padding-bottom: 0.25em; border-bottom: 2px solid #d8dee4; }
h3 { font-size: 1.08em; margin: 1.6em 0 0.4em; }
p, li { max-width: 80ch; }
ul { padding-left: 1.4em; }
table { border-collapse: collapse; margin: 0.6em 0 1.4em; font-size: 13px; font-variant-numeric: tabular-nums;
        display: block; max-width: 100%; overflow-x: auto; }
th, td { border: 1px solid #d0d7de; padding: 4px 9px; text-align: left; vertical-align: top; }
th { background: #eef1f4; font-weight: 600; }
tbody tr:nth-child(even) td { background: #f6f8fa; }
td.v-reproduced { color: #1a7f37; font-weight: 600; }
td.v-not-reproduced { color: #cf222e; font-weight: 600; }
td.v-not-assessed { color: #6e7781; font-weight: 600; }
figure { margin: 1.6em 0; }
figure img { display: block; max-width: 100%; height: auto; margin: 0 auto; }
figcaption { font-size: 0.9em; color: #57606a; text-align: center; margin-top: 0.4em; }
"""

GROUP_LABELS = {"prior_constrained": "Table 2, prior-constrained", "emergent_table2": "Table 2, emergent",
                "table3": "Table 3 (energetics, emergent)", "emergent": "emergent (Table 2 + Table 3)",
                "overall": "overall"}


def _pm(v, digits=3):
    if not v:
        return "-"
    m, s = v
    return f"{m:.{digits}g} ± {s:.{digits}g}" if s is not None else f"{m:.{digits}g}"


def _num(x):
    return "-" if x is None else f"{x:.4g}"


def _agree(rec):
    return {True: "yes", False: "no", None: "-"}[rec["within_1sd"]]


def _md(b, out_dir: Path) -> str:
    kind = b[0]
    if kind in ("h1", "h2", "h3"):
        return "#" * int(kind[1]) + " " + b[1]
    if kind == "p":
        return b[1]
    if kind == "ul":
        return "\n".join(f"- {x}" for x in b[1])
    if kind == "table":
        head, rows = b[1], b[2]
        return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] +
                         ["| " + " | ".join(str(c) for c in r) + " |" for r in rows])
    if kind == "img":
        return f"![{b[1]}]({b[2].relative_to(out_dir).as_posix()})\n\n*{b[1]}*"
    raise ValueError(f"unknown block kind {kind!r}; allowed: h1, h2, h3, p, ul, table, img")


def _html(b) -> str:
    e, kind = html.escape, b[0]
    if kind in ("h1", "h2", "h3"):
        return f"<{kind}>{e(b[1])}</{kind}>"
    if kind == "p":
        return f"<p>{e(b[1])}</p>"
    if kind == "ul":
        return "<ul>" + "".join(f"<li>{e(x)}</li>" for x in b[1]) + "</ul>"
    if kind == "table":
        return ("<table><thead><tr>" + "".join(f"<th>{e(h)}</th>" for h in b[1]) + "</tr></thead><tbody>" +
                "".join("<tr>" + "".join(_td(c) for c in r) + "</tr>" for r in b[2]) + "</tbody></table>")
    if kind == "img":
        data = base64.b64encode(b[2].read_bytes()).decode("ascii")
        return (f'<figure><img alt="{e(b[1])}" src="data:image/png;base64,{data}">'
                f"<figcaption>{e(b[1])}</figcaption></figure>")
    raise ValueError(f"unknown block kind {kind!r}; allowed: h1, h2, h3, p, ul, table, img")


def _td(c) -> str:
    text = str(c)
    cls = f' class="v-{text.replace(" ", "-")}"' if text in STATUSES else ""
    return f"<td{cls}>{html.escape(text)}</td>"


def render_blocks(blocks: list, fmt: str, out_dir: Path) -> str:
    """The document as Markdown (``fmt="md"``) or one self-contained HTML page (``"html"``)."""
    if fmt == "md":
        return "\n\n".join(_md(b, out_dir) for b in blocks) + "\n"
    if fmt != "html":
        raise ValueError(f"fmt has value {fmt!r}; allowed: 'md', 'html'")
    return ("<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'><title>terrainrun report</title>"
            f"<style>{STYLE}</style></head><body>\n" + "\n".join(_html(b) for b in blocks) + "\n</body></html>\n")


# ---------------------------------------------------------------- sections
def _header(doc: dict) -> list:
    """Title and one source paragraph (which terrains are missing, and why, included)."""
    info = doc["info"]
    missing = " ".join(f"{t}: MISSING - {doc['missing'][t]}." for t in TERRAINS if doc["missing"].get(t))
    return [("h1", "terrainrun report: the simulated lizard measured like Li, Hsieh & Goldman (2012)"),
            ("p", f"Source: {info.get('source')}; {len(doc['individuals'])} individual run(s), each measured as the "
                  "paper measured its lizards (Table 2: gait and kinematics, Table 3: energetics normalized by "
                  "E_touchdown) and compared with the paper's mean ± sd over its 7 runs (one per animal) per substrate."
                  + (f" {missing}" if missing else "") + " Method, individuals and versions: at the end.")]


def _summary(doc: dict) -> list:
    """The headline findings' verdicts and the agreement counts: the report's first section."""
    fs, c = doc["headline_findings"], doc["agreement"]
    n = {s: sum(f["status"] == s for f in fs) for s in STATUSES}
    o = c["overall"]
    share = f" ({100 * o['within'] / o['of']:.0f}%)" if o["of"] else ""
    sp = doc.get("spread")
    over = sp is not None and sp["n_sets"] > 1
    rows = [[f["status"], f["finding"], _criteria_met(f)] + ([_over_sets(sp["findings"].get(f["id"]))] if over else [])
            + [f.get("reason") or ""] for f in fs]
    return [("h2", "Summary: headline findings and agreement with the paper"),
            ("p", f"Headline findings: {n['reproduced']} of {len(fs)} reproduced, {n['not reproduced']} not "
                  f"reproduced, {n['not assessed']} not assessed (reproduced: every criterion met; the criteria "
                  f"and the evidence are under 'Headline findings: criteria and evidence'). Table 2/3: "
                  f"{o['within']} of {o['of']} entries{share} within the paper's mean ± 1 sd."),
            ("p", _spread_text(doc)),
            ("table", ["verdict", "headline finding (the paper's words)", "criteria met"]
             + (["verdict over the sets"] if over else []) + ["note"], rows),
            *_agreement(doc)]


def _over_sets(f: dict | None) -> str:
    """A finding's verdicts over the sets of individuals: the same in all, or FLIPS with the counts."""
    if not f:
        return "-"
    n = len(f["statuses"])
    if not f["flips"]:
        return f"the same in {n} of {n} sets"
    counts = {st: f["statuses"].count(st) for st in dict.fromkeys(f["statuses"])}
    return "FLIPS: " + ", ".join(f"{st} in {k} of {n}" for st, k in counts.items())


def _spread_text(doc: dict) -> str:
    """The figures' spread over sets of individuals (what another machine's report is compared with)."""
    sp = doc.get("spread")
    if not sp or sp["n_sets"] < 2:
        return ("Spread: one set of individuals only, so no spread over sets was measured (terrainrun report "
                "--sets N measures N sets).")
    o, r = sp["agreement"]["overall"], sp["findings_reproduced"]
    flips = [f for f, v in sp["findings"].items() if v["flips"]]
    entries = [k for k, v in sp["entries"].items() if v.get("flips")]
    return (f"Spread over {sp['n_sets']} sets of {len(doc['individuals']) // max(1, len(TERRAINS))} individuals "
            f"(seeds {', '.join(map(str, sp['seeds']))}; this report shows the first): Table 2/3 "
            f"{range_text(o)} of {o['of']} entries within 1 sd, {range_text(r)} of {r['of']} findings reproduced; "
            f"findings whose verdict flips between sets: {', '.join(flips) or 'none'}; entries whose verdict flips: "
            f"{len(entries)} (marked 'flips' in Tables 2 and 3). A simulated number differs in its last bits "
            "between CPUs and a rollout amplifies that like a change of individual, so a report regenerated on "
            "another machine agrees with this one when its figures lie within these ranges.")


def _criteria_met(f: dict) -> str:
    met = [ch["met"] for ch in f["checks"]]
    na = sum(m is None for m in met)
    return f"{sum(m is True for m in met)} of {len(met)}" + (f" ({na} n/a)" if na else "")


def _method(doc: dict) -> list:
    info = doc["info"]
    B = [("h2", "Method, individuals and versions"),
         ("p", f"Source: {info.get('source')}. Warm-up discarded: {info.get('warmup_s')} s; at most "
               f"{info.get('max_strides')} strides per individual. Kinematics: 9 right-side markers at 500 Hz, "
               "Butterworth low-pass 75 Hz (order 4, zero phase); CoM kinematics from the CoM marker, energetics "
               "from the whole-body CoM. sim = mean ± sd over individuals (each = mean over its strides used); "
               "agreement = sim mean within 1 paper sd.")]
    if info.get("versions"):
        B.append(("p", "Package versions: " + ", ".join(f"{k} {v}" for k, v in info["versions"].items()) + "."))
    rows = [[i["terrain"], i["label"], f"{(i['svl_m'] or 0) * 100:.2f}", f"{i['seconds']:.2f}", i["strides"],
             i["strides_used"], "yes" if i["fell"] else "no", i["notes"] or "-"] for i in doc["individuals"]]
    return B + [("h3", "Individuals"), ("table", ["terrain", "individual", "SVL (cm)", "recorded (s)", "strides",
                                                  "strides used", "fell", "notes"], rows)]


def _prior_cell(key: str, constrained: dict) -> str:
    by = [t for t in TERRAINS if key in constrained.get(t, [])]
    if not by:
        return "emergent"
    return "prior-constrained" if len(by) == len(TERRAINS) else f"prior-constrained ({', '.join(by)})"


def _tables(doc: dict) -> list:
    ref = load_li2012()
    metrics, constrained = doc, doc["prior_constrained"]
    paper_keys, extra = metric_keys_of(doc)

    sp = doc.get("spread")
    over = sp is not None and sp["n_sets"] > 1

    def verdict(t, k):
        e = sp["entries"].get(f"{t}/{k}", {}) if over else {}
        return f"{t} {_agree(metrics[t][k])}" + (" (flips)" if e.get("flips") else "")

    def ranges(k):
        return [range_text(sp["entries"].get(f"{t}/{k}", {"sim_mean": {"min": None}})["sim_mean"], "{:.3g}")
                for t in TERRAINS] if over else []

    def table(keys, prior=False):
        rows = []
        for k in keys:
            s, g = metrics["solid"][k], metrics["granular"][k]
            rows.append([label(k), _pm(s["paper"]), _pm(s["sim"]), _pm(g["paper"]), _pm(g["sim"])] + ranges(k)
                        + [f"{verdict('solid', k)}, {verdict('granular', k)}"]
                        + ([_prior_cell(k, constrained)] if prior else []))
        return rows
    head = ["variable", "paper solid", "sim solid", "paper granular", "sim granular"] + (
        ["sim solid mean over sets", "sim granular mean over sets"] if over else []) + ["within 1 sd"]
    t2 = [k for k in paper_keys if k in ref["gait_table2"]]
    B = [("h2", "Table 2: gait and kinematics"),
         ("p", "prior-constrained: an entry the agent's oscillator prior sets directly (PRIOR_CONSTRAINED in "
               "terrainrun/analysis/metrics.py, by the agent's cpg_gait); emergent: everything else."),
         ("table", head + ["prior"], table(t2, prior=True)),
         ("h2", "Table 3: energetics (normalized by E_touchdown of the same stride)"),
         ("table", head, table([k for k in paper_keys if k not in ref["gait_table2"]]))]
    B.append(("p", _muscle_ratio_text(doc["w_muscle_ratio"])))
    extras = [[label(k), _pm(metrics["solid"][k]["sim"]), _pm(metrics["granular"][k]["sim"])] for k in extra]
    B += [("h3", "Extra variables (not in the paper's tables)"), ("table", ["variable", "sim solid", "sim granular"],
                                                                   extras)]
    nulls = [f"{t}: {label(k)}: {metrics[t][k]['reason']}" for t in TERRAINS for k in paper_keys
             if metrics[t][k]["sim"] is None]
    return B + ([("h3", "Values that could not be computed"), ("ul", nulls)] if nulls else [])


def metric_keys_of(doc: dict) -> tuple[list[str], list[str]]:
    """Paper keys and extras of a document (the extras present in its metrics, in order)."""
    paper_keys, extra = metric_keys({})
    joints = sorted(k for k in doc["solid"] if k not in paper_keys and k not in extra)
    return paper_keys, extra + joints


def _muscle_ratio_text(r: dict) -> str:
    vals = f"granular {_num(r['granular'])} / solid {_num(r['solid'])}"
    sim = f"{r['sim']:.3g} ({vals})" if r["sim"] is not None else f"n/a ({vals}; {r['reason']})"
    return (f"W_muscle granular/solid on the paper's definition (solid delta_E_mech - E_return, granular "
            f"E_substrate + delta_E_mech): sim {sim}; paper {r['paper']:.3g} ({r['paper_granular']:g} / "
            f"{r['paper_solid']:g}, about 3).")


def _agreement(doc: dict) -> list:
    c = doc["agreement"]
    rows = [[GROUP_LABELS[g], c[g]["within"], c[g]["of"],
             "-" if not c[g]["of"] else f"{100 * c[g]['within'] / c[g]['of']:.0f}%"] for g in GROUP_LABELS]
    return [("h3", "Agreement with the paper"),
            ("p", "Entries (terrain, variable) with a paper value whose sim mean lies within the paper's mean ± 1 sd; "
                  "E_touchdown (1 by the normalization) is not counted; an entry without a sim value counts as not "
                  "within."),
            ("table", ["group", "within 1 sd", "entries", "share"], rows)]


def _findings(doc: dict) -> list:
    fs = doc["headline_findings"]
    n = {s: sum(f["status"] == s for f in fs) for s in STATUSES}
    B = [("h2", "Headline findings: criteria and evidence"),
         ("p", f"{n['reproduced']} of {len(fs)} reproduced, {n['not reproduced']} not reproduced, "
               f"{n['not assessed']} not assessed. A finding is reproduced when every criterion is met.")]
    for f in fs:
        B.append(("p", f"[{f['status'].upper()}] {f['finding']}" + (f" ({f['reason']})" if f.get("reason") else "")))
        if f.get("note"):
            B.append(("p", f"Evidence: {f['note']}"))
        if f["checks"]:
            B.append(("ul", [f"{'met' if c['met'] else ('not met' if c['met'] is False else 'n/a')}: {c['criterion']}"
                             for c in f["checks"]]))
        if f["status"] != "reproduced" and f.get("context"):
            B.append(("p", "Measured beside it (context, not criteria):"))
            B.append(("ul", [c["text"] for c in f["context"]]))
    return B


def _statistics(doc: dict) -> list:
    ref, statistics = load_li2012(), doc["statistics"]
    B = [("h2", "Statistics")]
    anc = statistics.get("ancova") or {}
    if anc:
        r = []
        for k, v in anc.items():
            p = ref["gait_table2"].get(k, [None, None, None, None])
            r.append([label(k), _num(v.get("F")), _num(v.get("P")), _num(p[2]), _num(p[3]),
                      "yes" if v.get("size_corrected") else "no", v.get("reason") or ""])
        B += [("p", "Substrate effect: size-corrected against SVL where P < 0.05, then ANCOVA with substrate and "
                    "speed (speed itself: one-way ANOVA)."),
              ("table", ["variable", "sim F", "sim P", "paper F", "paper P", "SVL residuals", "note"], r)]
    else:
        B.append(("p", statistics.get("ancova_reason") or statistics.get("reason") or "no ANCOVA"))
    for t, res in (statistics.get("energetics") or {}).items():
        for name, v in res.items():
            txt = f"{t}: {name}: F{tuple(v['df']) if v.get('df') else ''} = {_num(v.get('F'))}, P = {_num(v.get('P'))}"
            B.append(("p", txt + (f" ({v['reason']})" if v.get("reason") else "")))
            if v.get("tukey"):
                B.append(("ul", [f"Tukey HSD {x['group1']} vs {x['group2']}: mean diff {_num(x['meandiff'])}, "
                                 f"p_adj {_num(x['p_adj'])}, {'different' if x['reject'] else 'not different'}"
                                 for x in v["tukey"]]))
    return B + [("p", f"Paper: {ref['energetics_table3']['notes']}")]


def foot_area_blocks(res: dict | None, reason: str | None) -> list:
    """The foot-area experiment: the granular agent on individuals with scaled hind feet."""
    B = [("h2", "Experiment: hind-foot area on granular")]
    if not res:
        return B + [("p", f"Not run: {reason}")]
    B.append(("p", f"Agent {res['agent']} (trained on the paper's 1 cm^2 foot) on {res['rows'][0]['individuals']} "
                   f"individuals per area, {res['seconds']:g} s each; means over the individuals' accepted strides. "
                   "The controller is fixed: this measures the body's effect, not a re-adapted animal."))
    rows = [[f"{r['factor']:g}", f"{r['foot_area_m2'] * 1e4:.3g}", r["individuals_with_strides"], r["falls"],
             _num(r.get("E_substrate")), _num(r.get("max_hind_foot_depth_stance_cm")),
             _num(r.get("mean_forward_speed_m_per_s"))] for r in res["rows"]]
    return B + [("table", ["factor", "A_foot (cm^2)", "individuals with strides", "falls", "E_substrate",
                           "max foot depth (cm)", "speed (m/s)"], rows)]


def report_blocks(doc: dict, figs: list, transition_blocks: list, specialist_blocks: list = ()) -> list:
    """The whole document, in order."""
    B = _header(doc) + _summary(doc) + _tables(doc) + list(specialist_blocks) + _findings(doc) + transition_blocks
    B += foot_area_blocks(doc["experiments"].get("foot_area"), doc["experiments"].get("foot_area_reason"))
    B += _statistics(doc) + [("h2", "Figures"),
                             ("p", "Simulation: mean ± sd over individuals (line and shaded band, solid red, granular "
                                   "blue, as in the paper). The paper's Table 2/3 values are drawn on the panels that "
                                   "show them: a dotted line with a hatched band, or a black-edged marker with "
                                   "error bars, labelled 'paper mean ± sd'.")]
    B += [("img", cap, path) for cap, path in figs] + _method(doc)
    return B + [("h2", "How each variable is measured"),
                ("ul", [f"{label(k)} [{k}]: {v}" if label(k) != k else f"{k}: {v}" for k, v in DEFINITIONS.items()])]
