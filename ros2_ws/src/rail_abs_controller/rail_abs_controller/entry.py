"""Console-script entry points of the nodes: a signal while a node still starts ends it quietly.

A node's module imports rclpy and its messages, which takes a second or so, before the node
can take SIGINT or SIGTERM itself (rail_abs_controller.ros.run_node). A signal in that window
raised KeyboardInterrupt out of the import, with a traceback and exit -2. Here the import runs
with both signals raising KeyboardInterrupt, caught: the node says so and exits 0, as
run_node does for a signal later in the start.

Earlier still, while the interpreter starts (site, .pth files, the console script's own
imports), no code of the node's runs: a signal there printed a traceback, or was swallowed
and lost. The runner therefore starts nodes with both signals blocked (rail_abs_sim.graph),
and they stay pending until `entry` has its handlers in place and unblocks them. Started
otherwise (`ros2 run`), a node has them unblocked from the first, and this is a no-op.

With RAIL_ABS_START_GATE set, the runner's nodes also wait, once imported, for the ROS domain
to join: each says that it is at the gate (AT_GATE on stdout), and the runner, once it has
claimed the domain and every node is there, sends the domain id on their stdin (`pass_gate`).
"""

from __future__ import annotations

import importlib
import logging
import os
import signal
import sys
from collections.abc import Callable
from typing import NoReturn, TypeVar

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
T = TypeVar("T")
START_GATE = "RAIL_ABS_START_GATE"  # set by the runner: wait for the domain id on stdin
AT_GATE = "rail-abs: imported, at the start gate"  # the node's line when it waits there
NODE_LOG_ENV = "RAIL_ABS_NODE_LOG"  # set by the runner: the node's log (ros.dump_file)


def raise_interrupt(_signum: int, _frame: object) -> None:
    """A signal handler: the signal as KeyboardInterrupt."""
    raise KeyboardInterrupt


def pass_gate() -> bool:
    """Wait for the runner's line on stdin, the ROS domain to join; False when it closes the
    gate instead (the domain was refused). The node has imported everything by now, so that
    its start-up overlaps the runner's claim of the domain (rail_abs_sim.graph.claimed_graph)."""
    print(AT_GATE, flush=True)
    line = sys.stdin.readline().strip()
    if not line:
        return False
    os.environ["ROS_DOMAIN_ID"] = line
    return True


def start(
    module: str, function: str = "main", prepare: Callable[[], None] | None = None
) -> Callable[[], int]:
    """A console-script callable that imports module and returns module.function(). prepare:
    what the node can do before it knows its domain and its parameters, run before the start
    gate, while the runner claims the domain and the other nodes import."""

    def entry() -> int:
        try:
            for sig in STOP_SIGNALS:
                signal.signal(sig, raise_interrupt)
            signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)  # a pending one comes now
            main = getattr(importlib.import_module(module), function)
            if prepare is not None:
                prepared(prepare)
            if os.environ.get(START_GATE) and not pass_gate():
                print("not started: the runner gave no ROS domain", file=sys.stderr, flush=True)
                return 0
        except KeyboardInterrupt:
            print("interrupted while starting", file=sys.stderr, flush=True)
            return 0
        try:
            code = int(main())
        except KeyboardInterrupt:  # before run_node has its own handlers (rclpy.init)
            print("interrupted while starting", file=sys.stderr, flush=True)
            code = 0
        exit_now(code)

    return entry


def prepared(prepare: Callable[[], T]) -> T:
    """prepare(), run with SIGINT and SIGTERM noted, not raised, and KeyboardInterrupt raised
    after it where one came. Raised inside compiled code, the KeyboardInterrupt is lost: in
    llvmlite's callbacks (as numba loads the kernel) it is swallowed, and in a C extension's
    initialisation (rclpy's, as it is imported) it becomes an ImportError."""
    came: list[int] = []
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda signum, _frame: came.append(signum))
    try:
        result = prepare()
    finally:
        for sig in STOP_SIGNALS:
            signal.signal(sig, raise_interrupt)
    if came:
        raise KeyboardInterrupt
    return result


def exit_now(code: int) -> NoReturn:
    """End a node's process once its main has shut everything down (rclpy, its files): at
    once, without the interpreter's finalization of numba, numpy and rclpy's modules, which
    took a quarter of a second of a stop in which the runner waits for each node in turn."""
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


controller_host = start("rail_abs_controller.host")
bang_bang = start("rail_abs_controller.host", "bang_bang_main")
