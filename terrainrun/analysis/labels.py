"""Display names of the report's variables: the paper's own names with their units (Li, Hsieh &
Goldman 2012, Tables 2 and 3), and plain names for the variables the paper does not report.

Only what the report shows changes; the keys (metrics.json, strides.csv) stay as they are.
Table 3's energies are normalized by the CoM mechanical energy at touchdown of the same run,
hence "/ E_touchdown".
"""
from __future__ import annotations

from terrainrun.analysis.energetics import JOINT_PREFIX

# Table 2 (gait and kinematics), the paper's variable names and units
TABLE2_LABELS = {
    "mean_forward_speed_m_per_s": "Average forward speed (m/s)",
    "stride_frequency_Hz": "Stride frequency (Hz)",
    "duty_factor": "Duty factor",
    "stride_length_m": "Stride length (m)",
    "mean_com_height_cm": "Average CoM height (cm)",
    "com_vertical_oscillation_cm": "Magnitude of CoM vertical oscillations (cm)",
    "lowest_com_height_cm": "Lowest CoM height (cm)",
    "time_of_lowest_com_height_stride_fraction": "Time of lowest CoM height (T)",
    "highest_com_height_cm": "Highest CoM height (cm)",
    "time_of_highest_com_height_stride_fraction": "Time of highest CoM height (T)",
    "com_lateral_oscillation_cm": "Magnitude of CoM lateral oscillations (cm)",
    "mean_pelvis_height_cm": "Average pelvis height (cm)",
    "mean_trunk_pitch_deg": "Average trunk pitch angle (deg)",
    "touchdown_knee_height_cm": "Touchdown knee height (cm)",
    "lowest_knee_height_cm": "Lowest knee height (cm)",
    "knee_vertical_displacement_stance_cm": "Knee vertical displacement during stance (cm)",
    "touchdown_knee_angle_deg": "Touchdown knee angle (deg)",
    "lowest_knee_angle_deg": "Lowest knee angle (deg)",
    "highest_knee_angle_deg": "Highest knee angle (deg)",
    "knee_extension_stance_deg": "Knee joint extension during stance (deg)",
    "mean_leg_sprawl_angle_stance_deg": "Average leg sprawl angle during stance (deg)",
    "touchdown_foot_angle_deg": "Touchdown foot angle (deg)",
}

# Table 3 (normalized energetics), the paper's names and symbols
TABLE3_LABELS = {
    "E_touchdown": "Mechanical energy at touchdown, E_touchdown / E_touchdown",
    "E_mid_stance": "Mechanical energy at mid-stance, E_mid-stance / E_touchdown",
    "E_aerial": "Mechanical energy during aerial phase, E_aerial / E_touchdown",
    "delta_E_mech": "Mechanical energy reduction, ΔE_mech / E_touchdown",
    "E_storage": "Elastic energy storage at mid-stance, E_storage / E_touchdown",
    "E_return": "Elastic energy return, E_return / E_touchdown",
    "E_substrate": "Energy loss to substrate, E_substrate / E_touchdown",
    "W_muscle": "Muscle mechanical work, W_muscle / E_touchdown",
    "E_return_fraction_of_delta_E_mech_solid": "Elastic energy return / mechanical energy reduction, "
                                               "E_return / ΔE_mech (solid)",
}

# variables the paper does not tabulate (the report's extras)
EXTRA_LABELS = {
    "duty_factor_force_based": "Duty factor, takeoff by force",
    "duty_factor_kinematic": "Duty factor, takeoff by the knee criterion",
    "mean_leg_sprawl_angle_vs_sagittal_stance_deg": "Average leg sprawl angle from the sagittal plane during stance "
                                                    "(deg)",
    "touchdown_ankle_tip_angle_deg": "Touchdown foot angle, ankle to digit tip (deg)",
    "foot_rotation_stance_deg": "Foot rotation during stance, ankle to digit tip (deg)",
    "mean_mp_height_stance_cm": "Average MP joint height during stance (cm)",
    "mean_ankle_height_stance_cm": "Average ankle height during stance (cm)",
    "midstance_digit_tip_height_cm": "Digit tip height at mid-stance (cm)",
    "midstance_mp_height_cm": "MP joint height at mid-stance (cm)",
    "max_hind_foot_depth_stance_cm": "Maximal hind foot depth during stance (cm)",
    "time_of_lowest_forward_speed_stride_fraction": "Time of lowest forward speed (T)",
    "com_lateral_fundamental_ratio": "CoM lateral oscillation, 1st / 2nd harmonic",
    "heading_deg": "Heading (deg)",
    "heel_load_share_midstance": "Heel share of the foot's vertical load at mid-stance",
    "toe_load_share_midstance": "Toe share of the foot's vertical load at mid-stance",
    "oscillator_cycles_per_stride": "Oscillator prior cycles per stride",
    "touchdown_in_prior_early_swing_share": "Share of touchdowns in the prior's early swing",
    "peak_vertical_force_stance_body_weights": "Peak vertical ground force in stance (body weights)",
    "cost_of_transport": "Mechanical cost of transport",
    "E_mid_swing_RH": "Mechanical energy at mid-swing (RH), / E_touchdown",
    "E_min_stance": "Lowest mechanical energy in stance, / E_touchdown",
    "E_storage_max_stance": "Largest elastic energy storage in stance, / E_touchdown",
    "E_return_R_times_storage": "Elastic energy return R x E_storage, / E_touchdown",
    "E_return_measured": "Elastic energy return, the tendon's recoil work, / E_touchdown",
    "E_substrate_bed_work": "Energy loss to substrate, all bed work, / E_touchdown",
    "E_substrate_bed_work_stance": "Energy loss to substrate, bed work in stance, / E_touchdown",
    "W_actuator_positive": "Positive actuator work per step, / E_touchdown",
    "W_actuator_positive_upper_hind_leg": "Positive actuator work per step, upper hind leg, / E_touchdown",
}

LABELS = {**TABLE2_LABELS, **TABLE3_LABELS, **EXTRA_LABELS}


def label(key: str) -> str:
    """The display name of a report variable (the key itself where none is known)."""
    if key in LABELS:
        return LABELS[key]
    if key.startswith(JOINT_PREFIX):
        return f"Positive actuator work per step, {key[len(JOINT_PREFIX):].replace('_', ' ')}, / E_touchdown"
    return key
