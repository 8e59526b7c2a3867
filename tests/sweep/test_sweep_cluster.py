"""Sweeps on real Dask processes: a scheduler and two workers started from the command line
on localhost, the embedded LocalCluster, and a plain serial loop give the same table case by
case, to the bit; a worker SIGKILLed mid-sweep changes nothing; a sweep interrupted by SIGINT
keeps what finished, and its rerun computes only the rest."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from rail_abs_sim import sweep
from support.ros_env import executable

from .conftest import SMALL, write_sweep

pytestmark = pytest.mark.slow

BIGGER = {**SMALL, "factors": {**SMALL["factors"], "initial.speed": [10.0, 14.0, 18.0, 22.0]}}


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def dask_command(*args: str) -> list[str]:
    found = shutil.which("dask", path=str(Path(sys.executable).parent))
    return [found, *args] if found else [sys.executable, "-m", "dask", *args]


class LocalDask:
    """`dask scheduler` and `dask worker` processes on localhost, on ports of their own."""

    def __init__(self, tmp: Path, workers: int = 2) -> None:
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.logs = tmp
        common = ["--no-dashboard"]
        http = ["--dashboard-address", ":0"]  # its HTTP endpoints on a free port too
        scheduler = ["scheduler", "--host", "127.0.0.1", "--port", str(self.port), *http, *common]
        self.scheduler = self._start("scheduler", dask_command(*scheduler))
        worker = ["worker", self.address, "--nworkers", "1", "--nthreads", "1"]
        self.workers = [
            self._start(f"worker{i}", dask_command(*worker, "--name", f"w{i}", *common))
            for i in range(workers)
        ]
        self._wait_for(workers)

    def _start(self, name: str, argv: list[str]) -> subprocess.Popen:
        log = (self.logs / f"{name}.log").open("w")
        return subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=os.environ.copy())

    def _wait_for(self, workers: int) -> None:
        from distributed import Client  # noqa: PLC0415

        with Client(self.address, timeout="30s") as client:
            client.wait_for_workers(workers, timeout=60)

    def stop(self) -> None:
        for proc in [*self.workers, self.scheduler]:
            if proc.poll() is None:
                proc.terminate()
        for proc in [*self.workers, self.scheduler]:
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


@pytest.fixture
def local_dask(tmp_path):
    cluster = LocalDask(tmp_path)
    yield cluster
    cluster.stop()


def same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Equal case by case, to the bit, wall times aside."""
    columns = [c for c in a.columns if c != "wall_time"]
    pd.testing.assert_frame_equal(a[columns], b[columns], check_exact=True)


def sweep_cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "rail_abs_sim.sweep.cli", *args]


def sweep_on(
    spec: Path, out: Path, address: str, cases: int, env: dict[str, str] | None = None
) -> subprocess.Popen:
    """A sweep on the cluster at address, returned once `cases` cases are stored."""
    run = subprocess.Popen(
        sweep_cli(str(spec), "--out", str(out), "--scheduler", address, "--quiet"),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    deadline = time.monotonic() + 300
    while len(list((out / "cases").glob("*.json"))) < cases and time.monotonic() < deadline:
        time.sleep(0.05)
    return run


def test_a_real_cluster_the_embedded_one_and_a_serial_loop_agree_to_the_bit(tmp_path, local_dask):
    spec = write_sweep(tmp_path, SMALL)
    done = subprocess.run(
        sweep_cli(str(spec), "--out", str(tmp_path / "cluster"), "--scheduler",
                  local_dask.address, "--quiet"),
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    cluster = pd.read_parquet(tmp_path / "cluster" / "results.parquet")
    embedded = sweep.run(spec, tmp_path / "embedded", workers=2)
    serial = sweep.run(spec, serial=True)
    assert len(cluster) == len(serial) == 12
    same(cluster, serial)
    same(embedded, serial)


def test_a_worker_killed_mid_sweep_changes_nothing(tmp_path, local_dask):
    spec = write_sweep(tmp_path, BIGGER)
    out = tmp_path / "out"
    run = sweep_on(spec, out, local_dask.address, cases=2)
    local_dask.workers[0].kill()  # SIGKILL, mid-sweep
    _, err = run.communicate(timeout=600)
    assert run.returncode == 0, err
    assert local_dask.workers[0].poll() == -signal.SIGKILL
    result = pd.read_parquet(out / "results.parquet")
    assert len(result) == 16 and not result["error"].astype(bool).any()
    same(result, sweep.run(spec, serial=True))


def test_an_interrupted_sweep_keeps_its_cases_and_its_rerun_computes_the_rest(tmp_path):
    """Ctrl-C as a terminal sends it, to the whole process group (the embedded cluster's
    workers too): one line from the sweep, no worker's traceback, exit 130."""
    spec = write_sweep(tmp_path, BIGGER)
    out = tmp_path / "out"
    run = subprocess.Popen(
        sweep_cli(str(spec), "--out", str(out), "--workers", "2", "--quiet"),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + 300
    while len(list((out / "cases").glob("*.json"))) < 4 and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(run.pid, signal.SIGINT)
    _, err = run.communicate(timeout=120)
    assert run.returncode == 130, err
    # one line: no worker's traceback, nor its warning on the running cases the client cancels
    assert err.strip().splitlines() == ["sweep: interrupted; the finished cases are kept"], err
    kept = len(list((out / "cases").glob("*.json")))
    assert 4 <= kept < 16, kept
    again = subprocess.run(
        sweep_cli(str(spec), "--out", str(out), "--workers", "2", "--quiet"),
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert f"16 cases, {16 - kept} computed now" in again.stderr
    same(pd.read_parquet(out / "results.parquet"), sweep.run(spec, serial=True))


def test_a_dead_scheduler_stores_no_case_and_the_rerun_completes_the_table(tmp_path):
    """The scheduler SIGKILLed mid-sweep. The runs it had not finished are
    not results: none is stored, the sweep ends with exit 4 and one sentence, and a rerun on a
    new cluster computes exactly them, to a table equal to an undisturbed run's."""
    spec = write_sweep(tmp_path, BIGGER)
    out = tmp_path / "out"
    (tmp_path / "first").mkdir()
    cluster = LocalDask(tmp_path / "first", workers=1)
    try:
        run = sweep_on(spec, out, cluster.address, cases=2)
        cluster.scheduler.kill()  # SIGKILL, mid-sweep
        _, err = run.communicate(timeout=120)
    finally:
        cluster.stop()
    assert run.returncode == 4, err
    stored = [json.loads(p.read_text())["row"] for p in (out / "cases").glob("*.json")]
    assert 2 <= len(stored) < 16, len(stored)
    (line,) = err.strip().splitlines()  # one sentence, none of the client's reconnect lines
    assert line.startswith(f"sweep: the cluster did not run {16 - len(stored)} of 16 runs"), err
    assert not any(s.get("error") for s in stored), stored
    (tmp_path / "second").mkdir()
    cluster = LocalDask(tmp_path / "second", workers=2)
    try:
        rerun_completes(spec, out, cluster.address, len(stored))
    finally:
        cluster.stop()


def rerun_completes(spec: Path, out: Path, address: str, stored: int) -> None:
    """The sweep again on the cluster at address computes the 16 - stored runs not stored, to a
    table equal to an undisturbed (serial) run's."""
    again = subprocess.run(
        sweep_cli(str(spec), "--out", str(out), "--scheduler", address, "--quiet"),
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert f"16 cases, {16 - stored} computed now, 0 failed" in again.stderr
    same(pd.read_parquet(out / "results.parquet"), sweep.run(spec, serial=True))


def test_a_stopped_scheduler_ends_the_sweep_with_exit_4_and_the_rerun_completes_it(tmp_path):
    """The scheduler SIGSTOPped mid-sweep: its connection stays open and nothing answers. The
    client's look at it times out, the sweep ends with exit 4 naming the timeout, keeps what
    finished, and a rerun once it runs again computes the rest, to an undisturbed run's table."""
    spec = write_sweep(tmp_path, BIGGER)
    out = tmp_path / "out"
    cluster = LocalDask(tmp_path, workers=1)
    try:
        env = {**os.environ, "RAIL_ABS_CLUSTER_TIMEOUT": "5"}
        run = sweep_on(spec, out, cluster.address, cases=2, env=env)
        cluster.scheduler.send_signal(signal.SIGSTOP)
        try:
            _, err = run.communicate(timeout=120)
        finally:
            cluster.scheduler.send_signal(signal.SIGCONT)
        assert run.returncode == 4, err
        last = err.strip().splitlines()[-1]
        assert last.startswith("sweep: the cluster did not run")
        assert "did not answer within 5 s" in last
        stored = len(list((out / "cases").glob("*.json")))
        assert 2 <= stored < 16
        rerun_completes(spec, out, cluster.address, stored)
    finally:
        cluster.stop()


@pytest.mark.parametrize("server", ["http", "stopped"])
def test_a_scheduler_that_does_not_answer_at_the_start_is_exit_4_and_nothing_stored(
    tmp_path, server
):
    """A port that speaks HTTP, and a scheduler SIGSTOPped before the sweep: both accept the
    connection and never answer as Dask does (Client() alone waits forever on them). The
    sweep gives up after RAIL_ABS_CLUSTER_TIMEOUT s."""
    spec = write_sweep(tmp_path, SMALL)
    if server == "http":
        port = free_port()
        argv = [sys.executable, "-m", "http.server", str(port), "--bind", "127.0.0.1"]
        proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        address = f"tcp://127.0.0.1:{port}"
        wait_for_port(port)
    else:
        cluster = LocalDask(tmp_path, workers=1)
        proc, address = cluster.scheduler, cluster.address
        proc.send_signal(signal.SIGSTOP)
    try:
        done = subprocess.run(
            sweep_cli(str(spec), "--out", str(tmp_path / "out"), "--scheduler", address, "--quiet"),
            capture_output=True, text=True, timeout=120, check=False,
            env={**os.environ, "RAIL_ABS_CLUSTER_TIMEOUT": "3"},
        )  # fmt: skip
    finally:
        proc.send_signal(signal.SIGCONT)
        if server == "http":
            proc.kill()
            proc.wait()
        else:
            cluster.stop()
    assert done.returncode == 4, done.stderr
    assert done.stderr.strip().splitlines() == [
        f"sweep: the cluster did not run 12 of 12 runs (no Dask scheduler answered at {address}: "
        f"no answer within 3 s); each finished one is kept, and a rerun computes the rest"
    ]
    assert not list((tmp_path / "out").glob("cases/*.json"))


def wait_for_port(port: int) -> None:
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        with socket.socket() as sock:
            if sock.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    raise AssertionError(f"nothing listens on port {port}")


@pytest.mark.serial
@pytest.mark.parametrize("delay", [0.3, 0.7, 1.2])
def test_ctrl_c_while_the_tool_starts_is_one_line_and_exit_130(tmp_path, delay):
    """SIGINT to the installed console script while it still imports (pandas, Dask) or starts
    its cluster: one line and exit 130."""
    spec = write_sweep(tmp_path, BIGGER)
    out = tmp_path / "out"
    run = subprocess.Popen(
        [str(executable("rail_abs_sim", "sweep")), str(spec), "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    time.sleep(delay)
    run.send_signal(signal.SIGINT)
    _, err = run.communicate(timeout=120)
    assert run.returncode == 130, err
    assert err.strip().splitlines() in (
        ["sweep: interrupted while starting; nothing ran"],
        ["sweep: interrupted; the finished cases are kept"],
    ), err
