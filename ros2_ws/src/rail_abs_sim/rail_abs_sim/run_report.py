"""The run folder's report: the summary table, summary.json and the plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from rail_abs_sim.analysis.cli import format_value
from rail_abs_sim.analysis.metrics import MetricParams, MetricsReport, compute_metrics
from rail_abs_sim.analysis.plots import plot_runs
from rail_abs_sim.bag import BagData, read_bag
from rail_abs_sim.model.scenario import Scenario

END_REASONS = {  # SimStatus.END_*
    0: "none",
    1: "stopped",
    2: "time limit",
    3: "fault",
    4: "distance",
    5: "interrupted",
}
ABS_STATUS = "/rail/abs/status"
DEFAULT_THRESHOLD = 0.18  # the paper's bang-bang threshold (-)
SUMMARY_METRICS = (
    "stopping_distance",
    "stopping_time",
    "max_slip",
    "wheel_lock_events",
    "supervision_events",
    "messages_lost",
    "end_reason",
)


def write_run_report(run_dir: Path, scenario: Scenario, bag: BagData | None = None) -> str:
    """Read run_dir/bag (unless given); write summary.md, summary.json, speed_slip.png (the
    Figure-6-style plot: train and wheel speed, slip and threshold against time) and
    brake.png; return the table."""

    bag = read_bag(run_dir / "bag") if bag is None else bag
    threshold = controller_threshold(bag)
    report = compute_metrics(bag, MetricParams(slip_threshold=threshold))
    table = summary_table(report, scenario.name)
    (run_dir / "summary.md").write_text(table + "\n")
    (run_dir / "summary.json").write_text(json.dumps(report.to_dict(), indent=2) + "\n")
    plot_runs([bag], [scenario.name], run_dir, threshold=threshold, prefix="")
    return table


def controller_threshold(bag: BagData, default: float = DEFAULT_THRESHOLD) -> float:
    """The slip threshold the controller reported in rail/abs/status (its own, whatever the
    plugin), or the paper's 0.18 where there is none (ABS off)."""
    if ABS_STATUS not in bag:
        return default
    values = np.asarray(bag[ABS_STATUS]["threshold"], dtype=float)
    finite = values[np.isfinite(values)]
    return float(finite[-1]) if finite.size else default


def summary_table(report: MetricsReport, name: str) -> str:
    """A Markdown table of the headline metrics."""
    lines = [f"## Run summary: {name}", "", "| metric | value | unit |", "|---|---|---|"]
    for metric_name in SUMMARY_METRICS:
        metric = report[metric_name]
        note = f" ({metric.reason})" if metric.reason else ""
        value = format_value(metric.value)
        if metric_name == "end_reason" and metric.value in END_REASONS:
            value = END_REASONS[int(metric.value)]
        lines.append(f"| {metric.name} | {value}{note} | {metric.unit} |")
    return "\n".join(lines)
