"""The paper's strut-spring foot tendon (Fig. 7B, Appendix). SI units. The per-substep laws
(path length, elastic force and energy, the hysteretic slider, the strut's step) are written
once, as compiled (numba) functions of scalars (or arrays): the simulation's substep
(``kernels.strut_substep``, ``kernels.tendon_substep``) and the Python rigs call the same code.

Geometry: with the lower-leg muscle strut isometric during stance, the ventral tendon
from the strut's distal end to the digit tip stretches by dl = sum_i r_i * dtheta_i over the
knee, ankle, MP and PP joints (r_K = r_A = 1.25 mm, r_MP = 0.75 mm, r_PP = 0.50 mm), with
dl = 0 for the straight touchdown foot. It resists stretch only (slack when the foot flexes).
Strut and tendon are in series: the strut's commanded length sets the tendon's slack length
(``strut_slack_step``), so the ground load passes through the tendon, not a joint servo.

Elastic force: T = k * max(dl, 0), k = 4.4e3 N/m.

Loss (rate-independent hysteresis; the paper found resilience independent of loading rate):
a Coulomb slider in parallel with the spring whose force is bounded by eta * k * dl+
(a friction proportional to tension, as in "structural damping"). The slider is elasto-
plastic with stiffness ``slider_stiffness_ratio * k`` (explicit-integration friendly; a
velocity-switched loss would chatter). Loading then follows k dl (1 + eta), unloading
k dl (1 - eta) after a short sticking segment; ``eta_for_resilience`` solves for the eta that
gives the paper's passive work-loop resilience R = 0.44 exactly for this slider. The loss
force is exactly zero while the tendon is slack (unlike MuJoCo tendon damping, which also
acts inside a spring dead band).
"""
from __future__ import annotations

import numpy as np
from numba import njit

SLIDER_STIFFNESS_RATIO = 8.0   # slider stiffness / tendon stiffness (sticking branch); R >= 0.23 reachable


@njit(cache=True)
def tendon_path_m(radii_m, q, adr):
    """Path length sum_i r_i theta_i (m) over the joints whose angles are ``q[adr[i]]`` (rad)."""
    path = 0.0
    for j in range(adr.shape[0]):
        path += radii_m[j] * q[adr[j]]
    return path


def tendon_stretch_m(joint_angles_rad, radii_m) -> float:
    """dl = sum_i r_i theta_i (angles measured from the straight touchdown foot), m."""
    radii = np.asarray(radii_m, float)
    return tendon_path_m(radii, np.asarray(joint_angles_rad, float), np.arange(len(radii)))


def resilience_of_slider(eta: float, slider_stiffness_ratio: float = SLIDER_STIFFNESS_RATIO) -> float:
    """Work returned / work done over a quasi-static load-unload cycle (any amplitude)."""
    kf = slider_stiffness_ratio
    if not 0.0 <= eta < kf:
        raise ValueError(f"eta has value {eta!r}; allowed: 0 <= eta < slider stiffness ratio {kf}")
    xm = 1.0
    xs = xm * (kf - eta) / (kf + eta)                    # end of the sticking branch
    e_in = (1.0 + eta) * xm**2 / 2.0
    e_out = ((xm**2 - xs**2) / 2.0 + eta * xm * (xm - xs) - kf * (xm - xs) ** 2 / 2.0
             + (1.0 - eta) * xs**2 / 2.0)
    return e_out / e_in


def eta_for_resilience(resilience: float, slider_stiffness_ratio: float = SLIDER_STIFFNESS_RATIO) -> float:
    """The slider bound eta (dimensionless) that yields work-loop resilience R in (0, 1]."""
    from scipy.optimize import brentq

    if not 0.0 < resilience <= 1.0:
        raise ValueError(f"resilience has value {resilience!r}; allowed: 0 < R <= 1")
    if resilience == 1.0:
        return 0.0
    hi = min(0.999, slider_stiffness_ratio * 0.999)
    if resilience_of_slider(hi, slider_stiffness_ratio) > resilience:
        raise ValueError(f"resilience {resilience!r} is below what the slider can dissipate")
    return brentq(lambda e: resilience_of_slider(e, slider_stiffness_ratio) - resilience, 0.0, hi, xtol=1e-12)


def strut_filter_gain(dt_s: float, time_constant_s: float) -> float:
    """Exact first-order step gain 1 - exp(-dt / tau) of the strut's length (dimensionless)."""
    return 1.0 - float(np.exp(-dt_s / time_constant_s))


@njit(cache=True)
def strut_slack_step(path_length_m, slack0_m, target_m, gain, stiffness_N_per_m, slider_force_N,
                     max_force_N, max_step_m):
    """Move one tendon's slack length toward the strut's command and book the work. SI units.

    The muscle strut (Fig. 7B) and the tendon are in series: the tendon's stretch is
    x = L - s, L = sum r_i theta_i its path over K, A, MP, PP and s the slack length the strut's
    length sets (s falls as the strut shortens). With the joints fixed, a change ds of the slack
    length is done by the muscle alone: its work is the tension times its shortening,
    W = (k x+ + f)(-ds) (``strut_work_J``, split into elastic energy stored, E(L - s1) - E(L - s0),
    and the work against the slider, -f ds); the slider dissipates f ds of it (``loss_J``).
    The strut is a muscle of finite strength and speed: its length changes by at most
    ``max_step_m`` per step, and where the tendon's elastic tension would exceed ``max_force_N``
    it yields (the slack length rises to L - F_max / k).
    Returns (s1, strut_work_J, elastic_energy_change_J, loss_J).
    """
    L, s0, k = path_length_m, slack0_m, stiffness_N_per_m
    step = min(max(gain * (target_m - s0), -max_step_m), max_step_m)   # bounded strut speed
    s1 = max(s0 + step, L - max_force_N / k)                          # the strut yields at f_max
    x0 = max(L - s0, 0.0)
    x1 = max(L - s1, 0.0)
    d_el = 0.5 * k * (x1 * x1 - x0 * x0)
    loss = slider_force_N * (s1 - s0)
    return s1, d_el - loss, d_el, loss


def elastic_stiffness_N_per_m(loading_stiffness_N_per_m: float, resilience: float,
                              slider_stiffness_ratio: float = SLIDER_STIFFNESS_RATIO) -> float:
    """The spring constant k_el (N/m) whose loading branch with the slider, k_el (1 + eta), is
    ``loading_stiffness_N_per_m``. The paper defines the tendon's stiffness as k = T_max / dl_max
    (Appendix) -- tension over stretch while the foot is loaded -- and its resilience R from the
    same limb's work loops, so the model's loading branch, not its elastic part alone, is k."""
    return float(loading_stiffness_N_per_m / (1.0 + eta_for_resilience(resilience, slider_stiffness_ratio)))


@njit(cache=True)
def tendon_elastic_force_N(stretch_m, stiffness_N_per_m):
    """Elastic tension k max(dl, 0), N (stretch-only spring). Scalars or arrays."""
    return stiffness_N_per_m * np.maximum(stretch_m, 0.0)


@njit(cache=True)
def slider_force_N(stretch_m, anchor_m, stiffness_N_per_m, eta, slider_stiffness_ratio=SLIDER_STIFFNESS_RATIO):
    """Hysteretic (loss) part of the tension, N, and the slider's new anchor, m: an elasto-
    plastic slider of stiffness ``slider_stiffness_ratio * k`` bounded by eta k dl+.

    Tension adds to the elastic part (positive pulls the tendon shorter). Zero when slack.
    Scalars or arrays.
    """
    x = stretch_m
    kf = slider_stiffness_ratio * stiffness_N_per_m
    bound = eta * stiffness_N_per_m * np.maximum(x, 0.0)
    trial = kf * (x - anchor_m)
    force = np.minimum(np.maximum(trial, -bound), bound)
    return force, x - force / kf


@njit(cache=True)
def tendon_elastic_energy_J(stretch_m, stiffness_N_per_m):
    """Elastic energy 1/2 k max(dl, 0)^2, J. Scalars or arrays."""
    s = np.maximum(stretch_m, 0.0)
    return 0.5 * stiffness_N_per_m * s * s


def midstance_tension_N(ground_force_N: float, ankle_to_tip_m: float, ankle_radius_m: float) -> float:
    """Torque balance at the ankle at mid-stance: T r_A = F dx_AT (Appendix)."""
    return ground_force_N * ankle_to_tip_m / ankle_radius_m
