"""A node's message trace: where each message it took spent its time on the way in.

Where the environment variable RAIL_ABS_TRACE names a folder, the MessageLoop of every node
notes, for each message it takes: the topic, the sample's header stamp, and four wall times in
ns of the system clock, which the processes of a host share. They are the writer's source
timestamp and the reader's reception (both from the DDS sample's info), the end of the take,
and the end of the callback. The process's CPU time (ns, every thread) at that end comes last.
A row of topic WAIT notes where the loop begins to wait for messages. At exit the node writes
the rows to `<folder>/<node>.trace.json`, which bench/bench_graph.py reads for the breakdown of
the lock-step cycle (docs/benchmarks.md). With the variable unset nothing is noted.
"""

from __future__ import annotations

import json
import os
import struct
import time
from pathlib import Path
from typing import Any

TRACE_ENV = "RAIL_ABS_TRACE"
WAIT = "(wait)"  # the topic of a row that notes the start of a blocking wait
FIELDS = ("topic", "stamp", "source", "received", "taken", "done", "cpu")  # a row per message
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time after the 4-byte CDR encapsulation


class Trace:
    """The rows of one node's messages, kept in memory until write()."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.rows: list[tuple[str, int, int, int, int, int, int]] = []

    def note(self, topic: str, msg: Any, info: dict[str, int], taken: int) -> None:
        """One message taken at `taken` (ns), its callback just over."""
        self.rows.append(
            (topic, stamp_of(msg), info["source_timestamp"], info["received_timestamp"], taken,
             time.time_ns(), time.process_time_ns())
        )  # fmt: skip

    def note_wait(self) -> None:
        """The loop begins to wait: a row of topic WAIT, its times that moment."""
        now = time.time_ns()
        self.rows.append((WAIT, -1, now, now, now, now, time.process_time_ns()))

    def write(self, node_name: str) -> Path:
        path = self.folder / f"{node_name}.trace.json"
        self.folder.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"fields": FIELDS, "rows": self.rows}))
        return path


def from_environment() -> Trace | None:
    """The trace RAIL_ABS_TRACE asks for, or None."""
    folder = os.environ.get(TRACE_ENV)
    return Trace(Path(folder)) if folder else None


def stamp_of(msg: Any) -> int:
    """The sample's stamp in ns: the first Time of a raw message (its header's, or a Clock's), or
    a message's header stamp; -1 where it has none."""
    if isinstance(msg, bytes):
        sec, nanosec = _STAMP.unpack_from(msg, 4)
        return sec * 1_000_000_000 + nanosec
    stamp = getattr(getattr(msg, "header", None), "stamp", None)
    return -1 if stamp is None else stamp.sec * 1_000_000_000 + stamp.nanosec


def read(path: Path) -> list[dict[str, Any]]:
    """A trace file's rows as dicts of FIELDS."""
    data = json.loads(path.read_text())
    return [dict(zip(data["fields"], row, strict=True)) for row in data["rows"]]
