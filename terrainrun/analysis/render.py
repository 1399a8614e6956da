"""The report's document as blocks, and the one renderer of blocks to Markdown and HTML.

A block is a tuple: ("h1" | "h2" | "h3", text), ("p", text), ("ul", [items]),
("table", header, rows) or ("img", caption, path). :func:`report_blocks` builds the whole
document from the report's data (the same data metrics.json holds), so report.md and report.html
say the same.
"""
from __future__ import annotations

import base64
import html
from pathlib import Path

from terrainrun.analysis.metrics import DEFINITIONS, TERRAINS, metric_keys
from terrainrun.reference import load_li2012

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
        return ("<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in b[1]) + "</tr>" +
                "".join("<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in r) + "</tr>" for r in b[2]) + "</table>")
    if kind == "img":
        data = base64.b64encode(b[2].read_bytes()).decode("ascii")
        return (f'<figure><img alt="{e(b[1])}" src="data:image/png;base64,{data}">'
                f"<figcaption>{e(b[1])}</figcaption></figure>")
    raise ValueError(f"unknown block kind {kind!r}; allowed: h1, h2, h3, p, ul, table, img")


def render_blocks(blocks: list, fmt: str, out_dir: Path) -> str:
    """The document as Markdown (``fmt="md"``) or one self-contained HTML page (``"html"``)."""
    if fmt == "md":
        return "\n\n".join(_md(b, out_dir) for b in blocks) + "\n"
    if fmt != "html":
        raise ValueError(f"fmt has value {fmt!r}; allowed: 'md', 'html'")
    style = ("body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}table{border-collapse:collapse;"
             "font-size:13px}td,th{border:1px solid #bbb;padding:2px 6px}img{max-width:100%}")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>terrainrun report</title>"
            f"<style>{style}</style></head><body>" + "\n".join(_html(b) for b in blocks) + "</body></html>\n")


# ---------------------------------------------------------------- sections
def _header(doc: dict) -> list:
    info = doc["info"]
    B = [("h1", "terrainrun report: the simulated lizard measured like Li, Hsieh & Goldman (2012)"),
         ("p", f"Source: {info.get('source')}. Warm-up discarded: {info.get('warmup_s')} s; at most "
               f"{info.get('max_strides')} strides per individual. Kinematics: 9 right-side markers at 500 Hz, "
               "Butterworth low-pass 75 Hz (order 4, zero phase); CoM kinematics from the CoM marker, energetics "
               "from the whole-body CoM. sim = mean ± sd over individuals (each = mean over its strides used); "
               "agreement = sim mean within 1 paper sd.")]
    if info.get("versions"):
        B.append(("p", "Package versions: " + ", ".join(f"{k} {v}" for k, v in info["versions"].items()) + "."))
    B += [("p", f"{t}: MISSING - {doc['missing'][t]}") for t in TERRAINS if doc["missing"].get(t)]
    rows = [[i["terrain"], i["label"], f"{(i['svl_m'] or 0) * 100:.2f}", f"{i['seconds']:.2f}", i["strides"],
             i["strides_used"], "yes" if i["fell"] else "no", i["notes"] or "-"] for i in doc["individuals"]]
    return B + [("h2", "Individuals"), ("table", ["terrain", "individual", "SVL (cm)", "recorded (s)", "strides",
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

    def table(keys, prior=False):
        rows = []
        for k in keys:
            s, g = metrics["solid"][k], metrics["granular"][k]
            rows.append([k, _pm(s["paper"]), _pm(s["sim"]), _pm(g["paper"]), _pm(g["sim"]),
                         f"solid {_agree(s)}, granular {_agree(g)}"] + ([_prior_cell(k, constrained)] if prior else []))
        return rows
    head = ["variable", "paper solid", "sim solid", "paper granular", "sim granular", "within 1 sd"]
    t2 = [k for k in paper_keys if k in ref["gait_table2"]]
    B = [("h2", "Table 2: gait and kinematics"),
         ("p", "prior-constrained: an entry the agent's oscillator prior sets directly (PRIOR_CONSTRAINED in "
               "terrainrun/analysis/metrics.py, by the agent's cpg_gait); emergent: everything else."),
         ("table", head + ["prior"], table(t2, prior=True)),
         ("h2", "Table 3: energetics (normalized by E_touchdown of the same stride)"),
         ("table", head, table([k for k in paper_keys if k not in ref["gait_table2"]]))]
    B.append(("p", _muscle_ratio_text(doc["w_muscle_ratio"])))
    B += [("h3", "Extra variables (not in the paper's tables)"), ("table", head, table(extra))]
    nulls = [f"{t}/{k}: {metrics[t][k]['reason']}" for t in TERRAINS for k in paper_keys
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
    return [("h2", "Agreement with the paper"),
            ("p", "Entries (terrain, variable) with a paper value whose sim mean lies within the paper's mean ± 1 sd; "
                  "E_touchdown (1 by the normalization) is not counted; an entry without a sim value counts as not "
                  "within."),
            ("table", ["group", "within 1 sd", "entries", "share"], rows)]


def _findings(doc: dict) -> list:
    fs = doc["headline_findings"]
    n = {s: sum(f["status"] == s for f in fs) for s in ("reproduced", "not reproduced", "not assessed")}
    B = [("h2", "Headline findings"),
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
            r.append([k, _num(v.get("F")), _num(v.get("P")), _num(p[2]), _num(p[3]),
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
    B = _header(doc) + _agreement(doc) + _tables(doc) + list(specialist_blocks) + _findings(doc) + transition_blocks
    B += foot_area_blocks(doc["experiments"].get("foot_area"), doc["experiments"].get("foot_area_reason"))
    B += _statistics(doc) + [("h2", "Figures")] + [("img", cap, path) for cap, path in figs]
    return B + [("h2", "How each variable is measured"), ("ul", [f"{k}: {v}" for k, v in DEFINITIONS.items()])]
