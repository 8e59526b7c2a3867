"""Console-script entry points of rail_abs_sim's nodes (rail_abs_controller.entry says why), and
of the command-line tools that run many cases."""

from __future__ import annotations

import importlib
import signal
import sys
from collections.abc import Callable

from rail_abs_controller.entry import STOP_SIGNALS, prepared, raise_interrupt, start

EXIT_INTERRUPTED = 130


def tool(prog: str, module: str) -> Callable[[], int]:
    """A command-line tool's callable: SIGINT and SIGTERM raise KeyboardInterrupt from its
    first line on, and one while it still imports (pandas, Dask: a second or so) ends it with
    one line and exit 130, as its own handler does later (sweep.cli.ended)."""

    def entry() -> int:
        try:
            for sig in STOP_SIGNALS:
                signal.signal(sig, raise_interrupt)
            main = prepared(lambda: importlib.import_module(module).main)
        except KeyboardInterrupt:
            print(f"{prog}: interrupted while starting; nothing ran", file=sys.stderr)
            return EXIT_INTERRUPTED
        return int(main())

    return entry


def _load_kernel() -> None:
    from rail_abs_sim.model.kernel_warm import load  # noqa: PLC0415

    load()


plant = start("rail_abs_sim.nodes.plant", prepare=_load_kernel)
driver = start("rail_abs_sim.nodes.driver")
recorder = start("rail_abs_sim.nodes.recorder")
player = start("rail_abs_sim.nodes.player")
live_view = start("rail_abs_sim.nodes.live_view")
sweep = tool("sweep", "rail_abs_sim.sweep.cli")
wsp_test = tool("wsp_test", "rail_abs_sim.wsp_test.cli")
