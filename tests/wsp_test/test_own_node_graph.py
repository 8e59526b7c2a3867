"""A controller written as a plain rclpy node outside the project's packages, which
speaks only the topics of the contract (docs/controllers.md section 6), scored by
`wsp_test --controller-node ... --graph`."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from support.ros_env import isolated_env

from .test_battery import _shipped_subset

pytestmark = [pytest.mark.graph, pytest.mark.slow]

NODE = '''
import sys, time
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rail_abs_msgs.msg import BrakeCommand, BrakeDemand, TruthState

def qos(durability):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability)

def ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec

class Vent(Node):
    """Vent an axle while its resultant creepage exceeds 0.15, above 1 m/s; else the demand."""

    def __init__(self):
        super().__init__("my_wsp")
        self.states, self.demands, self.demand, self.readers = {}, {}, None, 2
        self.pub = self.create_publisher(BrakeCommand, "rail/brake/command",
                                         qos(DurabilityPolicy.VOLATILE))
        self.create_subscription(TruthState, "rail/truth/state", self.on_state,
                                 qos(DurabilityPolicy.VOLATILE))
        self.create_subscription(BrakeDemand, "rail/brake/demand", self.on_demand,
                                 qos(DurabilityPolicy.TRANSIENT_LOCAL))

    def on_state(self, msg):
        self.states[ns(msg.header.stamp)] = msg
        self.answer_ready()

    def on_demand(self, msg):
        self.demands[ns(msg.header.stamp)] = msg
        self.answer_ready()

    def answer_ready(self):
        for key in sorted(self.states):
            older = [k for k in self.demands if k <= key]
            if older:
                self.demand = self.demands[max(older)]
                for k in older:
                    del self.demands[k]
            state = self.states[key]
            if self.demand is None or not self.covers(self.demand, state, key):
                return
            self.answer(self.states.pop(key), self.demand.pressure)

    def covers(self, demand, state, key):
        """The demand answers the state: stamped like it, or earlier and still holding."""
        held = key * 1e-9 < demand.valid_until_time and state.s < demand.valid_until_distance
        return ns(demand.header.stamp) == key or held

    def answer(self, state, demand):
        slip = [max(a, b) for a, b in zip(state.creepage_resultant_left,
                                          state.creepage_resultant_right)]
        vent = [state.v > 1.0 and s > 0.15 for s in slip]
        command = BrakeCommand()
        command.header.stamp = state.header.stamp
        command.answers_stamp = state.header.stamp
        command.answers_step = state.step
        command.pressure = [0.0 if v else demand for v in vent]
        command.mode = [BrakeCommand.MODE_VENT if v else BrakeCommand.MODE_APPLY for v in vent]
        while self.pub.get_subscription_count() < self.readers:
            time.sleep(0.005)
        self.readers = 0
        self.pub.publish(command)

rclpy.init()
node = Vent()
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    node.destroy_node()
    rclpy.try_shutdown()
'''


def test_wsp_test_scores_a_node_of_ones_own_through_the_graph(tmp_path):
    """The node's command is a shell that leaves a child behind (`sleep ... &`) and becomes the
    node: the runner stops the node's whole process group, so nothing of it outlives a run."""
    (tmp_path / "my_wsp.py").write_text(NODE)
    programme = _shipped_subset(tmp_path, ("dry_emergency_120", "low_emergency_80"))
    marker = f"{600 + os.getpid() % 1000}.{time.time_ns() % 10**6}"  # this test's sleeps alone
    node = f"{sys.executable} {tmp_path / 'my_wsp.py'}"
    command = f"sh -c 'sleep {marker} & exec {node}'"
    done = subprocess.run(
        [sys.executable, "-m", "rail_abs_sim.wsp_test.cli", "--controller-node", command,
         "--controller", "my_wsp", "--programme", str(programme), "--graph", "--workers", "2",
         "--out", str(tmp_path / "card"), "--quiet"],
        env=isolated_env(), capture_output=True, text=True, check=False, timeout=900,
    )  # fmt: skip
    assert done.returncode in (0, 6), done.stderr[-3000:]
    card = json.loads((tmp_path / "card" / "scorecard.json").read_text())
    assert card["controller"] == "my_wsp" and card["graph"] and card["node"]
    dry, low = card["cases"]
    for case in card["cases"]:
        assert not case["error"], case["error"]
        assert math.isfinite(case["metrics"]["wall_latency_p50"])  # through the graph
        assert case["oracle"]["wall_latency_p50"] is None  # the oracle in process
    assert dry["passed"] and dry["metrics"]["vent_cycles"] == 0
    assert low["metrics"]["vent_cycles"] > 0  # the node acted on the low rail
    assert math.isfinite(low["metrics"]["stopping_distance_extension"])
    assert not processes_running(f"sleep\0{marker}"), "the node's children outlived it"


def processes_running(command_line: str) -> list[str]:
    """The pids whose command line (NUL-separated, as /proc has it) starts with command_line."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and (entry / "cmdline").read_text().startswith(command_line):
                found.append(entry.name)
        except OSError:  # gone meanwhile
            continue
    return found


def test_a_node_of_ones_own_needs_the_graph(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "rail_abs_sim.wsp_test.cli", "--controller-node", "python3 x.py",
         "--out", str(tmp_path / "card")],
        capture_output=True, text=True, check=False, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2 and "--graph" in done.stderr
    assert not (tmp_path / "card").exists()
