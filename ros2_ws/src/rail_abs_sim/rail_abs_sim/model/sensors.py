"""Emulated onboard sensors (fields named like rail_abs_msgs/AxleSpeed).

Axle speed: the mean spin of the axle's wheels, plus optional Gaussian noise, quantisation and
random dropouts (a dropped sample is flagged invalid and repeats the last good value). Optional
ground-speed sensor (radar/GNSS) and longitudinal accelerometer; the accelerometer measures the
specific force along the track, dV/dt + g sin(theta). One seeded numpy Generator makes runs
deterministic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rail_abs_sim.model.errors import ParameterError


@dataclass(frozen=True)
class SensorParams:
    """Sensor settings; all zero means ideal sensors."""

    noise_std: float = 0.0  # axle-speed noise standard deviation (rad/s)
    quantisation: float = 0.0  # axle-speed resolution (rad/s); 0 = none
    dropout_probability: float = 0.0  # chance that one axle sample drops out (-)
    seed: int = 0  # RNG seed (-)
    ground_speed: bool = False  # a ground-speed sensor is fitted
    ground_speed_noise_std: float = 0.0  # (m/s)
    accelerometer: bool = False  # a longitudinal accelerometer is fitted
    accelerometer_noise_std: float = 0.0  # (m/s^2)

    def __post_init__(self) -> None:
        for name in (
            "noise_std",
            "quantisation",
            "ground_speed_noise_std",
            "accelerometer_noise_std",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ParameterError(f"sensors.{name}", value, "a finite number >= 0")
        if not 0.0 <= self.dropout_probability < 1.0:
            raise ParameterError(
                "sensors.dropout_probability", self.dropout_probability, "0 <= p < 1"
            )


@dataclass(frozen=True)
class AxleSpeedSample:
    """One sensor sample, fields as in AxleSpeed.msg."""

    axle_speed: tuple[float, ...]  # (rad/s)
    valid: tuple[bool, ...]  # (-)
    has_ground_speed: bool
    ground_speed: float  # (m/s), 0 when not fitted
    has_accelerometer: bool
    acceleration: float  # (m/s^2), 0 when not fitted


class SensorModel:
    """Stateful sampler (keeps the last good value per axle and the RNG)."""

    def __init__(self, params: SensorParams, n_axles: int) -> None:
        self.params = params
        self._rng = np.random.default_rng(params.seed)
        self._last = [0.0] * n_axles
        self.ideal = (
            params.noise_std == 0.0
            and params.quantisation == 0.0
            and params.dropout_probability == 0.0
        )

    def sample(self, omega_axle: list[float], V: float, specific_force: float) -> AxleSpeedSample:
        """Measure the axle speeds, speed over ground and specific force."""
        p = self.params
        if self.ideal:
            speeds, valid = tuple(omega_axle), (True,) * len(omega_axle)
        else:
            speeds, valid = self._noisy(omega_axle)
        ground = V + (
            self._rng.normal(0.0, p.ground_speed_noise_std) if p.ground_speed_noise_std > 0 else 0.0
        )
        accel = specific_force + (
            self._rng.normal(0.0, p.accelerometer_noise_std)
            if p.accelerometer_noise_std > 0
            else 0.0
        )
        return AxleSpeedSample(
            axle_speed=speeds,
            valid=valid,
            has_ground_speed=p.ground_speed,
            ground_speed=ground if p.ground_speed else 0.0,
            has_accelerometer=p.accelerometer,
            acceleration=accel if p.accelerometer else 0.0,
        )

    def _noisy(self, omega_axle: list[float]) -> tuple[tuple[float, ...], tuple[bool, ...]]:
        p = self.params
        n = len(omega_axle)
        noise = self._rng.normal(0.0, p.noise_std, n) if p.noise_std > 0 else np.zeros(n)
        drops = self._rng.random(n) < p.dropout_probability
        speeds, valid = [], []
        for i, omega in enumerate(omega_axle):
            if drops[i]:
                speeds.append(self._last[i])
                valid.append(False)
                continue
            value = omega + float(noise[i])
            if p.quantisation > 0:
                value = round(value / p.quantisation) * p.quantisation
            self._last[i] = value
            speeds.append(value)
            valid.append(True)
        return tuple(speeds), tuple(valid)
