"""What a run did not do as its controller meant: every fault and fallback, from the bag.

The controller host reports the answers its plugin did not give (`AbsStatus.fault`), and the
plant's supervision the commands it refused, the steps run on a stale command, and the axles
handed back to the demand by the vent timer (`BrakeStatus`, `ControlTiming`). A run with any of
them stopped on the driver's brake at least in part: `run_scenario` names each, with where it
began, and exits EXIT_FALLBACK unless the user allows it (`--allow-fallback`).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from rail_abs_sim.bag import BagData
from rail_abs_sim.supervision import COMMAND_REJECTED, STALE_COMMAND, VENT_TIMEOUT

ABS_STATUS = "/rail/abs/status"
BRAKE_STATUS = "/rail/brake/status"
TIMING = "/rail/sim/timing"
SIM_STATUS = "/rail/sim/status"
FAULT_NAMES = {1: "plugin step raised", 2: "plugin overran its step_timeout", 3: "plugin off"}


@dataclass(frozen=True)
class Fallback:
    """One kind of fault or fallback in a run."""

    what: str  # what happened, e.g. "commands refused"
    count: int  # how many steps or commands (-)
    first_t: float  # simulated time of the first (s)
    detail: str  # the first one's explanation

    def line(self) -> str:
        return f"{self.what}: {self.count} from t = {self.first_t:.3f} s ({self.detail})"


def fallbacks(bag: BagData) -> tuple[Fallback, ...]:
    """Every fault and fallback the bag records, in the order of their first occurrence."""
    found = [*controller_faults(bag), *supervision_fallbacks(bag), *unanswered(bag)]
    return tuple(sorted(found, key=lambda f: f.first_t))


def controller_faults(bag: BagData) -> list[Fallback]:
    """The host's faults, one entry per kind: answers the plugin did not give."""
    if ABS_STATUS not in bag or "fault" not in bag[ABS_STATUS].fields:
        return []
    status = bag[ABS_STATUS]
    fault = np.asarray(status["fault"], dtype=int)
    found = []
    for kind in np.unique(fault[fault != 0]):
        rows = np.flatnonzero(fault == kind)
        detail = str(status["fault_detail"][rows[0]])
        name = FAULT_NAMES.get(int(kind), f"controller fault {kind}")
        what = f"controller fault, {name}, demand passed through"
        found.append(Fallback(what, len(rows), float(status.t[rows[0]]), detail))
    return found


def supervision_fallbacks(bag: BagData) -> list[Fallback]:
    """The plant's supervision events that put valves back on the demand, one per kind."""
    if BRAKE_STATUS not in bag:
        return []
    brake = bag[BRAKE_STATUS]
    counters = {
        COMMAND_REJECTED: ("commands refused, valves at the demand", "commands_rejected"),
        STALE_COMMAND: ("steps on a stale command, valves at the demand", "commands_stale"),
        VENT_TIMEOUT: ("vent timeouts, axle back on the demand", ""),
    }
    first: dict[int, tuple[float, str]] = {}
    vent_timeouts = 0
    # a BrakeStatus stamped t_k holds the valves of the period ending at t_k, and the events
    # raised when they were set: at the state before, t_(k-1)
    set_at = np.concatenate([brake.t[:1], brake.t[:-1]])
    for t, events in zip(set_at, brake["events"], strict=True):
        for event in events:
            kind = int(event["kind"])
            vent_timeouts += kind == VENT_TIMEOUT
            if kind in counters and kind not in first:
                first[kind] = (float(t), str(event["detail"]))
    found = []
    for kind, (t, detail) in first.items():
        what, counter = counters[kind]
        count = int(brake[counter][-1]) if counter else vent_timeouts
        found.append(Fallback(what, count, t, detail))
    return found


def unanswered(bag: BagData) -> list[Fallback]:
    """Lock-step states the controller never answered (ControlTiming.deadline_miss)."""
    if TIMING not in bag or ABS_STATUS not in bag or not lockstep(bag):
        return []  # without a controller no state waits for an answer; real time never waits
    timing = bag[TIMING]
    missed = np.flatnonzero(np.asarray(timing["deadline_miss"], dtype=bool))
    if missed.size == 0:
        return []
    step = int(timing["step"][missed[0]])
    detail = f"first at step {step}: the plant went on without the controller's answer"
    return [
        Fallback(
            "states the controller did not answer", len(missed), float(timing.t[missed[0]]), detail
        )
    ]


def lockstep(bag: BagData) -> bool:
    """Whether the plant ran lock-step: its first SimStatus's detail names the mode."""
    return (
        SIM_STATUS in bag
        and bool(len(bag[SIM_STATUS]))
        and bag[SIM_STATUS]["detail"][0] == "lockstep"
    )


def add_to_summary(run_dir: Path, found: tuple[Fallback, ...]) -> None:
    """Name the faults and fallbacks in the run folder's summary.md and summary.json."""
    lines = ["", "## Faults and fallbacks", ""]
    lines += [f"- {f.line()}" for f in found] or [
        "- none: the controller had the valves throughout"
    ]
    with (run_dir / "summary.md").open("a") as summary:
        summary.write("\n".join(lines) + "\n")
    path = run_dir / "summary.json"
    data = json.loads(path.read_text())
    data["fallbacks"] = [asdict(f) for f in found]
    path.write_text(json.dumps(data, indent=2) + "\n")
