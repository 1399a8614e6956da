"""Granular plate penetration test (Methods "Granular penetration force measurements",
Fig. 2B, Fig. 10): a thin horizontal plate pushed vertically into the bed at 0.01 m/s to
7.6 cm, then extracted at the same speed; Eqn 1 is fitted over the fully submerged part.

The bed force comes from the project's own law, ``terrainrun.physics.granular.granular_forces``
(the function ``LizardSim`` uses), evaluated on elements that discretize the plate, with the
law's memory (hole frontier, horizontal anchors) carried from step to step exactly as the
simulation carries it from substep to substep. The plate's kinematics are prescribed (the
robotic arm). Elements: a grid on the bottom face (normal +z; projected area = length*width),
the face that moves into the grains. The side walls are not elements: pushed straight down
they slide in their own plane, so Eqn 1 (projected area 0) gives them nothing, and resistive
force theory sums stresses over the leading surface only; its plate coefficients, measured on a
plate of finite thickness, already contain the plate's walls and edges (``physics.granular``,
"Calibration"; as elements they would add alpha_z(pi/2, pi/2) = 0.128 of alpha on their area,
+7.6% on plate A1). The top face is not an element either: the law cannot tell which side of a
plate faces the grains, and in the experiment the grains above the plate do not push it up.
The measured alpha is compared with the configured alpha (the paper's 3.5e5 N/m^3 by default).
SI units throughout; F_z > 0 is upward (resisting penetration).
"""
from __future__ import annotations

import math

import numpy as np

from terrainrun.common import new_figure, save_figure
from terrainrun.physics import granular as G
from terrainrun.validation import options as O

PAPER_PLATES_M = ((0.076, 0.025), (0.038, 0.025))   # A1, A2 (length, width), m
THICKNESS_M = 0.006
SPEED_M_PER_S = 0.01
DEPTH_M = 0.076
DT_S = 1e-3            # s; the law is rate independent, so a coarser step than the sim's 0.5 ms is exact
# a plate and an alpha that are not the paper's (the size and medium of no experiment), so that
# ``validate all`` checks the fit against the configured alpha, not against 3.5e5
CUSTOM_PLATE_M = (0.05, 0.033)          # length, width, m
CUSTOM_ALPHA_N_PER_M3 = 2.2e5


def plate_elements(length_m: float, width_m: float, n_length: int = 8, n_width: int = 4):
    """Bottom-face elements of a plate: centres relative to the bottom-face centre (m), unit
    normals (+z) and areas (m^2, summing to length*width)."""
    xs = (np.arange(n_length) + 0.5) / n_length * length_m - length_m / 2
    ys = (np.arange(n_width) + 0.5) / n_width * width_m - width_m / 2
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    n = n_length * n_width
    pos = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(n)])
    return pos, np.tile([0.0, 0.0, 1.0], (n, 1)), np.full(n, length_m * width_m / n)


def push_pull(length_m: float, width_m: float, speed_m_per_s: float, depth_m: float,
              alpha_N_per_m3: float, dt_s: float = DT_S, extract: bool = True,
              granular_model: str = "paper") -> dict:
    """Prescribed penetration to ``depth_m`` then extraction to the surface; returns arrays
    t_s, depth_m (bottom face, > 0 below the surface), velocity_m_per_s (z), F_z_N, phase
    (+1 penetration, -1 extraction)."""
    rel, nrm, area = plate_elements(length_m, width_m)
    step = speed_m_per_s * dt_s
    n_pen = int(round(depth_m / step))
    z_pen = -np.arange(n_pen + 1) * step                    # bottom-face height, m
    z_ext = z_pen[-1] + np.arange(1, n_pen + 2) * step if extract else np.empty(0)
    z = np.concatenate([z_pen, z_ext])
    phase = np.concatenate([np.ones(len(z_pen)), -np.ones(len(z_ext))])
    frontier = np.zeros(len(area))
    anchor = np.full((len(area), 2), np.nan)
    coef = np.zeros(len(area))
    fz = np.empty(len(z))
    for k, (zk, ph) in enumerate(zip(z, phase)):
        pos = rel + np.array([0.0, 0.0, zk])
        vel = np.tile([0.0, 0.0, -ph * speed_m_per_s], (len(area), 1))
        force, frontier, anchor, coef = G.granular_forces(pos, nrm, vel, area, alpha_N_per_m3, frontier, anchor,
                                                          model=granular_model, coef_z=coef)
        fz[k] = force[:, 2].sum()
    return {"t_s": np.arange(len(z)) * dt_s, "depth_m": -z, "velocity_m_per_s": -phase * speed_m_per_s,
            "F_z_N": fz, "phase": phase}


def fit_alpha(depth_m, F_z_N, area_m2: float):
    """Least squares of F_z = alpha |z| A through the origin. Returns (alpha N/m^3, r^2)."""
    x = np.asarray(depth_m) * area_m2
    f = np.asarray(F_z_N)
    alpha = float(np.dot(x, f) / np.dot(x, x))
    ss_res = float(np.sum((f - alpha * x) ** 2))
    ss_tot = float(np.sum((f - f.mean()) ** 2))
    return alpha, (1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan"))


def analyse_plate(s: dict, area_m2: float, thickness_m: float, depth_max_m: float) -> dict:
    """Fig. 10 quantities of one push-pull series."""
    pen, ext = s["phase"] > 0, s["phase"] < 0
    d, f = s["depth_m"], s["F_z_N"]
    # fully submerged (|z| > thickness) and away from the turning point (one thickness)
    fit = pen & (d > thickness_m) & (d < depth_max_m - thickness_m)
    if fit.sum() < 3:
        raise ValueError(f"plate depth {depth_max_m!r} m leaves no fully submerged range to fit;"
                         f" allowed: depth > 2 * thickness ({2 * thickness_m!r} m)")
    alpha, r2 = fit_alpha(d[fit], f[fit], area_m2)
    f_ext, d_ext = f[ext], d[ext]
    zero = np.flatnonzero(f_ext <= 0.0)
    unloading = float(depth_max_m - d_ext[zero[0]]) if len(zero) else float("nan")
    after = f_ext[zero[0]:] if len(zero) else f_ext
    peak = float(f[pen].max())
    return {
        "area_m2": area_m2,
        "fitted_alpha_N_per_m3": alpha,
        "r_squared": r2,
        "fit_depth_range_m": [float(d[fit].min()), float(d[fit].max())],
        "max_penetration_force_N": peak,
        # largest downward (negative F_z) force during extraction
        "max_extraction_force_N": float(max(0.0, -f_ext.min())) if len(f_ext) else 0.0,
        # the elastic unloading at the start of extraction, reported so nothing is hidden
        "force_at_extraction_start_N": float(f_ext[0]) if len(f_ext) else float("nan"),
        "unloading_length_m": unloading,
        "max_extraction_force_after_unloading_N": float(np.abs(after).max()) if len(after) else 0.0,
        "extraction_to_penetration_ratio": (float(np.abs(after).max()) / peak if len(after) and peak > 0
                                            else float("nan")),
    }


def plate_names(lengths_m, width_m: float) -> list[str]:
    """One distinct name per plate: "A1"/"A2" for the paper's plates (length, width in m), else
    its size in cm (a repeated size gets its position appended)."""
    names = []
    for i, length in enumerate(lengths_m):
        paper = [j for j, (pl, pw) in enumerate(PAPER_PLATES_M)
                 if math.isclose(length, pl, rel_tol=1e-9) and math.isclose(width_m, pw, rel_tol=1e-9)]
        name = f"A{paper[0] + 1}" if paper else f"{length * 100:.4g} x {width_m * 100:.4g} cm"
        names.append(name if name not in names else f"{name} #{i + 1}")
    return names


def run_plate(lengths_m=tuple(p[0] for p in PAPER_PLATES_M), width_m: float = PAPER_PLATES_M[0][1],
              thickness_m: float = THICKNESS_M, speed_m_per_s: float = SPEED_M_PER_S,
              depth_m: float = DEPTH_M, alpha_N_per_m3: float = G.ALPHA_GLASS_BEADS_N_PER_M3,
              dt_s: float = DT_S, granular_model: str = "paper") -> dict:
    """Fig. 10 on the project's law, for each plate length (default the paper's A1 and A2), any
    width and alpha. ``granular_model="rft"``: the RFT vertical law (calibrated so that it, too,
    returns the configured alpha). ``thickness_m`` sets the fitted range (bottom deeper than one
    thickness: the plate fully submerged, and one thickness short of the turning point).

    Top-level keys are those of the first plate; ``plates`` lists every plate, named A1/A2 when
    its size is a paper plate's, else by its size. ``alpha_configured_N_per_m3`` is the alpha the
    fits are compared with.
    """
    lengths = O.positive_list("lengths_m", lengths_m, "m")
    O.positive("width_m", width_m, "m")
    O.positive("thickness_m", thickness_m, "m")
    O.positive("speed_m_per_s", speed_m_per_s, "m/s")
    O.positive("depth_m", depth_m, "m")
    O.positive("alpha_N_per_m3", alpha_N_per_m3, "N/m^3")
    O.positive("dt_s", dt_s, "s")
    if granular_model not in G.GRANULAR_MODELS:
        raise ValueError(f"granular_model has value {granular_model!r}; allowed: {G.GRANULAR_MODELS}")
    if speed_m_per_s * dt_s > depth_m / 100:
        raise ValueError(f"dt_s has value {dt_s!r}; allowed: speed*dt <= depth/100"
                         f" (dt <= {depth_m / 100 / speed_m_per_s:g} s) to resolve the push")
    # the fit needs a submerged range: deeper than one thickness, one thickness short of the end
    min_depth_m = 2 * thickness_m + 4 * speed_m_per_s * dt_s
    if depth_m <= min_depth_m:
        raise ValueError(f"depth_m has value {depth_m!r}; allowed: depth_m > 2 * thickness_m + 4 steps of speed*dt"
                         f" ({min_depth_m:g} m), so that a fully submerged range is left to fit")
    plates, cols = [], {k: [] for k in ("plate", "length_m", "t_s", "depth_m", "velocity_m_per_s",
                                        "F_z_N", "phase")}
    for name, length in zip(plate_names(lengths, width_m), lengths):
        s = push_pull(length, width_m, speed_m_per_s, depth_m, alpha_N_per_m3, dt_s,
                      granular_model=granular_model)
        res = {"plate": name, "length_m": length, "width_m": width_m,
               **analyse_plate(s, length * width_m, thickness_m, float(s["depth_m"].max()))}
        plates.append(res)
        n = len(s["t_s"])
        cols["plate"] += [res["plate"]] * n
        cols["length_m"] += [length] * n
        for k in ("t_s", "depth_m", "velocity_m_per_s", "F_z_N", "phase"):
            cols[k] += list(s[k])
    top = {k: v for k, v in plates[0].items() if k not in ("plate", "length_m", "width_m")}
    return {"experiment": "plate", "granular_model": granular_model, "alpha_configured_N_per_m3": alpha_N_per_m3,
            "thickness_m": thickness_m, "speed_m_per_s": speed_m_per_s, "depth_m": depth_m,
            **top, "plates": plates, "series": {"force_depth": cols}}


def run_plate_rft() -> dict:
    """The paper's plates on the RFT bed (calibrated on this test: it must return alpha too)."""
    return run_plate(granular_model="rft")


def run_plate_custom() -> dict:
    """A plate and alpha that are not the paper's, on the paper's law."""
    return run_plate(lengths_m=(CUSTOM_PLATE_M[0],), width_m=CUSTOM_PLATE_M[1],
                     alpha_N_per_m3=CUSTOM_ALPHA_N_PER_M3)


def plot_plate(result: dict, path) -> None:
    """F_z vs depth for each plate (as Fig. 10), with the fitted Eqn 1."""
    cols = result["series"]["force_depth"]
    plate = np.array(cols["plate"])
    fig, (ax,) = new_figure()
    for p in result["plates"]:
        m = plate == p["plate"]
        d = np.array(cols["depth_m"])[m] * 100
        f = np.array(cols["F_z_N"])[m]
        ph = np.array(cols["phase"])[m]
        line, = ax.plot(d[ph > 0], f[ph > 0], label=f"{p['plate']} penetration")
        ax.plot(d[ph < 0], f[ph < 0], ls=":", color=line.get_color(), label=f"{p['plate']} extraction")
        lo, hi = p["fit_depth_range_m"]
        dd = np.linspace(lo, hi, 2)
        ax.plot(dd * 100, p["fitted_alpha_N_per_m3"] * dd * p["area_m2"], "k--", lw=0.8)
    ax.set_xlabel("depth |z| (cm)")
    ax.set_ylabel("vertical force F_z (N)")
    ax.set_title(f"plate penetration (fit alpha = {result['fitted_alpha_N_per_m3']:.3g} N/m^3)")
    ax.legend(fontsize=8)
    save_figure(fig, path)
