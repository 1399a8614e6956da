"""Record a rollout the way the paper filmed the animals: the nine marker sites at 500 Hz, plus
the simulator's ground forces, tendon state and cumulative energy ledger, into one ``.npz``.

File format (all SI; ``N`` samples at ``sample_rate_Hz``):

| key | shape | meaning |
|-----|-------|---------|
| ``t_s`` | (N,) | time since reset, s |
| ``marker_<M>`` | (N, 3) | world position of marker M in N, CoM, P, H, K, A, MP, PP, T (right side), m |
| ``marker_<M>_L`` | (N, 3) | left-side hind-limb markers H, K, A, MP, PP, T, m |
| ``com_m`` / ``com_velocity_m_per_s`` | (N, 3) | whole-body centre of mass and its velocity |
| ``foot_force_N`` | (N, 4) | vertical ground force on hind R, hind L, fore R, fore L feet, N |
| ``hind_foot_depth_m`` | (N, 2) | depth of the lowest hind-foot element below the surface (R, L), m |
| ``hind_foot_segment_force_N`` | (N, 3) | RH foot vertical force on metatarsus (A-MP, heel), phalanx, toe (PP-T), N |
| ``tendon_stretch_m`` / ``tendon_energy_J`` | (N, 2) | foot tendon stretch and elastic energy (R, L) |
| ``joint_angle_rad`` | (N, J) | hinge angles, names in ``joint_names`` |
| ``cum_actuator_positive_J`` / ``cum_actuator_negative_J`` | (N, U) | cumulative work of each ``actuator_names`` |
| ``cum_substrate_J`` | (N, 3) | cumulative work of the granular bed: total, hind R, hind L (<= 0) |
| ``cum_tendon_J`` | (N, 4) | cumulative tendon work: slider loss, elastic, positive R, positive L |
| ``cum_contact_J`` / ``cum_damping_J`` | (N,) | cumulative rigid-contact and joint-damping work |
| ``cpg_phase_rad`` | (N,) | the oscillator prior's phase (wrapped to [0, 2 pi)), rad |
| ``meta_json`` | () | JSON: terrain, mass_kg, morphology, env kwargs, sample rate, resilience, fell |
"""
from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np

from terrainrun.model import constants as C

SAMPLE_RATE_HZ = 500.0            # the paper's 500 frames/s
RIGHT_MARKERS = C.PAPER_MARKERS
LEFT_MARKERS = C.LIMB_MARKERS


class RolloutRecorder:
    """Attach to a LizardEnv (``env.unwrapped``); samples every k-th substep (k = 2 kHz / 500 Hz)."""

    def __init__(self, env, sample_rate_Hz: float = SAMPLE_RATE_HZ):
        self.env = env
        sub_rate = 1.0 / env.task.control.timestep_s
        every = sub_rate / sample_rate_Hz
        if abs(every - round(every)) > 1e-9 or round(every) < 1:
            raise ValueError(f"sample_rate_Hz {sample_rate_Hz!r} must divide the physics rate {sub_rate:g} Hz")
        self.every = int(round(every))
        self.sample_rate_Hz = sample_rate_Hz
        self._count = 0
        self.rows: dict[str, list] = {}
        self._bind()

    def _bind(self):
        sim = self.env.sim
        m = sim.model
        self._site = {f"marker_{mk}": m.site(C.marker_site(mk, "R")).id for mk in RIGHT_MARKERS}
        self._site.update({f"marker_{mk}_L": m.site(C.marker_site(mk, "L")).id for mk in LEFT_MARKERS})
        self._hinges = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
        self.joint_names = [m.joint(j).name for j in self._hinges]
        self._hinge_q = np.array([m.jnt_qposadr[j] for j in self._hinges])
        self.actuator_names = [m.actuator(i).name for i in range(m.nu)] + list(C.STRUTS)
        self._hind_el = [np.where(sim.elements["hind_side"] == s)[0] for s in (0, 1)]
        self._bind_segments()
        self._morph_id = id(sim)

    def _bind_segments(self):
        """Right hind foot segment index (0 metatarsus, 1 phalanx, 2 toe) of each geom and bed
        element; -1 elsewhere."""
        sim, m = self.env.sim, self.env.sim.model
        seg_body = [int(m.geom_bodyid[m.geom(g).id]) for g in C.hind_foot_geoms("R")]
        self._seg_of_geom = np.full(m.ngeom, -1, dtype=int)
        for k, g in enumerate(C.hind_foot_geoms("R")):
            self._seg_of_geom[m.geom(g).id] = k
        self._seg_of_el = np.array([seg_body.index(b) if b in seg_body else -1 for b in sim.elements["body"]],
                                   dtype=int)

    def hind_segment_forces_N(self) -> np.ndarray:
        """Vertical ground force (N) on the right hind foot's metatarsus, phalanx and toe: bed
        elements on granular, rigid contacts on solid, both on the transition track (as
        ``LizardSim.hind_foot_forces_N`` sums them per foot)."""
        sim = self.env.sim
        out = np.zeros(3)
        if sim.params[0]["granular"]:
            for k in range(3):
                out[k] = sim.elements["force_N"][self._seg_of_el == k, 2].sum()
            if sim.terrain == "granular":
                return out
        m, d = sim.model, sim.data
        f6 = np.zeros(6)
        for i in range(d.ncon):
            seg = self._seg_of_geom[d.contact.geom[i]].max()
            if seg >= 0:
                mujoco.mj_contactForce(m, d, i, f6)
                out[seg] += abs(f6[0] * d.contact.frame[i, 2])
        return out

    def start(self):
        self.env.substep_hook = self._on_substep
        self._count = 0
        self.sample()

    def stop(self):
        self.env.substep_hook = None

    def _on_substep(self, env):
        self._count += 1
        if self._count % self.every == 0:
            env.sim.refresh_derived()    # post-step state (no collision detection needed)
            self.sample()

    def sample(self):
        sim = self.env.sim
        d = sim.data
        led = sim.ledger[0]
        row = {"t_s": d.time}
        for key, sid in self._site.items():
            row[key] = d.site_xpos[sid].copy()
        row["com_m"] = d.subtree_com[sim.trunk_id].copy()
        row["com_velocity_m_per_s"] = d.subtree_linvel[sim.trunk_id].copy()
        row["foot_force_N"] = np.concatenate([sim.hind_foot_forces_N(), sim.fore_foot_forces_N()])
        sim.refresh_elements()
        depth = sim.params[0]["surface_z_m"] - sim.elements["world_pos_m"][:, 2]
        row["hind_foot_depth_m"] = np.array([depth[idx].max() for idx in self._hind_el])
        row["hind_foot_segment_force_N"] = self.hind_segment_forces_N()
        stretch = sim.tendon_stretch_m()
        row["tendon_stretch_m"] = np.maximum(stretch, 0.0)
        row["tendon_energy_J"] = sim.tendon_energy_J()
        row["joint_angle_rad"] = d.qpos[self._hinge_q].copy()
        row["cum_actuator_positive_J"] = led["muscle_positive_J"].copy()
        row["cum_actuator_negative_J"] = led["muscle_negative_J"].copy()
        row["cum_substrate_J"] = np.concatenate([[led["substrate_J"]], led["hind_substrate_J"]])
        row["cum_tendon_J"] = np.concatenate([[led["tendon_loss_J"], led["tendon_elastic_J"]],
                                              led["tendon_positive_J"]])
        row["cum_contact_J"] = float(led["contact_J"])
        row["cum_damping_J"] = float(led["damping_J"])
        row["cpg_phase_rad"] = self.env.phase
        for k, v in row.items():
            self.rows.setdefault(k, []).append(v)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.rows.items()}

    def meta(self, **extra) -> dict:
        env = self.env
        return {"terrain": env.terrain, "mass_kg": float(env.sim.model.body_mass.sum()),
                "morphology": env.morphology.to_dict(), "sample_rate_Hz": self.sample_rate_Hz,
                "alpha_N_per_m3": env.task.terrain.alpha, "hind_limb_resilience": env.morphology.hind_limb_resilience,
                "timestep_s": env.task.control.timestep_s, "control_dt_s": env.dt,
                "cpg_duty_factor": env.cpg_duty_factor if env.task.prior.action_mode == "cpg_residual" else None,
                "joint_names": self.joint_names, "actuator_names": self.actuator_names, **extra}


def save_rollout(path: str | Path, arrays: dict, meta: dict) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, meta_json=np.array(json.dumps(meta)), **arrays)
    return path


def load_rollout(path: str | Path) -> tuple[dict, dict]:
    """Return (arrays, meta). Raises ValueError naming a missing key."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"rollout file {str(path)!r} does not exist")
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if k != "meta_json"}
        if "meta_json" not in z.files:
            raise ValueError(f"rollout file {str(path)!r} has no 'meta_json' entry")
        meta = json.loads(str(z["meta_json"]))
    required = ["t_s", "com_m", "com_velocity_m_per_s", "foot_force_N", "tendon_energy_J",
                "cum_actuator_positive_J", "cum_substrate_J", "cum_tendon_J"] + [
        f"marker_{m}" for m in RIGHT_MARKERS]
    for key in required:
        if key not in arrays:
            raise ValueError(f"rollout file {str(path)!r} lacks key {key!r}")
    return arrays, meta


def record_policy(env, policy, seconds: float, seed: int, sample_rate_Hz: float = SAMPLE_RATE_HZ,
                  on_step=None):
    """Run ``policy(obs) -> action`` on ``env`` (a LizardEnv, unwrapped) for ``seconds``;
    return (arrays, meta). Stops early if the lizard falls (meta["fell"] = True).
    ``on_step(reward, info)``, if given, is called after every control step."""
    obs, _ = env.reset(seed=seed)
    rec = RolloutRecorder(env, sample_rate_Hz)
    rec.start()
    fell = unstable = False
    try:
        for _ in range(int(round(seconds / env.dt))):
            obs, reward, term, _, info = env.step(policy(obs))
            if on_step is not None:
                on_step(reward, info)
            if term:
                fell, unstable = bool(info.get("flipped")), bool(info.get("sim_unstable"))
                break
    finally:
        rec.stop()
    return rec.arrays(), rec.meta(fell=fell, sim_unstable=unstable, seed=seed)
