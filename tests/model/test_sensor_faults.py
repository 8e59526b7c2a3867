"""Axle speed sensor faults from the scenario (sensors.faults; docs/model.md
section 9): stuck, zero (a cable break), intermittent and a noise burst, per axle, from a time
or a position; the sensor does not flag them, TruthState.sensor_fault records them."""

from __future__ import annotations

import numpy as np
import pytest

from rail_abs_sim.analysis.in_process import record_run
from rail_abs_sim.analysis.metrics import compute_metrics
from rail_abs_sim.model.errors import ScenarioError
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import scenario_document, scenario_from_mapping
from rail_abs_sim.run_report import not_reached, summary_table

from .conftest import BASE, make_scenario

COAST = {
    "p_full_service": 3.0e5,
    "p_emergency": 4.0e5,
    "steps": [{"time": 1.0, "demand": 0.5, "emergency": False}],
}


def run_faults(faults: list[dict], steps: int = 300) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(truth axle speed, reading, fault code) per 10 ms step of the coach braking gently."""
    scenario = make_scenario(
        vehicle={"preset": "coach", "overrides": {}},
        initial={"speed": 27.78, "lateral": "centred"},
        driver=COAST,
        control={"dt": 0.01, "max_substep": 0.001},
        sensors={"faults": faults},
    )
    plant = Plant.from_scenario(scenario)
    true, read, codes = [], [], []
    for _ in range(steps):
        plant.advance((0.0,) * 4)
        sample, truth = plant.sensor_sample, plant.truth()
        assert all(sample.valid)  # the sensor flags none of them
        true.append(plant.axle_omega())
        read.append(sample.axle_speed)
        codes.append(truth.sensor_fault)
    return np.array(true), np.array(read), np.array(codes)


def test_each_fault_acts_on_its_axle_in_its_span_and_is_recorded():
    faults = [
        {"axle": 1, "kind": "stuck", "time": 1.5},
        {"axle": 2, "kind": "zero", "position": 50.0, "until": 60.0},
        {"axle": 3, "kind": "intermittent", "time": 0.5, "until": 2.5, "probability": 0.3},
        {"axle": 0, "kind": "noise", "time": 2.0, "until": 2.5, "std": 5.0},
    ]
    true, read, codes = run_faults(faults)
    t = 0.01 * np.arange(1, len(true) + 1)
    stuck = t >= 1.5
    assert np.all(read[stuck, 1] == read[np.argmax(stuck), 1])  # held at its onset's reading
    assert np.all(codes[stuck, 1] == 1) and np.all(codes[~stuck, 1] == 0)
    assert np.all(read[~stuck, 1] == true[~stuck, 1])
    assert true[-1, 1] < read[-1, 1] - 1.0  # the axle slowed, the reading did not
    broken = codes[:, 2] == 2
    assert broken.any() and np.all(read[broken, 2] == 0.0)
    assert np.all(read[~broken, 2] == true[~broken, 2])
    lost = (codes[:, 3] == 3) & (read[:, 3] == 0.0)
    window = (t >= 0.5) & (t < 2.5)
    assert np.all((codes[:, 3] == 3) == window)
    assert 0.15 < lost.sum() / window.sum() < 0.45  # probability 0.3 over 200 samples
    burst = (t >= 2.0) & (t < 2.5)
    assert np.std(read[burst, 0] - true[burst, 0]) == pytest.approx(5.0, rel=0.3)
    assert np.all(read[~burst, 0] == true[~burst, 0])


def test_faults_are_seeded_and_repeatable():
    faults = [{"axle": 0, "kind": "noise", "time": 0.5, "std": 2.0}]
    assert np.array_equal(run_faults(faults, 100)[1], run_faults(faults, 100)[1])


def test_a_scenario_with_faults_writes_out_and_reads_back_the_same():
    doc = {
        **BASE,
        "vehicle": {"preset": "coach", "overrides": {}},
        "sensors": {
            "faults": [
                {"axle": 2, "kind": "stuck", "position": 300.0},
                {"axle": 0, "kind": "intermittent", "time": 1.0, "until": 3.0, "probability": 0.2},
            ]
        },
    }
    scenario = scenario_from_mapping(doc)
    assert scenario_from_mapping(scenario_document(scenario)) == scenario


@pytest.mark.parametrize(
    ("fault", "field"),
    [
        ({"axle": 4, "kind": "stuck", "time": 1.0}, "sensors.faults[0].axle"),
        ({"axle": 0, "kind": "melted", "time": 1.0}, "sensors.faults[0].kind"),
        ({"axle": 0, "kind": "zero"}, "sensors.faults[0]"),
        ({"axle": 0, "kind": "zero", "time": 2.0, "until": 1.0}, "sensors.faults[0].until"),
        ({"axle": 0, "kind": "intermittent", "time": 0.0, "probability": 2}, "probability"),
    ],
)
def test_a_bad_fault_is_refused_with_its_field_named(fault, field):
    with pytest.raises(ScenarioError, match=field.replace("[", r"\[").replace("]", r"\]")):
        make_scenario(vehicle={"preset": "coach", "overrides": {}}, sensors={"faults": [fault]})


@pytest.mark.parametrize(
    ("fields", "field"),
    [
        ({"sensors": {"faults": [{"axle": 0, "kind": "zero", "time": 30.0}]},
          "end": {"t_max": 30.0}}, "sensors.faults[0].time"),
        ({"sensors": {"faults": [{"axle": 0, "kind": "zero", "position": 900.0}]},
          "end": {"t_max": 60.0, "distance": 800.0}}, "sensors.faults[0].position"),
        ({"controller_failure": {"time": 75.0}, "end": {"t_max": 60.0}},
         "controller_failure.time"),
    ],
)  # fmt: skip
def test_a_fault_or_failure_that_can_never_act_is_refused(fields, field):
    """Past the run's end (t_max, or the distance it ends at), nothing acts: bad input."""
    pattern = field.replace("[", r"\[").replace("]", r"\]") + r" = .* the run ends before it acts"
    with pytest.raises(ScenarioError, match=pattern):
        make_scenario(vehicle={"preset": "coach", "overrides": {}}, **fields)


def test_a_fault_the_run_ended_before_is_named_in_its_summary():
    """A train at rest before a fault's time or position, or the unit's failure: each is named
    in the run's summary as not reached; a fault that acted is not."""
    faults = [
        {"axle": 0, "kind": "noise", "std": 1.0, "time": 1.0, "until": 2.0},
        {"axle": 0, "kind": "zero", "time": 50.0},
        {"axle": 0, "kind": "stuck", "position": 5000.0},
    ]
    scenario = make_scenario(
        sensors={"faults": faults}, controller_failure={"time": 55.0}, end={"t_max": 60.0}
    )
    _, bag = record_run(scenario)
    missed = not_reached(scenario, bag)
    assert [m.split(" (")[0] for m in missed] == [
        "sensors.faults[1]",
        "sensors.faults[2]",
        "controller_failure",
    ]
    assert "from time 50 s): the run ended at time" in missed[0]
    assert "from position 5000 m): the run ended at position" in missed[1]
    table = summary_table(compute_metrics(bag), scenario.name, missed)
    assert table.count("| not reached |") == 3
