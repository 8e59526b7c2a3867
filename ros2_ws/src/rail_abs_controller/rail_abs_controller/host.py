"""The controller host node: runs any controller plugin behind the topic contract.

It joins the plant's truth state with the optional inputs its plugin reads (sensors, brake
status; `Controller.INPUTS`) by exact stamp (the lock-step contract: everything for step k
carries stamp t_k), and with the driver's demand that answers that state: one stamped t_k, or an
earlier one whose horizons cover it (BrakeDemand.msg). It then builds a `ControllerInput`, calls
the plugin's `step`, and publishes `rail/brake/command` with the answered stamp and
`rail/abs/status`.

With `truth_inputs` false (a measured-only controller) the host does not subscribe to the truth
state: it answers each sensor sample (AxleSpeed.step and stamp), and the plugin's truth fields are
NaN (api.measured_only). A plugin with NEEDS_TRUTH refuses to start so. Without the position, a
demand's position horizon cannot be checked: the driver must then answer every state.

A faulty plugin never stops the answers: a step that raises, or returns what is no command,
is answered with the driver's demand, and a step that takes longer than `step_timeout` of wall
time switches the plugin off for the rest of the run (the demand from then on). Each such
answer's `AbsStatus` carries the fault and what happened (`AbsStatus.FAULT_*`), so the bag
holds every one. The plugin's parameters are declared under `params.` (`params.threshold`),
apart from the host's own.

The inputs are read straight from their CDR bytes (`StateView`, `SensorsView`, `BrakeView`,
through `rail_abs_controller.cdr.FieldReader`), and the answers are packed the same way.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from functools import partial
from typing import Any, NamedTuple

from builtin_interfaces.msg import Time
from rclpy.node import Node

from rail_abs_controller import plugin_loader
from rail_abs_controller.api import (
    OPTIONAL_INPUTS,
    Controller,
    ControllerInput,
    ControllerOutput,
    check_truth_access,
    fail_safe,
    failure_detail,
)
from rail_abs_controller.cdr import FieldReader
from rail_abs_controller.errors import ControllerError, PluginInterfaceError
from rail_abs_controller.ros import (
    LOSSLESS_QOS,
    PackedPublisher,
    declare_bool,
    declare_float,
    declare_int,
    declare_sched_priority,
    declare_str,
    demand_holds,
    qos_for,
    spin_node,
    stamp_ns,
    stamp_seconds,
    take_newest,
    wait_for_subscribers,
)
from rail_abs_controller.scheduling import cpus_text
from rail_abs_msgs.msg import (
    AbsStatus,
    AxleSpeed,
    BrakeCommand,
    BrakeDemand,
    BrakeStatus,
    TruthState,
)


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


class SensorsView(NamedTuple):
    """The AxleSpeed fields the host reads."""

    header: Header
    step: int  # (-)
    axle_speed: tuple[float, ...]  # (rad/s)
    valid: tuple[bool, ...]
    has_accelerometer: bool
    acceleration: float  # (m/s^2)


class BrakeView(NamedTuple):
    """The BrakeStatus fields the host reads."""

    header: Header
    pressure: tuple[float, ...]  # (Pa)


class ViewReader:
    """Raw CDR bytes of one message type to a view (StateView, ...) whose first field is the
    header, through rail_abs_controller.cdr.FieldReader."""

    def __init__(self, msg_type: type, view: Any) -> None:
        self._view = view
        self._reader = FieldReader(msg_type, ("header.stamp.sec", "header.stamp.nanosec",
                                              *view._fields[1:]))  # fmt: skip

    def __call__(self, data: bytes) -> Any:
        sec, nanosec, *fields = self._reader.read(data)
        frame_id = self._reader.message.header.frame_id  # a fitting message shares its strings
        return self._view(Header(Stamp(sec, nanosec), frame_id), *fields)


# what the host subscribes to, by source: topic, type and view (OPTIONAL_INPUTS names the rest)
_SOURCES = {
    "state": ("rail/truth/state", TruthState, StateView),
    "sensors": (OPTIONAL_INPUTS["sensors"], AxleSpeed, SensorsView),
    "brake_status": (OPTIONAL_INPUTS["brake_status"], BrakeStatus, BrakeView),
}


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
                self, PARAMS_PREFIX + key, spec.default, spec.description, spec.minimum,
                spec.maximum,
            )
            for key, spec in self._plugin_cls.PARAMETERS.items()
        }  # fmt: skip
        self._fails_at = declare_float(
            self, "fails_at", -1.0,
            "simulated time at which the unit fails and answers the driver's demand from then on "
            "(a scenario's controller_failure, a test of the fail-safe); negative: never (s)",
            -1.0, 1e5,
        )  # fmt: skip
        self._step_timeout = declare_float(
            self, "step_timeout", 0.25,
            "wall time one plugin step may take; a longer one switches the plugin off for the "
            "rest of the run (s)", 1e-4, 600.0,
        )  # fmt: skip
        self._wheel_radius = declare_float(
            self, "wheel_radius", 0.42, "nominal wheel rolling radius r0 (m)", 0.1, 1.5
        )
        self._subscribers = declare_int(
            self, "expected_subscribers", 1, "subscribers to wait for before answering", 1, 100
        )
        self._truth_inputs = declare_bool(
            self, "truth_inputs", True,
            "read the truth state; false: measurements only, the controller's truth fields NaN, "
            "each answer keyed on the sensor sample (the driver must answer every state)",
        )  # fmt: skip
        check_truth_access(self._plugin_cls, self._truth_inputs)
        check_plugin(self._plugin_cls, self._plugin_params)  # before any message
        if self._plugin_cls.PEAK_HOLD:  # the oracle: its peaks are held by an in-process plant
            msg = f"plugin {self._plugin_cls.NAME!r} runs in process only, not in a node"
            raise PluginInterfaceError(msg)
        self._controller: Controller | None = None
        self._pending: dict[int, dict[str, Any]] = {}  # stamp: {source: message}
        self._demands: dict[int, BrakeDemand] = {}  # stamp: demands not yet in force
        self._demand: BrakeDemand | None = None  # the demand in force
        self._faults = 0  # answers the plugin did not give (-)
        self._switched_off = ""  # why the plugin no longer runs, once it has overrun
        self._warned = False  # about a demand's position horizon, measured only
        self._pub_command = self.create_publisher(BrakeCommand, "rail/brake/command", LOSSLESS_QOS)
        self._pub_status = self.create_publisher(AbsStatus, "rail/abs/status", LOSSLESS_QOS)
        self._command = PackedPublisher(self, self._pub_command)
        self._status = PackedPublisher(self, self._pub_status)
        inputs = set(self._plugin_cls.INPUTS) | (set() if self._truth_inputs else {"sensors"})
        self._needs = {"state", *inputs}
        sources = sorted({"state", *inputs} if self._truth_inputs else inputs)
        for source in sources:  # read raw, straight from their bytes
            topic, msg_type, view = _SOURCES[source]
            reader = ViewReader(msg_type, view)
            self.create_subscription(
                msg_type, topic, partial(self._on_raw, source, reader), LOSSLESS_QOS, raw=True
            )
        demand = "rail/brake/demand"
        self.create_subscription(BrakeDemand, demand, self._on_demand, qos_for(demand))
        declare_sched_priority(self)
        check_overrides(self)
        self.get_logger().info(
            f"controller plugin {self._plugin_cls.NAME!r} {self._plugin_params}, "
            f"reading {sorted({'state', *sources})} and the demand, on CPU(s) {cpus_text()}"
        )

    def _on_raw(self, source: str, reader: ViewReader, data: bytes) -> None:
        self._store(source, reader(data))

    def _store(self, source: str, msg: Any) -> None:
        entry = self._pending.setdefault(stamp_ns(msg.header.stamp), {})
        entry[source] = msg
        if source == "sensors" and not self._truth_inputs:
            entry["state"] = blind_state(msg)
        self._answer_ready()

    def _on_demand(self, msg: BrakeDemand) -> None:
        self._demands[stamp_ns(msg.header.stamp)] = msg
        if not self._truth_inputs and math.isfinite(msg.valid_until_distance) and not self._warned:
            self._warned = True
            self.get_logger().warning(
                "a demand holds up to a position, which a controller without the truth cannot "
                "check: it waits for the demand of each state instead (run the driver with "
                "every_step)"
            )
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
        answer = self._step(inp)
        if answer.fault != AbsStatus.FAULT_NONE:
            self._faults += 1
            if self._faults == 1 or answer.fault == AbsStatus.FAULT_OVERRUN:
                self.get_logger().error(
                    f"plugin fault at step {inp.step} (t = {inp.t:.3f} s): {answer.detail}; "
                    "passing the demand through"
                )
        self._publish(entry["state"], answer)

    def _step(self, inp: ControllerInput) -> Answer:
        """The plugin's answer to inp, or the demand with the fault that replaced it."""
        n_axles = len(inp.slip_resultant)
        if 0.0 <= self._fails_at <= inp.t:
            return fallback(inp, AbsStatus.FAULT_FAILED, failure_detail(self._fails_at))
        if self._switched_off:
            return fallback(inp, AbsStatus.FAULT_SWITCHED_OFF, self._switched_off)
        try:
            if self._controller is None or self._controller.n_axles != n_axles:
                self._controller = self._plugin_cls(n_axles, self._plugin_params)
            start = time.monotonic()  # the step alone: a constructor may take its time
            answer = checked_answer(self._controller.step(inp))
            took = time.monotonic() - start
        except Exception as exc:
            return fallback(inp, AbsStatus.FAULT_RAISED, f"step raised {exc!r}")
        if took > self._step_timeout:
            self._switched_off = (
                f"switched off at step {inp.step}: a step took {took:.3f} s of wall time, "
                f"step_timeout {self._step_timeout} s"
            )
            return fallback(inp, AbsStatus.FAULT_OVERRUN, self._switched_off)
        return answer

    def _publish(self, state: StateView, answer: Answer) -> None:
        if self._subscribers:
            wait_for_subscribers(self, self._pub_command, self._subscribers)
            if self._subscribers > 1:  # the status has no plant among its subscribers
                wait_for_subscribers(self, self._pub_status, self._subscribers - 1)
            self._subscribers = 0
        sec, nanosec = state.header.stamp
        pressure, mode, slip, active = answer.pressure, answer.mode, answer.slip, answer.active
        self._command.publish(
            lambda: _command_message(state, pressure, mode),
            lambda _: [sec, nanosec, sec, nanosec, state.step, *pressure, *mode],
            key=state.header.frame_id,
        )
        threshold, hysteresis = self._band()
        fault, detail, found = answer.fault, answer.detail, answer.sensor_fault
        self._status.publish(
            lambda: _status_message(
                self._plugin_cls.NAME, state, answer, (threshold, hysteresis)
            ),
            lambda _: [
                sec, nanosec, sec, nanosec, *slip, *mode, threshold, hysteresis, active, fault,
                *found,
            ],
            key=(detail, len(found)),
        )  # fmt: skip

    def _band(self) -> tuple[float, float]:
        """The plugin's threshold and hysteresis; NaN where it cannot say."""
        try:
            assert self._controller is not None
            return float(self._controller.threshold()), float(self._controller.hysteresis())
        except Exception:
            return math.nan, math.nan


PARAMS_PREFIX = "params."  # the plugin's parameters, apart from the host's own
MAX_MODE = 255  # BrakeCommand.mode is uint8


class Answer(NamedTuple):
    """What the host publishes for one state: the plugin's output as plain values, or the
    demand with the fault that replaced it."""

    pressure: list[float]  # (Pa)
    mode: list[int]  # BrakeCommand.MODE_* (-)
    slip: list[float]  # (-)
    active: bool
    fault: int  # AbsStatus.FAULT_* (-)
    detail: str  # what happened, where fault is not FAULT_NONE
    sensor_fault: list[bool]  # per axle, the controller's finding; [] where it cannot say


def checked_answer(out: object) -> Answer:
    """A plugin's output as the values a BrakeCommand carries; TypeError or ValueError where
    it cannot be one. Values the messages carry but no valve can use (NaN, a negative pressure,
    an unknown mode, another axle count) pass: the plant's supervision refuses them."""
    if not isinstance(out, ControllerOutput):
        msg = f"step returned {type(out).__name__}, not a ControllerOutput"
        raise TypeError(msg)
    mode = [int(m) for m in out.mode]
    if not all(0 <= m <= MAX_MODE for m in mode):
        msg = f"step returned mode {mode}: a BrakeCommand mode is 0-{MAX_MODE}"
        raise ValueError(msg)
    pressure = [float(p) for p in out.pressure]
    slip = [float(x) for x in out.slip]
    return Answer(
        pressure, mode, slip, bool(out.active), 0, "", [bool(f) for f in out.sensor_fault]
    )


def check_overrides(node: Node) -> None:
    """ValueError for a parameter given (-p, --params-file) that the node does not declare,
    such as a plugin parameter without its params. prefix: it would be ignored otherwise."""
    declared = set(node._parameters)  # rclpy has no public list of either
    unknown = sorted(set(node._parameter_overrides) - declared)
    if unknown:
        allowed = ", ".join(sorted(declared))
        msg = f"parameter(s) {unknown} not declared by {node.get_name()}; allowed: {allowed}"
        raise ValueError(msg)


def check_plugin(cls: type[Controller], params: dict[str, float], n_axles: int = 1) -> None:
    """Construct the plugin once, so that bad parameters, or a constructor that fails, stop
    the node before it answers anything: ControllerError, or ValueError naming the failure."""
    try:
        cls(n_axles, params)
    except ControllerError:
        raise
    except Exception as exc:
        msg = f"plugin {cls.NAME!r}: its constructor raised {exc!r}"
        raise PluginInterfaceError(msg) from exc


def fallback(inp: ControllerInput, fault: int, detail: str) -> Answer:
    """The driver's demand on every axle (api.fail_safe), in place of the plugin's answer."""
    return checked_answer(fail_safe(inp))._replace(fault=fault, detail=detail)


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
    controller: str, state: StateView, answer: Answer, band: tuple[float, float]
) -> AbsStatus:
    status = AbsStatus()
    status.header.stamp = _time(state.header.stamp)
    status.answers_stamp = _time(state.header.stamp)
    status.controller = controller
    status.slip = answer.slip
    status.mode = answer.mode
    status.threshold, status.hysteresis = band
    status.active = answer.active
    status.fault = answer.fault
    status.fault_detail = answer.detail
    status.sensor_fault = answer.sensor_fault
    return status


def _time(stamp: Stamp) -> Time:
    return Time(sec=stamp.sec, nanosec=stamp.nanosec)


def controller_input(
    state: TruthState | StateView,
    demand: BrakeDemand,
    status: BrakeStatus | BrakeView | None,
    sensors: AxleSpeed | SensorsView | None,
    wheel_radius: float,
) -> ControllerInput:
    """Per-axle controller view of step k; the larger creepage of the two wheels counts.

    Without sensors or brake status (the plugin does not read them) their fields are NaN."""
    unread = (math.nan,) * len(state.omega_left)
    accelerometer = math.nan
    if sensors is not None and sensors.has_accelerometer:
        accelerometer = float(sensors.acceleration)
    omega = zip(state.omega_left, state.omega_right, strict=True)
    return ControllerInput.of(
        stamp_seconds(state.header.stamp),  # t
        int(state.step),
        float(state.v),
        float(state.acceleration),
        float(demand.pressure),
        wheel_radius,
        tuple([0.5 * (float(wl) + float(wr)) for wl, wr in omega]),  # omega
        unread if sensors is None else tuple(map(float, sensors.axle_speed)),
        _larger(state.creepage_x_left, state.creepage_x_right),  # creepage_x
        tuple(map(float, state.creepage_y)),
        _larger(state.creepage_resultant_left, state.creepage_resultant_right),  # slip_resultant
        unread if status is None else tuple(map(float, status.pressure)),
        () if sensors is None else tuple(map(bool, sensors.valid)),  # axle_speed_valid
        accelerometer,  # acceleration_measured
    )


def blind_state(sensors: SensorsView) -> StateView:
    """The state a controller without the truth answers: the sensor sample's stamp and step,
    every truth field NaN (its position too: a demand's position horizon cannot be checked)."""
    nan = math.nan
    axles = (nan,) * len(sensors.axle_speed)
    header = Header(Stamp(sensors.header.stamp.sec, sensors.header.stamp.nanosec), "track")
    return StateView(header, int(sensors.step), nan, nan, nan, *(axles,) * 7)


def _larger(left: Sequence[float], right: Sequence[float]) -> tuple[float, ...]:
    if len(left) != len(right):
        msg = f"{len(left)} left wheels, {len(right)} right"
        raise ValueError(msg)
    return tuple(map(max, map(float, left), map(float, right)))


def main(args: Sequence[str] | None = None) -> int:
    """`ros2 run rail_abs_controller controller_host --ros-args -p plugin:=<name>`."""
    return spin_node(lambda: ControllerHost("controller_host", "bang_bang"), args)


def bang_bang_main(args: Sequence[str] | None = None) -> int:
    """`ros2 run rail_abs_controller bang_bang`: the paper's controller."""
    return spin_node(lambda: ControllerHost("bang_bang", "bang_bang"), args)


if __name__ == "__main__":
    sys.exit(main())
