"""The task: every keyword of ``LizardEnv`` as one frozen, typed config, validated once.

``TaskConfig`` groups the keywords by what they set (``terrain``, ``body``, ``prior``,
``reward``, ``control``, ``render``); each field keeps the keyword's name, from
``gymnasium.make(id, alpha=...)`` to the compiled step's record (``envs.step_kernels``), so a
kernel reads ``cfg.cpg_frequency_Hz``. The dataclasses' defaults are the registered task (as the
class defaults of Gymnasium's ``ant_v5``): ``TaskConfig()`` is ``terrainrun/LizardSolid-v5``, and
registration passes only the terrain's keywords. ``TaskConfig.from_kwargs`` checks every keyword
against ``ENV_SCHEMA`` (range, type) and the combinations (``check_joint_settings``) before any
model is built; every error is a ``ConfigError`` naming the key, its value and what is allowed.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from terrainrun.common import is_finite_number
from terrainrun.config import ConfigError, Setting, boolean, check_settings, int_in, number_in, one_of, short_repr
from terrainrun.envs import cpg
from terrainrun.envs.rewards import METABOLIC_BASELINE_COT, MUSCLE_COSTS, REWARD_MODES
from terrainrun.model.morphology import MAX_CLIP_SD, MAX_SD_SCALE, SIZE_CORRELATION, Morphology, MorphologyError
from terrainrun.model.muscles import ACTUATIONS, REFLEX_GAIN
from terrainrun.model.terrains import (  # noqa: F401  (the terrain's names, importable from the task)
    COURSES,
    DEFAULT_TRANSITION_RANGE_M,
    MULTI_COURSE_KEYS,
    READ_ONLY_ON,
    TERRAIN_SCHEMA,
    check_terrain_keys,
)
from terrainrun.physics.granular import ALPHA_GLASS_BEADS_N_PER_M3

# Every numeric keyword is a finite number in a physical range (no inf, NaN or booleans).
_CPG_FREQUENCY_HZ = cpg.FREQUENCY_RANGE_HZ   # stride frequency: (0, 30] Hz; the presets are 7.4-12 Hz
# The control rate 1 / (timestep_s * frame_skip) must give the oscillator at its fastest
# (cpg_frequency_Hz * (1 + cpg_frequency_range), the frequency action at +1) at least this many
# control steps per cycle: the gaits' second harmonic (cos 2 psi, sin 2 psi) needs more than 4
# (Nyquist: twice 2 f), and with 5 a stance or swing of duty 0.45 / 0.55 still spans 2 steps.
# Every registered id has 17 (200 Hz, 7.8 Hz x 1.5). Only in cpg_residual mode: in direct mode
# the oscillator does not drive the joints (its phase does not advance).
MIN_CONTROL_STEPS_PER_CYCLE = 5
HANDSET_GAIT = (7.5, 0.45)          # the hand-set prior's stride frequency (Hz) and duty factor
_WEIGHT = number_in(0, 1000)         # reward weights (dimensionless, per control step)
# A hind foot carrying more than this fraction of body weight is in stance (the gait analysis's
# touchdown threshold): its ankle swing servo is off for the next control step.
SWING_LOAD_THRESHOLD_BW = 0.05

ENV_SCHEMA: dict[str, Setting] = {
    **TERRAIN_SCHEMA,             # terrain, course_weights, transition_distance_range_m, _m, _order
    "alpha": number_in(0, 1e8, "N/m^3 (glass beads: 3.5e5)", lo_open=True),
    "granular_horizontal": boolean(),
    "granular_model": one_of("paper", "rft"),
    "morphology": Setting((Morphology, dict, type(None)), "a Morphology, a mapping of Morphology fields, or None"),
    "randomize_morphology": boolean(),
    "actuation": one_of(*ACTUATIONS),
    "reflex_gain": number_in(0, 100, "x the v5 servo's kp and kv (muscle actuation)", lo_open=True),
    "morphology_clip_sd": number_in(0, MAX_CLIP_SD, "sd of Table 1", lo_open=True),
    "morphology_size_correlation": number_in(0, 1, "(correlation of any two Table 1 dimensions)", hi_open=True),
    "morphology_sd_scale": number_in(0, MAX_SD_SCALE, "times Table 1's sd (spread before the clip)", lo_open=True),
    "timestep_s": number_in(1e-6, 0.002, "s"),
    "frame_skip": int_in(1, 1000, "physics substeps per control step"),
    "action_mode": one_of("cpg_residual", "direct"),
    "cpg_gait": Setting((str, dict), "'animal', 'animal_lifted' (the paper's gait, two swings),"
                        " 'animal_refined', 'animal_lifted_refined', 'handset', 'solid', 'granular',"
                        " 'granular_diagonal' (presets) or a gait mapping",
                        lambda v: isinstance(v, dict) or v in cpg.GAIT_PRESETS),
    "cpg_frequency_Hz": number_in(*_CPG_FREQUENCY_HZ, "Hz", lo_open=True, optional="the gait's"),
    "cpg_frequency_range": number_in(0, 1, hi_open=True),
    "cpg_duty_factor": Setting((int, float, type(None)), "None (the gait's) or a number in (0, 1)",
                               lambda v: v is None or (is_finite_number(v) and 0 < v < 1)),
    "residual_scale": number_in(0, 10, "x each joint's half range", lo_open=True),
    "reward_mode": one_of(*REWARD_MODES),
    "work_baseline_cot": number_in(0, 100, lo_open=True),
    "muscle_cost": one_of(*MUSCLE_COSTS),
    # from 1 um: below it 1 / (10 sigma^2) leaves the floats (a tiny sigma underflows to 0)
    "imitation_length_scale_m": number_in(1e-6, 1, "m (rms marker error at which the term is 1/e of its weight)"),
    "imitation_markers": one_of("all", "hind_foot"),
    "target_speed_m_per_s": number_in(0, 5, "m/s (the animal's top speed is about 5 m/s)", lo_open=True),
    "init_forward_speed_m_per_s": number_in(0, 5, "m/s (the animal's top speed is about 5 m/s)"),
    "reset_noise_scale": number_in(0, 1, "rad (and rad/s)"),
    "flip_cos_threshold": Setting((int, float), "a number in [-1, 1)",
                                  lambda v: is_finite_number(v) and -1 <= v < 1),
    "max_joint_speed_rad_per_s": number_in(0, 1e6, "rad/s", lo_open=True),
    "render_mode": Setting((str, type(None)), "None, 'rgb_array' or 'depth_array'",
                           lambda v: v in (None, "rgb_array", "depth_array")),
    "width": int_in(1, 8192, "pixels"),
    "height": int_in(1, 8192, "pixels"),
    "camera_name": Setting(str, "a camera name of the model ('side')", lambda v: v == "side"),
}
RESET_OPTIONS: frozenset[str] = frozenset()    # reset(options=...) keys LizardEnv understands: none


def check_control_rate(timestep_s: float, frame_skip: int, frequency_Hz: float, frequency_range: float,
                       where: str = "LizardEnv", from_gait: bool = False) -> None:
    """The control rate gives the oscillator at its fastest at least MIN_CONTROL_STEPS_PER_CYCLE
    control steps per cycle, or a ConfigError naming the keys, their values and what is allowed
    (``from_gait``: the frequency is the ``cpg_gait``'s own, not ``cpg_frequency_Hz``)."""
    dt = timestep_s * frame_skip
    fastest = frequency_Hz * (1.0 + frequency_range)
    steps = 1.0 / (dt * fastest)
    if steps < MIN_CONTROL_STEPS_PER_CYCLE:
        max_skip = int(1.0 / (MIN_CONTROL_STEPS_PER_CYCLE * fastest * timestep_s))
        raise ConfigError(
            f"{where}: keys 'timestep_s' {timestep_s:g} s x 'frame_skip' {frame_skip} give a {1.0 / dt:.4g} Hz"
            f" control rate, {steps:.3g} control steps per cycle of the oscillator at its fastest ("
            + (f"the 'cpg_gait' frequency_Hz {frequency_Hz:g}" if from_gait else f"'cpg_frequency_Hz' {frequency_Hz:g}")
            + f" Hz x (1 + 'cpg_frequency_range' {frequency_range:g}) = {fastest:.4g} Hz); allowed:"
            f" at least {MIN_CONTROL_STEPS_PER_CYCLE} steps per cycle (a control rate >="
            f" {MIN_CONTROL_STEPS_PER_CYCLE * fastest:.4g} Hz: "
            + (f"frame_skip <= {max_skip} at this timestep_s" if max_skip >= 1 else "a smaller timestep_s")
            + ", or a lower cpg_frequency_Hz / cpg_frequency_range)")


def check_reflex_gain(actuation: str, reflex_gain: float, where: str) -> None:
    if actuation != "muscle" and reflex_gain != REFLEX_GAIN:
        raise ConfigError(f"{where}: key 'reflex_gain' has value {short_repr(reflex_gain, 80)} with 'actuation'"
                          f" {actuation!r}, which has no reflex (the value would be ignored); allowed: the default"
                          f" {REFLEX_GAIN:g}, or actuation='muscle'")


def check_fixed_morphology(morphology, randomize_morphology, where: str) -> None:
    if morphology is not None and randomize_morphology:
        raise ConfigError(f"{where}: key 'morphology' has value {short_repr(morphology, 80)} with"
                          " 'randomize_morphology' True, which draws a new individual at every reset (the"
                          " morphology would be ignored); allowed: one of them (randomize_morphology=False"
                          " to run this body)")


def check_joint_settings(kwargs: dict, where: str = "LizardEnv") -> None:
    """Settings each in range whose combination is impossible (``kwargs``: the keywords the env is
    built with, e.g. ``task_kwargs(env_id, overrides)``; the rest are the task's defaults, ``TaskConfig``):
    the control rate against the oscillator's fastest frequency (cpg_residual mode), and a fixed
    ``morphology`` with ``randomize_morphology`` (each reset would draw another individual)."""
    kw = {**TaskConfig().kwargs(), **kwargs}
    check_fixed_morphology(kw["morphology"], kw["randomize_morphology"], where)
    check_reflex_gain(kw["actuation"], kw["reflex_gain"], where)
    check_terrain_keys(kw["terrain"], kw, where)
    if kw["action_mode"] == "cpg_residual":
        f = kw["cpg_frequency_Hz"]
        if f is None:
            gait = cpg.load_gait(kw["cpg_gait"])
            f = HANDSET_GAIT[0] if gait is None else gait["frequency_Hz"]
        check_control_rate(kw["timestep_s"], kw["frame_skip"], f, kw["cpg_frequency_range"], where,
                           from_gait=kw["cpg_frequency_Hz"] is None)


# ---------------------------------------------------------------------------------------------
# the config: one dataclass per part of the task, each field a keyword of LizardEnv
@dataclass(frozen=True)
class TerrainConfig:
    """The ground: ``terrain`` "solid" (the board), "granular" (the bed), "transition" (the board
    then the bed at x = ``transition_distance_m``, or the reverse) or "multi" (each reset draws a
    course by ``course_weights``; a transition's boundary uniformly in
    ``transition_distance_range_m``); the bed's law: ``alpha`` (N/m^3), ``granular_horizontal``
    (RFT horizontal force), ``granular_model`` ("paper" Eqn 1 or "rft")."""
    terrain: str = "solid"
    course_weights: dict | None = None
    transition_distance_range_m: tuple = DEFAULT_TRANSITION_RANGE_M
    transition_distance_m: float = 0.5
    transition_order: str = "solid_to_granular"
    alpha: float = ALPHA_GLASS_BEADS_N_PER_M3
    granular_horizontal: bool = True
    granular_model: str = "paper"


@dataclass(frozen=True)
class BodyConfig:
    """The individual: a fixed ``morphology`` (None: Table 1's mean animal) or, with
    ``randomize_morphology``, one drawn at every reset (Table 1's spread times
    ``morphology_sd_scale``, clipped at ``morphology_clip_sd`` sd, dimensions correlated by
    ``morphology_size_correlation``); its joints driven by ``actuation`` "servo" (ideal position
    servos, v5) or "muscle" (muscle pairs with activation dynamics and force-velocity limits
    behind a stretch reflex of ``reflex_gain`` x the servo's gains, ``model.muscles``, v6)."""
    morphology: Morphology | dict | None = None
    randomize_morphology: bool = False
    morphology_clip_sd: float = 2.0
    morphology_size_correlation: float = SIZE_CORRELATION
    morphology_sd_scale: float = 1.0
    actuation: str = "servo"
    reflex_gain: float = REFLEX_GAIN


@dataclass(frozen=True)
class PriorConfig:
    """What the action controls: ``action_mode`` "cpg_residual" (the ``cpg_gait`` oscillator's
    targets plus ``residual_scale`` x each joint's half range; a frequency action of
    +-``cpg_frequency_range``) or "direct" (the targets themselves). ``cpg_frequency_Hz`` and
    ``cpg_duty_factor`` None: the gait's own."""
    action_mode: str = "cpg_residual"
    cpg_gait: str | dict = "animal_lifted_refined"
    cpg_frequency_Hz: float | None = None
    cpg_frequency_range: float = 0.5
    cpg_duty_factor: float | None = None
    residual_scale: float = 0.75


@dataclass(frozen=True)
class RewardScales:
    """The weight of each reward term (dimensionless, per control step). The term a scale weights
    is its field's ``term`` (``envs.rewards``: ``reward_<term>``)."""
    forward_reward_weight: float = field(default=1.0, metadata={"term": "forward"})
    work_cost_weight: float = field(default=0.25, metadata={"term": "work"})
    lateral_cost_weight: float = field(default=0.5, metadata={"term": "lateral"})
    action_cost_weight: float = field(default=0.0, metadata={"term": "action"})
    alive_reward: float = field(default=0.0, metadata={"term": "alive"})
    fall_penalty: float = field(default=10.0, metadata={"term": "fall"})
    upright_cost_weight: float = field(default=1.0, metadata={"term": "upright"})
    heading_cost_weight: float = field(default=0.0, metadata={"term": "heading"})
    imitation_weight: float = field(default=0.0, metadata={"term": "imitation"})

    def by_term(self) -> dict[str, float]:
        """{term: scale} in the order the terms are summed."""
        return {f.metadata["term"]: float(getattr(self, f.name)) for f in dataclasses.fields(self)}


# every scale is a keyword: a weight, dimensionless, per control step
ENV_SCHEMA.update({f.name: _WEIGHT for f in dataclasses.fields(RewardScales)})


@dataclass(frozen=True)
class RewardConfig:
    """The reward's form (``reward_mode``), muscle cost (``muscle_cost``), the efficiency
    reward's baseline cost of transport (``work_baseline_cot``), the target speed of
    "target_speed" mode (m/s), the imitation term's length scale (m) and markers ("all", or
    "hind_foot": the hind feet's ankle, MP and digit tip alone, ``envs.imitation.MARKER_SETS``) and
    the terms' ``scales``."""
    reward_mode: str = "efficiency"
    muscle_cost: str = "metabolic"
    work_baseline_cot: float = METABOLIC_BASELINE_COT
    target_speed_m_per_s: float = 1.1
    imitation_length_scale_m: float = 0.005
    imitation_markers: str = "all"
    scales: RewardScales = RewardScales()


@dataclass(frozen=True)
class ControlConfig:
    """Time and episode: physics ``timestep_s``, ``frame_skip`` substeps per control step, the
    start (forward speed, m/s; joint noise, rad and rad/s), and the episode's end (the trunk's
    up-axis cosine below ``flip_cos_threshold``; a joint faster than ``max_joint_speed_rad_per_s``)."""
    timestep_s: float = 5e-4
    frame_skip: int = 10
    init_forward_speed_m_per_s: float = 0.3
    reset_noise_scale: float = 0.02
    flip_cos_threshold: float = 0.3
    max_joint_speed_rad_per_s: float = 5000.0


@dataclass(frozen=True)
class RenderConfig:
    """``render_mode`` None, "rgb_array" or "depth_array"; frame ``width`` x ``height`` pixels."""
    render_mode: str | None = None
    width: int = 480
    height: int = 360
    camera_name: str = "side"


SECTIONS = {"terrain": TerrainConfig, "body": BodyConfig, "prior": PriorConfig, "reward": RewardConfig,
            "control": ControlConfig, "render": RenderConfig}


def _section_keys(cls) -> tuple[str, ...]:
    names = tuple(f.name for f in dataclasses.fields(cls) if f.name != "scales")
    return names + (tuple(f.name for f in dataclasses.fields(RewardScales)) if cls is RewardConfig else ())


SECTION_KEYS = {name: _section_keys(cls) for name, cls in SECTIONS.items()}


@dataclass(frozen=True)
class TaskConfig:
    """The whole task (``LizardEnv``'s keywords, grouped); see the module docstring."""
    terrain: TerrainConfig = TerrainConfig()
    body: BodyConfig = BodyConfig()
    prior: PriorConfig = PriorConfig()
    reward: RewardConfig = RewardConfig()
    control: ControlConfig = ControlConfig()
    render: RenderConfig = RenderConfig()

    @classmethod
    def from_kwargs(cls, where: str = "LizardEnv", **kwargs) -> TaskConfig:
        """The task of ``LizardEnv(**kwargs)``: every keyword checked (``ENV_SCHEMA``; an unknown
        key raises), then the combinations (``check_joint_settings``), before anything is built."""
        check_settings(kwargs, ENV_SCHEMA, where)
        task = cls._from_checked(kwargs)
        task.check_combinations(where)
        return task

    @classmethod
    def _from_checked(cls, kwargs: dict) -> TaskConfig:
        parts = {}
        for name, section in SECTIONS.items():
            values = {k: kwargs[k] for k in SECTION_KEYS[name] if k in kwargs}
            if section is RewardConfig:
                scale_keys = {f.name for f in dataclasses.fields(RewardScales)}
                scales = RewardScales(**{k: values.pop(k) for k in list(values) if k in scale_keys})
                values["scales"] = scales
            parts[name] = section(**values)
        return cls(**parts)

    def check(self, where: str = "LizardEnv") -> None:
        """Every field in its range (``ENV_SCHEMA``; the scales of a ``RewardScales`` subclass as
        weights too), then the combinations: a task built as dataclasses is checked as its keywords are."""
        schema = {**ENV_SCHEMA, **{f.name: _WEIGHT for f in dataclasses.fields(self.reward.scales)}}
        check_settings(self.kwargs(), schema, where)
        self.check_combinations(where)

    def check_combinations(self, where: str = "LizardEnv") -> None:
        """The gait and the morphology resolve, and the settings possible together (``check_joint_settings``)."""
        kw = self.kwargs()
        load_gait_checked(kw["cpg_gait"], where)
        morphology_checked(kw["morphology"], where)
        check_joint_settings(kw, where)

    def kwargs(self) -> dict:
        """The flat keywords (``LizardEnv(**task.kwargs())`` is this task)."""
        out = {}
        for name in SECTIONS:
            part = getattr(self, name)
            for f in dataclasses.fields(part):
                if f.name == "scales":
                    out.update(dataclasses.asdict(part.scales))
                else:
                    out[f.name] = getattr(part, f.name)
        return out


def load_gait_checked(spec, where: str = "LizardEnv") -> dict | None:
    """``cpg.load_gait(spec)``, its errors as a ConfigError naming the key."""
    try:
        return cpg.load_gait(spec)
    except (ValueError, TypeError) as err:
        raise ConfigError(f"{where}: key 'cpg_gait': {err}") from err


def morphology_checked(morphology, where: str = "LizardEnv") -> Morphology:
    """The ``morphology`` keyword as a Morphology (None: Table 1's mean animal), its errors as a
    ConfigError naming the key."""
    try:
        return Morphology.from_dict(morphology) if isinstance(morphology, dict) else morphology or Morphology()
    except MorphologyError as err:
        raise ConfigError(f"{where}: key 'morphology': {err}") from err
