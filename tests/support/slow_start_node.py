"""A node for the signal tests: run_node with a constructor that announces itself, then takes
`delay` s, so that a signal can land inside make_node; the body spins until a signal.

    python slow_start_node.py <delay> [<signal name> | hang <stop grace>]

With a signal name the process sends itself that signal as run_node starts the node's
executor: the window between the constructor and the body. With `hang`, the node's
destroy_node never returns, and run_node has <stop grace> s to end the process.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from rail_abs_controller import ros


def make_node(delay: float, kind: type[Node] = Node) -> Node:
    node = kind("slow_start")
    print("constructing", flush=True)
    time.sleep(delay)
    print("constructed", flush=True)
    return node


class HungTeardownNode(Node):
    def destroy_node(self) -> None:
        print("tearing down", file=sys.stderr, flush=True)
        threading.Event().wait()  # as a teardown stuck in rclpy or DDS


def signalled_executor(signum: int) -> type[SingleThreadedExecutor]:
    class SignalledExecutor(SingleThreadedExecutor):
        def __init__(self) -> None:
            os.kill(os.getpid(), signum)  # before rclpy's Executor.__init__ has run
            super().__init__()

    return SignalledExecutor


def spin(_node: Node, loop: ros.MessageLoop) -> None:
    loop.spin_until(lambda: False)


if __name__ == "__main__":
    delay = float(sys.argv[1])
    if sys.argv[2:3] == ["hang"]:
        grace = float(sys.argv[3])
        sys.exit(ros.run_node(lambda: make_node(delay, HungTeardownNode), spin, stop_grace=grace))
    if len(sys.argv) > 2:
        ros.SingleThreadedExecutor = signalled_executor(signal.Signals[sys.argv[2]])  # type: ignore[misc]
    sys.exit(ros.run_node(lambda: make_node(delay), spin))
