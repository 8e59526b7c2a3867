"""Console-script entry points of the nodes: a signal while a node still starts ends it quietly.

A node's module imports rclpy and its messages, which takes a second or so, before the node
can take SIGINT or SIGTERM itself (rail_abs_controller.ros.run_node). A signal in that window
raised KeyboardInterrupt out of the import, with a traceback and exit -2. Here the import runs
with both signals raising KeyboardInterrupt, caught: the node says so and exits 0, as
run_node does for a signal later in the start.
"""

from __future__ import annotations

import importlib
import signal
import sys
from collections.abc import Callable


def _interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def start(module: str, function: str = "main") -> Callable[[], int]:
    """A console-script callable that imports module and returns module.function()."""

    def entry() -> int:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, _interrupt)
        try:
            main = getattr(importlib.import_module(module), function)
            return int(main())
        except KeyboardInterrupt:
            print("interrupted while starting", file=sys.stderr, flush=True)
            return 0

    return entry


controller_host = start("rail_abs_controller.host")
bang_bang = start("rail_abs_controller.host", "bang_bang_main")
