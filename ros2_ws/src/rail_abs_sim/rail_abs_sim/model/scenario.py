"""Scenario files: one YAML document describes a whole run; validated before anything runs.

Schema (SI units; km/h only in comments):

    name: paper                      # required
    description: free text
    vehicle: {preset: paper, overrides: {pad_area: 0.02}}
    track:
      segments:                      # in running order, starting at s = 0
        - {kind: straight, length: 50}
        - {kind: clothoid, length: 60, radius: 300, direction: right, cant: 0.1}
        - {kind: curve, length: 500, radius: 300, direction: right, cant: 0.1, gradient: -0.02}
      # instead of radius/direction: curvature (1/m, signed, + = left); cant in rad (or cant_mm);
      # gradient in rad, positive uphill (or gradient_permille)
    adhesion:
      condition: wet                 # base condition: dry | wet | low | paper | constant | custom
      along_track: [{from: 100, to: 160, condition: low}]   # s range (m)
      in_time: [{from: 4.0, to: 6.0, condition: low}]       # t range (s), beats along_track
      conditions: {my_rail: {mu0: 0.2, kA: 0.3, kS: 0.1, A: 0.4, B: 0.2}}
    initial: {speed: 22.222, position: 0.0, lateral: steady}   # lateral: steady | centred
    driver:
      p_full_service: 3.0e5          # cylinder pressure at demand 1 (Pa)
      p_emergency: 4.0e5             # cylinder pressure of an emergency application (Pa)
      steps: [{time: 0.0, demand: 1.0, emergency: false}]   # or {position: 120.0, ...}
    controller: {name: bang_bang, params: {threshold: 0.18}}  # or null / {name: none}: ABS off
    control: {dt: 0.001, max_substep: 0.001}   # control period and largest integration step (s)
    sensors: {noise_std: 0.0, quantisation: 0.0, dropout_probability: 0.0, seed: 0}
    end: {t_max: 60.0, stop_speed: 0.0, distance: null}
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import yaml

from rail_abs_sim.model.adhesion import CONDITIONS, AdhesionCondition, AdhesionMap, Patch
from rail_abs_sim.model.errors import ParameterError, ScenarioError
from rail_abs_sim.model.params import VehicleParams, preset
from rail_abs_sim.model.sensors import SensorParams
from rail_abs_sim.model.track import Segment, Track

ABS_OFF_NAMES = (None, "none", "off", "")


@dataclass(frozen=True)
class DriverStep:
    """From `at` on (a time in s or a position in m), the driver demands `demand`."""

    trigger: str  # "time" or "position"
    at: float  # (s) or (m)
    demand: float  # fraction of full service, 0..1 (-)
    emergency: bool  # emergency application (-)


@dataclass(frozen=True)
class EndConditions:
    """When a run ends."""

    t_max: float = 120.0  # simulated time limit (s)
    stop_speed: float = 0.0  # end when V <= stop_speed; 0 = at rest (m/s)
    distance: float | None = None  # end after this distance (m)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Build it with load_scenario() or scenario_from_mapping()."""

    name: str
    params: VehicleParams
    segments: tuple[Segment, ...]
    v0: float  # initial speed (m/s)
    driver_steps: tuple[DriverStep, ...]
    p_full_service: float  # (Pa)
    p_emergency: float  # (Pa)
    description: str = ""
    vehicle_preset: str = "paper"
    vehicle_overrides: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    adhesion_condition: str = "wet"
    adhesion_along_track: tuple[Patch, ...] = ()
    adhesion_in_time: tuple[Patch, ...] = ()
    adhesion_conditions: Mapping[str, AdhesionCondition] = field(
        default_factory=lambda: MappingProxyType({})
    )
    s0: float = 0.0  # initial position (m)
    initial_lateral: str = "steady"  # steady | centred
    controller: str | None = "bang_bang"  # plugin name, None = ABS off
    controller_params: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    dt: float = 0.001  # control period (s)
    max_substep: float = 0.001  # largest integration step (s)
    sensors: SensorParams = field(default_factory=SensorParams)
    end: EndConditions = field(default_factory=EndConditions)

    def track(self) -> Track:
        """A fresh Track object (it caches its look-up position)."""
        return Track(self.segments)

    def adhesion(self) -> AdhesionMap:
        """The adhesion map of the scenario."""
        return AdhesionMap(
            self.adhesion_condition,
            self.adhesion_along_track,
            self.adhesion_in_time,
            self.adhesion_conditions,
        )

    def demand_at(self, t: float, s: float) -> tuple[float, bool, float]:
        """(demand fraction, emergency flag, cylinder pressure in Pa) at time t and position s."""
        demand, emergency = 0.0, False
        for step in self.driver_steps:
            reached = t >= step.at if step.trigger == "time" else s >= step.at
            if reached:
                demand, emergency = step.demand, step.emergency
        return demand, emergency, self.pressure_for(demand, emergency)

    def demand_horizon(self, t: float, s: float) -> tuple[float, float]:
        """(time in s, position in m) of the next profile step not yet reached at (t, s).

        demand_at is constant for every t' in [t, time) and s' in [s, position), since time runs
        forward and the train does not roll back; inf where no step of that kind is ahead."""
        times = [st.at for st in self.driver_steps if st.trigger == "time" and t < st.at]
        places = [st.at for st in self.driver_steps if st.trigger == "position" and s < st.at]
        return min(times, default=math.inf), min(places, default=math.inf)

    def pressure_for(self, demand: float, emergency: bool) -> float:
        """Cylinder pressure of a demand: p_emergency, else demand * p_full_service (Pa)."""
        return self.p_emergency if emergency else demand * self.p_full_service

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)


# ---------------------------------------------------------------- parsing helpers


def _mapping(data: object, where: str) -> Mapping[str, Any]:
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ScenarioError(where, data, "a mapping")
    return data


def _only(data: Mapping[str, Any], where: str, allowed: Sequence[str]) -> None:
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        path = f"{where}.{unknown[0]}" if where else unknown[0]
        raise ScenarioError(path, data[unknown[0]], f"keys {sorted(allowed)}")


def _number(
    data: Mapping[str, Any],
    key: str,
    where: str,
    low: float,
    high: float,
    default: float | None = None,
) -> float:
    path = f"{where}.{key}" if where else key
    if key not in data or data[key] is None:
        if default is None:
            raise ScenarioError(path, None, f"a number in [{low}, {high}] (required)")
        return default
    value = data[key]
    if isinstance(value, str):  # PyYAML reads 3.0e5 (no exponent sign) as a string
        try:
            value = float(value)
        except ValueError:
            raise ScenarioError(path, data[key], f"a number in [{low}, {high}]") from None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(path, value, f"a number in [{low}, {high}]")
    number = float(value)
    if not (math.isfinite(number) and low <= number <= high):
        raise ScenarioError(path, data[key], f"a finite number in [{low}, {high}]")
    return number


def _segment(data: Mapping[str, Any], where: str) -> Segment:
    _only(
        data,
        where,
        (
            "kind",
            "length",
            "radius",
            "direction",
            "curvature",
            "cant",
            "cant_mm",
            "gradient",
            "gradient_permille",
        ),
    )
    kind = data.get("kind")
    if kind not in ("straight", "clothoid", "curve"):
        raise ScenarioError(f"{where}.kind", kind, "straight | clothoid | curve")
    length = _number(data, "length", where, 1e-3, 1e6)
    curvature = 0.0
    if "radius" in data:
        radius = _number(data, "radius", where, 10.0, 1e6)
        direction = data.get("direction")
        if direction not in ("left", "right"):
            raise ScenarioError(f"{where}.direction", direction, "left | right (with radius)")
        curvature = (1.0 if direction == "left" else -1.0) / radius
    elif "curvature" in data:
        curvature = _number(data, "curvature", where, -0.1, 0.1)
    cant = _number(data, "cant", where, 0.0, 0.2, 0.0)
    if "cant_mm" in data:
        cant = math.asin(_number(data, "cant_mm", where, 0.0, 250.0) / 1435.0)
    gradient = _number(data, "gradient", where, -0.1, 0.1, 0.0)
    if "gradient_permille" in data:
        gradient = math.atan(_number(data, "gradient_permille", where, -100.0, 100.0) / 1000.0)
    if kind == "straight" and (curvature != 0.0 or cant != 0.0):
        raise ScenarioError(f"{where}.kind", kind, "no radius, curvature or cant on a straight")
    if kind != "straight" and curvature == 0.0 and kind == "curve":
        raise ScenarioError(f"{where}.radius", None, "a radius or curvature for a curve")
    return Segment(kind, length, curvature, cant, gradient)


def _patches(items: object, where: str, names: Sequence[str]) -> tuple[Patch, ...]:
    if items is None:
        return ()
    if not isinstance(items, list):
        raise ScenarioError(where, items, "a list of {from, to, condition}")
    patches = []
    for i, raw in enumerate(items):
        here = f"{where}[{i}]"
        item = _mapping(raw, here)
        _only(item, here, ("from", "to", "condition"))
        start = _number(item, "from", here, -1e9, 1e9)
        end = _number(item, "to", here, -1e9, 1e9)
        if end <= start:
            raise ScenarioError(f"{here}.to", end, f"> from = {start}")
        if item.get("condition") not in names:
            raise ScenarioError(f"{here}.condition", item.get("condition"), f"one of {names}")
        patches.append(Patch(start, end, item["condition"]))
    return tuple(patches)


def _adhesion(data: Mapping[str, Any]) -> dict[str, Any]:
    _only(data, "adhesion", ("condition", "along_track", "in_time", "conditions"))
    custom: dict[str, AdhesionCondition] = {}
    for name, raw in _mapping(data.get("conditions"), "adhesion.conditions").items():
        here = f"adhesion.conditions.{name}"
        item = _mapping(raw, here)
        _only(item, here, ("mu0", "kA", "kS", "A", "B"))
        try:
            custom[name] = AdhesionCondition(
                str(name),
                *(_number(item, k, here, 0.0, 100.0) for k in ("mu0", "kA", "kS", "A", "B")),
            )
        except ParameterError as err:
            raise ScenarioError(
                f"{here}.{err.name.split('.')[-1]}", err.value, err.allowed
            ) from err
    names = sorted({*CONDITIONS, *custom})
    base = data.get("condition", "wet")
    if base not in names:
        raise ScenarioError("adhesion.condition", base, f"one of {names}")
    return {
        "adhesion_condition": base,
        "adhesion_along_track": _patches(data.get("along_track"), "adhesion.along_track", names),
        "adhesion_in_time": _patches(data.get("in_time"), "adhesion.in_time", names),
        "adhesion_conditions": MappingProxyType(custom),
    }


def _driver(data: Mapping[str, Any]) -> dict[str, Any]:
    _only(data, "driver", ("p_full_service", "p_emergency", "steps"))
    p_full = _number(data, "p_full_service", "driver", 0.0, 2e7)
    p_emerg = _number(data, "p_emergency", "driver", 0.0, 2e7)
    raw_steps = data.get("steps")
    if not isinstance(raw_steps, list) or not raw_steps:
        raise ScenarioError("driver.steps", raw_steps, "a non-empty list of steps")
    steps = []
    for i, raw in enumerate(raw_steps):
        here = f"driver.steps[{i}]"
        item = _mapping(raw, here)
        _only(item, here, ("time", "position", "demand", "emergency"))
        if ("time" in item) == ("position" in item):
            raise ScenarioError(here, dict(item), "exactly one of time (s) or position (m)")
        trigger = "time" if "time" in item else "position"
        at = _number(item, trigger, here, 0.0, 1e9)
        demand = _number(item, "demand", here, 0.0, 1.0)
        emergency = item.get("emergency", False)
        if not isinstance(emergency, bool):
            raise ScenarioError(f"{here}.emergency", emergency, "true | false")
        steps.append(DriverStep(trigger, at, demand, emergency))
    return {"driver_steps": tuple(steps), "p_full_service": p_full, "p_emergency": p_emerg}


def _controller(data: object) -> dict[str, Any]:
    if data in ABS_OFF_NAMES:
        return {"controller": None, "controller_params": MappingProxyType({})}
    item = _mapping(data, "controller")
    _only(item, "controller", ("name", "params"))
    name = item.get("name")
    if name in ABS_OFF_NAMES:
        return {"controller": None, "controller_params": MappingProxyType({})}
    if not isinstance(name, str):
        raise ScenarioError("controller.name", name, "a plugin name or none")
    params = dict(_mapping(item.get("params"), "controller.params"))
    for key, value in params.items():
        _number(params, key, "controller.params", -1e12, 1e12)
        params[key] = float(value)
    return {"controller": name, "controller_params": MappingProxyType(params)}


def scenario_from_mapping(data: Mapping[str, Any]) -> Scenario:
    """Validate a parsed scenario document and build the Scenario."""
    data = _mapping(data, "<document>")
    _only(
        data,
        "",
        (
            "name",
            "description",
            "vehicle",
            "track",
            "adhesion",
            "initial",
            "driver",
            "controller",
            "control",
            "sensors",
            "end",
        ),
    )
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise ScenarioError("name", name, "a non-empty string")
    vehicle = _mapping(data.get("vehicle"), "vehicle")
    _only(vehicle, "vehicle", ("preset", "overrides"))
    overrides = dict(_mapping(vehicle.get("overrides"), "vehicle.overrides"))
    preset_name = vehicle.get("preset", "paper")
    try:
        params = preset(str(preset_name), overrides)
    except ParameterError as err:
        where = "vehicle.preset" if err.name == "preset" else f"vehicle.overrides.{err.name}"
        raise ScenarioError(where, err.value, err.allowed) from err
    track = _mapping(data.get("track"), "track")
    _only(track, "track", ("segments",))
    raw_segments = track.get("segments")
    if not isinstance(raw_segments, list) or not raw_segments:
        raise ScenarioError("track.segments", raw_segments, "a non-empty list of segments")
    segments = tuple(
        _segment(_mapping(raw, f"track.segments[{i}]"), f"track.segments[{i}]")
        for i, raw in enumerate(raw_segments)
    )
    initial = _mapping(data.get("initial"), "initial")
    _only(initial, "initial", ("speed", "position", "lateral"))
    lateral = initial.get("lateral", "steady")
    if lateral not in ("steady", "centred"):
        raise ScenarioError("initial.lateral", lateral, "steady | centred")
    control = _mapping(data.get("control"), "control")
    _only(control, "control", ("dt", "max_substep"))
    dt = _number(control, "dt", "control", 1e-5, 0.1, 0.001)
    sensors = _mapping(data.get("sensors"), "sensors")
    sensor_fields = [f.name for f in dataclasses.fields(SensorParams)]
    _only(sensors, "sensors", sensor_fields)
    try:
        sensor_params = SensorParams(**sensors)
    except (ParameterError, TypeError) as err:
        raise ScenarioError("sensors", dict(sensors), str(err)) from err
    end = _mapping(data.get("end"), "end")
    _only(end, "end", ("t_max", "stop_speed", "distance"))
    distance = end.get("distance")
    return Scenario(
        name=name,
        description=str(data.get("description", "")),
        params=params,
        vehicle_preset=str(preset_name),
        vehicle_overrides=MappingProxyType(overrides),
        segments=segments,
        v0=_number(initial, "speed", "initial", 0.0, 150.0),
        s0=_number(initial, "position", "initial", 0.0, 1e6, 0.0),
        initial_lateral=lateral,
        dt=dt,
        max_substep=_number(control, "max_substep", "control", 1e-6, dt, min(dt, 0.001)),
        sensors=sensor_params,
        end=EndConditions(
            t_max=_number(end, "t_max", "end", 1e-3, 1e5, 120.0),
            stop_speed=_number(end, "stop_speed", "end", 0.0, 50.0, 0.0),
            distance=None if distance is None else _number(end, "distance", "end", 0.0, 1e7),
        ),
        **_adhesion(_mapping(data.get("adhesion"), "adhesion")),
        **_driver(_mapping(data.get("driver"), "driver")),
        **_controller(data.get("controller", "none")),
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file; raises ScenarioError naming the bad field."""
    try:
        with Path(path).open(encoding="utf-8") as stream:
            data = yaml.safe_load(stream)
    except OSError as err:
        raise ScenarioError("<file>", str(path), f"a readable YAML file ({err})") from err
    except yaml.YAMLError as err:
        raise ScenarioError("<file>", str(path), f"valid YAML ({err})") from err
    return scenario_from_mapping(data)


def scenario_dir() -> Path:
    """The folder of the shipped scenario files (source tree layout)."""
    return Path(__file__).resolve().parents[2] / "scenarios"
