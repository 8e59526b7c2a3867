"""Command line: ``report BAG`` and ``compare BAG_A BAG_B [...]``.

Exit codes: 0 success; 2 bad input (unreadable bag, bad argument), with a one-line message on
stderr and never a traceback; 3 an unexpected internal error, also without a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TextIO

from ..bag.errors import BagError
from ..bag.reader import BagData, Progress, read_bag
from .metrics import Metric, MetricParams, MetricsReport, compute_metrics, reported_threshold

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3


def _common_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out", type=Path, default=None, help="output folder (default: beside the first bag)"
    )
    parser.add_argument(
        "--threshold",
        type=float,
        default=None,
        help="slip threshold (-) for the metrics and the plots' line; default: the metrics "
        f"count slip above {MetricParams().slip_threshold}, and each plot draws the threshold "
        "its controller reported, if any",
    )
    parser.add_argument(
        "--v-min", type=float, default=0.5, help="speed above which slip and locks count (m/s)"
    )
    parser.add_argument(
        "--flange-clearance", type=float, default=0.0075, help="flange clearance (m)"
    )
    parser.add_argument(
        "--mass", type=float, default=None, help="vehicle mass (kg); default sum(N)/g"
    )
    parser.add_argument(
        "--deadline",
        type=float,
        default=None,
        help="command deadline (s); default the control period",
    )
    parser.add_argument(
        "--partial", action="store_true", help="read the complete chunks of a truncated bag"
    )
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")


def _params(args: argparse.Namespace) -> MetricParams:
    return MetricParams(
        slip_threshold=MetricParams().slip_threshold if args.threshold is None else args.threshold,
        v_min=args.v_min,
        flange_clearance=args.flange_clearance,
        mass=args.mass,
        deadline=args.deadline,
    )


def report_main(argv: Sequence[str] | None = None) -> int:
    """``report BAG``: print the metrics table, write metrics.json and PNG plots."""
    parser = argparse.ArgumentParser(
        prog="report", description="Metrics, plots and JSON of one rail-abs bag."
    )
    parser.add_argument("bag", type=Path, help="rosbag2 folder or .mcap file")
    _common_arguments(parser)
    args = _parse(parser, argv)
    if isinstance(args, int):
        return args
    return _guarded(lambda: _report(args))


def compare_main(argv: Sequence[str] | None = None) -> int:
    """``compare BAG_A BAG_B [...]``: metrics side by side with differences, overlay plots."""
    parser = argparse.ArgumentParser(
        prog="compare", description="Compare the metrics of several rail-abs bags."
    )
    parser.add_argument(
        "bags", type=Path, nargs="+", help="two or more bags; the first is the reference"
    )
    _common_arguments(parser)
    args = _parse(parser, argv)
    if isinstance(args, int):
        return args
    if len(args.bags) < 2:
        print("error: compare needs at least two bags", file=sys.stderr)
        return EXIT_BAD_INPUT
    return _guarded(lambda: _compare(args))


def _parse(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace | int:
    """Parsed arguments, or the exit code argparse chose (2 on bad arguments, 0 for --help)."""
    try:
        return parser.parse_args(argv)
    except SystemExit as exit_:
        return exit_.code if isinstance(exit_.code, int) else EXIT_BAD_INPUT


def _guarded(action: Callable[[], int]) -> int:
    try:
        return action()
    except (BagError, OSError) as err:
        hint = " (on the command line: --partial)" if "partial=True" in str(err) else ""
        print(f"error: {err}{hint}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as err:
        print(f"internal error: {type(err).__name__}: {err}", file=sys.stderr)
        return EXIT_INTERNAL


def _report(args: argparse.Namespace) -> int:
    bag = _read(args.bag, args)
    report = compute_metrics(bag, _params(args))
    out = args.out or _default_out(args.bag, "report")
    out.mkdir(parents=True, exist_ok=True)
    print(format_report(report))
    json_path = out / "metrics.json"
    json_path.write_text(json.dumps(report.to_dict(), indent=2) + "\n", "utf-8")
    written = [json_path, *_plots([bag], [_label(args.bag)], out, args, "")]
    _print_written(written)
    return EXIT_OK


def _compare(args: argparse.Namespace) -> int:
    bags = [_read(path, args) for path in args.bags]
    reports = [compute_metrics(bag, _params(args)) for bag in bags]
    labels = _labels(args.bags)
    out = args.out or _default_out(args.bags[0], "compare")
    out.mkdir(parents=True, exist_ok=True)
    print(format_comparison(reports, labels))
    json_path = out / "comparison.json"
    document = {
        "reference": labels[0],
        "bags": {label: report.to_dict() for label, report in zip(labels, reports, strict=True)},
        "differences": comparison_differences(reports, labels),
    }
    json_path.write_text(json.dumps(document, indent=2) + "\n", "utf-8")
    written = [json_path, *_plots(bags, labels, out, args, "overlay_")]
    _print_written(written)
    return EXIT_OK


def _read(path: Path, args: argparse.Namespace) -> BagData:
    progress = None if args.quiet else _progress_printer(path.name, sys.stderr)
    bag = read_bag(path, partial=args.partial, progress=progress)
    if bag.partial:
        print(f"warning: partial read of {path}: {bag.problem}", file=sys.stderr)
    return bag


def _progress_printer(name: str, stream: TextIO) -> Progress:
    def show(done: int, total: int) -> None:
        share = f" ({100 * done // total}%)" if total else ""
        end = "\n" if total and done >= total else ""
        stream.write(f"\rreading {name}: {done}/{total or '?'} messages{share}{end}")
        stream.flush()

    return show


def _plots(
    bags: list[BagData], labels: list[str], out: Path, args: argparse.Namespace, prefix: str
) -> list[Path]:
    if args.no_plots:
        return []
    from .plots import plot_runs  # noqa: PLC0415  (matplotlib only when plotting)

    thresholds = [reported_threshold(b) if args.threshold is None else args.threshold for b in bags]
    return plot_runs(bags, labels, out, thresholds=thresholds, prefix=prefix)


def _default_out(bag: Path, kind: str) -> Path:
    name = bag.stem if bag.is_file() else bag.name
    return bag.resolve().parent / f"{name}_{kind}"


def _label(path: Path) -> str:
    return path.stem if path.suffix == ".mcap" else path.name


def _labels(paths: Sequence[Path]) -> list[str]:
    """Short distinct labels: the bag names, else parent/name, else numbered names."""
    labels = [_label(p) for p in paths]
    if len(set(labels)) == len(labels):
        return labels
    labels = [f"{p.resolve().parent.name}/{_label(p)}" for p in paths]
    if len(set(labels)) == len(labels):
        return labels
    return [f"{i + 1}:{_label(p)}" for i, p in enumerate(paths)]


def _print_written(paths: Sequence[Path]) -> None:
    for path in paths:
        print(f"wrote {path}")


# --- tables -----------------------------------------------------------------------------------


def format_value(value: float | int | None) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, int):
        return str(value)
    return f"{value:.4g}"


def format_report(report: MetricsReport) -> str:
    """A plain-text table: metric, value, unit, and the reason of a missing value."""
    rows = [("metric", "value", "unit", "note")]
    rows += [(m.name, format_value(m.value), m.unit, m.reason or "") for m in report.metrics]
    header = f"bag: {report.bag}" + (" (PARTIAL READ)" if report.partial else "")
    if report.window:
        window = report.window
        header += f"\nwindow: {window.start:.3f}-{window.end:.3f} s ({window.source})"
    return f"{header}\n{_table(rows)}"


def format_comparison(reports: Sequence[MetricsReport], labels: Sequence[str]) -> str:
    """Metrics side by side; for each later bag, its difference to the first (value and %)."""
    head = ["metric", "unit", *labels]
    head += [f"{label} - {labels[0]}" for label in labels[1:]]
    rows = [tuple(head)]
    for index, first in enumerate(reports[0].metrics):
        metrics = [report.metrics[index] for report in reports]
        values = [format_value(m.value) for m in metrics]
        diffs = [_difference(first, m) for m in metrics[1:]]
        rows.append((first.name, first.unit, *values, *diffs))
    return _table(rows)


def comparison_differences(
    reports: Sequence[MetricsReport], labels: Sequence[str]
) -> dict[str, dict[str, float | None]]:
    """Per metric, each later bag's value minus the first bag's (None where either is None)."""
    differences: dict[str, dict[str, float | None]] = {}
    for index, first in enumerate(reports[0].metrics):
        row: dict[str, float | None] = {}
        for label, report in zip(labels[1:], reports[1:], strict=True):
            other = report.metrics[index].value
            row[label] = None if first.value is None or other is None else other - first.value
        differences[first.name] = row
    return differences


def _difference(reference: Metric, other: Metric) -> str:
    if reference.value is None or other.value is None:
        return "n/a"
    delta = other.value - reference.value
    text = format_value(delta)
    if reference.value:
        text += f" ({100 * delta / abs(reference.value):+.1f}%)"
    return text


def _table(rows: Sequence[Sequence[str]]) -> str:
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = [
        "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
        for row in rows
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)
