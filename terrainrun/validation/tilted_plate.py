"""A tilted plate moved through the bed in several directions, on both granular models.

Resistive force theory (Li, Zhang & Goldman 2013) gives the stress per unit depth on a small
plate of attack angle beta moving in direction gamma (in the plate's vertical plane):
alpha_z(beta, gamma) * zeta vertically and alpha_x(beta, gamma) * zeta horizontally. This
experiment drives one plate element of area ``area_m2`` along a straight line at angle gamma
below the horizontal (+x forward) for ``travel_m`` to ``depth_m`` (m) with the project's law
(``granular_forces``, model "paper" or "rft") and reports the forces at the end, normalized by
zeta |z| A (zeta = alpha). The travel (> the 0.5 mm elastic slip) puts the horizontal law in
plastic flow. Expected: model "rft" reproduces max(alpha_z, 0) by construction; "paper" gives
|n_z| = cos(beta) (Eqn 1 on the projected area) whatever the direction; the horizontal force
of both is the RFT magnitude |alpha_x| against the horizontal motion, and 0 for straight-down
motion (the law resists horizontal motion only; RFT would give a sideways force alpha_x(beta,
pi/2) there: a known simplification, reported in the table). SI units.
"""
from __future__ import annotations

import numpy as np

from terrainrun.common import new_figure, save_figure
from terrainrun.physics import granular as G

BETAS_DEG = (-60.0, -30.0, 0.0, 30.0, 60.0)
GAMMAS_DEG = (90.0, 60.0, 30.0, 0.0)
DEPTH_M = 0.02
TRAVEL_M = 0.004
N_STEPS = 200


def drive(beta_rad: float, gamma_rad: float, model: str, alpha_N_per_m3: float = G.ALPHA_GLASS_BEADS_N_PER_M3,
          depth_m: float = DEPTH_M, travel_m: float = TRAVEL_M, area_m2: float = 1e-4, n_steps: int = N_STEPS):
    """Force (N, 3) on the plate at the end of its straight path ending at ``depth_m``."""
    direction = np.array([np.cos(gamma_rad), 0.0, -np.sin(gamma_rad)])
    end = np.array([0.0, 0.0, -depth_m])
    normal = np.array([[-np.sin(beta_rad), 0.0, np.cos(beta_rad)]])   # leading (+x) edge up for beta > 0
    vel = np.array([direction * 0.01])                                  # m/s; the law is rate independent
    frontier, anchor, coef = np.zeros(1), np.full((1, 2), np.nan), np.zeros(1)
    force = np.zeros((1, 3))
    for s in np.linspace(travel_m, 0.0, n_steps):
        pos = np.array([end - s * direction])
        force, frontier, anchor, coef = G.granular_forces(
            pos, normal, vel, np.array([area_m2]), alpha_N_per_m3, frontier, anchor, model=model, coef_z=coef)
    return force[0], normal[0], vel[0]


def run_tilted_plate(betas_deg=BETAS_DEG, gammas_deg=GAMMAS_DEG, alpha_N_per_m3: float = G.ALPHA_GLASS_BEADS_N_PER_M3,
                     depth_m: float = DEPTH_M) -> dict:
    rows = []
    scale = alpha_N_per_m3 * depth_m * 1e-4
    for bd in betas_deg:
        for gd in gammas_deg:
            b, g = np.radians(bd), np.radians(gd)
            row = {"beta_deg": bd, "gamma_deg": gd}
            for model in G.GRANULAR_MODELS:
                f, n, v = drive(b, g, model, alpha_N_per_m3, depth_m)
                row[f"{model}_Fz_norm"] = float(f[2] / scale)
                row[f"{model}_Fx_norm"] = float(f[0] / scale)
            beta, gamma = G.attack_and_intrusion_angles(n, v)
            coeffs = G.rft_coefficients()
            row["rft_alpha_z"] = float(G.rft_alpha_z(beta, gamma, coeffs))
            row["rft_alpha_x"] = float(G.rft_alpha_x(beta, gamma, coeffs))
            rows.append(row)
    err_rft = max(abs(r["rft_Fz_norm"] - max(r["rft_alpha_z"], 0.0)) for r in rows)
    err_paper = max(abs(r["paper_Fz_norm"] - max(r["rft_alpha_z"], 0.0)) for r in rows)
    moving = [r for r in rows if r["gamma_deg"] < 90.0]
    err_x = max(abs(abs(r["rft_Fx_norm"]) - abs(r["rft_alpha_x"])) for r in moving)
    return {"experiment": "tilted_plate", "rows": rows, "max_error_rft_vertical": err_rft,
            "max_difference_paper_vs_rft_vertical": err_paper, "max_error_horizontal": err_x,
            "depth_m": depth_m, "alpha_N_per_m3": alpha_N_per_m3,
            "series": {"grid": {k: [r[k] for r in rows] for k in rows[0]}}}


def plot_tilted_plate(result: dict, path) -> None:
    fig, (ax, ax2) = new_figure(2)
    rows = result["rows"]
    for gd in sorted({r["gamma_deg"] for r in rows}):
        sel = [r for r in rows if r["gamma_deg"] == gd]
        b = [r["beta_deg"] for r in sel]
        line, = ax.plot(b, [max(r["rft_alpha_z"], 0.0) for r in sel], "-", label=f"RFT, gamma {gd:.0f} deg")
        ax.plot(b, [r["rft_Fz_norm"] for r in sel], "o", color=line.get_color())
        ax.plot(b, [r["paper_Fz_norm"] for r in sel], "x", color=line.get_color())
        ax2.plot(b, [abs(r["rft_alpha_x"]) for r in sel], "-", color=line.get_color())
        ax2.plot(b, [abs(r["rft_Fx_norm"]) for r in sel], "o", color=line.get_color())
    ax.set_xlabel("attack angle beta (deg)")
    ax.set_ylabel("F_z / (zeta |z| A)   (o: rft model, x: paper model)")
    ax.legend(fontsize=7)
    ax2.set_xlabel("attack angle beta (deg)")
    ax2.set_ylabel("|F_x| / (zeta |z| A)   (line: RFT |alpha_x|)")
    save_figure(fig, path)
