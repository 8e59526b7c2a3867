"""The vehicle: the track under each axle, the bogie frames, the load transfer's fixed point
and the evaluation of every wheelset at the present state (docs/model.md, section 5)."""

from __future__ import annotations

import math

import numpy as np

from .forces import longitudinal_force, wheelset_forces
from .jit import jit
from .layout import *  # noqa: F403  (the arrays' names, used throughout)
from .rail import condition_at, locate, seen_mu0, track_at

# ------------------------------------------------------------------ the vehicle


@jit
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


@jit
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


@jit
def track_offset(kappa_pivot: float, kappa_axle: float, x: float) -> tuple[float, float]:
    """(d, theta): how far the track at an axle x ahead of its pivot has bent away from the
    pivot's tangent (m), and by how much it has turned (rad), the curvature varying linearly
    from kappa_pivot to kappa_axle in between (a clothoid; constant in a curve), eq (V9):
      d = x^2 (2 kappa_p + kappa_a) / 6,   theta = x (kappa_p + kappa_a) / 2."""
    return x * x * (2.0 * kappa_pivot + kappa_axle) / 6.0, 0.5 * x * (kappa_pivot + kappa_axle)


@jit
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


@jit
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


@jit
def suspension_references(P: np.ndarray, TRACK: np.ndarray, GEO: np.ndarray, X: np.ndarray, s):
    """Each axle's (y_ref, psi_ref) into X, eqs (V7)-(V9), the pivots' curvature at s + x_p."""
    n, n_bogies = X.shape[0], int(P[P_N_BOGIES])
    pivot_kappas = np.empty(n_bogies)
    for j in range(n_bogies):
        pivot_kappas[j] = track_at(TRACK, s + GEO[G_PIVOTS, j])[0]
    d, theta = np.empty(n), np.empty(n)
    axle_bends(P, GEO, X[:, A_KAPPA], pivot_kappas, d, theta)
    frame_references(P, GEO, d, theta, X[:, A_Y], X[:, A_PSI], X[:, A_Y_REF], X[:, A_PSI_REF])


@jit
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


@jit
def resistance(P: np.ndarray, V: float) -> float:
    """Davis running resistance A + B V + C V^2, zero at rest (N)."""
    return P[P_DAVIS_A] + P[P_DAVIS_B] * V + P[P_DAVIS_C] * V * V if V > 0.0 else 0.0


@jit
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


@jit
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


@jit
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
