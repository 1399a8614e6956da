"""The zebra-tailed lizard running environment (solid or granular terrain)."""
from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from terrainrun.config import ConfigError, short_repr
from terrainrun.envs import cpg
from terrainrun.envs import rewards as R
from terrainrun.envs import step_kernels as SK
from terrainrun.envs import step_state as SS
from terrainrun.envs.task import (  # noqa: F401  (the task's names, importable from here too)
    COURSES,
    ENV_SCHEMA,
    HANDSET_GAIT,
    MIN_CONTROL_STEPS_PER_CYCLE,
    READ_ONLY_ON,
    RESET_OPTIONS,
    SWING_LOAD_THRESHOLD_BW,
    TaskConfig,
    check_control_rate,
    check_joint_settings,
    load_gait_checked,
    morphology_checked,
)
from terrainrun.model import constants as C
from terrainrun.model.morphology import Morphology, sample_morphology
from terrainrun.model.terrains import MultiTerrainCourse, terrain_from_kwargs
from terrainrun.sim import LizardSim, standing_qpos


def _short(value, n: int = 120) -> str:
    return short_repr(value, n)


class LizardEnv(gym.Env, EzPickle):
    r"""
    ## Description
    An 11 g zebra-tailed lizard (*Callisaurus draconoides*; Li, Hsieh & Goldman 2012, J. Exp.
    Biol.) built from Table 1 of the paper runs on a rigid high-traction board (``terrain="solid"``)
    or on a 12 cm bed of loosely packed glass beads (``terrain="granular"``), or on a track that
    changes from one to the other at x = ``transition_distance_m`` (``terrain="transition"``,
    ``transition_order="solid_to_granular"`` or ``"granular_to_solid"``; the lizard starts at x = 0;
    both surfaces at z = 0, the bed's force law acts only past the boundary). The hind limbs carry
    the paper's strut-spring foot: an elastic tendon (k = 4.4e3 N/m, stretch only, resilience 0.44)
    whose stretch is sum_i r_i dtheta_i over the knee, ankle, MP and PP joints. On granular terrain
    the paper's penetration law F_z = alpha |z| A (penetration only) with a resistive-force-theory
    horizontal component acts every physics substep on every foot and body element below the surface.
    ``terrain="multi"`` draws the course at every reset: solid, granular, ``solid_to_granular`` or
    ``granular_to_solid`` (probabilities ``course_weights``, equal by default), a transition's
    boundary uniformly in ``transition_distance_range_m``; the observation does not say which
    (``info["course"]`` and ``info["transition_distance_m"]`` do, for analysis).
    ``granular_model="rft"`` replaces Eqn 1's vertical stress by resistive force theory's
    alpha_z(beta, gamma) (plate tilt and direction of motion; see ``physics.granular``).

    ## Action space
    ``Box(-1, 1, (15,))`` for ``action_mode="cpg_residual"`` (default), ``Box(-1, 1, (14,))`` for
    ``"direct"``. Out-of-range actions are clipped to [-1, 1]; NaN or infinite actions raise, and
    so does an action of another shape (no flattening of (3, 5) or (15, 1)) or one that is not
    real numbers (strings, booleans, complex, objects): ``ValueError`` naming the shape or dtype.

    | index | actuator (position servo, target angle) | joint range (rad) |
    |-------|------------------------------------------|-------------------|
    | 0-3   | right hind: hip adduction, hip flexion (protraction), knee extension (servo targets); | see   |
    |       | muscle strut (the ankle angle at which the foot tendon becomes taut)  | ``model.builder.JOINT_RANGE`` |
    | 4-7   | left hind, same order | |
    | 8-10  | right fore: shoulder adduction, shoulder flexion, elbow | |
    | 11-13 | left fore, same order | |
    | 14    | (cpg_residual only) oscillator frequency: f = cpg_frequency_Hz * (1 + cpg_frequency_range * a) | |

    ``direct``: target = centre + a * half-range of each joint. ``cpg_residual``: target =
    diagonal-gait oscillator reference (``envs.cpg``) + residual_scale * a * half-range, clipped to
    the joint range. The reference is ``cpg_gait``: ``"handset"`` (a hand-set shape; it barely
    moves the model), ``"solid"`` / ``"granular"`` (presets found by ``terrainrun gait-search``, an
    open-loop CMA-ES search on that terrain: one Fourier harmonic per joint in the stance-warped
    phase, with their own stride frequency and duty factor) or a gait mapping.
    The default is the registered task's prior, ``"animal_lifted_refined"`` (the paper's gait by
    inverse kinematics, ``envs.animal_gait``) with ``residual_scale`` 0.75 and a frequency action of
    +-50%. ``cpg_frequency_Hz`` / ``cpg_duty_factor`` default to the gait's (7.5 Hz, 0.45 for handset).
    Servo gains and torque limits are scaled to an 11 g animal (max hip torque
    0.02 N m). In stance the ankle is held by the lower-leg muscle, the paper's strut in series
    with the foot tendon (Fig. 7B): the ankle command sets the tendon's slack length r_A * angle
    (the tendon is just taut at that ankle angle with straight toes); the strut follows with a
    10 ms time constant, at most 0.1 m/s, and yields above 10 N (``model.builder``), so the ground
    load passes through the tendon and the strut's work is muscle work. A weak ankle servo toward
    the same angle, and servos holding the toes straight, act only while that foot carried no
    load at the previous step (swing); servo targets stay 0.1 rad inside each joint's range.

    ## Observation space
    ``Box(-inf, inf, (67,), float64)`` (with ``actuation="muscle"``, v6: ``(91,)``, the 24 muscle
    activations in the model's actuator order appended at 67-90):

    | index | observation | unit |
    |-------|-------------|------|
    | 0 | trunk height (z of the trunk frame) | m |
    | 1-4 | trunk orientation quaternion (w, x, y, z) | - |
    | 5-22 | hinge angles: per hind limb (R, L) hip_add, hip_flex, knee, ankle, mp, pp; | rad |
    |      | per fore limb shoulder_add, shoulder_flex, elbow | |
    | 23-25 | trunk linear velocity (world frame) | m/s |
    | 26-28 | trunk angular velocity (trunk frame) | rad/s |
    | 29-46 | hinge angular velocities (order of 5-22) | rad/s |
    | 47-48 | foot tendon stretch R, L (0 when slack) | m |
    | 49-50 | vertical ground force on the hind foot R, L / body weight | - |
    | 51-52 | depth of the lowest hind-foot element R, L below the surface (negative above) | m |
    | 53-54 | sin, cos of the oscillator phase | - |
    | 55-62 | horizontal ground force on the hind R, hind L, fore R, fore L foot: forward and | - |
    |       | leftward components along the trunk's heading (its yaw), each / body weight | |
    | 63-64 | vertical ground force on the fore foot R, L / body weight | - |
    | 65-66 | depth of the lowest fore-foot element R, L below the surface (negative above) | m |

    The ground force on a foot is the bed's force on its elements plus the rigid contacts' normal
    and friction forces on its geoms (``info["foot_force_vector_N"]``, (4, 3), world frame); 49-50
    keep the hind feet's earlier measure, the bed's vertical force plus the vertical part of the
    contacts' normal forces, which differs from the whole vertical force only by friction on
    tilted contacts. The animal feels its ground through its feet (the only terrain signal in the
    observation): a foot inside the sand that meets the board's edge is pushed backward.

    ## Rewards
    ``reward = reward_forward + reward_work + reward_lateral + reward_action + reward_alive + reward_fall
    + reward_upright + reward_heading + reward_imitation``
    (each term is in ``info``; their sum equals the reward exactly):
    * ``reward_forward``: ``f = forward_reward_weight * v_x / 1.1 m/s`` (modes ``"efficiency"``,
      ``"additive"``, ``"forward"``) or ``forward_reward_weight * (1 - |v_x - v_t| / v_t)``
      (``"target_speed"``); v_x is the whole-body CoM forward speed over the control step.
    * ``reward_work`` with P the muscle cost per second of all actuators and struts: the metabolic
      power P+/0.25 + |P-|/1.2 (``muscle_cost="metabolic"``, default; Margaria 1968) or the positive
      mechanical power P+ (``"positive_work"``), or the force-aware metabolic power (``"force_aware"``,
      v6): Margaria's plus every actuator's activation-maintenance heat h_AM m a^0.6 (Umberger et al.
      2003, ``physics.muscle_heat``; a servo at a = |tau| / tau_max, a strut at tension / strength),
      and c = P / (m g 1.1 m/s) its cost of transport;
      ``work_baseline_cot`` defaults to 4.5, the minimum metabolic cost of transport of an 11 g
      animal (Taylor et al. 1982):
      ``"efficiency"`` (default, speed per unit work with a baseline): ``f / (1 + c / work_baseline_cot) - f``
      (``f * (1 + c / work_baseline_cot) - f`` when f < 0), so the reward is ``f / (1 + c / c0)``:
      0 when standing still, >= 0 when moving forward, always better with less work;
      ``"additive"``: ``-work_cost_weight * c``; 0 in ``"forward"`` and ``"target_speed"``.
    * ``reward_lateral``: ``-lateral_cost_weight * (v_y / 1.1 m/s)^2`` (run straight).
    * ``reward_action``: ``-action_cost_weight * |a|^2``; ``reward_alive``: ``alive_reward`` (default 0);
      ``reward_fall``: ``-fall_penalty`` on the step the lizard flips (default 10);
      ``reward_upright``: ``-upright_cost_weight * (1 - cos(trunk tilt))`` (default 1);
      ``reward_heading``: ``-heading_cost_weight * (1 - cos(yaw))``, yaw the angle between the
      trunk's forward axis, projected on the ground, and +x (default 0; keeps the path straight,
      which the v_y cost alone does not: a turned lizard runs straight along its new heading).
    * ``reward_imitation`` (optional, default 0; no registered id or shipped agent uses it): DeepMimic's
      end-effector reward on the prior's markers, ``imitation_weight * exp(-sum_e |p_e - p^_e|^2 /
      (10 imitation_length_scale_m^2))`` over the knees, ankles, MP joints and digit tips of the hind
      limbs and the fore feet, in the trunk frame, against the oscillator prior posed on the same
      model at the same phase (``envs.imitation``): for a lizard whose kinematics follow the prior.

    ## Episode end
    Terminates when the trunk flips (trunk z-axis' vertical component < ``flip_cos_threshold``,
    ``info["flipped"]``) or the simulation becomes unstable (non-finite control, state,
    observation or reward, a MuJoCo bad-qpos/qvel/qacc warning, or a joint faster than
    ``max_joint_speed_rad_per_s``; ``info["sim_unstable"]`` True and ``info["unstable_cause"]``
    saying which, None on other steps; reward 0 and the observation is then the last finite one).
    A terminated episode is over: ``step()`` after it raises ``gymnasium.error.ResetNeeded`` (naming
    why it terminated) until ``reset()``, as ``step()`` before the first ``reset()`` does; without
    it the lizard would go on from its flipped or diverged state and be charged the fall penalty
    again. SB3's and Gymnasium's vector envs reset a terminated env themselves, so training is
    unaffected. Truncation is the ``TimeLimit`` wrapper's, which the env does not see: after a
    truncation the env itself may be stepped on (``max_episode_steps=None`` runs without one).
    Registered ids truncate after 1000 steps (5 s at 200 Hz).

    ## Starting state
    The reference pose (straight feet, knees at 90 deg) with the lowest foot point 0.5 mm above the
    surface, joint angles perturbed by U(-reset_noise_scale, reset_noise_scale) rad, forward speed
    ``init_forward_speed_m_per_s`` (+-10% noise), a uniformly random oscillator phase; with
    ``randomize_morphology`` a new individual is drawn from Table 1 (mean +- sd, clipped at
    ``morphology_clip_sd`` <= 3 sd, any two dimensions correlated by
    ``morphology_size_correlation``, default 0.8: one shared size factor; a draw with the trunk not
    shorter than the SVL is drawn again, so reset never raises) each reset;
    ``morphology_sd_scale`` > 1 (default 1: Table 1) widens the spread before the clip, a training
    curriculum that draws the extreme individuals within the clip more often.
    ``reset(options=...)``: LizardEnv takes no options (``RESET_OPTIONS`` is empty); any key
    raises ``ValueError``. ``step()`` before the first ``reset()`` (or after ``close()``, or after a
    step that returned ``terminated=True``) raises ``gymnasium.error.ResetNeeded``.

    ## Info
    Per control step: CoM position and velocity, muscle work (positive, negative, per actuator, J),
    the metabolic energy (``metabolic_energy_J``, Margaria's), each actuator's activation-maintenance
    heat (``activation_heat_per_actuator_J``, summed in ``activation_heat_J``) and the force-aware
    energy (``metabolic_energy_force_aware_J``, their sum; J),
    tendon stretch (m), elastic energy (J) and work (elastic and hysteretic loss, J), work of the
    granular bed (total and per hind foot) and of rigid contacts (J), CoM kinetic and potential
    energy and total mechanical energy (J), hind-foot vertical force (N), the ground-force vector
    on each foot (``foot_force_vector_N``: hind R, hind L, fore R, fore L; N, world frame), the
    reward terms.

    ## Arguments
    ``gym.make("terrainrun/LizardGranular-v5", alpha=3.5e5, ...)`` or ``LizardEnv(**keywords)``, or
    ``LizardEnv(task=TaskConfig(...))`` (``envs.task``: the keywords grouped in frozen dataclasses,
    each field named as its keyword). The defaults are the registered task: ``LizardEnv()`` is
    ``terrainrun/LizardSolid-v5``, and each registered id sets only its terrain's keywords. Every
    keyword is listed in ``ENV_SCHEMA`` with its allowed values: numbers are finite and in a physical
    range (e.g. ``cpg_frequency_Hz`` in (0, 30] Hz, ``init_forward_speed_m_per_s`` in [0, 5] m/s).
    ``morphology`` must be a zebra-tailed lizard (``Morphology``'s animal ranges, e.g. mass
    2.75-27.2 g) unless it sets ``allow_unphysical=True`` (``{"hind_foot_area_m2": 1e-3,
    "allow_unphysical": True}``); a body MuJoCo cannot compile is a ``ConfigError``. Headless
    rendering: set ``MUJOCO_GL=egl`` (or ``osmesa``) and ``render_mode="rgb_array"``.
    Keywords each in range are also checked together (``check_joint_settings``): in
    ``cpg_residual`` mode the control rate ``1 / (timestep_s * frame_skip)`` must give the
    oscillator at its fastest, ``cpg_frequency_Hz * (1 + cpg_frequency_range)``, at least
    ``MIN_CONTROL_STEPS_PER_CYCLE`` (5) control steps per cycle (the registered ids have 17), and a
    fixed ``morphology`` cannot be combined with ``randomize_morphology=True``. Every error is a
    ``ConfigError`` of one line naming the key, its value (at most 200 characters of it) and what
    is allowed.

    ``env.unwrapped.model`` / ``.data`` are the current ``mujoco.MjModel`` / ``MjData``, as in
    Gymnasium's MuJoCo envs (``env.unwrapped.sim`` holds the rest of the simulation state).
    Pickling / ``copy.deepcopy`` (EzPickle) rebuild the env from its keywords: allowed before
    ``reset()``, after a terminated episode and after ``close()``; mid-episode it raises
    ``TypeError`` rather than return a copy that silently lost the state.

    ## Version history
    * v6 (``terrainrun/Lizard*-v6``; ``actuation="muscle"``, ``muscle_cost="force_aware"`` over v5's
      keywords): muscles. Hip adduction and flexion, knee, shoulder adduction and flexion and elbow
      are each driven by a pair of MuJoCo muscle actuators (one toward each end of the range) with
      activation dynamics (7 ms rising, 12 ms falling, Marsh & Bennett 1986) and force-length-
      velocity curves (zero force at 16 optimal fibre lengths per second, Johnston & Gleeson 1984),
      whose excitations a stretch reflex sets at every substep from the joint's target (v5's servo
      gains times ``reflex_gain``, default 1): the action still sets the targets, as in v5, but
      force now needs activation and falls with shortening speed (``model.muscles``). The ankle
      strut and the swing servos of ankle and toes are v5's. The observation appends the 24
      activations (``data.act``, indices 67-90). The cost is force-aware: Margaria's work plus each
      actuator's activation-maintenance heat (``physics.muscle_heat``,
      ``info["activation_heat_J"]``, ``info["metabolic_energy_force_aware_J"]``). v5 stays
      registered (its agents are shipped) and is still what ``LizardEnv()``'s defaults are;
      ``actuation`` and ``muscle_cost`` switch each change alone (the ablation of docs/training.md).
    * v5: the observation gains the ground-force vectors of all four feet (horizontal components
      of each foot and the fore feet's vertical force, indices 55-64) and the fore feet's depth
      (65-66); indices 0-54 are v4's. v4's policy sensed only the hind feet's vertical force, so
      a foot inside the sand that met the board's vertical face at the sand-to-board edge (a
      backward push) went unfelt. Dynamics, action space and reward unchanged.
    * v4: ``randomize_morphology`` draws individuals whose Table 1 dimensions share one size
      factor (``morphology_size_correlation``, default 0.8; ``model.morphology.SIZE_CORRELATION``);
      v3 drew each dimension independently (``morphology_size_correlation=0`` reproduces its
      draws), which made short-bodied animals on long legs that the v3 agents could not keep
      upright. The default (mean) animal, observation, action space and reward are unchanged.
    * v0-v3 (the foot, the prior, the reward and the prior's swing): CHANGELOG.md.
    """


    metadata = {"render_modes": ["rgb_array", "depth_array"], "render_fps": 50}

    def __init__(self, task: TaskConfig | None = None, **kwargs):
        if task is not None and kwargs:
            raise ConfigError(f"LizardEnv: keys {sorted(kwargs)[:5]} given with task=TaskConfig(...); allowed:"
                              " either a task or keywords (task.kwargs() gives the keywords)")
        if task is not None and not isinstance(task, TaskConfig):
            raise ConfigError(f"LizardEnv: key 'task' has value {_short(task)}; allowed: a TaskConfig or None")
        if task is not None:
            task.check()
        self.task = task if task is not None else TaskConfig.from_kwargs(**kwargs)
        EzPickle.__init__(self, task=self.task)      # a copy is rebuilt from the same task
        t = self.task
        self.frame_skip = int(t.control.frame_skip)
        self.dt = t.control.timestep_s * self.frame_skip
        self._gait = load_gait_checked(t.prior.cpg_gait)
        gait = self._gait or {"frequency_Hz": HANDSET_GAIT[0], "duty_factor": HANDSET_GAIT[1]}
        gait_f, gait_df = gait["frequency_Hz"], gait["duty_factor"]
        self._frequency_Hz = float(gait_f if t.prior.cpg_frequency_Hz is None else t.prior.cpg_frequency_Hz)
        self._duty_factor = float(gait_df if t.prior.cpg_duty_factor is None else t.prior.cpg_duty_factor)
        self._reward_scales = t.reward.scales.by_term()
        self._reward_functions = R.term_functions(self._reward_scales)
        self._flip_cos = t.control.flip_cos_threshold
        self.base_morphology = morphology_checked(t.body.morphology)
        # the episode's ground (model.terrains): fixed by the keywords, or (terrain="multi") drawn
        # by the course at each reset; the model built before the first reset is the board's
        tr = t.terrain
        ground = terrain_from_kwargs(tr.terrain, **{k: getattr(tr, k) for k in READ_ONLY_ON})
        self._course_draw = ground if isinstance(ground, MultiTerrainCourse) else None
        self.ground = ground.first if self._course_draw is not None else ground
        self.substep_hook = None    # optional callable(env) run after every physics substep (recording)
        self.time_s = 0.0
        self._renderer = None
        self._needs_reset = True    # no episode yet: step() raises ResetNeeded, pickling is allowed
        self._terminated_by = None  # why the last episode terminated (step() then raises ResetNeeded)
        self._build_checked(self.base_morphology)
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / self.dt)))
        n_action = len(C.COMMANDS) + (1 if t.prior.action_mode == "cpg_residual" else 0)
        self.action_space = spaces.Box(-1.0, 1.0, (n_action,), np.float32)
        n_obs = SS.obs_size(self.sim.model.na)
        self.observation_space = spaces.Box(-np.inf, np.inf, (n_obs,), np.float64)
        self._last_obs = np.zeros(n_obs)

    @property
    def terrain(self) -> str:
        """The task's terrain ("solid", "granular", "transition" or "multi")."""
        return self.task.terrain.terrain

    @property
    def render_mode(self) -> str | None:
        return self.task.render.render_mode

    # ------------------------------------------------------------------ model
    @property
    def course(self) -> str:
        """The episode's course: "solid", "granular" or the transition's order (``info["course"]``)."""
        return self.ground.course

    @property
    def transition_distance_m(self) -> float | None:
        """The episode's transition boundary along the track, m (None off a transition)."""
        return getattr(self.ground, "distance_m", None)

    def _build_checked(self, morph: Morphology) -> None:
        try:
            self._build(morph)
        except ConfigError:
            raise
        except ValueError as err:   # MuJoCo refusing the model (e.g. an allow_unphysical body)
            detail = " ".join(str(err).split())
            raise ConfigError(f"LizardEnv: key 'morphology' has value {morph!r}, which gives a model MuJoCo"
                              f" cannot simulate: {detail}; allowed: a body MuJoCo can compile (within the"
                              " animal ranges of Morphology unless allow_unphysical)") from err

    def _build(self, morph: Morphology) -> None:
        tr = self.task.terrain
        self.sim = LizardSim(morph, self.ground, self.task.control.timestep_s, alpha=tr.alpha,
                             granular_horizontal=tr.granular_horizontal, granular_model=tr.granular_model,
                             actuation=self.task.body.actuation, reflex_gain=self.task.body.reflex_gain)
        self.morphology = morph
        names = list(C.COMMANDS)
        self._reference_gait = (cpg.ReferenceGait(names) if self._gait is None else cpg.FourierGait(names, self._gait))
        phase = self.phase if hasattr(self, "_arrays") else 0.0
        self._arrays = SS.build_arrays(self.task, self.sim, self._reference_gait, self._frequency_Hz,
                                       self._duty_factor, SWING_LOAD_THRESHOLD_BW)
        self.phase = phase
        self._init_qpos = standing_qpos(self.sim)
        self._reader = SS.OutputReader(self._arrays)
        self._mass_kg = float(self._arrays.step[0]["mass_kg"])
        st = self._arrays.step[0]
        self._hinge_qpos, self._hinge_dof = st["hinge_qpos"].copy(), st["hinge_dof"].copy()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    @property
    def phase(self) -> float:
        """The oscillator's phase, rad."""
        return float(self._arrays.step[0]["phase_rad"])

    @phase.setter
    def phase(self, value: float) -> None:
        self._arrays.step[0]["phase_rad"] = value

    @property
    def cpg_frequency_Hz(self) -> float:
        """The oscillator's frequency at zero frequency action (the keyword, or the gait's), Hz."""
        return float(self._arrays.step[0]["cpg_frequency_Hz"])

    @cpg_frequency_Hz.setter
    def cpg_frequency_Hz(self, value: float) -> None:
        self._arrays.step[0]["cpg_frequency_Hz"] = value

    @property
    def cpg_duty_factor(self) -> float:
        """The prior's duty factor (the keyword, or the gait's)."""
        return float(self._arrays.step[0]["cpg_duty_factor"])

    @property
    def model(self) -> mujoco.MjModel:
        """The current ``mujoco.MjModel`` (Gymnasium MuJoCo envs' ``env.unwrapped.model``); with
        ``randomize_morphology`` each reset builds a new one."""
        return self.sim.model

    @property
    def data(self) -> mujoco.MjData:
        """The current ``mujoco.MjData`` (Gymnasium MuJoCo envs' ``env.unwrapped.data``)."""
        return self.sim.data

    @property
    def weight_N(self) -> float:
        """The current individual's body weight, N."""
        return float(self._arrays.step[0]["weight_N"])

    # ------------------------------------------------------------------ pickling
    def __getstate__(self):
        """EzPickle: a pickle or deepcopy holds the constructor keywords and rebuilds a fresh env
        (which must be reset). Mid-episode that would silently lose the MuJoCo state, the tendon,
        strut and bed states, the oscillator phase and the time, so it raises instead."""
        if not self._needs_reset:
            raise TypeError(
                "LizardEnv: cannot pickle or deep-copy an env in the middle of an episode (after"
                " reset()): a copy is rebuilt from the constructor keywords and would lose the"
                " simulation state (qpos/qvel, tendon, strut and bed states, oscillator phase, time);"
                " allowed: pickle or copy the env before reset() or after close(), or build another"
                " with gymnasium.make(env.spec) and reset it with the same seed")
        return EzPickle.__getstate__(self)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        _check_reset_options(options)
        super().reset(seed=seed)
        body = self.task.body
        if self._course_draw is not None:
            self.ground = self._course_draw.draw(self.np_random)
        if body.randomize_morphology:
            self._build(sample_morphology(self.np_random, body.morphology_clip_sd, body.morphology_size_correlation,
                                          body.morphology_sd_scale))
        elif self._course_draw is not None:
            self._build(self.base_morphology)
        self._reset_state()
        if self.task.reward.scales.imitation_weight != 0.0:    # this individual's and this duty factor's reference
            SS.set_imitation_reference(self._arrays, self.sim.model, self._reference_gait, self.cpg_duty_factor)
        self.time_s = 0.0
        self.sim.finish_step()
        sim = self.sim
        SK.observe_reset(self._arrays, sim.mj, sim.elements, sim.tendons, sim.params, *self._contacts())
        obs = self._get_obs()
        self._last_obs = obs
        self._needs_reset = False
        self._terminated_by = None
        return obs, self._base_info()

    def _reset_state(self) -> None:
        """The starting pose and speed with their noise, and a uniformly random oscillator phase."""
        c, m = self.task.control, self.sim.model
        qpos = self._init_qpos.copy()
        noise = c.reset_noise_scale
        qpos[self._hinge_qpos] += self.np_random.uniform(-noise, noise, len(self._hinge_qpos))
        qvel = np.zeros(m.nv)
        qvel[0] = c.init_forward_speed_m_per_s * (1.0 + 0.1 * self.np_random.uniform(-1, 1))
        qvel[self._hinge_dof] += self.np_random.uniform(-noise, noise, len(self._hinge_dof))
        self.sim.reset_state(qpos, qvel)
        self.phase = float(self.np_random.uniform(0.0, 2 * math.pi))

    def _check_action(self, action) -> np.ndarray:
        """The action as a float64 copy of exactly the action space's shape, or a ValueError naming it."""
        shape = self.action_space.shape
        try:
            a = np.asarray(action)
        except (ValueError, TypeError) as err:
            raise ValueError(f"action {_short(action)} is not an array of numbers ({err}); allowed: real"
                             f" numbers of shape {shape}") from err
        if a.dtype.kind not in "fiu":
            raise ValueError(f"action has dtype {a.dtype} ({_short(action)}); allowed: real numbers (a float"
                             f" or integer array of shape {shape}; not strings, booleans, complex or objects)")
        if a.shape != shape:
            raise ValueError(f"action has shape {a.shape}; allowed: exactly {shape}, the action space's shape"
                             " (arrays of other shapes are not flattened)")
        return a.astype(np.float64)

    def step(self, action):
        self._check_episode()
        a, e, sim = self._check_action(action), self._arrays, self.sim
        status = self.physics_step(a) if self.substep_hook is None else self._step_with_hook(a)
        if status == SK.BAD_ACTION:
            bad = np.where(~np.isfinite(a))[0].tolist()
            raise ValueError(f"action contains NaN or infinite values at indices {bad}: {a.tolist()};"
                             " allowed: finite numbers (clipped to [-1, 1]). Check the policy or"
                             " the observation normalization that produced it.")
        self.time_s += self.dt
        if status == SK.BAD_COMMAND:        # e.g. a non-finite oscillator phase: never reaches MuJoCo
            bad = np.where(~np.isfinite(e.cmd["value_rad"]))[0].tolist()
            return self._unstable_step(f"non-finite control (joint targets at command indices {bad},"
                                       f" oscillator phase {self.phase!r})")
        status = SK.finish(a, e, sim.mj, sim.elements, sim.tendons, sim.ledger, sim.params, *self._contacts())
        if status != SK.OK:
            return self._unstable_step(self._unstable_cause(status))
        info = self._step_info()
        reward, reward_info = self._get_rew(info)
        for key in SS.QUANT_NAMES:
            del info[key]
        if not math.isfinite(reward):
            return self._unstable_step(f"non-finite reward {reward!r} ({reward_info})")
        obs = self._get_obs()
        self._last_obs = obs
        flipped = bool(info["flipped"])
        if flipped:
            self._end_episode("the trunk flipped")
        info.update(reward_info)
        return obs, reward, flipped, False, info

    def physics_step(self, action: np.ndarray) -> int:
        """The compiled control step alone (``step_kernels.step_physics``: the command, actuators and
        ``frame_skip`` substeps) for a float64 ``action`` of the action space's shape; no checks,
        observation, reward or info. Returns the kernel's status. ``step`` calls it; ``terrainrun
        bench`` times it against raw ``mj_step`` (the overhead no Python around it can remove)."""
        sim = self.sim
        return SK.step_physics(action, self._arrays, sim.mj, sim.elements, sim.tendons, sim.actuators,
                               sim.ledger, sim.params, sim.v0)

    def _check_episode(self) -> None:
        if not self._needs_reset:
            return
        if self._terminated_by is not None:
            raise gym.error.ResetNeeded(
                f"LizardEnv.step() called after the episode terminated ({self._terminated_by}) without"
                " reset(): call reset() first (terminated=True ends the episode; stepping on would"
                " simulate a fallen or diverged lizard; SB3's and Gymnasium's vector envs reset for you)")
        raise gym.error.ResetNeeded(
            "LizardEnv.step() called before reset(): call reset() first (a new env, an unpickled"
            " or deep-copied one, or one after close() has no episode)")

    def _step_with_hook(self, a: np.ndarray) -> int:
        """The control step substep by substep, ``substep_hook(env)`` after each (the 500 Hz recorder)."""
        e, sim = self._arrays, self.sim
        status = SK.command(a, e)
        if status != SK.OK:
            return status
        SK.actuate(e, sim.mj, sim.actuators, sim.tendons, sim.ledger)
        for _ in range(self.frame_skip):
            sim.substep()
            self.substep_hook(self)
        if np.isfinite(sim.data.qvel).all():
            sim.finish_step()
        return SK.OK

    def _end_episode(self, why: str) -> None:
        """terminated=True: the next step() raises ResetNeeded until reset()."""
        self._needs_reset = True
        self._terminated_by = why

    def _contacts(self):
        """The rigid contacts' geoms and frames (copies), or none off the board."""
        d = self.sim.data
        if self.sim.terrain == "granular" or d.ncon == 0:
            return _NO_CONTACTS
        c = d.contact
        return c.geom.copy(), c.frame.copy()

    def _get_obs(self) -> np.ndarray:
        """The observation the step (or reset) computed (``step_kernels.observe``), a copy."""
        return self._arrays.obs.copy()

    def _get_rew(self, info: dict) -> tuple[float, dict]:
        """(reward, reward_info): the named terms (``envs.rewards``) times their scales, and their sum."""
        terms = R.reward_terms(info, self.task.reward, self._reward_functions, self._reward_scales)
        return sum(terms.values()), terms

    def _base_info(self, *groups: str) -> dict:
        out = self._reader.read("base", *groups)
        out.update(time_s=self.time_s, mass_kg=self._mass_kg, control_dt_s=self.dt, course=self.ground.course,
                   transition_distance_m=getattr(self.ground, "distance_m", None))
        return out

    def _step_info(self) -> dict:
        """The step's info, and the reward's inputs (``quant``), which ``step`` takes out of it."""
        out = self._base_info("info", "quant")
        out.update(sim_unstable=False, unstable_cause=None, flipped=out["up_z"] < self._flip_cos)
        return out

    def _unstable_cause(self, status: int) -> str:
        """Why ``step_kernels.finish`` refused the step, in words."""
        d, st = self.sim.data, self._arrays.step[0]
        if status == SK.BAD_STATE:
            return "non-finite state (qpos/qvel) after the physics step"
        if status == SK.BAD_WARNING:
            new = d.warning.number[st["warning_ids"]] - st["warning_counts"]
            names = [n for n, k in zip(SS.DIVERGENCE_WARNINGS, new) if k]
            return f"MuJoCo warning {', '.join(names)} (MuJoCo reset the state)"
        if status == SK.BAD_JOINT_SPEED:
            j = int(st["fast_dof"])
            name = self.sim.model.joint(int(self.sim.model.dof_jntid[j])).name
            return (f"joint {name!r} at {abs(d.qvel[j]):.4g} rad/s, faster than"
                    f" max_joint_speed_rad_per_s {self.task.control.max_joint_speed_rad_per_s:g}")
        bad = np.where(~np.isfinite(self._arrays.obs))[0].tolist()
        return f"non-finite observation at indices {bad}"

    def _unstable_step(self, cause: str):
        """Terminate the episode: sim_unstable, the cause, reward 0, the last finite observation."""
        sim = self.sim
        SK.base_info(self._arrays, sim.mj, sim.tendons, sim.params)
        info = self._base_info()
        info.update(dict.fromkeys(self._reward_functions, 0.0), sim_unstable=True, unstable_cause=cause, flipped=False)
        self._end_episode(f"the simulation became unstable: {cause}")
        return self._last_obs.copy(), 0.0, True, False, info

    # ------------------------------------------------------------------ rendering
    def render(self):
        """The "side" camera's frame (``width`` x ``height`` pixels): RGB (uint8) or the raw depth
        buffer, through Gymnasium's ``MujocoRenderer``. The clip planes and the model's visual
        scale are the builder's (``model.builder.VIEW_EXTENT_M`` and after), in metres."""
        r = self.task.render
        if r.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer
            self._renderer = MujocoRenderer(self.sim.model, self.sim.data, None, r.width, r.height,
                                            camera_name=r.camera_name)
        elif self._renderer.viewer is not None:
            # MujocoRenderer makes its OpenGL context current only when it is made (or holds
            # several viewers): another env's renderer, or a mujoco.Renderer closed since, would
            # leave this frame drawn in the wrong context (another model's frame, or black)
            self._renderer.viewer.make_context_current()
        return self._renderer.render(r.render_mode)

    def close(self):
        self._needs_reset = True      # the episode is over: step() needs reset(), pickling is allowed
        self._terminated_by = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


_NO_CONTACTS = (np.zeros((0, 2), dtype=np.int32), np.zeros((0, 9)))


def _check_reset_options(options) -> None:
    if options is None:
        return
    if not isinstance(options, dict):
        raise ValueError(f"LizardEnv.reset: options has value {_short(options)} of type"
                         f" {type(options).__name__}; allowed: None or a mapping with keys from"
                         f" {sorted(RESET_OPTIONS)} (LizardEnv takes no reset options)")
    unknown = sorted(map(str, set(options) - RESET_OPTIONS))
    if unknown:
        raise ValueError(f"LizardEnv.reset: unknown option key(s) {_short(unknown)} with value(s)"
                         f" {_short([options[k] for k in options if str(k) in unknown])}; allowed keys:"
                         f" {sorted(RESET_OPTIONS)} (LizardEnv takes no reset options; set env"
                         " keywords in gymnasium.make)")
