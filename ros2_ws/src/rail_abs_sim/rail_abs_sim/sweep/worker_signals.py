"""A worker plugin of the embedded cluster: its worker processes leave a Ctrl-C to the client.

A Ctrl-C at the terminal goes to the whole process group: the client, and each worker process
of the LocalCluster. The client stops the sweep (one line, exit 130): it cancels the cases that
are running and closes the cluster. The workers, left alone, would each print a
KeyboardInterrupt traceback, and a warning for each running case that the client cancelled.
"""

from __future__ import annotations

import contextlib
import logging
import signal
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

STATE_MACHINE_LOG = "distributed.worker.state_machine"


class IgnoreInterrupt(WorkerPlugin):
    """SIGINT ignored in each worker process (its event loop runs in the main thread), and no
    warning for a running case cancelled: in the embedded cluster only the client's stop
    cancels one, and the client says so."""

    name = "rail-abs-ignore-sigint"

    def setup(self, worker: Any) -> None:
        with contextlib.suppress(ValueError):  # not the main thread (threads): nothing to do
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        logging.getLogger(STATE_MACHINE_LOG).addFilter(_not_cancelled)


def _not_cancelled(record: logging.LogRecord) -> bool:
    """False for the state machine's line on a task that ended with CancelledError."""
    return not record.getMessage().endswith("ended with CancelledError")
