"""Running a sweep's cases: on Dask (an embedded LocalCluster, or a cluster by its scheduler's
address), or in a plain serial loop; each finished case stored under the hash of its scenario
and the code, so that a rerun computes only what is missing.

A case runs in process (analysis.in_process.record_run: the plant's supervised valves) and its
row holds every scalar metric of compute_metrics, by the same definitions as a bag's report, its
end reason and wall time; a case that raises is a row with its error. Workers only compute: the
rows come back to the client, which stores them (DIR/cases/<key>.json) as they arrive.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import math
import os
import signal
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rail_abs_sim.sweep.cluster import on_dask
from rail_abs_sim.sweep.output import write_text
from rail_abs_sim.sweep.spec import Case, SweepSpec, factor_label

ROW_KEYS = ("case", "key", "controller", "seed")  # then the factors, the metrics, the outcome
OUTCOME = ("end_reason", "wall_time", "error")


@functools.cache
def code_version() -> str:
    """A hash of every source file of rail_abs_sim and rail_abs_controller as installed: a
    finished case is reused only by the same code."""
    import rail_abs_controller  # noqa: PLC0415
    import rail_abs_sim  # noqa: PLC0415

    digest = hashlib.sha256()
    for package in (rail_abs_sim, rail_abs_controller):
        root = Path(str(package.__file__)).parent
        for path in sorted(root.rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def case_key(case: Case, code: str) -> str:
    """The case's identity: its whole scenario and the code that runs it."""
    text = json.dumps({"scenario": case.document, "code": code}, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


Extra = Callable[[Any], dict[str, Any]]  # more of a case's row, from its recorded bag


def run_case(document: Mapping[str, Any], extra: Extra | None = None) -> dict[str, Any]:
    """One case's metrics and outcome (runs on a worker; returns plain values); extra adds
    to the row from the bag (the WSP test's figures, say)."""
    from rail_abs_sim.analysis.in_process import record_run  # noqa: PLC0415
    from rail_abs_sim.analysis.metrics import compute_metrics  # noqa: PLC0415
    from rail_abs_sim.model.scenario import scenario_from_mapping  # noqa: PLC0415

    start = time.perf_counter()
    try:
        result, bag = record_run(scenario_from_mapping(document))
        metrics = {m.name: _plain(m.value) for m in compute_metrics(bag).metrics}
        metrics |= extra(bag) if extra is not None else {}
        outcome = {"end_reason": result.end_reason, "error": ""}
    except Exception as exc:  # a failing case is a row, not a crashed sweep
        last = traceback.extract_tb(exc.__traceback__)[-1]
        metrics = {}
        outcome = {"end_reason": "error", "error": f"{exc!r} at {last.filename}:{last.lineno}"}
    return {**metrics, **outcome, "wall_time": time.perf_counter() - start}


def run_case_graph(
    document: Mapping[str, Any], extra: Extra | None = None, runner_args: Sequence[str] = ()
) -> dict[str, Any]:
    """One case through the ROS node graph (run_scenario, a domain of its own, a bag on disk in
    a temporary folder, runner_args added): the metrics of its bag, the wall-clock ones
    included, and extra's."""
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415

    import yaml  # noqa: PLC0415

    from rail_abs_sim.analysis.metrics import compute_metrics  # noqa: PLC0415
    from rail_abs_sim.bag import read_bag  # noqa: PLC0415

    start = time.perf_counter()
    with case_folder() as tmp:
        path, run = tmp / "case.yaml", tmp / "run"
        path.write_text(yaml.safe_dump(dict(document), sort_keys=False))
        argv = [sys.executable, "-m", "rail_abs_sim.runner", str(path), "--out", str(run),
                "--quiet", "--allow-fallback", *runner_args]  # fmt: skip
        done = subprocess.run(argv, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            line = (done.stderr.strip().splitlines() or ["no output"])[-1]
            line = line.replace(str(run / "logs"), LOGS_HERE).replace(str(run), "its run folder")
            return {
                "end_reason": "error",
                "error": f"run_scenario exit {done.returncode}: {line}",
                "wall_time": time.perf_counter() - start,
                LOGS: node_logs(run / "logs"),
            }
        bag = read_bag(run / "bag")
        report = compute_metrics(bag)
        metrics = {m.name: _plain(m.value) for m in report.metrics}
        metrics |= extra(bag) if extra is not None else {}
    code = report.value("end_reason")
    reason = {1: "stopped", 2: "time_limit", 4: "distance"}.get(int(code or 0), f"end {code}")
    return {**metrics, "end_reason": reason, "error": "", "wall_time": time.perf_counter() - start}


CASE_FOLDERS = "rail-abs-cases"  # under the temporary folder: <pid of the process>-<random>


@contextlib.contextmanager
def case_folder() -> Iterator[Path]:
    """A graph case's folder for the block, removed after it. The folders that processes now
    gone left (a worker killed mid-case) are removed first."""
    import shutil  # noqa: PLC0415
    import tempfile  # noqa: PLC0415

    base = Path(tempfile.gettempdir()) / CASE_FOLDERS
    base.mkdir(exist_ok=True)
    for left in base.iterdir():
        owner = left.name.split("-")[0]
        if owner.isdigit() and not _alive(int(owner)):
            shutil.rmtree(left, ignore_errors=True)
    folder = Path(tempfile.mkdtemp(prefix=f"{os.getpid()}-", dir=base))
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


LOGS = "_logs"  # a failed graph case's node logs ({node: text}): kept by the client, not a column
LOGS_HERE = "<the case's logs>"  # where the error names them; the client puts their folder in
LOG_TAIL = 200  # the last lines of each node's log that a failed case keeps


def node_logs(folder: Path) -> dict[str, str]:
    """The last LOG_TAIL lines of each node's log in folder."""
    logs = {}
    for path in sorted(folder.glob("*.log")):
        lines = path.read_text(errors="replace").splitlines()[-LOG_TAIL:]
        logs[path.stem] = "\n".join(lines) + "\n"
    return logs


def keep_logs(computed: Mapping[str, Any], folder: Path | None) -> dict[str, Any]:
    """computed without its node logs, which go to folder (DIR/logs/<key>), cited in its error."""
    row = {k: v for k, v in computed.items() if k != LOGS}
    logs = computed.get(LOGS)
    if not logs:
        return row
    where = "its logs were not kept (no results folder)"
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        for node, text in logs.items():
            write_text(folder / f"{node}.log", text)
        where = str(folder)
    error = str(row.get("error", ""))
    cited = error.replace(LOGS_HERE, where)
    row["error"] = cited if LOGS_HERE in error else f"{error}; logs in {where}"
    return row


@dataclass(frozen=True)
class Job:
    """What a worker runs for each case (a picklable function of its scenario document), and
    the tag its stored rows are keyed with: rows of different jobs are never mixed."""

    compute: Callable[[Mapping[str, Any]], dict[str, Any]]
    tag: str = ""


IN_PROCESS = Job(run_case)
GRAPH = Job(run_case_graph, "graph")


def case_keys(spec: SweepSpec, job: Job = IN_PROCESS) -> list[str]:
    """Every case's key, in case order, for this job."""
    code = job_code(job)
    return [case_key(case, code) for case in spec.cases]


def job_code(job: Job) -> str:
    """The code version of this job's rows: code_version(), and the job's tag."""
    return code_version() + (f"-{job.tag}" if job.tag else "")


def _plain(value: Any) -> float:
    return math.nan if value is None else float(value)


class CaseStore:
    """DIR/cases/<key>.json: what one finished case's job computed (its metrics and outcome;
    row_of adds where the case sits), each under its key, with the key, the code version and
    the job's tag it was computed by. A file that is not such a record (cut short, edited,
    of other code) is not a result: load gives None, so that the case is computed again, and
    damaged names it."""

    def __init__(self, out: Path | None) -> None:
        self.folder = None if out is None else out / "cases"
        self.damaged: set[Path] = set()
        if self.folder is not None:
            self.folder.mkdir(parents=True, exist_ok=True)

    def load(self, key: str, job: Job = IN_PROCESS) -> dict[str, Any] | None:
        if self.folder is None:
            return None
        path = self.folder / f"{key}.json"
        try:
            record = json.loads(path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError):
            record = None
        computed = _checked(record, key, job)
        if computed is None:
            self.damaged.add(path)
        return computed

    def save(self, key: str, computed: Mapping[str, Any], job: Job = IN_PROCESS) -> None:
        if self.folder is None:
            return
        path = self.folder / f"{key}.json"
        record = {"key": key, "code": code_version(), "tag": job.tag, "row": dict(computed)}
        write_text(path, json.dumps(record, default=repr))  # whole or absent


def _checked(record: Any, key: str, job: Job) -> dict[str, Any] | None:
    """The row of a stored record, where the record is one for this key and job and its row
    has the row's schema: the outcome's fields, and numbers or text for the rest."""
    envelope = {"key": key, "code": code_version(), "tag": job.tag}
    if not isinstance(record, dict) or any(record.get(k) != v for k, v in envelope.items()):
        return None
    row = record.get("row")
    texts = ("end_reason", "error")
    if not isinstance(row, dict) or not all(isinstance(row.get(k), str) for k in texts):
        return None
    wall = row.get("wall_time")
    if isinstance(wall, bool) or not isinstance(wall, int | float):
        return None
    fields = (v for k, v in row.items() if k not in OUTCOME)
    if not all(isinstance(v, int | float | str) and not isinstance(v, bool) for v in fields):
        return None
    return row


def row_of(case: Case, key: str, computed: Mapping[str, Any]) -> dict[str, Any]:
    """The case's row: where it sits in the sweep, then what its job computed."""
    seed = math.nan if case.seed is None else case.seed
    head = {"case": case.index, "key": key, "controller": case.controller, "seed": seed}
    return {**head, **{k: factor_label(v) for k, v in case.factors.items()}, **computed}


Progress = Callable[[int, int], None]  # (done, failed) after each finished case


def stored_rows(spec: SweepSpec, store: CaseStore, job: Job = IN_PROCESS) -> list[dict[str, Any]]:
    """The row of every case whose result the store holds, in case order."""
    pairs = zip(spec.cases, case_keys(spec, job), strict=True)
    return [row_of(case, key, s) for case, key in pairs if (s := store.load(key, job)) is not None]


@dataclass(frozen=True)
class Part:
    """Cases that run one job, with the store of their results."""

    spec: SweepSpec
    store: CaseStore
    job: Job = IN_PROCESS


def execute(
    spec: SweepSpec,
    store: CaseStore,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    job: Job = IN_PROCESS,
    progress: Progress | None = None,
) -> tuple[list[dict[str, Any]], int]:
    """Every case's row, in case order, and how many runs were computed now (not stored
    already; cases of the same key, the same scenario, run once). KeyboardInterrupt (SIGINT,
    or SIGTERM: both mapped to it) stops the sweep; what had finished is stored. job: what
    each case runs (GRAPH: through the ROS node graph), stored under keys of its own."""
    (rows,), computed = execute_parts(
        (Part(spec, store, job),),
        scheduler=scheduler,
        workers=workers,
        serial=serial,
        progress=progress,
    )
    return rows, computed


def execute_parts(
    parts: Sequence[Part],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    progress: Progress | None = None,
) -> tuple[list[list[dict[str, Any]]], int]:
    """execute() for several parts at once, on one cluster: each part's rows, and the runs
    computed now in all. The runs are queued in part order, and a part's runs start as soon as
    a worker is free, not once the part before has finished; progress counts over all parts."""
    rows: list[dict[int, dict[str, Any]]] = [{} for _ in parts]
    pending: dict[str, tuple[int, str, list[Case]]] = {}  # run: its part, key and cases
    for n, part in enumerate(parts):
        for case, key in zip(part.spec.cases, case_keys(part.spec, part.job), strict=True):
            stored = part.store.load(key, part.job)
            if stored is not None:
                rows[n][case.index] = row_of(case, key, stored)
            else:
                pending.setdefault(f"{n}-{key}", (n, key, []))[2].append(case)
    failed = sum(1 for part_rows in rows for row in part_rows.values() if row.get("error"))

    def finished(run: str, result: Mapping[str, Any]) -> None:
        nonlocal failed
        n, key, cases = pending[run]
        store = parts[n].store
        logs = None if store.folder is None else store.folder.parent / "logs" / key
        computed = keep_logs(result, logs)
        store.save(key, computed, parts[n].job)
        for case in cases:
            rows[n][case.index] = row_of(case, key, computed)
            failed += bool(computed.get("error"))
        if progress is not None:
            progress(sum(map(len, rows)), failed)

    todo = [
        (run, cases[0].document, parts[n].job.compute) for run, (n, _, cases) in pending.items()
    ]
    with _stop_signals_interrupt():
        if serial:
            for run, document, compute in todo:
                finished(run, compute(document))
        else:
            on_dask(todo, finished, scheduler, workers)
    return [[part_rows[i] for i in sorted(part_rows)] for part_rows in rows], len(todo)


@contextlib.contextmanager
def _stop_signals_interrupt() -> Iterator[None]:
    """SIGINT and SIGTERM raise KeyboardInterrupt while the sweep runs. SIGINT is set
    explicitly: a process started in the background by a shell inherits it ignored, and Python
    then installs no handler of its own (a sweep so started could not be interrupted)."""

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
