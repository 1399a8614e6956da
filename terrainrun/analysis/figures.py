"""Figures analogous to Li, Hsieh & Goldman (2012) Figs. 4, 5, 6, 9E-F and 11A,B,D (PNG, Agg).

Curves over the stride (0-100% between right-hind touchdowns) are mean +- sd across
individuals, each individual being first averaged over its strides (the paper: one run per
individual). Solid red, granular blue, as in the paper. Input ``results`` maps a terrain to a
list of individuals, each a dict with ``rows`` (per-stride variables, paper units) and
``curves`` (per-stride dicts name -> 101-point SI arrays) of the strides used.

Where a panel shows a quantity the paper reports (Table 2, Table 3, the Appendix), the paper's
value is drawn on it for each terrain shown, labelled ``PAPER_LABEL``: a value over the stride (an
average) as a dotted line with a hatched mean +- sd band; a value at an instant as a black-edged
marker with mean +- sd error bars, at touchdown (0, the two terrains side by side) or at
mid-stance (the paper's D/2); a value the paper gives without an sd (the Appendix's model) as a
dashed grey line.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from terrainrun.analysis.metrics import paper_value  # noqa: E402
from terrainrun.reference import load_li2012  # noqa: E402

COLORS = {"solid": "tab:red", "granular": "tab:blue"}
PHASE = np.linspace(0.0, 1.0, 101)
PAPER_LABEL = "paper mean ± sd"
TOUCHDOWN_X = {"solid": 0.012, "granular": 0.032}     # the touchdown markers, side by side


def _paper(key: str, terrain: str, scale: float = 1.0) -> tuple[float, float] | None:
    v = paper_value(key, terrain)
    return None if not v else (v[0] * scale, v[1] * scale)


def paper_band(ax, terrains, key: str, scale: float = 1.0, what: str = "") -> bool:
    """The paper's mean +- sd of ``key`` (an average over the stride) for each of ``terrains``:
    a dotted line and a hatched band across the panel."""
    drawn = False
    for t in terrains:
        v = _paper(key, t, scale)
        if v is None:
            continue
        m, sd = v
        ax.axhspan(m - sd, m + sd, facecolor="none", edgecolor=COLORS[t], hatch="///", lw=0, alpha=0.35)
        ax.axhline(m, color=COLORS[t], ls=":", lw=1.3, label=_paper_label(t, what))
        drawn = True
    return drawn


def _paper_label(terrain: str, what: str = "") -> str:
    return f"{PAPER_LABEL}, {terrain}" + (f": {what}" if what else "")


def paper_point(ax, terrain: str, key: str, x: float | None = None, scale: float = 1.0,
                x_key: str | None = None, x_scale: float = 1.0, what: str = "") -> bool:
    """The paper's mean +- sd of ``key`` on ``terrain`` as a marker with error bars, at ``x`` or at
    the paper's mean +- sd of ``x_key``."""
    y = _paper(key, terrain, scale)
    xv = _paper(x_key, terrain, x_scale) if x_key else (x, 0.0)
    if y is None or xv is None or xv[0] is None:
        return False
    ax.errorbar(xv[0], y[0], xerr=xv[1] or None, yerr=y[1], fmt="s", ms=6, color=COLORS[terrain], mec="k",
                mew=1.0, ecolor=COLORS[terrain], elinewidth=1.3, capsize=3, zorder=5, clip_on=False,
                label=_paper_label(terrain, what))
    return True


def _mid_stance_x(terrain: str) -> float:
    """Mid-stance on the stride axis: half the paper's duty factor on ``terrain``."""
    return paper_value("duty_factor", terrain)[0] / 2


def paper_line(ax, y: float, text: str) -> None:
    """A value the paper gives without an sd (the Appendix's model): a dashed grey line."""
    ax.axhline(y, color="0.35", ls="--", lw=1.1, label=text)


def individual_mean_curves(ind: dict, name: str) -> np.ndarray | None:
    c = [cv[name] for cv in ind.get("curves", []) if name in cv]
    return np.nanmean(np.stack(c), axis=0) if c else None


def across_individuals(inds: list, name: str, scale: float = 1.0):
    """(mean, sd) over individuals of their mean curve, or None when no individual has one."""
    per = [m for m in (individual_mean_curves(i, name) for i in inds) if m is not None]
    if not per:
        return None
    a = np.stack(per) * scale
    sd = a.std(axis=0, ddof=1) if len(per) > 1 else np.zeros(a.shape[1])
    return a.mean(axis=0), sd


def _band(ax, results, name, scale=1.0, label_suffix="", ls="-"):
    drawn = False
    for terrain, inds in results.items():
        ms = across_individuals(inds, name, scale)
        if ms is None:
            continue
        m, sd = ms
        ax.plot(PHASE, m, color=COLORS[terrain], ls=ls, label=f"{terrain}{label_suffix}")
        ax.fill_between(PHASE, m - sd, m + sd, color=COLORS[terrain], alpha=0.2, lw=0)
        drawn = True
    if not drawn:
        ax.text(0.5, 0.5, "no full stride", transform=ax.transAxes, ha="center")
    ax.set_xlim(0, 1)
    return drawn


def _legend(ax, **kw) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def fig4_gait(results: dict, path: Path) -> Path:
    """Fig. 4: (A) forward speed vs stride frequency, (B) duty factor vs forward speed."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.8))
    for terrain, inds in results.items():
        c = COLORS[terrain]
        for k, ind in enumerate(inds):
            rows = ind.get("rows", [])
            if not rows:
                continue
            f = np.array([r["stride_frequency_Hz"] for r in rows])
            v = np.array([r["mean_forward_speed_m_per_s"] for r in rows])
            d = np.array([r["duty_factor"] for r in rows])
            a.scatter(f, v, s=12, facecolors="none", edgecolors=c, alpha=0.6)
            b.scatter(v, d, s=12, facecolors="none", edgecolors=c, alpha=0.6)
            a.scatter(np.nanmean(f), np.nanmean(v), s=45, color=c, label=terrain if k == 0 else None)
            b.scatter(np.nanmean(v), np.nanmean(d), s=45, color=c)
    for terrain in results:
        paper_point(a, terrain, "mean_forward_speed_m_per_s", x_key="stride_frequency_Hz")
        paper_point(b, terrain, "duty_factor", x_key="mean_forward_speed_m_per_s")
    a.set(xlabel="stride frequency f (Hz)", ylabel="mean forward speed (m/s)", title="A")
    b.set(xlabel="mean forward speed (m/s)", ylabel="duty factor D", title="B")
    _legend(a, fontsize=7, title="filled: individual mean; open: strides", title_fontsize=7)
    _legend(b, fontsize=7)
    return _save(fig, path)


def fig5_com(results: dict, path: Path) -> Path:
    """Fig. 5: (A) footfall pattern, (B) CoM forward speed, (C) vertical, (D) lateral position."""
    fig, ax = plt.subplots(4, 1, figsize=(6, 9), sharex=True)
    feet = [("contact_hind_R", "RH"), ("contact_hind_L", "LH"), ("contact_fore_R", "RF"), ("contact_fore_L", "LF")]
    for j, (terrain, inds) in enumerate(results.items()):
        for k, (name, _lab) in enumerate(feet):
            ms = across_individuals(inds, name)
            if ms is None:
                continue
            on = ms[0] > 0.5                       # in contact in most strides
            y = k + 0.35 * j
            ax[0].fill_between(PHASE, y, y + 0.3, where=on, color=COLORS[terrain], step="mid",
                               label=terrain if k == 0 else None)
    ax[0].set_yticks(np.arange(4) + 0.3, [f[1] for f in feet])
    ax[0].set_title("A  footfall (contact in > 50% of strides)")
    _legend(ax[0], fontsize=7, loc="upper right")
    _band(ax[1], results, "com_forward_speed_m_per_s")
    paper_band(ax[1], results, "mean_forward_speed_m_per_s")
    ax[1].set_ylabel("v_x,CoM (m/s)")
    _band(ax[2], results, "com_height_m", 100)
    paper_band(ax[2], results, "mean_com_height_cm")
    ax[2].set_ylabel("z_CoM (cm)")
    _band(ax[3], results, "com_lateral_m", 100)
    ax[3].set_ylabel("y_CoM (cm, detrended)")
    ax[3].set_xlabel("time (stride fraction T)")
    for a, t in zip(ax[1:], ("B  paper: average forward speed", "C  paper: average CoM height", "D")):
        a.set_title(t, loc="left", fontsize=9)
    for a in ax[1:3]:
        _legend(a, fontsize=6, loc="best", ncol=2)
    return _save(fig, path)


def fig6_limb(results: dict, path: Path) -> Path:
    """Fig. 6: (A) foot angle, (B) knee height, (C) pelvis height, (D) knee angle, (E) trunk pitch."""
    fig, ax = plt.subplots(5, 1, figsize=(6, 11), sharex=True)
    deg = 180 / np.pi
    # (curve, scale, axis label, the paper's Table 2 value on it, drawn at touchdown or as a band)
    spec = [("foot_angle_rad", deg, "foot angle, fourth toe MP->T (deg)", "touchdown_foot_angle_deg", "touchdown"),
            ("knee_height_m", 100, "z_knee (cm)", "touchdown_knee_height_cm", "touchdown"),
            ("pelvis_height_m", 100, "z_pelvis (cm)", "mean_pelvis_height_cm", "band"),
            ("knee_angle_rad", deg, "knee angle H-K-A (deg)", "touchdown_knee_angle_deg", "touchdown"),
            ("trunk_pitch_rad", deg, "trunk pitch N-P (deg)", "mean_trunk_pitch_deg", "band")]
    for a, (name, scale, lab, key, how), t in zip(ax, spec, "ABCDE"):
        _band(a, results, name, scale)
        if how == "band":
            paper_band(a, results, key)
            a.set_title(f"{t}  paper: average", loc="left", fontsize=9)
        else:
            for terrain in results:
                paper_point(a, terrain, key, x=TOUCHDOWN_X[terrain])
            a.set_title(f"{t}  paper: at touchdown", loc="left", fontsize=9)
        a.set_ylabel(lab, fontsize=8)
        _legend(a, fontsize=6, loc="best", ncol=2)
    ax[-1].set_xlabel("time (stride fraction T)")
    return _save(fig, path)


def fig9_solid_tendon(results: dict, path: Path) -> Path:
    """Fig. 9E-F (solid): tendon stretch; CoM mechanical and tendon elastic energy (normalized)."""
    solid = {k: v for k, v in results.items() if k == "solid"}
    fig, (a, b) = plt.subplots(2, 1, figsize=(6, 6), sharex=True)
    _band(a, solid, "tendon_stretch_R_m", 1e3)
    if solid:
        paper_line(a, load_li2012()["tendon_model"]["max_tendon_deformation_mm"],
                   "paper: max tendon deformation (Appendix model, no sd)")
        for key, what in (("E_mid_stance", "E_mid-stance"), ("E_storage", "E_storage")):
            paper_point(b, "solid", key, x=_mid_stance_x("solid"), what=what)
    a.set(ylabel="tendon stretch dl (mm)", title="E  right foot tendon (solid)")
    _legend(a, fontsize=7)
    _band(b, solid, "E_com_norm", label_suffix=": E_CoM")
    _band(b, solid, "E_tendon_R_norm", label_suffix=": E_tendon", ls="--")
    b.set(ylabel="energy / E_touchdown", xlabel="time (stride fraction T)",
          title="F  energies (solid); paper: E_mid-stance, E_storage at mid-stance (D/2)")
    b.title.set_fontsize(9)
    _legend(b, fontsize=7)
    return _save(fig, path)


def fig11_granular(results: dict, path: Path) -> Path:
    """Fig. 11A,B,D (granular): CoM vertical speed, F_z per hind foot, energies (normalized)."""
    gran = {k: v for k, v in results.items() if k == "granular"}
    fig, ax = plt.subplots(3, 1, figsize=(6, 8), sharex=True)
    _band(ax[0], gran, "com_vertical_speed_m_per_s")
    ax[0].set(ylabel="v_z,CoM (m/s)", title="A  CoM vertical speed (granular)")
    _band(ax[1], gran, "Fz_hind_R_bw", label_suffix=": right hind")
    _band(ax[1], gran, "Fz_hind_L_bw", label_suffix=": left hind", ls="--")
    if gran:
        paper_line(ax[1], 5 * np.pi / 9, "paper: F_z,max = 5 pi m g/9 (Appendix model, no sd)")
    ax[1].set(ylabel="F_z / mg", title="B  vertical force per hind foot")
    _legend(ax[1], fontsize=7)
    _band(ax[2], gran, "E_com_norm", label_suffix=": E_CoM")
    _band(ax[2], gran, "E_substrate_loss_R_norm", label_suffix=": cumulative loss to bed (RH)", ls="--")
    if gran:
        paper_point(ax[2], "granular", "E_mid_stance", x=_mid_stance_x("granular"), what="E_mid-stance")
        paper_band(ax[2], gran, "E_substrate", what="E_substrate")
    ax[2].set(ylabel="energy / E_touchdown", xlabel="time (stride fraction T)",
              title="D  energies (granular); paper: E_mid-stance at D/2, E_substrate per step (band)")
    ax[2].title.set_fontsize(9)
    _legend(ax[2], fontsize=6, ncol=2)
    return _save(fig, path)


def make_figures(results: dict, out_dir: str | Path) -> list[tuple[str, Path]]:
    """Write all figures into ``out_dir``; returns (caption, path) pairs."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = [("Fig. 4 analogue: speed vs stride frequency; duty factor vs speed (squares: the paper's Table 2 "
             "mean ± sd)", fig4_gait, "fig4_gait.png"),
            ("Fig. 5 analogue: footfall pattern and CoM kinematics over the stride (dotted line and hatched band: "
             "the paper's Table 2 average ± sd)", fig5_com, "fig5_com.png"),
            ("Fig. 6 analogue: foot angle, knee and pelvis height, knee angle, trunk pitch (the paper's Table 2 "
             "mean ± sd: squares at touchdown, bands for averages)", fig6_limb, "fig6_limb.png")]
    if "solid" in results:
        figs.append(("Fig. 9E-F analogue (solid): tendon stretch and energies (the paper's Table 3 mean ± sd at "
                     "mid-stance; dashed: the Appendix's maximal tendon deformation)", fig9_solid_tendon,
                     "fig9_solid.png"))
    if "granular" in results:
        figs.append(("Fig. 11A,B,D analogue (granular): vertical speed, F_z, energies (the paper's Table 3 mean ± "
                     "sd; dashed: the Appendix's F_z,max)", fig11_granular, "fig11_granular.png"))
    return [(cap, fn(results, out / name)) for cap, fn, name in figs]
