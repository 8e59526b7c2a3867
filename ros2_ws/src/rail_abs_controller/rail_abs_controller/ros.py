"""Small rclpy helpers shared by the rail-abs nodes (rclpy is imported here, never in api.py)."""

from __future__ import annotations

import faulthandler
import math
import os
import signal
import struct
import sys
import time
from collections.abc import Callable, Hashable, Iterator, Sequence
from contextlib import contextmanager, suppress
from typing import Any, TextIO

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import ROSClock
from rclpy.exceptions import ParameterException  # wrong type, out of range, ...
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import (
    SignalHandlerGuardCondition,
    SignalHandlerOptions,
    install_signal_handlers,
    uninstall_signal_handlers,
)

from rail_abs_controller.cdr import FixedLayout
from rail_abs_controller.entry import NODE_LOG_ENV
from rail_abs_controller.errors import CdrLayoutError
from rail_abs_controller.scheduling import use_fifo_scheduling
from rail_abs_controller.tracing import from_environment

# Lock-step needs nothing dropped: reliable, with a queue deeper than any burst of a run.
LOSSLESS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# The same, transient-local: a subscriber that joins late still gets every message sent so far
# (the ROS convention for what is published once, or seldom, like a map).
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=LOSSLESS_QOS.depth,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# The QoS of each topic of the contract (relative names), for publishers and subscribers
# alike; a topic not named here streams with LOSSLESS_QOS. The brake demand is sent once, or
# where it changes, so it is latched: a controller started after it still gets it. /clock is
# reliable so that the recorder has every tick, which rclpy's best-effort clock subscription
# (use_sim_time) accepts as well.
TOPIC_QOS: dict[str, QoSProfile] = {"rail/brake/demand": LATCHED_QOS}
# Wall time a node has, from the end of its body, to tear down and exit (s). Past it, its
# threads' stacks go to its log (dump_file) and it exits with status 1 (stop_within).
# Longer than the runner's own bound (rail_abs_sim.graph.STOP_TIMEOUT, 20 s, then a dump and
# SIGKILL), which comes first while the runner lives; this one holds where nobody is left to
# kill the node.
STOP_GRACE = 25.0


def qos_for(topic: str) -> QoSProfile:
    """The QoS profile of a topic of the contract (TOPIC_QOS)."""
    return TOPIC_QOS.get(topic.lstrip("/"), LOSSLESS_QOS)


def stamp_ns(stamp: Any) -> int:
    """A builtin_interfaces/Time as integer nanoseconds: the exact key of a lock-step step."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def take_newest(answers: dict[int, Any], key: int) -> Any:
    """Remove every entry keyed at or before key; return the newest of them, or None."""
    taken = [k for k in answers if k <= key]
    newest = answers[max(taken)] if taken else None
    for k in taken:
        del answers[k]
    return newest


def stamp_seconds(stamp: Any) -> float:
    """A builtin_interfaces/Time in seconds, computed as the BrakeDemand horizons are read."""
    return int(stamp.sec) + int(stamp.nanosec) * 1e-9


def demand_holds(demand: Any, state_stamp: Any, s: float) -> bool:
    """Whether a BrakeDemand answers the state stamped state_stamp at position s (m): its own
    stamp, or a later state before both of its horizons (BrakeDemand.msg). s may be NaN (a
    controller without the truth): only an infinite position horizon then holds."""
    answered, state = stamp_ns(demand.header.stamp), stamp_ns(state_stamp)
    if answered == state:
        return True
    t = stamp_seconds(state_stamp)
    horizon = demand.valid_until_distance
    in_reach = s < horizon or horizon == math.inf
    return answered < state and t < demand.valid_until_time and in_reach


@contextmanager
def ros_session(args: Sequence[str] | None) -> Iterator[TextIO]:
    """`rclpy.init` as a context manager (Jazzy's rclpy.init returns None), without rclpy's
    signal handlers: run_node installs them once the node's executor exists (start_executor).
    Until then SIGINT and SIGTERM raise KeyboardInterrupt.

    SIGUSR1 dumps every thread's stack, so a node that hangs can say where; a fatal signal
    (SIGSEGV, SIGABRT, ...) dumps them too. Both go to the node's log (dump_file), which the
    session yields for stop_within."""
    dumps = dump_file()
    faulthandler.enable(dumps, all_threads=True)
    faulthandler.register(signal.SIGUSR1, dumps, all_threads=True)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    options = SignalHandlerOptions.NO
    rclpy.init(args=list(args) if args is not None else None, signal_handler_options=options)
    try:
        yield dumps
    finally:
        rclpy.try_shutdown()


def run_node(
    make_node: Callable[[], Node],
    body: Callable[[Any, MessageLoop], None],
    args: Sequence[str] | None = None,
    own_signals: bool = False,
    stop_grace: float = STOP_GRACE,
) -> int:
    """Create a node inside a ROS session and run body(node, loop) on the single-threaded executor.

    Returns the process exit status: the node's `exit_code` (0 unless it says otherwise) on a
    clean stop, SIGINT and SIGTERM included, and 2 when the node refused to start (its error
    message is printed to stderr). The node is destroyed on every path, so nodes that hold
    resources (the recorder's bag) release them in destroy_node().

    own_signals: rclpy's SIGINT/SIGTERM handlers are never installed; the body handles the
    signals (note_stop_signals), as the recorder does to drain its queues into the bag.
    stop_grace: wall time for everything after the body, the process's exit included
    (stop_within).
    """
    with ros_session(sys.argv if args is None else args) as dumps:
        try:
            node = make_node()
        except (ValueError, LookupError, OSError, ParameterException) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except (KeyboardInterrupt, ExternalShutdownException):
            uninstall_signal_handlers()  # none installed yet; joins rclpy's signal thread
            _say("interrupted while starting")
            return 0
        started: tuple[SingleThreadedExecutor, MessageLoop] | None = None
        try:
            started = start_executor(node, own_signals)
            if started is None:
                _say("interrupted while starting")
            else:
                body(node, started[1])  # the loop, held here: its guard outlives the body
        except (KeyboardInterrupt, ExternalShutdownException):
            _say(f"[{node.get_name()}] interrupted")
        finally:
            stop_within(stop_grace, dumps)
            # rclpy's deferred signal thread walks the list of SIGINT guard conditions without a
            # lock; destroying one (the loop's, the executor's) while it still runs made a node
            # read freed memory and die by SIGSEGV on a SIGINT under load. Uninstalling joins
            # that thread, so nothing is destroyed before it has finished.
            uninstall_signal_handlers()
            _say(f"[{node.get_name()}] {clock_report(node)}")
            if started is not None:
                started[1].write_trace()
                started[0].remove_node(node)
            node.destroy_node()
        return int(getattr(node, "exit_code", 0))


def stop_within(seconds: float, dumps: TextIO) -> None:
    """Bound the rest of the process's life: after `seconds` of wall time, faulthandler's own
    thread writes every thread's stack to `dumps` (the node's log, dump_file) and exits the
    process with status 1, even where the main thread is stuck in C code holding the GIL.

    A node whose runner was killed gets SIGINT from the kernel (setpriv --pdeathsig), and has
    no runner left to kill it if its teardown hangs in rclpy or DDS (such a controller was seen
    alive 30 s after its runner had died, its output no longer read)."""
    faulthandler.dump_traceback_later(seconds, exit=True, file=dumps)


def dump_file() -> TextIO:
    """The node's log, opened to append, where the runner names it (entry.NODE_LOG_ENV): the
    dump is kept even when the runner has died and nobody reads the node's output any more.
    stderr otherwise (ros2 run, ros2 launch), or where the log cannot be opened (said there)."""
    path = os.environ.get(NODE_LOG_ENV)
    if not path:
        return sys.stderr
    try:
        return open(path, "a")  # held by faulthandler until the process ends
    except OSError as exc:
        _say(f"cannot append to {path} ({exc}): stack dumps go to stderr")
        return sys.stderr


def start_executor(
    node: Node, own_signals: bool
) -> tuple[SingleThreadedExecutor, MessageLoop] | None:
    """The node's executor and MessageLoop, built while SIGINT and SIGTERM are only noted; then
    rclpy's signal handlers, unless own_signals. None if a signal came meanwhile.

    A KeyboardInterrupt inside rclpy's Executor.__init__ left an object whose __del__ failed,
    and with rclpy's handlers already installed, a signal shut the context down under the
    executor's guard condition (RCLError): both printed tracebacks, the second with exit 1."""
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    noted = note_stop_signals()
    try:
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        loop = MessageLoop(node, executor)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if noted:
        executor.remove_node(node)
        return None
    if not own_signals:
        install_signal_handlers(SignalHandlerOptions.ALL)
    return executor, loop


def clock_report(node: Node) -> str:
    """The node's ROS clock now, and what drives it: /clock where the node has use_sim_time
    set (rclpy's TimeSource subscribes to it, and MessageLoop takes its messages like any
    other), the system clock otherwise."""
    clock = node.get_clock()
    ns = clock.now().nanoseconds
    follows = isinstance(clock, ROSClock) and clock.ros_time_is_active
    source = "/clock (use_sim_time)" if follows else "the system clock"
    return f"ROS clock at stop: {ns // 1_000_000_000}.{ns % 1_000_000_000:09d} s, from {source}"


def _say(text: str) -> None:
    """A line on stderr: after a signal the context, and rosout with it, is gone."""
    with suppress(OSError):  # stderr may be gone too
        print(text, file=sys.stderr, flush=True)


def note_stop_signals() -> list[int]:
    """For a node run with own_signals: SIGINT and SIGTERM from now on only append their number
    to the list returned, and the node stops where it chooses (a recorder drains its queues, a
    plant finishes its step)."""
    received: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: received.append(signum))
    return received


def spin_node(make_node: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """run_node for nodes that only answer messages: until SIGINT, SIGTERM or `node.done`."""

    def spin(node: Any, loop: MessageLoop) -> None:
        loop.spin_until(lambda: bool(getattr(node, "done", False)))

    return run_node(make_node, spin, args)


# A node reads its parameters once, at start (the plant its scenario and step, the controller
# host its plugin and the plugin's parameters): a change in mid-run would make the run other
# than its recorded parameters say. So they are read-only, and `ros2 param set` is refused
# ("parameter ... cannot be set because it is read-only") instead of being silently ignored.
READ_ONLY = True


def declare_float(
    node: Node, name: str, default: float, description: str, lo: float, hi: float
) -> float:
    """Declare a float parameter whose descriptor carries its meaning and range (read-only,
    as every parameter of the nodes: READ_ONLY says why)."""
    descriptor = ParameterDescriptor(
        description=description,
        floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi, step=0.0)],
        read_only=READ_ONLY,
    )
    return float(node.declare_parameter(name, float(default), descriptor).value)


def declare_int(node: Node, name: str, default: int, description: str, lo: int, hi: int) -> int:
    """Declare an integer parameter whose descriptor carries its meaning and range."""
    descriptor = ParameterDescriptor(
        description=description,
        integer_range=[IntegerRange(from_value=lo, to_value=hi, step=1)],
        read_only=READ_ONLY,
    )
    return int(node.declare_parameter(name, int(default), descriptor).value)


def declare_str(node: Node, name: str, default: str, description: str) -> str:
    """Declare a string parameter with a description."""
    descriptor = ParameterDescriptor(description=description, read_only=READ_ONLY)
    return str(node.declare_parameter(name, default, descriptor).value)


def declare_bool(node: Node, name: str, default: bool, description: str) -> bool:
    """Declare a boolean parameter with a description."""
    descriptor = ParameterDescriptor(description=description, read_only=READ_ONLY)
    return bool(node.declare_parameter(name, default, descriptor).value)


SCHED_PRIORITY_DESCRIPTION = (
    "SCHED_FIFO priority (1-99) of every thread of this process, DDS threads included, as "
    "ros2_control's controller manager runs its loop; 0 keeps the default scheduler. Needs "
    "CAP_SYS_NICE or an rtprio limit (ulimit -r) of at least this value"
)


def declare_sched_priority(node: Node) -> int:
    """Declare `sched_priority` and apply it (use_fifo_scheduling) when it is not 0, saying so."""
    priority = declare_int(node, "sched_priority", 0, SCHED_PRIORITY_DESCRIPTION, 0, 99)
    if priority:
        use_fifo_scheduling(priority)
        node.get_logger().info(f"threads at SCHED_FIFO priority {priority}")
    return priority


def wait_for_subscribers(node: Node, publisher: Any, count: int, timeout: float = 10.0) -> bool:
    """Block until publisher has matched count subscriptions (DDS matches in its own threads).

    Called before a node's first answer, so that no subscriber (the recorder above all) misses
    it. Returns False, after a warning, when the timeout passes first.
    """
    deadline = time.monotonic() + timeout
    while publisher.get_subscription_count() < count:
        if time.monotonic() > deadline:
            node.get_logger().warning(
                f"{publisher.topic_name}: {publisher.get_subscription_count()} of {count} "
                f"subscribers after {timeout} s; publishing anyway"
            )
            return False
        time.sleep(0.005)
    return True


class PackedPublisher:
    """Publishes one topic as packed CDR bytes (rail_abs_controller.cdr), the message unbuilt.

    The first message is built and published the usual way, and its fixed layout is derived from
    it and checked. Later ones are packed from their slot values. Where the type has no fixed
    layout, or the values no longer fit it (another length), a message is built instead."""

    def __init__(self, node: Node, publisher: Any) -> None:
        self._node = node
        self.publisher = publisher
        self._layout: FixedLayout | None = None
        self._key: Hashable = None
        self._fixed = True  # until the type proves to have no fixed layout

    def publish(
        self,
        build: Callable[[], Any],
        values: Callable[[FixedLayout], Sequence[Any]],
        key: Hashable = None,
    ) -> None:
        """Publish values(layout) packed, or the message build() gives. key: what the strings of
        the message depend on (a frame id); another key derives the layout anew."""
        self.publisher.publish(self.pack(build, values, key))

    def pack(
        self,
        build: Callable[[], Any],
        values: Callable[[FixedLayout], Sequence[Any]],
        key: Hashable = None,
    ) -> Any:
        """What publish() sends, for a later `publisher.publish`: the packed bytes, or the
        message."""
        if self._layout is not None and key == self._key:
            with suppress(CdrLayoutError, struct.error):  # struct.error: a value of a wrong type
                return self._layout.encode(values(self._layout))
        msg = build()
        if self._fixed:
            try:
                self._layout, self._key = FixedLayout.of(msg), key
            except CdrLayoutError as exc:
                self._fixed = False
                self._node.get_logger().info(f"{self.publisher.topic_name}: as messages ({exc})")
        return msg


class MessageLoop:
    """A lean wait on a node's subscriptions that drains every ready queue in one pass.

    rclpy's executors rebuild a wait set over every entity of the node (parameter services
    included) and run one callback per wait. At hundreds of messages per simulated second that
    overhead dominates a lock-step run. This loop first takes what is already queued, and waits
    only when nothing is: on the subscriptions and the SIGINT guard (a SIGINT or SIGTERM also
    shuts the context down, which every call checks first). It takes every queued message of
    each ready subscription, and calls its callback in arrival order per subscription. The
    node's services and timers are still served by `executor.spin_once(0)` every
    `service_period` seconds, so `ros2 param` keeps working. Uses the wait-set API that rclpy's
    own `wait_for_message` uses. Where RAIL_ABS_TRACE asks for it, each message taken is noted
    (rail_abs_controller.tracing).
    """

    def __init__(
        self, node: Node, executor: SingleThreadedExecutor, service_period: float = 0.1
    ) -> None:
        self._node = node
        self._executor = executor
        self._subs = list(node.subscriptions)
        self._wait_set = _rclpy.WaitSet(len(self._subs), 1, 0, 0, 0, 0, node.context.handle)
        self._sigint = SignalHandlerGuardCondition(context=node.context)
        self._service_period = service_period
        self._next_service = 0.0
        self._trace = from_environment()

    def refresh(self) -> None:
        """Wait on the node's subscriptions as they are now (call after destroying one; never
        from a callback, whose subscription the loop is still taking from)."""
        self._subs = list(self._node.subscriptions)

    def spin_once(self, timeout_sec: float) -> int:
        """Wait up to timeout_sec for messages; dispatch all that are queued; return the count."""
        if not self._node.context.ok():
            raise ExternalShutdownException
        now = time.monotonic()
        if now >= self._next_service:
            self._executor.spin_once(timeout_sec=0.0)
            self._next_service = now + self._service_period
        if taken := self._take(self._subs):
            return taken  # queued already: a take is far cheaper than a wait
        wait_set = self._wait_set
        wait_set.clear_entities()
        for sub in self._subs:
            wait_set.add_subscription(sub.handle)
        wait_set.add_guard_condition(self._sigint.handle)
        if self._trace is not None:
            self._trace.note_wait()
        wait_set.wait(max(0, int(timeout_sec * 1e9)))
        if self._sigint.handle.pointer in wait_set.get_ready_entities("guard_condition"):
            raise ExternalShutdownException
        ready = wait_set.get_ready_entities("subscription")
        return self._take([sub for sub in self._subs if sub.handle.pointer in ready])

    def _take(self, subs: Sequence[Any]) -> int:
        """Take and dispatch every queued message of subs, in order per subscription."""
        trace, taken = self._trace, 0
        for sub in subs:
            while (info := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                start = 0 if trace is None else time.time_ns()
                sub.callback(info[0])
                if trace is not None:
                    trace.note(sub.topic_name, info[0], info[1], start)
                taken += 1
        return taken

    def write_trace(self) -> None:
        """The trace's file, where RAIL_ABS_TRACE asked for one."""
        if self._trace is not None:
            path = self._trace.write(self._node.get_name())
            _say(f"[{self._node.get_name()}] message trace: {path}")

    def spin_until(self, done: Callable[[], bool], poll: float = 0.1) -> None:
        """Dispatch messages until done() is true or the context shuts down."""
        while not done():
            self.spin_once(poll)
