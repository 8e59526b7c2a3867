"""Subprocess for the round-trip test: `publish TYPE... ` or `check TYPE...` over real DDS.

`check` prints one line `OK <type>` or `DIFF <type> <paths>` per type, then exits 0 when every
type arrived intact. Each type goes on its own topic, as a fully populated message.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from support.populate import differences, message_class, populate

QOS = QoSProfile(
    depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def topic(type_name: str) -> str:
    return "roundtrip/" + type_name.replace("/", "_")


def publish(types: list[str], seconds: float) -> int:
    node = rclpy.create_node("roundtrip_publisher")
    pubs = [(node.create_publisher(message_class(t), topic(t), QOS), t) for t in types]
    for pub, type_name in pubs:
        pub.publish(populate(message_class(type_name)(), seed=7))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + seconds
    try:
        while rclpy.ok() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0


def _keeper(received: dict[str, Any], type_name: str) -> Any:
    def keep(msg: Any) -> None:
        received.setdefault(type_name, msg)

    return keep


def check(types: list[str], seconds: float) -> int:
    node = rclpy.create_node("roundtrip_checker")
    received: dict[str, Any] = {}
    for type_name in types:
        node.create_subscription(
            message_class(type_name),
            topic(type_name),
            _keeper(received, type_name),
            QOS,
        )
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + seconds
    while len(received) < len(types) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    failures = 0
    for type_name in types:
        if type_name not in received:
            print(f"MISSING {type_name}")
            failures += 1
            continue
        want = populate(message_class(type_name)(), seed=7)
        diff = differences(received[type_name], want)
        print(f"OK {type_name}" if not diff else f"DIFF {type_name} {diff}")
        failures += bool(diff)
    return 1 if failures else 0


if __name__ == "__main__":
    mode, *names = sys.argv[1:]
    seconds = 30.0
    if names[:1] == ["--seconds"]:
        seconds, names = float(names[1]), names[2:]
    rclpy.init()
    try:
        status = (publish if mode == "publish" else check)(names, seconds)
    finally:
        rclpy.try_shutdown()
    sys.exit(status)
