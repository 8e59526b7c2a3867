"""Benchmark of the node graph (not a test). Run after `source env.sh`:

    python bench/bench_graph.py [--round-trips 2000] [--scenario FILE ...] [--lockstep-only]
                                [--json FILE]

Prints, for each scenario (the paper's and the four-axle coach's by default), each measured in
this run:
1. the lock-step real-time factor of the scenario's stop at 100 Hz with the recorder on: simulated
   stop time over the wall time of the plant's step loop (from its "running" to its "run over"
   log line), and over the runner's whole wall time, start-up included; median, min and max of
   --repeat runs, and the same for a driver that answers every state (--driver-every-step);
2. the graph's cycle time (loop wall time per step) against a bare rclpy ping-pong round trip
   between two processes (bench/pingpong.py), and their ratio: once against the ping-pong of
   --round-trips, and run by run against a ping-pong of --round-trips / --repeat just before
   each run; also the cycle less the compute of one step (in process: the plant's step with
   its outputs, and the controller's);
   then the start-up: the whole run_scenario, start to report, against its plant loop; and,
   from one more run with every node's message trace on (RAIL_ABS_TRACE,
   bench/cycle_trace.py), where the cycle goes: the chain of segments from the plant's take
   of one command to its take of the next, the messages of a step with their sizes and
   readers, each node's CPU time and blocking waits per step;
3. lock-step playback of that run into a fresh bang-bang controller (replay_bag), whole run;
4. real-time mode at 100 Hz: command latency p50 and p99 (wall time from publishing a state to
   receiving its command, from rail/sim/timing) and the deadline misses.

--scenario names the scenarios measured instead; --lockstep-only measures item 2 and item 1's
plant loop with the default scheduler only; --json writes the lock-step figures with the
default scheduler, against their goals, for bench/write_benchmarks.py.

Items 1, 2 and 4 are measured twice: with the default scheduler, and with the plant and the
controller at SCHED_FIFO and the recorder one below (`run_scenario --sched-priority`,
--sched-priority here, 10 by default; 0 skips it). The FIFO runs are set against ping-pongs
with the default scheduler and at that priority (both ends), and their ratio is taken against
the faster of the two: FIFO slowed a bare ping-pong here in some runs and not in others.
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
from typing import NamedTuple

import numpy as np
from cycle_trace import Breakdown, breakdown
from figures import Figures, cpu_model
from mcap.reader import make_reader

from rail_abs_controller.tracing import TRACE_ENV
from rail_abs_sim.bag import read_bag
from rail_abs_sim.graph import isolated_env
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.model.simulate import run as run_in_process
from rail_abs_sim.runner import fifo_refusal

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "ros2_ws/src/rail_abs_sim/scenarios"
DEFAULT_SCENARIOS = (SCENARIOS / "paper.yaml", SCENARIOS / "coach_emergency_160.yaml")
SCENARIO = [DEFAULT_SCENARIOS[0]]  # the scenario being measured
STAMP = re.compile(r"\[(\d+\.\d+)\] \[plant\]: (running|run over)")


def env(domain: int) -> dict[str, str]:
    """The runner's node environment, the ping-pong's too: its Fast DDS profile included, so
    that the ratio measures the graph, not DDS settings."""
    return isolated_env(domain)


def ping_pong(count: int, domain: int, priority: int = 0) -> list[float]:
    """Round-trip times (s); priority > 0: both ends at that SCHED_FIFO priority."""
    script = [sys.executable, str(ROOT / "bench/pingpong.py"), "--sched-priority", str(priority)]
    pong = subprocess.Popen([*script, "pong"], env=env(domain))
    try:
        out = subprocess.run(
            [*script, "ping", str(count)],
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


class Run(NamedTuple):
    """One run_scenario of the scenario's stop at 100 Hz: wall times (s) and its folder."""

    loop: float  # the plant's step loop, from its "running" to its "run over" log line
    wall: float  # the whole run_scenario, start to report
    before: float  # from the start to the loop: imports, discovery, the graph's connection
    folder: Path

    @property
    def after(self) -> float:
        """From the end of the loop to the report: the stop, the bag's check, the plots."""
        return self.wall - self.before - self.loop


def graph_run(out: Path, mode: str, domain: int, *extra: str, trace: Path | None = None) -> Run:
    """The scenario's stop at 100 Hz through run_scenario; trace: the nodes' message traces go
    there (RAIL_ABS_TRACE)."""
    run_env = env(domain) | ({TRACE_ENV: str(trace)} if trace else {})
    start_epoch, start = time.time(), time.perf_counter()
    subprocess.run(
        [
            "run_scenario",
            str(SCENARIO[0]),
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
        env=run_env,
        check=True,
        capture_output=True,
        timeout=600,
    )
    wall = time.perf_counter() - start
    stamps = dict(
        (kind, float(t)) for t, kind in STAMP.findall((out / "logs/plant.log").read_text())
    )
    loop = stamps["run over"] - stamps["running"]
    return Run(loop, wall, stamps["running"] - start_epoch, out)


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
    """The compute one graph cycle carries, in s: a step of the in-process run of the scenario's
    stop at 100 Hz (plant model, ControllerInput and the controller's step) plus
    Plant.observe(), the outputs the plant node publishes and the in-process run does not
    build."""
    scenario = load_scenario(SCENARIO[0])
    best = math.inf
    for _ in range(3):
        start = time.perf_counter()
        result = run_in_process(scenario, dt=0.01)
        best = min(best, (time.perf_counter() - start) / result.steps)
    plant = Plant.from_scenario(scenario.replace(dt=0.01))
    for _ in range(200):  # into the braking, where the contact model works hardest
        plant.advance((scenario.p_emergency,) * plant.n_axles)
    observe = min(timeit.repeat(plant.observe, number=200, repeat=3)) / 200
    return best + observe


def lockstep_runs(
    tmp: Path,
    repeat: int,
    label: str,
    *extra: str,
    round_trips: int = 0,
    baselines: tuple[int, ...] = (0,),
) -> tuple[list[Run], list[dict[int, float]]]:
    """repeat lock-step runs; with round_trips > 0, just before each run the median ping-pong
    at each priority of baselines (this machine's speed drifts by up to half within
    minutes)."""
    pings, runs = [], []
    for i in range(repeat):
        if round_trips:
            pings.append({p: statistics.median(ping_pong(round_trips, 95, p)) for p in baselines})
        runs.append(graph_run(tmp / f"{label}{i}", "lockstep", 80 + i, *extra))
    return runs, pings


def spread(values: list[float]) -> str:
    return f"median {statistics.median(values):.2f}, min {min(values):.2f}, max {max(values):.2f}"


def scheduler(priority: int) -> str:
    return f"SCHED_FIFO {priority}" if priority else "default scheduler"


def sched_args(priority: int) -> tuple[str, ...]:
    """run_scenario's arguments for a priority (0: none, the default scheduler)."""
    return ("--sched-priority", str(priority)) if priority else ()


def lockstep_report(
    tmp: Path, args: argparse.Namespace, compute: float, priority: int, figures: Figures
) -> tuple[Path, float]:
    """Print the lock-step figures with the plant and the controller at a scheduling priority
    (0: the default scheduler; its figures also into figures), against ping-pongs with the
    default scheduler and, for a FIFO run, at its priority too; the ratio's baseline is the
    faster of them. Returns the last run's folder and the baseline ping-pong's median."""
    sched = sched_args(priority)
    baselines = (0, priority) if priority else (0,)
    rts = {p: ping_pong(args.round_trips, 91, p) for p in baselines}
    runs, pings = lockstep_runs(
        tmp,
        args.repeat,
        f"lockstep{priority}-",
        *sched,
        round_trips=args.round_trips // args.repeat,
        baselines=baselines,
    )
    loops, run = [r.loop for r in runs], runs[-1].folder
    truth = read_bag(run / "bag")["/rail/truth/state"]
    sim_time, steps = float(truth.t[-1]), len(truth)
    cycles = [loop / steps for loop in loops]
    cycle = statistics.median(cycles)
    print(f"lock-step, 100 Hz, recorder on: {steps} steps, {sim_time:.2f} s simulated")
    print(
        f"  real-time factor (plant loop), {args.repeat} runs: "
        f"{spread([sim_time / loop for loop in loops])}   (target >= 10x)"
    )
    print(f"  graph cycle: median {cycle * 1e3:.3f} ms per step")
    print(f"  in process, plant, outputs and controller: {compute * 1e3:.3f} ms per step")
    for p, rt in rts.items():
        print(
            f"  bare rclpy ping-pong round trip, {scheduler(p)}: median "
            f"{statistics.median(rt) * 1e3:.3f} ms, p99 {np.percentile(rt, 99) * 1e3:.3f} ms "
            f"over {len(rt)}; cycle / ping-pong {cycle / statistics.median(rt):.2f}"
        )
    ping_median = min(statistics.median(rt) for rt in rts.values())
    print(f"  ratio cycle / the faster ping-pong: {cycle / ping_median:.2f}   (target <= 2)")
    paired = [c / min(p.values()) for c, p in zip(cycles, pings, strict=True)]
    measured = "; ".join(" / ".join(f"{p[b] * 1e3:.3f}" for b in baselines) for p in pings)
    print(
        f"  ... each run against the faster of the ping-pongs of {args.round_trips // args.repeat} "
        f"round trips just before it: {spread(paired)}   (ping-pongs, "
        f"{' / '.join(scheduler(b) for b in baselines)}: {measured} ms)"
    )
    print(f"  ratio (cycle - in-process step) / ping-pong: {(cycle - compute) / ping_median:.2f}")
    startup_report(runs)
    trace = tmp / f"trace{priority}"
    traced = graph_run(tmp / f"traced{priority}", "lockstep", 88, *sched, trace=trace)
    cycle_report(breakdown(trace), traced, figures if not priority else Figures())
    if not priority:
        add_figures(figures, sim_time / statistics.median(loops), cycle, ping_median, compute)
        add_startup(figures, runs)
    return run, ping_median


def startup_report(runs: list[Run]) -> None:
    """The whole run_scenario against its plant loop (medians of the runs)."""
    med = {k: statistics.median(getattr(r, k) for r in runs) for k in ("wall", "before", "loop")}
    after = statistics.median(r.after for r in runs)
    print(
        f"  whole run_scenario, start to report: {med['wall']:.2f} s, of which before the "
        f"loop (imports, discovery, connecting) {med['before']:.2f} s, the plant loop "
        f"{med['loop']:.2f} s, after it (stop, bag check, report) {after:.2f} s"
    )


def cycle_report(b: Breakdown, run: Run, figures: Figures) -> None:
    """Where the cycle goes, from the trace of one run (bench/cycle_trace.py); into figures
    too."""
    name = SCENARIO[0].name
    for segment, (mean, median) in [*b.segments.items(), ("the cycle, traced", b.cycle)]:
        figures.add(f"{name}: {segment}", f"{mean * 1e6:.0f} us (median {median * 1e6:.0f})")
    cpu_text = ", ".join(f"{node} {t * 1e6:.0f}" for node, t in sorted(b.cpu.items()))
    figures.add(f"{name}: CPU per step, every thread of each node", f"{cpu_text} us")
    print(
        f"  where the cycle goes (one traced run, {b.cycles} cycles; mean and median, us; the "
        "means add up to the mean cycle):"
    )
    for name, (mean, median) in b.segments.items():
        print(f"    {name:72s} {mean * 1e6:6.1f} {median * 1e6:6.1f}")
    print(f"    {'cycle':72s} {b.cycle[0] * 1e6:6.1f} {b.cycle[1] * 1e6:6.1f}")
    sizes = message_sizes(run.folder / "bag")
    print("  messages per step (bytes, the nodes that take them):")
    for topic, nodes in b.readers.items():
        if topic in sizes:
            print(f"    {topic:28s} {sizes[topic]:5d}  {', '.join(nodes)}")
    waits = ", ".join(f"{node} {n:.2f}" for node, n in sorted(b.waits.items()))
    print(f"  CPU per step, every thread (us): {cpu_text}; blocking waits per step: {waits}")


def message_sizes(bag: Path) -> dict[str, int]:
    """The largest message of each topic in a bag (bytes, CDR)."""
    sizes: dict[str, int] = {}
    (mcap,) = bag.glob("*.mcap")
    with mcap.open("rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages():
            sizes[channel.topic] = max(sizes.get(channel.topic, 0), len(message.data))
    return sizes


def add_startup(figures: Figures, runs: list[Run]) -> None:
    name = SCENARIO[0].name
    wall = statistics.median(r.wall for r in runs)
    loop = statistics.median(r.loop for r in runs)
    figures.add(f"{name}: whole run_scenario, start to report, against its plant loop",
                f"{wall:.2f} s against {loop:.2f} s")  # fmt: skip


def add_figures(figures: Figures, factor: float, cycle: float, ping: float, compute: float) -> None:
    """The scenario's lock-step figures with the default scheduler, against their goals."""
    name = SCENARIO[0].name
    figures.add(f"{name}: real-time factor through the graph (lock-step, 100 Hz, recorder on)",
                f"{factor:.1f}x", ">= 10x", factor >= 10.0)  # fmt: skip
    figures.add(f"{name}: the cycle over a bare rclpy ping-pong",
                f"{cycle / ping:.2f} ({cycle * 1e3:.3f} ms over {ping * 1e3:.3f} ms)", "<= 2",
                cycle / ping <= 2.0)  # fmt: skip
    figures.add(f"{name}: ... the cycle less the in-process step, over the ping-pong",
                f"{(cycle - compute) / ping:.2f} (the step {compute * 1e3:.3f} ms)")  # fmt: skip


def realtime_report(tmp: Path, ping_median: float, priority: int) -> None:
    """Print the real-time mode's command latency and deadline misses at a priority."""
    sched = sched_args(priority)
    run = graph_run(tmp / f"realtime{priority}", "realtime", 93, *sched).folder
    timing = read_bag(run / "bag")["/rail/sim/timing"]
    latency = timing["latency"][np.isfinite(timing["latency"])]
    misses = int(timing["deadline_miss"].sum())
    p50, p99 = np.percentile(latency, 50), np.percentile(latency, 99)
    print(
        f"real time, 100 Hz: {len(timing)} steps, latency p50 {p50 * 1e3:.3f} ms, "
        f"p99 {p99 * 1e3:.3f} ms, max {latency.max() * 1e3:.3f} ms, "
        f"deadline misses {misses} ({100 * misses / len(timing):.2f} %)"
    )
    print(f"  ratio p50 latency / ping-pong: {p50 / ping_median:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--round-trips", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=5, help="lock-step runs of each kind")
    parser.add_argument(
        "--sched-priority", type=int, default=10, help="SCHED_FIFO priority of the second pass"
    )
    parser.add_argument(
        "--scenario", type=Path, nargs="+", default=list(DEFAULT_SCENARIOS),
        help="the scenarios measured",
    )  # fmt: skip
    parser.add_argument(
        "--lockstep-only", action="store_true", help="items 1 and 2, default scheduler only"
    )
    parser.add_argument("--json", type=Path, help="write the figures here (write_benchmarks.py)")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, {cpu_model()}, Python {platform.python_version()}")
    figures = Figures()
    for scenario in args.scenario:
        SCENARIO[0] = scenario.resolve()
        print(f"scenario: {SCENARIO[0].name}")
        with tempfile.TemporaryDirectory() as tmp_name:
            measure(Path(tmp_name), args, figures)
    figures.write(args.json)


def measure(tmp: Path, args: argparse.Namespace, figures: Figures) -> None:
    """Every item of the module's docstring for the scenario SCENARIO[0] names."""
    compute = in_process_step()
    print("default scheduler:")
    run, ping_median = lockstep_report(tmp, args, compute, 0, figures)
    if args.lockstep_only:
        return
    sim_time = float(read_bag(run / "bag")["/rail/truth/state"].t[-1])
    wall = graph_run(tmp / "whole", "lockstep", 92).wall
    print(f"  real-time factor (whole runner, start-up included): {sim_time / wall:.2f}x")
    every, _ = lockstep_runs(tmp, args.repeat, "every", "--driver-every-step")
    print(
        "  ... driver answering every state (--driver-every-step): "
        f"{spread([sim_time / r.loop for r in every])}"
    )
    replay_wall = replay(run / "bag", tmp / "replay", 94)
    print(
        f"lock-step playback into bang_bang: {sim_time / replay_wall:.2f}x real time "
        f"(whole replay_bag run, start-up included: {replay_wall:.2f} s)"
    )
    realtime_report(tmp, ping_median, 0)
    priority = args.sched_priority
    if not priority:
        return
    if (refusal := fifo_refusal(priority)) is not None:
        print(f"SCHED_FIFO {priority}: not measured, refused here ({refusal})")
        return
    print(
        f"plant and controller at SCHED_FIFO {priority}, recorder one below "
        f"(--sched-priority {priority}); ping-pongs with the default scheduler and at "
        "that priority, both ends:"
    )
    _, ping_median = lockstep_report(tmp, args, compute, priority, Figures())
    realtime_report(tmp, ping_median, priority)


if __name__ == "__main__":
    main()
