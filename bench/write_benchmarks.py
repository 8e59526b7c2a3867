"""Write docs/benchmarks.md from a real run of the bench scripts: each figure against its goal,
with the machine and the command that measured it.

Usage:  source env.sh; python bench/write_benchmarks.py [--suite SUITE.json] [--figures DIR]
                                                        [--reuse]

It runs bench_model, bench_kernel_choice, bench_wsp_test, bench_sweep and bench_graph (about
nine minutes on 2 cores), each writing its figures as JSON into DIR (a temporary folder by
default); --reuse renders from the JSON already in DIR. The suite's time takes as long as the
suite: measure it with `python bench/bench_suite.py --json SUITE.json` and pass that file.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
from importlib.metadata import version
from pathlib import Path

from figures import Figure, cpu_model, read

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "benchmarks.md"

# (section, the bench's arguments, the prose after its table)
SECTIONS = (
    (
        "In process: the plant and the controller path",
        ["bench_model.py", "--repeat", "3"],
        """Best of 3 runs of `run(..., record=False)`. The compiled floor
(`bench_model.floor_contact`) is the contact arithmetic alone: Kalker's forces, falling friction,
Polach saturation and an implicit spin update of both wheels, in one minimal numba loop. The
kernel does more per sub-step: it evaluates every wheelset's forces twice (the load transfer's
fixed point), finds the bogie frames, the flange contact, the track and the adhesion at each
axle's own position and the cleaning cells. At 100 Hz the kernel's ten sub-steps per call
outweigh the Python around it; at 1 kHz that Python sets the pace: the calls into the kernel
(numba's dispatch of their arrays), the command's checks and the valves' targets in
`Plant.advance`, the controller's input and the controller (docs/model.md, section 14).""",
    ),
    (
        "The choice of compiler",
        ["bench_kernel_choice.py"],
        """The same floor loop, per axle and sub-step. Cython is measured where it is installed
(`pip install cython==3.3.1` in the venv; it is not a dependency). Where the two give the loop
the same speed, numba is the kernel's compiler for what it keeps: the kernel's functions stay
plain Python (`model/kernel/`), readable and runnable interpreted, compiled without a C build
step of their own, and numba is imported only by a process that steps the plant; setup.sh
warms its cache once per build.""",
    ),
    (
        "Batteries and sweeps",
        ["bench_wsp_test.py", "--graph", "0"],
        """Each of the battery's runs is recorded in process as the graph would record it
(`analysis.in_process.record_run`), for the metrics: per control step, on top of the run, the
truth row (with every wheel's peak search), the sensor sample, the brake status and its
supervision. The embedded cluster's start-up, each worker's loading of the compiled kernel and
the scorecard's plots come on top of the runs themselves.""",
    ),
    ("", ["bench_sweep.py", "--repeat", "1", "--example"], ""),
    (
        "The node graph",
        ["bench_graph.py", "--lockstep-only", "--repeat", "3", "--round-trips", "1500"],
        """Lock-step at 100 Hz with the recorder on, the default scheduler; the real-time factor is
the plant's step loop's (from its "running" to its "run over"), the median of the runs. The
ping-pong is a bare rclpy round trip between two processes (`bench/pingpong.py`), measured in
the same run. The whole run_scenario runs from its start to its report: the nodes' start-up and
discovery come before the plant loop, and the stop, the bag's check and the plots after it.

A cycle runs from the plant's take of the command answering step k to its take of the command
answering k + 1. In between, the plant publishes the truth state and the sensors of k + 1 (packed
while the command was in flight), and its supervision, step and brake status follow; where the
controller reads the brake status too (rule_based), the three go out together once the
supervision is done. The controller takes its inputs, steps, and publishes its command. The
breakdown rows come from one more run with every node's message trace on (`RAIL_ABS_TRACE`,
`bench/cycle_trace.py`): the DDS samples' source and reception times, and each take. Their
means add up to the traced cycle (the trace itself costs a few us per message). bench_graph.py
also prints the messages of a step, their sizes and readers.

Every message of a step also reaches the recorder, on the same two cores. With the default
scheduler the runner therefore puts the plant and the controller each on a CPU of its own and
the recorder's DDS threads at SCHED_IDLE, so that neither node waits for a core behind them
(`run_scenario --no-cpu-pinning` lets the two run anywhere).""",
    ),
)


def measure(arguments: list[str], folder: Path, reuse: bool) -> list[Figure]:
    out = folder / (Path(arguments[0]).stem + ".json")
    if reuse and out.exists():
        return read(out)
    script = str(ROOT / "bench" / arguments[0])
    command = [sys.executable, script, *arguments[1:], "--json", str(out)]
    subprocess.run(command, cwd=ROOT / "bench", check=True)
    return read(out)


def table(figures: list[Figure], command: str) -> list[str]:
    lines = [f"`{command}`:", "", "| figure | now | goal | met |", "|---|---|---|---|"]
    for f in figures:
        met = "" if f.met is None else ("yes" if f.met else "**no**")
        lines.append(f"| {f.name} | {f.now} | {f.goal} | {met} |")
    return lines


def machine() -> str:
    memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    return (
        f'**Machine:** {os.cpu_count()} cores, "{cpu_model()}", {memory:.0f} GiB, '
        f"{platform.system()} {platform.release()}, CPython {platform.python_version()}, "
        f"numba {version('numba')}, ROS 2 Jazzy from the PyPI wheels (Fast DDS). The machine may "
        "be shared: expect a spread of ±20 % between runs."
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", type=Path, help="bench_suite.py's JSON")
    parser.add_argument("--figures", type=Path, help="the folder of the benches' JSON")
    parser.add_argument("--reuse", action="store_true", help="render from --figures' JSON")
    args = parser.parse_args()
    lines = [
        "# Benchmarks",
        "",
        "Each figure against its goal, written by `bench/write_benchmarks.py` from one run of the",
        "bench scripts. Every script measures its own baseline in the same run and prints the",
        "ratio; no timing is asserted in the tests. Run them after `source env.sh`.",
        "",
        machine(),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.figures or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for title, arguments, prose in SECTIONS:
            figures = measure(arguments, folder, args.reuse)
            if title:
                lines += ["", f"## {title}", ""]
            else:
                lines += [""]
            lines += table(figures, "python bench/" + " ".join(arguments))
            if prose:
                lines += ["", prose]
    if args.suite is not None:
        lines += ["", "## The test suite", ""]
        lines += table(read(args.suite), "python bench/bench_suite.py")
    DOC.write_text("\n".join(lines) + "\n")
    print(f"wrote {DOC}")


if __name__ == "__main__":
    main()
