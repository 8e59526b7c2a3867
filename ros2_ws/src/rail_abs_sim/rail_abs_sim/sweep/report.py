"""A sweep's results: the table (one row per case) as Parquet, CSV and a Markdown summary, and
heat maps of a metric over two factors, one panel per controller."""

from __future__ import annotations

import difflib
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rail_abs_sim.analysis.metrics import metric_names
from rail_abs_sim.sweep.output import write_whole
from rail_abs_sim.sweep.spec import SweepSpec, factor_label

WORST = 10  # worst cases listed in the summary
KEY_METRICS = ("stopping_distance", "wheel_lock_time_total", "air_consumption", "max_slip")


def metric_error(spec: SweepSpec, metric: str) -> str | None:
    """What is allowed, where metric is no number the sweep's rows hold (a metric of runs of
    its vehicles, or wall_time)."""
    names = (*metric_names(_most_axles(spec)), "wall_time")
    if metric in names:
        return None
    near = difflib.get_close_matches(metric, names, n=3)
    hint = f"; the nearest: {', '.join(near)}" if near else ""
    return f"a metric of the run, such as {', '.join(KEY_METRICS)} (docs/analysis.md){hint}"


def _most_axles(spec: SweepSpec) -> int:
    """The most axles of a vehicle the sweep runs: the first case's, or, where factors set the
    vehicle, every case's."""
    sets_vehicle = any(path.split(".")[0] == "vehicle" for path in spec.factors)
    cases = spec.cases if sets_vehicle else spec.cases[:1]
    return max((case.scenario().params.n_axles for case in cases), default=1)


def table(spec: SweepSpec, rows: Sequence[dict[str, Any]]) -> pd.DataFrame:
    """One row per finished case, in case order: the factors, the metrics, the outcome."""
    frame = pd.DataFrame(list(rows))
    if frame.empty:
        return frame
    first = ["case", "controller", "seed", *spec.factors]
    rest = [c for c in frame.columns if c not in first and c not in ("key", "error")]
    return frame[[*first, *rest, "error", "key"]].reset_index(drop=True)


def write_tables(frame: pd.DataFrame, out: Path) -> list[Path]:
    """results.parquet (pyarrow), results.csv; the paths."""
    parquet, csv = out / "results.parquet", out / "results.csv"
    write_whole(parquet, lambda path: frame.to_parquet(path, engine="pyarrow", index=False))
    write_whole(csv, lambda path: frame.to_csv(path, index=False))
    return [parquet, csv]


def summary(spec: SweepSpec, frame: pd.DataFrame, computed: int, metric: str) -> str:
    """The Markdown summary: counts, each controller's key metrics, the worst cases."""
    failed = frame[frame["error"].astype(bool)] if len(frame) else frame
    lines = [
        f"# Sweep {spec.name}",
        "",
        f"{len(spec.cases)} cases ({len(frame)} finished, {computed} computed in this run, "
        f"{len(failed)} failed), factors: {', '.join(spec.factors) or 'none'}; "
        f"controllers: {', '.join(spec.controllers)}.",
        "",
    ]
    ok = frame[~frame["error"].astype(bool)] if len(frame) else frame
    present = [m for m in KEY_METRICS if m in ok.columns]
    if len(ok) and present:
        lines += ["| controller | " + " | ".join(f"{m} (mean / max)" for m in present) + " |"]
        lines += ["|---" * (len(present) + 1) + "|"]
        for name, group in ok.groupby("controller", sort=False):
            cells = [f"{group[m].mean():.4g} / {group[m].max():.4g}" for m in present]
            lines += [f"| {name} | " + " | ".join(cells) + " |"]
        lines += ["", f"Worst {WORST} cases by {metric}:", ""]
        lines += markdown(_worst(spec, ok, metric))
    if len(failed):
        lines += ["", "Failed cases:", ""]
        lines += markdown(failed[["case", "controller", *spec.factors, "error"]])
    return "\n".join(lines) + "\n"


def _worst(spec: SweepSpec, frame: pd.DataFrame, metric: str) -> pd.DataFrame:
    if metric not in frame.columns:
        return frame.head(0)
    columns = ["case", "controller", "seed", *spec.factors, metric]
    return frame.sort_values(metric, ascending=False).head(WORST)[columns]


def markdown(frame: pd.DataFrame) -> list[str]:
    """A DataFrame as Markdown table lines."""
    head = "| " + " | ".join(map(str, frame.columns)) + " |"
    rule = "|---" * len(frame.columns) + "|"
    body = ["| " + " | ".join(_cell(v) for v in row) + " |" for row in frame.itertuples(False)]
    return [head, rule, *body]


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.4g}"
    return str(value).replace("|", "/")


def labels(spec: SweepSpec, factor: str) -> list[Any]:
    """The factor's values as its column holds them, each once, in the sweep's order."""
    return list(dict.fromkeys(factor_label(v) for v in spec.factors[factor]))


def heat_map(spec: SweepSpec, frame: pd.DataFrame, metric: str, out: Path) -> Path | None:
    """metric over the first two factors (mean over the others and the seeds), one panel per
    controller; None where the sweep has fewer than two factors or the metric is not there, or
    has no value in any case."""
    ok = frame[~frame["error"].astype(bool)]
    if len(spec.factors) < 2 or metric not in ok.columns or ok.empty:
        return None
    if not np.isfinite(ok[metric].astype(float)).any():
        return None  # reached in no case: nothing to map
    import matplotlib as mpl  # noqa: PLC0415

    mpl.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    rows_f, cols_f = list(spec.factors)[:2]
    names = list(dict.fromkeys(ok["controller"]))
    figure, axes = plt.subplots(
        1, len(names), figsize=(5.4 * len(names) + 1.0, 4.4), squeeze=False,
        gridspec_kw={"wspace": 0.35},  # room for the next panel's row labels
    )  # fmt: skip
    values = ok[metric].astype(float)
    low, high = np.nanmin(values), np.nanmax(values)
    image = None
    for axis, name in zip(axes[0], names, strict=True):
        grid = (
            ok[ok["controller"] == name]
            .pivot_table(index=rows_f, columns=cols_f, values=metric, aggfunc="mean")
            .reindex(index=labels(spec, rows_f), columns=labels(spec, cols_f))
        )
        image = axis.imshow(grid.to_numpy(float), origin="lower", aspect="auto", cmap="viridis",
                            vmin=low, vmax=high)  # fmt: skip
        for (i, j), v in np.ndenumerate(grid.to_numpy(float)):
            if np.isfinite(v):
                axis.text(j, i, f"{v:.4g}", ha="center", va="center", fontsize=7, color="white")
        axis.set_xticks(range(grid.shape[1]), [_label(c) for c in grid.columns], rotation=45)
        axis.set_yticks(range(grid.shape[0]), [_label(r) for r in grid.index])
        axis.set_xlabel(cols_f)
        axis.set_title(name)
    axes[0][0].set_ylabel(rows_f)
    if image is not None:
        figure.colorbar(image, ax=axes[0].tolist(), label=metric)
    figure.suptitle(f"{spec.name}: {metric} (mean; blank: not reached in the run, or failed)")
    path = out / f"heatmap_{metric}.png"
    write_whole(path, lambda partial: figure.savefig(partial, format="png", dpi=110,
                                                     bbox_inches="tight"))  # fmt: skip
    plt.close(figure)
    return path


def _label(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)
