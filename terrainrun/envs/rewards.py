"""Reward terms, each a small named function of dimensionless quantities.

Speed is measured in units of the paper's running speed ``v_ref`` (1.1 m/s) and positive muscle
power P+ in units of ``m g v_ref`` (the power to lift the body weight at v_ref), which makes the
work term a cost of transport.

The muscle cost C is either the metabolic energy of the actuators' work, W+/0.25 + |W-|/1.2
(``muscle_cost="metabolic"``, Margaria 1968: muscle pays for negative work too), or the positive
work W+ alone (``"positive_work"``); below, P+ is C per second.

``efficiency`` (default) is speed per unit muscle cost with a baseline, well posed at zero work:

    r = (v / v_ref) / (1 + P+ / P0),   P0 = work_baseline_cot * m g v_ref   (for v >= 0)
    r = (v / v_ref) * (1 + P+ / P0)                                          (for v < 0)

so that at a given speed less work is always better, at a given work more speed is better,
standing still earns exactly 0 (never rewarded) and, as rewards are >= 0 while moving forward,
falling (episode end) only loses reward. Reported as reward_forward = v/v_ref and
reward_work = r - v/v_ref (<= 0), so the reward is their sum exactly.

``additive``: r = v/v_ref - w * P+/(m g v_ref). ``forward``: r = v/v_ref. ``target_speed``:
r = 1 - |v - v_t| / v_t.
"""
from __future__ import annotations

import math

from terrainrun.common import GRAVITY_M_PER_S2

REWARD_MODES = ("efficiency", "additive", "forward", "target_speed")
MUSCLE_COSTS = ("metabolic", "positive_work")
# Muscle efficiencies: positive work at ~25%, negative work at ~120% (Margaria 1968, "Positive and
# negative work performances and their efficiencies in human locomotion"; Abbott et al. 1952).
POSITIVE_WORK_EFFICIENCY = 0.25
NEGATIVE_WORK_EFFICIENCY = 1.2
# Baseline of the efficiency reward with the metabolic cost: the minimum net metabolic cost of
# transport of an 11 g animal, 10.7 M^-0.316 J/(kg m) (Taylor, Heglund & Maloiy 1982) = 44.5
# J/(kg m), over g: 4.5. At this metabolic power the speed term is halved.
METABOLIC_BASELINE_COT = 4.5
V_REF_M_PER_S = 1.1          # paper's mean running speed (Table 2), m/s


def reward_forward(v_x_m_per_s: float, weight: float, v_ref: float = V_REF_M_PER_S) -> float:
    """Forward CoM speed in units of v_ref."""
    return weight * v_x_m_per_s / v_ref


def reward_target_speed(v_x_m_per_s: float, weight: float, target_m_per_s: float) -> float:
    """1 at the target speed, falling linearly with the relative speed error (can go negative)."""
    return weight * (1.0 - abs(v_x_m_per_s - target_m_per_s) / target_m_per_s)


def metabolic_energy_J(positive_work_J: float, negative_work_J: float) -> float:
    """Metabolic energy of muscle work, J: W+ / 0.25 + |W-| / 1.2 (Margaria 1968)."""
    return positive_work_J / POSITIVE_WORK_EFFICIENCY + abs(negative_work_J) / NEGATIVE_WORK_EFFICIENCY


def muscle_power_ratio(positive_work_J: float, duration_s: float, mass_kg: float,
                       v_ref: float = V_REF_M_PER_S) -> float:
    """P+ / (m g v_ref): positive muscle power as a dimensionless cost of transport at v_ref."""
    return positive_work_J / duration_s / (mass_kg * GRAVITY_M_PER_S2 * v_ref)


def cost_muscle_work(positive_work_J: float, duration_s: float, mass_kg: float, weight: float,
                     v_ref: float = V_REF_M_PER_S) -> float:
    """Additive form: -w * P+ / (m g v_ref)."""
    return -weight * muscle_power_ratio(positive_work_J, duration_s, mass_kg, v_ref)


def cost_muscle_work_efficiency(forward_term: float, power_ratio: float, baseline_cot: float) -> float:
    """The work term of the efficiency reward: (speed term divided, or for v < 0 multiplied, by
    1 + P+/P0) minus the speed term itself. Always <= 0; 0 at zero work or zero speed."""
    factor = 1.0 + power_ratio / baseline_cot
    total = forward_term / factor if forward_term >= 0 else forward_term * factor
    return total - forward_term


def cost_lateral(v_y_m_per_s: float, weight: float, v_ref: float = V_REF_M_PER_S) -> float:
    """Penalizes sideways CoM speed (running straight)."""
    return -weight * (v_y_m_per_s / v_ref) ** 2


def cost_heading(forward_axis_x: float, forward_axis_y: float, weight: float) -> float:
    """-w (1 - cos yaw), yaw the heading of the trunk's forward axis (world x, y components) on the
    ground relative to +x: 0 when running along +x, -2w when running backwards. An axis pointing
    straight up or down (no heading) costs nothing; the upright cost and the flip end handle that."""
    norm = math.hypot(forward_axis_x, forward_axis_y)
    return 0.0 if norm < 1e-9 else -weight * (1.0 - forward_axis_x / norm)


def cost_action(action_sq_sum: float, weight: float) -> float:
    return -weight * action_sq_sum


def reward_alive(weight: float) -> float:
    return weight


def reward_imitation(marker_error_m2: float, n_markers: int, weight: float, length_scale_m: float) -> float:
    """DeepMimic's end-effector reward (Peng et al. 2018, Eqn 9) on the prior's markers:
    w exp(-sum_e |p_e - p^_e|^2 / (n sigma^2)), sigma the rms marker error (m) at which it is w/e.
    ``marker_error_m2``: sum_e |p_e - p^_e|^2, m^2 (``envs.imitation``)."""
    return weight * math.exp(-marker_error_m2 / (n_markers * length_scale_m ** 2))
