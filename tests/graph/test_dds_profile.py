"""The project's Fast DDS profile: what it sets, that the runner hands it to the nodes, and that
Fast DDS loads it without complaint."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from rail_abs_sim.graph import DDS_PROFILE_ENV, dds_profile, isolated_env
from support.ros_env import isolated_env as fresh_domain_env

pytestmark = pytest.mark.graph

NS = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def duration_s(element: ET.Element) -> float:
    return (
        int(element.findtext("p:sec", namespaces=NS))
        + int(element.findtext("p:nanosec", namespaces=NS)) * 1e-9
    )


def test_the_profile_sets_the_default_writers_times():
    root = ET.parse(dds_profile()).getroot()
    writers = root.findall("p:data_writer", NS)
    assert [w.get("is_default_profile") for w in writers] == ["true"]
    times = writers[0].find("p:times", NS)
    assert duration_s(times.find("p:nackSupressionDuration", NS)) == pytest.approx(0.01)
    assert duration_s(times.find("p:heartbeatPeriod", NS)) == pytest.approx(0.1)
    assert writers[0].find("p:qos", NS) is None, "ROS QoS stays the nodes' own"


def test_the_profile_announces_participants_often_enough_for_a_staggered_start():
    """Nodes started one by one (docs/controllers.md) found each other up to 3 s late with the
    default announcement period, beyond the plant's 2 s wait for the first command."""
    root = ET.parse(dds_profile()).getroot()
    participants = root.findall("p:participant", NS)
    assert [p.get("is_default_profile") for p in participants] == ["true"]
    discovery = participants[0].find("p:rtps/p:builtin/p:discovery_config", NS)
    assert duration_s(discovery.find("p:leaseAnnouncement", NS)) == pytest.approx(0.5)
    initial = discovery.find("p:initialAnnouncements", NS)
    assert int(initial.findtext("p:count", namespaces=NS)) == 20
    assert duration_s(initial.find("p:period", NS)) == pytest.approx(0.1)


def test_the_runner_hands_the_profile_to_the_nodes_unless_one_is_set(monkeypatch):
    monkeypatch.delenv(DDS_PROFILE_ENV, raising=False)
    assert isolated_env(5)[DDS_PROFILE_ENV] == dds_profile()
    assert Path(dds_profile()).is_file()
    monkeypatch.setenv(DDS_PROFILE_ENV, "/somewhere/own.xml")
    assert isolated_env(5)[DDS_PROFILE_ENV] == "/somewhere/own.xml"


def test_fast_dds_loads_the_profile_without_errors(tmp_path):
    code = "import rclpy; rclpy.init(); n = rclpy.create_node('p'); n.create_publisher("
    code += "__import__('std_msgs.msg').msg.Float64, 't', 10); print('up'); rclpy.shutdown()"
    broken = tmp_path / "broken.xml"
    broken.write_text("<profiles><data_writer")
    runs = {}
    for name, profile in (("ours", dds_profile()), ("broken", str(broken))):
        env = {**fresh_domain_env(), DDS_PROFILE_ENV: profile}
        runs[name] = subprocess.run(
            [sys.executable, "-c", code],
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
    assert runs["ours"].returncode == 0 and "up" in runs["ours"].stdout
    assert "XMLPARSER" not in runs["ours"].stdout + runs["ours"].stderr
    assert "XMLPARSER" in runs["broken"].stdout + runs["broken"].stderr, "errors would show"
