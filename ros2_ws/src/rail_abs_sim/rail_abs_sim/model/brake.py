"""Brake torque (eq 24) and the pneumatic actuator (model.md section 7).

T_b = p A mu_pad n_pad R_d per axle. The cylinder pressure follows the valve command delayed by a
dead time, through a first-order lag (filling slower than venting), rate limits and the bounds
0 <= p <= p_max. Supervision and the clamp to the driver's demand belong to the valve/supervisor
layer in front of the plant.
"""

from __future__ import annotations

import math
from collections import deque

from rail_abs_sim.model.params import VehicleParams


def brake_torque(pressure: float, params: VehicleParams) -> float:
    """Eq (24): T_b = p A mu n R_d (N m)."""
    return pressure * params.brake_gain


def actuator_step(pressure: float, command: float, h: float, params: VehicleParams) -> float:
    """Advance the cylinder pressure by h toward `command`: exact lag, then rate limit, bounds."""
    target = min(max(command, 0.0), params.p_max)
    filling = target > pressure
    tau = params.tau_fill if filling else params.tau_vent
    lagged = target + (pressure - target) * math.exp(-h / tau)
    max_change = (params.rate_fill if filling else params.rate_vent) * h
    change = min(max(lagged - pressure, -max_change), max_change)
    return min(max(pressure + change, 0.0), params.p_max)


def pressure_rate(pressure: float, command: float, params: VehicleParams) -> float:
    """dp/dt of the same actuator without dead time (the readable rhs form)."""
    target = min(max(command, 0.0), params.p_max)
    filling = target > pressure
    rate = (target - pressure) / (params.tau_fill if filling else params.tau_vent)
    limit = params.rate_fill if filling else params.rate_vent
    return min(max(rate, -limit), limit)


class DeadTime:
    """A delay line of whole control periods: the command applied at step k is the one of k - n."""

    def __init__(self, delay: float, period: float, initial: tuple[float, ...]) -> None:
        self.steps = round(delay / period)
        self._line: deque[tuple[float, ...]] = deque([initial] * self.steps)

    def next_out(self) -> tuple[float, ...]:
        """The command the next push returns, before that push (a delay of at least one
        period: the command pushed then reaches the cylinder only in a later period)."""
        if self.steps == 0:
            msg = "no dead time: the next command to reach the cylinder is the one not yet pushed"
            raise ValueError(msg)
        return self._line[0]

    def push(self, command: tuple[float, ...]) -> tuple[float, ...]:
        """Insert this period's command and return the one that reaches the cylinder now."""
        if self.steps == 0:
            return command
        self._line.append(command)
        return self._line.popleft()
