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
        param = os.sched_param(priority)
        for tid in os.listdir("/proc/self/task"):
            with suppress(ProcessLookupError):  # a thread that has ended meanwhile
                os.sched_setscheduler(int(tid), os.SCHED_FIFO, param)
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
    own = threading.get_native_id()
    names = []
    try:
        for tid in map(int, os.listdir("/proc/self/task")):
            if tid == own:
                continue
            with suppress(ProcessLookupError, FileNotFoundError):  # a thread that has ended
                os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
                names.append(Path(f"/proc/self/task/{tid}/comm").read_text().strip())
    except (AttributeError, OSError) as exc:
        msg = f"SCHED_IDLE refused here ({exc}); it needs Linux"
        raise SchedulingError(msg) from exc
    return names


def cpus_text() -> str:
    """The CPUs this process may run on (sched_getaffinity), as `taskset --cpu-list` takes
    them: "0", "0,1"."""
    return ",".join(str(cpu) for cpu in sorted(os.sched_getaffinity(0)))
