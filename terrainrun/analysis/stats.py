"""Statistics of Li, Hsieh & Goldman (2012), Methods "Statistics", with statsmodels.

* Size correction: each kinematic variable is regressed on SVL (all individuals of both
  substrates pooled); where the slope is significant (P < 0.05) the residuals are used.
* ANCOVA with substrate and speed as covariates: ``y ~ C(substrate) + speed``; the F and P of
  the substrate term (type II sums of squares) are reported. Forward speed itself is tested
  with a one-way ANOVA on substrate (Table 2, footnote).
* Energetics: one-way ANOVA of E_touchdown vs E_mid_stance vs E_aerial per terrain, with
  Tukey's HSD post hoc (``pairwise_tukeyhsd``); two-group ANOVAs E_storage vs delta_E_mech
  (solid) and E_substrate vs delta_E_mech (granular).

Each individual contributes one value per variable (the paper: one representative run per
individual). Too few individuals, or no variance, give ``None`` with a ``reason``: never a crash.

statsmodels is imported inside the functions that fit (about a second): importing the analysis
(``analysis.metrics`` imports this module) does not pay for it until a fit runs.
"""
from __future__ import annotations

import warnings
from itertools import combinations

import numpy as np
import pandas as pd

ALPHA = 0.05


def _finite(x) -> float | None:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if np.isfinite(x) else None


def _nan_result(reason: str, **extra) -> dict:
    return {"F": None, "P": None, "df": None, "reason": reason, **extra}


def size_correct(values, svl_m, alpha: float = ALPHA) -> tuple[np.ndarray, dict]:
    """Residuals of ``values`` regressed on SVL where the regression is significant, else the
    values unchanged; returns (values used, info). Needs >= 3 finite pairs with varying SVL."""
    import statsmodels.api as sm

    y, x = np.asarray(values, float), np.asarray(svl_m, float)
    ok = np.isfinite(y) & np.isfinite(x)
    info = {"svl_slope": None, "svl_P": None, "size_corrected": False, "reason": None}
    if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
        info["reason"] = "fewer than 3 individuals, or no variation in SVL or in the variable: not size-corrected"
        return y, info
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = sm.OLS(y[ok], sm.add_constant(x[ok])).fit()
    info["svl_slope"], info["svl_P"] = _finite(fit.params[1]), _finite(fit.pvalues[1])
    if info["svl_P"] is not None and info["svl_P"] < alpha:
        out = np.full_like(y, np.nan)
        out[ok] = fit.resid
        info["size_corrected"] = True
        return out, info
    return y, info


def ancova_substrate(values, substrate, speed, svl_m, speed_variable: bool = False) -> dict:
    """Substrate effect on one variable: size-correct against SVL, then ANCOVA
    ``y ~ C(substrate) + speed`` (or a one-way ANOVA for the speed itself)."""
    import statsmodels.formula.api as smf
    from statsmodels.stats.anova import anova_lm

    df = pd.DataFrame({"y": np.asarray(values, float), "substrate": list(substrate),
                       "speed": np.asarray(speed, float), "svl": np.asarray(svl_m, float)})
    df = df[np.isfinite(df.y) & np.isfinite(df.speed) & np.isfinite(df.svl)]
    counts = df.substrate.value_counts()
    n_groups = {k: int(v) for k, v in counts.items()}
    if len(counts) < 2 or counts.min() < 2:
        return _nan_result(f"needs >= 2 individuals with a value on each substrate, got {n_groups}",
                           n=n_groups)
    n_params = 2 if speed_variable else 3
    if len(df) <= n_params:
        return _nan_result(f"{len(df)} individuals leave no residual degrees of freedom", n=n_groups)
    y, info = size_correct(df.y.to_numpy(), df.svl.to_numpy())
    df = df.assign(y=y)
    if np.ptp(df.y) == 0:
        size = {k: v for k, v in info.items() if k != "reason"}     # the reason is the variance
        return _nan_result("the variable has no variance", n=n_groups, **size)
    formula = "y ~ C(substrate)" if speed_variable else "y ~ C(substrate) + speed"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        table = anova_lm(smf.ols(formula, data=df).fit(), typ=2)
    row = table.loc["C(substrate)"]
    F, P = _finite(row["F"]), _finite(row["PR(>F)"])
    out = {"F": F, "P": P, "df": [int(row["df"]), int(table.loc["Residual", "df"])],
           "test": "ANOVA" if speed_variable else "ANCOVA (substrate + speed)", "n": n_groups,
           **{k: v for k, v in info.items() if k != "reason"}}
    out["reason"] = None if F is not None and P is not None else "F undefined (no residual variance)"
    return out


def one_way_anova(groups: dict) -> dict:
    """One-way ANOVA over named groups of values; Tukey HSD post hoc when >= 2 per group."""
    import statsmodels.formula.api as smf
    from statsmodels.stats.anova import anova_lm
    from statsmodels.stats.multicomp import pairwise_tukeyhsd

    vals, labels = [], []
    for name, v in groups.items():
        v = np.asarray(v, float)
        v = v[np.isfinite(v)]
        vals.extend(v.tolist())
        labels.extend([name] * v.size)
    sizes = {name: labels.count(name) for name in groups}
    if min(sizes.values(), default=0) < 2:
        return _nan_result(f"needs >= 2 individuals per group, got {sizes}", n=sizes, tukey=None)
    df = pd.DataFrame({"y": vals, "g": labels})
    if np.ptp(df.y) == 0:
        return _nan_result("all values equal", n=sizes, tukey=None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        table = anova_lm(smf.ols("y ~ C(g)", data=df).fit(), typ=2)
        F, P = _finite(table.loc["C(g)", "F"]), _finite(table.loc["C(g)", "PR(>F)"])
        tukey = None
        if len(groups) > 2 and F is not None:
            res = pairwise_tukeyhsd(df.y.to_numpy(), df.g.to_numpy(), alpha=ALPHA)
            pairs = list(combinations(res.groupsunique, 2))     # the order of res.meandiffs
            tukey = [{"group1": str(a), "group2": str(b), "meandiff": _finite(d), "p_adj": _finite(p),
                      "reject": bool(r)} for (a, b), d, p, r in zip(pairs, res.meandiffs, res.pvalues, res.reject)]
    return {"F": F, "P": P, "df": [int(table.loc["C(g)", "df"]), int(table.loc["Residual", "df"])],
            "n": sizes, "tukey": tukey,
            "reason": None if F is not None and P is not None else "F undefined (no residual variance)"}


def substrate_tests(per_individual: pd.DataFrame, variables: list[str]) -> dict:
    """ANCOVA of the substrate effect for each variable. ``per_individual`` has one row per
    individual and terrain with columns terrain, svl_m, mean_forward_speed_m_per_s and the
    variables."""
    out = {}
    for v in variables:
        if v not in per_individual:
            out[v] = _nan_result("variable not measured")
            continue
        out[v] = ancova_substrate(per_individual[v], per_individual["terrain"],
                                  per_individual["mean_forward_speed_m_per_s"], per_individual["svl_m"],
                                  speed_variable=(v == "mean_forward_speed_m_per_s"))
    return out


def energy_tests(per_individual: pd.DataFrame) -> dict:
    """Per terrain: ANOVA + Tukey of the three CoM energies; two-group comparisons as the paper."""
    out = {}
    for terrain, sub in per_individual.groupby("terrain"):
        res = {"E_touchdown_vs_mid_stance_vs_aerial": one_way_anova(
            {k: sub[k] for k in ("E_touchdown", "E_mid_stance", "E_aerial") if k in sub})}
        other = "E_storage" if terrain == "solid" else "E_substrate"
        if other in sub and "delta_E_mech" in sub:
            res[f"{other}_vs_delta_E_mech"] = one_way_anova({other: sub[other], "delta_E_mech": sub["delta_E_mech"]})
        out[str(terrain)] = res
    return out
