"""Bare rclpy ping-pong over DDS between two processes: the baseline of bench_graph.py.

    python bench/pingpong.py pong            # echoes std_msgs/Float64 from 'ping' to 'pong'
    python bench/pingpong.py ping N          # N round trips; prints JSON with the times (s)
    python bench/pingpong.py --sched-priority 10 pong    # the same at SCHED_FIFO 10

Both sides use rclpy's SingleThreadedExecutor and reliable QoS, as the graph's nodes do. With
--sched-priority the process goes on SCHED_FIFO before rclpy starts, so every thread it starts,
the DDS threads included, inherits it, as in the graph's nodes (rail_abs_controller.scheduling).
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import time
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LOST_AFTER = 10.0  # s


def pong() -> None:
    node = rclpy.create_node("pong")
    pub = node.create_publisher(Float64, "pong", QOS)
    node.create_subscription(Float64, "ping", pub.publish, QOS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):
        executor.spin()


def ping(count: int) -> None:
    node = rclpy.create_node("ping")
    pub = node.create_publisher(Float64, "ping", QOS)
    got: set[float] = set()

    def on_pong(msg: Float64) -> None:
        got.add(msg.data)

    node.create_subscription(Float64, "pong", on_pong, QOS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    handshake(pub, executor, got)
    times = []
    for i in range(count + 50):
        msg = Float64(data=float(i))
        start = time.perf_counter()
        pub.publish(msg)
        deadline = start + LOST_AFTER
        while float(i) not in got:
            executor.spin_once(timeout_sec=0.1)
            if time.perf_counter() > deadline:
                raise SystemExit(f"ping {i}: no pong within {LOST_AFTER} s (reliable QoS)")
        if i >= 50:  # warm-up excluded
            times.append(time.perf_counter() - start)
    print(json.dumps(times))


def handshake(pub: Any, executor: SingleThreadedExecutor, got: set[float]) -> None:
    """Ping with negative numbers until one comes back: both directions are matched then (a
    message published before its reader matched is dropped, and would be waited for forever)."""
    deadline = time.monotonic() + LOST_AFTER
    n = 0
    while not got:
        if time.monotonic() > deadline:
            raise SystemExit(f"no pong within {LOST_AFTER} s: is `pingpong.py pong` running?")
        n += 1
        pub.publish(Float64(data=-float(n)))
        executor.spin_once(timeout_sec=0.1)
    time.sleep(0.5)  # let the discovery traffic settle
    executor.spin_once(timeout_sec=0.0)


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[0] == "--sched-priority":
        if priority := int(args[1]):
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        args = args[2:]
    rclpy.init()
    try:
        pong() if args[0] == "pong" else ping(int(args[1]))
    finally:
        rclpy.try_shutdown()
