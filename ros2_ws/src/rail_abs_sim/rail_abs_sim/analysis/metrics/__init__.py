"""Metrics of a braking run, computed from a bag. No rclpy, no matplotlib.

Every metric is a Metric with a value, a unit and a one-line definition; docs/analysis.md gives
the full definitions. A metric that needs a topic the bag lacks has value None and a reason; the
others are still computed.

Time base: the messages' header stamps (simulated time, s), else the bag timestamps.
Braking window: from brake onset (first BrakeDemand.demand > 0) to the stop (V falls to
v_stop), or to the end of the run if the vehicle does not stop. Without /rail/brake/demand the
window is the whole run, and the report says so.
Slip of an axle: the larger of its left and right resultant creepage (TruthState).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ...bag.reader import BagData
from ..errors import MissingInputError
from ..sim_status import messages_lost
from .context import Context, axle_slip, demand_in_force, stamps
from .equipment import (
    brake_metrics,
    control_metrics,
    run_metrics,
    sensor_metrics,
    supervision_metrics,
)
from .motion import (
    adhesion_metrics,
    axle_available_adhesion,
    lateral_metrics,
    lock_metrics,
    reported_threshold,
    slip_metrics,
    stopping_metrics,
)
from .records import (
    ABS,
    BRAKE,
    COMMAND,
    DEMAND,
    GRAVITY,
    SENSORS,
    SIM,
    TIMING,
    TRUTH,
    LockEvent,
    Metric,
    MetricParams,
    MetricsReport,
    SupervisionRecord,
    Window,
)

__all__ = [
    "ABS",
    "BRAKE",
    "COMMAND",
    "DEMAND",
    "GRAVITY",
    "SENSORS",
    "SIM",
    "TIMING",
    "TRUTH",
    "LockEvent",
    "Metric",
    "MetricParams",
    "MetricsReport",
    "MissingInputError",
    "SupervisionRecord",
    "Window",
    "axle_available_adhesion",
    "axle_slip",
    "compute_metrics",
    "demand_in_force",
    "messages_lost",
    "metric_names",
    "reported_threshold",
    "stamps",
]


def compute_metrics(bag: BagData, params: MetricParams | None = None) -> MetricsReport:
    """Compute every metric of the bag. MissingInputError topics give None values with a reason."""
    params = params or MetricParams()
    context = Context(bag, params)
    metrics: list[Metric] = []
    for group in METRIC_GROUPS:
        metrics.extend(group(context))
    return MetricsReport(
        bag=str(bag.path),
        partial=bag.partial,
        window=context.window_or_none(),
        metrics=tuple(metrics),
        lock_events=context.lock_events_or_empty(),
        supervision_events=context.supervision_or_empty(),
        params=params,
    )


def metric_names(axles: int) -> tuple[str, ...]:
    """The name of every metric that compute_metrics gives a run of a vehicle of axles axles."""
    context = Context(BagData(path=Path(), series={}), MetricParams(), axles=axles)
    return tuple(m.name for group in METRIC_GROUPS for m in group(context))


METRIC_GROUPS: tuple[Callable[[Context], list[Metric]], ...] = (
    stopping_metrics,
    adhesion_metrics,
    slip_metrics,
    lock_metrics,
    lateral_metrics,
    sensor_metrics,
    brake_metrics,
    supervision_metrics,
    control_metrics,
    run_metrics,
)
