"""PNG plots of one or several bags (matplotlib, Agg backend). Only the CLI imports this module."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib as mpl

mpl.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from ..bag.reader import BagData, TopicSeries
from .metrics import BRAKE, TRUTH, axle_slip, stamps


def plot_runs(
    bags: Sequence[BagData],
    labels: Sequence[str],
    out_dir: Path,
    *,
    thresholds: Sequence[float | None],
    prefix: str,
) -> list[Path]:
    """Write the speed/slip figure and the brake figure for the bags overlaid. thresholds: the
    slip threshold line of each bag, None for none (a controller that has no threshold).
    Returns the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    speed = out_dir / f"{prefix}speed_slip.png"
    if _plot_speed_slip(bags, labels, speed, thresholds):
        written.append(speed)
    brake = out_dir / f"{prefix}brake.png"
    if _plot_brake(bags, labels, brake):
        written.append(brake)
    return written


def _plot_speed_slip(
    bags: Sequence[BagData], labels: Sequence[str], path: Path, thresholds: Sequence[float | None]
) -> bool:
    """Train speed and wheel circumferential-equivalent speed, and slip with each run's
    threshold, where its controller has one."""
    runs = zip(bags, labels, thresholds, strict=True)
    with_truth = [(bag, label, threshold) for bag, label, threshold in runs if TRUTH in bag]
    if not with_truth:
        return False
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(9, 7))
    for bag, label, threshold in with_truth:
        truth = bag[TRUTH]
        t = stamps(truth)
        lines = top.plot(t, truth["v"], label=f"{label}: train V")
        colour = lines[0].get_color()
        _plot_wheel_speed(top, t, truth, colour, label)
        slip = axle_slip(truth)
        for axle in range(slip.shape[1]):
            bottom.plot(
                t,
                slip[:, axle],
                color=colour,
                alpha=0.8 if axle == 0 else 0.4,
                label=f"{label}: axle {axle}",
            )
        if threshold is not None:
            bottom.axhline(
                threshold, color=colour, linestyle="--", label=f"{label}: threshold {threshold:g}"
            )
    top.set_ylabel("speed (m/s)")
    bottom.set_ylabel("slip (-)")
    bottom.set_xlabel("simulated time (s)")
    bottom.set_ylim(-0.05, 1.05)
    for axes in (top, bottom):
        axes.grid(True, alpha=0.3)
        axes.legend(fontsize="small", loc="upper right")
    top.set_title("Train speed, wheel speed and slip")
    return _save(figure, path)


def _plot_wheel_speed(
    axes: Axes, t: np.ndarray, truth: TopicSeries, colour: str, label: str
) -> None:
    """Wheel circumferential speed of axle 0, omega r = V (1 - creepage_x), mean of both wheels."""
    creepage = (np.asarray(truth["creepage_x_left"]) + np.asarray(truth["creepage_x_right"])) / 2
    wheel = np.asarray(truth["v"], dtype=float) * (1 - creepage[:, 0])
    axes.plot(t, wheel, color=colour, linestyle=":", label=f"{label}: wheel speed axle 0")


def _plot_brake(bags: Sequence[BagData], labels: Sequence[str], path: Path) -> bool:
    with_brake = [(bag, label) for bag, label in zip(bags, labels, strict=True) if BRAKE in bag]
    if not with_brake:
        return False
    figure, axes = plt.subplots(1, 1, figsize=(9, 4))
    for bag, label in with_brake:
        brake = bag[BRAKE]
        t = stamps(brake)
        pressure = np.asarray(brake["pressure"], dtype=float) / 1e5
        axes.plot(t, pressure[:, 0], label=f"{label}: cylinder axle 0")
        axes.plot(
            t, np.asarray(brake["demand_pressure"]) / 1e5, linestyle="--", label=f"{label}: demand"
        )
    axes.set_xlabel("simulated time (s)")
    axes.set_ylabel("pressure (bar)")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize="small", loc="upper right")
    axes.set_title("Brake-cylinder pressure")
    return _save(figure, path)


def _save(figure: plt.Figure, path: Path) -> bool:
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return True
