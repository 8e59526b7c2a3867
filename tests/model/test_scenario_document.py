"""The validated scenario as a document and a file: both read back as an equal Scenario, so the
runner can parse and validate once and hand the nodes exactly what it validated."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from rail_abs_sim.model.errors import ScenarioError
from rail_abs_sim.model.params import preset
from rail_abs_sim.model.scenario import (
    MAX_SCENARIO_BYTES,
    Scenario,
    load_scenario,
    scenario_document,
    scenario_from_mapping,
    write_scenario,
)
from rail_abs_sim.model.sensors import SensorParams

from .conftest import BASE, SCENARIOS

SHIPPED = sorted(SCENARIOS.glob("*.yaml"))

# Variants of the tests' BASE document that reach what the shipped files do not.
VARIANTS: dict[str, dict[str, Any]] = {
    "base": {},
    "stepped_driver": {
        "driver": {
            "p_full_service": 3.0e5,
            "p_emergency": 4.5e5,
            "steps": [
                {"time": 1.0, "demand": 0.5},
                {"position": 100.0, "demand": 1.0, "emergency": True},
                {"time": 3.0, "demand": 0.8},
            ],
        }
    },
    "two_axles_she_instant_actuator": {
        "vehicle": {
            "preset": "paper",
            "overrides": {
                "n_axles": 2,
                "solid_axle": False,
                "saturation": "she",
                "rate_fill": math.inf,
                "tau_vent": 1e-4,
                "tau_fill": 1e-4,
                "dead_time": 0,
            },
        }
    },
    "lrv_geometry": {
        "vehicle": {"preset": "lrv"},
        "track": {
            "segments": [
                {"kind": "straight", "length": 20.0, "gradient_permille": -25.0},
                {"kind": "clothoid", "length": 60.0, "radius": 300.0, "direction": "right"},
                {"kind": "curve", "length": 500.0, "curvature": 1 / 450, "cant_mm": 80.0},
                {"kind": "clothoid", "length": 60.0, "gradient": 0.01},
            ]
        },
    },
    "custom_adhesion_and_patches": {
        "adhesion": {
            "condition": "rand",
            "conditions": {"rand": {"mu0": 0.21, "kA": 0.3, "kS": 0.1, "A": 0.4, "B": 0.2}},
            "along_track": [{"from": 60.0, "to": 120.0, "condition": "low"}],
            "in_time": [{"from": 2.0, "to": 5.0, "condition": "dry"}],
        }
    },
    "noisy_sensors": {
        "sensors": {
            "noise_std": 0.2,
            "quantisation": 0.05,
            "dropout_probability": 0.05,
            "seed": 3,
            "ground_speed": True,
            "ground_speed_noise_std": 0.1,
            "accelerometer": True,
            "accelerometer_noise_std": 0.02,
        }
    },
    "controller_and_ends": {
        "controller": {"name": "bang_bang", "params": {"threshold": 0.15, "hysteresis": 0.03}},
        "control": {"dt": 0.01},
        "initial": {"speed": 0.1 + 0.2, "position": 12.5, "lateral": "steady"},
        "end": {"t_max": 30.0, "stop_speed": 0.5, "distance": 400.0},
    },
    "strings_that_look_like_other_things": {
        "name": "1.5e3",
        "description": "3.0e5 yes null ~ 'quoted' # not a comment: ünïcode",
    },
}


def _variant(changes: dict[str, Any]) -> Scenario:
    return scenario_from_mapping({**copy.deepcopy(BASE), **copy.deepcopy(changes)})


CASES: dict[str, Scenario] = {
    **{path.stem: load_scenario(path) for path in SHIPPED},
    **{name: _variant(changes) for name, changes in VARIANTS.items()},
}


def test_every_shipped_scenario_is_a_case() -> None:
    assert len(SHIPPED) >= 4 and all(path.stem in CASES for path in SHIPPED)


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_document_rebuilds_an_equal_scenario(name: str) -> None:
    scenario = CASES[name]
    document = scenario_document(scenario)
    assert scenario_from_mapping(document) == scenario
    assert yaml.safe_load(yaml.safe_dump(document)) == document  # plain data only


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_written_file_loads_as_an_equal_scenario(name: str, tmp_path: Path) -> None:
    scenario = CASES[name]
    path = write_scenario(scenario, tmp_path / "scenario.yaml")
    assert load_scenario(path) == scenario
    again = write_scenario(load_scenario(path), tmp_path / "again.yaml")
    assert again.read_text() == path.read_text()  # a fixed point: same text the second time


def test_floats_survive_to_the_bit(tmp_path: Path) -> None:
    ends = load_scenario(write_scenario(CASES["controller_and_ends"], tmp_path / "e.yaml"))
    assert ends.v0 == 0.1 + 0.2 != 0.3
    geometry = load_scenario(write_scenario(CASES["lrv_geometry"], tmp_path / "g.yaml"))
    assert geometry.segments[2].cant == math.asin(80.0 / 1435.0)
    assert geometry.segments[0].gradient == math.atan(-25.0 / 1000.0)


def test_replaced_params_and_numpy_values_are_written(tmp_path: Path) -> None:
    """A Scenario changed in code: its params (not only its preset and overrides) are written,
    and numpy numbers are written as the Python numbers of the same value."""
    base = CASES["paper"]
    params = base.params.replace(pad_area=0.021, n_axles=2)
    scenario = base.replace(
        params=params,
        v0=np.float64(21.5),
        sensors=SensorParams(noise_std=np.float64(0.1), seed=7),
    )
    loaded = load_scenario(write_scenario(scenario, tmp_path / "s.yaml"))
    assert loaded.params == params != preset("paper")
    assert loaded.v0 == 21.5 and loaded.sensors == scenario.sensors
    assert dict(loaded.vehicle_overrides) == {"pad_area": 0.021, "n_axles": 2}


def test_a_scenario_the_file_format_cannot_hold_is_refused(tmp_path: Path) -> None:
    target = tmp_path / "s.yaml"
    with pytest.raises(ScenarioError, match=r"control\.dt"):
        write_scenario(CASES["paper"].replace(dt=0.5), target)
    with pytest.raises(ScenarioError, match="controller"):
        write_scenario(CASES["paper"].replace(controller="none"), target)
    assert not target.exists()


def test_a_scenario_too_large_to_load_is_not_written(tmp_path: Path) -> None:
    huge = CASES["base"].replace(description="x" * MAX_SCENARIO_BYTES)
    with pytest.raises(ScenarioError, match=f"at most {MAX_SCENARIO_BYTES} bytes"):
        write_scenario(huge, tmp_path / "s.yaml")
    assert not (tmp_path / "s.yaml").exists()
