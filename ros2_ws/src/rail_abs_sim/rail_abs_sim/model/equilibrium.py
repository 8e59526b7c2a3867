"""The steady curving state of the model as integrated: where every wheelset's lateral, yaw and
spin accelerations vanish with the contact forces saturated as they are (docs/model.md section 8,
"Start state"). `initial.lateral: steady` starts there.

The linear steady state (lateral.steady_state) uses the small-creep slope, which a contact that
is saturated already at the start does not have: the paper's run started 13.25 mm, 0.696 mrad
off, where the force-based equilibrium is about 6.9 mm, 0.435 mrad, and a transient followed.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rail_abs_sim.model.errors import IntegrationError

Residual = Callable[[np.ndarray], np.ndarray]
STEPS = (1e-7, 1e-8, 1e-9)  # finite-difference steps per wheelset: y (m), psi (rad), spin (-)
SCALE = (1e2, 1e2, 1.0)  # residual weights: lateral (m/s^2), yaw, spin (rad/s^2)
TOLERANCE = 1e-9  # on the weighted residual
MAX_ITERATIONS = 50


def newton(residual: Residual, start: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """The root of residual near start, by Newton's method with a finite-difference Jacobian
    (one step per unknown) and step halving; IntegrationError where it does not converge."""
    z = np.asarray(start, dtype=float)
    r = residual(z)
    units = np.eye(z.size)
    for _ in range(MAX_ITERATIONS):
        if np.max(np.abs(r)) < TOLERANCE:
            return z
        jacobian = np.column_stack(
            [(residual(z + steps[i] * units[i]) - r) / steps[i] for i in range(z.size)]
        )
        delta = np.linalg.solve(jacobian, -r)
        for _ in range(30):  # halve until the residual falls
            trial = z + delta
            r_trial = residual(trial)
            if np.max(np.abs(r_trial)) < np.max(np.abs(r)):
                break
            delta = 0.5 * delta
        z, r = trial, r_trial
    msg = f"no steady curving state near {start.tolist()}: residual {np.max(np.abs(r)):.3g}"
    raise IntegrationError(msg)


def steady_curving(
    accelerations: Callable[[np.ndarray], np.ndarray], start: list[tuple[float, float]]
) -> list[tuple[float, float, float]]:
    """(y, psi, spin ratio) per wheelset where accelerations(z) -> (y_dd, psi_dd, omega_dot) per
    wheelset vanish, z holding (y, psi, spin ratio - 1) per wheelset, from the linear estimates
    `start` and pure rolling. The spin ratio is the wheels' omega r0 / V."""
    n = len(start)
    scale = np.tile(SCALE, n)

    def residual(z: np.ndarray) -> np.ndarray:
        return accelerations(z) * scale

    z0 = np.array([v for y, psi in start for v in (y, psi, 0.0)])
    z = newton(residual, z0, np.tile(STEPS, n))
    return [(float(z[3 * i]), float(z[3 * i + 1]), 1.0 + float(z[3 * i + 2])) for i in range(n)]
