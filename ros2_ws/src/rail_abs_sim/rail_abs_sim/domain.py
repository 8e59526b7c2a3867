"""One run per ROS domain: a lock per domain id, and a look for participants already there.

Two graphs in one domain hear each other, and each corrupts the other's run. A run therefore
claims its domain before any node starts: it takes an exclusive lock on the domain's lock file
(held until the run is over, released by the kernel if the runner dies), then listens for
`PROBE_TIME` s for nodes already in the domain (a graph not started by a runner, or the nodes of
a killed one still stopping). A requested domain that is locked or inhabited is refused; without
a request, the runner takes the first free one.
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

DOMAIN_IDS = range(0, 102)  # what Fast DDS supports on one host (UDP port arithmetic)
AUTO_DOMAIN_IDS = range(1, 101)  # where the runner looks for a free one
LOCK_DIR = Path(tempfile.gettempdir()) / "rail-abs-domains"
PROBE_TIME = 3.5  # wall time to listen for nodes already in a domain: Fast DDS participants
# announce themselves every 3 s, and a new one took from 0.06 to 2.5 s to find an old one (s)
PROBE_NODE = "rail_abs_domain_probe"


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
            nodes = domain_nodes(domain_id, probe_time)
            if not nodes:
                yield domain_id
                return
            if requested is not None:
                msg = (
                    f"--domain-id = {requested}: the domain has ROS nodes already, {nodes}; "
                    "stop them or choose another --domain-id"
                )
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
