"""The oracle's brake: what a wheel slide protection with the truth and no valve would do on each
axle (docs/wsp_test.md, "The oracle"). The plant applies it to an oracle run (peak_hold): each
cylinder's pressure is the lesser of what the driver's demand alone fills it to and the cap
these laws give, at once, taken at the start of each control period. The plant's kernel
computes the caps (kernel.oracle_caps); the laws below are its functions, re-exported.

Torques are brake torques on one axle (N m), T = p brake_gain (eq 24):

    T_peak = (1 - m) (r_l mu_l N_l + r_r mu_r N_r)        mu the peak of each wheel's curve  # (O1)
    hold at the peak; a wheel beyond its peak: min(T_peak, (1 - m) T_creep)                 # (O2)
    slide through the zone at the demand T_fill if its brake impulse there is no smaller:
      T_fill min(t_lock, t_left) + T_kin max(0, t_left - t_lock) >= T_peak t_left,
      t_lock = J omega / (T_fill - T_kin)                                                   # (O3)
    a conditioning axle on a zone its sliding cleans: T_creep + J (omega - omega_c) / tau,
      omega_c = (1 - c) V / r0, so that d(omega)/dt = -(omega - omega_c) / tau                # (O4)

with T_creep the axle's present creep torque, T_kin the creep torque of its wheels sliding at
the train's speed (the kinetic end of the falling friction), J the wheelset's spin inertia,
t_left the time to the end of the zone the axle is on at the present speed. (O3) is the brake
impulse over the zone when the wheel slides on it at the full demand, the wheelset's inertia
carrying the brake until the wheel would lock (at worst at T_kin), against holding it at its
peak; the rail beyond spins the wheel up again. A decision to slide through a zone holds until
the axle leaves it. A strategy with act false caps nothing: every cylinder at what the demand
fills it to, the brake a perfect WSP leaves alone where that is best.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rail_abs_sim.model import kernel
from rail_abs_sim.model.errors import ParameterError


@dataclass(frozen=True)
class OracleParams:
    """The oracle's strategy (the oracle plugin's parameters)."""

    act: bool = True  # False: no cap at all, every axle at the driver's demand (a WSP left alone)
    margin: float = 0.02  # m: fraction below the peak's brake torque held (-)
    slide_through: bool = True  # slide at the demand through a zone where (O3) says it pays
    condition_axles: int = 0  # the leading axles held beyond their peak to clean the rail (-)
    condition_slip: float = 0.3  # c: their slip, a fraction of the train's speed (-)
    condition_tau: float = 0.05  # tau: time constant of their slip hold (s)

    def __post_init__(self) -> None:
        checks = (
            ("margin", self.margin, 0.0 <= self.margin <= 0.5, "0 <= margin <= 0.5"),
            ("condition_axles", self.condition_axles, self.condition_axles >= 0, ">= 0"),
            ("condition_slip", self.condition_slip, 0.0 < self.condition_slip < 1.0, "0 < c < 1"),
            ("condition_tau", self.condition_tau, self.condition_tau > 0.0, "> 0 s"),
        )
        for name, value, ok, allowed in checks:
            if not (math.isfinite(value) and ok):
                raise ParameterError(f"oracle.{name}", value, allowed)


# the laws, written once in the plant's kernel (which applies them every control period);
# called from Python they run compiled, numba imported at the first call
peak_torque = kernel.peak_torque  # eq (O1)
held_torque = kernel.held_torque  # eq (O2)
slides_through = kernel.slides_through  # eq (O3)
conditioning_torque = kernel.conditioning_torque  # eq (O4)


def strategy_array(oracle: OracleParams) -> np.ndarray:
    """The strategy as the kernel's ORACLE array (kernel.ORACLE_NAMES, booleans as 0/1)."""
    return np.array([float(getattr(oracle, name)) for name in kernel.ORACLE_NAMES])
