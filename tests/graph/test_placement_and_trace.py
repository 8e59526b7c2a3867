"""Where the lock-step nodes run, and the message trace that shows where a cycle goes.

With the default scheduler run_scenario puts the plant and the controller each on a CPU of its
own, where the machine gives it two, and the recorder's DDS threads at SCHED_IDLE
(graph_description.lockstep_cpus, docs/benchmarks.md). RAIL_ABS_TRACE makes every node note the
messages it takes (rail_abs_controller.tracing); bench/bench_graph.py reads the notes.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from rail_abs_controller.tracing import TRACE_ENV, WAIT, read
from rail_abs_sim.bag import read_bag
from rail_abs_sim.graph_description import GraphOptions, lockstep_cpus
from support.graph_run import explain, run_graph

pytestmark = pytest.mark.graph

CPUS = re.compile(r"on CPU\(s\) ([\d,]+)")
NODES = ("plant", "controller_host", "recorder", "driver")


def cpus_of(run: Path, node: str) -> set[int]:
    """The CPUs a node's log says it runs on."""
    match = CPUS.search((run / "logs" / f"{node}.log").read_text())
    assert match is not None, explain(run)
    return {int(cpu) for cpu in match.group(1).split(",")}


def stamps_ns(series) -> set[int]:
    return {round(t * 1e9) for t in series.t}


@pytest.fixture(scope="module")
def traced(tmp_path_factory):
    """A traced lock-step run of the paper's stop at 100 Hz, with its trace folder."""
    root = tmp_path_factory.mktemp("traced")
    run, trace = root / "run", root / "trace"
    result = run_graph("paper.yaml", run, "--dt", "0.01", env_extra={TRACE_ENV: str(trace)})
    assert result.returncode == 0, explain(run)
    return run, trace


def test_the_plant_and_the_controller_each_have_a_cpu_of_their_own(traced):
    run, _ = traced
    allowed = os.sched_getaffinity(0)
    plant, controller = cpus_of(run, "plant"), cpus_of(run, "controller")
    if len(allowed) < 2:
        assert plant == controller == allowed
    else:
        assert len(plant) == len(controller) == 1
        assert plant != controller
        assert plant | controller <= allowed
    idle = (run / "logs" / "recorder.log").read_text()
    assert "threads at SCHED_IDLE: dds." in idle, explain(run)


def test_no_pinning_at_fifo_or_when_asked():
    """At SCHED_FIFO a spinning thread would hold its node's one CPU for good."""
    assert lockstep_cpus(GraphOptions(sched_priority=10)) == ("", "")
    assert lockstep_cpus(GraphOptions(pin_cpus=False)) == ("", "")
    if len(os.sched_getaffinity(0)) >= 2:
        plant, controller = lockstep_cpus(GraphOptions())
        assert plant and controller and plant != controller


def test_no_cpu_pinning_leaves_them_on_every_cpu_and_no_trace_unasked(tmp_path):
    run = tmp_path / "run"
    result = run_graph(
        "paper.yaml", run, "--dt", "0.01", "--no-cpu-pinning", env_extra={TRACE_ENV: ""}
    )
    assert result.returncode == 0, explain(run)
    allowed = os.sched_getaffinity(0)
    assert cpus_of(run, "plant") == cpus_of(run, "controller") == allowed
    logs = "".join(p.read_text() for p in (run / "logs").iterdir())
    assert "message trace" not in logs


def test_a_traced_run_notes_the_messages_each_node_took(traced):
    """Each node's rows are messages of the bag, with times in the order of their way in. The
    node's executor, which serves its services every 0.1 s, may take a message itself: that
    one is not noted, so a few may be missing, no more."""
    run, trace = traced
    bag = read_bag(run / "bag")
    rows = {node: read(trace / f"{node}.trace.json") for node in NODES}
    for node, node_rows in rows.items():
        messages = [r for r in node_rows if r["topic"] != WAIT]
        assert messages, node
        for r in messages:
            assert r["source"] <= r["received"] <= r["taken"] <= r["done"], (node, r)
        for topic in {r["topic"] for r in messages}:
            noted = [r["stamp"] for r in messages if r["topic"] == topic]
            assert len(noted) == len(set(noted)), (node, topic)  # each message once
            in_bag = stamps_ns(bag[topic]) if topic != "/clock" else None
            if in_bag is not None:
                assert set(noted) <= in_bag, (node, topic)
    truth = stamps_ns(bag["/rail/truth/state"])
    taken = {r["stamp"] for r in rows["controller_host"] if r["topic"] == "/rail/truth/state"}
    assert len(taken) >= 0.98 * len(truth)
    commands = {r["stamp"] for r in rows["plant"] if r["topic"] == "/rail/brake/command"}
    assert len(commands) >= 0.98 * len(stamps_ns(bag["/rail/brake/command"]))
    assert any(r["topic"] == WAIT for r in rows["plant"])  # the plant's blocking waits
