"""The recorder node: every topic of the run into a rosbag2/MCAP bag, losslessly, checked.

Messages arrive as raw CDR (`raw=True`) and go to the bag untouched; the bag time of each is the
stamp in its header (or the Clock message's time), read straight from the CDR, so bags of two
lock-step runs are identical. The recorder closes the bag on the plant's end-of-run status, on
SIGINT and on SIGTERM. At the end of a run it checks that every plant topic holds as many messages
as the plant published and, in lock-step, every command that reached the plant in time
(rail/sim/timing says which did); a mismatch exits non-zero.
"""

from __future__ import annotations

import contextlib
import os
import struct
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.serialization import deserialize_message

from rail_abs_controller.cdr import FieldReader
from rail_abs_controller.ros import (
    MessageLoop,
    declare_bool,
    declare_float,
    declare_int,
    declare_sched_priority,
    declare_str,
    note_stop_signals,
    qos_for,
    run_node,
)
from rail_abs_controller.scheduling import idle_other_threads
from rail_abs_msgs.msg import BrakeCommand, ControlTiming, SimStatus
from rail_abs_sim import topics
from rail_abs_sim.bag import BagWriter, qos_profile
from rail_abs_sim.nodes.foreign import CHECK_PERIOD, foreign_publishers
from rail_abs_sim.nodes.msgtypes import message_class

_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time after the 4-byte CDR encapsulation


def stamp_ns(cdr: bytes) -> int:
    """The first Time in a little-endian CDR message (the header stamp), in ns."""
    sec, nanosec = _STAMP.unpack_from(cdr, 4)
    return sec * 1_000_000_000 + nanosec


class Recorder(Node):
    """Raw subscriptions to the whole topic contract, written as they come."""

    def __init__(self) -> None:
        super().__init__("recorder")
        bag_path = declare_str(self, "bag", "", "bag folder to create; must not exist")
        compression = declare_bool(self, "compression", True, "zstd-compress MCAP chunks")
        self.lockstep = declare_bool(self, "lockstep", True, "expect one command per state")
        self.grace = declare_float(
            self,
            "grace",
            5.0,
            "at the end, give up on missing messages after this long with none arriving (s)",
            0.0,
            600.0,
        )
        self.linger = declare_float(
            self,
            "linger",
            0.3,
            "after the end status, close once no message has come for this long (s)",
            0.0,
            60.0,
        )
        niceness = declare_int(
            self,
            "nice",
            0,
            "raise the niceness of the thread that writes the bag: it is off the lock-step "
            "critical path and its deep queues let it catch up when the CPU is free; the DDS "
            "threads keep theirs and drain the transport at once",
            0,
            19,
        )
        if niceness:
            os.nice(niceness)  # on Linux: this thread only (tests/graph/test_executables.py)
        idle = declare_bool(
            self,
            "idle_dds_threads",
            False,
            "run the DDS threads, which receive every message of the run, at SCHED_IDLE: on "
            "CPU time that the lock-step nodes leave, never preempting them (the thread that "
            "writes the bag keeps its niceness); not with sched_priority",
        )
        if declare_sched_priority(self) and idle:
            msg = "parameters idle_dds_threads = true and sched_priority > 0: choose one"
            raise ValueError(msg)
        if not bag_path:
            msg = "parameter bag = '': give the folder to record into, e.g. -p bag:=runs/a/bag"
            raise ValueError(msg)
        self.bag = BagWriter(Path(bag_path), compression=compression)
        self.done = False
        self.exit_code = 0
        self.final: SimStatus | None = None
        # steps whose command reached the plant in time, or not, from rail/sim/timing; and the
        # steps whose command is in the bag
        self._received: set[int] = set()
        self._missed: set[int] = set()
        self._recorded: set[int] = set()
        self._final_wall = 0.0
        self._timing = FieldReader(ControlTiming, ("step", "deadline_miss"))
        self._command = FieldReader(BrakeCommand, ("answers_step",))
        self._last_message_wall = 0.0
        namespace = self.get_namespace()
        self._names = {topic: topics.resolved(topic, namespace) for topic in topics.TYPES}
        for topic, msgtype in topics.TYPES.items():
            name = self._names[topic]
            qos = qos_for(topic)
            offered = qos_profile(
                history="keep_last", depth=qos.depth, durability=qos.durability.name.lower()
            )
            self.bag.add_topic(name, msgtype, offered)
            self.create_subscription(
                message_class(msgtype), topic, self._writer_for(name, topic), qos, raw=True
            )
        if idle:  # once every subscription, and every thread DDS starts for them, is there
            threads = idle_other_threads()
            self.get_logger().info(f"threads at SCHED_IDLE: {', '.join(sorted(threads))}")

    def destroy_node(self) -> None:
        """Close the bag on every way out, SIGINT and SIGTERM included: it stays readable."""
        was_open = not self.bag.closed
        try:
            self.bag.close()  # first: saying so may fail (the runner, and stderr, may be gone)
        except OSError as exc:
            say(f"error: cannot close bag {self.bag.path}: {exc}")
            self.exit_code = 1
        else:
            if was_open:
                say(f"closed bag {self.bag.path} with {self.bag.counts}")
        super().destroy_node()

    def _writer_for(self, name: str, topic: str) -> Any:
        def write(data: bytes) -> None:
            if self.done:
                return  # the bag failed, or a foreign publisher voided it
            try:
                self.bag.write_raw(name, stamp_ns(data), data)
            except OSError as exc:
                self.fail_write(exc)
                return
            self._last_message_wall = time.monotonic()
            if topic == topics.SIM_STATUS:
                self._on_status(data)
            elif topic == topics.TIMING:
                step, deadline_miss = self._timing.read(data)
                (self._missed if deadline_miss else self._received).add(step)
            elif topic == topics.COMMAND:
                self._recorded.add(self._command.read(data)[0])

        return write

    def _on_status(self, data: bytes) -> None:
        status = deserialize_message(data, SimStatus)
        if status.phase == SimStatus.PHASE_FINISHED and self.final is None:
            self.final = status
            self._final_wall = time.monotonic()

    def poll_end(self) -> None:
        """After the plant's final status: linger for in-flight answers, drain the queues while
        messages still arrive, then close and verify."""
        if self.final is None:
            return
        now = time.monotonic()
        quiet = now - self._last_message_wall
        if now - self._final_wall < self.linger or quiet < self.linger:
            return  # still draining its queues, or answers may be in flight
        missing = self.missing()
        if missing and quiet < self.grace:
            return
        self.bag.close()
        self.warn_taken_along()
        if missing:
            self.get_logger().error(f"bag {self.bag.path} lost messages: {'; '.join(missing)}")
            self.exit_code = 1
        else:
            self.get_logger().info(f"bag {self.bag.path} complete: {self.bag.counts}")
        self.done = True

    def fail_write(self, exc: OSError) -> None:
        """The bag cannot be written (a full disk, a lost mount): say why, keep what it has."""
        self.get_logger().error(f"cannot write bag {self.bag.path}: {exc}")
        self.exit_code = 1
        self.done = True

    def check_foreign(self) -> None:
        """Fail the run where a topic has more than one publisher (another graph in the domain):
        the bag then mixes two runs. It is closed as it is, and the recorder exits 1."""
        foreign = foreign_publishers(self, dict.fromkeys(topics.TYPES, 1))
        if foreign is None:
            return
        self.bag.close()
        self.get_logger().error(f"{foreign}; bag {self.bag.path} closed, the run is void")
        self.exit_code = 1
        self.done = True

    def missing(self) -> list[str]:
        """Differences between the bag's counts and what the graph says it sent."""
        assert self.final is not None
        counts = self.bag.counts
        problems = []
        for name, sent in zip(self.final.topics, self.final.published, strict=True):
            if counts.get(name, 0) != sent:
                problems.append(f"{name}: {counts.get(name, 0)} in bag, plant published {sent}")
        if self.lockstep:
            problems += self._unrecorded_commands()
        return problems

    def _unrecorded_commands(self) -> list[str]:
        """Commands the plant got that the bag lacks, except those a dying controller took
        along (taken_along)."""
        unexplained = sorted(self._received - self._recorded - self.taken_along())
        if not unexplained:
            return []
        return [f"commands for steps {unexplained[:5]} reached the plant but are not in the bag"]

    def taken_along(self) -> set[int]:
        """The steps whose commands reached the plant but died with their sender before they
        reached the recorder (died_with_sender): a warning, not a loss."""
        if not self.lockstep:
            return set()
        return died_with_sender(self._received - self._recorded, self._missed)

    def warn_taken_along(self) -> None:
        if taken := self.taken_along():
            self.get_logger().warning(
                f"commands for {len(taken)} step(s) from {min(taken)} to {max(taken)} reached "
                f"the plant, not the recorder: their sender stopped answering right after (it "
                f"died with them in flight); the plant's rail/brake/status has the valve "
                f"commands it applied"
            )


def died_with_sender(gaps: set[int], missed: set[int]) -> set[int]:
    """The steps of gaps whose commands a controller took along when it died.

    A controller killed while its commands travel reaches some readers and not others: a
    recorder a few steps behind has not taken the last ones yet, and the dead writer can no
    longer resend them. Those steps are a run of consecutive gaps that ends where the plant
    waited in vain for the next answer (a missed step). A gap followed by an answered step is
    not explained: the sender lived on, and a reliable reader would have had it."""
    explained: set[int] = set()
    for step in sorted(gaps, reverse=True):
        if step + 1 in missed or step + 1 in explained:
            explained.add(step)
    return explained


def say(text: str) -> None:
    """A line on stderr, where rosout is gone after a signal; nothing if stderr is gone too."""
    with contextlib.suppress(OSError):
        print(f"[recorder] {text}", file=sys.stderr, flush=True)


def record(node: Recorder, loop: MessageLoop) -> None:
    """Record until the end of the run has been checked, or until SIGINT or SIGTERM; then take
    what the queues still hold into the bag before it closes."""
    stop = note_stop_signals()
    node.get_logger().info(f"recording {len(node.bag.topics)} topics into {node.bag.path}")
    next_check = time.monotonic()
    while not node.done and not stop:
        loop.spin_once(0.05)
        node.poll_end()
        if time.monotonic() >= next_check:
            node.check_foreign()
            next_check = time.monotonic() + CHECK_PERIOD
    if stop:
        drained = drain(loop, node.linger, node.grace)
        say(f"signal {stop[0]}: {drained} queued or in-flight message(s) drained")


def drain(loop: MessageLoop, quiet: float, limit: float) -> int:
    """Take messages until none has come for `quiet` s, or for at most `limit` s: what the
    queues hold and what DDS still delivers (a recorder behind under load); the count."""
    drained = 0
    now = time.monotonic()
    deadline, last = now + limit, now
    while (now := time.monotonic()) < deadline and now - last < quiet:
        if taken := loop.spin_once(0.02):
            drained += taken
            last = time.monotonic()
    return drained


def main(args: Sequence[str] | None = None) -> int:
    """`ros2 run rail_abs_sim recorder --ros-args -p bag:=<folder>`."""
    return run_node(Recorder, record, args, own_signals=True)


if __name__ == "__main__":
    sys.exit(main())
