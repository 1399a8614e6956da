"""Granular penetration force law (Li, Hsieh & Goldman 2012, Eqn 1) with a resistive-force-
theory horizontal component. Pure, vectorized functions; SI units throughout.

Vertical (the paper's law):
    F_z = alpha * |z| * A_proj   while the element moves deeper (penetration),
    F_z = 0                      while it is extracted,
with alpha the vertical stress per unit depth (N/m^3), |z| the depth below the free surface (m)
and A_proj = A * |n_z| the element's area projected into the horizontal plane (m^2).

Horizontal (needed to run; Li, Zhang & Goldman 2013, Science, resistive force theory): the
RFT horizontal stress per unit depth |alpha_x(beta, gamma)| * zeta. beta is the element's attack
angle and gamma its direction of motion, both in the vertical plane that contains the element's
horizontal velocity.

Calibration of RFT's scale zeta (N/m^3), as Li, Zhang & Goldman 2013 calibrate it per medium: on
the plate test itself. The generic coefficients are stresses on a plate element normalized by
that medium's stress on a horizontal plate pushed straight down, so the medium constant is the
plate test's alpha divided by the generic alpha_z(0, pi/2): ``zeta = alpha / alpha_z(0, pi/2)``
(``rft_zeta_N_per_m3``; alpha_z(0, pi/2) = 1.000 with the generic coefficients, so zeta = alpha
and the RFT bed's plate test returns the configured alpha, any alpha). The coefficients were
measured as the whole force on a small plate of finite thickness (like the paper's plates)
divided by its face area, so a plate element's coefficient already contains that plate's edges
and side walls; RFT sums stresses over an intruder's leading surface only (the faces that move
into the grains). A side wall of a plate pushed straight down slides in its own plane: it is no
leading surface, and giving it the coefficient of a thin plate moving edgewise,
alpha_z(pi/2, pi/2) = 0.128 (mostly that thin plate's own leading edge, here the bottom face,
already counted), adds about 0.128 * side area / bottom area to the plate's alpha (+7.6% for plate
A1, +9.5% for A2, +29% for a 1 x 1 x 0.6 cm plate). ``validation.plate`` therefore models a
plate by its bottom face, and the simulation's elements are thin plates, not faces of solids.

Numerics: rate-independent, as the paper measured ("insensitive to speed below 0.5 m/s").
A law that switches with the sign of the velocity is a Coulomb-like force; evaluated
explicitly it chatters (the effective damping F/v_reg of any velocity ramp fast enough for
the 0.01 m/s plate test is ~1e3 times too stiff for a 0.5 ms step). Both components are
therefore written as *elasto-plastic* yield laws, the standard treatment of dry friction:
* vertical: each element remembers the deepest depth it reached since it last entered the
  bed (``frontier_m``, the bottom of its hole). At the frontier the force is the full Eqn 1;
  it falls linearly to 0 as the element rises ``ELASTIC_DEPTH_M`` (0.5 mm) above it, and
  stays 0 higher up (extraction). Penetrating past the frontier pushes it down (yield).
  A re-entering element thus feels no vertical force in its own hole (the paper: grains
  take longer than a 45 ms stance to refill it) until it reaches fresh grains, and a foot
  at rest holds its load without creep. Memory is cleared when the element leaves the bed.
* horizontal: a frictional anchor per element; the force is a spring toward the anchor of
  stiffness F_max / ``ELASTIC_SLIP_M`` capped at F_max = |alpha_x| zeta |z| A, the anchor
  sliding when the cap is reached (plastic flow). Direction from the anchor, magnitude from RFT.
"""
from __future__ import annotations

import numpy as np

# Generic RFT coefficients (Li, Zhang & Goldman 2013, Table S2), dimensionless.
RFT_COEFFS = {"A00": 0.206, "A10": 0.169, "B01": 0.358, "B11": 0.212, "B_11": 0.055,
              "C01": 0.253, "C11": -0.124, "C_11": 0.007, "D10": 0.088}
ALPHA_GLASS_BEADS_N_PER_M3 = 3.5e5   # loosely packed 0.27 mm glass beads (paper)
ELASTIC_DEPTH_M = 5e-4               # vertical unloading length, m
ELASTIC_SLIP_M = 5e-4                # horizontal elastic slip before yield, m


def rft_alpha_z(beta, gamma):
    """Dimensionless RFT vertical stress coefficient (force up; positive resists downward motion)."""
    c = RFT_COEFFS
    return (c["A00"] + c["A10"] * np.cos(2 * beta) + c["B01"] * np.sin(gamma)
            + c["B11"] * np.sin(2 * beta + gamma) + c["B_11"] * np.sin(-2 * beta + gamma))


def rft_alpha_x(beta, gamma):
    """Dimensionless RFT horizontal stress coefficient; the force along the horizontal motion
    direction is ``-rft_alpha_x * zeta * |z| * A`` (resistive for a plate moving sideways)."""
    c = RFT_COEFFS
    return (c["C01"] * np.cos(gamma) + c["C11"] * np.cos(2 * beta + gamma)
            + c["C_11"] * np.cos(-2 * beta + gamma) + c["D10"] * np.sin(2 * beta))


def rft_zeta_N_per_m3(alpha_N_per_m3):
    """RFT medium scale zeta (N/m^3) calibrated on the plate test: the measured vertical stress
    per depth of a horizontal plate pushed straight down (``alpha_N_per_m3``, Eqn 1's alpha)
    divided by the generic coefficient of that motion, alpha_z(0, pi/2) (beta = 0, gamma = pi/2)."""
    return alpha_N_per_m3 / rft_alpha_z(0.0, np.pi / 2)


def attack_and_intrusion_angles(normal, vel_m_per_s):
    """RFT angles (rad) of flat elements. Returns (beta, gamma, e_r): beta is the plate's
    angle above horizontal in the vertical plane along e_r (leading edge up > 0), gamma the
    direction of motion in that plane (+pi/2 straight down, 0 along e_r), e_r (n,2) the
    horizontal unit vector of that plane (the horizontal velocity, else the normal's
    horizontal part, else +x)."""
    nrm = np.asarray(normal, float)
    vel = np.asarray(vel_m_per_s, float)
    vh = vel[:, :2]
    speed_h = np.hypot(vh[:, 0], vh[:, 1])
    nh = nrm[:, :2]
    nh_norm = np.hypot(nh[:, 0], nh[:, 1])
    e_r = np.where((speed_h > 1e-9)[:, None], vh / np.maximum(speed_h, 1e-300)[:, None],
                   np.where((nh_norm > 1e-9)[:, None], nh / np.maximum(nh_norm, 1e-300)[:, None],
                            np.array([1.0, 0.0])))
    v_r = np.einsum("ij,ij->i", vh, e_r)
    n_r = np.einsum("ij,ij->i", nh, e_r)
    t_r, t_up = nrm[:, 2], -n_r          # tangent in the (r, up) plane
    flip = t_r < 0
    beta = np.arctan2(np.where(flip, -t_up, t_up), np.where(flip, -t_r, t_r))
    gamma = np.arctan2(-vel[:, 2], v_r)
    return beta, gamma, e_r


GRANULAR_MODELS = ("paper", "rft")


def granular_forces(pos_m, normal, vel_m_per_s, area_m2, alpha_N_per_m3, frontier_m, anchor_m,
                    *, surface_z_m: float = 0.0, bed_x_range_m=(-np.inf, np.inf), horizontal: bool = True,
                    elastic_depth_m: float = ELASTIC_DEPTH_M, elastic_slip_m: float = ELASTIC_SLIP_M,
                    model: str = "paper", coef_z=None):
    """Forces of the granular bed on ``n`` flat elements (elasto-plastic form of Eqn 1 + RFT).

    pos_m (n,3) element centres (m); normal (n,3) unit plate normals; vel_m_per_s (n,3);
    area_m2 (n,) full plate areas (m^2); frontier_m (n,) deepest depth since entering the
    bed (m, 0 = none); anchor_m (n,2) horizontal anchor points (m; NaN = none). The bed
    spans ``bed_x_range_m`` along x (m; the whole track by default): elsewhere there are no grains.
    Returns (force_N (n,3), new_frontier_m (n,), new_anchor_m (n,2), new_coef_z (n,)). Pure:
    inputs unchanged.

    ``model="rft"`` (resistive force theory, Li, Zhang & Goldman 2013, vertical component too):
    while an element penetrates (yields at its frontier) its vertical stress per unit depth is
    ``max(alpha_z(beta, gamma), 0) * zeta`` on its full area (zeta = ``rft_zeta_N_per_m3(alpha)``,
    so a horizontal plate pushed straight down feels Eqn 1 exactly), instead of Eqn 1's ``alpha``
    on the projected area;
    the coefficient is remembered (``coef_z``, (n,), 0 = none) and used unchanged while the element
    unloads, so the force stays continuous when the motion reverses. Extraction is 0 in both models
    (the paper measured none; RFT's resistance to upward motion is not used). The paper model keeps
    no coefficient: its ``coef_z`` is all zeros.
    """
    if model not in GRANULAR_MODELS:
        raise ValueError(f"model has value {model!r}; allowed: {GRANULAR_MODELS}")
    pos = np.asarray(pos_m, float)
    nrm = np.asarray(normal, float)
    area = np.asarray(area_m2, float)
    depth = surface_z_m - pos[:, 2]
    sub = (depth > 0.0) & (pos[:, 0] >= bed_x_range_m[0]) & (pos[:, 0] <= bed_x_range_m[1])
    depth_pos = np.where(sub, depth, 0.0)
    old_front = np.asarray(frontier_m, float)
    front = np.where(sub, np.maximum(old_front, depth_pos), 0.0)
    unload = np.clip(1.0 - (front - depth_pos) / elastic_depth_m, 0.0, 1.0)
    force = np.zeros_like(pos)
    zeta = rft_zeta_N_per_m3(alpha_N_per_m3)     # RFT stresses (both models' horizontal, rft vertical)
    if model == "rft":
        beta_v, gamma_v, _ = attack_and_intrusion_angles(nrm, vel_m_per_s)
        prev = np.zeros(len(pos)) if coef_z is None else np.asarray(coef_z, float)
        yielding = sub & (depth_pos >= old_front)
        cz = np.where(yielding, np.maximum(rft_alpha_z(beta_v, gamma_v), 0.0), np.where(sub, prev, 0.0))
        force[:, 2] = zeta * depth_pos * area * cz * unload
    else:
        force[:, 2] = alpha_N_per_m3 * depth_pos * area * np.abs(nrm[:, 2]) * unload
        cz = np.zeros(len(pos))
    anchor = np.array(anchor_m, float, copy=True)
    if horizontal:
        ph = pos[:, :2]
        fresh = sub & np.isnan(anchor[:, 0])
        anchor[fresh] = ph[fresh]
        anchor[~sub] = np.nan
        beta, gamma, _ = attack_and_intrusion_angles(nrm, vel_m_per_s)
        f_max = np.abs(rft_alpha_x(beta, gamma)) * zeta * depth_pos * area
        slip = np.where(sub[:, None], ph - anchor, 0.0)
        slip_len = np.hypot(slip[:, 0], slip[:, 1])
        k = f_max / elastic_slip_m
        f_trial = k * slip_len
        yielded = f_trial > f_max
        # plastic flow: move the anchor so the spring sits exactly at the cap
        scale = np.where(yielded, elastic_slip_m / np.maximum(slip_len, 1e-300), 1.0)
        slip = slip * scale[:, None]
        anchor = np.where(sub[:, None], ph - slip, np.nan)
        force[:, :2] = -k[:, None] * slip
    else:
        anchor[:] = np.nan
    return force, front, anchor, cz

