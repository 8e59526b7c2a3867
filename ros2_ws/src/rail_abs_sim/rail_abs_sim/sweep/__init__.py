"""Sweeps: many in-process runs over a matrix of conditions, on Dask (docs/sweeps.md).

    from rail_abs_sim import sweep
    frame = sweep.run("sweeps/paper_adhesion_speed.yaml", out="runs/sweep")

`run` returns the results table (pandas, one row per case) and, with `out`, writes it there
with the heat maps and keeps every finished case, so that a rerun computes only what is missing.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from rail_abs_sim.sweep.cluster import ClusterLostError
from rail_abs_sim.sweep.engine import GRAPH, IN_PROCESS, CaseStore, execute, stored_rows
from rail_abs_sim.sweep.engine import Progress as Progress
from rail_abs_sim.sweep.output import write_text
from rail_abs_sim.sweep.report import heat_map, metric_error, summary, table, write_tables
from rail_abs_sim.sweep.spec import Case, SweepError, SweepSpec, load_sweep

__all__ = [
    "Case", "ClusterLostError", "SweepError", "SweepResult", "SweepSpec", "load_sweep", "run",
    "run_spec",
]  # fmt: skip


class SweepResult:
    """What a sweep gives besides its table: the cases computed now, and the files written."""

    def __init__(
        self, frame: pd.DataFrame, computed: int, files: list[Path], damaged: tuple[Path, ...] = ()
    ) -> None:
        self.frame = frame
        self.computed = computed  # cases run in this call (the rest were stored)
        self.files = files
        self.damaged = damaged  # stored case files that were no valid record: computed again

    @property
    def failed(self) -> int:
        return int(self.frame["error"].astype(bool).sum()) if len(self.frame) else 0


def run(
    spec: str | Path | SweepSpec, out: str | Path | None = None, **options: Any
) -> pd.DataFrame:
    """The sweep's results table; options: scheduler (a Dask address, default an embedded
    LocalCluster), workers, serial (a plain loop, no Dask), metric (of the heat map), progress."""
    return run_spec(spec, out, **options).frame


def run_spec(
    spec: str | Path | SweepSpec,
    out: str | Path | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    graph: bool = False,
    metric: str = "stopping_distance",
    progress: Progress | None = None,
) -> SweepResult:
    """run(), with the count of cases computed now and the files written."""
    spec = spec if isinstance(spec, SweepSpec) else load_sweep(spec)
    if error := metric_error(spec, metric):
        raise SweepError("metric", metric, error)
    folder = None if out is None else Path(out)
    store = CaseStore(folder)
    job = GRAPH if graph else IN_PROCESS
    try:
        rows, computed = execute(
            spec,
            store,
            scheduler=scheduler,
            workers=workers,
            serial=serial,
            job=job,
            progress=progress,
        )
    except (KeyboardInterrupt, ClusterLostError):
        if folder is not None:  # what finished is stored; the table of it goes out too
            rows = stored_rows(spec, store, job)
            _write(spec, table(spec, rows), folder, 0, metric)
        raise
    frame = table(spec, rows)
    files = [] if folder is None else _write(spec, frame, folder, computed, metric)
    return SweepResult(frame, computed, files, tuple(sorted(store.damaged)))


def _write(
    spec: SweepSpec, frame: pd.DataFrame, out: Path, computed: int, metric: str
) -> list[Path]:
    if frame.empty:
        return []
    files = write_tables(frame, out)
    write_text(out / "summary.md", summary(spec, frame, computed, metric))
    files.append(out / "summary.md")
    image = heat_map(spec, frame, metric, out)
    return files + ([image] if image is not None else [])
