"""`--graph` runs each case through the ROS node graph (run_scenario, a domain of its
own) on the Dask workers: the contract check of a subset. Its rows equal the in-process ones
within 0.1 %, and carry the wall-clock metrics an in-process run has not."""

from __future__ import annotations

import math
import os
import subprocess
import tempfile
from pathlib import Path

import pytest

from rail_abs_sim import sweep
from rail_abs_sim.sweep.engine import CASE_FOLDERS

from .conftest import SMALL, write_sweep

pytestmark = [pytest.mark.graph, pytest.mark.slow]


def _dead_pid() -> int:
    """The pid of a process that has exited."""
    child = subprocess.Popen(["true"])
    child.wait()
    return child.pid


def test_a_graph_sweep_equals_the_in_process_one(tmp_path):
    doc = {**SMALL, "factors": {**SMALL["factors"], "initial.speed": [15.0]},
           "controllers": ["bang_bang"]}  # fmt: skip
    spec = write_sweep(tmp_path, doc)
    graph = sweep.run_spec(spec, tmp_path / "graph", workers=2, graph=True)
    assert graph.failed == 0, graph.frame["error"].tolist()
    library = sweep.run(spec, serial=True)
    assert len(graph.frame) == len(library) == 2
    # not vent_cycles: one cycle apart on this wheelset (docs/analysis.md, "in-process run")
    for metric in ("stopping_distance", "stopping_time", "max_slip", "wheel_lock_time_total"):
        for ours, theirs in zip(graph.frame[metric], library[metric], strict=True):
            assert math.isclose(ours, theirs, rel_tol=1e-3), (metric, ours, theirs)
    assert graph.frame["wall_latency_p50"].notna().all()  # the graph's own
    assert library["wall_latency_p50"].isna().all()


def test_a_failed_graph_case_keeps_its_node_logs_in_the_results_folder(tmp_path, monkeypatch):
    """A controller that exits mid-run fails its case; the case's run folder is temporary, so
    the nodes' logs are kept under DIR/logs/<key>, and its row's error cites them there. The
    case's folder is gone after it, and so is one that a killed worker left."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    gone = _dead_pid()
    left = tmp_path / "tmp" / CASE_FOLDERS / f"{gone}-abc"
    left.mkdir(parents=True)
    (left / "case.yaml").write_text("name: left\n")
    tests = Path(__file__).resolve().parents[1]
    monkeypatch.setenv(
        "PYTHONPATH", os.pathsep.join([str(tests), os.environ.get("PYTHONPATH", "")])
    )
    doc = {**SMALL, "factors": {"initial.speed": [15.0], "control.dt": [0.01]},
           "controllers": ["support.hostile:Exits"]}  # fmt: skip
    result = sweep.run_spec(write_sweep(tmp_path, doc), tmp_path / "out", serial=True, graph=True)
    (error,), (key,) = result.frame["error"], result.frame["key"]
    folder = tmp_path / "out" / "logs" / key
    assert error.startswith("run_scenario exit 3: ") and f"logs in {folder}" in error, error
    assert CASE_FOLDERS not in error  # no folder that is gone
    assert list((tmp_path / "tmp" / CASE_FOLDERS).iterdir()) == []
    assert {p.name for p in folder.iterdir()} >= {"controller.log", "plant.log", "recorder.log"}
    assert "running 'paper'" in (folder / "plant.log").read_text()
