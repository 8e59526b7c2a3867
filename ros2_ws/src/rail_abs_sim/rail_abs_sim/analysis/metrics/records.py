"""The records of the metrics: the topics they read, their parameters, a metric, the events
behind the event metrics and the report of one bag."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from ...model.params import VALVE_TYPES
from ...supervision import SupervisionParams
from .. import sim_status

TRUTH = "/rail/truth/state"
DEMAND = "/rail/brake/demand"
COMMAND = "/rail/brake/command"
BRAKE = "/rail/brake/status"
ABS = "/rail/abs/status"
TIMING = "/rail/sim/timing"
SENSORS = "/rail/sensors/axle_speed"
SIM = sim_status.SIM
GRAVITY = 9.80665  # m/s^2
ATMOSPHERE = 101_325.0  # Pa
VALVE_DUMP_HOLD = VALVE_TYPES.index("dump_hold")  # BrakeStatus.VALVE_DUMP_HOLD
EVENT_KINDS = {
    1: "stale_command",
    2: "vent_timeout",
    3: "command_rejected",
    4: "command_clamped",
    5: "released",
}


@dataclass(frozen=True)
class MetricParams:
    """Parameters of the metrics. Units: SI."""

    slip_threshold: float = 0.18  # slip above which time is counted (-)
    v_min: float = 0.5  # speed above which locks and slip count (m/s)
    omega_lock: float = 0.1  # |omega| at or below which a wheel counts as locked (rad/s)
    v_stop: float = 0.01  # speed at which the vehicle counts as stopped (m/s)
    flange_clearance: float = 0.0075  # lateral play before flange contact (m)
    cylinder_volume: float = 0.003  # brake-cylinder volume per axle for the air proxy (m^3)
    vent_fraction: float = SupervisionParams().vent_fraction  # an axle vents below this x demand
    ripple_window: float = 1.0  # moving-average window the slip ripple is measured against (s)
    deadline: float | None = None  # command deadline (s); None: the control period
    mass: float | None = None  # vehicle mass (kg); None: sum of normal forces / g


@dataclass(frozen=True)
class Metric:
    """One metric. value None means not computable, and reason says why."""

    name: str
    value: float | int | None
    unit: str
    definition: str
    reason: str | None = None


@dataclass(frozen=True)
class LockEvent:
    """A wheel-lock event: axle locked (|omega| <= omega_lock) while V > v_min."""

    axle: int
    start: float  # s
    end: float  # s, start + duration
    duration: float  # s


@dataclass(frozen=True)
class SupervisionRecord:
    """One BrakeStatus supervision event."""

    time: float  # s
    kind: int
    kind_name: str
    axle: int
    value: float
    detail: str


@dataclass(frozen=True)
class Window:
    """The analysis window [start, end] in s and what defines it."""

    start: float
    end: float
    source: str


@dataclass(frozen=True)
class MetricsReport:
    """All metrics of one bag, with the events behind the event metrics."""

    bag: str
    partial: bool
    window: Window | None
    metrics: tuple[Metric, ...]
    lock_events: tuple[LockEvent, ...] = ()
    supervision_events: tuple[SupervisionRecord, ...] = ()
    params: MetricParams = field(default_factory=MetricParams)

    def __getitem__(self, name: str) -> Metric:
        for metric in self.metrics:
            if metric.name == name:
                return metric
        raise KeyError(f"no metric {name!r}")

    def value(self, name: str) -> float | int | None:
        return self[name].value

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {
            "bag": self.bag,
            "partial": self.partial,
            "window": asdict(self.window) if self.window else None,
            "params": asdict(self.params),
            "metrics": {m.name: asdict(m) for m in self.metrics},
            "lock_events": [asdict(e) for e in self.lock_events],
            "supervision_events": [asdict(e) for e in self.supervision_events],
        }
