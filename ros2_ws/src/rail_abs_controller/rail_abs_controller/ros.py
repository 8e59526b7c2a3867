"""Small rclpy helpers shared by the rail-abs nodes (rclpy is imported here, never in api.py)."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Lock-step needs nothing dropped: reliable, with a queue deeper than any burst of a run.
LOSSLESS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


@contextmanager
def ros_session(args: Sequence[str] | None) -> Iterator[None]:
    """`rclpy.init` as a context manager (Jazzy's rclpy.init returns None)."""
    rclpy.init(args=list(args) if args is not None else None)
    try:
        yield
    finally:
        rclpy.try_shutdown()


def spin_node(make_node: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Create a node inside a ROS session and spin it on the single-threaded executor.

    Returns the process exit status: 0 on a clean stop, SIGINT and SIGTERM included, and 2 when
    the node refused to start (its error message is printed to stderr).
    """
    argv = sys.argv if args is None else args
    with ros_session(argv):
        try:
            node = make_node()
        except (ValueError, LookupError, InvalidParameterValueException) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            executor.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            executor.remove_node(node)
            node.destroy_node()
    return int(getattr(node, "exit_code", 0))


def declare_float(
    node: Node, name: str, default: float, description: str, lo: float, hi: float
) -> float:
    """Declare a float parameter whose descriptor carries its meaning and range."""
    descriptor = ParameterDescriptor(
        description=description,
        floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi, step=0.0)],
    )
    return float(node.declare_parameter(name, float(default), descriptor).value)


def declare_int(node: Node, name: str, default: int, description: str, lo: int, hi: int) -> int:
    """Declare an integer parameter whose descriptor carries its meaning and range."""
    descriptor = ParameterDescriptor(
        description=description,
        integer_range=[IntegerRange(from_value=lo, to_value=hi, step=1)],
    )
    return int(node.declare_parameter(name, int(default), descriptor).value)


def declare_str(node: Node, name: str, default: str, description: str) -> str:
    """Declare a string parameter with a description."""
    descriptor = ParameterDescriptor(description=description)
    return str(node.declare_parameter(name, default, descriptor).value)


def declare_bool(node: Node, name: str, default: bool, description: str) -> bool:
    """Declare a boolean parameter with a description."""
    descriptor = ParameterDescriptor(description=description)
    return bool(node.declare_parameter(name, default, descriptor).value)
