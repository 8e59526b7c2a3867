"""A node for the signal tests: run_node with a constructor that announces itself, then takes
`delay` s, so that a signal can land inside make_node; the body spins until a signal.

    python slow_start_node.py <delay> [<signal name>]

With a signal name the process sends itself that signal as run_node starts the node's
executor: the window between the constructor and the body.
"""

from __future__ import annotations

import os
import signal
import sys
import time

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from rail_abs_controller import ros


def make_node(delay: float) -> Node:
    node = Node("slow_start")
    print("constructing", flush=True)
    time.sleep(delay)
    print("constructed", flush=True)
    return node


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
    if len(sys.argv) > 2:
        ros.SingleThreadedExecutor = signalled_executor(signal.Signals[sys.argv[2]])  # type: ignore[misc]
    sys.exit(ros.run_node(lambda: make_node(delay), spin))
