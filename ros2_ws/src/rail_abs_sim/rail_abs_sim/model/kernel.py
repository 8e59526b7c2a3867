"""The plant's compiled kernel: every equation of a sub-step, over flat arrays of axles.

numba compiles these functions in nopython mode (compile_kernel, at the first call of any; cached
on disk, and scripts/setup.sh warms the cache so that no run pays for compiling). They are the
model's only implementation of the equations that advance the state: Plant (plant.py), the
readable rhs (dynamics.py) and the Python helpers of wheelset.py, contact.py, frames.py,
brake.py and contamination.py call them. Equation numbers are docs/model.md's.

Layout (kernel_data.py builds the arrays):
- P: the vehicle's parameters and derived constants, indexed by the P_* names;
- TRACK[segment, TR_*]: the track's segments; COND[condition, C_*]: the adhesion conditions;
  ALONG, IN_TIME[patch, (start, end, condition)]: the adhesion map's patches and windows;
- ZONES[zone, Z_*], ENERGY and MU0 (flat, per zone, rail, cell) and OWN[wheel, (zone, cell,
  energy)]: the contaminated rail and what each wheel has left in its present cell;
- GEO: axle and pivot positions, offsets in the bogie, the load-transfer matrix (per axle row);
- X[axle, A_*]: each axle's state and what its last evaluation found; S[S_*]: the vehicle's;
- F[axle, F_*]: each wheelset's contact quantities (WheelsetForces' fields, in its order).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

V_MIN = 0.01  # speed floor in creepage denominators (m/s)
FLANGE_SLIDE = 0.01  # slide speed at which the flange friction is fully developed (m/s)
HOLD = -1.0  # a dump/hold valve's target while it holds (brake.HOLD)
LAW_LINEAR, LAW_POLACH, LAW_SHE = 0, 1, 2
LAWS = ("linear", "polach", "she")
_HALF_PI = 0.5 * math.pi
_GOLDEN_STEP = (3.0 - math.sqrt(5.0)) / 2.0  # golden-section fraction of an interval
_SQRT_EPS = math.sqrt(2.2e-16)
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


class _Kernel:
    """A kernel function until the kernel is compiled: its first call compiles them all."""

    def __init__(self, function: Any) -> None:
        self.function = function
        self.compiled: Any = None  # its numba dispatcher, once compile_kernel has run
        self.__name__ = function.__name__
        self.__doc__ = function.__doc__

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        if self.compiled is None:
            compile_kernel()
        return self.compiled(*args, **kwargs)


def _jit(function: Any) -> Any:
    """Mark a kernel function (compile_kernel compiles it with the others)."""
    return _Kernel(function)


def compile_kernel() -> None:
    """Bind every kernel function of this module to its numba dispatcher, nopython and cached on
    disk (numba then compiles each on its first call, or loads it from the cache). The first
    call of any kernel function does it; a process that never calls one never imports numba."""
    from numba import njit  # noqa: PLC0415  (0.4 s to import: only where the kernel runs)

    for name, value in list(globals().items()):
        if isinstance(value, _Kernel):
            value.compiled = globals()[name] = njit(cache=True, nogil=True)(value.function)


# ------------------------------------------------------------------ small helpers


@_jit
def pymax(a: float, b: float) -> float:
    """Python's max(a, b) (the first of equals)."""
    return b if b > a else a


@_jit
def pymin(a: float, b: float) -> float:
    """Python's min(a, b) (the first of equals)."""
    return b if b < a else a


@_jit
def sign(x: float) -> float:
    """-1, 0 or +1."""
    return float((x > 0.0) - (x < 0.0))


# ------------------------------------------------------------------ adhesion and contact


@_jit
def falling_friction(mu0: float, A: float, B: float, slip_speed: float) -> float:
    """mu(w) = mu0 ((1 - A) exp(-B w) + A) at the slip speed w (m/s) (Polach 2005, eq. 13)."""
    return mu0 * ((1.0 - A) * math.exp(-B * slip_speed) + A)


@_jit
def she_factor(f_lin: float, mu_n: float) -> float:
    """Shen-Hedrick-Elkins saturation factor F_sat/F_lin for the linear resultant f_lin."""
    if mu_n <= 0.0:
        return 0.0
    u = f_lin / mu_n
    if u <= 3.0:
        return 1.0 - u / 3.0 + u * u / 27.0
    return 1.0 / u


@_jit
def polach_factor(f_lin: float, mu_n: float, kA: float, kS: float) -> float:
    """Polach (2005) saturation factor F/F_lin, with eps = pi F_lin / (4 mu N)."""
    if mu_n <= 0.0:
        return 0.0
    eps = _HALF_PI * 0.5 * f_lin / mu_n
    if eps < 1e-9:
        return 0.5 * (kA + kS)
    ka_eps = kA * eps
    return (ka_eps / (1.0 + ka_eps * ka_eps) + math.atan(kS * eps)) / (2.0 * eps)


@_jit
def saturation_factor(law: int, f_lin: float, mu_n: float, kA: float, kS: float) -> float:
    """q = F_sat / F_lin of the law (LAW_*), eqs (15)-(19)."""
    if law == LAW_POLACH:
        return polach_factor(f_lin, mu_n, kA, kS)
    if law == LAW_SHE:
        return she_factor(f_lin, mu_n)
    return 1.0


@_jit
def spin_bound(mu_n: float, normal: float, spin_arm: float, wheel_load: float) -> float:
    """The spin moment's full-slip bound mu N l_sp (N / N0)^(1/3) (N m), eq (H6)."""
    if normal <= 0.0:
        return 0.0
    return mu_n * spin_arm * (normal / wheel_load) ** (1.0 / 3.0)


@_jit
def spin_moment(law: int, moment: float, mu_n: float, normal: float, arm: float, load: float):
    """The spin moment (N m) within its full-slip bound, eq (H6); `linear` saturates nothing."""
    if law == LAW_LINEAR:
        return moment
    bound = spin_bound(mu_n, normal, arm, load)
    return pymax(-bound, pymin(moment, bound))


@_jit
def peak_coefficient(
    log_gx: float, law: int, mu0: float, A: float, B: float, kA: float, kS: float, V: float,
    normal: float, f11: float, fy_lin: float,
) -> float:  # fmt: skip
    """|Fx| / N of the saturated, falling-friction curve at creepage 10^log_gx, the lateral
    linear force fy_lin held (peak_point's objective)."""
    gx = 10.0**log_gx
    fx_lin = f11 * gx
    mu_n = mu0 * ((1.0 - A) * math.exp(-B * (gx * V)) + A) * normal
    q = saturation_factor(law, math.hypot(fx_lin, fy_lin), mu_n, kA, kS)
    return q * fx_lin / normal


@_jit
def peak_point(
    law: int, mu0: float, A: float, B: float, kA: float, kS: float, V: float, normal: float,
    f11: float, fy_lin: float,
) -> tuple[float, float]:  # fmt: skip
    """(The largest |Fx| / N the contact can give at speed V, the creepage gx of that peak):
    Brent's search (1973, ch. 5; scipy's fminbound) on log10(gx) in [-5, 0], where the curve
    rises to its peak and falls beyond it; a locked wheel's where that is higher."""
    if normal <= 0.0:
        return 0.0, 0.0
    a, b = -5.0, 0.0
    x = w = v = a + _GOLDEN_STEP * (b - a)
    fx = fw = fv = -peak_coefficient(x, law, mu0, A, B, kA, kS, V, normal, f11, fy_lin)
    d = e = 0.0
    while True:
        m = 0.5 * (a + b)
        tol1 = _SQRT_EPS * abs(x) + PEAK_XTOL / 3.0
        tol2 = 2.0 * tol1
        if abs(x - m) <= tol2 - 0.5 * (b - a):
            break
        golden = True
        if abs(e) > tol1:  # a parabola through x, w and v
            r = (x - w) * (fx - fv)
            q = (x - v) * (fx - fw)
            p = (x - v) * q - (x - w) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            e_prev, e = e, d
            if abs(p) < abs(0.5 * q * e_prev) and q * (a - x) < p < q * (b - x):
                d = p / q
                u = x + d
                if u - a < tol2 or b - u < tol2:
                    d = tol1 if x < m else -tol1
                golden = False
        if golden:
            e = (b - x) if x < m else (a - x)
            d = _GOLDEN_STEP * e
        u = x + (d if abs(d) >= tol1 else math.copysign(tol1, d))
        fu = -peak_coefficient(u, law, mu0, A, B, kA, kS, V, normal, f11, fy_lin)
        if fu <= fx:
            if u < x:
                b = x
            else:
                a = x
            v, fv, w, fw, x, fx = w, fw, x, fx, u, fu
        else:
            if u < x:
                a = u
            else:
                b = u
            if fu <= fw or w == x:
                v, fv, w, fw = w, fw, u, fu
            elif fu <= fv or v in (x, w):
                v, fv = u, fu
    peak = -fx
    locked = peak_coefficient(0.0, law, mu0, A, B, kA, kS, V, normal, f11, fy_lin)
    if peak >= locked:
        return peak, 10.0**x
    return locked, 1.0


@_jit
def flange(
    P: np.ndarray, penetration: float, rate: float, slide: float, along_rail: float
) -> tuple[float, float, float, float, float]:
    """(N_f, lateral, longitudinal, vertical force on the wheel (N), the regularised slide
    speed (m/s)) of the left wheel's flange; the right wheel's with its penetration, rate and
    lateral slide mirrored. penetration: y - y_f (m); along_rail: the flange contact's slide
    along the track, V - (r + dr_f) omega (m/s), eqs (F1)-(F4)."""
    if penetration <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, FLANGE_SLIDE
    normal = P[P_K_F] * penetration + P[P_C_F] * rate  # eq (F1)
    if normal <= 0.0:  # the damper never pulls the wheel onto the rail
        return 0.0, 0.0, 0.0, 0.0, FLANGE_SLIDE
    cos_g, sin_g = P[P_COS_G], P[P_SIN_G]
    along = slide * cos_g  # the contact's slide down the flange, up positive (m/s)
    speed = math.sqrt(along * along + along_rail * along_rail + FLANGE_SLIDE * FLANGE_SLIDE)
    friction = -P[P_MU_F] * normal / speed  # eq (F2): Coulomb, per m/s of each slide component
    up = friction * along  # up the flange
    lateral = -normal * sin_g + up * cos_g  # eq (F3): the normal pushes the wheel inward
    vertical = normal * cos_g + up * sin_g  # eq (F4)
    return normal, lateral, friction * along_rail, vertical, speed


@_jit
def wheelset_forces(
    P: np.ndarray, cond: np.ndarray, scale_l: float, scale_r: float, V: float, kappa: float,
    cant: float, y: float, y_dot: float, psi: float, psi_dot: float, omega_l: float,
    omega_r: float, load_transfer: float, y_ref: float, body_lateral: float, out: np.ndarray,
) -> None:  # fmt: skip
    """Creepages, wheel loads, flange and saturated creep forces of one wheelset (eqs 1-19,
    F1-F4, H6) into out (F_*). cond: the condition's row (C_*) under both wheels; scale_l,
    scale_r: each wheel's factor on its mu(w) (a contaminated cell's, 1 elsewhere)."""
    a = P[P_A]
    v_ref = V if V > V_MIN else V_MIN
    inv_v = 1.0 / v_ref
    cos_d, sin_d = P[P_COS_D], P[P_SIN_D]
    r_l = P[P_R0] + P[P_CONICITY] * y  # section 3: rolling radii
    r_r = P[P_R0] - P[P_CONICITY] * y
    # slip velocities, numerators of eqs (1)-(6)
    vx_l = V * (1.0 - a * kappa) - a * psi_dot - r_l * omega_l  # eq (4)
    vx_r = V * (1.0 + a * kappa) + a * psi_dot - r_r * omega_r  # eq (1)
    vy = y_dot - V * psi  # eqs (2), (5)
    yaw_abs = (psi_dot + V * kappa) * cos_d
    gx_l, gx_r, gy = vx_l * inv_v, vx_r * inv_v, vy * inv_v
    gsp_l = (-omega_l * sin_d + yaw_abs) * inv_v  # eq (6)
    gsp_r = (omega_r * sin_d + yaw_abs) * inv_v  # eq (3)
    # eqs (13)-(14), quasi-static, with the suspension's and the body's roll moments
    u_lat = P[P_G] * cant * sign(kappa) - V * V * kappa
    gyro = P[P_I_Y] * 0.5 * (omega_l + omega_r) * (psi_dot + V * kappa)
    suspension = -P[P_K_Y] * (y - y_ref) - P[P_C_Y] * y_dot
    roll = (
        P[P_ROLL_HEIGHT] * P[P_AXLE_MASS] * u_lat - gyro + P[P_R0] * suspension
        + P[P_H_BODY] * body_lateral
    )  # fmt: skip
    half = 0.5 * (P[P_AXLE_LOAD] + load_transfer)
    half_diff = 0.5 * roll / a
    half_diff = -half if half_diff < -half else pymin(half_diff, half)  # a wheel lifts at 0
    load_l, load_r = half + half_diff, half - half_diff
    n_l, n_r = load_l, load_r
    flange_l = flange_r = flange_y_l = flange_y_r = flange_x_l = flange_x_r = 0.0
    slide_l = slide_r = FLANGE_SLIDE
    if P[P_FLANGE] != 0.0:
        dr_f, clearance = P[P_DR_F], P[P_CLEARANCE]
        flange_l, flange_y_l, flange_x_l, flange_q, slide_l = flange(
            P, y - clearance, y_dot, vy, vx_l - dr_f * omega_l
        )
        n_l = load_l - flange_q if flange_q < load_l else 0.0
        flange_r, flange_y_r, flange_x_r, flange_q, slide_r = flange(
            P, -y - clearance, -y_dot, -vy, vx_r - dr_f * omega_r
        )
        flange_y_r = -flange_y_r  # mirrored: the right flange pushes left
        n_r = load_r - flange_q if flange_q < load_r else 0.0
    # Kalker linear, Garg & Dukkipati: force on the wheel
    f11, f22, f23, f33 = P[P_F11], P[P_F22], P[P_F23], P[P_F33]
    lin_fx_l, lin_fx_r = -f11 * gx_l, -f11 * gx_r
    lin_fy_l = -f22 * gy - f23 * gsp_l
    lin_fy_r = -f22 * gy - f23 * gsp_r
    # eqs (15)-(19): falling friction at the slip speed, then saturation
    w_l, w_r = math.hypot(vx_l, vy), math.hypot(vx_r, vy)
    mu0, A, B = cond[C_MU0], cond[C_A], cond[C_B]
    mu_l = falling_friction(mu0, A, B, w_l) * scale_l
    mu_r = falling_friction(mu0, A, B, w_r) * scale_r
    law = int(P[P_LAW])
    kA, kS = cond[C_KA], cond[C_KS]
    q_l = saturation_factor(law, math.hypot(lin_fx_l, lin_fy_l), mu_l * n_l, kA, kS)
    q_r = saturation_factor(law, math.hypot(lin_fx_r, lin_fy_r), mu_r * n_r, kA, kS)
    fx_l, fy_l = q_l * lin_fx_l, q_l * lin_fy_l
    fx_r, fy_r = q_r * lin_fx_r, q_r * lin_fy_r
    arm, load = P[P_SPIN_ARM], P[P_WHEEL_LOAD]
    mz_l = spin_moment(law, q_l * (f23 * gy - f33 * gsp_l), mu_l * n_l, n_l, arm, load)
    mz_r = spin_moment(law, q_r * (f23 * gy - f33 * gsp_r), mu_r * n_r, n_r, arm, load)
    # eqs (9)-(12): projection onto the track frame (small yaw)
    fyh_l, fyh_r = fy_l * cos_d, fy_r * cos_d
    FY_l, FY_r = psi * fx_l + fyh_l, psi * fx_r + fyh_r
    # Y/Q: the lateral force each wheel puts on its rail, outward positive, over its load
    y_l = n_l * sin_d - FY_l - flange_y_l
    y_r = n_r * sin_d + FY_r + flange_y_r
    y_q_l = y_l / load_l if load_l > 0.0 else 0.0
    y_q_r = y_r / load_r if load_r > 0.0 else 0.0
    values = (
        gx_l, gx_r, gy, gsp_l, gsp_r, fx_l, fx_r, fy_l, fy_r, mz_l, mz_r,
        fx_l - psi * fyh_l, fx_r - psi * fyh_r, FY_l, FY_r,
        n_l, n_r, mu_l, mu_r, w_l, w_r, q_l, q_r, r_l, r_r,
        load_l, load_r, flange_l, flange_r, flange_y_l, flange_y_r,
        flange_x_l, flange_x_r, slide_l, slide_r, y_q_l, y_q_r,
    )  # fmt: skip
    for j in range(N_FORCES):
        out[j] = values[j]


@_jit
def yaw_moment(f: np.ndarray, a: float, cos_d: float) -> float:
    """The creep and flange forces' yaw moment on the wheelset,
    a (Fx_r + Fxf_r - Fx_l - Fxf_l) + (Mz_l + Mz_r) cos(delta) (N m)."""
    return (
        a * (f[F_FX_R] + f[F_FLANGE_X_R] - f[F_FX_L] - f[F_FLANGE_X_L])
        + (f[F_MZ_L] + f[F_MZ_R]) * cos_d
    )


@_jit
def spin_torques(f: np.ndarray, sin_d: float, dr_f: float) -> tuple[float, float]:
    """The contact torques on each wheel's spin, positive spinning it up (N m): -r Fx, the
    flange's -(r + dr_f) Fxf and the spin moment's part about the axle."""
    r_l, r_r = f[F_R_L], f[F_R_R]
    return (
        -r_l * f[F_FX_L] - (r_l + dr_f) * f[F_FLANGE_X_L] - f[F_MZ_L] * sin_d,
        -r_r * f[F_FX_R] - (r_r + dr_f) * f[F_FLANGE_X_R] + f[F_MZ_R] * sin_d,
    )


@_jit
def longitudinal_force(f: np.ndarray, kappa: float, a: float, cos_d: float) -> float:
    """The wheelset's force on the vehicle along the track (N): sum FX, the flanges' friction
    along the rail and kappa times the yaw moment (section 6)."""
    return (
        f[F_FXT_L] + f[F_FXT_R] + f[F_FLANGE_X_L] + f[F_FLANGE_X_R]
        + kappa * yaw_moment(f, a, cos_d)
    )  # fmt: skip


@_jit
def lateral_force(f: np.ndarray, sin_d: float) -> float:
    """Every rail force on the wheelset across the track (N): creep, the tread normal forces'
    lateral parts at the contact angle, and the flanges."""
    return (
        f[F_FYT_L] + f[F_FYT_R] + sin_d * (f[F_N_R] - f[F_N_L]) + f[F_FLANGE_Y_L]
        + f[F_FLANGE_Y_R]
    )  # fmt: skip


@_jit
def flange_damping(P: np.ndarray, f: np.ndarray) -> float:
    """-d(flange force)/d(y_dot) of a wheelset in flange contact (N s/m): the damper's part and
    the friction's secant slope, mu_f N_f / slide speed; 0 off the flange."""
    if f[F_FLANGE_L] == 0.0 and f[F_FLANGE_R] == 0.0:
        return 0.0
    secant = f[F_FLANGE_L] / f[F_SLIDE_L] + f[F_FLANGE_R] / f[F_SLIDE_R]  # eq (F2)
    return secant * P[P_MU_F] * P[P_COS_G] * P[P_COS_G] + P[P_C_F] * P[P_SIN_G]


@_jit
def lateral_yaw_accelerations(
    P: np.ndarray, V: float, V_dot: float, kappa: float, cant: float, dkappa_ds: float,
    dcant_ds: float, y: float, y_dot: float, psi: float, psi_dot: float, spin: float,
    rail_lateral: float, yaw_creep: float, y_ref: float, psi_ref: float, body_lateral: float,
) -> tuple[float, float]:  # fmt: skip
    """(y_dd, psi_dd) of the force-based form, eqs (7)-(8) (lateral.py's docstring)."""
    kap_sign = sign(kappa)
    f_curve = P[P_AXLE_MASS] * (P[P_G] * cant * kap_sign - V * V * kappa)
    f_y = (
        rail_lateral - P[P_K_Y] * (y - y_ref) - P[P_C_Y] * y_dot + f_curve + body_lateral
    )  # eq (7)
    m_z = (
        yaw_creep
        - P[P_K_PSI] * (psi - psi_ref)
        - P[P_C_PSI] * psi_dot
        - P[P_I_Z] * (V_dot * kappa + V * V * dkappa_ds)
        - P[P_I_Y] * spin * (P[P_CONICITY] * y_dot / P[P_A] - kap_sign * V * dcant_ds)
    )  # eq (8)
    return f_y / P[P_M_WHEELSET], m_z / P[P_I_Z]


# ------------------------------------------------------------------ brake


@_jit
def actuator_step(P: np.ndarray, pressure: float, command: float, h: float) -> float:
    """Advance the cylinder pressure by h toward `command`: exact lag, then rate limit, bounds
    (section 7)."""
    p_max = P[P_P_MAX]
    target = pymin(pymax(command, 0.0), p_max)
    filling = target > pressure
    tau = P[P_TAU_FILL] if filling else P[P_TAU_VENT]
    lagged = target + (pressure - target) * math.exp(-h / tau)
    max_change = (P[P_RATE_FILL] if filling else P[P_RATE_VENT]) * h
    change = pymin(pymax(lagged - pressure, -max_change), max_change)
    return pymin(pymax(pressure + change, 0.0), p_max)


@_jit
def cylinder_step(P: np.ndarray, pressure: float, target: float, h: float) -> float:
    """Advance one cylinder by h: toward its target (actuator_step), or held (HOLD), less the
    leak."""
    if target == HOLD:
        return pymax(pressure - P[P_HOLD_LEAK] * h, 0.0)
    return actuator_step(P, pressure, target, h)


@_jit
def pressure_rate(P: np.ndarray, pressure: float, command: float) -> float:
    """dp/dt of the same actuator without dead time (the readable rhs form)."""
    target = pymin(pymax(command, 0.0), P[P_P_MAX])
    filling = target > pressure
    rate = (target - pressure) / (P[P_TAU_FILL] if filling else P[P_TAU_VENT])
    limit = P[P_RATE_FILL] if filling else P[P_RATE_VENT]
    return pymin(pymax(rate, -limit), limit)


# ------------------------------------------------------------------ track and adhesion


@_jit
def segment_index(starts: np.ndarray, s: float) -> int:
    """bisect_right(starts, s) - 1, at least 0."""
    lo, hi = 0, starts.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if s < starts[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo - 1 if lo > 0 else 0


@_jit
def track_at(TRACK: np.ndarray, s: float) -> tuple[float, float, float, float, float]:
    """(kappa, phi0, theta, dkappa/ds, dphi0/ds) at s (track.py's geometry)."""
    i = segment_index(TRACK[:, TR_START], s)
    seg = TRACK[i]
    if seg[TR_CLOTHOID] == 0.0 or s >= seg[TR_START] + seg[TR_LENGTH]:
        return seg[TR_KAPPA], seg[TR_CANT], seg[TR_GRADIENT], 0.0, 0.0
    dk = (seg[TR_KAPPA] - seg[TR_K0]) / seg[TR_LENGTH]
    dc = (seg[TR_CANT] - seg[TR_C0]) / seg[TR_LENGTH]
    x = s - seg[TR_START]
    return seg[TR_K0] + dk * x, seg[TR_C0] + dc * x, seg[TR_GRADIENT], dk, dc


@_jit
def condition_at(base: int, ALONG: np.ndarray, IN_TIME: np.ndarray, s: float, t: float) -> int:
    """The adhesion map's condition (a COND row) at position s and time t: a time window beats
    a track patch, which beats the base condition."""
    for j in range(IN_TIME.shape[0]):
        if IN_TIME[j, 0] <= t < IN_TIME[j, 1]:
            return int(IN_TIME[j, 2])
    for j in range(ALONG.shape[0]):
        if ALONG[j, 0] <= s < ALONG[j, 1]:
            return int(ALONG[j, 2])
    return base


# ------------------------------------------------------------------ contaminated rail


@_jit
def cleaned_mu0(energy: float, mu0_d: float, mu0_r: float, energy_scale: float) -> float:
    """mu0 of a cell that has taken `energy` (J/m^2), eqs (C3)-(C4)."""
    weight = 1.0 - math.exp(-energy / energy_scale)  # eq (C3)
    return mu0_d + weight * (mu0_r - mu0_d)  # eq (C4)


@_jit
def locate(ZONES: np.ndarray, cell_length: float, s: float) -> tuple[int, int]:
    """(zone, cell) of position s (m); zone -1 outside every zone."""
    n = ZONES.shape[0]
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if s < ZONES[mid, Z_START]:
            hi = mid
        else:
            lo = mid + 1
    i = lo - 1
    if i < 0 or s >= ZONES[i, Z_END]:
        return -1, 0
    cell = int((s - ZONES[i, Z_START]) / cell_length)
    return i, min(cell, int(ZONES[i, Z_CELLS]) - 1)


@_jit
def cell_index(ZONES: np.ndarray, zone: int, rail: int, cell: int) -> int:
    """Where a zone's rail's cell lies in ENERGY and MU0."""
    return int(ZONES[zone, Z_OFFSET]) + rail * int(ZONES[zone, Z_CELLS]) + cell


@_jit
def seen_mu0(
    ZONES: np.ndarray, ENERGY: np.ndarray, MU0: np.ndarray, OWN: np.ndarray,
    energy_scale: float, wheel: int, zone: int, rail: int, cell: int,
) -> float:  # fmt: skip
    """The mu0 a wheel meets in the cell: as the wheels before it left it, without what it has
    cleaned there itself, which lies behind its contact."""
    j = cell_index(ZONES, zone, rail, cell)
    own = OWN[wheel]
    if own[0] != zone or own[1] != cell or own[2] == 0.0:
        return MU0[j]
    return cleaned_mu0(ENERGY[j] - own[2], ZONES[zone, Z_MU0_D], ZONES[zone, Z_MU0_R], energy_scale)


@_jit
def deposit(
    ZONES: np.ndarray, ENERGY: np.ndarray, MU0: np.ndarray, OWN: np.ndarray, cell_len: float,
    width: float, energy_scale: float, wheel: int, zone: int, rail: int, cell: int,
    power: float, h: float,
) -> None:  # fmt: skip
    """A wheel dissipating `power` (W) over the cell for h (s), eqs (C2)-(C4)."""
    if ZONES[zone, Z_CLEANING] == 0.0 or power <= 0.0:
        return
    length = pymin(cell_len, ZONES[zone, Z_END] - ZONES[zone, Z_START] - cell * cell_len)
    added = power * h / (width * length)  # eq (C2)
    own = OWN[wheel]
    before = own[2] if own[0] == zone and own[1] == cell else 0.0
    own[0], own[1], own[2] = zone, cell, before + added
    j = cell_index(ZONES, zone, rail, cell)
    ENERGY[j] += added
    MU0[j] = cleaned_mu0(ENERGY[j], ZONES[zone, Z_MU0_D], ZONES[zone, Z_MU0_R], energy_scale)


# ------------------------------------------------------------------ the vehicle


@_jit
def track_under(P: np.ndarray, TRACK: np.ndarray, GEO: np.ndarray, X: np.ndarray, S: np.ndarray):
    """Each axle's track at s + x_i, its bend from its bogie's pivot (eq (V9)) and the mean sine
    of the axles' gradients (eq (G1)) into X and S."""
    n, s = X.shape[0], S[S_S]
    sin_theta = 0.0
    for i in range(n):
        kappa, cant, theta, dk, dc = track_at(TRACK, s + GEO[G_AXLES, i])
        X[i, A_KAPPA], X[i, A_CANT], X[i, A_THETA] = kappa, cant, theta
        X[i, A_DKAPPA], X[i, A_DCANT] = dk, dc
        sin_theta += math.sin(theta)
    S[S_SIN_THETA] = sin_theta / n


@_jit
def axle_bends(P, GEO, kappas, pivot_kappas, d, theta) -> None:
    """Each axle's bend from its bogie's pivot into d, theta (m, rad), eq (V9): how far the
    track there has bent away from the pivot's tangent and by how much it has turned, the
    curvature varying linearly from the pivot's to the axle's; 0 for free wheelsets."""
    n_bogies, k = int(P[P_N_BOGIES]), int(P[P_AXLES_PER_BOGIE])
    for i in range(kappas.shape[0]):
        if n_bogies == 0:
            d[i] = theta[i] = 0.0
            continue
        d[i], theta[i] = track_offset(pivot_kappas[i // k], kappas[i], GEO[G_OFFSETS, i % k])


@_jit
def track_offset(kappa_pivot: float, kappa_axle: float, x: float) -> tuple[float, float]:
    """(d, theta): how far the track at an axle x ahead of its pivot has bent away from the
    pivot's tangent (m), and by how much it has turned (rad), the curvature varying linearly
    from kappa_pivot to kappa_axle in between (a clothoid; constant in a curve), eq (V9):
      d = x^2 (2 kappa_p + kappa_a) / 6,   theta = x (kappa_p + kappa_a) / 2."""
    return x * x * (2.0 * kappa_pivot + kappa_axle) / 6.0, 0.5 * x * (kappa_pivot + kappa_axle)


@_jit
def bogie_frames(P, GEO, d, theta, ys, psis, frames) -> None:
    """Each bogie frame's (y, psi) from the track at its pivot into frames (m, rad), eq (V8):
    massless, where its wheelsets' primary springs balance the secondary springs to the body,
    which follows the track. With the axles symmetric about the pivot (sum x = 0):
      y_b   = k_y sum e_i / (k k_y + k_s),             e_i = y_i + d_i
      psi_b = (k_psi sum (psi_i + theta_i) + k_y sum x_i e_i) / (k k_psi + k_y sum x^2 + k_s_psi)
    Infinite secondary stiffnesses hold the frame on the tangent."""
    k = int(P[P_AXLES_PER_BOGIE])
    k_y, k_psi = P[P_K_Y], P[P_K_PSI]
    lateral, yaw = P[P_LATERAL_K], P[P_YAW_K]
    for j in range(int(P[P_N_BOGIES])):
        sum_e = sum_xe = sum_psi = 0.0
        for m in range(k):
            i, x = j * k + m, GEO[G_OFFSETS, m]
            e = ys[i] + d[i]
            sum_e += e
            sum_xe += x * e
            sum_psi += psis[i] + theta[i]
        frames[j, 0] = k_y * sum_e / lateral if lateral < math.inf else 0.0
        frames[j, 1] = (k_psi * sum_psi + k_y * sum_xe) / yaw if yaw < math.inf else 0.0


@_jit
def frame_references(P, GEO, d, theta, ys, psis, y_ref, psi_ref) -> None:
    """(y_ref, psi_ref) of every axle into y_ref, psi_ref: where its bogie frame (bogie_frames)
    holds it, relative to the track at the axle, eq (V7): y_b + psi_b x - d, psi_b - theta; the
    track centreline for free wheelsets."""
    n_bogies, k = int(P[P_N_BOGIES]), int(P[P_AXLES_PER_BOGIE])
    if n_bogies == 0:
        for i in range(ys.shape[0]):
            y_ref[i] = psi_ref[i] = 0.0
        return
    frames = np.empty((n_bogies, 2))
    bogie_frames(P, GEO, d, theta, ys, psis, frames)
    for j in range(n_bogies):
        for m in range(k):
            i, x = j * k + m, GEO[G_OFFSETS, m]
            y_ref[i] = frames[j, 0] + frames[j, 1] * x - d[i]
            psi_ref[i] = frames[j, 1] - theta[i]


@_jit
def suspension_references(P: np.ndarray, TRACK: np.ndarray, GEO: np.ndarray, X: np.ndarray, s):
    """Each axle's (y_ref, psi_ref) into X, eqs (V7)-(V9), the pivots' curvature at s + x_p."""
    n, n_bogies = X.shape[0], int(P[P_N_BOGIES])
    pivot_kappas = np.empty(n_bogies)
    for j in range(n_bogies):
        pivot_kappas[j] = track_at(TRACK, s + GEO[G_PIVOTS, j])[0]
    d, theta = np.empty(n), np.empty(n)
    axle_bends(P, GEO, X[:, A_KAPPA], pivot_kappas, d, theta)
    frame_references(P, GEO, d, theta, X[:, A_Y], X[:, A_PSI], X[:, A_Y_REF], X[:, A_PSI_REF])


@_jit
def body_lateral_share(P: np.ndarray, X: np.ndarray) -> float:
    """The lateral force the body passes back to each wheelset (N, positive left), eq (V10):
    the secondary springs' push, k_y sum (y_i - y_ref_i), in equal shares; 0 for free
    wheelsets."""
    if P[P_N_BOGIES] == 0.0:
        return 0.0
    total = 0.0
    for i in range(X.shape[0]):
        total += P[P_K_Y] * (X[i, A_Y] - X[i, A_Y_REF])
    return total / X.shape[0]


@_jit
def resistance(P: np.ndarray, V: float) -> float:
    """Davis running resistance A + B V + C V^2, zero at rest (N)."""
    return P[P_DAVIS_A] + P[P_DAVIS_B] * V + P[P_DAVIS_C] * V * V if V > 0.0 else 0.0


@_jit
def locate_wheels(
    ZONES: np.ndarray, ENERGY: np.ndarray, MU0: np.ndarray, OWN: np.ndarray, P: np.ndarray,
    GEO: np.ndarray, X: np.ndarray, s: float, t: float, ALONG: np.ndarray, IN_TIME: np.ndarray,
) -> None:  # fmt: skip
    """Each axle's condition (the map's at s + x_i and t), its contaminated zone and cell and
    each wheel's factor on the condition's mu(w) there (1 outside the zones) into X."""
    base = int(P[P_BASE])
    for i in range(X.shape[0]):
        x = s + GEO[G_AXLES, i]
        cond = condition_at(base, ALONG, IN_TIME, x, t)
        zone, cell = (-1, 0) if ZONES.shape[0] == 0 else locate(ZONES, P[P_CELL], x)
        scale_l = scale_r = 1.0
        if zone >= 0:
            cond = int(ZONES[zone, Z_LEVEL])
            mu0 = ZONES[zone, Z_MU0_D]
            scale = P[P_ENERGY_SCALE]
            seen_l = seen_mu0(ZONES, ENERGY, MU0, OWN, scale, 2 * i, zone, 0, cell)
            seen_r = seen_mu0(ZONES, ENERGY, MU0, OWN, scale, 2 * i + 1, zone, 1, cell)
            scale_l, scale_r = seen_l / mu0, seen_r / mu0
        X[i, A_COND], X[i, A_ZONE], X[i, A_CELL] = cond, zone, cell
        X[i, A_SCALE_L], X[i, A_SCALE_R] = scale_l, scale_r


@_jit
def forces_with(P, COND, GEO, X, S, F, fx: np.ndarray) -> None:
    """Every wheelset's forces at the present state into F, with the load transfer of the
    axles' longitudinal forces fx (eqs (V1)-(V6), through the transfer matrix)."""
    n = X.shape[0]
    V, body = S[S_V], S[S_BODY]
    for i in range(n):
        transfer = 0.0
        if n > 1:
            for j in range(n):
                transfer += GEO[G_TRANSFER + i, j] * fx[j]
        x = X[i]
        wheelset_forces(
            P, COND[int(x[A_COND])], x[A_SCALE_L], x[A_SCALE_R], V, x[A_KAPPA], x[A_CANT],
            x[A_Y], x[A_YD], x[A_PSI], x[A_PSID], x[A_WL], x[A_WR], transfer, x[A_Y_REF], body,
            F[i],
        )  # fmt: skip


@_jit
def evaluate(P, TRACK, COND, ALONG, IN_TIME, ZONES, ENERGY, MU0, OWN, GEO, X, S, F) -> None:
    """Forces at the present state, each axle on the track and the adhesion at its own position
    s + x_i; the load transfer of these very forces by one fixed-point pass from the last ones;
    then the vehicle's acceleration, eqs (20)-(21) restated."""
    s, n = S[S_S], X.shape[0]
    track_under(P, TRACK, GEO, X, S)
    locate_wheels(ZONES, ENERGY, MU0, OWN, P, GEO, X, s, S[S_T], ALONG, IN_TIME)
    suspension_references(P, TRACK, GEO, X, s)
    S[S_BODY] = body_lateral_share(P, X)
    a, cos_d = P[P_A], P[P_COS_D]
    if n == 1:
        forces_with(P, COND, GEO, X, S, F, X[:, A_FX])
    else:
        forces_with(P, COND, GEO, X, S, F, X[:, A_FX].copy())
        fx = np.empty(n)
        for i in range(n):
            fx[i] = longitudinal_force(F[i], X[i, A_KAPPA], a, cos_d)
        forces_with(P, COND, GEO, X, S, F, fx)
    if S[S_STOPPED] != 0.0:
        S[S_V_DOT] = 0.0
        return
    total = 0.0
    for i in range(n):
        fx_i = longitudinal_force(F[i], X[i, A_KAPPA], a, cos_d)
        X[i, A_FX] = fx_i  # the next evaluation's first guess of the load transfer
        total += fx_i
    mass = P[P_VEHICLE_MASS]
    S[S_V_DOT] = (total - mass * P[P_G] * S[S_SIN_THETA] - resistance(P, S[S_V])) / mass


# ------------------------------------------------------------------ one sub-step


@_jit
def spin_dof(
    c_a: float, r_a: float, w_a: float, c_b: float, r_b: float, w_b: float, omega: float,
    creep_torque: float, t_brake: float, inertia: float, h: float, v_ref: float,
) -> tuple[float, float, float, float, bool]:  # fmt: skip
    """Linearised implicit Euler of one spin equation with stick logic (eqs (22)-(23)).

    (c, r, omega_w) of the wheels on this spin degree of freedom (c = 0 for none), c the secant
    creep damping q f11 / V (N s/m). Returns (C_r, C_V, alpha, beta, free): d_omega = alpha +
    beta dV, and the vehicle sees dF = -C_V dV + C_r d_omega."""
    if omega <= 0.0 and creep_torque <= t_brake:
        return 0.0, 0.0, 0.0, 0.0, False  # locked and sticking
    c_r = c_a * r_a + c_b * r_b
    c_rr = c_a * r_a * r_a + c_b * r_b * r_b
    c_v = (c_a * r_a * w_a + c_b * r_b * w_b) / v_ref
    c_rv = (c_a * r_a * r_a * w_a + c_b * r_b * r_b * w_b) / v_ref
    denom = inertia + h * c_rr
    return c_r, c_v, h * (creep_torque - t_brake) / denom, h * c_rv / denom, True


@_jit
def spin_plans(P: np.ndarray, X: np.ndarray, F: np.ndarray, h: float, v_ref: float) -> np.ndarray:
    """Per axle and spin degree of freedom (solid axle: one; else left, right): (C_r, C_V,
    alpha, beta, free) of spin_dof."""
    n = X.shape[0]
    plans = np.zeros((n, 2, 5))
    f11, gain, inertia = P[P_F11], P[P_BRAKE_GAIN], P[P_I_Y]
    for i in range(n):
        f = F[i]
        t_brake = X[i, A_P] * gain  # eq (24)
        c_l, r_l, w_l = f[F_Q_L] * f11 / v_ref, f[F_R_L], X[i, A_WL]
        c_r, r_r, w_r = f[F_Q_R] * f11 / v_ref, f[F_R_R], X[i, A_WR]
        tq_l, tq_r = spin_torques(f, P[P_SIN_D], P[P_DR_F])  # positive spin-up
        if P[P_SOLID_AXLE] != 0.0:  # eqs (22) + (23) on one axle
            omega = 0.5 * (w_l + w_r)
            plan = spin_dof(c_l, r_l, w_l, c_r, r_r, w_r, omega, tq_l + tq_r, t_brake, inertia,
                            h, v_ref)  # fmt: skip
            _store_plan(plans, i, 0, plan)
            continue
        for side in range(2):
            c, r, w, tq = (c_l, r_l, w_l, tq_l) if side == 0 else (c_r, r_r, w_r, tq_r)
            plan = spin_dof(c, r, w, 0.0, 0.0, 0.0, w, tq, 0.5 * t_brake, 0.5 * inertia, h, v_ref)
            _store_plan(plans, i, side, plan)
    return plans


@_jit
def _store_plan(plans: np.ndarray, i: int, side: int, plan) -> None:
    plans[i, side, 0], plans[i, side, 1] = plan[0], plan[1]
    plans[i, side, 2], plans[i, side, 3] = plan[2], plan[3]
    plans[i, side, 4] = 1.0 if plan[4] else 0.0


@_jit
def lateral_substep(P: np.ndarray, X: np.ndarray, S: np.ndarray, F: np.ndarray, h, v_ref):
    """Lateral and yaw: velocities implicit in their creep damping, then positions."""
    V, V_dot, body = S[S_V], S[S_V_DOT], S[S_BODY]
    a, cos_d, sin_d = P[P_A], P[P_COS_D], P[P_SIN_D]
    for i in range(X.shape[0]):
        x, f = X[i], F[i]
        ydd, psidd = lateral_yaw_accelerations(
            P, V, V_dot, x[A_KAPPA], x[A_CANT], x[A_DKAPPA], x[A_DCANT], x[A_Y], x[A_YD],
            x[A_PSI], x[A_PSID], 0.5 * (x[A_WL] + x[A_WR]), lateral_force(f, sin_d),
            yaw_moment(f, a, cos_d), x[A_Y_REF], x[A_PSI_REF], body,
        )  # fmt: skip
        q_sum = f[F_Q_L] + f[F_Q_R]  # -d(force)/d(velocity): secant creep damping and dampers
        damp_y = (q_sum * P[P_LAT_SLOPE] / v_ref + P[P_C_Y] + flange_damping(P, f)) / P[
            P_M_WHEELSET
        ]
        damp_psi = (q_sum * P[P_YAW_SLOPE] / v_ref + P[P_C_PSI]) / P[P_I_Z]
        x[A_YD] += h * ydd / (1.0 + h * damp_y)
        x[A_PSID] += h * psidd / (1.0 + h * damp_psi)
        x[A_Y] += h * x[A_YD]
        x[A_PSI] += h * x[A_PSID]


@_jit
def cylinders(P: np.ndarray, X: np.ndarray, h: float, oracle: bool) -> None:
    """Each cylinder over h toward its target (X's A_TARGET), exact lag. The oracle's (oracle):
    at the lesser of the pressure the target alone gives it and its cap, nothing vented."""
    for i in range(X.shape[0]):
        x = X[i]
        if oracle:
            x[A_UNHELD] = cylinder_step(P, x[A_UNHELD], x[A_TARGET], h)
            x[A_P] = pymin(x[A_UNHELD], x[A_CAP])
            continue
        before = x[A_P]
        after = cylinder_step(P, before, x[A_TARGET], h)
        x[A_P] = after
        if after < before:
            x[A_VENTED] += before - after


@_jit
def clean(ZONES, ENERGY, MU0, OWN, P, X, F, h) -> None:
    """Each wheel on a contaminated cell leaves there the energy it dissipates over h (s) at
    the sub-step's start, eqs (C1)-(C2)."""
    for i in range(X.shape[0]):
        zone, cell = int(X[i, A_ZONE]), int(X[i, A_CELL])
        if zone >= 0:
            f = F[i]
            power_l = math.hypot(f[F_FX_L], f[F_FY_L]) * f[F_W_L]  # eq (C1)
            power_r = math.hypot(f[F_FX_R], f[F_FY_R]) * f[F_W_R]
            cell_len, width, scale = P[P_CELL], P[P_CONTACT_WIDTH], P[P_ENERGY_SCALE]
            deposit(ZONES, ENERGY, MU0, OWN, cell_len, width, scale, 2 * i, zone, 0, cell,
                    power_l, h)  # fmt: skip
            deposit(ZONES, ENERGY, MU0, OWN, cell_len, width, scale, 2 * i + 1, zone, 1, cell,
                    power_r, h)  # fmt: skip


@_jit
def turn(X: np.ndarray, spins: np.ndarray, h: float) -> None:
    """The axles' angles over h of turning (trapezoidal) from spins (rad/s) at its start."""
    for i in range(X.shape[0]):
        X[i, A_ANGLE] += 0.5 * h * (spins[i] + 0.5 * (X[i, A_WL] + X[i, A_WR]))


@_jit
def stop(P, TRACK, COND, ALONG, IN_TIME, ZONES, ENERGY, MU0, OWN, GEO, X, S, F, h, V, V_new):
    """The vehicle comes to rest inside this sub-step; the wheels stop with it."""
    fraction = V / (V - V_new) if V_new < V else 0.0
    S[S_STOP_FRACTION] = fraction
    S[S_S] += 0.5 * V * fraction * h
    S[S_V] = 0.0
    S[S_T] += h
    for i in range(X.shape[0]):
        X[i, A_WL] = X[i, A_WR] = X[i, A_YD] = X[i, A_PSID] = 0.0
    S[S_STOPPED] = 1.0
    S[S_STOP_TIME] = S[S_T] - h + fraction * h
    evaluate(P, TRACK, COND, ALONG, IN_TIME, ZONES, ENERGY, MU0, OWN, GEO, X, S, F)


@_jit
def substep(
    P, TRACK, COND, ALONG, IN_TIME, ZONES, ENERGY, MU0, OWN, GEO, X, S, F, h: float,
    oracle: bool,
) -> int:  # fmt: skip
    """One sub-step h of the semi-implicit scheme (docs/model.md section 10): the cylinders,
    the cleaning, the spin and speed equations implicit in the creep forces (an arrow-shaped
    system solved by elimination), lateral and yaw implicit in their damping, the stop."""
    cylinders(P, X, h, oracle)
    if S[S_STOPPED] != 0.0:
        S[S_T] += h
        evaluate(P, TRACK, COND, ALONG, IN_TIME, ZONES, ENERGY, MU0, OWN, GEO, X, S, F)
        return STATUS_OK
    if ZONES.shape[0] > 0:
        clean(ZONES, ENERGY, MU0, OWN, P, X, F, h)
    n = X.shape[0]
    V = S[S_V]
    v_ref = V if V > V_MIN else V_MIN
    plans = spin_plans(P, X, F, h, v_ref)
    # vehicle equation, implicit in the creep forces: M dV = h (F0 + G - C_V dV + C_r d_omega)
    mass = P[P_VEHICLE_MASS]
    force0 = 0.0
    for i in range(n):
        force0 += X[i, A_FX]
    rhs_v = force0 + (-mass * P[P_G] * S[S_SIN_THETA] - resistance(P, V))
    lhs_v = mass
    dofs = 1 if P[P_SOLID_AXLE] != 0.0 else 2
    for i in range(n):
        for side in range(dofs):
            c_r, c_v, alpha, beta = (
                plans[i, side, 0],
                plans[i, side, 1],
                plans[i, side, 2],
                plans[i, side, 3],
            )
            rhs_v += c_r * alpha
            lhs_v += h * (c_v - c_r * beta)
    dV = h * rhs_v / lhs_v
    V_new = V + dV
    lateral_substep(P, X, S, F, h, v_ref)
    spins = np.empty(n)
    for i in range(n):
        spins[i] = 0.5 * (X[i, A_WL] + X[i, A_WR])
    if V_new <= 0.0:
        stop(P, TRACK, COND, ALONG, IN_TIME, ZONES, ENERGY, MU0, OWN, GEO, X, S, F, h, V, V_new)
        turn(X, spins, h * S[S_STOP_FRACTION])
        return STATUS_OK
    for i in range(n):
        x = X[i]
        if dofs == 1:
            alpha, beta, free = plans[i, 0, 2], plans[i, 0, 3], plans[i, 0, 4] != 0.0
            omega = x[A_WL] + alpha + beta * dV if free else 0.0
            omega = pymax(omega, 0.0)  # the brake never turns a wheel backwards: lock
            x[A_WL] = x[A_WR] = omega
            continue
        for side in range(2):
            alpha, beta, free = plans[i, side, 2], plans[i, side, 3], plans[i, side, 4] != 0.0
            col = A_WL if side == 0 else A_WR
            x[col] = pymax(x[col] + alpha + beta * dV, 0.0) if free else 0.0
    S[S_S] += 0.5 * h * (V + V_new)
    S[S_V] = V_new
    S[S_T] += h
    turn(X, spins, h)
    evaluate(P, TRACK, COND, ALONG, IN_TIME, ZONES, ENERGY, MU0, OWN, GEO, X, S, F)
    if V_new < V_MIN:
        # Below V_MIN the creepages are regularised (v_ref = V_MIN) and the creep forces stiff:
        # those of the new state, explicit, pointed forward while V still fell. The acceleration
        # is then the one the implicit step applied; above V_MIN, that of the new state's forces.
        S[S_V_DOT] = dV / h
    if not (math.isfinite(S[S_V]) and math.isfinite(S[S_S])):
        return STATUS_NON_FINITE
    return STATUS_OK


@_jit
def advance(
    P, TRACK, COND, ALONG, IN_TIME, ZONES, ENERGY, MU0, OWN, GEO, X, S, F, h: float,
    n_sub: int, oracle: bool, turns: np.ndarray,
) -> int:  # fmt: skip
    """n_sub sub-steps of h. turns[j] records sub-step j's (t0, t1, axle angles after it) while
    the axles turn (t0 = nan where they did not), for the toothed wheels."""
    n = X.shape[0]
    for j in range(n_sub):
        moving = S[S_STOPPED] == 0.0
        status = substep(P, TRACK, COND, ALONG, IN_TIME, ZONES, ENERGY, MU0, OWN, GEO, X, S, F,
                         h, oracle)  # fmt: skip
        if status != STATUS_OK:
            return status
        turns[j, 0] = math.nan
        if moving:
            t1 = S[S_STOP_TIME] if S[S_STOPPED] != 0.0 else S[S_T]
            span = h * S[S_STOP_FRACTION] if S[S_STOPPED] != 0.0 else h
            turns[j, 0], turns[j, 1] = t1 - span, t1
            for i in range(n):
                turns[j, 2 + i] = X[i, A_ANGLE]
    return STATUS_OK


# ------------------------------------------------------------------ the readable form


@_jit
def spin_rate(omega: float, creep_torque: float, brake: float, inertia: float) -> float:
    """omega_dot with the brake as Coulomb friction: sticks at 0 while creep torque <= brake."""
    if omega > 0.0:
        return (creep_torque - brake) / inertia
    return pymax(creep_torque - brake, 0.0) / inertia


@_jit
def derivatives(
    P, TRACK, COND, ALONG, IN_TIME, ZONES, ENERGY, MU0, OWN, GEO, X, S, F, u: np.ndarray,
    dx: np.ndarray,
) -> None:  # fmt: skip
    """dx/dt of the model at the state in X and S (dynamics.rhs's x; no dead time) into dx:
    eqs (20)-(23) restated, (7)-(8) and the actuator's lag toward u (Pa per axle)."""
    n = X.shape[0]
    for i in range(n):
        X[i, A_FX] = 0.0  # the load transfer's fixed point starts from none
    S[S_STOPPED] = 0.0
    evaluate(P, TRACK, COND, ALONG, IN_TIME, ZONES, ENERGY, MU0, OWN, GEO, X, S, F)
    V, V_dot = S[S_V], S[S_V_DOT]
    dx[0] = V
    dx[1] = V_dot if (V > 0.0 or V_dot > 0.0) else 0.0
    a, cos_d, sin_d, inertia = P[P_A], P[P_COS_D], P[P_SIN_D], P[P_I_Y]
    for i in range(n):
        x, f, base = X[i], F[i], 2 + 7 * i
        t_brake = x[A_P] * P[P_BRAKE_GAIN]  # eq (24)
        tq_l, tq_r = spin_torques(f, sin_d, P[P_DR_F])
        if P[P_SOLID_AXLE] != 0.0:  # eqs (22)-(23) summed over the axle
            wdl = wdr = spin_rate(0.5 * (x[A_WL] + x[A_WR]), tq_l + tq_r, t_brake, inertia)
        else:
            wdl = spin_rate(x[A_WL], tq_l, 0.5 * t_brake, 0.5 * inertia)
            wdr = spin_rate(x[A_WR], tq_r, 0.5 * t_brake, 0.5 * inertia)
        ydd, psidd = lateral_yaw_accelerations(
            P, V, V_dot, x[A_KAPPA], x[A_CANT], x[A_DKAPPA], x[A_DCANT], x[A_Y], x[A_YD],
            x[A_PSI], x[A_PSID], 0.5 * (x[A_WL] + x[A_WR]), lateral_force(f, sin_d),
            yaw_moment(f, a, cos_d), x[A_Y_REF], x[A_PSI_REF], S[S_BODY],
        )  # fmt: skip
        dx[base], dx[base + 1], dx[base + 2], dx[base + 3] = x[A_YD], ydd, x[A_PSID], psidd
        dx[base + 4], dx[base + 5] = wdl, wdr
        dx[base + 6] = pressure_rate(P, x[A_P], u[i])


# ------------------------------------------------------------------ available adhesion


@_jit
def wheel_peaks(P, COND, ZONES, ENERGY, MU0, OWN, X, F, V: float, out: np.ndarray) -> None:
    """Each wheel's (mu0 it meets, the peak of its creep-force curve |Fx|/N, the creepage of
    that peak) into out[axle, side]: the available adhesion at this speed and normal force,
    the linear lateral force held (peak_point), on its condition or its contaminated cell."""
    law, f11, f22, f23 = int(P[P_LAW]), P[P_F11], P[P_F22], P[P_F23]
    for i in range(X.shape[0]):
        cond = COND[int(X[i, A_COND])]
        zone, cell = int(X[i, A_ZONE]), int(X[i, A_CELL])
        f = F[i]
        for side in range(2):
            mu0 = cond[C_MU0]
            if zone >= 0:
                mu0 = seen_mu0(ZONES, ENERGY, MU0, OWN, P[P_ENERGY_SCALE], 2 * i + side, zone,
                               side, cell)  # fmt: skip
            normal = f[F_N_L] if side == 0 else f[F_N_R]
            spin = f[F_GSP_L] if side == 0 else f[F_GSP_R]
            mu, gx = peak_point(law, mu0, cond[C_A], cond[C_B], cond[C_KA], cond[C_KS], V, normal,
                                f11, -f22 * f[F_GY] - f23 * spin)  # fmt: skip
            out[i, side, 0], out[i, side, 1], out[i, side, 2] = mu0, mu, gx


# ------------------------------------------------------------------ the oracle's brake

# ORACLE: the oracle's strategy (OracleParams' fields, in order; booleans as 0/1)
ORACLE_NAMES = ("act", "margin", "slide_through", "condition_axles", "condition_slip",
                "condition_tau")  # fmt: skip
O_ACT, O_MARGIN, O_SLIDE_THROUGH, O_CONDITION_AXLES, O_CONDITION_SLIP, O_CONDITION_TAU = range(6)


@_jit
def peak_torque(margin: float, torque_at_peak: float) -> float:
    """The brake torque the axle's peak creep forces hold, less the margin (N m), eq (O1)."""
    return (1.0 - margin) * torque_at_peak


@_jit
def held_torque(margin: float, t_peak: float, t_creep: float, beyond_peak: bool) -> float:
    """The cap of an axle held at its peak (N m), eq (O2): a wheel that has slid beyond its
    peak is capped under its present creep torque, so that the rail spins it back up."""
    if beyond_peak:
        return pymin(t_peak, (1.0 - margin) * t_creep)
    return t_peak


@_jit
def slides_through(
    t_fill: float, t_peak: float, t_kin: float, omega: float, inertia: float, t_left: float
) -> bool:
    """Whether the full demand over the rest of the zone gives the brake no less impulse than
    holding the axle at its peak, eq (O3). t_fill, t_peak, t_kin (N m), omega (rad/s), inertia
    (kg m^2), t_left (s)."""
    if t_fill <= t_peak:
        return False  # the cap does not bind: nothing to decide
    rate = (t_fill - t_kin) / inertia  # the wheel's worst spin-down (rad/s^2)
    t_lock = omega / rate
    sliding = t_fill * pymin(t_lock, t_left) + t_kin * pymax(0.0, t_left - t_lock)
    return sliding >= t_peak * t_left


@_jit
def conditioning_torque(
    t_creep: float, omega: float, omega_target: float, inertia: float, tau: float
) -> float:
    """The brake torque that brings the axle's spin to omega_target with time constant tau
    (N m, at least 0), eq (O4)."""
    return pymax(t_creep + inertia * (omega - omega_target) / tau, 0.0)


@_jit
def oracle_caps(P, COND, ZONES, ENERGY, MU0, OWN, GEO, X, S, F, ORACLE, peaks) -> None:
    """The oracle's caps (X's A_CAP, Pa) from the state at t_k, held over the period's
    sub-steps, eqs (O1)-(O4). peaks: each wheel's peak at t_k (wheel_peaks), which a strategy
    that acts needs. The pressure taken off is not air vented."""
    n = X.shape[0]
    if ORACLE[O_ACT] == 0.0:  # the strategy of leaving the brake alone
        for i in range(n):
            X[i, A_CAP] = math.inf
        return
    for i in range(n):
        X[i, A_CAP] = axle_cap(P, COND, ZONES, GEO, X, S, F, ORACLE, peaks, i) / P[P_BRAKE_GAIN]


@_jit
def axle_cap(P, COND, ZONES, GEO, X, S, F, ORACLE, peaks, i: int) -> float:
    """One axle's brake-torque cap (N m; inf: the demand). X's A_THROUGH holds the zone the
    axle slides through, eq (O3), until it leaves it (-1: none)."""
    f, x, margin = F[i], X[i], ORACLE[O_MARGIN]
    r_l, r_r, n_l, n_r = f[F_R_L], f[F_R_R], f[F_N_L], f[F_N_R]
    mu0_l, mu_l, gx_l = peaks[i, 0, 0], peaks[i, 0, 1], peaks[i, 0, 2]
    mu0_r, mu_r, gx_r = peaks[i, 1, 0], peaks[i, 1, 1], peaks[i, 1, 2]
    t_peak = peak_torque(margin, r_l * mu_l * n_l + r_r * mu_r * n_r)
    t_creep = r_l * abs(f[F_FX_L]) + r_r * abs(f[F_FX_R])
    beyond = abs(f[F_GX_L]) > gx_l or abs(f[F_GX_R]) > gx_r
    zone, V = int(x[A_ZONE]), S[S_V]
    if zone != int(x[A_THROUGH]):
        x[A_THROUGH] = -1.0
    if zone < 0 or V <= 0.0:
        return held_torque(margin, t_peak, t_creep, beyond)
    omega, inertia = 0.5 * (x[A_WL] + x[A_WR]), P[P_I_Y]
    if ORACLE[O_SLIDE_THROUGH] != 0.0 and x[A_THROUGH] < 0.0:
        cond = COND[int(x[A_COND])]
        mu_kin_l = falling_friction(mu0_l, cond[C_A], cond[C_B], V)
        mu_kin_r = falling_friction(mu0_r, cond[C_A], cond[C_B], V)
        t_kin = r_l * mu_kin_l * n_l + r_r * mu_kin_r * n_r
        t_fill = x[A_UNHELD] * P[P_BRAKE_GAIN]
        t_left = (ZONES[zone, Z_END] - S[S_S] - GEO[G_AXLES, i]) / V
        if slides_through(t_fill, t_peak, t_kin, omega, inertia, t_left):
            x[A_THROUGH] = zone
    if int(x[A_THROUGH]) == zone:
        return math.inf
    if i < ORACLE[O_CONDITION_AXLES] and ZONES[zone, Z_CLEANING] != 0.0:
        target = (1.0 - ORACLE[O_CONDITION_SLIP]) * V / P[P_R0]
        return conditioning_torque(t_creep, omega, target, inertia, ORACLE[O_CONDITION_TAU])
    return held_torque(margin, t_peak, t_creep, beyond)


# ------------------------------------------------------------------ the truth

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


def truth_width(n_axles: int) -> int:
    """The length of a truth row of n_axles axles."""
    return len(TRUTH_SCALARS) + len(TRUTH_AXLES) * n_axles


@_jit
def truth_row(TRACK, X, S, F, peaks, row) -> None:
    """The truth at the present state into row (the TRUTH_* layout): the track at the
    vehicle's centre, each axle's state and contact quantities (the creepages, creep forces
    and slip speeds zero at rest), each wheel's available adhesion from peaks (wheel_peaks)."""
    n = X.shape[0]
    kappa, cant, theta, _, _ = track_at(TRACK, S[S_S])
    row[0], row[1], row[2] = S[S_S], S[S_V], S[S_V_DOT]
    row[3], row[4], row[5] = kappa, cant, theta
    rest = S[S_STOPPED] != 0.0
    for i in range(n):
        x, f = X[i], F[i]
        gx_l, gx_r, gy = f[F_GX_L], f[F_GX_R], f[F_GY]
        values = (
            x[A_KAPPA], x[A_Y], x[A_YD], x[A_PSI], x[A_PSID], x[A_WL], x[A_WR],
            gx_l, gx_r, gy, f[F_GSP_L], f[F_GSP_R], math.hypot(gx_l, gy), math.hypot(gx_r, gy),
            f[F_FXT_L], f[F_FXT_R], f[F_FYT_L], f[F_FYT_R],
            f[F_N_L], f[F_N_R], f[F_LOAD_L], f[F_LOAD_R], f[F_FLANGE_L], f[F_FLANGE_R],
            f[F_Y_Q_L], f[F_Y_Q_R], peaks[i, 0, 1], peaks[i, 1, 1], f[F_W_L], f[F_W_R],
        )  # fmt: skip
        for j in range(len(values)):
            at_rest = rest and (7 <= j < 18 or j >= 28)  # the creepages, forces, slip speeds
            row[6 + j * n + i] = 0.0 if at_rest else values[j]


@_jit
def axle_values(X, S, F, out) -> None:
    """What a controller's input reads of the state into out: the speed and the acceleration,
    then n each per axle: the mean spin of its wheels, its larger wheel's longitudinal
    creepage, its lateral creepage, its larger wheel's resultant (the creepages zero at rest)
    and its cylinder pressure (simulate.controller_input)."""
    n = X.shape[0]
    rest = S[S_STOPPED] != 0.0
    out[0], out[1] = S[S_V], S[S_V_DOT]
    for i in range(n):
        x, f = X[i], F[i]
        out[2 + i] = 0.5 * (x[A_WL] + x[A_WR])
        gx_l, gx_r, gy = f[F_GX_L], f[F_GX_R], f[F_GY]
        if rest:
            gx_l = gx_r = gy = 0.0
        out[2 + n + i] = pymax(gx_l, gx_r)
        out[2 + 2 * n + i] = gy
        out[2 + 3 * n + i] = pymax(math.hypot(gx_l, gy), math.hypot(gx_r, gy))
        out[2 + 4 * n + i] = x[A_P]
