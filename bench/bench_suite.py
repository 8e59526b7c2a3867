"""Benchmark of the test suite (not a test): `.ci/run` on a fresh clone of this checkout's HEAD,
timed whole (set-up from nothing, lint, types and every tier), and pytest's share of it.

Usage:  python bench/bench_suite.py [--json FILE]   (takes as long as the suite: minutes)
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from figures import Figures

ROOT = Path(__file__).resolve().parents[1]
GOAL_MINUTES = 12.0
PYTEST_TIME = re.compile(r"passed.* in ([0-9.]+)s")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="write the figures here (write_benchmarks.py)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        clone = Path(tmp) / "clone"
        subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
        start = time.perf_counter()
        run = subprocess.run(
            ["bash", ".ci/run"], cwd=clone, capture_output=True, text=True, check=False
        )
        wall = time.perf_counter() - start
    found = PYTEST_TIME.findall(run.stdout)  # both tiers', then colcon test's
    pytest_wall = sum(float(f) for f in found) if found else float("nan")
    minutes = wall / 60.0
    print(f".ci/run on a fresh clone: {minutes:.1f} min (exit {run.returncode}); pytest "
          f"{pytest_wall / 60.0:.1f} min; goal <= {GOAL_MINUTES:g} min: "
          f"{'met' if minutes <= GOAL_MINUTES and run.returncode == 0 else 'MISSED'}")  # fmt: skip
    figures = Figures()
    figures.add(".ci/run on a fresh clone: set-up from nothing, lint, types, every tier",
                f"{minutes:.1f} min (exit {run.returncode})", f"<= {GOAL_MINUTES:g} min",
                minutes <= GOAL_MINUTES and run.returncode == 0)  # fmt: skip
    figures.add(f"... of which pytest ({len(found)} runs: both tiers, and colcon test's)",
                f"{pytest_wall / 60.0:.1f} min")  # fmt: skip
    figures.write(args.json)
    if run.returncode != 0:
        print(run.stdout[-3000:] + run.stderr[-3000:], file=sys.stderr)
    return run.returncode


if __name__ == "__main__":
    sys.exit(main())
