"""use_sim_time: with `run_scenario --use-sim-time` every node but the plant, the
clock's source, has its ROS clock follow /clock; without it, the system clock. Each node says its
ROS clock as it stops (rail_abs_controller.ros.clock_report), in its log."""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from rail_abs_sim.bag.reader import read_bag
from rail_abs_sim.runner import EXIT_OK
from support.graph_run import GRAPH_DT, explain, free_port, run_graph

pytestmark = [pytest.mark.graph, pytest.mark.slow]

CLOCK_LINE = re.compile(r"ROS clock at stop: (\d+)\.(\d{9}) s, from (.+)$", re.MULTILINE)
FOLLOWERS = ("controller", "driver", "recorder", "live_view")


def clocks_at_stop(out: Path) -> dict[str, tuple[float, str]]:
    """Each node's ROS clock at stop (s) and its source, from its log."""
    found = {}
    for log in (out / "logs").glob("*.log"):
        match = CLOCK_LINE.search(log.read_text())
        if match:
            found[log.stem] = (int(match[1]) + int(match[2]) * 1e-9, match[3])
    return found


@pytest.mark.parametrize("sim_time", [True, False], ids=["use_sim_time", "system clock"])
def test_the_nodes_clocks_follow_clock_with_use_sim_time(tmp_path, sim_time):
    out = tmp_path / "run"
    extra = ["--use-sim-time"] if sim_time else []
    started = time.time()
    run = run_graph(
        "paper.yaml", out, "--dt", str(GRAPH_DT), "--foxglove", str(free_port()), *extra
    )
    assert run.returncode == EXIT_OK, run.stderr + explain(out)
    clocks = clocks_at_stop(out)
    assert set(clocks) == {*FOLLOWERS, "plant"}, explain(out)
    last_tick = float(read_bag(out / "bag", topics=["/clock"])["/clock"].t[-1])
    assert last_tick > 10.0  # the paper's stop lasts some 13 s
    for node in FOLLOWERS:
        seconds, source = clocks[node]
        if sim_time:  # it had every tick up to the last: the nodes stop after the plant's end
            assert source == "/clock (use_sim_time)", node
            assert seconds == pytest.approx(last_tick, abs=1e-9), node
        else:
            assert source == "the system clock", node
            assert started <= seconds <= time.time(), node
    plant_seconds, plant_source = clocks["plant"]  # the source of /clock never follows it
    assert plant_source == "the system clock"
    assert started <= plant_seconds <= time.time()
