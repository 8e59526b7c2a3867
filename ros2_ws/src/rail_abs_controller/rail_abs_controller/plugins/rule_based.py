"""A rule-based wheel slide protection unit, in the style of commercial WSP electronics.

Unlike the paper's controller it never sees the true creepage. It works on what an onboard unit
measures: the axle speeds, from which it estimates the train's reference speed. The reference
follows the fastest axle but may fall no faster than `reference_decel`, the largest deceleration
the train can have; a sliding axle therefore cannot drag the reference down with it. Per axle,
with dv = v_ref - omega * r0 and the axle's circumferential deceleration a_w:

- vent when dv > `dv_vent` + `slip_vent` * v_ref, or a_w > `decel_vent` (a wheel starting to slide);
- apply (back to the demand) when dv < `dv_apply` + `slip_apply` * v_ref and the wheel's spin-up
  has died down below `accel_apply`, i.e. it has re-adhered;
- after a vent, hold the present cylinder pressure in between; an applying axle keeps applying
  until the vent rule fires.

Below `cutout_speed` the unit passes the demand through.
"""

from __future__ import annotations

from collections.abc import Mapping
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
            "cutout_speed": ParamSpec(
                1.0, 0.0, 20.0, "reference speed below which the demand passes through (m/s)"
            ),
        }
    )

    def __init__(self, n_axles: int, params: Mapping[str, float] | None = None) -> None:
        super().__init__(n_axles, params)
        self.reset()

    def reset(self) -> None:
        self._v_ref: float | None = None
        self._last: tuple[float, tuple[float, ...]] | None = None  # (t, wheel speeds)
        self._mode = [MODE_APPLY] * self.n_axles

    def threshold(self) -> float:
        return self.params["slip_vent"]

    def hysteresis(self) -> float:
        return self.params["slip_vent"] - self.params["slip_apply"]

    def step(self, inp: ControllerInput) -> ControllerOutput:
        wheel = tuple(w * inp.wheel_radius for w in inp.axle_speed_measured)
        v_ref, dt = self._reference(inp.t, wheel)
        decel = self._wheel_decel(dt, wheel)
        self._last = (inp.t, wheel)
        slip = tuple(max(v_ref - v, 0.0) / v_ref if v_ref > 0.0 else 0.0 for v in wheel)
        if v_ref < self.params["cutout_speed"]:
            self._mode = [MODE_APPLY] * self.n_axles
            return ControllerOutput(
                (inp.demand_pressure,) * self.n_axles, tuple(self._mode), slip, False
            )
        for axle, v in enumerate(wheel):
            self._mode[axle] = self._rule(self._mode[axle], v_ref - v, v_ref, decel[axle])
        pressure = tuple(
            inp.demand_pressure
            if mode == MODE_APPLY
            else 0.0
            if mode == MODE_VENT
            else min(p, inp.demand_pressure)
            for mode, p in zip(self._mode, inp.pressure, strict=True)
        )
        return ControllerOutput(pressure, tuple(self._mode), slip, True)

    def _rule(self, mode: int, dv: float, v_ref: float, decel: float) -> int:
        p = self.params
        if dv > p["dv_vent"] + p["slip_vent"] * v_ref or decel > p["decel_vent"]:
            return MODE_VENT
        if dv < p["dv_apply"] + p["slip_apply"] * v_ref and -decel < p["accel_apply"]:
            return MODE_APPLY
        return MODE_HOLD if mode != MODE_APPLY else MODE_APPLY

    def _reference(self, t: float, wheel: tuple[float, ...]) -> tuple[float, float]:
        fastest = max(wheel)
        if self._v_ref is None or self._last is None:
            self._v_ref = fastest
            return fastest, 0.0
        dt = max(t - self._last[0], 0.0)
        floor = self._v_ref - self.params["reference_decel"] * dt
        self._v_ref = max(fastest, floor, 0.0)
        return self._v_ref, dt

    def _wheel_decel(self, dt: float, wheel: tuple[float, ...]) -> tuple[float, ...]:
        if self._last is None or dt <= 0.0:
            return (0.0,) * len(wheel)
        return tuple((old - new) / dt for old, new in zip(self._last[1], wheel, strict=True))
