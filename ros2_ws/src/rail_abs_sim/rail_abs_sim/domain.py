"""One run per ROS domain: a lock per domain id, and a look for participants already there.

Two graphs in one domain hear each other, and each corrupts the other's run. A run therefore
claims its domain before any node starts: it takes an exclusive lock on the domain's lock file
(held until the run is over, released by the kernel if the runner dies), then looks for DDS
participants already in the domain (a graph not started by a runner, or the nodes of a killed
one still stopping). A requested domain that is locked or inhabited is refused; without a
request, the runner takes the first free one.

The look is at the domain's UDP ports. Every RTPS participant (Fast DDS, Jazzy's default, and
any other that uses participant indices) binds the well-known unicast ports of its domain, so
a domain none of whose ports is bound on this host has no participant here, and is free at
once. Where one is bound, the runner listens `PROBE_TIME` s for the nodes, to name them: a
participant that has been up for a while announces itself only every 3 s. A participant that
binds no well-known port (Cyclone DDS without a participant index) is not seen by the look; if
it publishes on a topic of the run, the plant and the recorder find it (nodes/foreign.py).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO

import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions

from rail_abs_sim.dds_shm import remove_dead_ports

DOMAIN_IDS = range(0, 102)  # what Fast DDS supports on one host (UDP port arithmetic)
AUTO_DOMAIN_IDS = range(1, 101)  # where the runner looks for a free one
LOCK_DIR = Path(tempfile.gettempdir()) / "rail-abs-domains"
PROBE_TIME = 3.5  # wall time to listen for the nodes in a domain whose ports are bound: Fast DDS
# participants announce themselves every 3 s, and a new one took 0.2 to 3.0 s to find an old one (s)
PROBE_NODE = "rail_abs_domain_probe"
# RTPS 2.x, 9.6.1.1: the ports of domain d are PB + DG d + offset, for offsets below DG
RTPS_PORT_BASE = 7400  # PB
RTPS_DOMAIN_GAIN = 250  # DG
UDP_TABLES = (Path("/proc/net/udp"), Path("/proc/net/udp6"))  # Linux: bound UDP sockets


class DomainError(RuntimeError):
    """The requested ROS domain is taken, or no free one is left."""


@contextlib.contextmanager
def claimed_domain(requested: int | None, probe_time: float = PROBE_TIME) -> Iterator[int]:
    """The domain id of a run, held for the block. requested: refused if taken (DomainError);
    None: the first free id of AUTO_DOMAIN_IDS, starting from one spread by pid."""
    if requested is not None and requested not in DOMAIN_IDS:
        msg = f"--domain-id = {requested} is outside [{DOMAIN_IDS[0]}, {DOMAIN_IDS[-1]}]"
        raise DomainError(msg)
    start = os.getpid() % len(AUTO_DOMAIN_IDS)
    order = [*AUTO_DOMAIN_IDS[start:], *AUTO_DOMAIN_IDS[:start]]
    for domain_id in [requested] if requested is not None else order:
        lock = _lock(domain_id)
        if lock is None:
            if requested is not None:
                raise DomainError(f"--domain-id = {requested}: {_holder(requested)}")
            continue
        with lock:
            occupant = domain_occupant(domain_id, probe_time if requested is not None else 0.0)
            if occupant is None:
                remove_dead_ports(domain_ports(domain_id))  # see rail_abs_sim.dds_shm
                yield domain_id
                return
            if requested is not None:
                msg = f"--domain-id = {requested}: {occupant}; stop them or choose another one"
                raise DomainError(msg)
    msg = f"no free ROS domain among {AUTO_DOMAIN_IDS[0]}-{AUTO_DOMAIN_IDS[-1]}"
    raise DomainError(msg)


def lock_path(domain_id: int) -> Path:
    return LOCK_DIR / f"domain-{domain_id}.lock"


def _lock(domain_id: int) -> IO[str] | None:
    """The domain's lock file, locked exclusively for this process, or None if another holds it."""
    LOCK_DIR.mkdir(mode=0o777, parents=True, exist_ok=True)
    path = lock_path(domain_id)
    handle = path.open("a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        return None
    handle.seek(0)
    handle.truncate()
    handle.write(f"{os.getpid()}\n")
    handle.flush()
    return handle


def _holder(domain_id: int) -> str:
    path = lock_path(domain_id)
    pid = path.read_text().strip() if path.exists() else "?"
    return f"another run holds it (process {pid or '?'}, lock {path}); choose another --domain-id"


def domain_occupant(domain_id: int, probe_time: float = PROBE_TIME) -> str | None:
    """What is in the domain on this host already, in words, or None when it is free.
    probe_time: how long to listen for the nodes' names where a port is bound (0: a bound port
    is enough). Where the kernel's port tables cannot be read, only the listen can tell."""
    ports = bound_domain_ports(domain_id)
    if ports == []:
        return None
    listen = PROBE_TIME if ports is None else probe_time
    nodes = domain_nodes(domain_id, listen) if listen > 0 else []
    if nodes:
        return f"the domain has ROS nodes already, {nodes}"
    if ports is None:
        return None
    return (
        f"the domain's UDP ports {ports} are bound: DDS participants without ROS nodes, or "
        "nodes still starting or stopping"
    )


def domain_ports(domain_id: int) -> range:
    """The UDP ports that RTPS gives the participants of a domain."""
    base = RTPS_PORT_BASE + RTPS_DOMAIN_GAIN * domain_id
    return range(base, base + RTPS_DOMAIN_GAIN)


def bound_domain_ports(domain_id: int) -> list[int] | None:
    """The domain's UDP ports bound on this host (any address), or None where the kernel's
    tables cannot be read (then only the listen can tell)."""
    tables = [table for table in UDP_TABLES if table.exists()]  # udp6: where IPv6 is on
    try:
        bound = {port for table in tables for port in _bound_ports(table)}
    except OSError:
        return None
    return sorted(bound.intersection(domain_ports(domain_id))) if tables else None


def _bound_ports(table: Path) -> list[int]:
    """The local ports of /proc/net/udp{,6}: the second field of each row is ADDRESS:PORT."""
    rows = table.read_text().splitlines()[1:]
    return [int(row.split()[1].rsplit(":", 1)[1], 16) for row in rows if row.strip()]


def domain_nodes(domain_id: int, listen: float = PROBE_TIME) -> list[str]:
    """The nodes found in a domain within listen s (localhost discovery), by name."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # as the run's nodes have it
    context = Context()
    rclpy.init(context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node(
            PROBE_NODE, context=context, enable_rosout=False, start_parameter_services=False
        )
        deadline = time.monotonic() + listen
        found: list[str] = []
        while not found and time.monotonic() < deadline:
            time.sleep(0.05)
            found = [
                f"{namespace.rstrip('/')}/{name}"
                for name, namespace in node.get_node_names_and_namespaces()
                if name != PROBE_NODE
            ]
        node.destroy_node()
        return sorted(found)
    finally:
        context.try_shutdown()
