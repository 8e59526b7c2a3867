"""QoS per topic: one table (rail_abs_controller.ros.TOPIC_QOS) that the nodes use and the
manual shows (docs/ros.md), and the brake demand latched, so that a subscriber that joins after
the demand was sent still gets it."""

from __future__ import annotations

import importlib.util
import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy

from rail_abs_controller.ros import qos_for
from rail_abs_sim import topics
from rail_abs_sim.runner import EXIT_INTERRUPTED, EXIT_OK
from support.graph_run import MID_RUN_DT, domain_of, start_graph, wait_for_sim_time
from support.ros_env import REPO, isolated_env

REFERENCE = REPO / "scripts" / "docs_reference.py"
# joins the run's domain late, with a latched subscription, and prints the first demand it gets
LATE_SUBSCRIBER = """
import json, rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rail_abs_msgs.msg import BrakeDemand
rclpy.init()
node = rclpy.create_node("late_subscriber")
got = []
qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                 reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
node.create_subscription(BrakeDemand, "rail/brake/demand", got.append, qos)
durability = {}
import time
deadline = time.monotonic() + 20.0
def known(topic):  # discovery of each publisher comes in its own time: wait for both
    return bool(node.get_publishers_info_by_topic(topic))
while time.monotonic() < deadline and not (
    got and known("rail/brake/demand") and known("rail/truth/state")
):
    rclpy.spin_once(node, timeout_sec=0.1)
for topic in ("rail/brake/demand", "rail/truth/state"):
    infos = node.get_publishers_info_by_topic(topic)
    durability[topic] = [i.qos_profile.durability.name for i in infos]
print(json.dumps({"pressures": [m.pressure for m in got], "durability": durability}), flush=True)
"""


def reference_script():
    """scripts/docs_reference.py as a module."""
    spec = importlib.util.spec_from_file_location("docs_reference", REFERENCE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_ros_reference_shows_the_qos_every_node_uses():
    """docs/ros.md's tables are the code's (scripts/docs_reference.py --check), and a page
    whose QoS row differs is found stale."""
    check = subprocess.run([sys.executable, str(REFERENCE), "--check"], capture_output=True,
                           text=True, check=False)  # fmt: skip
    assert check.returncode == 0, check.stderr
    script = reference_script()
    page = script.PAGE.read_text()
    row = (
        "| `rail/brake/demand` | rail_abs_msgs/BrakeDemand | driver | "
        "reliable, keep-last 10000, **transient-local** |"
    )
    assert row in page
    assert script.rendered(page.replace(row, row.replace("transient-local", "volatile"))) == page
    assert qos_for(topics.DEMAND).durability == DurabilityPolicy.TRANSIENT_LOCAL


@pytest.mark.graph
@pytest.mark.slow
def test_a_subscriber_that_joins_after_the_demand_was_sent_gets_it(tmp_path: Path):
    out = tmp_path / "run"
    run = start_graph("paper.yaml", out, "--dt", str(MID_RUN_DT))
    try:
        wait_for_sim_time(out, 0.5)  # the driver sent its demand before step 0
        late = subprocess.run(
            [sys.executable, "-c", LATE_SUBSCRIBER],
            env=isolated_env(domain_of(run)),
            capture_output=True, text=True, timeout=90, check=False,
        )  # fmt: skip
    finally:
        run.send_signal(signal.SIGINT)
        _, stderr = run.communicate(timeout=120)
    assert late.returncode == 0, late.stderr
    answer = json.loads(late.stdout)
    assert answer["pressures"], "the late subscriber got no demand"
    assert answer["pressures"][0] > 0.0
    assert answer["durability"]["rail/brake/demand"] == ["TRANSIENT_LOCAL"]
    assert answer["durability"]["rail/truth/state"] == ["VOLATILE"]
    assert run.returncode in (EXIT_OK, EXIT_INTERRUPTED), stderr
