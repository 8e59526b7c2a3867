"""Benchmark of the set-up command's no-op run (not a test). Target: under 15 s.

    .venv/bin/python bench/bench_setup.py

Runs scripts/setup.sh once to bring the checkout up to date, then times a second run with
nothing changed (the figure), and, as the baseline measured in the same run, `colcon list` on the
workspace: the cheapest call that reads the workspace with the same tools.
"""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def timed(argv: list[str], **kwargs: object) -> float:
    start = time.perf_counter()
    subprocess.run(argv, check=True, capture_output=True, **kwargs)  # type: ignore[call-overload]
    return time.perf_counter() - start


def main() -> None:
    setup = ["bash", str(ROOT / "scripts/setup.sh")]
    timed(setup)
    second = timed(setup)
    colcon = str(ROOT / ".venv/bin/colcon")
    baseline = timed([colcon, "list"], cwd=ROOT / "ros2_ws", env={**os.environ})
    print(f"set-up, second run with nothing changed: {second:.2f} s (target < 15 s)")
    print(f"baseline `colcon list`: {baseline:.2f} s; ratio {second / baseline:.2f}")


if __name__ == "__main__":
    main()
