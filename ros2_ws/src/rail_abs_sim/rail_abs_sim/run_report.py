"""The run folder's report: the summary table, summary.json and the plots."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from rail_abs_sim.analysis.cli import format_value
from rail_abs_sim.analysis.metrics import (
    TRUTH,
    MetricParams,
    MetricsReport,
    compute_metrics,
    reported_threshold,
    stamps,
)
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
SUMMARY_METRICS = (
    "stopping_distance",
    "stopping_time",
    "max_slip",
    "wheel_lock_events",
    "supervision_events",
    "messages_lost",
    "end_reason",
)


def write_run_report(
    run_dir: Path, scenario: Scenario, bag: BagData | None = None
) -> tuple[str, list[str]]:
    """Read run_dir/bag (unless given); write summary.md, summary.json, speed_slip.png (the
    Figure-6-style plot: train and wheel speed, slip and the controller's own threshold, if it
    reports one, against time), brake.png and adhesion.png; return the table, and the faults that
    the run ended before (not_reached)."""

    bag = read_bag(run_dir / "bag") if bag is None else bag
    threshold = reported_threshold(bag)  # the controller's own; None: it has none
    params = MetricParams() if threshold is None else MetricParams(slip_threshold=threshold)
    report = compute_metrics(bag, params)
    missed = not_reached(scenario, bag)
    table = summary_table(report, scenario.name, missed)
    (run_dir / "summary.md").write_text(table + "\n")
    record = {**report.to_dict(), "not_reached": missed}
    (run_dir / "summary.json").write_text(json.dumps(record, indent=2) + "\n")
    plot_runs([bag], [scenario.name], run_dir, thresholds=[threshold], prefix="")
    return table, missed


def not_reached(scenario: Scenario, bag: BagData) -> list[str]:
    """The sensor faults and the unit failure of the scenario that the run ended before (the
    train at rest first, say), each in words; [] where the bag has no truth state."""
    if TRUTH not in bag or not len(bag[TRUTH]):
        return []
    t_end, s_end = float(stamps(bag[TRUTH])[-1]), float(bag[TRUTH]["s"][-1])
    missed = []
    for i, fault in enumerate(scenario.sensors.faults):
        end, unit = (t_end, "s") if fault.trigger == "time" else (s_end, "m")
        if fault.start > end:
            missed.append(
                f"sensors.faults[{i}] ({fault.kind}, axle {fault.axle}, from {fault.trigger} "
                f"{fault.start:g} {unit}): the run ended at {fault.trigger} {end:.1f} {unit}"
            )
    failure = scenario.controller_failure_time
    if failure is not None and failure > t_end:
        missed.append(f"controller_failure (time {failure:g} s): the run ended at {t_end:.1f} s")
    return missed


def summary_table(report: MetricsReport, name: str, missed: Sequence[str] = ()) -> str:
    """A Markdown table of the headline metrics; missed: faults the run never reached."""
    lines = [f"## Run summary: {name}", "", "| metric | value | unit |", "|---|---|---|"]
    for metric_name in SUMMARY_METRICS:
        metric = report[metric_name]
        note = f" ({metric.reason})" if metric.reason else ""
        value = format_value(metric.value)
        if metric_name == "end_reason" and metric.value in END_REASONS:
            value = END_REASONS[int(metric.value)]
        lines.append(f"| {metric.name} | {value}{note} | {metric.unit} |")
    lines += [f"| not reached | {text} | |" for text in missed]
    return "\n".join(lines)
