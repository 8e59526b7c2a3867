"""Offline analysis of rail-abs bags: metrics, reports, comparisons, test helpers. No rclpy."""

from .metrics import (
    LockEvent,
    Metric,
    MetricParams,
    MetricsReport,
    SupervisionRecord,
    compute_metrics,
)

__all__ = [
    "LockEvent",
    "Metric",
    "MetricParams",
    "MetricsReport",
    "SupervisionRecord",
    "compute_metrics",
]
