"""Controllers that see only what they measure: truth_inputs false, and rule_based's sensor
supervision (jumps, no pulse at speed, stuck readings) with its fail-safe."""

from __future__ import annotations

import dataclasses
import math

import pytest

from rail_abs_controller.api import (
    MODE_APPLY,
    MODE_VENT,
    TRUTH_FIELDS,
    ControllerInput,
    measured_only,
)
from rail_abs_controller.errors import ControllerParameterError, TruthAccessError
from rail_abs_controller.plugins.rule_based import RuleBased
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.model.sensors import SensorParams
from rail_abs_sim.model.simulate import controller_view, run
from support.graph_run import SCENARIOS

DEMAND = 3.0e5  # Pa
R0 = 0.46  # m


def sample(t, wheels, valid=None, accel=math.nan, pressure=DEMAND):
    """A measured-only input: the wheel speeds (m/s) as the sensors give them."""
    n = len(wheels)
    nan = (math.nan,) * n
    return ControllerInput(
        t=t,
        step=round(t / 0.01),
        v=math.nan,
        acceleration=math.nan,
        demand_pressure=DEMAND,
        wheel_radius=R0,
        omega=nan,
        axle_speed_measured=tuple(w / R0 for w in wheels),
        creepage_x=nan,
        creepage_y=nan,
        slip_resultant=nan,
        pressure=(pressure,) * n,
        axle_speed_valid=tuple(valid) if valid is not None else (True,) * n,
        acceleration_measured=accel,
    )


def braking(controller, steps, v0=27.8, decel=1.2, dt=0.01, fault=None):
    """Feed a train braking evenly on four adhering axles; fault(k, wheels, valid) edits one
    step's readings. Returns every output."""
    outs = []
    for k in range(steps):
        v = v0 - decel * k * dt
        wheels, valid = [v] * 4, [True] * 4
        if fault is not None:
            fault(k, wheels, valid)
        outs.append(controller.step(sample(k * dt, wheels, valid, accel=-decel)))
    return outs


def test_measured_only_leaves_no_truth_field():
    inp = sample(0.0, [20.0, 20.0])
    truthful = inp.__class__(**{**inp.__dict__, "v": 20.0, "omega": (43.0, 43.0)})
    blind = measured_only(truthful)
    for name in TRUTH_FIELDS:
        value = getattr(blind, name)
        assert all(math.isnan(x) for x in (value if isinstance(value, tuple) else (value,)))
    assert blind.axle_speed_measured == truthful.axle_speed_measured


def test_an_input_of_its_values_is_the_input_init_builds_and_stays_frozen():
    inp = sample(0.5, [20.0, 19.0, 20.0, 20.0], valid=[True, False, True, True], accel=-1.1)
    values = [getattr(inp, name) for name in inp.__dataclass_fields__]
    built = ControllerInput.of(*values)
    assert built == inp and repr(built) == repr(inp) and type(built) is ControllerInput
    with pytest.raises(dataclasses.FrozenInstanceError):
        built.v = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="shorter"):
        ControllerInput.of(*values[:-1])  # every field, the defaulted ones too


def test_the_in_process_measured_view_is_measured_only_of_the_full_input():
    """simulate's measured-only view builds the input with the truth fields NaN at once; it
    must be measured_only of the full input, step by step, on the coach with toothed wheels."""
    scenario = load_scenario(SCENARIOS / "coach_emergency_160.yaml")
    scenario = scenario.replace(truth_inputs=False, sensors=SensorParams(teeth=80, seed=3))
    plant = Plant.from_scenario(scenario)
    blind, full = controller_view(scenario), controller_view(scenario.replace(truth_inputs=True))
    assert blind is not full
    for _ in range(60):
        demand = scenario.demand_at(plant.t, plant.s)[2]
        assert repr(blind(plant, demand)) == repr(measured_only(full(plant, demand)))
        plant.advance((demand,) * plant.n_axles, None, demand)
    assert scenario.v0 > plant.V  # it braked


def test_a_cable_break_is_found_at_the_next_sample_and_its_valve_held_at_the_demand():
    def cable_break(k, wheels, valid):
        if k >= 50:
            wheels[1] = 0.0  # axle 2's sensor reads 0 from t = 0.5 s

    outs = braking(RuleBased(4), 120, fault=cable_break)
    found = [k for k, out in enumerate(outs) if out.sensor_fault[1]]
    assert found[0] == 50  # one control period: 10 ms
    assert all(out.sensor_fault == (False, True, False, False) for out in outs[50:])
    for out in outs[50:]:  # no axle vents; the faulty one is at the demand, the fail-safe
        assert out.mode == (MODE_APPLY,) * 4
        assert out.pressure == (DEMAND,) * 4


def test_a_stuck_sensor_is_found_after_stuck_time_and_vents_nothing():
    stuck_at = []

    def stuck(k, wheels, valid):
        if k >= 20:
            stuck_at.append(stuck_at[0] if stuck_at else wheels[1])
            wheels[1] = stuck_at[-1]

    controller = RuleBased(4, {"stuck_time": 0.3})
    outs = braking(controller, 200, fault=stuck)
    found = next(k for k, out in enumerate(outs) if out.sensor_fault[1])
    # unchanged from k = 20 on; found once 0.3 s have passed and the others moved > dv_apply
    assert found == 50
    assert all(MODE_VENT not in out.mode for out in outs)
    assert all(out.pressure == (DEMAND,) * 4 for out in outs)


def test_no_pulse_at_speed_is_a_fault_but_not_below_the_pulse_speed():
    params = {"pulse_speed": 3.6, "cutout_speed": 4.0}

    def no_pulse(k, wheels, valid):
        if k >= 30:
            wheels[2], valid[2] = 0.0, False

    outs = braking(RuleBased(4, params), 60, fault=no_pulse)
    assert outs[30].sensor_fault[2] and not outs[29].sensor_fault[2]
    # a wheel that slows through the pulse speed at a plausible rate (a lock) is no fault
    lock = RuleBased(4, params)
    for k in range(100):
        v = 27.8 - 0.012 * k
        wheel = max(8.0 - 0.3 * k, 0.0)  # 30 m/s^2: a locking wheel
        out = lock.step(sample(k * 0.01, [v, v, wheel, v], [True, True, wheel > 3.6, True]))
        assert not any(out.sensor_fault)
    assert out.mode[2] == MODE_VENT


def test_cutout_below_the_pulse_speed_is_refused():
    with pytest.raises(ControllerParameterError, match=r"cutout_speed = 1\.0 is below pulse_speed"):
        RuleBased(4, {"pulse_speed": 3.6, "cutout_speed": 1.0})


def test_bang_bang_refuses_to_run_without_the_truth():
    scenario = load_scenario(SCENARIOS / "paper.yaml").replace(truth_inputs=False)
    with pytest.raises(TruthAccessError, match=r"bang_bang.*truth_inputs false"):
        run(scenario)


def test_rule_based_measured_only_with_toothed_wheels_stops_the_coach_without_a_lock():
    """In process, 100 Hz, 80 teeth and a 10 ms window, accelerometer with a bias: the stop is
    within 2 % of the one with the truth and ideal sensors, and no axle locks above 4 m/s."""
    base = load_scenario(SCENARIOS / "coach_emergency_160.yaml").replace(dt=0.01)
    sensors = SensorParams(teeth=80, window=0.01, accelerometer=True, accelerometer_bias=0.05)
    params = {"reference_decel": 1.8, "cutout_speed": 4.0, "pulse_speed": 3.7}
    blind = base.replace(sensors=sensors, truth_inputs=False, controller_params=params)
    ideal, measured = run(base), run(blind)
    assert measured.end_reason == "stopped"
    assert measured.stopping_distance == pytest.approx(ideal.stopping_distance, rel=0.02)
    wheel = measured.omega * base.params.r0
    assert not ((wheel < 0.2 * measured.v[:, None]) & (measured.v[:, None] > 4.0)).any()
