"""Lizard morphology as data: Table 1 of Li, Hsieh & Goldman (2012) plus the anatomy
of the hind limb (foot areas, joint radii, tendon stiffness).

All fields are SI (metres, kilograms, N/m); the field name carries the unit.
``Morphology()`` is the paper's mean animal; ``sample_individuals`` draws animals
from the Table 1 mean +- sd (normal, clipped at +-2 sd) with a seed, as the paper
measured seven individuals.

A morphology must be a zebra-tailed lizard (``animal_ranges()``): each Table 1 field within
6 sd of the Table 1 mean and at least a quarter of the mean (mass 2.75-27.2 g, SVL 3.6-10.8 cm,
...); each single-valued anatomy field (foot areas, joint radii, tendon stiffness, tail length)
within a factor 4 of the paper's value; the sprawl angle in [10, 80] deg and the proximal-phalanx
fraction in [0.1, 0.9]. ``allow_unphysical=True`` (a field, kept by ``replace``) lifts these
ranges for experiments that deliberately scale a body part beyond an animal's; the hard limits
stay (finite, > 0, resilience in [0.25, 1], sprawl < 90 deg, fraction in (0, 1), trunk shorter
than SVL), and the environment still reports a body MuJoCo cannot simulate as a ``ConfigError``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields

import numpy as np

from terrainrun.common import is_finite_number
from terrainrun.reference import load_li2012

_CM = 1e-2
_MM = 1e-3
_G = 1e-3

# Table 1 field -> (reference key, unit factor to SI)
_TABLE1_FIELDS = {
    "svl_m": ("svl_cm", _CM),
    "mass_kg": ("mass_g", _G),
    "trunk_length_m": ("trunk_length_cm", _CM),
    "pelvic_width_m": ("pelvic_width_cm", _CM),
    "femur_length_m": ("femur_length_cm", _CM),
    "tibia_length_m": ("tibia_length_cm", _CM),
    "tarsals_metatarsals_length_m": ("tarsals_metatarsals_length_cm", _CM),
    "fourth_toe_length_m": ("fourth_toe_length_cm", _CM),
}

_REF = load_li2012()
_T1 = _REF["morphology_table1"]
_AN = _REF["anatomy"]
_TEN = _REF["tendon_model"]


class MorphologyError(ValueError):
    """A morphology value is missing, unknown or non-physical."""


def _t1_mean(key: str) -> float:
    ref_key, factor = _TABLE1_FIELDS[key]
    return float(_T1[ref_key][0]) * factor


ANIMAL_SD = 6.0                 # Table 1 fields: within this many sd of the mean ...
ANIMAL_MIN_FRACTION = 0.25      # ... and at least this fraction of the mean (mass: 6 sd < 0)
ANATOMY_FACTOR = 4.0            # single-valued anatomy fields: within this factor of the paper's
MAX_CLIP_SD = 3.0               # sampled individuals: at most this many sd from the mean
MAX_SD_SCALE = 3.0              # sampled individuals: spread at most this many times Table 1's
# Correlation between any two Table 1 dimensions of a sampled individual (one shared size
# factor). Table 1 gives means and sds only. Its coefficients of variation point to size: mass
# varies by 25%, three times the lengths' 6-12% (SVL 8%), as isometric scaling (mass ~ length^3)
# predicts. Independent draws (0) make chimeras a real animal is not: a 6.0 cm SVL with a 4.4 cm
# trunk (a head a third shorter than the mean animal's) on mean-length legs. r = 0.8 is an
# assumption (docs/physics.md says what it changes, measured).
SIZE_CORRELATION = 0.8
MAX_INDIVIDUALS = 100_000       # sample_individuals: the commands draw at most 1000
_UNITS = {"_N_per_m": "N/m", "_m2": "m^2", "_m": "m", "_kg": "kg", "_rad": "rad"}


@dataclass(frozen=True)
class Morphology:
    """Body dimensions of one lizard (SI units throughout).

    Table 1 fields default to the paper's means; the anatomy fields to the paper's
    dissection values (Results, "Hind limb anatomy"; Appendix).
    """

    svl_m: float = _t1_mean("svl_m")                      # snout-vent length, m
    mass_kg: float = _t1_mean("mass_kg")                  # body mass, kg
    trunk_length_m: float = _t1_mean("trunk_length_m")    # shoulder to hip, m
    pelvic_width_m: float = _t1_mean("pelvic_width_m")    # hip to hip, m
    femur_length_m: float = _t1_mean("femur_length_m")
    tibia_length_m: float = _t1_mean("tibia_length_m")
    tarsals_metatarsals_length_m: float = _t1_mean("tarsals_metatarsals_length_m")
    fourth_toe_length_m: float = _t1_mean("fourth_toe_length_m")
    hind_foot_area_m2: float = _AN["hind_foot_area_cm2"] * _CM**2   # toes spread, m^2
    fore_foot_area_m2: float = _AN["fore_foot_area_cm2"] * _CM**2   # m^2
    knee_radius_m: float = _AN["joint_radius_mm"]["knee"] * _MM
    ankle_radius_m: float = _AN["joint_radius_mm"]["ankle"] * _MM
    mp_radius_m: float = _AN["joint_radius_mm"]["metatarsal_phalangeal"] * _MM
    pp_radius_m: float = _AN["joint_radius_mm"]["proximal_phalanx"] * _MM
    tendon_stiffness_N_per_m: float = _TEN["tendon_stiffness_hyperextension_N_per_m"]
    hind_limb_resilience: float = _TEN["hind_limb_resilience"][0]   # dimensionless, (0, 1]
    sprawl_angle_rad: float = math.radians(40.0)   # leg vs the horizontal plane, posterior view (paper: ~40 deg)
    proximal_phalanx_fraction: float = 0.35        # share of the 4th toe proximal to PP (assumed)
    tail_length_m: float = 1.2 * _t1_mean("svl_m")  # zebra-tailed lizards: tail ~1.2 SVL (assumed)
    # True lifts the animal ranges (``animal_ranges``) for deliberately scaled bodies; not a
    # dimension, so it is not compared and ``to_dict`` lists it only when set
    allow_unphysical: bool = dataclasses.field(default=False, compare=False)

    def __post_init__(self) -> None:
        from terrainrun.config import short_repr
        if not isinstance(self.allow_unphysical, bool):
            raise MorphologyError(f"morphology key 'allow_unphysical' has value {short_repr(self.allow_unphysical)};"
                                  " allowed: true or false")
        for f in fields(self):
            if f.name == "allow_unphysical":
                continue
            value = getattr(self, f.name)
            if not is_finite_number(value):
                raise MorphologyError(
                    f"morphology key {f.name!r} has value {short_repr(value)}; allowed: a finite number (not"
                    " true/false or text)")
            if value <= 0:
                raise MorphologyError(
                    f"morphology key {f.name!r} has value {value!r}; allowed: a positive number")
        if not 0.25 <= self.hind_limb_resilience <= 1.0:
            raise MorphologyError(
                f"morphology key 'hind_limb_resilience' has value {self.hind_limb_resilience!r};"
                " allowed: 0.25 <= R <= 1 (the range the tendon's loss model can represent)")
        if not self.sprawl_angle_rad < math.pi / 2:
            raise MorphologyError(
                f"morphology key 'sprawl_angle_rad' has value {self.sprawl_angle_rad!r};"
                " allowed: 0 < angle < pi/2")
        if not 0 < self.proximal_phalanx_fraction < 1:
            raise MorphologyError(
                "morphology key 'proximal_phalanx_fraction' has value "
                f"{self.proximal_phalanx_fraction!r}; allowed: 0 < fraction < 1")
        if self.trunk_length_m >= self.svl_m:
            raise MorphologyError(
                f"morphology key 'trunk_length_m' ({self.trunk_length_m!r}) must be shorter than"
                f" svl_m ({self.svl_m!r})")
        if not self.allow_unphysical:
            for name, (lo, hi, why) in animal_ranges().items():
                value = getattr(self, name)
                if not lo <= value <= hi:
                    unit = next((u for suffix, u in _UNITS.items() if name.endswith(suffix)), "")
                    raise MorphologyError(
                        f"morphology key {name!r} has value {value!r}; allowed: {lo:.6g} to {hi:.6g}"
                        f" {unit} ({why}: a zebra-tailed lizard); set allow_unphysical=True"
                        " (a Morphology field) to scale a body part beyond the animal range on purpose")

    # ---- derived quantities -------------------------------------------------------
    @property
    def joint_radii_m(self) -> dict[str, float]:
        """Tendon moment arms about K, A, MP, PP (m): dl = sum r_i dtheta_i."""
        return {"knee": self.knee_radius_m, "ankle": self.ankle_radius_m,
                "mp": self.mp_radius_m, "pp": self.pp_radius_m}

    def replace(self, **changes) -> "Morphology":
        from terrainrun.config import short_repr
        names = {f.name for f in fields(self)}
        unknown = [k for k in changes if k not in names]
        if unknown:
            raise MorphologyError(
                f"unknown morphology key(s) {[short_repr(k, 60) for k in unknown[:5]]}; allowed:"
                f" {sorted(names)}")
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_dict(cls, values: dict) -> "Morphology":
        """Build from a mapping (e.g. YAML); unknown keys are an error, never ignored, and so are
        keys that are not text."""
        from terrainrun.config import short_repr
        if not isinstance(values, dict):
            raise MorphologyError(f"morphology must be a mapping of field -> value, got {short_repr(values)}")
        for key in values:
            if not isinstance(key, str):
                raise MorphologyError(f"morphology key {short_repr(key, 60)} of type {type(key).__name__} is not"
                                      f" text; allowed keys: {sorted(f.name for f in fields(cls))}")
        return cls().replace(**values)

    def to_dict(self) -> dict:
        """The dimensions (floats); ``allow_unphysical: True`` too when set, so that
        ``from_dict(to_dict())`` rebuilds a deliberately scaled body."""
        out = {name: float(getattr(self, name)) for name in MORPHOLOGY_FIELDS}
        if self.allow_unphysical:
            out["allow_unphysical"] = True
        return out


MORPHOLOGY_FIELDS = tuple(f.name for f in fields(Morphology) if f.name != "allow_unphysical")


def table1_mean_sd() -> dict[str, tuple[float, float]]:
    """Table 1 mean and sd of each sampled field, in SI."""
    out = {}
    for name, (ref_key, factor) in _TABLE1_FIELDS.items():
        mean, sd = _T1[ref_key]
        out[name] = (mean * factor, sd * factor)
    return out


_ANIMAL_RANGES: dict[str, tuple[float, float, str]] = {}


def animal_ranges() -> dict[str, tuple[float, float, str]]:
    """field -> (lo, hi, reason): the range of each dimension of a zebra-tailed lizard (SI).

    Table 1 fields: [max(mean - 6 sd, mean / 4), mean + 6 sd]; the paper's single anatomy
    values (foot areas, joint radii, tendon stiffness) and the assumed tail length: a factor 4
    either way; sprawl angle [10, 80] deg; proximal-phalanx fraction [0.1, 0.9]. Individuals
    drawn with clip_sd <= MAX_CLIP_SD are always inside."""
    if not _ANIMAL_RANGES:
        for name, (mean, sd) in table1_mean_sd().items():
            _ANIMAL_RANGES[name] = (max(mean - ANIMAL_SD * sd, ANIMAL_MIN_FRACTION * mean),
                                    mean + ANIMAL_SD * sd,
                                    f"Table 1 mean {mean:.4g} +- {ANIMAL_SD:g} sd ({sd:.4g}),"
                                    f" at least {ANIMAL_MIN_FRACTION:g} x the mean")
        paper = Morphology.__dataclass_fields__
        for name in ("hind_foot_area_m2", "fore_foot_area_m2", "knee_radius_m", "ankle_radius_m",
                     "mp_radius_m", "pp_radius_m", "tendon_stiffness_N_per_m", "tail_length_m"):
            v = float(paper[name].default)
            _ANIMAL_RANGES[name] = (v / ANATOMY_FACTOR, v * ANATOMY_FACTOR,
                                    f"the paper's {v:.4g} within a factor {ANATOMY_FACTOR:g}")
        _ANIMAL_RANGES["sprawl_angle_rad"] = (math.radians(10.0), math.radians(80.0), "10 to 80 deg")
        _ANIMAL_RANGES["proximal_phalanx_fraction"] = (0.1, 0.9, "a tenth to nine tenths of the toe")
    return _ANIMAL_RANGES


def _require_number(name: str, value, ok, allowed: str) -> None:
    """``value`` is a finite number (not a bool) for which ``ok(value)`` holds, else MorphologyError."""
    if not (is_finite_number(value) and ok(value)):
        from terrainrun.config import short_repr
        raise MorphologyError(f"{name} has value {short_repr(value)}; allowed: a finite number in {allowed}")


def _check_sampling(clip_sd, size_correlation, sd_scale=1.0) -> None:
    _require_number("clip_sd", clip_sd, lambda v: 0 < v <= MAX_CLIP_SD, f"(0, {MAX_CLIP_SD:g}] (sd of Table 1)")
    _require_number("size_correlation", size_correlation, lambda v: 0 <= v < 1,
                    "[0, 1) (correlation between any two Table 1 dimensions)")
    _require_number("sd_scale", sd_scale, lambda v: 0 < v <= MAX_SD_SCALE, f"(0, {MAX_SD_SCALE:g}]")


def sample_morphology(rng: np.random.Generator, clip_sd: float = 2.0,
                      size_correlation: float = SIZE_CORRELATION, sd_scale: float = 1.0) -> Morphology:
    """Draw one individual from Table 1: each field normal(mean, sd), clipped to +-clip_sd.

    The fields share one size factor: z_i = sqrt(r) s + sqrt(1 - r) e_i with s, e_i standard
    normal, so every field keeps Table 1's mean and sd (at ``sd_scale`` 1) and any two fields correlate by r =
    ``size_correlation`` (0: independent draws). Table 1 gives no covariances; the shared factor
    is the assumption that its sds are mostly differences in size (``SIZE_CORRELATION``).
    The tail length follows the sampled SVL (same ratio as the mean animal). ``clip_sd`` is in
    (0, MAX_CLIP_SD]: beyond 3 sd a draw is no longer one of the paper's animals. A draw whose
    trunk is not shorter than its SVL (possible only for clip_sd > 2.8) is drawn again, so a valid
    ``clip_sd`` never makes this raise. ``sd_scale`` (in (0, MAX_SD_SCALE]) widens the spread
    before the clip: z is drawn with sd ``sd_scale`` (in Table 1 sds), so a value above 1 draws the
    extremes within +-clip_sd more often (a training curriculum; 1 is Table 1, the same draws
    bit for bit).
    """
    _check_sampling(clip_sd, size_correlation, sd_scale)
    base = Morphology()
    shared, own = math.sqrt(size_correlation), math.sqrt(1.0 - size_correlation)
    for _ in range(1000):
        # no shared draw at r = 0, so independent sampling keeps its random stream
        size = rng.standard_normal() if size_correlation > 0 else 0.0
        values = {}
        for name, (mean, sd) in table1_mean_sd().items():
            z = float(np.clip(sd_scale * (shared * size + own * rng.standard_normal()), -clip_sd, clip_sd))
            values[name] = mean + z * sd
        if values["trunk_length_m"] < values["svl_m"]:
            break
    values["tail_length_m"] = base.tail_length_m * values["svl_m"] / base.svl_m
    return base.replace(**values)


def sample_individuals(n: int, seed: int, clip_sd: float = 2.0,
                       size_correlation: float = SIZE_CORRELATION) -> list[Morphology]:
    """``n`` individuals sampled reproducibly from Table 1 (same seed -> same animals;
    ``sample_morphology``)."""
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_INDIVIDUALS:
        raise MorphologyError(f"number of individuals has value {n!r:.60}; allowed: an integer in"
                              f" [1, {MAX_INDIVIDUALS}]")
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or not 0 <= seed < 2**63:
        raise MorphologyError(f"individual seed has value {seed!r:.60}; allowed: an integer in [0, 2**63)")
    rng = np.random.default_rng(seed)
    return [sample_morphology(rng, clip_sd, size_correlation) for _ in range(n)]


__all__ = ["Morphology", "MorphologyError", "sample_individuals", "sample_morphology", "SIZE_CORRELATION",
           "table1_mean_sd", "animal_ranges", "MORPHOLOGY_FIELDS", "MAX_CLIP_SD", "MAX_SD_SCALE"]
