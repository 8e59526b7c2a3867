"""A node for the signal tests: run_node with a constructor that announces itself, then takes
`delay` s, so that a SIGINT lands inside make_node; the body spins until SIGINT.

    python slow_start_node.py <delay>
"""

from __future__ import annotations

import sys
import time

from rclpy.node import Node

from rail_abs_controller.ros import run_node


def make_node(delay: float) -> Node:
    node = Node("slow_start")
    print("constructing", flush=True)
    time.sleep(delay)
    print("constructed", flush=True)
    return node


if __name__ == "__main__":
    delay = float(sys.argv[1])
    sys.exit(run_node(lambda: make_node(delay), lambda _node, loop: loop.spin_until(lambda: False)))
