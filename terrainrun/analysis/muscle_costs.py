"""Candidate metabolic costs of the muscles over a run, to ask which cost would pay a foot use.

Each muscle i (a joint servo, or a lower-leg strut) has an activation proxy a_i = |F_i| / F_max,i:
the servo's force (Nm) over its force limit, the strut's force over its yield force (N; the strut
holds the foot tendon's tension in series, ``LizardSim.tendon_tension_N``, sampled after the step's
work is settled, when that gives the spring's k dl alone, without the hysteresis slider's share of
up to eta = 0.46 of it while the tendon is being loaded or unloaded).
Every muscle weighs the same, whatever its size (a toe servo's activation counts as the hip's).
Sums run over muscles and control steps (dt, s); forces are sampled at the end of each control
step, work is the ledger's (exact). Per metre of CoM travel the units gain a 1/m.

* ``metabolic_J``: W+/0.25 + |W-|/1.2, J (Margaria 1968; the task's muscle cost).
* ``impulse_s``: sum_i integral a_i dt, s: the cost of generating force (Kram & Taylor 1990),
  and the activation-maintenance heat of Hill-type muscle energetics, which grows with
  activation x time (Umberger, Gerritsen & Martin 2003); their shortening heat goes with work.
* ``effort2_s``, ``effort3_s``: sum_i integral a_i^p dt, s, p = 2, 3 (the muscle-effort costs
  compared by Ackermann & van den Bogert 2010).
* ``force_rate``: sum_i sum_steps |a_i(t) - a_i(t - dt)| (dimensionless): the cost of rapid
  force development (Doke & Kuo 2007; van der Zee & Kuo 2021).
"""
from __future__ import annotations

import numpy as np

COSTS = ("metabolic_J", "impulse_s", "effort2_s", "effort3_s", "force_rate")


class MuscleCostMeter:
    """Adds up ``COSTS`` step by step (``add``); ``per_metre(distance_m)`` gives them per metre."""

    def __init__(self, force_max_N: np.ndarray):
        self.force_max = np.asarray(force_max_N, float)
        if self.force_max.ndim != 1 or not np.all(self.force_max > 0):
            raise ValueError(f"force_max_N has value {force_max_N!r}; allowed: a vector of positive forces")
        self.totals = dict.fromkeys(COSTS, 0.0)
        self.peak_activation = 0.0      # the largest a_i seen: <= 1 where the limits match the forces
        self._prev = None

    def add(self, force_N: np.ndarray, dt_s: float, metabolic_J: float) -> None:
        """One control step: each muscle's force (N or Nm, ``force_max_N``'s order), its
        duration (s) and the step's metabolic energy of work (J)."""
        force_N = np.asarray(force_N, float)
        if force_N.shape != self.force_max.shape:
            raise ValueError(f"force_N has shape {force_N.shape}; allowed: {self.force_max.shape}, one force per limit")
        a = np.abs(force_N) / self.force_max
        self.peak_activation = max(self.peak_activation, float(a.max()))
        t = self.totals
        t["metabolic_J"] += metabolic_J
        t["impulse_s"] += a.sum() * dt_s
        t["effort2_s"] += (a * a).sum() * dt_s
        t["effort3_s"] += (a ** 3).sum() * dt_s
        if self._prev is not None:
            t["force_rate"] += np.abs(a - self._prev).sum()
        self._prev = a

    def per_metre(self, distance_m: float) -> dict:
        """``per_metre`` of this meter's totals."""
        return per_metre(self.totals, distance_m)


def per_metre(totals: dict, distance_m: float) -> dict:
    """Each of ``COSTS`` in ``totals`` over the distance (per m); NaN where it did not move forward."""
    if not distance_m > 0.0:
        return dict.fromkeys(COSTS, float("nan"))
    return {k: totals[k] / distance_m for k in COSTS}
