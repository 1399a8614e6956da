"""Granular vs water vertical force on the same plate at the same depth (Appendix,
"Comparison of forces in granular media and in water"): water F_z = rho g |z| A
(hydrostatic, rho g = 1.0e4 N/m^3), sand F_z from the project's law (Eqn 1, alpha). The
paper: rho g is the equivalent of alpha, so the sand force is alpha / (rho g) = 35 times
larger ("an order of magnitude"). The sand force is the law's, on the plate of ``plate.py``
pushed to the depth at the plate test speed. SI units."""
from __future__ import annotations

import numpy as np

from terrainrun.common import new_figure, save_figure
from terrainrun.physics import granular as G
from terrainrun.validation import options as O
from terrainrun.validation.plate import DT_S, PAPER_PLATES_M, SPEED_M_PER_S, THICKNESS_M, push_pull

RHO_G_WATER_N_PER_M3 = 1.0e4
DEPTH_M = 0.01     # m, about the foot's maximal depth (Appendix |z|max = 1.0 cm)


def run_hydrostatic(length_m: float = PAPER_PLATES_M[0][0], width_m: float = PAPER_PLATES_M[0][1],
                    thickness_m: float = THICKNESS_M, depth_m: float = DEPTH_M,
                    alpha_N_per_m3: float = G.ALPHA_GLASS_BEADS_N_PER_M3,
                    rho_g_N_per_m3: float = RHO_G_WATER_N_PER_M3,
                    speed_m_per_s: float = SPEED_M_PER_S, dt_s: float = DT_S,
                    granular_model: str = "paper") -> dict:
    """Sand/water force ratio at ``depth_m`` (and over the whole penetration); ``granular_model``
    "paper" (Eqn 1) or "rft". ``thickness_m`` is checked and reported but sets no force: the
    plate is modelled by its bottom face, as in ``plate.py`` (its walls slide in their own plane)."""
    for name, v, unit in (("length_m", length_m, "m"), ("width_m", width_m, "m"),
                          ("thickness_m", thickness_m, "m"), ("depth_m", depth_m, "m"),
                          ("alpha_N_per_m3", alpha_N_per_m3, "N/m^3"),
                          ("rho_g_N_per_m3", rho_g_N_per_m3, "N/m^3"),
                          ("speed_m_per_s", speed_m_per_s, "m/s"), ("dt_s", dt_s, "s")):
        O.positive(name, v, unit)
    if speed_m_per_s * dt_s > depth_m / 20:
        raise ValueError(f"dt_s has value {dt_s!r}; allowed: dt <= {depth_m / 20 / speed_m_per_s:g} s"
                         " (speed*dt <= depth/20)")
    if granular_model not in G.GRANULAR_MODELS:
        raise ValueError(f"granular_model has value {granular_model!r}; allowed: {G.GRANULAR_MODELS}")
    s = push_pull(length_m, width_m, speed_m_per_s, depth_m, alpha_N_per_m3, dt_s,
                  extract=False, granular_model=granular_model)
    area = length_m * width_m
    f_sand = s["F_z_N"]
    f_water = rho_g_N_per_m3 * s["depth_m"] * area
    sub = s["depth_m"] > 0
    ratio = f_sand[sub] / f_water[sub]
    return {"experiment": "hydrostatic", "granular_model": granular_model, "area_m2": area,
            "thickness_m": thickness_m, "depth_m": float(s["depth_m"][-1]),
            "sand_force_N": float(f_sand[-1]), "water_force_N": float(f_water[-1]),
            "sand_to_water_force_ratio": float(f_sand[-1] / f_water[-1]),
            "ratio_min_over_depth": float(ratio.min()), "ratio_max_over_depth": float(ratio.max()),
            "alpha_over_rho_g": alpha_N_per_m3 / rho_g_N_per_m3,
            "series": {"force_depth": {"depth_m": s["depth_m"], "F_z_sand_N": f_sand,
                                       "F_z_water_N": f_water}}}


def plot_hydrostatic(result: dict, path) -> None:
    s = result["series"]["force_depth"]
    fig, (ax,) = new_figure()
    d = np.asarray(s["depth_m"]) * 100
    ax.plot(d, s["F_z_sand_N"], label="granular (Eqn 1, project law)")
    ax.plot(d, s["F_z_water_N"], label="water (rho g |z| A)")
    ax.set_yscale("symlog", linthresh=1e-4)
    ax.set_xlabel("depth |z| (cm)")
    ax.set_ylabel("vertical force F_z (N)")
    ax.set_title(f"sand / water = {result['sand_to_water_force_ratio']:.3g}")
    ax.legend(fontsize=8)
    save_figure(fig, path)
