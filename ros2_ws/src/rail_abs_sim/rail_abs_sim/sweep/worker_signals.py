"""A worker plugin of the embedded cluster: its worker processes ignore SIGINT.

A Ctrl-C at the terminal goes to the whole process group: the client, and each worker process
of the LocalCluster. The client stops the sweep (one line, exit 130) and closes the cluster;
the workers, left alone, would each print a KeyboardInterrupt traceback.
"""

from __future__ import annotations

import contextlib
import signal
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin


class IgnoreInterrupt(WorkerPlugin):
    """SIGINT ignored in each worker process (its event loop runs in the main thread)."""

    name = "rail-abs-ignore-sigint"

    def setup(self, worker: Any) -> None:
        with contextlib.suppress(ValueError):  # not the main thread (threads): nothing to do
            signal.signal(signal.SIGINT, signal.SIG_IGN)
