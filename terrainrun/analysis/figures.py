"""Figures analogous to Li, Hsieh & Goldman (2012) Figs. 4, 5, 6, 9E-F and 11A,B,D (PNG, Agg).

Curves over the stride (0-100% between right-hind touchdowns) are mean +- sd across
individuals, each individual being first averaged over its strides (the paper: one run per
individual). Solid red, granular blue, as in the paper. Input ``results`` maps a terrain to a
list of individuals, each a dict with ``rows`` (per-stride variables, paper units) and
``curves`` (per-stride dicts name -> 101-point SI arrays) of the strides used.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLORS = {"solid": "tab:red", "granular": "tab:blue"}
PHASE = np.linspace(0.0, 1.0, 101)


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
    a.set(xlabel="stride frequency f (Hz)", ylabel="mean forward speed (m/s)", title="A")
    b.set(xlabel="mean forward speed (m/s)", ylabel="duty factor D", title="B")
    _legend(a, fontsize=8, title="filled: individual mean; open: strides", title_fontsize=7)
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
    ax[1].set_ylabel("v_x,CoM (m/s)")
    _band(ax[2], results, "com_height_m", 100)
    ax[2].set_ylabel("z_CoM (cm)")
    _band(ax[3], results, "com_lateral_m", 100)
    ax[3].set_ylabel("y_CoM (cm, detrended)")
    ax[3].set_xlabel("time (stride fraction T)")
    for a, t in zip(ax[1:], "BCD"):
        a.set_title(t, loc="left")
    return _save(fig, path)


def fig6_limb(results: dict, path: Path) -> Path:
    """Fig. 6: (A) foot angle, (B) knee height, (C) pelvis height, (D) knee angle, (E) trunk pitch."""
    fig, ax = plt.subplots(5, 1, figsize=(6, 11), sharex=True)
    deg = 180 / np.pi
    spec = [("foot_angle_rad", deg, "foot angle, fourth toe MP->T (deg)"),
            ("knee_height_m", 100, "z_knee (cm)"), ("pelvis_height_m", 100, "z_pelvis (cm)"),
            ("knee_angle_rad", deg, "knee angle H-K-A (deg)"), ("trunk_pitch_rad", deg, "trunk pitch N-P (deg)")]
    for a, (name, scale, lab), t in zip(ax, spec, "ABCDE"):
        _band(a, results, name, scale)
        a.set_ylabel(lab, fontsize=8)
        a.set_title(t, loc="left")
    _legend(ax[0], fontsize=7)
    ax[-1].set_xlabel("time (stride fraction T)")
    return _save(fig, path)


def fig9_solid_tendon(results: dict, path: Path) -> Path:
    """Fig. 9E-F (solid): tendon stretch; CoM mechanical and tendon elastic energy (normalized)."""
    solid = {k: v for k, v in results.items() if k == "solid"}
    fig, (a, b) = plt.subplots(2, 1, figsize=(6, 6), sharex=True)
    _band(a, solid, "tendon_stretch_R_m", 1e3)
    a.set(ylabel="tendon stretch dl (mm)", title="E  right foot tendon (solid)")
    _band(b, solid, "E_com_norm", label_suffix=": E_CoM")
    _band(b, solid, "E_tendon_R_norm", label_suffix=": E_tendon", ls="--")
    b.set(ylabel="energy / E_touchdown", xlabel="time (stride fraction T)", title="F  energies (solid)")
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
    ax[1].set(ylabel="F_z / mg", title="B  vertical force per hind foot")
    _legend(ax[1], fontsize=7)
    _band(ax[2], gran, "E_com_norm", label_suffix=": E_CoM")
    _band(ax[2], gran, "E_substrate_loss_R_norm", label_suffix=": cumulative loss to bed (RH)", ls="--")
    ax[2].set(ylabel="energy / E_touchdown", xlabel="time (stride fraction T)", title="D  energies (granular)")
    _legend(ax[2], fontsize=7)
    return _save(fig, path)


def make_figures(results: dict, out_dir: str | Path) -> list[tuple[str, Path]]:
    """Write all figures into ``out_dir``; returns (caption, path) pairs."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = [("Fig. 4 analogue: speed vs stride frequency; duty factor vs speed", fig4_gait,
             "fig4_gait.png"),
            ("Fig. 5 analogue: footfall pattern and CoM kinematics over the stride", fig5_com, "fig5_com.png"),
            ("Fig. 6 analogue: foot angle, knee and pelvis height, knee angle, trunk pitch", fig6_limb,
             "fig6_limb.png")]
    if "solid" in results:
        figs.append(("Fig. 9E-F analogue (solid): tendon stretch and energies", fig9_solid_tendon, "fig9_solid.png"))
    if "granular" in results:
        figs.append(("Fig. 11A,B,D analogue (granular): vertical speed, F_z, energies", fig11_granular,
                     "fig11_granular.png"))
    return [(cap, fn(results, out / name)) for cap, fn, name in figs]
