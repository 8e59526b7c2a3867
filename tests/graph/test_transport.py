"""Tier 3 of the set-up: real processes, real DDS, every message type intact across processes."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from support.ros_env import REPO, isolated_env

pytestmark = pytest.mark.graph

MSG_DIR = REPO / "ros2_ws" / "src" / "rail_abs_msgs" / "msg"
RAIL_TYPES = sorted(f"rail_abs_msgs/msg/{p.stem}" for p in MSG_DIR.glob("*.msg"))
NODE = [sys.executable, "-m", "support.roundtrip_node"]
CWD = Path(__file__).resolve().parents[1]


def run_checker(types: list[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    """The checking side of the round trip, to its end."""
    return subprocess.run(
        [*NODE, "check", *types],
        cwd=CWD,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


def test_message_set_is_complete():
    names = {t.rsplit("/", 1)[1] for t in RAIL_TYPES}
    assert names == {
        "TruthState",
        "AxleSpeed",
        "BrakeDemand",
        "BrakeCommand",
        "SupervisionEvent",
        "BrakeStatus",
        "AbsStatus",
        "ControlTiming",
        "SimStatus",
    }


def test_every_message_type_crosses_processes_intact():
    env = isolated_env()
    types = [*RAIL_TYPES, "rosgraph_msgs/msg/Clock"]
    publisher = subprocess.Popen([*NODE, "publish", *types], cwd=CWD, env=env)
    try:
        checker = run_checker(types, env)
    finally:
        publisher.send_signal(signal.SIGINT)
        publisher_rc = publisher.wait(timeout=20)
    lines = checker.stdout.splitlines()
    assert checker.returncode == 0, checker.stdout + checker.stderr
    assert sorted(lines) == sorted(f"OK {t}" for t in types)
    assert publisher_rc == 0


def test_two_graphs_on_one_host_do_not_see_each_other():
    env_a, env_b = isolated_env(), isolated_env()
    assert env_a["ROS_DOMAIN_ID"] != env_b["ROS_DOMAIN_ID"]
    types = ["rail_abs_msgs/msg/BrakeDemand"]
    publisher = subprocess.Popen([*NODE, "publish", *types], cwd=CWD, env=env_a)
    try:
        same = run_checker(types, env_a)
        other = run_checker(["--seconds", "8", *types], env_b)  # as long as `same` may take
    finally:
        publisher.send_signal(signal.SIGINT)
        publisher.wait(timeout=20)
    assert same.returncode == 0, same.stdout + same.stderr
    assert "OK rail_abs_msgs/msg/BrakeDemand" in same.stdout
    assert other.stdout.splitlines() == ["MISSING rail_abs_msgs/msg/BrakeDemand"], (
        f"domain {env_b['ROS_DOMAIN_ID']} saw domain {env_a['ROS_DOMAIN_ID']}: {other.stdout}"
    )
    assert other.returncode == 1
