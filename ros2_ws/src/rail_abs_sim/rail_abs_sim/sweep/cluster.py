"""The Dask side of a sweep: a client of the embedded LocalCluster or of a scheduler by its
address, every run queued at once, and the cluster watched. A scheduler that cannot be
reached, stops answering or is gone, and runs its workers could not compute, end the runs with
ClusterLostError: none of them is a case's result, and none is stored."""

from __future__ import annotations

import contextlib
import itertools
import logging
import math
import os
import time
from asyncio import CancelledError
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from rail_abs_sim.graph import stop_signals_held

RETRIES = 2  # a case's reruns where its worker died or it raised on the cluster's side
# wall time a scheduler has to answer, at the start and at each look while the runs go on (s);
# RAIL_ABS_CLUSTER_TIMEOUT sets another
CLUSTER_TIMEOUT, CLUSTER_TIMEOUT_ENV = 20.0, "RAIL_ABS_CLUSTER_TIMEOUT"
WATCH_PERIOD = 5.0  # wall time between looks at the scheduler while the runs go on (s)
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")  # Dask's transports between processes


Compute = Callable[[Mapping[str, Any]], dict[str, Any]]


class ClusterLostError(RuntimeError):
    """Runs that the cluster could not compute: a future cancelled or lost with its scheduler,
    or workers killed past Dask's retries. None of them is a case's result, so none is stored:
    a rerun computes them. (A case that raises in its own run is a row with its error.)"""

    def __init__(self, not_run: int, of: int, reason: str) -> None:
        self.not_run, self.of, self.reason = not_run, of, reason
        super().__init__(
            f"the cluster did not run {not_run} of {of} runs ({reason}); each finished one is "
            "kept, and a rerun computes the rest"
        )


def cluster_timeout() -> float:
    """CLUSTER_TIMEOUT, or RAIL_ABS_CLUSTER_TIMEOUT's seconds (ValueError: not 1 to 600)."""
    text = os.environ.get(CLUSTER_TIMEOUT_ENV)
    if text is None:
        return CLUSTER_TIMEOUT
    try:
        seconds = float(text)
    except ValueError:
        seconds = math.nan
    if not 1.0 <= seconds <= 600.0:
        raise ValueError(f"{CLUSTER_TIMEOUT_ENV} = {text!r} is invalid: allowed 1 to 600 (s)")
    return seconds


def scheduler_address_error(address: str) -> str | None:
    """What is wrong with a --scheduler address (None: nothing), checked before connecting:
    a scheme of SCHEDULER_SCHEMES, then a host and a port of 1 to 65535."""
    from distributed.comm.addressing import parse_address, parse_host_port  # noqa: PLC0415

    allowed = f"an address such as tcp://HOST:8786 (schemes {', '.join(SCHEDULER_SCHEMES)})"
    try:
        scheme, location = parse_address(address, strict=True)
        if scheme not in SCHEDULER_SCHEMES:
            return f"{allowed}; {scheme}:// is not one"
        if scheme != "ucx":
            host, port = parse_host_port(location)
            if not host or not 1 <= int(port) <= 65535:
                return f"{allowed}, with a host and a port of 1 to 65535"
    except (ValueError, TypeError) as err:
        return f"{allowed} ({err})"
    return None


def on_dask(
    todo: Sequence[tuple[str, Mapping[str, Any], Compute]],
    finished: Callable[[str, Mapping[str, Any]], None],
    scheduler: str | None,
    workers: int | None,
) -> None:
    """Every (run, document, compute) of todo on one cluster, queued in order; ClusterLostError at
    the end where the cluster could not compute some, or at once where its scheduler cannot be
    reached or stops answering."""
    from distributed.comm.core import CommClosedError  # noqa: PLC0415

    if not todo:
        return
    with contextlib.ExitStack() as stack:
        if scheduler is None:
            client = stack.enter_context(embedded_cluster(workers or os.cpu_count() or 1))
        else:
            client = stack.enter_context(_client(scheduler, len(todo)))
        futures = [  # one map per run of the same compute: a sweep's thousands at once
            future
            for compute, group in itertools.groupby(todo, key=lambda run: run[2])
            for future in _mapped(client, compute, list(group))
        ]
        lost: list[str] = []
        try:
            for future in _watched(client, futures):
                try:
                    computed = future.result()
                except Exception as exc:  # the cluster's fault: run_case returns its own errors
                    lost.append(repr(exc))
                    continue
                finished(future.key.removeprefix("case-"), computed)
        finally:
            with contextlib.suppress(CommClosedError, OSError):  # a scheduler that is gone
                client.cancel(futures)
        if lost:  # while the client is open: _client then holds back its reconnect lines
            gone = client.status != "running"
            reason = f"the scheduler is gone: {lost[0]}" if gone else lost[0]
            raise ClusterLostError(len(lost), len(futures), reason)


@contextlib.contextmanager
def _client(address: str, runs: int) -> Iterator[Any]:
    """A client of the scheduler at address, which must answer within cluster_timeout() s."""
    from distributed import Client  # noqa: PLC0415

    if (error := scheduler_address_error(address)) is not None:
        raise ValueError(f"scheduler {address!r}: allowed {error}")
    timeout = cluster_timeout()
    unanswered = f"no Dask scheduler answered at {address}"
    try:
        identity = probe_scheduler(address, timeout)
    except (OSError, TimeoutError) as err:
        raise ClusterLostError(runs, runs, f"{unanswered}: {err}") from None
    if identity.get("type") != "Scheduler":
        kind = identity.get("type", "something else")
        raise ClusterLostError(runs, runs, f"{address} is a {kind}, not a Dask scheduler")
    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError) as err:
        raise ClusterLostError(runs, runs, f"{unanswered}: {err}") from None
    log, held = logging.getLogger("distributed.client"), _Reconnects()
    log.addFilter(held)
    try:
        with client:
            yield client
    except ClusterLostError:
        raise  # its one sentence says what the client's reconnect lines would
    else:
        log.removeFilter(held)
        for record in held.records:
            log.handle(record)
    finally:
        log.removeFilter(held)


class _Reconnects(logging.Filter):
    """The client's lines about reconnecting to a scheduler that is gone (and the traceback of
    that reconnect, cancelled as the client closes), held back: where the run ends with
    ClusterLostError, its sentence says the same once."""

    def __init__(self) -> None:
        super().__init__()
        self.records: list[logging.LogRecord] = []

    def filter(self, record: logging.LogRecord) -> bool:
        error = record.exc_info[1] if record.exc_info else None
        if "reconnect" not in record.getMessage() and not isinstance(error, CancelledError):
            return True
        self.records.append(record)
        return False


def probe_scheduler(address: str, timeout: float) -> dict[str, Any]:
    """The identity of the Dask server at address (its "type" is "Scheduler" for a scheduler);
    TimeoutError where nothing answers as Dask does within timeout s (a stopped scheduler, an
    HTTP server), OSError where nothing listens. Client() itself waits forever on such a port."""
    import asyncio  # noqa: PLC0415

    from distributed.comm import connect  # noqa: PLC0415
    from distributed.comm.core import CommClosedError  # noqa: PLC0415

    async def identity() -> dict[str, Any]:
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            answer = await comm.read()
        finally:
            comm.abort()
        return answer if isinstance(answer, dict) else {}

    try:
        return asyncio.run(asyncio.wait_for(identity(), timeout))
    except TimeoutError:
        raise TimeoutError(f"no answer within {timeout:g} s") from None
    except CommClosedError as err:
        raise OSError(f"the connection closed ({err})") from None


def _watched(client: Any, futures: Sequence[Any]) -> Iterator[Any]:
    """futures as they complete; every WATCH_PERIOD s the scheduler must answer within
    cluster_timeout() s, or ClusterLostError names it (a stopped or hung scheduler: its futures
    would wait forever)."""
    from distributed import as_completed  # noqa: PLC0415

    completed = as_completed(futures)
    total, done = len(futures), 0
    next_look = time.monotonic() + WATCH_PERIOD
    while not completed.is_empty():
        batch = completed.next_batch(block=False)
        done += sum(future.status == "finished" for future in batch)  # not a cancelled one
        yield from batch
        if time.monotonic() >= next_look:
            _look(client, total - done, total, cluster_timeout())
            next_look = time.monotonic() + WATCH_PERIOD
        elif not batch:
            time.sleep(0.05)


def _look(client: Any, not_run: int, total: int, timeout: float) -> None:
    from distributed.comm.core import CommClosedError  # noqa: PLC0415

    address = client.scheduler.address
    try:
        client.sync(client.scheduler.identity, callback_timeout=timeout)
    except TimeoutError:
        reason = f"the scheduler at {address} did not answer within {timeout:g} s"
        raise ClusterLostError(not_run, total, reason) from None
    except (OSError, CommClosedError) as err:
        reason = f"the scheduler at {address} is gone ({err})"
        raise ClusterLostError(not_run, total, reason) from None


def _mapped(
    client: Any, compute: Compute, todo: Sequence[tuple[str, Mapping[str, Any], Compute]]
) -> list[Any]:
    keys = [f"case-{run}" for run, _, _ in todo]
    documents = [document for _, document, _ in todo]
    return list(client.map(compute, documents, key=keys, pure=False, retries=RETRIES))


@contextlib.contextmanager
def embedded_cluster(workers: int) -> Iterator[Any]:
    """A client of a LocalCluster of `workers` single-threaded worker processes, stopped after."""
    import dask  # noqa: PLC0415
    from distributed import Client, LocalCluster  # noqa: PLC0415

    # the workers' statistical profiler samples every thread's stack each 10 ms: on these
    # pure-Python cases it cost 38 % (bench/bench_sweep.py); off for ours
    # SIGINT and SIGTERM wait until the cluster is up, to stop it whole: a LocalCluster
    # interrupted while its workers start fails its own close (distributed's SpecCluster
    # asserts on a worker still in Status.init)
    with dask.config.set({"distributed.worker.profile.enabled": False}), stop_signals_held():
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            # no dashboard, and the scheduler's HTTP endpoints on a free port, not 8787
            scheduler_kwargs={"dashboard": False, "dashboard_address": ":0"},
        )
    with cluster, Client(cluster) as client:
        from rail_abs_sim.sweep.worker_signals import IgnoreInterrupt  # noqa: PLC0415

        client.register_plugin(IgnoreInterrupt())
        yield client
