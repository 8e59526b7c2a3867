"""A scenario's controller_failure: the unit fails at a time and its fail-safe, the
driver's demand on every axle, brakes from then on; recorded as AbsStatus.FAULT_FAILED in
process and through the graph, and measured as controller_fault_time."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from rail_abs_controller.api import FAULT_FAILED
from rail_abs_msgs.msg import AbsStatus
from rail_abs_sim.analysis.in_process import record_run
from rail_abs_sim.analysis.metrics import ABS, COMMAND, DEMAND, compute_metrics, stamps
from rail_abs_sim.bag import read_bag
from rail_abs_sim.model.errors import ScenarioError
from rail_abs_sim.model.scenario import scenario_document, scenario_from_mapping
from rail_abs_sim.runner import EXIT_FALLBACK
from support.graph_run import SCENARIOS, run_graph

FAILS_AT = 3.0  # (s)


def _failing(**changes) -> dict:
    document = yaml.safe_load((SCENARIOS / "coach_emergency_160.yaml").read_text())
    document["control"] = {"dt": 0.01, "max_substep": 0.001}
    document["initial"]["speed"] = 22.2222  # 80 km/h: the low stretch from 150 m is reached
    document["controller_failure"] = {"time": FAILS_AT, **changes}
    return document


def test_the_code_is_the_messages():
    assert AbsStatus.FAULT_FAILED == FAULT_FAILED


def test_a_failed_unit_answers_the_demand_from_its_failure_on():
    scenario = scenario_from_mapping(_failing())
    assert scenario_from_mapping(scenario_document(scenario)) == scenario  # written back
    _, bag = record_run(scenario)
    status, command = bag[ABS], bag[COMMAND]
    t = stamps(status)
    after = t >= FAILS_AT
    assert np.all(np.asarray(status["fault"])[after] == FAULT_FAILED)
    assert np.all(np.asarray(status["fault"])[~after] == 0)
    demand = np.interp(stamps(command), stamps(bag[DEMAND]), np.asarray(bag[DEMAND]["pressure"]))
    pressure = np.asarray(command["pressure"])[stamps(command) >= FAILS_AT]
    assert np.allclose(pressure, demand[stamps(command) >= FAILS_AT][:, None])
    report = compute_metrics(bag)
    stopped = report.value("stopping_time") + report.value("brake_onset_time")
    assert report.value("controller_fault_time") == pytest.approx(stopped - FAILS_AT, abs=0.05)
    assert report.value("wheel_lock_events") > 0  # on the low stretch, with the WSP gone


@pytest.mark.parametrize(
    ("changes", "field"),
    [({"time": -1.0}, "controller_failure.time"), ({"at": 2.0}, "controller_failure.at")],
)
def test_a_bad_failure_is_named(changes, field):
    document = _failing()
    document["controller_failure"] = changes
    with pytest.raises(ScenarioError) as err:
        scenario_from_mapping(document)
    assert err.value.field == field


@pytest.mark.graph
@pytest.mark.slow
def test_through_the_graph_the_host_fails_the_same_and_the_runner_says_so(tmp_path):
    path = tmp_path / "failing.yaml"
    path.write_text(yaml.safe_dump(_failing(), sort_keys=False))
    done = run_graph(str(path), tmp_path / "run")
    assert done.returncode == EXIT_FALLBACK, done.stderr[-2000:]
    bag = read_bag(tmp_path / "run" / "bag")
    status = bag[ABS]
    after = stamps(status) >= FAILS_AT
    assert np.all(np.asarray(status["fault"])[after] == FAULT_FAILED)
    assert np.all(np.asarray(status["fault"])[~after] == 0)
    _, library = record_run(scenario_from_mapping(_failing()))
    ours, theirs = compute_metrics(bag), compute_metrics(library)
    for metric in ("stopping_distance", "controller_fault_time", "wheel_lock_time_total"):
        assert math.isclose(ours.value(metric), theirs.value(metric), rel_tol=1e-3), metric
