"""Specialists beside the generalist: where the report's source is one policy run on every
terrain, each terrain's specialist agent (trained on that terrain alone) is measured on its own
terrain and tabulated beside the one policy, per terrain.

The specialists run on the first ``n`` of the report's individuals with the same episode seeds
(``n`` may be smaller than the report's, to keep the report cheap); the generalist's column is
taken from the report's own recordings of those same individuals (paired), and a second column
gives it over all the report's individuals. Each value is mean +- sd (ddof 1) over individuals
of the individual's mean over its strides used, as in the report (``metrics.variable_record``);
the paper's value beside it where Table 2/3 has one.
"""
from __future__ import annotations

from terrainrun.analysis.metrics import TERRAINS, reference_keys, variable_record

COMPARE_KEYS = ("mean_forward_speed_m_per_s", "cost_of_transport", "W_muscle", "E_storage", "E_substrate")
LABELS = {"mean_forward_speed_m_per_s": "speed (m/s)", "cost_of_transport": "cost of transport (positive work / m g d)",
          "W_muscle": "W_muscle (paper's balance) / E_touchdown", "E_storage": "E_storage / E_touchdown",
          "E_substrate": "E_substrate / E_touchdown"}


def _summary(rec: dict) -> dict:
    return {"sim": rec["sim"], "n_individuals": rec["n_individuals"], "per_individual": rec["per_individual"],
            "reason": rec["reason"]}


def compare_specialists(generalist: dict, specialists: dict, missing: dict | None = None,
                        agents: dict | None = None) -> dict:
    """Per terrain, ``COMPARE_KEYS`` for the specialist (its individuals ``specialists[t]``, from
    ``metrics.analyse_individual``) and the generalist (``generalist[t]``: the report's
    individuals; paired = those with the specialist's labels). ``missing``: {terrain: why no
    specialist}; ``agents``: {terrain: the specialist's directory}."""
    missing, agents = dict(missing or {}), dict(agents or {})
    paper_keys = set(reference_keys()["gait"]) | set(reference_keys()["energetics"])
    out = {"keys": list(COMPARE_KEYS), "terrains": {}}
    for t in TERRAINS:
        spec, gen = specialists.get(t) or [], generalist.get(t) or []
        entry = {"specialist_agent": agents.get(t), "individuals": [i["label"] for i in spec],
                 "generalist_individuals": len(gen),
                 "reason": missing.get(t), "rows": []}
        if not spec:
            entry["reason"] = entry["reason"] or f"no {t} specialist measured"
            out["terrains"][t] = entry
            continue
        labels = {i["label"] for i in spec}
        paired = [i for i in gen if i["label"] in labels]
        for k in COMPARE_KEYS:
            s = variable_record(spec, k, t, None, k in paper_keys)
            g = variable_record(paired, k, t, None if paired else "no generalist individual with these labels",
                                k in paper_keys)
            g_all = variable_record(gen, k, t, None if gen else f"no generalist individual on {t}", k in paper_keys)
            diff = None if not (s["sim"] and g["sim"]) else g["sim"][0] - s["sim"][0]
            entry["rows"].append({"variable": k, "specialist": _summary(s), "generalist_paired": _summary(g),
                                  "generalist_all": _summary(g_all), "generalist_minus_specialist": diff,
                                  "paper": s["paper"]})
        out["terrains"][t] = entry
    return out


def _pm(v) -> str:
    if not v:
        return "-"
    m, s = v
    return f"{m:.3g} ± {s:.3g}" if s is not None else f"{m:.3g}"


def specialist_blocks(res: dict | None, reason: str | None = None) -> list:
    """The side-by-side section as document blocks (``analysis.render``)."""
    B = [("h2", "Specialists beside the one policy")]
    if not res:
        return (B + [("p", f"Not run: {reason}")]) if reason else []     # no reason: not applicable
    B.append(("p", "Each terrain's specialist agent on its own terrain beside the report's one policy on the same "
                   "terrain: mean ± sd over individuals (each the mean over its strides used). 'paired' = the one "
                   "policy on the specialist's individuals (same animals, same episode seeds), 'all' = over all the "
                   "report's individuals. Energies per step / E_touchdown; W_muscle is the paper's balance (solid "
                   "delta_E_mech - E_return, granular E_substrate + delta_E_mech); cost of transport = positive "
                   "work of all actuators / (m g distance)."))
    for t, e in res["terrains"].items():
        B.append(("h3", f"{t}: specialist {e.get('specialist_agent') or '-'}"))
        if not e["rows"]:
            B.append(("p", f"Not measured: {e['reason']}"))
            continue
        n = len(e["individuals"])
        n_all = e["generalist_individuals"]
        rows = [[LABELS.get(r["variable"], r["variable"]), _pm(r["specialist"]["sim"]),
                 _pm(r["generalist_paired"]["sim"]), _pm(r["generalist_all"]["sim"]),
                 "-" if r["generalist_minus_specialist"] is None else f"{r['generalist_minus_specialist']:+.3g}",
                 _pm(r["paper"])] for r in e["rows"]]
        B.append(("table", ["variable", f"specialist (n={n})", f"one policy, paired (n={n})",
                            f"one policy, all (n={n_all})", "one policy - specialist (paired)", "paper"], rows))
    return B
