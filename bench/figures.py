"""The figures a bench script measured, for bench/write_benchmarks.py's table: each with its
goal and whether it is met, written as JSON where the script is given --json FILE."""

from __future__ import annotations

import json
import platform
from dataclasses import asdict, dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class Figure:
    name: str  # what was measured
    now: str  # the figure, with its unit
    goal: str = ""  # "" where it has none
    met: bool | None = None  # None where it has no goal


@dataclass
class Figures:
    """The figures of one bench run, in the order measured."""

    rows: list[Figure] = field(default_factory=list)

    def add(self, name: str, now: str, goal: str = "", met: bool | None = None) -> None:
        self.rows.append(Figure(name, now, goal, met))

    def write(self, path: Path | None) -> None:
        """Write them as JSON to path (nothing where it is None)."""
        if path is not None:
            path.write_text(json.dumps([asdict(row) for row in self.rows], indent=1))


def cpu_model() -> str:
    """The machine's CPU model, as the figures' machine line names it."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def read(path: Path) -> list[Figure]:
    return [Figure(**row) for row in json.loads(path.read_text())]
