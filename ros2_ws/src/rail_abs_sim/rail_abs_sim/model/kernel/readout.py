"""What is read out of the state: the readable rhs (`derivatives`), every wheel's available
adhesion, the oracle's caps (eqs O1-O4), the truth row and the controller's values."""

from __future__ import annotations

import math

import numpy as np

from .bogies import evaluate
from .forces import (
    falling_friction,
    lateral_force,
    lateral_yaw_accelerations,
    peak_point,
    pymax,
    pymin,
    spin_torques,
    yaw_moment,
)
from .jit import jit
from .layout import *  # noqa: F403  (the arrays' names, used throughout)
from .rail import seen_mu0, track_at
from .stepping import pressure_rate

# ------------------------------------------------------------------ the readable form


@jit
def spin_rate(omega: float, creep_torque: float, brake: float, inertia: float) -> float:
    """omega_dot with the brake as Coulomb friction: sticks at 0 while creep torque <= brake."""
    if omega > 0.0:
        return (creep_torque - brake) / inertia
    return pymax(creep_torque - brake, 0.0) / inertia


@jit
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


@jit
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


@jit
def peak_torque(margin: float, torque_at_peak: float) -> float:
    """The brake torque the axle's peak creep forces hold, less the margin (N m), eq (O1)."""
    return (1.0 - margin) * torque_at_peak


@jit
def held_torque(margin: float, t_peak: float, t_creep: float, beyond_peak: bool) -> float:
    """The cap of an axle held at its peak (N m), eq (O2): a wheel that has slid beyond its
    peak is capped under its present creep torque, so that the rail spins it back up."""
    if beyond_peak:
        return pymin(t_peak, (1.0 - margin) * t_creep)
    return t_peak


@jit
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


@jit
def conditioning_torque(
    t_creep: float, omega: float, omega_target: float, inertia: float, tau: float
) -> float:
    """The brake torque that brings the axle's spin to omega_target with time constant tau
    (N m, at least 0), eq (O4)."""
    return pymax(t_creep + inertia * (omega - omega_target) / tau, 0.0)


@jit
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


@jit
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


@jit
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
            row[TRUTH_OFFSET + j * n + i] = 0.0 if rest and TRUTH_AT_REST[j] else values[j]


@jit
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
