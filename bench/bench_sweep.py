"""Benchmark of the sweep engine (not a test).

On the shipped example sweep (sweeps/paper_adhesion_speed.yaml, 75 cases) at 100 Hz control
(a factor control.dt: [0.01] added, so that the three passes take minutes, not half an hour),
in one process:
- the baseline: every case's work (sweep.engine.run_case: the in-process run recorded, every
  metric computed) called directly in a plain loop;
- the sweep on an embedded LocalCluster with 1 worker, then with 2 workers, start-up, results
  folder and table included, each into a fresh folder (nothing stored to reuse).
The three passes are interleaved and repeated (--repeat, default 3) and each one's fastest
kept: on a shared machine the same pass varied by up to 40 % from one minute to the next.
It prints cases per second for each, the 2-worker speed-up over 1 worker (target >= 1.7) and
the sweep's overhead per case over the plain loop, at 1 worker (target <= 10 %), and of that
overhead the part that is the embedded cluster's start and stop (fixed per sweep). --example
also times the shipped example as it is (1 kHz) on 2 workers.

Usage:  source env.sh; python bench/bench_sweep.py [--spec FILE] [--repeat N] [--example]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import yaml
from figures import Figures, cpu_model

from rail_abs_sim.sweep import SweepSpec, load_sweep, run_spec
from rail_abs_sim.sweep.cluster import embedded_cluster
from rail_abs_sim.sweep.engine import run_case
from rail_abs_sim.sweep.spec import sweep_from_mapping

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "sweeps/paper_adhesion_speed.yaml"


def timed(action: Callable[[], object]) -> float:
    start = time.perf_counter()
    action()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--spec", type=Path, default=EXAMPLE)
    parser.add_argument("--example", action="store_true", help="time the example as shipped")
    parser.add_argument("--repeat", type=int, default=3, help="passes of each (fastest kept)")
    parser.add_argument("--json", type=Path, help="write the figures here (write_benchmarks.py)")
    args = parser.parse_args()
    figures = Figures()
    spec = at_100_hz(args.spec)
    n = len(spec.cases)
    print(f"machine: {cpu_model()}, {os.cpu_count()} cores; sweep {spec.name}, {n} cases")
    passes: dict[str, list[float]] = {"plain loop": [], "1 worker": [], "2 workers": []}
    for repeat in range(args.repeat):
        passes["plain loop"].append(timed(lambda: [run_case(case.document) for case in spec.cases]))
        with tempfile.TemporaryDirectory() as tmp:
            for workers in (1, 2):
                out = Path(tmp) / f"{workers}-{repeat}"
                passes[f"{workers} worker{'s' * (workers > 1)}"].append(
                    timed(lambda: run_spec(spec, out, workers=workers))  # noqa: B023
                )
    loop, one, two = (min(walls) for walls in passes.values())
    start_stop = min(timed(empty_cluster) for _ in range(args.repeat))
    for name, walls in passes.items():
        wall = min(walls)
        spread = " ".join(f"{w:.1f}" for w in walls)
        print(f"{name:11s} {wall:8.1f} s   {n / wall:6.3f} cases/s   (passes: {spread} s)")
    speedup = one / two
    overhead = (one - loop) / loop
    print(f"2 workers / 1 worker: {speedup:.2f}x (target >= 1.7: "
          f"{'met' if speedup >= 1.7 else 'MISSED'})")  # fmt: skip
    print(f"overhead per case, 1 worker over the plain loop: {overhead * 100:+.1f} % "
          f"({(one - loop) / n * 1e3:+.0f} ms a case; target <= 10 %: "
          f"{'met' if overhead <= 0.10 else 'MISSED'})")  # fmt: skip
    print(f"  of which the embedded cluster's start and stop: {start_stop:.1f} s a sweep "
          f"({start_stop / loop * 100:.1f} % of this one)")  # fmt: skip
    if args.example:
        with tempfile.TemporaryDirectory() as tmp:
            shipped = load_sweep(args.spec)
            wall = timed(lambda: run_spec(shipped, Path(tmp) / "example", workers=2))
        print(f"the shipped example as it is, 2 workers: {wall:.1f} s for {len(shipped.cases)}")
        figures.add(f"{args.spec.name} as shipped ({len(shipped.cases)} cases), 2 workers",
                    f"{wall:.1f} s", "<= 60 s", wall <= 60)  # fmt: skip
    figures.add(f"the same sweep at 100 Hz ({n} cases): 2 workers over 1", f"{speedup:.2f}x",
                ">= 1.7x", speedup >= 1.7)  # fmt: skip
    figures.add("... 1 worker's overhead per case over the plain loop", f"{overhead * 100:+.0f} %",
                "<= 10 %", overhead <= 0.10)  # fmt: skip
    figures.write(args.json)


def empty_cluster() -> None:
    """The sweep's embedded cluster of one worker started, given one trivial task, stopped."""
    with embedded_cluster(1) as client:
        client.submit(sum, [1, 2]).result()


def at_100_hz(path: Path) -> SweepSpec:
    """The sweep of path with control.dt 0.01 as one more factor."""
    document = yaml.safe_load(path.read_text())
    document["factors"] = {"control.dt": [0.01], **document.get("factors", {})}
    return sweep_from_mapping(document, path)


if __name__ == "__main__":
    main()
