"""The claim of a ROS domain at its UDP ports (rail_abs_sim.domain), without DDS: a socket bound
on one of a domain's RTPS ports makes the domain taken, and a free domain is free at once."""

from __future__ import annotations

import contextlib
import fcntl
import os
import socket
import subprocess
import sys
from collections.abc import Iterator

import pytest

from rail_abs_sim import domain
from rail_abs_sim.dds_shm import SHM_DIR, remove_dead_ports
from rail_abs_sim.domain import (
    AUTO_DOMAIN_IDS,
    DomainError,
    bound_domain_ports,
    claimed_domain,
    domain_occupant,
    domain_ports,
)

UNICAST_DISCOVERY = 10  # RTPS d1: a participant's metatraffic unicast port, participant 0
KILLED_NODE = """
import rclpy
rclpy.init(domain_id={domain_id})
node = rclpy.create_node("killed")
publisher = node.create_publisher(__import__("std_msgs.msg").msg.Empty, "chatter", 10)
print("up", flush=True)
import time; time.sleep(300)
"""


@contextlib.contextmanager
def bound_udp(port: int, family: socket.AddressFamily = socket.AF_INET) -> Iterator[None]:
    address = "127.0.0.1" if family == socket.AF_INET else "::1"
    with socket.socket(family, socket.SOCK_DGRAM) as sock:
        sock.bind((address, port))
        yield


def test_the_ports_of_a_domain_are_the_rtps_well_known_ones():
    assert domain_ports(0) == range(7400, 7650)
    assert domain_ports(33).start == 7400 + 250 * 33
    assert domain_ports(32).stop == domain_ports(33).start


@pytest.mark.parametrize("family", [socket.AF_INET, socket.AF_INET6], ids=["ipv4", "ipv6"])
def test_a_bound_port_of_the_domain_is_seen_and_no_other(family):
    if family == socket.AF_INET6 and not socket.has_ipv6:
        pytest.skip("no IPv6 on this host")
    port = domain_ports(37).start + UNICAST_DISCOVERY
    assert port not in (bound_domain_ports(37) or [])
    with bound_udp(port, family):
        assert bound_domain_ports(37) == [port]
        assert port not in (bound_domain_ports(36) or [])
        assert port not in (bound_domain_ports(38) or [])


def test_a_domain_with_a_bound_port_is_named_taken_and_a_free_one_is_free():
    port = domain_ports(39).start + UNICAST_DISCOVERY
    assert domain_occupant(39, probe_time=0.0) is None
    with bound_udp(port):
        occupant = domain_occupant(39, probe_time=0.0)
    assert occupant is not None
    assert f"UDP ports [{port}] are bound" in occupant


def test_a_requested_domain_with_a_bound_port_is_refused_naming_it():
    port = domain_ports(41).start + UNICAST_DISCOVERY + 2  # participant 1
    refused = pytest.raises(DomainError, match=rf"--domain-id = 41: .*\[{port}\]")
    with bound_udp(port), refused, claimed_domain(41, probe_time=0.0):
        pytest.fail("the domain was claimed")


def test_without_a_request_a_domain_with_a_bound_port_is_passed_over():
    ids = list(AUTO_DOMAIN_IDS)
    first = ids[os.getpid() % len(ids)]  # where claimed_domain starts looking
    port = domain_ports(first).start + UNICAST_DISCOVERY
    with bound_udp(port), claimed_domain(None) as taken:
        assert taken != first
        assert bound_domain_ports(taken) == []


def test_where_the_port_tables_cannot_be_read_only_the_listen_tells(monkeypatch, tmp_path):
    monkeypatch.setattr(domain, "UDP_TABLES", (tmp_path / "udp", tmp_path / "udp6"))
    assert bound_domain_ports(43) is None


def test_the_port_files_of_a_killed_participant_go_when_its_domain_is_claimed():
    """A Fast DDS participant killed by SIGKILL leaves its shared-memory port in /dev/shm; a
    node that later opened it lost samples (rail_abs_sim.dds_shm). The claim removes it."""
    domain_id = 45
    node = subprocess.Popen(
        [sys.executable, "-c", KILLED_NODE.format(domain_id=domain_id)],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert node.stdout is not None and node.stdout.readline().strip() == "up"
    node.kill()
    node.wait()
    left = dead_port_files(domain_id)
    assert left, "the killed participant left no port file to remove"
    with claimed_domain(domain_id, probe_time=0.0):
        assert dead_port_files(domain_id) == []


def test_only_the_dead_ports_of_the_domain_are_removed(tmp_path):
    ports = domain_ports(47)
    dead, alive, other = ports.start + 11, ports.start + 13, ports.stop + 11
    for port in (dead, alive, other):
        for name in (f"fastrtps_port{port}", f"sem.fastrtps_port{port}_mutex"):
            (tmp_path / name).write_bytes(b"")
    (tmp_path / f"fastrtps_port{alive}_el").write_bytes(b"")
    with (tmp_path / f"fastrtps_port{alive}_el").open("ab") as held:
        fcntl.flock(held, fcntl.LOCK_SH)  # another open description: as a live owner's
        removed = remove_dead_ports(ports, tmp_path)
    assert sorted(removed) == [f"fastrtps_port{dead}", f"sem.fastrtps_port{dead}_mutex"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [
            f"fastrtps_port{alive}",
            f"fastrtps_port{alive}_el",
            f"sem.fastrtps_port{alive}_mutex",
            f"fastrtps_port{other}",
            f"sem.fastrtps_port{other}_mutex",
        ]
    )


def dead_port_files(domain_id: int) -> list[str]:
    ports = domain_ports(domain_id)
    return [
        path.name
        for path in SHM_DIR.glob("fastrtps_port*")
        if path.name[len("fastrtps_port") :].isdigit()
        and int(path.name[len("fastrtps_port") :]) in ports
    ]
