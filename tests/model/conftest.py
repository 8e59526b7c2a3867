"""Shared helpers for the plant model tests: scenario documents built in code."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest

from rail_abs_sim.model.scenario import Scenario, scenario_from_mapping

SCENARIOS = Path(__file__).resolve().parents[2] / "ros2_ws/src/rail_abs_sim/scenarios"

BASE: dict[str, Any] = {
    "name": "test",
    "vehicle": {"preset": "paper", "overrides": {}},
    "track": {"segments": [{"kind": "straight", "length": 5000.0}]},
    "adhesion": {"condition": "wet"},
    "initial": {"speed": 20.0, "lateral": "centred"},
    "driver": {
        "p_full_service": 3.0e5,
        "p_emergency": 4.0e5,
        "steps": [{"time": 0.0, "demand": 1.0, "emergency": True}],
    },
    "controller": None,
    "control": {"dt": 0.001, "max_substep": 0.001},
    "end": {"t_max": 60.0},
}


def make_scenario(**sections: Any) -> Scenario:
    """BASE with top-level sections replaced; `overrides=` goes into vehicle.overrides."""
    doc = copy.deepcopy(BASE)
    overrides = sections.pop("overrides", None)
    doc.update(sections)
    if overrides:
        doc["vehicle"] = {**doc["vehicle"], "overrides": overrides}
    return scenario_from_mapping(doc)


@pytest.fixture(scope="session")
def scenario_dir() -> Path:
    return SCENARIOS
