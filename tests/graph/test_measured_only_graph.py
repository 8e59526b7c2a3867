"""Through the ROS graph: rule_based measured-only on the coach (truth_inputs false:
the host never subscribes to the truth state), with sensor faults and with the contaminated
rail the wheels clean."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from rail_abs_controller.api import MODE_VENT
from rail_abs_sim.analysis.metrics import compute_metrics
from rail_abs_sim.bag import read_bag
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.model.simulate import run as run_in_process
from rail_abs_sim.supervision import supervised_valve
from support.graph_run import SCENARIOS, explain, run_graph

pytestmark = [pytest.mark.graph, pytest.mark.slow]

STUCK_AT, BREAK_AT, INTERMITTENT_AT, NOISE_AT = 2.0, 5.0, 8.0, 11.0  # (s)


def test_each_sensor_fault_on_the_coach_measured_only(tmp_path):
    """From 100 km/h on wet rail, one fault after the other: the second axle's sensor sticks at
    2 s, the third's cable breaks at 5 s, the first's drops out intermittently from 8 s, the
    fourth's bursts into noise from 11 s. None makes the unit vent an axle or release a brake.
    The break is found at its own sample (within one 10 ms period), the stuck sensor after
    stuck_time (0.3 s) within a period, the intermittent one and the noise within 0.5 s; the
    faults and the findings are in the bag, and the stop completes with every node well."""
    doc = yaml.safe_load((SCENARIOS / "coach_contaminated_160.yaml").read_text())
    doc["adhesion"] = {"condition": "wet"}
    doc["initial"]["speed"] = 27.7778  # 100 km/h
    doc["sensors"]["faults"] = [
        {"axle": 1, "kind": "stuck", "time": STUCK_AT},
        {"axle": 2, "kind": "zero", "time": BREAK_AT},
        {"axle": 0, "kind": "intermittent", "time": INTERMITTENT_AT, "probability": 0.2},
        {"axle": 3, "kind": "noise", "time": NOISE_AT, "std": 5.0},
    ]
    path = tmp_path / "faults.yaml"
    path.write_text(yaml.safe_dump(doc))
    result = run_graph(str(path), tmp_path / "run")
    assert result.returncode == 0, result.stderr + explain(tmp_path / "run")
    bag = read_bag(tmp_path / "run" / "bag")
    truth, status = bag["/rail/truth/state"], bag["/rail/abs/status"]
    command = bag["/rail/brake/command"]
    assert truth["v"][-1] == 0.0  # the stop completes
    stamps, found = status["header.stamp"], status["sensor_fault"]
    first = {axle: stamps[np.argmax(found[:, axle])] for axle in range(4)}
    assert found[-1].all()  # each latched
    assert STUCK_AT + 0.3 - 1e-9 <= first[1] <= STUCK_AT + 0.31 + 1e-9
    assert first[2] == pytest.approx(BREAK_AT, abs=1e-6)  # the sample of the break itself
    assert INTERMITTENT_AT - 1e-9 <= first[0] <= INTERMITTENT_AT + 0.5
    assert NOISE_AT - 1e-9 <= first[3] <= NOISE_AT + 0.5
    assert not (command["mode"] == MODE_VENT).any()  # no axle vented, before or after
    demand = bag["/rail/brake/demand"]["pressure"][-1]
    braking = command["header.stamp"] >= 1.0
    assert np.all(command["pressure"][braking] == demand)  # every valve at the demand
    codes = truth["sensor_fault"]
    assert codes[truth["header.stamp"] >= NOISE_AT - 1e-9].all()  # every fault recorded
    report = compute_metrics(bag)
    assert report.value("sensor_fault_events") == 4
    summary = (tmp_path / "run" / "summary.md").read_text()
    assert "messages_lost | 0" in summary


def test_the_contaminated_coach_stop_through_the_graph_equals_the_library(tmp_path):
    """coach_contaminated_160 (low zone the wheels clean, measured-only WSP, toothed wheels):
    the graph's stop equals the in-process one within 0.1 %, no axle locks above the cut-out."""
    result = run_graph("coach_contaminated_160.yaml", tmp_path / "run", timeout=600.0)
    assert result.returncode == 0, result.stderr + explain(tmp_path / "run")
    bag = read_bag(tmp_path / "run" / "bag")
    report = compute_metrics(bag)
    scenario = load_scenario(SCENARIOS / "coach_contaminated_160.yaml")
    library = run_in_process(scenario, valve=supervised_valve(scenario.params.n_axles))
    assert report.value("stopping_distance") == pytest.approx(library.stopping_distance, rel=1e-3)
    truth = bag["/rail/truth/state"]
    wheel = 0.5 * (truth["omega_left"] + truth["omega_right"]) * scenario.params.r0
    above = truth["v"] > scenario.controller_params["cutout_speed"]
    assert not (wheel[above] < 0.2 * truth["v"][above, None]).any()
