"""Tier 1: the vehicle structure (model/vehicle.py) against hand calculations.

The hand calculation of the coach at 1.2 m/s^2 (docs/model.md section 5.2), every axle braking
alike, with the preset's data: body 28 800 kg at 1.75 m, pivots at 0.55 m and 19 m apart, bogie
frames 3 700 kg at 0.60 m, wheelsets 1 600 kg at 0.46 m, wheelbase 2.56 m.
- Body pitch: 28 800 x 1.2 x (1.75 - 0.55) / 19 = 2 182.7 N more on the front pivot, less on the
  rear, half of it on each of the bogie's axles: 1 091.4 N.
- Each bogie brakes 2 x 10 650 x 1.2 = 25 560 N at rail level; its own mass with its wheelsets,
  6 900 kg, takes 8 280 N of it, so 17 280 N pass through the pivot at 0.55 m. Its pitch moment:
  17 280 x 0.55 + 3 700 x 1.2 x 0.60 + 2 x 1 600 x 1.2 x 0.46 = 13 934.4 N m, over 2.56 m:
  5 443.1 N from its trailing axle to its leading one.
- Axles, front to rear: +6 534.5, -4 351.8, +4 351.8, -6 534.5 N.
"""

from __future__ import annotations

import math

import pytest

from rail_abs_sim.model.errors import ParameterError
from rail_abs_sim.model.params import preset
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.model.vehicle import (
    apply_transfer,
    axle_load_changes,
    axle_positions,
    load_transfer_matrix,
)
from rail_abs_sim.model.wheelset import longitudinal_force

from .conftest import SCENARIOS, make_scenario

COACH = preset("coach")
HAND = (6534.5, -4351.8, 4351.8, -6534.5)  # the module docstring's hand calculation (N)


def braking_forces(decel: float) -> list[float]:
    """Each axle's longitudinal creep force for a deceleration, every axle braking alike (N)."""
    return [-COACH.axle_mass * decel] * COACH.n_axles


def test_the_coach_is_four_axles_on_two_bogies_of_the_uic_z1():
    assert (COACH.n_bogies, COACH.axles_per_bogie, COACH.n_axles) == (2, 2, 4)
    assert COACH.vehicle_mass == pytest.approx(42600.0)
    assert axle_positions(COACH) == pytest.approx([10.78, 8.22, -8.22, -10.78])


def test_the_coachs_axle_loads_at_1_2_m_s2_match_the_hand_calculation():
    changes = axle_load_changes(COACH, braking_forces(1.2))
    for got, hand in zip(changes, HAND, strict=True):
        assert got == pytest.approx(hand, abs=0.05)  # the hand figures' last digit
        assert COACH.axle_load + got == pytest.approx(COACH.axle_load + hand, rel=1e-3)
    assert sum(COACH.axle_load + c for c in changes) == pytest.approx(COACH.vehicle_mass * 9.81)


def test_the_loads_sum_to_the_weight_whatever_the_forces_on_each_axle():
    changes = axle_load_changes(COACH, [-9000.0, -14000.0, -3000.0, 2000.0])
    assert sum(changes) == pytest.approx(0.0, abs=1e-9)
    assert changes[0] > 0.0  # the leading axle gains in braking


def test_a_coasting_vehicle_moves_no_load_and_traction_moves_it_rearwards():
    assert axle_load_changes(COACH, [0.0] * 4) == [0.0] * 4
    traction = axle_load_changes(COACH, [5000.0] * 4)
    assert traction[0] < 0.0 < traction[3]


def test_the_lrv_bogie_moves_far_less_load_than_one_rigid_body_over_its_wheelbase():
    """Far less than the whole 20 t at 1.2 m over the 1.8 m wheelbase, 14.8 % at 1.09 m/s^2."""
    lrv = preset("lrv")
    front, rear = axle_load_changes(lrv, [-lrv.axle_mass * 1.09] * 2)
    # 15 000 kg of body through the pivot at 0.45 m, the frame at 0.5 m, wheelsets at 0.33 m
    hand = 1.09 * (15000.0 * 0.45 + 2600.0 * 0.5 + 2 * 1200.0 * 0.33) / 1.8
    assert front == pytest.approx(hand, rel=1e-9) and rear == pytest.approx(-hand, rel=1e-9)
    assert front / lrv.axle_load == pytest.approx(0.0546, abs=1e-4)


def test_free_wheelsets_pitch_as_one_body_as_before():
    row = preset("paper").replace(n_axles=2, m_carried=8000.0, cg_height=1.0, axle_spacing=2.0)
    front, rear = axle_load_changes(row, [-5000.0, -5000.0])
    assert front == pytest.approx(10000.0 * 1.0 / 2.0) and rear == pytest.approx(-front)


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"n_axles": 3}, "n_axles"),
        ({"m_carried": 100.0}, "m_carried"),
        ({"pivot_spacing": 0.0}, "pivot_spacing"),
        ({"bogie_wheelbase": 0.0}, "bogie_wheelbase"),
        ({"m_body": 0.0}, "m_body"),
        ({"n_bogies": 5, "n_axles": 10}, "n_bogies"),
    ],
)
def test_an_inconsistent_structure_is_refused_with_the_field_named(changes, field):
    with pytest.raises(ParameterError) as raised:
        COACH.replace(**changes)
    assert raised.value.args[0] == field or field in str(raised.value)


def test_the_coach_plant_loads_follow_the_structure_while_braking():
    """The plant, braking the coach at 3.8 bar on every axle on wet rail: each axle's normal load
    is its static share plus axle_load_changes of the creep forces, within 0.1 %, and the four
    sum to the weight."""
    scenario = make_scenario(vehicle={"preset": "coach", "overrides": {}})
    plant = Plant.from_scenario(scenario)
    for _ in range(1500):
        plant.advance((3.8e5,) * 4)
    forces = plant.forces
    loads = [f.n_l + f.n_r for f in forces]
    expected = axle_load_changes(COACH, [f.FX_l + f.FX_r for f in forces])
    for load, change in zip(loads, expected, strict=True):
        assert load == pytest.approx(COACH.axle_load + change, rel=1e-3)
    assert sum(loads) == pytest.approx(COACH.vehicle_mass * COACH.g, rel=1e-9)
    assert loads[0] > loads[1] and loads[2] > loads[3]  # each bogie's leading axle gains
    assert loads[0] > loads[2]  # and the front bogie from the body


def test_the_load_transfer_is_that_of_the_same_instants_forces_through_adhesion_switches():
    """No spike in the normal load where the adhesion switches (gradient_curve: wet to low at
    t = 2 s, back at 5 s; a load transfer one sub-step late gives 12 kN). Each axle's load is
    its static share plus axle_load_changes of the longitudinal forces of the same
    instant (wheelset.longitudinal_force: the creep forces and, in the curve, kappa M_z)."""
    scenario = load_scenario(SCENARIOS / "gradient_curve.yaml")
    plant = Plant.from_scenario(scenario)
    p = plant.params
    worst = 0.0
    for _ in range(round(6.0 / scenario.dt)):
        demand = scenario.demand_at(plant.t, plant.s)[2]
        plant.advance((demand,) * p.n_axles)
        forces = plant.forces
        kappa = plant.truth().curvature
        fx = [longitudinal_force(f, kappa, p.a, math.cos(p.delta0)) for f in forces]
        for f, change in zip(forces, axle_load_changes(p, fx), strict=True):
            worst = max(worst, abs(f.load_l + f.load_r - (p.axle_load + change)))
    assert worst < 0.002 * p.axle_load, f"{worst:.0f} N"


@pytest.mark.parametrize("name", ["paper", "lrv", "coach"])
def test_the_plants_load_transfer_matrix_is_the_structures_law(name):
    """The plant applies eqs (V1)-(V6) as the linear map they are; it gives what the readable
    axle_load_changes gives, for uneven forces on every axle."""
    p = preset(name)
    forces = [-9000.0 + 2500.0 * i for i in range(p.n_axles)]
    expected = axle_load_changes(p, forces)
    got = apply_transfer(load_transfer_matrix(p), forces)
    assert got == pytest.approx(expected, rel=1e-12, abs=1e-9)
