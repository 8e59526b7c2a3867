"""Benchmark of the node graph (not a test). Run after `source env.sh`:

    python bench/bench_graph.py [--round-trips 2000]

Prints, each measured in this run:
1. the lock-step real-time factor of the paper's stop at 100 Hz with the recorder on: simulated
   stop time over the wall time of the plant's step loop (from its "running" to its "run over"
   log line), and over the runner's whole wall time, start-up included; median, min and max of
   --repeat runs, and the same for a driver that answers every state (--driver-every-step);
2. the graph's cycle time (loop wall time per step) against a bare rclpy ping-pong round trip
   between two processes (bench/pingpong.py), and their ratio: once against the ping-pong of
   --round-trips, and run by run against a ping-pong of --round-trips / --repeat just before
   each run; also the cycle less the compute of one step (in process: the plant's step with
   its outputs, and the controller's);
3. lock-step playback of that run into a fresh bang-bang controller (replay_bag), whole run;
4. real-time mode at 100 Hz: command latency p50 and p99 (wall time from publishing a state to
   receiving its command, from rail/sim/timing) and the deadline misses.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

from rail_abs_sim.bag import read_bag
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.model.simulate import run as run_in_process
from rail_abs_sim.runner import isolated_env

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "ros2_ws/src/rail_abs_sim/scenarios/paper.yaml"
STAMP = re.compile(r"\[(\d+\.\d+)\] \[plant\]: (running|run over)")


def env(domain: int) -> dict[str, str]:
    """The runner's node environment, the ping-pong's too: its Fast DDS profile included, so
    that the ratio measures the graph, not DDS settings."""
    return isolated_env(domain)


def ping_pong(count: int, domain: int) -> list[float]:
    pong = subprocess.Popen(
        [sys.executable, str(ROOT / "bench/pingpong.py"), "pong"], env=env(domain)
    )
    try:
        out = subprocess.run(
            [sys.executable, str(ROOT / "bench/pingpong.py"), "ping", str(count)],
            env=env(domain),
            capture_output=True,
            text=True,
            check=True,
            timeout=600,
        )
    finally:
        pong.terminate()
        pong.wait()
    return json.loads(out.stdout)


def graph_run(out: Path, mode: str, domain: int, *extra: str) -> tuple[float, float, Path]:
    """(loop wall time, runner wall time, run folder) of the paper's stop at 100 Hz."""
    start = time.perf_counter()
    subprocess.run(
        [
            "run_scenario",
            str(PAPER),
            "--dt",
            "0.01",
            "--mode",
            mode,
            "--out",
            str(out),
            "--quiet",
            "--domain-id",
            str(domain),
            *extra,
        ],
        env=env(domain),
        check=True,
        capture_output=True,
        timeout=600,
    )
    wall = time.perf_counter() - start
    stamps = dict(
        (kind, float(t)) for t, kind in STAMP.findall((out / "logs/plant.log").read_text())
    )
    return stamps["run over"] - stamps["running"], wall, out


def replay(bag: Path, out: Path, domain: int) -> float:
    """Wall time of replay_bag on a recorded run (it must reproduce every command)."""
    start = time.perf_counter()
    subprocess.run(
        ["replay_bag", str(bag), "--out", str(out), "--domain-id", str(domain)],
        env=env(domain),
        check=True,
        capture_output=True,
        timeout=600,
    )
    return time.perf_counter() - start


def in_process_step() -> float:
    """The compute one graph cycle carries, in s: a step of the in-process run of the paper's
    stop at 100 Hz (plant model, ControllerInput and bang-bang step) plus Plant.observe(), the
    outputs the plant node publishes and the in-process run does not build."""
    scenario = load_scenario(PAPER)
    best = math.inf
    for _ in range(3):
        start = time.perf_counter()
        result = run_in_process(scenario, dt=0.01)
        best = min(best, (time.perf_counter() - start) / result.steps)
    plant = Plant.from_scenario(scenario.replace(dt=0.01))
    for _ in range(200):  # into the braking, where the contact model works hardest
        plant.advance((scenario.p_emergency,))
    observe = min(timeit.repeat(plant.observe, number=200, repeat=3)) / 200
    return best + observe


def lockstep_runs(
    tmp: Path, repeat: int, label: str, *extra: str, round_trips: int = 0
) -> tuple[list[float], list[float], Path]:
    """Loop wall times of repeat lock-step runs, and with round_trips > 0 the median ping-pong
    measured just before each (this machine's speed drifts by up to half within minutes);
    the folder of the last run."""
    loops, pings = [], []
    for i in range(repeat):
        if round_trips:
            pings.append(statistics.median(ping_pong(round_trips, 95)))
        loop, _, run = graph_run(tmp / f"{label}{i}", "lockstep", 80 + i, *extra)
        loops.append(loop)
    return loops, pings, run


def spread(values: list[float]) -> str:
    return f"median {statistics.median(values):.2f}, min {min(values):.2f}, max {max(values):.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--round-trips", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=5, help="lock-step runs of each kind")
    args = parser.parse_args()
    cpu = next(
        (
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if line.startswith("model name")
        ),
        platform.processor(),
    )
    print(f"machine: {os.cpu_count()} cores, {cpu}, Python {platform.python_version()}")
    with tempfile.TemporaryDirectory() as tmp:
        rt = ping_pong(args.round_trips, 91)
        _, wall, _ = graph_run(Path(tmp) / "whole", "lockstep", 92)
        loops, pings, run = lockstep_runs(
            Path(tmp), args.repeat, "lockstep", round_trips=args.round_trips // args.repeat
        )
        every, _, _ = lockstep_runs(Path(tmp), args.repeat, "every", "--driver-every-step")
        bag = read_bag(run / "bag")
        truth = bag["/rail/truth/state"]
        sim_time, steps = float(truth.t[-1]), len(truth)
        cycles = [loop / steps for loop in loops]
        cycle = statistics.median(cycles)
        compute = in_process_step()
        ping_median = statistics.median(rt)
        print(f"lock-step, 100 Hz, recorder on: {steps} steps, {sim_time:.2f} s simulated")
        print(
            f"  real-time factor (plant loop), {args.repeat} runs: "
            f"{spread([sim_time / loop for loop in loops])}   (target >= 10x)"
        )
        print(
            "  ... driver answering every state (--driver-every-step): "
            f"{spread([sim_time / loop for loop in every])}"
        )
        print(f"  real-time factor (whole runner, start-up included): {sim_time / wall:.2f}x")
        print(f"  graph cycle: median {cycle * 1e3:.3f} ms per step")
        print(f"  in process, plant, outputs and controller: {compute * 1e3:.3f} ms per step")
        print(
            f"  bare rclpy ping-pong round trip: median {ping_median * 1e3:.3f} ms, "
            f"p99 {np.percentile(rt, 99) * 1e3:.3f} ms over {len(rt)}"
        )
        print(f"  ratio cycle / ping-pong: {cycle / ping_median:.2f}   (target <= 2)")
        paired = [c / p for c, p in zip(cycles, pings, strict=True)]
        print(
            f"  ... each run against a ping-pong of {args.round_trips // args.repeat} round trips "
            f"just before it: {spread(paired)}   (ping-pongs: "
            f"{', '.join(f'{p * 1e3:.3f}' for p in pings)} ms)"
        )
        overhead = (cycle - compute) / ping_median
        print(f"  ratio (cycle - in-process step) / ping-pong: {overhead:.2f}")
        replay_wall = replay(run / "bag", Path(tmp) / "replay", 94)
        print(
            f"lock-step playback into bang_bang: {sim_time / replay_wall:.2f}x real time "
            f"(whole replay_bag run, start-up included: {replay_wall:.2f} s)"
        )
        _, _, rt_run = graph_run(Path(tmp) / "realtime", "realtime", 93)
        timing = read_bag(rt_run / "bag")["/rail/sim/timing"]
        latency = timing["latency"][np.isfinite(timing["latency"])]
        misses = int(timing["deadline_miss"].sum())
        p50, p99 = np.percentile(latency, 50), np.percentile(latency, 99)
        print(
            f"real time, 100 Hz: {len(timing)} steps, latency p50 {p50 * 1e3:.3f} ms, "
            f"p99 {p99 * 1e3:.3f} ms, max {latency.max() * 1e3:.3f} ms, "
            f"deadline misses {misses} ({100 * misses / len(timing):.2f} %)"
        )
        print(f"  ratio p50 latency / ping-pong: {p50 / ping_median:.2f}")


if __name__ == "__main__":
    main()
