"""The plant node: owns the wheelset model, simulated time and the brake unit's supervision.

Lock-step (default): for step k the plant publishes the truth state, the sensors, the brake status
and /clock, all stamped t_k. It waits for the controller's command that answers t_k, and for the
driver's demand where the demand in force does not cover t_k (BrakeDemand.msg). The supervisor
turns them into valve commands, and the model advances one period to t_{k+1}. Where the valve's
dead time is a period or more, that command reaches the cylinder only after t_{k+1}: in lock-step
the plant then integrates the period, and packs the truth state and sensors of t_{k+1}, while the
command is in flight, and queues the command when it comes (Plant.lookahead). The state goes out
as soon as the command has come, the supervision and the rest of the outputs after it; where the
controller reads the brake status too, the state goes out with it, in one burst. Results do not
depend on machine load.
Real-time mode paces the steps by the wall clock and uses the latest command, measuring latency
and deadline misses (rail/sim/timing).

The run ends when the vehicle is at rest, or at the scenario's time or distance limit. The final
state is answered like every other, then rail/sim/status reports the end and the published counts.

Each topic's first message is built as a message; later ones are packed straight from the
model's output through the layout that message gave (rail_abs_controller.ros.PackedPublisher).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from rail_abs_controller.api import OPTIONAL_INPUTS
from rail_abs_controller.cdr import FieldReader
from rail_abs_controller.ros import (
    LOSSLESS_QOS,
    MessageLoop,
    PackedPublisher,
    declare_bool,
    declare_float,
    declare_sched_priority,
    declare_str,
    demand_holds,
    note_stop_signals,
    qos_for,
    run_node,
    stamp_ns,
    take_newest,
)
from rail_abs_controller.scheduling import cpus_text
from rail_abs_msgs.msg import (
    AxleSpeed,
    BrakeCommand,
    BrakeDemand,
    BrakeStatus,
    ControlTiming,
    SimStatus,
    TruthState,
)
from rail_abs_sim import topics
from rail_abs_sim.model.outputs import PlantOutput, TruthSample
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.model.sensors import AxleSpeedSample
from rail_abs_sim.nodes.foreign import CHECK_PERIOD, foreign_publishers
from rail_abs_sim.nodes.plant_messages import (
    COMMAND_FIELDS,
    BrakeFields,
    CommandView,
    TimingFields,
    sensors_message,
    stamp_at,
    truth_message,
)
from rail_abs_sim.supervision import SupervisionParams, Supervisor, ValveState

DELIVERY_TIMEOUT = 10.0  # longest wait of an interrupted plant for its readers (s)
State = tuple[tuple[str, Any], ...]  # a step's truth state and sensors: (topic, packed message)


@dataclass(frozen=True)
class PlantNodeParams:
    """The plant node's ROS parameters (the vehicle's come from the scenario file)."""

    scenario: str  # scenario YAML file
    mode: str  # lockstep | realtime
    expect_controller: bool  # a controller answers each state (False: ABS off)
    controller_reads_truth: bool  # the controller subscribes to the truth state
    expect_recorder: bool  # wait for a recorder before the first step
    controller_inputs: tuple[str, ...]  # optional inputs the controller reads (OPTIONAL_INPUTS)
    answer_timeout: float  # lock-step wall wait for one answer (s)
    start_timeout: float  # wall wait for the graph to connect (s)
    settle_time: float  # wall wait after the graph connected (s)
    progress_period: float  # simulated time between progress lines (s)
    dt: float  # control period overriding the scenario's, 0 keeps it (s)
    stay_after_end: bool  # keep serving after the end until SIGINT
    sched_priority: int  # SCHED_FIFO priority of the process's threads, 0: default scheduler (-)
    supervision: SupervisionParams


def declare_parameters(node: Node) -> PlantNodeParams:
    """Declare every plant parameter with its description and range; refuse bad values."""
    f = declare_float
    params = PlantNodeParams(
        scenario=declare_str(node, "scenario", "", "scenario YAML file"),
        mode=declare_str(node, "mode", "lockstep", "lockstep | realtime"),
        expect_controller=declare_bool(
            node, "expect_controller", True, "a controller answers each state (False: ABS off)"
        ),
        controller_reads_truth=declare_bool(
            node, "controller_reads_truth", True,
            "the controller subscribes to the truth state (false: it answers the sensors)",
        ),
        expect_recorder=declare_bool(
            node, "expect_recorder", False, "wait for a recorder before the first step"
        ),
        controller_inputs=_inputs(declare_str(
            node, "controller_inputs", "",
            "comma-separated optional inputs the controller reads (sensors, brake_status): the "
            "plant waits for it to subscribe to them before the first step",
        )),
        answer_timeout=f(node, "answer_timeout", 2.0, "lock-step wall wait for one answer (s)",
                         0.0, 600.0),
        start_timeout=f(node, "start_timeout", 60.0, "wall wait for the graph to connect (s)",
                        0.0, 3600.0),
        settle_time=f(node, "settle_time", 0.1, "wall wait after the graph connected (s)",
                      0.0, 60.0),
        progress_period=f(node, "progress_period", 1.0,
                          "simulated time between progress lines (s)", 0.0, 3600.0),
        dt=f(node, "dt", 0.0, "control period overriding the scenario's; 0 keeps it (s)",
             0.0, 0.1),
        stay_after_end=declare_bool(
            node, "stay_after_end", False, "after the end status, keep running until SIGINT"
        ),
        sched_priority=declare_sched_priority(node),  # applied at once, DDS threads included
        supervision=SupervisionParams(
            command_timeout=f(node, "command_timeout", 0.1,
                              "age at which a command is stale (s)", 1e-6, 60.0),
            max_vent_time=f(node, "max_vent_time", 7.0, "longest continuous venting (s)",
                            1e-3, 600.0),
            vent_fraction=f(node, "vent_fraction", 0.5,
                            "venting: command below this x demand (-)", 0.0, 1.0),
        ),
    )  # fmt: skip
    unknown = sorted(set(params.controller_inputs) - set(OPTIONAL_INPUTS))
    if unknown:
        msg = (
            f"parameter controller_inputs = {','.join(params.controller_inputs)!r}: "
            f"{unknown} unknown; allowed: {','.join(OPTIONAL_INPUTS)}"
        )
        raise ValueError(msg)
    if params.mode not in ("lockstep", "realtime"):
        msg = f"parameter mode = {params.mode!r}: allowed lockstep | realtime"
        raise ValueError(msg)
    if not params.scenario:
        msg = "parameter scenario = '': give the scenario file, e.g. -p scenario:=paper.yaml"
        raise ValueError(msg)
    return params


def _inputs(text: str) -> tuple[str, ...]:
    return tuple(item.strip() for item in text.split(",") if item.strip())


class PlantNode(Node):
    """Thin adapter: callbacks store the latest messages, the step loop consumes them."""

    def __init__(self) -> None:
        super().__init__("plant")
        self.params = params = declare_parameters(self)
        scenario = load_scenario(params.scenario)
        self.scenario = scenario.replace(dt=params.dt) if params.dt > 0.0 else scenario
        self.model = Plant.from_scenario(self.scenario)
        self.supervisor = Supervisor(
            self.model.n_axles, params.supervision, self.model.params.valve_type
        )
        self.dt_ns = round(self.scenario.dt * 1e9)
        self.exit_code = 0
        self._commands: dict[int, CommandView] = {}
        self._command_reader = FieldReader(BrakeCommand, COMMAND_FIELDS)
        self._demands: dict[int, BrakeDemand] = {}
        self._valve: ValveState | None = None
        self._demand: BrakeDemand | None = None  # the demand in force
        self._demand_pressure = 0.0
        self._missed = False
        self._signals: list[int] = []  # SIGINT and SIGTERM received (run)
        # the newest step whose outputs are all out, while the run goes on (None: not yet begun,
        # or over)
        self._last_step: int | None = None
        self._state_sent = -1  # the newest step whose truth state and sensors are out
        # where the controller reads the brake status too, the next state waits for it, and
        # every output of a step goes out in one burst (compute_ahead)
        self._state_first = "brake_status" not in params.controller_inputs
        self._published = {name: 0 for name in topics.PLANT_TOPICS}
        self._pubs = {
            topics.CLOCK: self.create_publisher(Clock, topics.CLOCK, LOSSLESS_QOS),
            topics.TRUTH: self.create_publisher(TruthState, topics.TRUTH, LOSSLESS_QOS),
            topics.SENSORS: self.create_publisher(AxleSpeed, topics.SENSORS, LOSSLESS_QOS),
            topics.BRAKE_STATUS: self.create_publisher(
                BrakeStatus, topics.BRAKE_STATUS, LOSSLESS_QOS
            ),
            topics.SIM_STATUS: self.create_publisher(SimStatus, topics.SIM_STATUS, LOSSLESS_QOS),
            topics.TIMING: self.create_publisher(ControlTiming, topics.TIMING, LOSSLESS_QOS),
        }
        self.create_subscription(
            BrakeCommand, topics.COMMAND, self._on_command, LOSSLESS_QOS, raw=True
        )
        self.create_subscription(
            BrakeDemand, topics.DEMAND, self._on_demand, qos_for(topics.DEMAND)
        )
        self._sent_wall: dict[int, float] = {}
        self._latency: dict[int, float] = {}
        self._names = {t: self.resolve_topic_name(t) for t in topics.PLANT_TOPICS}
        self._packed = {
            topic: PackedPublisher(self, self._pubs[topic])
            for topic in (topics.TRUTH, topics.SENSORS, topics.BRAKE_STATUS, topics.CLOCK,
                          topics.TIMING)
        }  # fmt: skip

    # ---------------------------------------------------------------- callbacks store

    def _step_at(self, t_ns: int) -> int:
        """The step a stamp belongs to (the topic contract keys answers by stamp), from ns."""
        return round(t_ns / self.dt_ns)

    def _on_command(self, data: bytes) -> None:
        sec, nanosec, pressure, mode = self._command_reader.read(data)
        command = CommandView(sec * 1_000_000_000 + nanosec, pressure, tuple(map(int, mode)))
        step = self._step_at(command.answers_ns)
        self._commands[step] = command
        self._missed = False  # the controller is alive: wait for it again
        sent = self._sent_wall.pop(step, None)
        if sent is not None:
            self._latency[step] = time.monotonic() - sent

    def _on_demand(self, msg: BrakeDemand) -> None:
        self._demands[self._step_at(stamp_ns(msg.header.stamp))] = msg

    # ---------------------------------------------------------------- publishing

    def _publish(self, topic: str, msg: Any) -> None:
        self._pubs[topic].publish(msg)
        self._published[topic] += 1

    def _pack(self, topic: str, t_ns: int, source: Any, build: Callable[[], Any]) -> Any:
        """An output packed from source's attributes (PackedPublisher.pack), to publish."""
        sec, nanosec = divmod(t_ns, 1_000_000_000)
        return self._packed[topic].pack(build, lambda lay: lay.values_from(source, sec, nanosec))

    def _publish_packed(self, topic: str, t_ns: int, source: Any, build: Callable[[], Any]) -> None:
        self._publish(topic, self._pack(topic, t_ns, source, build))

    def pack_state(self, step: int, truth: TruthSample, sensors: AxleSpeedSample) -> State:
        """Step k's truth state and sensors, packed: what the controller answers."""
        t_ns = step * self.dt_ns  # messages, and their stamps, are built only when not packed
        return (
            (topics.TRUTH, self._pack(topics.TRUTH, t_ns, truth,
                                      lambda: truth_message(truth, stamp_at(t_ns)))),
            (topics.SENSORS, self._pack(topics.SENSORS, t_ns, sensors,
                                        lambda: sensors_message(sensors, stamp_at(t_ns)))),
        )  # fmt: skip

    def send_state(self, step: int, state: State) -> None:
        """Publish step k's packed state, the truth first: the driver answers it at once, the
        controller joins the rest with it by stamp."""
        self._sent_wall[step] = time.monotonic()
        for topic, payload in state:
            self._publish(topic, payload)
        self._state_sent = step

    def publish_outputs(self, out: PlantOutput, demand: float, state: State | None) -> None:
        """Step k's messages: its truth state and sensors (state: packed ahead; None: packed
        now), unless they are out already, then the brake status and /clock, in one burst."""
        t_ns = out.k * self.dt_ns
        brake = self._pack_brake(out, t_ns, demand)
        if self._state_sent != out.k:
            self.send_state(out.k, state or self.pack_state(out.k, out.truth, out.sensors))
        self._publish(topics.BRAKE_STATUS, brake)
        self._publish_packed(topics.CLOCK, t_ns, None, lambda: Clock(clock=stamp_at(t_ns)))
        self._last_step = out.k

    def _pack_brake(self, out: PlantOutput, t_ns: int, demand_pressure: float) -> Any:
        """The brake status; packed unless it carries supervision events (a sequence of
        messages, which has no fixed layout)."""
        valve = self._valve
        n = self.model.n_axles
        counters = self.supervisor.counters
        fields = BrakeFields(
            demand_pressure=float(demand_pressure),
            pressure=out.brake.pressure,
            pressure_command=out.brake.pressure_command,
            torque=out.brake.torque,
            vent_time=valve.vent_time if valve else (0.0,) * n,
            supervision=valve.supervision if valve else (0,) * n,
            events=valve.events if valve else (),
            commands_rejected=counters.rejected,
            commands_clamped=counters.clamped,
            commands_stale=counters.stale_steps,
            valve_mode=out.brake.valve_mode,
            air_used=out.brake.air_used,
            valve_type=out.brake.valve_type,
        )
        if fields.events:
            return fields.message(stamp_at(t_ns))
        return self._pack(topics.BRAKE_STATUS, t_ns, fields, lambda: fields.message(stamp_at(t_ns)))

    def publish_status(self, step: int, phase: int, end_reason: int, detail: str) -> None:
        msg = SimStatus()
        msg.header.stamp = stamp_at(step * self.dt_ns)
        msg.phase = phase
        msg.end_reason = end_reason
        msg.detail = detail
        msg.step = step
        self._published[topics.SIM_STATUS] += 1  # this message counts itself
        msg.topics = [self._names[t] for t in topics.PLANT_TOPICS]
        msg.published = [self._published[t] for t in topics.PLANT_TOPICS]
        self._pubs[topics.SIM_STATUS].publish(msg)

    def publish_timing(self, step: int, missed: bool) -> None:
        timing = TimingFields(step, float(self._latency.pop(step, math.nan)), missed)
        self._sent_wall.pop(step, None)  # unanswered steps leave nothing behind
        t_ns = step * self.dt_ns
        self._publish_packed(topics.TIMING, t_ns, timing, lambda: timing.message(stamp_at(t_ns)))

    # ---------------------------------------------------------------- the step loop

    def _answered(self, out: PlantOutput, wait_for_command: bool) -> bool:
        command_ok = not (wait_for_command and self.params.expect_controller)
        return (command_ok or out.k in self._commands) and self._demand_known(out)

    def _demand_known(self, out: PlantOutput) -> bool:
        """A demand answering step k has come: stamped t_k, or in force and covering t_k."""
        if out.k in self._demands:
            return True
        known = [k for k in self._demands if k < out.k]
        demand = self._demands[max(known)] if known else self._demand
        at = stamp_at(out.k * self.dt_ns)
        return demand is not None and demand_holds(demand, at, out.truth.s)

    def valve_for(
        self, step: int, t: float, demand_pressure: float
    ) -> tuple[tuple[float, ...], tuple[int, ...]]:
        """Supervised valve commands, pressures and modes, for the period after step (ABS off:
        the demand itself, every valve applying)."""
        if not self.params.expect_controller:
            self._valve = None
            return (demand_pressure,) * self.model.n_axles, (0,) * self.model.n_axles
        command = take_newest(self._commands, step)
        if command is not None:
            answers_t = command.answers_ns * 1e-9
            self.supervisor.accept(command.pressure, answers_t, demand_pressure, command.mode)
        self._valve = self.supervisor.valve(t, demand_pressure)
        for event in self._valve.events:  # one per burst or transition, so logged once
            self.get_logger().warning(f"supervision: {event.detail} (kind {event.kind})")
        return self._valve.pressure, self._valve.mode

    def demand_for(self, step: int) -> float:
        """The demand answering step (or the newest older one; else the last known), in Pa."""
        demand = take_newest(self._demands, step)
        if demand is not None:
            self._demand = demand
            self._demand_pressure = float(demand.pressure)
        return self._demand_pressure

    # ---------------------------------------------------------------- run

    def wait_for_graph(self, loop: MessageLoop) -> bool:
        """Wait until driver, controller and recorder are connected; False on timeout."""
        deadline = time.monotonic() + self.params.start_timeout
        while time.monotonic() < deadline:
            self.check_signal()
            if self._graph_ready():
                settle = time.monotonic() + self.params.settle_time
                while time.monotonic() < settle:
                    self.check_signal()
                    loop.spin_once(timeout_sec=0.01)
                return True
            loop.spin_once(timeout_sec=0.05)
        return False

    def _graph_ready(self) -> bool:
        """Every node is there, and every reader of the answers too, so that the first answers
        go out at once (the driver and controller wait for their readers before answering)."""
        controller, recorder = self.params.expect_controller, self.params.expect_recorder
        reads_truth = controller and self.params.controller_reads_truth
        truth_readers = 1 + reads_truth + recorder  # driver, controller, recorder
        demand_readers = 1 + controller + recorder  # plant, controller, recorder
        checks = [
            self._pubs[topics.TRUTH].get_subscription_count() >= truth_readers,
            self.count_publishers(topics.DEMAND) >= 1,
            self.count_subscribers(topics.DEMAND) >= demand_readers,
        ]
        if controller:
            checks += [
                self.count_publishers(topics.COMMAND) >= 1,
                self.count_subscribers(topics.COMMAND) >= 1 + recorder,  # plant, recorder
            ]
            checks += [
                self._pubs[OPTIONAL_INPUTS[name]].get_subscription_count() >= 1 + recorder
                for name in self.params.controller_inputs
            ]
        if recorder:
            checks += [pub.get_subscription_count() >= 1 for pub in self._pubs.values()]
        return all(checks)

    def end_reason(self, out: PlantOutput) -> tuple[int, str] | None:
        end = self.scenario.end
        if out.stopped:
            return SimStatus.END_STOPPED, f"at rest at t = {out.t:.3f} s, s = {out.truth.s:.3f} m"
        if end.stop_speed > 0.0 and out.truth.v <= end.stop_speed:
            return SimStatus.END_STOPPED, f"v <= {end.stop_speed} m/s at t = {out.t:.3f} s"
        if out.t >= end.t_max - 1e-12:
            return SimStatus.END_TIME_LIMIT, f"t_max = {end.t_max} s reached"
        if end.distance is not None and out.truth.s >= end.distance:
            return SimStatus.END_DISTANCE, f"distance {end.distance} m reached"
        return None

    def wait_for_answer(self, loop: MessageLoop, out: PlantOutput) -> None:
        """Lock-step: spin until step is answered, or until a timeout or a peer has gone.

        After the controller has missed a step the plant waits for the driver only (a dead
        controller would otherwise cost the timeout at every step), until any command arrives
        again, which a live controller soon sends."""
        step = out.k
        deadline = time.monotonic() + self.params.answer_timeout
        missed_before = self._missed
        while not self._answered(out, wait_for_command=not self._missed):
            self.check_signal()
            if time.monotonic() >= deadline:
                loop.spin_once(timeout_sec=0.0)
                break
            # a graph query costs more than a step's compute: ask only after a quiet wait
            if not loop.spin_once(timeout_sec=0.01) and self._peer_gone(out):
                break
        if self.params.expect_controller:
            self._missed = step not in self._commands
            if self._missed != missed_before:
                state = "not answered" if self._missed else "answered again"
                self.get_logger().warning(f"step {step}: the controller {state}")

    def _peer_gone(self, out: PlantOutput) -> bool:
        """A peer that still owes step k its answer has left the graph."""
        if not self._demand_known(out) and self.count_publishers(topics.DEMAND) == 0:
            return True
        waiting_for_command = self.params.expect_controller and not self._missed
        return waiting_for_command and self.count_publishers(topics.COMMAND) == 0

    def run(self, loop: MessageLoop) -> None:
        """The run, until its end or SIGINT or SIGTERM. A signal is taken where the plant waits
        or starts a step (check_signal), so that it never cuts a publish from its count; the
        plant then exits once its readers have acknowledged what it published."""
        self._signals = note_stop_signals()
        try:
            self._run(loop)
        except KeyboardInterrupt:
            if self._last_step is not None:  # the run had begun: its counts are final now
                detail = f"signal {self._signals[0]} after step {self._last_step}"
                self.publish_status(
                    self._last_step, SimStatus.PHASE_FINISHED, SimStatus.END_INTERRUPTED, detail
                )
            self.deliver_published()
            raise

    def check_signal(self) -> None:
        """KeyboardInterrupt once SIGINT or SIGTERM has come (run_node reports it, exit 0)."""
        if self._signals:
            raise KeyboardInterrupt

    def deliver_published(self) -> None:
        """Wait, DELIVERY_TIMEOUT s at most, until every reader has acknowledged every message.
        An exiting process takes its unacknowledged messages along, and a recorder a few steps
        behind (at FIFO, below the plant and the controller) would lose them. Nothing to wait
        for once no reader of rail/sim/timing, which only recorders read, is left: the runner
        stops the plant after a recorder that has closed its bag, and a dead reader (a killed
        controller) never acknowledges."""
        recorder_left = self.count_subscribers(topics.TIMING) > 0
        if recorder_left:
            self._wait_for_acknowledgements()
        unwaited = "" if recorder_left else "; no recorder left to wait for"
        self.get_logger().info(
            f"interrupted at step {self.model.k}: published {self._published}{unwaited}"
        )

    def _wait_for_acknowledgements(self) -> None:
        deadline = time.monotonic() + DELIVERY_TIMEOUT
        for pub in self._pubs.values():
            left = Duration(seconds=max(deadline - time.monotonic(), 0.0))
            if not pub.wait_for_all_acked(left):
                self.get_logger().warning(
                    f"{pub.topic_name}: not acknowledged by every reader within "
                    f"{DELIVERY_TIMEOUT} s of the interruption"
                )

    def _run(self, loop: MessageLoop) -> None:
        self.get_logger().info("waiting for the graph to connect")
        if not self.wait_for_graph(loop):
            self.fail(f"graph did not connect within {self.params.start_timeout} s")
            return
        if (foreign := self.foreign_publishers()) is not None:
            self.fail(foreign)
            return
        self.publish_status(0, SimStatus.PHASE_RUNNING, SimStatus.END_NONE, self.params.mode)
        self.get_logger().info(
            f"running {self.scenario.name!r} in {self.params.mode} mode, on CPU(s) {cpus_text()}"
        )
        out = self.model.observe()
        period = self.scenario.dt
        next_tick = next_check = time.monotonic()
        next_progress = 0.0
        timing: tuple[int, bool] | None = None  # published after the next step's outputs
        ahead: State | None = None  # the next state, packed while its command is in flight
        while True:
            self.publish_outputs(out, self._demand_pressure, ahead)
            if timing is not None:
                self.publish_timing(*timing)
            self.check_signal()  # between steps: every output of step k is out
            if out.t >= next_progress - 1e-12:
                self.progress(out)
                next_progress += self.params.progress_period or math.inf
            end = self.end_reason(out)
            if time.monotonic() >= next_check:
                if (foreign := self.foreign_publishers()) is not None:
                    self.fail(foreign)
                    return
                next_check = time.monotonic() + CHECK_PERIOD
            if self.params.mode == "lockstep":
                ahead = self.compute_ahead() if end is None and self.model.lookahead else None
                self.wait_for_answer(loop, out)
                if ahead is not None and self._state_first:
                    self.send_state(out.k + 1, ahead)  # the supervision follows while it travels
            else:
                next_tick += period
                self.spin_until(loop, next_tick)
            timing = (out.k, self.params.expect_controller and out.k not in self._commands)
            demand = self.demand_for(out.k)
            if end is not None:
                self.publish_timing(*timing)
                break
            pressures, modes = self.valve_for(out.k, out.t, demand)
            out = self.model.step(pressures, modes, demand)
        self.progress(out)
        self.publish_status(out.k, SimStatus.PHASE_FINISHED, end[0], end[1])
        self._last_step = None  # the final status is out: a signal has nothing more to report
        self.get_logger().info(f"run over: {end[1]}; published {self._published}")
        if self.params.stay_after_end:
            # an exiting process takes its unacknowledged messages along, and a slow recorder
            # would lose them: serve until SIGINT instead (the runner sends it once the bag is done)
            loop.spin_until(lambda: bool(self._signals))
            self.check_signal()

    def compute_ahead(self) -> State:
        """Lock-step: the next period, and its truth state and sensors packed, while step k's
        command is in flight. With a dead time of a period or more that command reaches the
        cylinder later (Plant.lookahead), so the results are the same to the bit and the wait
        is shorter. For the same reason the next state can go out as soon as the command is in,
        before the supervision (_state_first). Where the controller waits for the brake status
        too, it goes out with it instead: one burst costs less than two. Real time does
        neither: the latency it measures would then include this compute, since the command is
        taken only after it."""
        self.model.advance_ahead()
        return self.pack_state(self.model.k, self.model.truth(), self.model.sensor_sample)

    def spin_until(self, loop: MessageLoop, tick: float) -> None:
        """Real time: process callbacks until the wall tick."""
        while (remaining := tick - time.monotonic()) > 0.0:
            self.check_signal()
            loop.spin_once(timeout_sec=remaining)
        loop.spin_once(timeout_sec=0.0)

    def progress(self, out: PlantOutput) -> None:
        truth = out.truth
        slip = max((*truth.creepage_resultant_left, *truth.creepage_resultant_right), default=0.0)
        print(
            f"progress: t={out.t:7.2f} s  v={truth.v:6.2f} m/s ({truth.v * 3.6:5.1f} km/h)  "
            f"slip={slip:5.3f}  s={truth.s:7.1f} m",
            flush=True,
        )

    def foreign_publishers(self) -> str | None:
        """What is wrong where a topic of the run has more publishers than the run has nodes
        for it (another graph in the same ROS domain), naming them; None if nothing is."""
        allowed = dict.fromkeys(topics.PLANT_TOPICS, 1)
        allowed[topics.DEMAND] = 1  # the driver
        allowed[topics.COMMAND] = int(self.params.expect_controller)
        return foreign_publishers(self, allowed)

    def fail(self, detail: str) -> None:
        self.get_logger().error(detail)
        self.publish_status(self.model.k, SimStatus.PHASE_FINISHED, SimStatus.END_FAULT, detail)
        self._last_step = None
        self.exit_code = 1


def main(args: Sequence[str] | None = None) -> int:
    """`ros2 run rail_abs_sim plant --ros-args -p scenario:=<file>`. The plant handles SIGINT
    and SIGTERM itself (PlantNode.run), so that its context outlives the interruption."""
    return run_node(PlantNode, PlantNode.run, args, own_signals=True)


if __name__ == "__main__":
    sys.exit(main())
