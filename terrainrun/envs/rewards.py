"""Reward terms, each a small named function of dimensionless quantities.

Speed is measured in units of the paper's running speed ``v_ref`` (1.1 m/s) and muscle power
in units of ``m g v_ref``, the power needed to lift the body weight at ``v_ref``: the work
term is then a cost of transport (positive muscle work per body weight per distance at v_ref).
The default ``efficiency`` reward is additive, ``v/v_ref - w_work * P+/(m g v_ref)``, which makes
faster running and less muscle work both better without the blow-up of a plain ratio v/W at
small W; standing still earns exactly 0 minus its muscle cost, so it is never rewarded.
"""
from __future__ import annotations

REWARD_MODES = ("efficiency", "forward", "target_speed")
V_REF_M_PER_S = 1.1          # paper's mean running speed (Table 2), m/s
G_M_PER_S2 = 9.81


def reward_forward(v_x_m_per_s: float, weight: float, v_ref: float = V_REF_M_PER_S) -> float:
    """Forward CoM speed in units of v_ref."""
    return weight * v_x_m_per_s / v_ref


def reward_target_speed(v_x_m_per_s: float, weight: float, target_m_per_s: float) -> float:
    """1 at the target speed, falling linearly with the relative speed error (can go negative)."""
    return weight * (1.0 - abs(v_x_m_per_s - target_m_per_s) / target_m_per_s)


def cost_muscle_work(positive_work_J: float, duration_s: float, mass_kg: float, weight: float,
                     v_ref: float = V_REF_M_PER_S) -> float:
    """-w * P+ / (m g v_ref): positive muscle power as a cost of transport at v_ref."""
    return -weight * positive_work_J / duration_s / (mass_kg * G_M_PER_S2 * v_ref)


def cost_lateral(v_y_m_per_s: float, weight: float, v_ref: float = V_REF_M_PER_S) -> float:
    """Penalizes sideways CoM speed (running straight)."""
    return -weight * (v_y_m_per_s / v_ref) ** 2


def cost_action(action_sq_sum: float, weight: float) -> float:
    return -weight * action_sq_sum


def reward_alive(weight: float) -> float:
    return weight
