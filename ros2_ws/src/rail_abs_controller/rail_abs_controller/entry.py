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
"""

from __future__ import annotations

import importlib
import signal
import sys
from collections.abc import Callable

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def start(module: str, function: str = "main") -> Callable[[], int]:
    """A console-script callable that imports module and returns module.function()."""

    def entry() -> int:
        try:
            for sig in STOP_SIGNALS:
                signal.signal(sig, _interrupt)
            signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)  # a pending one comes now
            main = getattr(importlib.import_module(module), function)
        except KeyboardInterrupt:
            print("interrupted while starting", file=sys.stderr, flush=True)
            return 0
        try:
            return int(main())
        except KeyboardInterrupt:  # before run_node has its own handlers (rclpy.init)
            print("interrupted while starting", file=sys.stderr, flush=True)
            return 0

    return entry


controller_host = start("rail_abs_controller.host")
bang_bang = start("rail_abs_controller.host", "bang_bang_main")
