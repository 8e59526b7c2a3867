"""Scheduling of a node's process, for the nodes and the runner (no rclpy here)."""

from __future__ import annotations

import os
import threading
from contextlib import suppress
from pathlib import Path

from rail_abs_controller.errors import SchedulingError


def use_fifo_scheduling(priority: int, name: str = "parameter sched_priority") -> None:
    """Put every thread of this process on SCHED_FIFO at priority; threads it starts later
    inherit the policy. Where the system refuses, raise SchedulingError naming `name`.

    In lock-step the cycle waits on the plant and the controller in turn; at a real-time
    priority neither waits for a core behind the recorder (bench/bench_graph.py)."""
    try:
        _set_policy(os.SCHED_FIFO, priority)
    except (AttributeError, OSError) as exc:  # AttributeError: no sched_setscheduler (not Linux)
        msg = (
            f"{name} = {priority}: SCHED_FIFO refused here ({exc}); it needs Linux and "
            f"CAP_SYS_NICE or an rtprio limit of at least {priority} (ulimit -r); 0 keeps the "
            "default scheduler"
        )
        raise SchedulingError(msg) from exc


def idle_other_threads() -> list[str]:
    """Put every thread of this process but the calling one on SCHED_IDLE, and return their
    names: they then run on CPU time that other processes leave, and never preempt them.
    Threads started later inherit the caller's policy, not this one.

    The recorder does this to its DDS threads: each message of a lock-step step reaches it,
    and its receiving threads otherwise take a core that the plant or the controller waits for
    (docs/benchmarks.md). SCHED_IDLE needs no privilege; where it is refused (not Linux),
    SchedulingError."""
    try:
        return _set_policy(os.SCHED_IDLE, 0, but=threading.get_native_id())
    except (AttributeError, OSError) as exc:
        msg = f"SCHED_IDLE refused here ({exc}); it needs Linux"
        raise SchedulingError(msg) from exc


def _set_policy(policy: int, priority: int, but: int | None = None) -> list[str]:
    """Put every thread of this process (but the one of native id `but`) on policy at priority;
    the names of those set. A thread that ends meanwhile is left out."""
    names = []
    for tid in map(int, os.listdir("/proc/self/task")):
        if tid == but:
            continue
        with suppress(ProcessLookupError, FileNotFoundError):
            os.sched_setscheduler(tid, policy, os.sched_param(priority))
            names.append(Path(f"/proc/self/task/{tid}/comm").read_text().strip())
    return names


def cpus_text() -> str:
    """The CPUs this process may run on (sched_getaffinity), as `taskset --cpu-list` takes
    them: "0", "0,1"."""
    return ",".join(str(cpu) for cpu in sorted(os.sched_getaffinity(0)))
