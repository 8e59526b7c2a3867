"""The Fast DDS shared-memory files that killed nodes leave behind, removed before a run.

Fast DDS (Jazzy's default RMW) gives each participant on a host a shared-memory port, the file
`/dev/shm/fastrtps_port<N>` with the mutex `sem.fastrtps_port<N>_mutex`, numbered like its
UDP port; the data travel in segments `fastrtps_<16 hex>`. A participant that is killed
(SIGKILL, a crash) leaves its files. A new participant that gets the same port number then
opens the dead one's port, and the samples some peers send to it are lost: a run whose
controller commands never reached the plant, although the recorder had them all, was traced to
such a port.

Before its nodes join a domain, the runner therefore removes the port files of that domain:
it holds the domain's lock and has found none of the domain's UDP ports bound, so no live
participant of the domain has a port here. A port whose lock file (`_el`, `_sl`) is held is
alive all the same and stays (the rule of eProsima's `fastdds shm clean`). Dead segments are
left: they cost only space, and one being created in another domain cannot be told from one
whose owner is dead.
"""

from __future__ import annotations

import contextlib
import fcntl
import re
from pathlib import Path

SHM_DIR = Path("/dev/shm")  # Linux: where boost.interprocess keeps Fast DDS's files
PORT_FILE = re.compile(r"^fastrtps_port(\d{1,5})$")
LOCK_SUFFIXES = ("_el", "_sl")


def remove_dead_ports(ports: range, shm_dir: Path = SHM_DIR) -> list[str]:
    """Remove the files of the Fast DDS ports numbered in ports whose lock files are not held;
    the names removed."""
    removed = []
    for path in _listing(shm_dir):
        match = PORT_FILE.match(path.name)
        if match is None or int(match.group(1)) not in ports or _alive(path):
            continue
        for name in (path.name, f"sem.{path.name}_mutex", *(path.name + s for s in LOCK_SUFFIXES)):
            if _remove(shm_dir / name):
                removed.append(name)
    return removed


def _listing(shm_dir: Path) -> list[Path]:
    try:
        return sorted(shm_dir.iterdir())
    except OSError:  # no such directory: nothing to remove
        return []


def _alive(port: Path) -> bool:
    """A port with a lock file that a process holds."""
    return any(_locked(port.with_name(port.name + s)) for s in LOCK_SUFFIXES)


def _locked(path: Path) -> bool:
    """Whether another process holds a lock on path (a file that is missing is not locked)."""
    if not path.exists():
        return False
    try:
        with path.open("ab") as handle:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except FileNotFoundError:
        return False
    except OSError:
        return True
    return False


def _remove(path: Path) -> bool:
    """Unlink path; False where it is missing or not ours to remove (another user's)."""
    with contextlib.suppress(OSError):
        path.unlink()
        return True
    return False
