"""The shipped scenarios through the graph, analysed from their bags; bad commands end to end."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from rail_abs_controller.api import MODE_APPLY, Controller, ControllerInput, ControllerOutput
from rail_abs_sim.analysis.metrics import compute_metrics
from rail_abs_sim.bag import read_bag
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.model.simulate import run as run_in_process
from rail_abs_sim.runner import EXIT_FALLBACK
from rail_abs_sim.supervision import COMMAND_CLAMPED, COMMAND_REJECTED, supervised_valve
from support.graph_run import GRAPH_DT, SCENARIOS, explain, run_graph

pytestmark = [pytest.mark.graph, pytest.mark.slow]


@pytest.mark.parametrize(
    "name",
    ["gradient_curve", "low_adhesion_patch", "abs_off", "coach_emergency_160", "coach_curve"],
)
def test_shipped_scenario_through_the_graph(name, tmp_path):
    result = run_graph(f"{name}.yaml", tmp_path / "run", "--dt", str(GRAPH_DT))
    assert result.returncode == 0, result.stderr + explain(tmp_path / "run")
    bag = read_bag(tmp_path / "run" / "bag")
    report = compute_metrics(bag)
    assert report.value("messages_lost") == 0
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    valve = supervised_valve(scenario.params.n_axles, valve_type=scenario.params.valve_type)
    library = run_in_process(scenario, dt=GRAPH_DT, valve=valve)
    assert report.value("stopping_distance") == pytest.approx(library.stopping_distance, rel=1e-3)
    state = bag["/rail/truth/state"]
    stopped = np.minimum(np.abs(state["omega_left"]), np.abs(state["omega_right"])) <= 0.1
    locked = stopped & (state["v"] > 0.5)[:, None]  # per axle, as the analysis counts locks
    assert (report.value("wheel_lock_events") > 0) == bool(locked.any())
    if scenario.controller is not None:  # the ABS keeps every wheel turning above its cut-out
        cutout = scenario.controller_params.get("cutout_speed", 1.0)
        assert not (locked & (state["v"] > cutout)[:, None]).any()
    if name == "coach_curve":  # the curve puts the leading axles on their outer flanges
        assert report.value("flange_contact_time") > 5.0
        assert 0.0 < report.value("nadal_margin") < state["nadal_limit"][0]


class BadCommands(Controller):
    """Sends NaN during [2, 2.5) s and twice the demand during [4, 4.5) s; the demand otherwise."""

    NAME = "bad_commands"
    PARAMETERS: dict = {}  # noqa: RUF012

    def step(self, inp: ControllerInput) -> ControllerOutput:
        pressure = inp.demand_pressure
        if 2.0 <= inp.t < 2.5:
            pressure = float("nan")
        elif 4.0 <= inp.t < 4.5:
            pressure = 2.0 * inp.demand_pressure
        return ControllerOutput((pressure,), (MODE_APPLY,), inp.slip_resultant, True)


def test_bad_commands_are_refused_or_clamped_counted_and_recorded(tmp_path):
    scenario = yaml.safe_load((SCENARIOS / "paper.yaml").read_text())
    scenario["controller"] = {"name": f"{__name__}:BadCommands"}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(scenario))
    tests = str(Path(__file__).parents[1])
    extra = {
        "PYTHONPATH": os.pathsep.join(
            [str(Path(__file__).parent), tests, os.environ.get("PYTHONPATH", "")]
        )
    }
    result = run_graph(str(path), tmp_path / "run", "--dt", str(GRAPH_DT), env_extra=extra)
    assert result.returncode == EXIT_FALLBACK, result.stderr + explain(tmp_path / "run")
    assert "commands refused, valves at the demand: 50 from t = 2.000 s" in result.stderr
    brake = read_bag(tmp_path / "run" / "bag")["/rail/brake/status"]
    assert brake["commands_rejected"][-1] == 50  # 0.5 s at 100 Hz
    assert brake["commands_clamped"][-1] == 50
    kinds = [e["kind"] for events in brake["events"] for e in events]
    assert kinds.count(COMMAND_REJECTED) == 1  # one event per burst
    assert kinds.count(COMMAND_CLAMPED) == 1
    demand = brake["demand_pressure"]
    assert np.all(brake["pressure_command"][:, 0] <= demand + 1e-9), "a command above the demand"
    assert np.all(np.isfinite(brake["pressure_command"]))
    log = (tmp_path / "run" / "logs" / "plant.log").read_text()
    assert log.count("refused command") == 1, "a burst must be logged once"


def test_a_sensor_fault_reaches_the_bag_and_the_report(tmp_path):
    """The paper's run with its axle speed sensor stuck from 3 s: the plant node's AxleSpeed
    holds the reading, TruthState.sensor_fault records the fault, the report counts it. The
    bang-bang controller acts on the truth creepage, so the stop is the paper's. A second fault,
    set after the train is at rest, is named as not reached on stderr and in the summary."""
    scenario = yaml.safe_load((SCENARIOS / "paper.yaml").read_text())
    late = {"axle": 0, "kind": "zero", "time": 50.0}
    scenario["sensors"] = {"faults": [{"axle": 0, "kind": "stuck", "time": 3.0}, late]}
    path = tmp_path / "stuck.yaml"
    path.write_text(yaml.safe_dump(scenario))
    result = run_graph(str(path), tmp_path / "run", "--dt", str(GRAPH_DT))
    assert result.returncode == 0, result.stderr + explain(tmp_path / "run")
    missed = "sensors.faults[1] (zero, axle 0, from time 50 s): the run ended at time"
    assert f"run_scenario: not reached, {missed}" in result.stderr
    assert f"| not reached | {missed}" in (tmp_path / "run" / "summary.md").read_text()
    bag = read_bag(tmp_path / "run" / "bag")
    truth, sensors = bag["/rail/truth/state"], bag["/rail/sensors/axle_speed"]
    faulted = truth["header.stamp"] >= 3.0 - 1e-9
    assert np.all(truth["sensor_fault"][faulted, 0] == 1)
    assert np.all(truth["sensor_fault"][~faulted, 0] == 0)
    held = sensors["axle_speed"][sensors["header.stamp"] >= 3.0 - 1e-9, 0]
    assert held.size > 100 and np.all(held == held[0])
    report = compute_metrics(bag)
    assert report.value("sensor_fault_events") == 1
    spin = 0.5 * (truth["omega_left"][:, 0] + truth["omega_right"][:, 0])
    moving = truth["v"] > 0.5
    assert report.value("axle_speed_error_max") == pytest.approx(
        float(np.max(np.abs(held[0] - spin[faulted & moving]))), rel=1e-9
    )
    assert report.value("sensor_fault_time") == pytest.approx(
        report.value("run_duration") - 3.0, abs=0.02
    )
    library = run_in_process(load_scenario(path), dt=GRAPH_DT, valve=supervised_valve(1))
    assert report.value("stopping_distance") == pytest.approx(library.stopping_distance, rel=1e-3)
