"""Adhesion and contact: the falling friction, the saturation laws, the spin moment, the
peak of the creep-force curve, the flange and each wheelset's forces (docs/model.md, sections
4 to 6)."""

from __future__ import annotations

import math

import numpy as np

from .jit import jit
from .layout import *  # noqa: F403  (the arrays' names, used throughout)

_HALF_PI = 0.5 * math.pi
_GOLDEN_STEP = (3.0 - math.sqrt(5.0)) / 2.0  # golden-section fraction of an interval
_SQRT_EPS = math.sqrt(2.2e-16)

# ------------------------------------------------------------------ small helpers


@jit
def pymax(a: float, b: float) -> float:
    """Python's max(a, b) (the first of equals)."""
    return b if b > a else a


@jit
def pymin(a: float, b: float) -> float:
    """Python's min(a, b) (the first of equals)."""
    return b if b < a else a


@jit
def sign(x: float) -> float:
    """-1, 0 or +1."""
    return float((x > 0.0) - (x < 0.0))


# ------------------------------------------------------------------ adhesion and contact


@jit
def falling_friction(mu0: float, A: float, B: float, slip_speed: float) -> float:
    """mu(w) = mu0 ((1 - A) exp(-B w) + A) at the slip speed w (m/s) (Polach 2005, eq. 13)."""
    return mu0 * ((1.0 - A) * math.exp(-B * slip_speed) + A)


@jit
def she_factor(f_lin: float, mu_n: float) -> float:
    """Shen-Hedrick-Elkins saturation factor F_sat/F_lin for the linear resultant f_lin."""
    if mu_n <= 0.0:
        return 0.0
    u = f_lin / mu_n
    if u <= 3.0:
        return 1.0 - u / 3.0 + u * u / 27.0
    return 1.0 / u


@jit
def polach_factor(f_lin: float, mu_n: float, kA: float, kS: float) -> float:
    """Polach (2005) saturation factor F/F_lin, with eps = pi F_lin / (4 mu N)."""
    if mu_n <= 0.0:
        return 0.0
    eps = _HALF_PI * 0.5 * f_lin / mu_n
    if eps < 1e-9:
        return 0.5 * (kA + kS)
    ka_eps = kA * eps
    return (ka_eps / (1.0 + ka_eps * ka_eps) + math.atan(kS * eps)) / (2.0 * eps)


@jit
def saturation_factor(law: int, f_lin: float, mu_n: float, kA: float, kS: float) -> float:
    """q = F_sat / F_lin of the law (LAW_*), eqs (15)-(19)."""
    if law == LAW_POLACH:
        return polach_factor(f_lin, mu_n, kA, kS)
    if law == LAW_SHE:
        return she_factor(f_lin, mu_n)
    return 1.0


@jit
def spin_bound(mu_n: float, normal: float, spin_arm: float, wheel_load: float) -> float:
    """The spin moment's full-slip bound mu N l_sp (N / N0)^(1/3) (N m), eq (H6)."""
    if normal <= 0.0:
        return 0.0
    return mu_n * spin_arm * (normal / wheel_load) ** (1.0 / 3.0)


@jit
def spin_moment(law: int, moment: float, mu_n: float, normal: float, arm: float, load: float):
    """The spin moment (N m) within its full-slip bound, eq (H6); `linear` saturates nothing."""
    if law == LAW_LINEAR:
        return moment
    bound = spin_bound(mu_n, normal, arm, load)
    return pymax(-bound, pymin(moment, bound))


@jit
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


@jit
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


@jit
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


@jit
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


@jit
def yaw_moment(f: np.ndarray, a: float, cos_d: float) -> float:
    """The creep and flange forces' yaw moment on the wheelset,
    a (Fx_r + Fxf_r - Fx_l - Fxf_l) + (Mz_l + Mz_r) cos(delta) (N m)."""
    return (
        a * (f[F_FX_R] + f[F_FLANGE_X_R] - f[F_FX_L] - f[F_FLANGE_X_L])
        + (f[F_MZ_L] + f[F_MZ_R]) * cos_d
    )


@jit
def spin_torques(f: np.ndarray, sin_d: float, dr_f: float) -> tuple[float, float]:
    """The contact torques on each wheel's spin, positive spinning it up (N m): -r Fx, the
    flange's -(r + dr_f) Fxf and the spin moment's part about the axle."""
    r_l, r_r = f[F_R_L], f[F_R_R]
    return (
        -r_l * f[F_FX_L] - (r_l + dr_f) * f[F_FLANGE_X_L] - f[F_MZ_L] * sin_d,
        -r_r * f[F_FX_R] - (r_r + dr_f) * f[F_FLANGE_X_R] + f[F_MZ_R] * sin_d,
    )


@jit
def longitudinal_force(f: np.ndarray, kappa: float, a: float, cos_d: float) -> float:
    """The wheelset's force on the vehicle along the track (N): sum FX, the flanges' friction
    along the rail and kappa times the yaw moment (section 6)."""
    return (
        f[F_FXT_L] + f[F_FXT_R] + f[F_FLANGE_X_L] + f[F_FLANGE_X_R]
        + kappa * yaw_moment(f, a, cos_d)
    )  # fmt: skip


@jit
def lateral_force(f: np.ndarray, sin_d: float) -> float:
    """Every rail force on the wheelset across the track (N): creep, the tread normal forces'
    lateral parts at the contact angle, and the flanges."""
    return (
        f[F_FYT_L] + f[F_FYT_R] + sin_d * (f[F_N_R] - f[F_N_L]) + f[F_FLANGE_Y_L]
        + f[F_FLANGE_Y_R]
    )  # fmt: skip


@jit
def flange_damping(P: np.ndarray, f: np.ndarray) -> float:
    """-d(flange force)/d(y_dot) of a wheelset in flange contact (N s/m): the damper's part and
    the friction's secant slope, mu_f N_f / slide speed; 0 off the flange."""
    if f[F_FLANGE_L] == 0.0 and f[F_FLANGE_R] == 0.0:
        return 0.0
    secant = f[F_FLANGE_L] / f[F_SLIDE_L] + f[F_FLANGE_R] / f[F_SLIDE_R]  # eq (F2)
    return secant * P[P_MU_F] * P[P_COS_G] * P[P_COS_G] + P[P_C_F] * P[P_SIN_G]


@jit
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
