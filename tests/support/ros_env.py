"""DDS isolation for tests: each graph gets its own ROS_DOMAIN_ID and localhost-only discovery."""

from __future__ import annotations

import fcntl
import itertools
import os
from pathlib import Path

from rail_abs_sim.domain import LOCK_DIR, bound_domain_ports, lock_path

REPO = Path(__file__).resolve().parents[2]
INSTALL = REPO / "ros2_ws" / "install"

# Fast DDS on localhost supports domain ids 0..101 (UDP port arithmetic). Each pytest-xdist
# worker hands out the ids of its own share of 1..100, skipping any that a runner has claimed
# (its lock) or where a participant is up (its ports), so that no two graphs meet.
_ids = itertools.count()


def _share() -> range:
    """This test process's ids: all of 1..100, or its worker's share of them (pytest-xdist)."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    index = int(worker.removeprefix("gw")) if worker.startswith("gw") else 0
    size = 100 // max(count, 1)
    return range(1 + index * size, 1 + (index + 1) * size)


def _taken(domain_id: int) -> bool:
    """Whether a runner holds the domain's lock, or a participant has bound its ports."""
    LOCK_DIR.mkdir(mode=0o777, parents=True, exist_ok=True)
    with lock_path(domain_id).open("a+") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(handle, fcntl.LOCK_UN)
    return bool(bound_domain_ports(domain_id))


def new_domain_id() -> int:
    """A domain id of this process's share not handed out just before, and free now."""
    share = _share()
    start = os.getpid() * 13
    for _ in range(len(share)):
        domain_id = share[(start + next(_ids)) % len(share)]
        if not _taken(domain_id):
            return domain_id
    raise RuntimeError(f"no free ROS domain among {share.start}-{share.stop - 1}")


def isolated_env(domain_id: int | None = None) -> dict[str, str]:
    """The current environment with a fresh ROS domain and localhost-only discovery."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(new_domain_id() if domain_id is None else domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def executable(package: str, name: str) -> Path:
    """Where colcon installs an ament_python console script (and `ros2 run` looks)."""
    return INSTALL / package / "lib" / package / name
