"""Hostile controller plugins through the graph: every fault is in the bag, the stop ends on the
driver's demand, and run_scenario's exit says so."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from rail_abs_msgs.msg import AbsStatus
from rail_abs_sim.bag import read_bag
from rail_abs_sim.runner import EXIT_BAD_INPUT, EXIT_CONTROLLER_DIED, EXIT_FALLBACK, EXIT_OK
from rail_abs_sim.supervision import COMMAND_REJECTED, STALE_COMMAND
from support.graph_run import GRAPH_DT, SCENARIOS, explain, run_graph

pytestmark = [pytest.mark.graph, pytest.mark.slow]

TESTS = Path(__file__).resolve().parents[1]
WITH_SUPPORT = {"PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
WALL_TIMES: dict[str, float] = {}  # per plugin, printed for the closing note; never asserted


def scenario_with(tmp_path: Path, plugin: str) -> Path:
    scenario = yaml.safe_load((SCENARIOS / "paper.yaml").read_text())
    scenario["controller"] = {"name": f"support.hostile:{plugin}"}
    path = tmp_path / f"{plugin}.yaml"
    path.write_text(yaml.safe_dump(scenario))
    return path


def run_hostile(tmp_path: Path, plugin: str, *extra: str):
    start = time.monotonic()
    result = run_graph(
        str(scenario_with(tmp_path, plugin)), tmp_path / "run", "--dt", str(GRAPH_DT), *extra,
        env_extra=WITH_SUPPORT,
    )  # fmt: skip
    WALL_TIMES[plugin] = time.monotonic() - start
    print(f"{plugin}: rc {result.returncode}, {WALL_TIMES[plugin]:.1f} s of wall time")
    return result


def events_of(bag, kind: int) -> list[dict]:
    return [
        e for events in bag["/rail/brake/status"]["events"] for e in events if e["kind"] == kind
    ]


def assert_stopped_on_the_demand(bag, from_t: float = 2.0) -> None:
    """The stop completed, and from the fault on every valve followed the driver's demand."""
    state = bag["/rail/truth/state"]
    assert state["v"][-1] == 0.0, "the train did not stop"
    assert bag["/rail/sim/status"]["end_reason"][-1] == 1  # END_STOPPED
    brake = bag["/rail/brake/status"]
    after = brake.t >= from_t + 0.15  # past the stale timeout and the valve's dead time
    np.testing.assert_allclose(
        brake["pressure_command"][after][:, 0], brake["demand_pressure"][after]
    )


@pytest.mark.parametrize(
    ("plugin", "fault"),
    [("Raises", AbsStatus.FAULT_RAISED), ("OutOfMemory", AbsStatus.FAULT_RAISED),
     ("NotAnOutput", AbsStatus.FAULT_RAISED), ("Slow", AbsStatus.FAULT_OVERRUN)],
)  # fmt: skip
def test_a_plugin_that_fails_is_answered_for_with_the_demand_and_the_fault_recorded(
    plugin, fault, tmp_path
):
    result = run_hostile(tmp_path, plugin)
    assert result.returncode == EXIT_FALLBACK, result.stderr + explain(tmp_path / "run")
    bag = read_bag(tmp_path / "run" / "bag")
    status = bag["/rail/abs/status"]
    faults = np.asarray(status["fault"])
    first = int(np.flatnonzero(faults != 0)[0])
    assert faults[first] == fault
    assert status.t[first] == pytest.approx(2.0)
    assert (faults[first:] != 0).all(), "every answer after the fault is the host's"
    assert_stopped_on_the_demand(bag)
    assert "controller fault" in result.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["fallbacks"][0]["first_t"] == pytest.approx(2.0)
    assert "Faults and fallbacks" in (tmp_path / "run" / "summary.md").read_text()


@pytest.mark.parametrize(
    ("plugin", "reason"),
    [("AnswersNaN", "not finite"), ("Negative", "negative"),
     ("WrongLength", "2 pressures for 1 axle"), ("UnknownMode", "mode[0] = 99 is unknown")],
)  # fmt: skip
def test_an_impossible_command_is_refused_the_valve_follows_the_demand(plugin, reason, tmp_path):
    result = run_hostile(tmp_path, plugin)
    assert result.returncode == EXIT_FALLBACK, result.stderr + explain(tmp_path / "run")
    bag = read_bag(tmp_path / "run" / "bag")
    refused = events_of(bag, COMMAND_REJECTED)
    assert len(refused) == 1  # one event for the burst
    assert reason in refused[0]["detail"]
    assert bag["/rail/brake/status"]["commands_rejected"][-1] > 1000
    assert not events_of(bag, STALE_COMMAND), "a refused command is no stale one"
    assert_stopped_on_the_demand(bag)
    assert "commands refused" in result.stderr


def test_allow_fallback_accepts_the_run_and_still_names_the_fault(tmp_path):
    result = run_hostile(tmp_path, "Negative", "--allow-fallback")
    assert result.returncode == EXIT_OK, result.stderr + explain(tmp_path / "run")
    assert "commands refused" in result.stderr


def test_a_plugin_that_hangs_is_covered_by_the_supervision(tmp_path):
    result = run_hostile(tmp_path, "Hangs")
    assert result.returncode == EXIT_FALLBACK, result.stderr + explain(tmp_path / "run")
    bag = read_bag(tmp_path / "run" / "bag")
    assert events_of(bag, STALE_COMMAND)
    assert_stopped_on_the_demand(bag)
    assert "states the controller did not answer" in result.stderr


def test_a_plugin_that_exits_is_a_dead_controller(tmp_path):
    result = run_hostile(tmp_path, "Exits")
    assert result.returncode == EXIT_CONTROLLER_DIED, result.stderr + explain(tmp_path / "run")
    bag = read_bag(tmp_path / "run" / "bag")
    assert events_of(bag, STALE_COMMAND)
    assert_stopped_on_the_demand(bag)
    assert "controller died mid-run (exit 7)" in result.stderr


@pytest.mark.parametrize(
    ("plugin", "says"),
    [("BadConstructor", "constructor raised RuntimeError('hostile constructor')"),
     ("ClashingParameter", None)],
)  # fmt: skip
def test_a_plugin_that_cannot_start_is_refused_before_anything_starts(plugin, says, tmp_path):
    result = run_hostile(tmp_path, plugin)
    if says is None:  # its parameter is params.wheel_radius, the host's wheel_radius apart
        assert result.returncode == EXIT_OK, result.stderr + explain(tmp_path / "run")
        return
    assert result.returncode == EXIT_BAD_INPUT, result.stderr
    assert says in result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "run").exists()
