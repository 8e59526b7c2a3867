"""DDS isolation for tests: each graph gets its own ROS_DOMAIN_ID and localhost-only discovery."""

from __future__ import annotations

import itertools
import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
INSTALL = REPO / "ros2_ws" / "install"

# Fast DDS on localhost supports domain ids 0..101 (UDP port arithmetic). Spread the ids of
# concurrent pytest sessions by pid and hand out distinct ones within a session.
_ids = itertools.count()


def new_domain_id() -> int:
    """A domain id not used before by this session (wraps after 100 graphs)."""
    return 1 + (os.getpid() * 13 + next(_ids)) % 100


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
