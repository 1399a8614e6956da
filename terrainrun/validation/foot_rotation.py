"""The granular stance model (Appendix, "Vertical ground reaction force on granular surface"
and "Energy loss to granular substrate"; Fig. 11): the hind foot rotates by pi/2 in the
sagittal plane at constant omega = pi/(2 D T) during stance (0 <= t <= D T), from horizontal;
its centre sinks as |z| = |z|max sin(omega t) and its projected area is A_foot cos(omega t).

The vertical force is the project's law (``granular_forces``) on one plate element at the foot
centre whose normal rotates in the x-z plane, with the velocity of the prescribed motion and the
law's memory carried through the stance. |z|max is the root (brentq) of the paper's condition
that one hind foot's F_z averaged over a stride is half the body weight. Then
E_substrate = integral F_z d|z| = integral F_z (d|z|/dt) dt.

Closed forms (paper): F_z = F_z,max sin(2 omega t), F_z,max = pi m g / (4 D) (= 5 pi m g / 9 for
D = 0.45), |z|max = 2 F_z,max / (alpha A_foot) (printed as 1.0 cm), E_substrate =
(2/3) F_z,max |z|max, hence E_substrate proportional to 1/(alpha A_foot).

Default stride period T = 0.1 s: the paper's omega = 10 pi / (9 T) = 35 rad/s with D = 0.45
implies T = 0.0997 s (stance D T = 45 ms, the paper's stance duration). The forces and
energies do not depend on T; only omega does. SI units.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from terrainrun.common import GRAVITY_M_PER_S2, new_figure, save_figure
from terrainrun.physics import granular as G
from terrainrun.validation import options as O

FOOT_AREA_M2 = 1.0e-4      # A_foot = 1 cm^2
MASS_KG = 0.011
DUTY_FACTOR = 0.45
STRIDE_PERIOD_S = 0.1
FORWARD_SPEED_M_PER_S = 1.1    # Table 2, granular: for E_touchdown (Table 3 normalization)
COM_HEIGHT_M = 0.022           # Table 2, granular mean CoM height


def stance_forces(z_max_m: float, foot_area_m2: float, omega_rad_per_s: float,
                  stance_s: float, alpha_N_per_m3: float, n_steps: int, granular_model: str = "paper") -> dict:
    """F_z(t) (N) on the rotating foot plate for one stance, from the project's law."""
    t = np.linspace(0.0, stance_s, n_steps + 1)
    theta = omega_rad_per_s * t
    depth = z_max_m * np.sin(theta)
    depth_rate = z_max_m * omega_rad_per_s * np.cos(theta)   # d|z|/dt, m/s
    frontier = np.zeros(1)
    anchor = np.full((1, 2), np.nan)
    area = np.array([foot_area_m2])
    coef = np.zeros(1)
    fz = np.empty_like(t)
    for k in range(len(t)):
        pos = np.array([[0.0, 0.0, -depth[k]]])
        nrm = np.array([[math.sin(theta[k]), 0.0, math.cos(theta[k])]])   # toe pointing down-forward
        vel = np.array([[0.0, 0.0, -depth_rate[k]]])
        force, frontier, anchor, coef = G.granular_forces(pos, nrm, vel, area, alpha_N_per_m3, frontier, anchor,
                                                          model=granular_model, coef_z=coef)
        fz[k] = force[0, 2]
    return {"t_s": t, "theta_rad": theta, "depth_m": depth, "depth_rate_m_per_s": depth_rate, "F_z_N": fz}


def _sinusoid_r2(t, f, omega):
    """r^2 of the least-squares fit f = a sin(2 omega t)."""
    basis = np.sin(2 * omega * t)
    a = float(np.dot(basis, f) / np.dot(basis, basis))
    ss_res = float(np.sum((f - a * basis) ** 2))
    ss_tot = float(np.sum((f - f.mean()) ** 2))
    return a, 1.0 - ss_res / ss_tot


def _solve_stance(foot_area_m2, mass_kg, duty_factor, stride_period_s, alpha_N_per_m3, n_steps,
                  granular_model="paper"):
    omega = math.pi / (2 * duty_factor * stride_period_s)
    stance = duty_factor * stride_period_s
    half_weight = 0.5 * mass_kg * GRAVITY_M_PER_S2

    def excess(z_max):   # mean F_z over a stride minus half the body weight, N
        s = stance_forces(z_max, foot_area_m2, omega, stance, alpha_N_per_m3, n_steps, granular_model)
        return np.trapezoid(s["F_z_N"], s["t_s"]) / stride_period_s - half_weight

    z_max = brentq(excess, 1e-6, 1.0, xtol=1e-12, rtol=1e-10)
    s = stance_forces(z_max, foot_area_m2, omega, stance, alpha_N_per_m3, n_steps, granular_model)
    e_sub = float(np.trapezoid(s["F_z_N"] * s["depth_rate_m_per_s"], s["t_s"]))
    return omega, z_max, s, e_sub


def run_foot_rotation(foot_area_m2: float = FOOT_AREA_M2, mass_kg: float = MASS_KG,
                      duty_factor: float = DUTY_FACTOR, stride_period_s: float = STRIDE_PERIOD_S,
                      alpha_N_per_m3: float = G.ALPHA_GLASS_BEADS_N_PER_M3,
                      forward_speed_m_per_s: float = FORWARD_SPEED_M_PER_S,
                      com_height_m: float = COM_HEIGHT_M, n_steps: int = 2000,
                      granular_model: str = "paper") -> dict:
    """Appendix stance model on the project's law; also the run with the foot area doubled."""
    O.positive("foot_area_m2", foot_area_m2, "m^2")
    O.positive("mass_kg", mass_kg, "kg")
    O.open_interval("duty_factor", duty_factor, 0.0, 1.0, "(fraction of the stride in stance)")
    O.positive("stride_period_s", stride_period_s, "s")
    O.positive("alpha_N_per_m3", alpha_N_per_m3, "N/m^3")
    O.nonnegative("forward_speed_m_per_s", forward_speed_m_per_s, "m/s")
    O.nonnegative("com_height_m", com_height_m, "m")
    O.count("n_steps", n_steps, 20)
    if granular_model not in G.GRANULAR_MODELS:
        raise ValueError(f"granular_model has value {granular_model!r}; allowed: {G.GRANULAR_MODELS}")
    omega, z_max, s, e_sub = _solve_stance(foot_area_m2, mass_kg, duty_factor, stride_period_s,
                                           alpha_N_per_m3, n_steps, granular_model)
    _, z_max2, _, e_sub2 = _solve_stance(2 * foot_area_m2, mass_kg, duty_factor, stride_period_s,
                                         alpha_N_per_m3, n_steps, granular_model)
    weight = mass_kg * GRAVITY_M_PER_S2
    fz_max_expected = math.pi * weight / (4 * duty_factor)
    z_max_expected = 2 * fz_max_expected / (alpha_N_per_m3 * foot_area_m2)
    amp, r2 = _sinusoid_r2(s["t_s"], s["F_z_N"], omega)
    e_touchdown = 0.5 * mass_kg * forward_speed_m_per_s ** 2 + weight * com_height_m
    return {
        "experiment": "foot_rotation", "granular_model": granular_model, "omega_rad_per_s": omega,
        "stance_duration_s": duty_factor * stride_period_s,
        "F_z_max_N": float(s["F_z_N"].max()), "F_z_max_expected_N": fz_max_expected,
        "t_of_F_z_max_over_stance": float(s["t_s"][np.argmax(s["F_z_N"])] / (duty_factor * stride_period_s)),
        "sinusoid_amplitude_N": amp, "sinusoid_r_squared": r2,
        "z_max_m": z_max, "z_max_expected_m": z_max_expected,
        "E_substrate_J": e_sub, "E_substrate_expected_J": 2.0 / 3.0 * fz_max_expected * z_max_expected,
        "mean_F_z_over_stride_N": float(np.trapezoid(s["F_z_N"], s["t_s"]) / stride_period_s),
        "half_body_weight_N": 0.5 * weight,
        "z_max_double_area_m": z_max2, "E_substrate_double_area_J": e_sub2,
        "E_substrate_ratio_double_area": e_sub2 / e_sub,
        "E_touchdown_J": e_touchdown, "E_substrate_over_E_touchdown": e_sub / e_touchdown,
        "series": {"stance": s},
    }


def plot_foot_rotation(result: dict, path) -> None:
    s = result["series"]["stance"]
    t = np.asarray(s["t_s"]) * 1e3
    fig, (ax, ax2) = new_figure(2)
    ax.plot(t, s["F_z_N"], label="project law")
    ax.plot(t, result["F_z_max_expected_N"] * np.sin(2 * result["omega_rad_per_s"] * np.asarray(s["t_s"])),
            "k--", label="paper: 5 pi m g/9 sin(2 omega t)")
    ax.set_xlabel("time in stance (ms)")
    ax.set_ylabel("F_z (N)")
    ax.legend(fontsize=8)
    ax2.plot(np.asarray(s["depth_m"]) * 100, s["F_z_N"])
    ax2.set_xlabel("foot depth |z| (cm)")
    ax2.set_ylabel("F_z (N)")
    ax2.set_title(f"E_substrate = {result['E_substrate_J'] * 1e3:.3g} mJ (area under curve)")
    save_figure(fig, path)
