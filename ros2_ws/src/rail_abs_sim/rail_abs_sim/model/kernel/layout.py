"""The layout of the kernel's arrays (the names and indices of their rows and columns) and
the model's constants."""

from __future__ import annotations

V_MIN = 0.01  # speed floor in creepage denominators (m/s)
FLANGE_SLIDE = 0.01  # slide speed at which the flange friction is fully developed (m/s)
HOLD = -1.0  # a dump/hold valve's target while it holds (brake.HOLD)
LAW_LINEAR, LAW_POLACH, LAW_SHE = 0, 1, 2
LAWS = ("linear", "polach", "she")
PEAK_XTOL = 1e-5  # tolerance of the peak's position in log10(gx) (decades)

# P: parameters and constants
P_NAMES = (
    "r0", "a", "conicity", "cos_d", "sin_d", "f11", "f22", "f23", "f33", "law", "axle_load",
    "axle_mass", "roll_height", "g", "I_y", "k_y", "c_y", "flange", "clearance", "sin_g",
    "cos_g", "k_f", "c_f", "mu_f", "dr_f", "h_body", "spin_arm", "wheel_load", "m_wheelset",
    "I_z", "k_psi", "c_psi", "vehicle_mass", "davis_a", "davis_b", "davis_c", "brake_gain",
    "solid_axle", "tau_fill", "tau_vent", "rate_fill", "rate_vent", "p_max", "hold_leak",
    "n_axles", "n_bogies", "axles_per_bogie", "lateral_k", "yaw_k", "lat_slope", "yaw_slope",
    "cell", "energy_scale", "contact_width", "base",
)  # fmt: skip
(
    P_R0, P_A, P_CONICITY, P_COS_D, P_SIN_D, P_F11, P_F22, P_F23, P_F33, P_LAW, P_AXLE_LOAD,
    P_AXLE_MASS, P_ROLL_HEIGHT, P_G, P_I_Y, P_K_Y, P_C_Y, P_FLANGE, P_CLEARANCE, P_SIN_G,
    P_COS_G, P_K_F, P_C_F, P_MU_F, P_DR_F, P_H_BODY, P_SPIN_ARM, P_WHEEL_LOAD, P_M_WHEELSET,
    P_I_Z, P_K_PSI, P_C_PSI, P_VEHICLE_MASS, P_DAVIS_A, P_DAVIS_B, P_DAVIS_C, P_BRAKE_GAIN,
    P_SOLID_AXLE, P_TAU_FILL, P_TAU_VENT, P_RATE_FILL, P_RATE_VENT, P_P_MAX, P_HOLD_LEAK,
    P_N_AXLES, P_N_BOGIES, P_AXLES_PER_BOGIE, P_LATERAL_K, P_YAW_K, P_LAT_SLOPE, P_YAW_SLOPE,
    P_CELL, P_ENERGY_SCALE, P_CONTACT_WIDTH, P_BASE,
) = range(len(P_NAMES))  # fmt: skip

# TRACK columns: where the segment starts (m), its curvature and cant at the start, 1 for a
# clothoid, its length and its end values
TR_START, TR_K0, TR_C0, TR_CLOTHOID, TR_LENGTH, TR_KAPPA, TR_CANT, TR_GRADIENT = range(8)
C_MU0, C_KA, C_KS, C_A, C_B = range(5)
# ZONES columns: start, end (m), level (its COND row), cleaning (0/1), the level's mu0, the
# recovered mu0, number of cells, offset of its cells in ENERGY and MU0
Z_START, Z_END, Z_LEVEL, Z_CLEANING, Z_MU0_D, Z_MU0_R, Z_CELLS, Z_OFFSET = range(8)
# GEO rows: 0 axle positions, 1 pivot positions (n_bogies used), 2 offsets in the bogie
# (axles_per_bogie used), then the load-transfer matrix, row i at 3 + i
G_AXLES, G_PIVOTS, G_OFFSETS, G_TRANSFER = range(4)

# X columns: each axle's state, then what its last evaluation found
X_NAMES = (
    "y", "yd", "psi", "psid", "wl", "wr", "p", "vented", "unheld", "angle", "fx", "cap",
    "kappa", "cant", "theta", "dkappa", "dcant", "y_ref", "psi_ref", "cond", "zone", "cell",
    "scale_l", "scale_r", "target", "through",
)  # fmt: skip
(
    A_Y, A_YD, A_PSI, A_PSID, A_WL, A_WR, A_P, A_VENTED, A_UNHELD, A_ANGLE, A_FX, A_CAP,
    A_KAPPA, A_CANT, A_THETA, A_DKAPPA, A_DCANT, A_Y_REF, A_PSI_REF, A_COND, A_ZONE, A_CELL,
    A_SCALE_L, A_SCALE_R, A_TARGET, A_THROUGH,
) = range(len(X_NAMES))  # fmt: skip
# S: the vehicle's state
S_NAMES = ("t", "s", "V", "V_dot", "stopped", "stop_time", "stop_fraction", "sin_theta", "body")
S_T, S_S, S_V, S_V_DOT, S_STOPPED, S_STOP_TIME, S_STOP_FRACTION, S_SIN_THETA, S_BODY = range(9)

# F columns, WheelsetForces' fields in order
F_NAMES = (
    "gx_l", "gx_r", "gy", "gsp_l", "gsp_r", "fx_l", "fx_r", "fy_l", "fy_r", "mz_l", "mz_r",
    "FX_l", "FX_r", "FY_l", "FY_r", "n_l", "n_r", "mu_l", "mu_r", "w_l", "w_r", "q_l", "q_r",
    "r_l", "r_r", "load_l", "load_r", "flange_l", "flange_r", "flange_y_l", "flange_y_r",
    "flange_x_l", "flange_x_r", "flange_slide_l", "flange_slide_r", "y_q_l", "y_q_r",
)  # fmt: skip
(
    F_GX_L, F_GX_R, F_GY, F_GSP_L, F_GSP_R, F_FX_L, F_FX_R, F_FY_L, F_FY_R, F_MZ_L, F_MZ_R,
    F_FXT_L, F_FXT_R, F_FYT_L, F_FYT_R, F_N_L, F_N_R, F_MU_L, F_MU_R, F_W_L, F_W_R, F_Q_L, F_Q_R,
    F_R_L, F_R_R, F_LOAD_L, F_LOAD_R, F_FLANGE_L, F_FLANGE_R, F_FLANGE_Y_L, F_FLANGE_Y_R,
    F_FLANGE_X_L, F_FLANGE_X_R, F_SLIDE_L, F_SLIDE_R, F_Y_Q_L, F_Y_Q_R,
) = range(len(F_NAMES))  # fmt: skip
N_FORCES = len(F_NAMES)

STATUS_OK, STATUS_NON_FINITE = 0, 1


# ORACLE: the oracle's strategy (OracleParams' fields, in order; booleans as 0/1)
ORACLE_NAMES = ("act", "margin", "slide_through", "condition_axles", "condition_slip",
                "condition_tau")  # fmt: skip
O_ACT, O_MARGIN, O_SLIDE_THROUGH, O_CONDITION_AXLES, O_CONDITION_SLIP, O_CONDITION_TAU = range(6)


# A truth row: TRUTH_SCALARS, then each of TRUTH_AXLES for every axle (axle i of field j at
# len(TRUTH_SCALARS) + j n + i); named and ordered like TruthSample's fields
TRUTH_SCALARS = ("s", "v", "acceleration", "curvature", "cant", "gradient")
TRUTH_AXLES = (
    "axle_curvature", "y", "y_dot", "psi", "psi_dot", "omega_left", "omega_right",
    "creepage_x_left", "creepage_x_right", "creepage_y", "creepage_spin_left",
    "creepage_spin_right", "creepage_resultant_left", "creepage_resultant_right", "force_x_left",
    "force_x_right", "force_y_left", "force_y_right", "normal_force_left", "normal_force_right",
    "wheel_load_left", "wheel_load_right", "flange_force_left", "flange_force_right", "y_q_left",
    "y_q_right", "mu_available_left", "mu_available_right", "slip_speed_left",
    "slip_speed_right",
)  # fmt: skip


TRUTH_OFFSET = len(TRUTH_SCALARS)  # where the per-axle fields start
# the truth's per-axle fields that are zero while the vehicle is at rest
TRUTH_AT_REST = tuple(
    name.startswith(("creepage_", "force_", "slip_speed_")) for name in TRUTH_AXLES
)


def truth_width(n_axles: int) -> int:
    """The length of a truth row of n_axles axles."""
    return len(TRUTH_SCALARS) + len(TRUTH_AXLES) * n_axles
