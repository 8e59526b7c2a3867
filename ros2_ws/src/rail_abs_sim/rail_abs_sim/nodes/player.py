"""The player node: republishes a recorded run's plant and driver topics into a controller.

It plays back, step by step, what a controller sees, in the order of a live step: the truth
state, the sensors, the brake status and /clock (as the plant publishes them), then the driver's
demand, each with its recorded stamp, as raw CDR. With `rate` = 0 (the default) it runs lock-step,
as fast as the controller answers: after each step it waits for the command answering that
step's stamp. With `rate` > 0 it paces the
steps by the wall clock at `rate` x real time. At the end it publishes rail/sim/status FINISHED
with its own published counts, so the recorder can check its bag as after a live run.
"""

from __future__ import annotations

import sys
import time
from collections import defaultdict
from collections.abc import Iterator, Sequence
from pathlib import Path

from rclpy.node import Node
from rosbags.highlevel import AnyReader

from rail_abs_controller.ros import (
    LOSSLESS_QOS,
    MessageLoop,
    declare_bool,
    declare_float,
    declare_str,
    qos_for,
    run_node,
    stamp_ns,
)
from rail_abs_msgs.msg import BrakeCommand, SimStatus
from rail_abs_sim import topics
from rail_abs_sim.nodes.msgtypes import message_class

# What a controller reads, in the order of a live step: the plant's messages, then the driver's.
REPLAYED = (topics.TRUTH, topics.SENSORS, topics.BRAKE_STATUS, topics.CLOCK, topics.DEMAND)


def recorded_steps(bag: Path) -> Iterator[tuple[int, list[tuple[str, bytes]]]]:
    """(stamp in ns, [(topic, raw CDR)...] in REPLAYED order) per recorded step."""
    wanted = {topics.resolved(t): t for t in REPLAYED}
    by_stamp: dict[int, dict[str, bytes]] = defaultdict(dict)
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic in wanted]
        for connection, stamp, raw in reader.messages(connections=connections):
            by_stamp[stamp][wanted[connection.topic]] = bytes(raw)
    for stamp in sorted(by_stamp):
        step = by_stamp[stamp]
        yield stamp, [(topic, step[topic]) for topic in REPLAYED if topic in step]


class Player(Node):
    """Thin adapter: recorded raw messages out, the controller's answers counted."""

    def __init__(self) -> None:
        super().__init__("player")
        bag = declare_str(self, "bag", "", "recorded bag folder to play back")
        self.rate = declare_float(
            self, "rate", 0.0, "0: lock-step, as fast as answered; >0: x real time", 0.0, 1000.0
        )
        self.answer_timeout = declare_float(
            self, "answer_timeout", 2.0, "lock-step wall wait for an answer (s)", 0.0, 600.0
        )
        self.start_timeout = declare_float(
            self, "start_timeout", 60.0, "wall wait for controller and recorder (s)", 0.0, 3600.0
        )
        self.stay_after_end = declare_bool(
            self, "stay_after_end", False, "after the end status, keep running until SIGINT"
        )
        if not bag:
            msg = "parameter bag = '': give the recorded bag folder, e.g. -p bag:=runs/a/bag"
            raise ValueError(msg)
        self.bag = Path(bag)
        if not (self.bag / "metadata.yaml").exists():
            msg = f"parameter bag = {bag!r}: no rosbag2 folder there (metadata.yaml missing)"
            raise ValueError(msg)
        self.done = False
        self.exit_code = 0
        self._answered: set[int] = set()
        self._published = {t: 0 for t in (*REPLAYED, topics.SIM_STATUS)}
        self._pubs = {
            t: self.create_publisher(message_class(topics.TYPES[t]), t, qos_for(t))
            for t in (*REPLAYED, topics.SIM_STATUS)
        }
        self.create_subscription(BrakeCommand, topics.COMMAND, self._on_command, LOSSLESS_QOS)
        self.get_logger().info(f"playing {self.bag}")

    def _on_command(self, msg: BrakeCommand) -> None:
        stamp = msg.answers_stamp
        self._answered.add(stamp_ns(stamp))

    def _ready(self) -> bool:
        return all(pub.get_subscription_count() >= 1 for pub in self._pubs.values()) and (
            self.count_publishers(topics.COMMAND) >= 1
        )

    def play(self, loop: MessageLoop) -> None:
        deadline = time.monotonic() + self.start_timeout
        while not self._ready():
            if time.monotonic() > deadline:
                self.get_logger().error("controller or recorder did not connect")
                self.exit_code = 1
                return
            loop.spin_once(0.05)
        settle = time.monotonic() + 0.5
        while time.monotonic() < settle:
            loop.spin_once(0.01)
        wall0, first = time.monotonic(), None
        steps = 0
        for stamp, messages in recorded_steps(self.bag):
            first = stamp if first is None else first
            if self.rate > 0.0:
                self._sleep_until(loop, wall0 + (stamp - first) * 1e-9 / self.rate)
            for topic, raw in messages:
                self._pubs[topic].publish(raw)
                self._published[topic] += 1
            if self.rate == 0.0:
                self._wait_for_answer(loop, stamp)
            steps += 1
        self._finish(steps, stamp if first is not None else 0)

    def _sleep_until(self, loop: MessageLoop, when: float) -> None:
        while (remaining := when - time.monotonic()) > 0.0:
            loop.spin_once(remaining)

    def _wait_for_answer(self, loop: MessageLoop, stamp: int) -> None:
        deadline = time.monotonic() + self.answer_timeout
        while stamp not in self._answered and time.monotonic() < deadline:
            loop.spin_once(0.01)

    def _finish(self, steps: int, stamp: int) -> None:
        status = SimStatus()
        status.header.stamp.sec, status.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        status.phase = SimStatus.PHASE_FINISHED
        status.end_reason = SimStatus.END_STOPPED
        status.detail = f"playback of {self.bag} over: {steps} steps"
        status.step = max(steps - 1, 0)
        self._published[topics.SIM_STATUS] += 1
        status.topics = [self.resolve_topic_name(t) for t in self._published]
        status.published = list(self._published.values())
        self._pubs[topics.SIM_STATUS].publish(status)
        self.get_logger().info(f"{status.detail}; {len(self._answered)} answered")
        self.done = True


def play(node: Player, loop: MessageLoop) -> None:
    """Play the bag; with stay_after_end, keep serving until SIGINT (an exiting process takes
    its unacknowledged messages along, which a slow recorder would then lose)."""
    node.play(loop)
    if node.stay_after_end:
        loop.spin_until(lambda: False)


def main(args: Sequence[str] | None = None) -> int:
    """`ros2 run rail_abs_sim player --ros-args -p bag:=<recorded bag>`."""
    return run_node(Player, play, args)


if __name__ == "__main__":
    sys.exit(main())
