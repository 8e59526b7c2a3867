"""The controller host node: runs any controller plugin behind the topic contract.

It joins the plant's truth state with the optional inputs its plugin reads (sensors, brake
status; `Controller.INPUTS`) by exact stamp (the lock-step contract: everything for step k
carries stamp t_k), and with the driver's demand that answers that state: one stamped t_k, or an
earlier one whose horizons cover it (BrakeDemand.msg). It then builds a `ControllerInput`, calls
the plugin's `step`, and publishes `rail/brake/command` with the answered stamp and
`rail/abs/status`. A plugin that raises falls back to the driver's demand.

The truth state is read straight from its CDR bytes (`StateView`, through
`rail_abs_controller.cdr.FieldReader`), and the answers are packed the same way.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from functools import partial
from typing import Any, NamedTuple

from builtin_interfaces.msg import Time
from rclpy.node import Node

from rail_abs_controller import plugin_loader
from rail_abs_controller.api import (
    MODE_APPLY,
    OPTIONAL_INPUTS,
    Controller,
    ControllerInput,
    ControllerOutput,
)
from rail_abs_controller.cdr import FieldReader
from rail_abs_controller.ros import (
    LOSSLESS_QOS,
    PackedPublisher,
    declare_float,
    declare_int,
    declare_sched_priority,
    declare_str,
    demand_holds,
    spin_node,
    stamp_ns,
    stamp_seconds,
    take_newest,
    wait_for_subscribers,
)
from rail_abs_msgs.msg import (
    AbsStatus,
    AxleSpeed,
    BrakeCommand,
    BrakeDemand,
    BrakeStatus,
    TruthState,
)

_OPTIONAL_TYPES = {"sensors": AxleSpeed, "brake_status": BrakeStatus}  # by OPTIONAL_INPUTS name


class Stamp(NamedTuple):
    sec: int  # (s)
    nanosec: int  # (ns)


class Header(NamedTuple):
    stamp: Stamp
    frame_id: str


class StateView(NamedTuple):
    """The TruthState fields the host reads, read straight from the message's CDR bytes."""

    header: Header
    step: int  # (-)
    s: float  # (m)
    v: float  # (m/s)
    acceleration: float  # (m/s^2)
    omega_left: tuple[float, ...]  # (rad/s)
    omega_right: tuple[float, ...]  # (rad/s)
    creepage_x_left: tuple[float, ...]  # (-)
    creepage_x_right: tuple[float, ...]  # (-)
    creepage_y: tuple[float, ...]  # (-)
    creepage_resultant_left: tuple[float, ...]  # (-)
    creepage_resultant_right: tuple[float, ...]  # (-)


_STATE_FIELDS = ("header.stamp.sec", "header.stamp.nanosec", *StateView._fields[1:])


class ControllerHost(Node):
    """Thin adapter: messages in, plugin step, messages out."""

    def __init__(self, node_name: str, default_plugin: str) -> None:
        super().__init__(node_name)
        plugin_name = declare_str(
            self, "plugin", default_plugin, "controller plugin: entry-point name or module:Class"
        )
        self._plugin_cls = plugin_loader.load(plugin_name)
        self._plugin_params = {
            key: declare_float(
                self, key, spec.default, spec.description, spec.minimum, spec.maximum
            )
            for key, spec in self._plugin_cls.PARAMETERS.items()
        }
        self._wheel_radius = declare_float(
            self, "wheel_radius", 0.42, "nominal wheel rolling radius r0 (m)", 0.1, 1.5
        )
        self._subscribers = declare_int(
            self, "expected_subscribers", 1, "subscribers to wait for before answering", 1, 100
        )
        self._plugin_cls(1, self._plugin_params)  # validate parameters before any message
        self._controller: Controller | None = None
        self._pending: dict[int, dict[str, Any]] = {}  # stamp: {source: message}
        self._demands: dict[int, BrakeDemand] = {}  # stamp: demands not yet in force
        self._demand: BrakeDemand | None = None  # the demand in force
        self._faulted = False
        self._pub_command = self.create_publisher(BrakeCommand, "rail/brake/command", LOSSLESS_QOS)
        self._pub_status = self.create_publisher(AbsStatus, "rail/abs/status", LOSSLESS_QOS)
        self._command = PackedPublisher(self, self._pub_command)
        self._status = PackedPublisher(self, self._pub_status)
        self._needs = {"state", *self._plugin_cls.INPUTS}
        self._states = FieldReader(TruthState, _STATE_FIELDS)
        self.create_subscription(
            TruthState, "rail/truth/state", self._on_state, LOSSLESS_QOS, raw=True
        )
        sources = {
            name: (_OPTIONAL_TYPES[name], OPTIONAL_INPUTS[name])
            for name in sorted(self._plugin_cls.INPUTS)
        }
        for source, (msg_type, topic) in sources.items():
            self.create_subscription(msg_type, topic, partial(self._store, source), LOSSLESS_QOS)
        self.create_subscription(BrakeDemand, "rail/brake/demand", self._on_demand, LOSSLESS_QOS)
        declare_sched_priority(self)
        self.get_logger().info(
            f"controller plugin {self._plugin_cls.NAME!r} {self._plugin_params}, "
            f"reading {sorted({'state', *sources})} and the demand"
        )

    def _on_state(self, data: bytes) -> None:
        sec, nanosec, *fields = self._states.read(data)
        frame_id = self._states.message.header.frame_id  # a fitting message shares its strings
        self._store("state", StateView(Header(Stamp(sec, nanosec), frame_id), *fields))

    def _store(self, source: str, msg: Any) -> None:
        self._pending.setdefault(stamp_ns(msg.header.stamp), {})[source] = msg
        self._answer_ready()

    def _on_demand(self, msg: BrakeDemand) -> None:
        self._demands[stamp_ns(msg.header.stamp)] = msg
        self._answer_ready()

    def _answer_ready(self) -> None:
        """Answer, oldest first, each stamp whose inputs and demand are all there."""
        for key in sorted(self._pending):
            entry = self._pending[key]
            if not self._needs <= entry.keys():
                continue
            demand = self._demand_for(key, entry["state"])
            if demand is None:
                return  # later states need this demand, or a newer one, too
            for old in [k for k in self._pending if k <= key]:
                del self._pending[old]  # an older stamp that never completed is stale by now
            self._answer(entry, demand)

    def _demand_for(self, key: int, state: StateView) -> BrakeDemand | None:
        """The demand answering the state stamped key, or None while it is still to come."""
        newest = take_newest(self._demands, key)
        if newest is not None:
            self._demand = newest
        demand = self._demand
        if demand is not None and demand_holds(demand, state.header.stamp, state.s):
            return demand
        return None

    def _answer(self, entry: dict[str, Any], demand: BrakeDemand) -> None:
        inp = controller_input(
            entry["state"], demand, entry.get("brake_status"), entry.get("sensors"),
            self._wheel_radius,
        )  # fmt: skip
        out = self._step(inp)
        self._publish(entry["state"], inp, out)

    def _step(self, inp: ControllerInput) -> ControllerOutput:
        n_axles = len(inp.slip_resultant)
        if self._controller is None or self._controller.n_axles != n_axles:
            self._controller = self._plugin_cls(n_axles, self._plugin_params)
        try:
            return self._controller.step(inp)
        except Exception as exc:
            if not self._faulted:
                self.get_logger().error(f"plugin step failed, passing the demand through: {exc!r}")
            self._faulted = True
            return ControllerOutput(
                pressure=(inp.demand_pressure,) * n_axles,
                mode=(MODE_APPLY,) * n_axles,
                slip=inp.slip_resultant,
                active=False,
            )

    def _publish(self, state: StateView, inp: ControllerInput, out: ControllerOutput) -> None:
        if self._subscribers:
            wait_for_subscribers(self, self._pub_command, self._subscribers)
            if self._subscribers > 1:  # the status has no plant among its subscribers
                wait_for_subscribers(self, self._pub_status, self._subscribers - 1)
            self._subscribers = 0
        assert self._controller is not None
        sec, nanosec = state.header.stamp
        pressure = [float(p) for p in out.pressure]
        mode = [int(m) for m in out.mode]
        self._command.publish(
            lambda: _command_message(state, pressure, mode),
            lambda _: [sec, nanosec, sec, nanosec, state.step, *pressure, *mode],
            key=state.header.frame_id,
        )
        threshold, hysteresis = self._controller.threshold(), self._controller.hysteresis()
        slip = [float(s) for s in out.slip]
        active = bool(out.active)
        self._status.publish(
            lambda: _status_message(
                self._plugin_cls.NAME, state, slip, mode, (threshold, hysteresis), active
            ),
            lambda _: [sec, nanosec, sec, nanosec, *slip, *mode, threshold, hysteresis, active],
        )


def _command_message(state: StateView, pressure: list[float], mode: list[int]) -> BrakeCommand:
    command = BrakeCommand()
    command.header.stamp = _time(state.header.stamp)
    command.header.frame_id = state.header.frame_id
    command.answers_stamp = _time(state.header.stamp)
    command.answers_step = state.step
    command.pressure = pressure
    command.mode = mode
    return command


def _status_message(
    controller: str,
    state: StateView,
    slip: list[float],
    mode: list[int],
    band: tuple[float, float],
    active: bool,
) -> AbsStatus:
    status = AbsStatus()
    status.header.stamp = _time(state.header.stamp)
    status.answers_stamp = _time(state.header.stamp)
    status.controller = controller
    status.slip = slip
    status.mode = mode
    status.threshold, status.hysteresis = band
    status.active = active
    return status


def _time(stamp: Stamp) -> Time:
    return Time(sec=stamp.sec, nanosec=stamp.nanosec)


def controller_input(
    state: TruthState | StateView,
    demand: BrakeDemand,
    status: BrakeStatus | None,
    sensors: AxleSpeed | None,
    wheel_radius: float,
) -> ControllerInput:
    """Per-axle controller view of step k; the larger creepage of the two wheels counts.

    Without sensors or brake status (the plugin does not read them) their fields are NaN."""
    unread = (math.nan,) * len(state.omega_left)
    return ControllerInput(
        t=stamp_seconds(state.header.stamp),
        step=int(state.step),
        v=float(state.v),
        acceleration=float(state.acceleration),
        demand_pressure=float(demand.pressure),
        wheel_radius=wheel_radius,
        omega=tuple(
            0.5 * (wl + wr) for wl, wr in zip(state.omega_left, state.omega_right, strict=True)
        ),
        axle_speed_measured=unread if sensors is None else tuple(map(float, sensors.axle_speed)),
        creepage_x=_larger(state.creepage_x_left, state.creepage_x_right),
        creepage_y=tuple(float(c) for c in state.creepage_y),
        slip_resultant=_larger(state.creepage_resultant_left, state.creepage_resultant_right),
        pressure=unread if status is None else tuple(map(float, status.pressure)),
    )


def _larger(left: Sequence[float], right: Sequence[float]) -> tuple[float, ...]:
    return tuple(max(float(a), float(b)) for a, b in zip(left, right, strict=True))


def main(args: Sequence[str] | None = None) -> int:
    """`ros2 run rail_abs_controller controller_host --ros-args -p plugin:=<name>`."""
    return spin_node(lambda: ControllerHost("controller_host", "bang_bang"), args)


def bang_bang_main(args: Sequence[str] | None = None) -> int:
    """`ros2 run rail_abs_controller bang_bang`: the paper's controller."""
    return spin_node(lambda: ControllerHost("bang_bang", "bang_bang"), args)


if __name__ == "__main__":
    sys.exit(main())
