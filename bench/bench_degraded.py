"""Benchmark: what the contaminated rail's cleaning and the toothed-wheel sensors cost the
coach in process (not a test).

coach_contaminated_160 at 100 Hz, in one process, best of N, for four variants: both off (the
same low stretch as a plain along-track patch, and ideal sensors), cleaning
only, toothed wheels only, both on (the shipped scenario). Each is the whole in-process run
(run(), rule_based measured-only with an accelerometer, to rest), per control step. It prints
the cost per step and its ratio to "both off" measured in the same run; the target is at most
1.30 for both on. (A plant-only loop under a fixed command was tried and dropped: the demand on
every axle locks the wheels on the low rail, and a locked, sticking wheel costs less than one
that turns, so the variants' states, not their models, set its times.)

Usage:  source env.sh; python bench/bench_degraded.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from figures import cpu_model

from rail_abs_sim.model.adhesion import Patch
from rail_abs_sim.model.scenario import Scenario, load_scenario
from rail_abs_sim.model.sensors import SensorParams
from rail_abs_sim.model.simulate import run

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "ros2_ws/src/rail_abs_sim/scenarios/coach_contaminated_160.yaml"
TARGET = 1.30


def variants(shipped: Scenario) -> dict[str, Scenario]:
    ideal = SensorParams(
        accelerometer=True, accelerometer_bias=shipped.sensors.accelerometer_bias, seed=1
    )
    zone = shipped.contamination[0]
    patch = (Patch(zone.start, zone.end, zone.level),)
    plain = shipped.replace(contamination=(), adhesion_along_track=patch)
    return {
        "both off": plain.replace(sensors=ideal),
        "cleaning only": shipped.replace(sensors=ideal),
        "toothed only": plain,
        "both on": shipped,
    }


def run_cost(scenario: Scenario, repeat: int) -> tuple[float, float]:
    """Best wall time per step of the whole in-process run (s), and its stopping distance."""
    best, distance = float("inf"), 0.0
    for _ in range(repeat):
        result = run(scenario, record=False)
        best = min(best, result.wall_time / result.steps)
        distance = result.stopping_distance
    return best, distance


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"machine: {cpu_model()}, {os.cpu_count()} cores; best of {args.repeat}")
    costs = {}
    for name, scenario in variants(load_scenario(SCENARIO)).items():
        costs[name], distance = run_cost(scenario, args.repeat)
        print(f"{name:14s} {costs[name] * 1e6:7.1f} us/step   stop {distance:8.2f} m")
    base = costs["both off"]
    for name, cost in costs.items():
        print(f"{name:14s} ratio to both off: {cost / base:5.3f}")
    verdict = "met" if costs["both on"] / base <= TARGET else "MISSED"
    print(f"target both on <= {TARGET:.2f} x both off: {verdict}")


if __name__ == "__main__":
    main()
