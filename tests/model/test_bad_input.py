"""Bad input: parameters, step inputs and scenario files are refused with a precise error."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from rail_abs_sim.model.adhesion import AdhesionCondition
from rail_abs_sim.model.errors import InputError, ParameterError, ScenarioError
from rail_abs_sim.model.params import VehicleParams, preset
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import load_scenario, scenario_from_mapping
from rail_abs_sim.model.sensors import SensorParams

from .conftest import BASE, make_scenario


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("m_wheelset", -1.0),
        ("m_wheelset", 0.0),
        ("I_y", math.nan),
        ("r0", math.inf),
        ("conicity", 0.9),
        ("conicity", -0.01),
        ("delta0", 1.0),
        ("pad_mu", 1.5),
        ("f11", 0.0),
        ("k_y", -5.0),
        ("n_axles", 0),
        ("tau_vent", 0.0),
        ("p_max", -1.0),
        ("m_carried", "heavy"),
    ],
)
def test_bad_parameter_names_value_and_range(name, value):
    with pytest.raises(ParameterError) as err:
        VehicleParams(**{name: value})
    text = str(err.value)
    assert name in text and repr(value) in text and "allowed" in text
    assert isinstance(err.value, ValueError)


def test_fill_must_be_slower_than_vent():
    with pytest.raises(ParameterError, match="tau_fill"):
        VehicleParams(tau_fill=0.05, tau_vent=0.1)


def test_unknown_preset_and_override():
    with pytest.raises(ParameterError, match="preset"):
        preset("tgv")
    with pytest.raises(ParameterError, match="wheel_size"):
        preset("paper", {"wheel_size": 1.0})


@pytest.mark.parametrize(
    ("field", "value"), [("mu0", 0.0), ("mu0", 1.5), ("kS", 2.0), ("A", 0.0), ("B", -1.0)]
)
def test_bad_adhesion_condition(field, value):
    values = {"mu0": 0.3, "kA": 0.5, "kS": 0.1, "A": 0.4, "B": 0.2, field: value}
    with pytest.raises(ParameterError, match=field):
        AdhesionCondition("x", **values)


def test_bad_sensor_settings():
    with pytest.raises(ParameterError, match="dropout_probability"):
        SensorParams(dropout_probability=1.0)
    with pytest.raises(ParameterError, match="noise_std"):
        SensorParams(noise_std=-1.0)


@pytest.mark.parametrize("bad", [[math.nan], [math.inf], [-math.inf], [1e5, 2e5], [], "abc", None])
def test_step_refuses_nan_inf_and_wrong_shape_without_integrating(bad):
    plant = Plant.from_scenario(make_scenario())
    before = plant.state_vector().copy()
    with pytest.raises(InputError):
        plant.step(bad)
    assert plant.k == 0 and plant.t == 0.0
    np.testing.assert_array_equal(plant.state_vector(), before)


def test_step_clamps_into_zero_to_p_max():
    plant = Plant.from_scenario(make_scenario())
    out = plant.step([1e9])
    assert out.brake.pressure_command == (plant.params.p_max,)
    out = plant.step([-5.0])
    assert out.brake.pressure_command == (0.0,)


def _doc(**changes):
    doc = copy.deepcopy(BASE)
    for path, value in changes.items():
        node = doc
        keys = path.split("__")
        for key in keys[:-1]:
            node = node[int(key)] if isinstance(node, list) else node[key]
        last = keys[-1]
        if value is KeyError:
            del node[last]
        elif isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return doc


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"name": KeyError}, "name"),
        ({"name": ""}, "name"),
        ({"colour": "red"}, "colour"),
        ({"vehicle__preset": "tgv"}, "vehicle.preset"),
        ({"vehicle__overrides": {"r0": -1}}, "vehicle.overrides.r0"),
        ({"vehicle__overrides": {"wheel": 1}}, "vehicle.overrides.wheel"),
        ({"track__segments": []}, "track.segments"),
        ({"track__segments__0": {"kind": "spiral", "length": 10}}, "track.segments[0].kind"),
        (
            {"track__segments__0": {"kind": "curve", "length": 10, "radius": 300}},
            "track.segments[0].direction",
        ),
        ({"track__segments__0": {"kind": "straight", "length": -1}}, "track.segments[0].length"),
        (
            {
                "track__segments__0": {
                    "kind": "straight",
                    "length": 10,
                    "radius": 300,
                    "direction": "left",
                }
            },
            "track.segments[0].kind",
        ),
        ({"adhesion__condition": "ice"}, "adhesion.condition"),
        (
            {"adhesion__along_track": [{"from": 10, "to": 5, "condition": "low"}]},
            "adhesion.along_track[0].to",
        ),
        (
            {"adhesion__conditions": {"x": {"mu0": 5, "kA": 1, "kS": 1, "A": 1, "B": 0}}},
            "adhesion.conditions.x.mu0",
        ),
        ({"initial__speed": -3.0}, "initial.speed"),
        ({"initial__speed": math.nan}, "initial.speed"),
        ({"initial__lateral": "wobbly"}, "initial.lateral"),
        ({"driver__steps": []}, "driver.steps"),
        ({"driver__steps__0": {"time": 0, "position": 3, "demand": 1}}, "driver.steps[0]"),
        ({"driver__steps__0": {"time": 0, "demand": 1.5}}, "driver.steps[0].demand"),
        (
            {"driver__steps__0": {"time": 0, "demand": 1, "emergency": "yes"}},
            "driver.steps[0].emergency",
        ),
        ({"driver__p_emergency": "lots"}, "driver.p_emergency"),
        (
            {"controller": {"name": "bang_bang", "params": {"threshold": "high"}}},
            "controller.params.threshold",
        ),
        ({"control__dt": 0.0}, "control.dt"),
        ({"control__max_substep": 0.5}, "control.max_substep"),
        ({"sensors": {"noise_std": -1}}, "sensors.noise_std"),
        ({"end__t_max": 0}, "end.t_max"),
    ],
)
def test_bad_scenario_names_the_field(changes, field):
    with pytest.raises(ScenarioError) as err:
        scenario_from_mapping(_doc(**changes))
    assert err.value.field == field
    assert field in str(err.value) and "allowed" in str(err.value)


def test_bad_scenario_files(tmp_path):
    with pytest.raises(ScenarioError, match="<file>"):
        load_scenario(tmp_path / "missing.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("name: [unclosed\n")
    with pytest.raises(ScenarioError, match="valid YAML"):
        load_scenario(broken)
    not_a_map = tmp_path / "list.yaml"
    not_a_map.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="mapping"):
        load_scenario(not_a_map)
