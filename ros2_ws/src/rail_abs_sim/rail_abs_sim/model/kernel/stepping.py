"""The brake's actuator, and one sub-step of the semi-implicit scheme over every axle;
`advance` runs a control period's sub-steps (docs/model.md, sections 7 and 10)."""

from __future__ import annotations

import math

import numpy as np

from .bogies import evaluate, resistance
from .forces import (
    flange_damping,
    lateral_force,
    lateral_yaw_accelerations,
    pymax,
    pymin,
    spin_torques,
    yaw_moment,
)
from .jit import jit
from .layout import *  # noqa: F403  (the arrays' names, used throughout)
from .rail import deposit

# ------------------------------------------------------------------ brake


@jit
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


@jit
def cylinder_step(P: np.ndarray, pressure: float, target: float, h: float) -> float:
    """Advance one cylinder by h: toward its target (actuator_step), or held (HOLD), less the
    leak."""
    if target == HOLD:
        return pymax(pressure - P[P_HOLD_LEAK] * h, 0.0)
    return actuator_step(P, pressure, target, h)


@jit
def pressure_rate(P: np.ndarray, pressure: float, command: float) -> float:
    """dp/dt of the same actuator without dead time (the readable rhs form)."""
    target = pymin(pymax(command, 0.0), P[P_P_MAX])
    filling = target > pressure
    rate = (target - pressure) / (P[P_TAU_FILL] if filling else P[P_TAU_VENT])
    limit = P[P_RATE_FILL] if filling else P[P_RATE_VENT]
    return pymin(pymax(rate, -limit), limit)


# ------------------------------------------------------------------ one sub-step


@jit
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


@jit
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


@jit
def _store_plan(plans: np.ndarray, i: int, side: int, plan) -> None:
    plans[i, side, 0], plans[i, side, 1] = plan[0], plan[1]
    plans[i, side, 2], plans[i, side, 3] = plan[2], plan[3]
    plans[i, side, 4] = 1.0 if plan[4] else 0.0


@jit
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


@jit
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


@jit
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


@jit
def turn(X: np.ndarray, spins: np.ndarray, h: float) -> None:
    """The axles' angles over h of turning (trapezoidal) from spins (rad/s) at its start."""
    for i in range(X.shape[0]):
        X[i, A_ANGLE] += 0.5 * h * (spins[i] + 0.5 * (X[i, A_WL] + X[i, A_WR]))


@jit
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


@jit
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


@jit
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
