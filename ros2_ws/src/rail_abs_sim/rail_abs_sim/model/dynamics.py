"""The model's equations of motion as one readable function: rhs(t, x, u, ctx) = dx/dt.

State vector x (docs/model.md section 2): [s, V, then per wheelset: y, y_dot, psi, psi_dot,
omega_left, omega_right, p]. A solid axle keeps omega_left == omega_right.

Longitudinal and spin dynamics (eqs 20-23 restated, docs/model.md section 6):
  M_v V_dot = sum (FX + Fxf + kappa M_z) - M_v g mean(sin theta_i) - F_res(V)
  I_y omega_dot = -T_b - sum_w (r_w Fx_w + (r_w + dr_f) Fxf_w) - (Mz_l - Mz_r) sin(delta0)
  I_w omega_w_dot = -T_b/2 - r_w Fx_w - (r_w + dr_f) Fxf_w -/+ Mz_w sin(delta0)
(the solid axle, then an independently rotating wheel), with Fxf the flanges' friction along the
rail at their larger radius and M_z the contact forces' yaw moment (wheelset.py: each force acts
on every coordinate its contact point moves with, so that a coasting run's energy never rises).
Brake torque acts only while omega > 0 and never turns a wheel backwards; a locked wheel stays at
omega = 0 while its creep torque does not exceed T_b (stick).

rhs evaluates the kernel's own equations (kernel.derivatives); Plant integrates them with the
kernel's scheme, and the tests integrate rhs with LSODA against it (tests/model/test_validation.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rail_abs_sim.model import kernel, kernel_data
from rail_abs_sim.model.adhesion import AdhesionMap
from rail_abs_sim.model.contamination import Contamination
from rail_abs_sim.model.params import VehicleParams
from rail_abs_sim.model.track import Track

N_STATE = 7  # states per wheelset
I_Y, I_YD, I_PSI, I_PSID, I_WL, I_WR, I_P = range(N_STATE)
_STATE_COLUMNS = (
    kernel.A_Y, kernel.A_YD, kernel.A_PSI, kernel.A_PSID, kernel.A_WL, kernel.A_WR, kernel.A_P,
)  # fmt: skip


@dataclass(frozen=True)
class ModelContext:
    """What rhs needs besides state and input: parameters, track and adhesion."""

    params: VehicleParams
    track: Track
    adhesion: AdhesionMap
    # contaminated rail (its cells' present state; rhs reads it, Plant advances it)
    contamination: Contamination | None = None


_ARRAYS: dict[int, tuple[ModelContext, kernel_data.ModelArrays]] = {}


def _arrays(ctx: ModelContext) -> kernel_data.ModelArrays:
    """The kernel's arrays of a context, built once (the state arrays are rhs's scratch)."""
    return kernel_data.once(_ARRAYS, ctx, _build_arrays)


def _build_arrays(ctx: ModelContext) -> kernel_data.ModelArrays:
    return kernel_data.model_arrays(ctx.params, ctx.track, ctx.adhesion, ctx.contamination)


def rhs(t: float, x: np.ndarray, u: np.ndarray, ctx: ModelContext) -> np.ndarray:
    """dx/dt of the model. u: cylinder pressure command per axle (Pa), no dead time.

    Each wheelset reads the track and the adhesion at its own position s + x_i."""
    arrays = _arrays(ctx)
    X, S = arrays.X, arrays.S
    S[kernel.S_T], S[kernel.S_S], S[kernel.S_V] = t, float(x[0]), max(float(x[1]), 0.0)
    for i in range(X.shape[0]):
        for j, col in enumerate(_STATE_COLUMNS):
            X[i, col] = x[2 + N_STATE * i + j]
    dx = np.zeros(len(x))
    kernel.derivatives(*arrays, np.asarray(u, dtype=float), dx)
    return dx
