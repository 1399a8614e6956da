"""The strut-spring foot loaded through one stance on the board (Appendix, "Tendon spring
stiffness"; Results, "Foot kinematics"; Fig. 3, 7B, 9): an experiment whose outcome the model's
mechanics decide.

The paper *inferred* the tendon's load from mid-stance kinematics: a ground reaction force
F_max = 0.3 N in the coronal plane, pointing from the digit tip to the hip, the digit tip
dx_AT = 1.4 cm ahead of the ankle, torque balance at the ankle T_max r_A = F_max dx_AT, so
T_max = 3.4 N and, with k = 4.4e3 N/m, a stretch of 0.78 mm. Here that load is *applied* to the
model's hind limb and the stretch, tension, joint angles and energies are measured; dx_AT at
the peak is an outcome, not an input.

Rig (SI units), on ``LizardSim(terrain="solid")`` stepped with its own ``substep``:
* Posture: the right hind limb at the paper's solid mid-stance: lowest pelvis height 3.0 cm
  (Table 2), the 40 deg hip-to-tip sprawl, "the hind foot engaged the solid surface only with the
  digit tips" (Results), the tip dx_AT = 1.4 cm ahead of the ankle (Appendix), hip protraction 0
  and toes straight; hip adduction, knee and ankle are solved for (scipy least squares). The
  model's single leg plane cannot also put the knee at Table 2's 1.8 cm: it comes out at
  2.3 cm (``knee_height_m``, within the paper's 1.8 +- 0.5 cm).
* The strut is held at the slack length for which the tendon is just taut in that posture (the
  paper: dl = 0 at touchdown, straight foot). Every joint but the right ankle, MP and PP is
  clamped (prescribed, huge armature). There is no ankle servo: the foot is held by the tendon
  (and its passive flexion springs) alone.
* The board: "the long toes pivoted over the stationary digit tips" -- the tip is held by a
  nearly hard connect constraint to a mocap site at its touchdown point, and the foot's capsules
  touch the board. Gravity is off (the limb is clamped; the foot weighs 1.4e-3 N).
* Load: the limb keeps its orientation and joint angles but translates freely (its bodies made
  nearly massless, a light damping on the translation), and a force -F*(t) e pushes it toward
  the tip, e the coronal tip-to-hip direction: in equilibrium the board pushes the foot with
  F* e and no fore-aft part (the paper's mid-stance force lies in the coronal plane), F* =
  F_max sin(pi t / T_stance) over one stance T_stance = duty factor / stride frequency (Table 2,
  solid: 61 ms), then F* = 0 for as long.
* Measured each substep: tendon stretch and tension (elastic + slider), the board's force,
  joint angles, dx_AT, the worst joint-limit violation. E_storage = the tendon's work on loading
  (1/2 k dl_max^2 for the paper's k = T_max / dl_max), E_return its work on unloading (the
  slider decides it), both also relative to E_touchdown = 1/2 m v^2 + m g h_CoM (Table 2 solid
  means, Table 1 mass).
"""
from __future__ import annotations

import math

import mujoco
import numpy as np
from scipy.optimize import least_squares

from terrainrun.common import GRAVITY_M_PER_S2, new_figure, save_figure
from terrainrun.model import constants as C
from terrainrun.model.morphology import Morphology
from terrainrun.reference import load_li2012
from terrainrun.sim import LizardSim

_REF = load_li2012()
_TEN = _REF["tendon_model"]
_T2 = _REF["gait_table2"]
CLAMP_ARMATURE_KG_M2 = 1e3
FREE_JOINTS = ("ankle", "mp", "pp")
F_MAX_N = float(_TEN["midstance_ground_reaction_force_N"])
DX_AT_M = float(_TEN["midstance_ankle_to_digit_tip_horizontal_cm"]) * 1e-2   # paper, for comparison
PELVIS_HEIGHT_M = float(_T2["lowest_com_height_cm"][0][0]) * 1e-2     # solid mid-stance, 3.0 cm
KNEE_HEIGHT_M = float(_T2["lowest_knee_height_cm"][0][0]) * 1e-2      # solid mid-stance, 1.8 cm (compared)
STANCE_S = float(_T2["duty_factor"][0][0]) / float(_T2["stride_frequency_Hz"][0][0])
FORCE_FILTER_S = 0.001          # low-pass of the recorded board force (constraint forces are impulsive)
RIG_BODY_MASS_KG = 1e-6        # trunk and limb bodies of the rig: the load is quasi-static
LIMB_DAMPING_NS_PER_M = 0.02    # on the limb's translation: settles in ~1 ms on the foot's ~30 N/m
PIN_SITE = "stance_pin"


def e_touchdown_J(mass_kg: float) -> float:
    """CoM mechanical energy at touchdown, 1/2 m v^2 + m g h (Table 2 solid means), J."""
    v = float(_T2["mean_forward_speed_m_per_s"][0][0])
    h = float(_T2["mean_com_height_cm"][0][0]) * 1e-2
    return 0.5 * mass_kg * v * v + mass_kg * GRAVITY_M_PER_S2 * h


def _add_tip_pin(spec) -> None:
    """The board's hold on the stationary right digit tip: a connect constraint to a site on a
    mocap body (placed at the tip's touchdown point before the stance). Nearly hard: MuJoCo's
    soft constraints scale with the effective mass, and the toe's is ~1e-5 kg."""
    body = spec.worldbody.add_body()
    body.name = PIN_SITE + "_body"
    body.mocap = True
    site = body.add_site()
    site.name = PIN_SITE
    eq = spec.add_equality()
    eq.type = mujoco.mjtEq.mjEQ_CONNECT
    eq.objtype = mujoco.mjtObj.mjOBJ_SITE
    eq.name1, eq.name2 = C.marker_site("T", "R"), PIN_SITE
    eq.solref = [2 * spec.option.timestep, 1.0]
    eq.solimp = [0.99, 0.999, 0.001, 0.5, 2.0]


class StanceFootRig:
    """The clamped right hind limb with its digit tip on the board (see module docstring)."""

    _POSTURE_JOINTS = ("hip_add", "knee", "ankle")   # hip protraction 0: femur across the body

    def __init__(self, morphology: Morphology | None = None, pelvis_height_m: float = PELVIS_HEIGHT_M,
                 dx_at_m: float = DX_AT_M, timestep_s: float = 5e-4):
        self.sim = sim = LizardSim(morphology, terrain="solid", timestep_s=timestep_s,
                                   model_edit=_add_tip_pin)
        m = self.model = sim.model
        self.data = sim.data
        m.opt.gravity[:] = 0.0
        m.actuator_gainprm[:] = 0.0     # clamped joints need no servo; the ankle has none
        m.actuator_biasprm[:] = 0.0
        sim.actuators["kv"] = 0.0
        self.foot_geoms = [m.geom(g).id for g in C.hind_foot_geoms("R")]
        for g in range(m.ngeom):        # only the right hind foot touches the board
            if m.geom_bodyid[g] != 0 and g not in self.foot_geoms:
                m.geom_contype[g] = 0
        self.foot_bodies = sorted({int(m.geom_bodyid[g]) for g in self.foot_geoms})
        self.pin_mocap = int(m.body_mocapid[m.site_bodyid[m.site(PIN_SITE).id]])
        free = [m.joint(C.joint(j, "R")).id for j in FREE_JOINTS]
        free_dofs = {int(m.jnt_dofadr[j]) for j in free}
        free_q = {int(m.jnt_qposadr[j]) for j in free}
        self.free_q = {j: int(m.jnt_qposadr[m.joint(C.joint(j, "R")).id]) for j in FREE_JOINTS}
        free_dofs |= {0, 1, 2}          # the root's translation carries the load
        free_q |= {0, 1, 2}
        self.clamp_dofs = np.array([i for i in range(m.nv) if i not in free_dofs])
        self.clamp_q = np.array([i for i in range(m.nq) if i not in free_q])
        m.dof_armature[self.clamp_dofs] = CLAMP_ARMATURE_KG_M2
        m.dof_damping[0:3] = LIMB_DAMPING_NS_PER_M
        for b in range(1, m.nbody):
            if b not in self.foot_bodies:
                m.body_mass[b] = RIG_BODY_MASS_KG
        self.trunk = sim.trunk_id
        self.site = {n: m.site(C.marker_site(n)).id for n in ("H", "K", "A", "MP", "PP", "T")}
        self.hinges = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
        self.q0, self.posture_residual = self._solve_posture(pelvis_height_m, dx_at_m)
        d = self.data
        d.qpos[:] = self.q0
        mujoco.mj_kinematics(m, d)
        self.knee_height_m = float(d.site_xpos[self.site["K"], 2])

    # ---------------------------------------------------------------- posture
    def _pose(self, x, pelvis_m: float) -> np.ndarray:
        m = self.model
        q = m.qpos0.copy()
        q[2] = pelvis_m          # the hip joint lies in the trunk frame's horizontal plane
        for name, value in zip(self._POSTURE_JOINTS, x):
            q[m.jnt_qposadr[m.joint(C.joint(name, "R")).id]] = value
        return q

    def _solve_posture(self, pelvis_m: float, dx_at_m: float):
        """Hip adduction, knee and ankle (hip protraction 0, toes straight) within their ranges
        that put the digit tip on the board ``dx_at_m`` ahead of the ankle with the hip-to-tip line
        at the sprawl angle (least squares, 1 cm weighted as 1 rad). Returns (qpos, worst residual
        in m or rad); the knee height is an outcome (``knee_height_m``)."""
        m, d = self.model, self.data
        sprawl = self.sim.morphology.sprawl_angle_rad
        ids = [m.joint(C.joint(n, "R")).id for n in self._POSTURE_JOINTS]
        lo, hi = m.jnt_range[ids, 0], m.jnt_range[ids, 1]
        tip_r = float(m.geom_size[self.foot_geoms[-1]][0])

        def residual(x):
            d.qpos[:] = self._pose(x, pelvis_m)
            mujoco.mj_kinematics(m, d)
            p = d.site_xpos
            return [(p[self.site["T"], 2] - tip_r) * 100.0,
                    (p[self.site["T"], 0] - p[self.site["A"], 0] - dx_at_m) * 100.0,
                    self._sprawl_rad() - sprawl]

        fit = least_squares(residual, x0=0.5 * (lo + hi), bounds=(lo, hi), xtol=1e-12, ftol=1e-12)
        return self._pose(fit.x, pelvis_m), float(np.max(np.abs(fit.fun)))

    def _sprawl_rad(self) -> float:
        """Hip-to-digit-tip angle below the horizontal in the posterior view (Table 2), rad."""
        ht = self.data.site_xpos[self.site["T"]] - self.data.site_xpos[self.site["H"]]
        return float(math.atan2(-ht[2], abs(ht[1])))

    def load_direction(self) -> np.ndarray:
        """Unit vector from the digit tip toward the hip in the coronal (y-z) plane: the direction
        of the paper's mid-stance ground reaction force (Appendix), at the current posture."""
        e = self.data.site_xpos[self.site["H"]] - self.data.site_xpos[self.site["T"]]
        e[0] = 0.0
        return e / np.linalg.norm(e)

    # ---------------------------------------------------------------- measurements
    def board_force_N(self) -> np.ndarray:
        """Force of the board on the foot (pinned tip and capsule contacts), world frame, N."""
        mujoco.mj_rnePostConstraint(self.model, self.data)
        return self.data.cfrc_ext[self.foot_bodies, 3:].sum(axis=0)

    def limit_violation_rad(self) -> float:
        """Largest distance of any hinge outside its range, rad (0 inside)."""
        m, q = self.model, self.data.qpos
        worst = 0.0
        for j in self.hinges:
            lo, hi = m.jnt_range[j]
            v = q[m.jnt_qposadr[j]]
            worst = max(worst, lo - v, v - hi)
        return float(worst)

    def _row(self, t: float, f_star: float, f_vec: np.ndarray, e: np.ndarray) -> dict:
        sim, d, p = self.sim, self.data, self.data.site_xpos
        x = float(sim.tendon_stretch_m()[0])
        return {"t_s": t, "F_target_N": f_star, "F_N": float(f_vec @ e), "F_x_N": float(f_vec[0]),
                "tendon_stretch_m": max(x, 0.0),
                "tendon_tension_N": float(sim.tendon_tension_N()[0]),
                "ankle_rad": d.qpos[self.free_q["ankle"]], "mp_rad": d.qpos[self.free_q["mp"]],
                "pp_rad": d.qpos[self.free_q["pp"]],
                "dx_at_m": p[self.site["T"], 0] - p[self.site["A"], 0],
                "limit_violation_rad": self.limit_violation_rad()}

    # ---------------------------------------------------------------- the stance
    def run(self, f_max_N: float = F_MAX_N, stance_s: float = STANCE_S) -> dict:
        """One stance: the board's force follows F* e, F* = F_max sin(pi t / T) for t <= T, then
        0 for T more. Returns the time series (arrays, SI)."""
        sim, m, d = self.sim, self.model, self.data
        q0 = self.q0
        sim.reset_state(q0, np.zeros(m.nv))   # the strut holds the slack length of this posture
        d.mocap_pos[self.pin_mocap] = d.site_xpos[self.site["T"]]
        e = self.load_direction()
        dt = float(sim.params[0]["timestep_s"])
        gain = 1.0 - math.exp(-dt / FORCE_FILTER_S)
        f_vec = np.zeros(3)
        rows = []
        for k in range(int(math.ceil(2.0 * stance_s / dt))):
            t = k * dt
            f_star = f_max_N * math.sin(math.pi * t / stance_s) if t <= stance_s else 0.0
            d.qpos[self.clamp_q] = q0[self.clamp_q]
            d.qvel[self.clamp_dofs] = 0.0
            d.xfrc_applied[self.trunk, :3] = -f_star * e
            sim.substep()
            f_vec += gain * (self.board_force_N() - f_vec)
            rows.append(self._row(t, f_star, f_vec, e))
        return {k: np.array([r[k] for r in rows]) for k in rows[0]}


def _branch_work_J(tension_N, stretch_m, i_peak: int) -> tuple[float, float]:
    """(work done on the tendon while it lengthens to the peak, work it returns after), J."""
    w_in = float(np.trapezoid(tension_N[:i_peak + 1], stretch_m[:i_peak + 1]))
    w_out = float(-np.trapezoid(tension_N[i_peak:], stretch_m[i_peak:]))
    return w_in, w_out


def run_stance_foot(morphology: Morphology | None = None, f_max_N: float = F_MAX_N,
                    stance_s: float = STANCE_S, timestep_s: float = 5e-4) -> dict:
    """Load the foot through one stance; the measured stretch, tension, angles and energies."""
    rig = StanceFootRig(morphology, timestep_s=timestep_s)
    s = rig.run(f_max_N, stance_s)
    i = int(np.argmax(s["tendon_stretch_m"]))
    x_max = float(s["tendon_stretch_m"][i])
    e_storage, e_return = _branch_work_J(s["tendon_tension_N"], s["tendon_stretch_m"], i)
    e_td = e_touchdown_J(rig.sim.morphology.mass_kg)
    a0 = float(s["ankle_rad"][0])
    return {
        "tendon_stretch_max_m": x_max,
        "tendon_tension_max_N": float(s["tendon_tension_N"].max()),
        "E_storage_J": e_storage, "E_return_J": e_return,
        "E_touchdown_J": e_td,
        "E_storage_fraction_of_E_touchdown": e_storage / e_td,
        "E_return_fraction_of_E_storage": e_return / e_storage if e_storage > 0 else float("nan"),
        "mp_angle_max_rad": float(s["mp_rad"].max()), "pp_angle_max_rad": float(s["pp_rad"].max()),
        "ankle_dorsiflexion_max_rad": float(s["ankle_rad"].max() - a0),
        "max_limit_violation_rad": float(max(s["limit_violation_rad"].max(), 0.0)),
        "ground_force_max_N": float(s["F_N"].max()),
        "fore_aft_force_max_abs_N": float(np.abs(s["F_x_N"]).max()),
        "dx_at_at_peak_m": float(s["dx_at_m"][i]), "dx_at_paper_m": DX_AT_M,
        "posture_residual": rig.posture_residual,
        "knee_height_m": rig.knee_height_m, "knee_height_paper_m": KNEE_HEIGHT_M,
        "f_max_N": f_max_N, "stance_s": stance_s,
        "series": {"stance": s},
    }


def plot_stance_foot(result: dict, path) -> None:
    fig, (ax, ax2) = new_figure(2)
    s = result["series"]["stance"]
    ax.plot(s["t_s"] * 1e3, s["F_target_N"], "k--", label="F* (applied)")
    ax.plot(s["t_s"] * 1e3, s["F_N"], label="board force along tip-hip")
    ax.plot(s["t_s"] * 1e3, s["tendon_tension_N"] / 10, label="tendon tension / 10")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("force (N)")
    ax.legend(fontsize=7)
    ax2.plot(s["tendon_stretch_m"] * 1e3, s["tendon_tension_N"])
    ax2.plot(0.78, 3.4, "ro", label="paper (0.78 mm, 3.4 N)")
    ax2.set_xlabel("tendon stretch (mm)")
    ax2.set_ylabel("tension (N)")
    ax2.legend(fontsize=7)
    save_figure(fig, path)
