"""Granular penetration force law (Li, Hsieh & Goldman 2012, Eqn 1) with a resistive-force-
theory horizontal component; SI units throughout. The law is written once, as compiled (numba)
functions on one element's named record (``physics.state.ELEMENT``): the simulation's substep
(``kernels.granular_substep``) and the Python rigs (``granular_forces``) run the same code.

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
from numba import njit

from terrainrun.physics import state as S

# Generic RFT coefficients (Li, Zhang & Goldman 2013, Table S2), dimensionless.
RFT_COEFFS = {"A00": 0.206, "A10": 0.169, "B01": 0.358, "B11": 0.212, "B_11": 0.055,
              "C01": 0.253, "C11": -0.124, "C_11": 0.007, "D10": 0.088}
RFT_NAMES = ("A00", "A10", "B01", "B11", "B_11", "C01", "C11", "C_11", "D10")   # order of ``coeffs``
ALPHA_GLASS_BEADS_N_PER_M3 = 3.5e5   # loosely packed 0.27 mm glass beads (paper)
ELASTIC_DEPTH_M = 5e-4               # vertical unloading length, m
ELASTIC_SLIP_M = 5e-4                # horizontal elastic slip before yield, m
GRANULAR_MODELS = ("paper", "rft")   # granular_model: Eqn 1 vertical, or RFT alpha_z vertical


def rft_coefficients() -> np.ndarray:
    """``RFT_COEFFS`` (read now) as the compiled laws' ``coeffs`` array, in ``RFT_NAMES`` order."""
    return np.array([RFT_COEFFS[k] for k in RFT_NAMES], dtype=np.float64)


# the generic medium's coefficients, the constants the simulation's compiled step is built with
RFT_GENERIC = rft_coefficients()


@njit(cache=True)
def _alpha_z_cs(c2b, s2b, cg, sg, coeffs):
    """alpha_z from cos 2beta, sin 2beta, cos gamma, sin gamma (the law's form: no trigonometry)."""
    c = coeffs
    return (c[0] + c[1] * c2b + c[2] * sg
            + c[3] * (s2b * cg + c2b * sg) + c[4] * (sg * c2b - s2b * cg))


@njit(cache=True)
def _alpha_x_cs(c2b, s2b, cg, sg, coeffs):
    """alpha_x from cos 2beta, sin 2beta, cos gamma, sin gamma (the law's form: no trigonometry)."""
    c = coeffs
    return (c[5] * cg + c[6] * (c2b * cg - s2b * sg)
            + c[7] * (c2b * cg + s2b * sg) + c[8] * s2b)


@njit(cache=True)
def rft_alpha_z(beta, gamma, coeffs):
    """Dimensionless RFT vertical stress coefficient (force up; positive resists downward motion):
    A00 + A10 cos 2b + B01 sin g + B11 sin(2b + g) + B-11 sin(-2b + g) for attack angle b and
    intrusion angle g (rad). ``coeffs``: the medium's coefficients (``rft_coefficients()``)."""
    cb, sb = np.cos(beta), np.sin(beta)
    return _alpha_z_cs(cb * cb - sb * sb, 2.0 * sb * cb, np.cos(gamma), np.sin(gamma), coeffs)


@njit(cache=True)
def rft_alpha_x(beta, gamma, coeffs):
    """Dimensionless RFT horizontal stress coefficient C01 cos g + C11 cos(2b + g) + C-11 cos(-2b + g)
    + D10 sin 2b; the force along the horizontal motion direction is ``-rft_alpha_x * zeta * |z| * A``
    (resistive for a plate moving sideways)."""
    cb, sb = np.cos(beta), np.sin(beta)
    return _alpha_x_cs(cb * cb - sb * sb, 2.0 * sb * cb, np.cos(gamma), np.sin(gamma), coeffs)


@njit(cache=True)
def rft_zeta_N_per_m3(alpha_N_per_m3, coeffs):
    """RFT medium scale zeta (N/m^3) calibrated on the plate test: the measured vertical stress
    per depth of a horizontal plate pushed straight down (``alpha_N_per_m3``, Eqn 1's alpha)
    divided by the generic coefficient of that motion, alpha_z(0, pi/2) (beta = 0, gamma = pi/2:
    cos 2beta = 1, sin 2beta = 0, cos gamma = 0, sin gamma = 1)."""
    return alpha_N_per_m3 / _alpha_z_cs(1.0, 0.0, 0.0, 1.0, coeffs)


@njit(cache=True)
def _rft_plane(normal, vel_m_per_s):
    """The element's tangent (t_r, t_up) and velocity (v_r, v_up) in the vertical plane of RFT,
    along e_r: the horizontal velocity, else the normal's horizontal part, else +x; t_r >= 0."""
    vx, vy = vel_m_per_s[0], vel_m_per_s[1]
    nx, ny = normal[0], normal[1]
    speed_h = np.sqrt(vx * vx + vy * vy)
    if speed_h > 1e-9:
        ex, ey = vx / speed_h, vy / speed_h
    else:
        nh = np.sqrt(nx * nx + ny * ny)
        ex, ey = (nx / nh, ny / nh) if nh > 1e-9 else (1.0, 0.0)
    t_r, t_up = normal[2], -(nx * ex + ny * ey)
    if t_r < 0.0:
        t_r, t_up = -t_r, -t_up
    return t_r, t_up, vx * ex + vy * ey, -vel_m_per_s[2]


@njit(cache=True)
def attack_and_intrusion_angles(normal, vel_m_per_s):
    """RFT angles (rad) of one flat element (``normal``, ``vel_m_per_s``: 3-vectors). Returns
    (beta, gamma): beta is the plate's angle above horizontal in the vertical plane along e_r
    (leading edge up > 0), gamma the direction of motion in that plane (+pi/2 straight down, 0
    along e_r), e_r the horizontal unit vector of that plane (the horizontal velocity, else the
    normal's horizontal part, else +x)."""
    t_r, t_up, v_r, v_up = _rft_plane(normal, vel_m_per_s)
    return np.arctan2(t_up, t_r), np.arctan2(v_up, v_r)


@njit(cache=True)
def _unit(x, y):
    """(cos, sin) of atan2(y, x), without trigonometry unless (x, y) = 0."""
    r = np.sqrt(x * x + y * y)
    if r > 0.0:
        return x / r, y / r
    a = np.arctan2(y, x)
    return np.cos(a), np.sin(a)


@njit(cache=True)
def _rft_cosines(normal, vel_m_per_s):
    """(cos 2beta, sin 2beta, cos gamma, sin gamma) of ``attack_and_intrusion_angles``' angles."""
    t_r, t_up, v_r, v_up = _rft_plane(normal, vel_m_per_s)
    cb, sb = _unit(t_r, t_up)
    cg, sg = _unit(v_r, v_up)
    return cb * cb - sb * sb, 2.0 * sb * cb, cg, sg


@njit(cache=True)
def _yield_force(e, depth, p, zeta, coeffs):
    """The elasto-plastic law on element record ``e`` at ``depth`` (m, > 0, inside the bed), from
    its world state (``world_pos_m``, ``world_vel_m_per_s``, ``world_normal``); updates its memory
    (``frontier_m``, ``coef_z``, ``anchor_m``) and returns the force (N). ``p``: the PHYSICS record."""
    horizontal, rft_vertical = p.granular_horizontal, p.granular_model == 1
    yielding = depth >= e.frontier_m
    front = max(e.frontier_m, depth)
    e.frontier_m = front
    unload = min(max(1.0 - (front - depth) / ELASTIC_DEPTH_M, 0.0), 1.0)
    c2b = s2b = cg = sg = 0.0
    if horizontal or (rft_vertical and yielding):
        c2b, s2b, cg, sg = _rft_cosines(e.world_normal, e.world_vel_m_per_s)
    area = e.area_m2
    if rft_vertical:
        if yielding:
            e.coef_z = max(_alpha_z_cs(c2b, s2b, cg, sg, coeffs), 0.0)
        fz = zeta * depth * area * e.coef_z * unload
    else:
        e.coef_z = 0.0
        fz = p.alpha * depth * area * abs(e.world_normal[2]) * unload
    fx = fy = 0.0
    a = e.anchor_m
    if horizontal:
        px, py = e.world_pos_m[0], e.world_pos_m[1]
        if np.isnan(a[0]):
            a[0], a[1] = px, py
        f_max = abs(_alpha_x_cs(c2b, s2b, cg, sg, coeffs)) * zeta * depth * area
        sx, sy = px - a[0], py - a[1]
        slip_len = np.sqrt(sx * sx + sy * sy)
        k = f_max / ELASTIC_SLIP_M
        if k * slip_len > f_max:          # the anchor slides: plastic flow at the cap
            scale = ELASTIC_SLIP_M / max(slip_len, 1e-300)
            sx *= scale
            sy *= scale
        a[0], a[1] = px - sx, py - sy
        fx, fy = -k * sx, -k * sy
    else:
        a[0] = a[1] = np.nan
    return fx, fy, fz


@njit(cache=True)
def element_bed_force(e, p, zeta, coeffs):
    """Bed force (N) on element record ``e`` from its world state, into ``e.force_N``; its memory
    is updated, and cleared where it is out of the bed (above the surface ``p.surface_z_m`` or
    outside ``p.bed_x_min_m <= x <= p.bed_x_max_m``). ``zeta``: ``rft_zeta_N_per_m3(p.alpha, coeffs)``."""
    depth = p.surface_z_m - e.world_pos_m[2]
    f = e.force_N
    if depth > 0.0 and p.bed_x_min_m <= e.world_pos_m[0] <= p.bed_x_max_m:
        f[0], f[1], f[2] = _yield_force(e, depth, p, zeta, coeffs)
    else:                               # out of the bed: its memory is cleared
        e.frontier_m = 0.0
        e.coef_z = 0.0
        e.anchor_m[0] = e.anchor_m[1] = np.nan
        f[0] = f[1] = f[2] = 0.0


@njit(cache=True)
def bed_forces(el, prm, coeffs):
    """``element_bed_force`` on every element of the ELEMENT array ``el``; ``prm``: (1,) PHYSICS."""
    p = prm[0]
    zeta = rft_zeta_N_per_m3(p.alpha, coeffs)
    for i in range(el.shape[0]):
        element_bed_force(el[i], p, zeta, coeffs)


def granular_forces(pos_m, normal, vel_m_per_s, area_m2, alpha_N_per_m3, frontier_m, anchor_m,
                    *, surface_z_m: float = 0.0, bed_x_range_m=(-np.inf, np.inf), horizontal: bool = True,
                    model: str = "paper", coef_z=None):
    """Forces of the granular bed on ``n`` flat elements (elasto-plastic form of Eqn 1 + RFT):
    ``bed_forces`` on arrays, with the coefficients of ``RFT_COEFFS`` as they are now.

    pos_m (n,3) element centres (m); normal (n,3) unit plate normals; vel_m_per_s (n,3);
    area_m2 (n,) full plate areas (m^2); frontier_m (n,) deepest depth since entering the
    bed (m, 0 = none); anchor_m (n,2) horizontal anchor points (m; NaN = none). The bed
    spans ``bed_x_range_m`` along x (m; the whole track by default): elsewhere there are no grains.
    Returns (force_N (n,3), new_frontier_m (n,), new_anchor_m (n,2), new_coef_z (n,)). Pure:
    inputs unchanged.

    ``model="rft"`` (resistive force theory, Li, Zhang & Goldman 2013, vertical component too):
    while an element penetrates (yields at its frontier) its vertical stress per unit depth is
    ``max(alpha_z(beta, gamma), 0) * zeta`` on its full area (zeta = ``rft_zeta_N_per_m3(alpha, coeffs)``,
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
    el = np.zeros(len(pos), dtype=S.ELEMENT)
    el["world_pos_m"], el["world_normal"], el["world_vel_m_per_s"] = pos, normal, vel_m_per_s
    el["area_m2"], el["frontier_m"], el["anchor_m"] = area_m2, frontier_m, anchor_m
    el["coef_z"] = 0.0 if coef_z is None else coef_z
    prm = np.zeros(1, dtype=S.PHYSICS)
    prm[0]["alpha"], prm[0]["surface_z_m"] = alpha_N_per_m3, surface_z_m
    prm[0]["bed_x_min_m"], prm[0]["bed_x_max_m"] = bed_x_range_m
    prm[0]["granular_horizontal"], prm[0]["granular_model"] = horizontal, GRANULAR_MODELS.index(model)
    bed_forces(el, prm, rft_coefficients())
    return el["force_N"].copy(), el["frontier_m"].copy(), el["anchor_m"].copy(), el["coef_z"].copy()
