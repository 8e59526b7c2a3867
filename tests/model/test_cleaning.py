"""Contaminated rail that the wheels clean (contamination.py, docs/model.md section
4.2): the law for one cell by hand, a sliding wheel's cells against a hand sum, the scenario
forms, the axles' order on the coach and the convergence with cell size."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rail_abs_sim.model.adhesion import CONDITIONS
from rail_abs_sim.model.contact import peak_point
from rail_abs_sim.model.contamination import CleaningParams, Contamination, Zone, cleaned_mu0
from rail_abs_sim.model.errors import ScenarioError
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import load_scenario, scenario_document, scenario_from_mapping
from rail_abs_sim.model.simulate import controller_input, load_controller, run

from .conftest import BASE, SCENARIOS, make_scenario

ZONE = {"from": 20.0, "to": 60.0, "level": "low", "cleaning": True}


def test_one_cell_by_hand():
    params = CleaningParams(cell=0.2, energy_scale=1.0e6, contact_width=0.012)
    cells = Contamination([Zone(10.0, 20.0, "low")], CONDITIONS, "wet", params)
    zone, cell = cells.locate(13.05)
    assert (zone, cell) == (0, 15)
    cells.deposit(0, zone, 0, cell, 1.0e4, 0.01)  # 10 kW for 10 ms by wheel 0, left rail
    energy = 1.0e4 * 0.01 / (0.012 * 0.2)  # eq (C2): 41 667 J/m^2
    mu0 = 0.08 + (1.0 - math.exp(-energy / 1.0e6)) * (0.30 - 0.08)  # eqs (C3)-(C4)
    assert cells.energy[0][0][15] == pytest.approx(energy, rel=1e-12)
    assert cells.mu0(0, 0, 15) == pytest.approx(mu0, rel=1e-12)
    assert cells.mu0(0, 1, 15) == 0.08  # the right rail is untouched
    assert cells.seen_mu0(1, 0, 0, 15) == cells.mu0(0, 0, 15)  # a wheel behind meets it
    assert cells.seen_mu0(0, 0, 0, 15) == 0.08  # its own cleaning lies behind the wheel
    assert cells.locate(9.99) == (-1, 0) and cells.locate(20.0) == (-1, 0)


def test_a_sliding_wheel_cleans_its_cells_as_the_law_says():
    """The paper's wheelset, braked to lock over a low zone, one sub-step per step: each cell's
    energy is the hand sum of |F_t| w h / (b L) over the steps the wheel spent in it."""
    scenario = make_scenario(
        adhesion={"condition": "wet", "contamination": {"zones": [ZONE]}},
        initial={"speed": 20.0, "lateral": "centred"},
    )
    plant = Plant.from_scenario(scenario)
    cells = plant.contamination
    assert cells is not None
    b, length = scenario.cleaning.contact_width, scenario.cleaning.cell
    by_hand = np.zeros(200)
    while plant.s < 60.0 and not plant.stopped:
        f, (zone, cell) = plant.forces[0], cells.locate(plant.s)
        if zone == 0:
            by_hand[cell] += math.hypot(f.fx_l, f.fy_l) * f.w_l * plant.dt / (b * length)
        plant.advance((scenario.p_emergency,))
    passed = by_hand > 0.0
    assert passed.sum() > 150  # the wheel slid over most of the zone's 200 cells
    model = np.array(cells.energy[0][0])
    np.testing.assert_allclose(model[passed], by_hand[passed], rtol=1e-12)
    cell = int(np.flatnonzero(passed)[100])
    expected = cleaned_mu0(by_hand[cell], 0.08, 0.30, scenario.cleaning.energy_scale)
    assert cells.mu0(0, 0, cell) == pytest.approx(expected, rel=1e-12)
    assert expected > 0.08 + 1e-3  # the light wheelset (6 kN a wheel) cleans a little


def test_a_zone_never_reached_changes_nothing_to_the_bit():
    plain = make_scenario()
    zoned = make_scenario(
        adhesion={"condition": "wet", "contamination": {"zones": [{**ZONE, "from": 4000.0,
                                                                   "to": 4100.0}]}},
    )  # fmt: skip
    a, b = run(plain), run(zoned)
    for name in ("t", "s", "v", "omega", "pressure", "slip_resultant"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_without_cleaning_the_cells_keep_their_level():
    scenario = make_scenario(
        adhesion={"condition": "wet", "contamination": {"zones": [{**ZONE, "cleaning": False}]}},
    )
    plant = Plant.from_scenario(scenario)
    while plant.s < 60.0 and not plant.stopped:
        plant.advance((scenario.p_emergency,))
    assert plant.contamination is not None
    assert not any(plant.contamination.energy[0][0])
    assert plant.contamination.profile(0, 0)[1] == [0.08] * 200


def test_scenario_forms_read_and_write_back():
    doc = {
        **BASE,
        "adhesion": {
            "condition": "dry",
            "contamination": {
                "cell": 0.1,
                "zones": [
                    {"from": 100.0, "to": 5000.0, "level": "low", "recovered": "wet"},  # high-low
                    {"from": 0.0, "to": 50.0, "level": "very_low"},  # low-high at 50 m
                    {"from": 60.0, "to": 100.0, "level": "low", "patch": 10.0, "gap": 5.0},
                ],
            },
        },
    }
    scenario = scenario_from_mapping(doc)
    spans = [(z.start, z.end) for z in scenario.contamination]
    assert spans[2:] == [(60.0, 70.0), (75.0, 85.0), (90.0, 100.0)]  # intermittent
    assert scenario_from_mapping(scenario_document(scenario)) == scenario
    assert CONDITIONS["very_low"].mu0 < CONDITIONS["low"].mu0


@pytest.mark.parametrize(
    ("contamination", "field"),
    [
        ({"zones": []}, "adhesion.contamination.zones"),
        ({"zones": [{**ZONE, "level": "mud"}]}, "adhesion.contamination.zones[0].level"),
        ({"zones": [{**ZONE, "to": 10.0}]}, "adhesion.contamination.zones[0].to"),
        ({"zones": [ZONE, {**ZONE, "from": 50.0, "to": 70.0}]}, "adhesion.contamination.zones"),
        ({"zones": [{**ZONE, "patch": 5.0}]}, "adhesion.contamination.zones[0]"),
        ({"zones": [ZONE], "cell": 0.0}, "adhesion.contamination.cell"),
        ({"zones": [{**ZONE, "cleaning": "yes"}]}, "adhesion.contamination.zones[0].cleaning"),
        (
            {"zones": [{**ZONE, "level": "wet", "recovered": "low"}]},
            "adhesion.contamination.zones.recovered",
        ),
    ],
)
def test_bad_contamination_is_named(contamination, field):
    with pytest.raises(ScenarioError) as err:
        make_scenario(adhesion={"condition": "wet", "contamination": contamination})
    assert err.value.field == field


def _axle_adhesion(scenario):
    """Each axle's mean available adhesion while the coach brakes inside the zone."""
    plant = Plant.from_scenario(scenario)
    controller = load_controller("rule_based", 4, dict(scenario.controller_params))
    zone, samples = scenario.contamination[0], []
    while not plant.stopped and plant.t < scenario.end.t_max:
        demand = scenario.demand_at(plant.t, plant.s)[2]
        truth = plant.truth()
        if plant.V > 1.0 and zone.start + 12.0 < plant.s < zone.end - 12.0:
            samples.append(np.add(truth.mu_available_left, truth.mu_available_right) / 2)
        out = controller.step(controller_input(plant, demand))
        plant.advance([min(max(p, 0.0), demand) for p in out.pressure], out.mode, demand)
    return np.mean(samples, axis=0)


@pytest.mark.slow
def test_on_the_coach_the_leading_axle_meets_the_worst_rail_and_the_trailing_the_best():
    scenario = load_scenario(SCENARIOS / "coach_contaminated_160.yaml")
    mean = _axle_adhesion(scenario)
    assert list(mean) == sorted(mean)  # axle 1 lowest, axle 4 highest
    # the low level's peak uncleaned, at its highest in the zone (5 m/s, 52 kN): the leading
    # axle brakes below it, the trailing one on rail cleaned above it
    uncleaned, _ = peak_point("polach", CONDITIONS["low"], 5.0, 52_000.0, scenario.params.f11)
    assert mean[0] < uncleaned < mean[3]


@pytest.mark.slow
def test_halving_the_cells_changes_the_stop_by_less_than_half_a_percent():
    scenario = load_scenario(SCENARIOS / "coach_contaminated_160.yaml")
    coarse = run(scenario)
    fine = run(scenario.replace(cleaning=CleaningParams(cell=scenario.cleaning.cell / 2)))
    assert coarse.end_reason == fine.end_reason == "stopped"
    assert fine.stopping_distance == pytest.approx(coarse.stopping_distance, rel=0.005)
