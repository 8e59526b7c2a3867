"""A rule-based wheel slide protection unit, in the style of commercial WSP electronics.

Unlike the paper's controller it never reads the truth: it runs measured-only (truth_inputs
false) as well. It works on what an onboard unit measures: the axle speeds (with their flags)
and, where fitted, the longitudinal accelerometer. From them it estimates the train's reference
speed: the fastest healthy axle, but falling no faster than the train can decelerate,
`reference_decel`, or with an accelerometer the measured deceleration plus `accel_margin`
(rising, then, no faster than the measured acceleration plus the margin). A sliding axle
therefore cannot drag the reference down with it. Per axle, with dv = v_ref - omega * r0 and
the axle's circumferential deceleration a_w:

- vent when dv > `dv_vent` + `slip_vent` * v_ref, or a_w > `decel_vent` (a wheel starting to slide);
- apply (back to the demand) when dv < `dv_apply` + `slip_apply` * v_ref and the wheel's spin-up
  has died down below `accel_apply`, i.e. it has re-adhered;
- after a vent, hold the present cylinder pressure in between; an applying axle keeps applying
  until the vent rule fires.

Sensor supervision (SensorCheck): an axle's sensor is faulty, and latched so for the run, where
- a reading jumps by more than `jump_decel` * dt + `jump_tolerance` from the last good one (a
  cable break, intermittent contact, a noise burst: no wheel changes speed so fast);
- it gives no pulse while its last good reading, less `jump_decel` over the time since, is still
  above `pulse_speed` (the lowest speed the sensor measures; 0 for an ideal sensor);
- a reading above `pulse_speed` stays the same, to the bit, for `stuck_time` while the fastest
  other healthy axle moves by more than `dv_apply` (a stuck sensor; needs two axles or more).
A faulty axle leaves the reference, and its valve goes to the fail-safe: the driver's demand,
as a real unit does when one channel fails. A reading without a pulse (0, flagged) counts as 0;
one that dropped out (flagged, its last good value) as that value.

Below `cutout_speed` the unit passes the demand through; it must not lie below `pulse_speed`,
where the sensors no longer see a turning wheel.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType

from rail_abs_controller.api import (
    MODE_APPLY,
    MODE_HOLD,
    MODE_VENT,
    Controller,
    ControllerInput,
    ControllerOutput,
    ParamSpec,
)
from rail_abs_controller.errors import ControllerParameterError


class SensorCheck:
    """Per-axle plausibility of the measured speeds (m/s at the wheel); latches faults."""

    def __init__(self, n_axles: int, params: Mapping[str, float]) -> None:
        self.params = params
        self.faulty = [False] * n_axles
        self._good: list[tuple[float, float] | None] = [None] * n_axles  # (t, v) last good
        self._still: list[tuple[float, float, float] | None] = [None] * n_axles  # (t, v, others)
        self._jump_decel = params["jump_decel"]
        self._jump_tolerance = params["jump_tolerance"]
        self._pulse_speed = params["pulse_speed"]
        self._dv_apply = params["dv_apply"]
        self._stuck_time = params["stuck_time"]

    def speeds(self, t: float, wheel: Sequence[float], valid: Sequence[bool]) -> list[float]:
        """Each axle's speed estimate at t; flags the faulty ones in self.faulty."""
        faulty = self.faulty
        estimate = []
        for axle, (v, ok) in enumerate(zip(wheel, valid, strict=True)):
            if not faulty[axle]:
                faulty[axle] = self._implausible(axle, t, v, ok)
            if ok or v == 0.0:
                estimate.append(v)
            else:
                good = self._good[axle]
                estimate.append(v if good is None else good[1])
        for axle, v in enumerate(wheel):
            if not faulty[axle] and valid[axle]:
                faulty[axle] = self._stuck(axle, t, v, estimate)
        return estimate

    def _implausible(self, axle: int, t: float, v: float, ok: bool) -> bool:
        good = self._good[axle]
        if good is None:
            if ok:
                self._good[axle] = (t, v)
            return False
        reach = self._jump_decel * (t - good[0])  # how far a wheel's speed can move since
        if not ok:
            return v == 0.0 and good[1] - reach > self._pulse_speed  # no pulse at speed
        if abs(v - good[1]) > reach + self._jump_tolerance:
            return True
        self._good[axle] = (t, v)
        return False

    def _stuck(self, axle: int, t: float, v: float, estimate: list[float]) -> bool:
        """A reading unchanged for stuck_time while the fastest other healthy axle moved."""
        if v <= self._pulse_speed or v == 0.0:
            self._still[axle] = None
            return False
        fastest, others, faulty = 0.0, False, self.faulty
        for i, e in enumerate(estimate):
            if i != axle and not faulty[i] and (not others or e > fastest):
                fastest, others = e, True
        if not others:
            self._still[axle] = None
            return False
        still = self._still[axle]
        if still is None or still[1] != v:
            self._still[axle] = (t, v, fastest)
            return False
        moved = abs(fastest - still[2]) > self._dv_apply
        return moved and t - still[0] >= self._stuck_time


class RuleBased(Controller):
    """Speed-difference and deceleration rules on measured axle speeds, with a reference speed."""

    NAME = "rule_based"
    INPUTS = frozenset({"sensors", "brake_status"})  # measured axle speeds, cylinder pressure
    PARAMETERS = MappingProxyType(
        {
            "dv_vent": ParamSpec(0.3, 0.0, 10.0, "absolute speed difference to vent (m/s)"),
            "slip_vent": ParamSpec(0.12, 0.0, 1.0, "relative speed difference to vent (-)"),
            "dv_apply": ParamSpec(0.1, 0.0, 10.0, "absolute speed difference to re-apply (m/s)"),
            "slip_apply": ParamSpec(0.05, 0.0, 1.0, "relative speed difference to re-apply (-)"),
            "decel_vent": ParamSpec(
                6.0, 0.1, 100.0, "circumferential wheel deceleration that vents (m/s^2)"
            ),
            "accel_apply": ParamSpec(
                1.0, 0.0, 100.0, "re-apply only once the wheel's spin-up falls below (m/s^2)"
            ),
            "reference_decel": ParamSpec(
                1.8, 0.1, 20.0, "fastest fall of the reference speed estimate (m/s^2)"
            ),
            "accel_margin": ParamSpec(
                0.3,
                0.0,
                10.0,
                "with an accelerometer: the reference falls and rises at most this much faster "
                "than it measures (m/s^2)",
            ),
            "cutout_speed": ParamSpec(
                1.0, 0.0, 20.0, "reference speed below which the demand passes through (m/s)"
            ),
            "pulse_speed": ParamSpec(
                0.0, 0.0, 20.0, "lowest wheel speed the axle sensors measure; 0: any (m/s)"
            ),
            "jump_decel": ParamSpec(
                100.0, 1.0, 1e4, "fastest plausible change of a wheel's speed (m/s^2)"
            ),
            "jump_tolerance": ParamSpec(
                1.0, 0.0, 100.0, "change of a reading beyond jump_decel * dt still plausible (m/s)"
            ),
            "stuck_time": ParamSpec(
                0.3, 0.01, 60.0, "a reading unchanged this long while the others move is stuck (s)"
            ),
        }
    )

    def __init__(self, n_axles: int, params: Mapping[str, float] | None = None) -> None:
        super().__init__(n_axles, params)
        cutout, pulse = self.params["cutout_speed"], self.params["pulse_speed"]
        if cutout < pulse:
            msg = (
                f"controller 'rule_based': parameter cutout_speed = {cutout} is below "
                f"pulse_speed = {pulse}: below pulse_speed the sensors see no wheel turn "
                "(allowed: cutout_speed >= pulse_speed)"
            )
            raise ControllerParameterError(msg)
        p = self.params
        self._dv_vent, self._slip_vent = p["dv_vent"], p["slip_vent"]
        self._dv_apply, self._slip_apply = p["dv_apply"], p["slip_apply"]
        self._decel_vent, self._accel_apply = p["decel_vent"], p["accel_apply"]
        self._cutout_speed = cutout
        self._reference_decel, self._accel_margin = p["reference_decel"], p["accel_margin"]
        self.reset()

    def reset(self) -> None:
        self._v_ref: float | None = None
        self._last: tuple[float, tuple[float, ...]] | None = None  # (t, wheel speeds)
        self._mode = [MODE_APPLY] * self.n_axles
        self._check = SensorCheck(self.n_axles, self.params)

    def threshold(self) -> float:
        return self.params["slip_vent"]

    def hysteresis(self) -> float:
        return self.params["slip_vent"] - self.params["slip_apply"]

    def step(self, inp: ControllerInput) -> ControllerOutput:
        n = self.n_axles
        valid = inp.axle_speed_valid or (True,) * n
        r0 = inp.wheel_radius
        wheel = tuple(self._check.speeds(inp.t, [w * r0 for w in inp.axle_speed_measured], valid))
        faulty = tuple(self._check.faulty)
        v_ref, dt = self._reference(inp.t, wheel, faulty, inp.acceleration_measured)
        decel = self._wheel_decel(dt, wheel)
        self._last = (inp.t, wheel)
        slip = tuple([max(v_ref - v, 0.0) / v_ref if v_ref > 0.0 else 0.0 for v in wheel])
        demand = inp.demand_pressure
        if v_ref < self._cutout_speed:
            self._mode = [MODE_APPLY] * n
            return ControllerOutput((demand,) * n, tuple(self._mode), slip, False, faulty)
        modes = self._mode
        vent_at = self._dv_vent + self._slip_vent * v_ref
        apply_at = self._dv_apply + self._slip_apply * v_ref
        pressure = []
        for axle, v in enumerate(wheel):
            dv, a_w = v_ref - v, decel[axle]
            if faulty[axle]:  # the fail-safe
                mode = MODE_APPLY
            elif dv > vent_at or a_w > self._decel_vent:
                mode = MODE_VENT
            elif dv < apply_at and -a_w < self._accel_apply:
                mode = MODE_APPLY
            else:
                mode = MODE_HOLD if modes[axle] != MODE_APPLY else MODE_APPLY
            modes[axle] = mode
            if mode == MODE_APPLY:
                pressure.append(demand)
            elif mode == MODE_VENT:
                pressure.append(0.0)
            else:
                pressure.append(min(inp.pressure[axle], demand))
        return ControllerOutput(tuple(pressure), tuple(modes), slip, True, faulty)

    def _reference(
        self, t: float, wheel: tuple[float, ...], faulty: tuple[bool, ...], accel: float
    ) -> tuple[float, float]:
        healthy = [v for v, bad in zip(wheel, faulty, strict=True) if not bad]
        fastest = max(healthy, default=0.0)
        if self._v_ref is None or self._last is None:
            self._v_ref = fastest
            return fastest, 0.0
        dt = max(t - self._last[0], 0.0)
        fall, rise = self._reference_decel, math.inf
        if math.isfinite(accel):  # the accelerometer bounds the train's speed change
            margin = self._accel_margin
            fall = min(fall, max(-accel, 0.0) + margin)
            rise = max(accel, 0.0) + margin
        v_ref = max(fastest, self._v_ref - fall * dt, 0.0)
        self._v_ref = min(v_ref, self._v_ref + rise * dt)
        return self._v_ref, dt

    def _wheel_decel(self, dt: float, wheel: tuple[float, ...]) -> tuple[float, ...]:
        if self._last is None or dt <= 0.0:
            return (0.0,) * len(wheel)
        return tuple([(old - new) / dt for old, new in zip(self._last[1], wheel, strict=True)])
