"""Where a lock-step cycle goes, from the message traces of one run (RAIL_ABS_TRACE).

The cycle runs from the plant's take of the command answering step k to its take of the
command answering k + 1. Between them, in order, one chain of segments whose means add up to
the mean cycle:

1. the plant's work from the command to its first message out (the supervision, the step that
   queues the command, the packing), then its publishing up to the last of the controller's
   inputs that the controller takes;
2. that input's delivery to the controller's DDS thread, and the controller's wake-up and take;
3. the controller's work: its input, its plugin's step, the command out;
4. the command's delivery to the plant's DDS thread, and the plant's wake-up and take.

Times are the DDS samples' source and reception timestamps and the takes (tracing.FIELDS).
"""

from __future__ import annotations

import itertools
import statistics
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rail_abs_controller.tracing import WAIT, read

COMMAND = "/rail/brake/command"
INPUTS = ("/rail/truth/state", "/rail/sensors/axle_speed", "/rail/brake/status")
WARM_UP = 100  # cycles left out at the start (discovery, first layouts), and at the end
SEGMENTS = (
    "plant: command taken -> first message out (supervision, step, packing)",
    "plant: first message out -> the controller's last input out",
    "DDS: that input -> the controller's DDS thread",
    "controller: wake-up and take",
    "controller: input, plugin step, command out",
    "DDS: command -> the plant's DDS thread",
    "plant: wake-up and take",
)


@dataclass(frozen=True)
class Breakdown:
    cycles: int  # cycles measured (-)
    segments: dict[str, tuple[float, float]]  # SEGMENTS: (mean, median) (s)
    cycle: tuple[float, float]  # (mean, median) (s)
    cpu: dict[str, float]  # CPU time per step by node (s)
    waits: dict[str, float]  # blocking waits per step by node (-)
    readers: dict[str, list[str]]  # topic: the nodes that took it


def breakdown(folder: Path) -> Breakdown:
    """The breakdown of the run traced into folder."""
    traces = {p.name.removesuffix(".trace.json"): read(p) for p in folder.glob("*.trace.json")}
    by_topic = {node: _by_topic(rows) for node, rows in traces.items()}
    plant, controller = by_topic["plant"], by_topic["controller_host"]
    commands = plant[COMMAND]
    steps = sorted(commands)[WARM_UP:-WARM_UP]
    chains = []
    for k, k1 in itertools.pairwise(steps):
        inputs = [controller[topic].get(k1) for topic in INPUTS if topic in controller]
        if (chain := _chain(commands[k], commands[k1], inputs)) is not None:
            chains.append(chain)
    columns = list(zip(*chains, strict=True))
    segments = {
        name: (statistics.fmean(col), statistics.median(col))
        for name, col in zip(SEGMENTS, columns, strict=True)
    }
    totals = [sum(chain) for chain in chains]
    return Breakdown(
        len(chains),
        segments,
        (statistics.fmean(totals), statistics.median(totals)),
        {node: _per_step(rows, "cpu") for node, rows in traces.items() if node != "driver"},
        {node: _waits_per_step(rows) for node, rows in traces.items() if node != "driver"},
        _readers(traces),
    )


def _by_topic(rows: list[dict[str, Any]]) -> dict[str, dict[int, dict[str, Any]]]:
    out: dict[str, dict[int, dict[str, Any]]] = defaultdict(dict)
    for row in rows:
        out[row["topic"]][row["stamp"]] = row
    return out


def _chain(command: dict, next_command: dict, inputs: list[dict | None]) -> tuple | None:
    """One cycle's segments (s), or None where a message of it is not traced."""
    present = [x for x in inputs if x is not None]
    if not present or len(present) < len(inputs):
        return None
    first = min(present, key=lambda x: x["source"])
    last = max(present, key=lambda x: x["taken"])
    ns = (
        first["source"] - command["taken"],
        last["source"] - first["source"],
        last["received"] - last["source"],
        last["taken"] - last["received"],
        next_command["source"] - last["taken"],
        next_command["received"] - next_command["source"],
        next_command["taken"] - next_command["received"],
    )
    return tuple(x * 1e-9 for x in ns)


def _loop_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of a node's loop, the warm-up left out at both ends."""
    messages = [r for r in rows if r["topic"] != WAIT]
    if len(messages) < 4 * WARM_UP:
        return messages
    return messages[WARM_UP:-WARM_UP]


def _per_step(rows: list[dict[str, Any]], field: str) -> float:
    """The field's growth (ns) per step of the loop, in s; steps counted by the truth state's
    stamps the node took, or all its messages' where it takes none."""
    loop = _loop_rows(rows)
    stamps = {r["stamp"] for r in loop}
    return (loop[-1][field] - loop[0][field]) * 1e-9 / max(len(stamps) - 1, 1)


def _waits_per_step(rows: list[dict[str, Any]]) -> float:
    loop = _loop_rows(rows)
    t0, t1 = loop[0]["done"], loop[-1]["done"]
    waits = sum(1 for r in rows if r["topic"] == WAIT and t0 <= r["taken"] <= t1)
    return waits / max(len({r["stamp"] for r in loop}) - 1, 1)


def _readers(traces: dict[str, list[dict[str, Any]]]) -> dict[str, list[str]]:
    readers: dict[str, set[str]] = defaultdict(set)
    for node, rows in traces.items():
        for row in rows:
            if row["topic"] != WAIT:
                readers[row["topic"]].add(node)
    return {topic: sorted(nodes) for topic, nodes in sorted(readers.items())}
