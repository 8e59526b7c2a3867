"""Benchmark of the WSP test programme (not a test).

Prints, for the shipped coach programme and one controller (default rule_based, measured
only, with the coach's tuning):
- the whole battery in process (every case with the controller and with each of the oracle's
  strategies) on the embedded Dask cluster with 2 workers, start-up and scorecard included,
  into a fresh folder (target: under 2 minutes on the 2-core machine);
- the baseline measured in the same run: the same distinct runs' work (sweep.engine.run_case
  with the figure) in a plain loop, and the battery's ratio to it;
- a second controller's battery (WSP off) with the first one's oracle runs kept (--references);
- the oracle's runs' cost against the controller's, summed over the cases;
- with --graph N, the wall time per case through the ROS node graph (run_scenario) for the
  first N cases, against the same cases in process.

Usage:  source env.sh; python bench/bench_wsp_test.py [--controller NAME] [--graph N]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from figures import Figures, cpu_model

from rail_abs_sim import wsp_test
from rail_abs_sim.sweep.engine import Job, case_keys, run_case_graph
from rail_abs_sim.sweep.spec import Case
from rail_abs_sim.wsp_test import ControllerUnderTest, battery_spec, load_programme
from rail_abs_sim.wsp_test.battery import TESTED, battery_parts

TUNING = {"reference_decel": 1.8, "cutout_speed": 4.0, "pulse_speed": 3.7}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controller", default="rule_based")
    parser.add_argument("--graph", type=int, default=2, help="cases through the graph")
    parser.add_argument("--json", type=Path, help="write the figures here (write_benchmarks.py)")
    args = parser.parse_args()
    out = Figures()
    controller = (
        ControllerUnderTest("rule_based", TUNING, False)
        if args.controller == "rule_based"
        else ControllerUnderTest(args.controller, {})
    )
    programme = load_programme(wsp_test.default_programme())
    spec = battery_spec(programme, controller)
    unique: dict[str, tuple[Case, Job]] = {}  # each distinct run once, as the battery runs them
    for part, job in battery_parts(spec):
        unique |= {key: (c, job) for key, c in zip(case_keys(part, job), part.cases, strict=True)}
    print(f"machine: {cpu_model()}, {os.cpu_count()} cores; programme {programme.name}, "
          f"{len(programme.cases)} cases, {len(programme.strategies)} oracle strategies, "
          f"{len(unique)} distinct runs, {controller.name}")  # fmt: skip
    start = time.perf_counter()
    rows = [(case, job.compute(case.document)) for case, job in unique.values()]
    loop = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        card, _ = wsp_test.run(programme, controller, Path(tmp) / "card", workers=2)
        battery = time.perf_counter() - start
        start = time.perf_counter()  # another controller's battery, the references kept
        other = ControllerUnderTest("none", {})
        kept = Path(tmp) / "card"
        wsp_test.run(programme, other, Path(tmp) / "other", workers=2, references=kept)
        shared = time.perf_counter() - start
    print(f"plain loop of the runs: {loop:.1f} s")
    print(f"battery, 2 workers:     {battery:.1f} s ({loop / battery:.2f}x the loop; "
          f"goal <= 20 s: {'met' if battery <= 20 else 'MISSED'}); "
          f"{card.passed} of {len(card.cases)} cases passed")  # fmt: skip
    print(f"a second controller's battery on the stored references (--references): {shared:.1f} s")
    runs = len(unique)
    out.add(f"the shipped WSP battery ({runs} runs), 2 workers, no kept references, start-up and "
            "scorecard included", f"{battery:.1f} s", "<= 20 s", battery <= 20)  # fmt: skip
    out.add("... the same runs in a plain loop (baseline)",
            f"{loop:.1f} s (the battery {loop / battery:.2f}x faster)")  # fmt: skip
    out.add("... a second controller's battery on the kept references", f"{shared:.1f} s")
    tested_wall = sum(r["wall_time"] for c, r in rows if c.factors["role"] == TESTED)
    oracle_wall = sum(r["wall_time"] for c, r in rows if c.factors["role"] != TESTED)
    print(f"runs' wall time: controller {tested_wall:.1f} s, the oracle's "
          f"{len(programme.strategies)} strategies {oracle_wall:.1f} s "
          f"({oracle_wall / tested_wall:.2f}x)")  # fmt: skip
    out.write(args.json)
    tested = [(c, r) for c, r in rows if c.factors["role"] == TESTED][: args.graph]
    for case, row in tested:
        start = time.perf_counter()
        graph = run_case_graph(case.document)
        wall = time.perf_counter() - start
        print(f"through the graph, {case.factors['programme_case']}: {wall:.1f} s against "
              f"{row['wall_time']:.1f} s in process ({wall / row['wall_time']:.2f}x); "
              f"stop {graph.get('stopping_distance', float('nan')):.2f} m against "
              f"{row['stopping_distance']:.2f} m {graph['error']}")  # fmt: skip


if __name__ == "__main__":
    main()
