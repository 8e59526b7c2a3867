"""The sections of a scenario document, validated: scenario.scenario_from_mapping builds the
Scenario from what scenario_fields returns. The schema is in scenario.py's docstring.

Every error is a ScenarioError naming the field by its dotted path (driver.steps[0].demand), its
value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from rail_abs_sim.model.adhesion import CONDITIONS, AdhesionCondition, Patch
from rail_abs_sim.model.contamination import CleaningParams, Contamination, Zone, intermittent
from rail_abs_sim.model.errors import ParameterError, ScenarioError
from rail_abs_sim.model.params import VehicleParams, preset
from rail_abs_sim.model.sensors import FAULT_KINDS, SensorFault, SensorParams
from rail_abs_sim.model.track import Segment, cant_from_mm

ABS_OFF_NAMES = (None, "none", "off", "")
# a scenario name: also a file name (the run folder's), so no '/', no leading '.', no '..'
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
NAME_RULE = (
    "a plain name usable as a file name: a letter or digit, then at most 63 letters, digits, "
    "'_', '.' or '-', and no '..'"
)
A_NUMBER = "a YAML number (int or float, not a string or bool)"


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


def _mapping(data: object, where: str) -> Mapping[str, Any]:
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ScenarioError(where, data, "a mapping")
    return data


def _only(data: Mapping[str, Any], where: str, allowed: Sequence[str]) -> None:
    unknown = sorted(set(data) - set(allowed), key=str)  # keys of any YAML type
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
    if isinstance(value, bool) or not isinstance(value, int | float):  # "22.2" is a string
        raise ScenarioError(path, value, f"{A_NUMBER} in [{low}, {high}]")
    number = float(value)
    if not (math.isfinite(number) and low <= number <= high):
        raise ScenarioError(path, data[key], f"a finite number in [{low}, {high}]")
    return number


def _segment(data: Mapping[str, Any], where: str, contact_distance: float) -> Segment:
    """One track segment; cant_mm is the rise of the outer rail over the vehicle's contact-point
    spacing 2a (m): phi0 = asin(cant / 2a)."""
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
        cant = cant_from_mm(_number(data, "cant_mm", where, 0.0, 250.0), contact_distance)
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
    _only(data, "adhesion", ("condition", "along_track", "in_time", "conditions", "contamination"))
    custom: dict[str, AdhesionCondition] = {}
    for name, raw in _mapping(data.get("conditions"), "adhesion.conditions").items():
        here = f"adhesion.conditions.{name}"
        if not isinstance(name, str) or not name:
            raise ScenarioError(here, name, "a condition name that is a non-empty string")
        item = _mapping(raw, here)
        _only(item, here, ("mu0", "kA", "kS", "A", "B"))
        try:
            custom[name] = AdhesionCondition(
                name,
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
        **_contamination(data.get("contamination"), {**CONDITIONS, **custom}, base),
    }


def _contamination(
    data: object, conditions: Mapping[str, AdhesionCondition], base: str
) -> dict[str, Any]:
    """adhesion.contamination: {cell, energy_scale, contact_width, zones: [...]}; a zone is
    {from, to, level, cleaning, recovered}, with patch and gap (m) for intermittent patches.
    The zones are checked as the plant will build them (contamination.Contamination)."""
    if data is None:
        return {}
    where = "adhesion.contamination"
    item = _mapping(data, where)
    _only(item, where, ("cell", "energy_scale", "contact_width", "zones"))
    defaults = CleaningParams()
    limits = {"cell": (1e-3, 100.0), "energy_scale": (1e-6, 1e12), "contact_width": (1e-4, 0.1)}
    values = {
        key: _number(item, key, where, *limits[key]) if key in item else getattr(defaults, key)
        for key in limits
    }
    raw = item.get("zones")
    if not isinstance(raw, list) or not raw:
        raise ScenarioError(f"{where}.zones", raw, "a non-empty list of {from, to, level}")
    names = sorted(conditions)
    zones = [zone for i, z in enumerate(raw) for zone in _zones(z, f"{where}.zones[{i}]", names)]
    try:
        cleaning = CleaningParams(**values)
        Contamination(zones, conditions, base, cleaning)  # zones apart, recovered >= level
    except ParameterError as err:
        raise ScenarioError(err.name, err.value, err.allowed) from err
    return {"contamination": tuple(zones), "cleaning": cleaning}


def _zones(raw: object, here: str, names: Sequence[str]) -> list[Zone]:
    item = _mapping(raw, here)
    _only(item, here, ("from", "to", "level", "cleaning", "recovered", "patch", "gap"))
    start, end = _number(item, "from", here, -1e9, 1e9), _number(item, "to", here, -1e9, 1e9)
    if end <= start:
        raise ScenarioError(f"{here}.to", end, f"> from = {start}")
    for key, default in (("level", None), ("recovered", "")):
        value = item.get(key, default)
        if value != "" and value not in names:
            raise ScenarioError(f"{here}.{key}", value, f"one of {names}")
    cleaning = item.get("cleaning", True)
    if not isinstance(cleaning, bool):
        raise ScenarioError(f"{here}.cleaning", cleaning, "true | false")
    spans = [(start, end)]
    if ("patch" in item) != ("gap" in item):
        raise ScenarioError(here, dict(item), "both patch and gap (m), or neither")
    if "patch" in item:
        spans = intermittent(
            start, end, _number(item, "patch", here, 1e-3, 1e9), _number(item, "gap", here, 0, 1e9)
        )
    recovered = item.get("recovered", "")
    return [Zone(a, b, item["level"], cleaning, recovered) for a, b in spans]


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
    _only(item, "controller", ("name", "params", "truth_inputs"))
    name = item.get("name")
    if name in ABS_OFF_NAMES:
        return {"controller": None, "controller_params": MappingProxyType({})}
    truth_inputs = item.get("truth_inputs", True)
    if not isinstance(truth_inputs, bool):
        raise ScenarioError("controller.truth_inputs", truth_inputs, "true | false")
    if not isinstance(name, str):
        raise ScenarioError("controller.name", name, "a plugin name or none")
    params = dict(_mapping(item.get("params"), "controller.params"))
    for key in params:
        if not isinstance(key, str):
            raise ScenarioError(f"controller.params.{key}", key, "a parameter name (a string)")
        params[key] = _number(params, key, "controller.params", -1e12, 1e12)
    return {
        "controller": name,
        "controller_params": MappingProxyType(params),
        "truth_inputs": truth_inputs,
    }


def _controller_failure(data: object) -> float | None:
    """controller_failure: {time: s}, when the controller unit fails; None where absent."""
    if data is None:
        return None
    item = _mapping(data, "controller_failure")
    _only(item, "controller_failure", ("time",))
    return _number(item, "time", "controller_failure", 0.0, 1e5)


def _name(data: Mapping[str, Any]) -> str:
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise ScenarioError("name", name, "a non-empty string")
    if not NAME_PATTERN.fullmatch(name) or ".." in name:
        raise ScenarioError("name", name, NAME_RULE)
    return name


def _description(data: Mapping[str, Any]) -> str:
    description = data.get("description")
    if description is None:
        return ""
    if not isinstance(description, str):
        raise ScenarioError("description", description, "a string (free text)")
    return description


def _vehicle(data: Mapping[str, Any]) -> dict[str, Any]:
    _only(data, "vehicle", ("preset", "overrides"))
    preset_name = data.get("preset", "paper")
    if not isinstance(preset_name, str):
        raise ScenarioError("vehicle.preset", preset_name, "a preset name (a string)")
    overrides = dict(_mapping(data.get("overrides"), "vehicle.overrides"))
    defaults = {spec.name: spec.default for spec in dataclasses.fields(VehicleParams)}
    for key, value in overrides.items():
        if key in defaults:
            _check_kind(f"vehicle.overrides.{key}", value, defaults[key])
    try:
        params = preset(preset_name, overrides)
    except ParameterError as err:
        where = "vehicle.preset" if err.name == "preset" else f"vehicle.overrides.{err.name}"
        raise ScenarioError(where, err.value, err.allowed) from err
    return {
        "params": params,
        "vehicle_preset": preset_name,
        "vehicle_overrides": MappingProxyType(overrides),
    }


def _check_kind(path: str, value: object, default: object) -> None:
    """value is of the kind of default: a YAML number for a number, a bool for a bool, a string
    for a string. The ranges are checked where the value is used."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ScenarioError(path, value, "true | false")
    elif isinstance(default, int | float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(path, value, A_NUMBER)
    elif isinstance(default, str) and not isinstance(value, str):
        raise ScenarioError(path, value, "a string")


_SIGNED_SENSOR_FIELDS = ("accelerometer_bias", "accelerometer_drift")


def _sensors(data: Mapping[str, Any]) -> SensorParams:
    specs = dataclasses.fields(SensorParams)
    _only(data, "sensors", [spec.name for spec in specs])
    values: dict[str, Any] = {}
    for spec in specs:
        if data.get(spec.name) is None:
            continue
        if spec.name == "faults":
            values["faults"] = _sensor_faults(data["faults"])
            continue
        value, path = data[spec.name], f"sensors.{spec.name}"
        if isinstance(spec.default, bool):
            _check_kind(path, value, spec.default)
        elif isinstance(spec.default, int):
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2**63:
                raise ScenarioError(path, value, f"an integer in [0, {2**63 - 1}]")
        else:
            low = -math.inf if spec.name in _SIGNED_SENSOR_FIELDS else 0.0
            value = _number(data, spec.name, "sensors", low, math.inf)
        values[spec.name] = value
    try:
        return SensorParams(**values)
    except ParameterError as err:  # its names are sensors.<field> already
        raise ScenarioError(err.name, err.value, err.allowed) from err


FAULT_KEYS = ("axle", "kind", "time", "position", "until", "probability", "std")


def _sensor_faults(raw: object) -> tuple[SensorFault, ...]:
    """sensors.faults: [{axle, kind, time or position, until, probability, std}, ...]."""
    if not isinstance(raw, list):
        raise ScenarioError("sensors.faults", raw, "a list of faults")
    faults = []
    for i, entry in enumerate(raw):
        here = f"sensors.faults[{i}]"
        item = _mapping(entry, here)
        _only(item, here, FAULT_KEYS)
        if ("time" in item) == ("position" in item):
            raise ScenarioError(here, dict(item), "exactly one of time (s) or position (m)")
        trigger = "time" if "time" in item else "position"
        axle = item.get("axle")
        if isinstance(axle, bool) or not isinstance(axle, int) or axle < 0:
            raise ScenarioError(f"{here}.axle", axle, "an axle index >= 0")
        kind = item.get("kind")
        if kind not in FAULT_KINDS:
            raise ScenarioError(f"{here}.kind", kind, f"one of {list(FAULT_KINDS)}")
        start = _number(item, trigger, here, 0.0, 1e9)
        end = _number(item, "until", here, 0.0, math.inf, math.inf)
        if end <= start:
            raise ScenarioError(f"{here}.until", end, f"> its {trigger}, {start}")
        faults.append(
            SensorFault(
                axle, kind, trigger, start, end,
                _number(item, "probability", here, 0.0, 1.0, 0.5),
                _number(item, "std", here, 0.0, 1e6, 0.0),
            )
        )  # fmt: skip
    return tuple(faults)


def _track(data: Mapping[str, Any], contact_distance: float) -> tuple[Segment, ...]:
    _only(data, "track", ("segments",))
    raw_segments = data.get("segments")
    if not isinstance(raw_segments, list) or not raw_segments:
        raise ScenarioError("track.segments", raw_segments, "a non-empty list of segments")
    return tuple(
        _segment(_mapping(raw, f"track.segments[{i}]"), f"track.segments[{i}]", contact_distance)
        for i, raw in enumerate(raw_segments)
    )


def _initial(data: Mapping[str, Any]) -> dict[str, Any]:
    _only(data, "initial", ("speed", "position", "lateral"))
    lateral = data.get("lateral", "steady")
    if lateral not in ("steady", "centred"):
        raise ScenarioError("initial.lateral", lateral, "steady | centred")
    return {
        "v0": _number(data, "speed", "initial", 0.0, 150.0),
        "s0": _number(data, "position", "initial", 0.0, 1e6, 0.0),
        "initial_lateral": lateral,
    }


def _control(data: Mapping[str, Any]) -> dict[str, Any]:
    _only(data, "control", ("dt", "max_substep"))
    dt = _number(data, "dt", "control", 1e-5, 0.1, 0.001)
    return {
        "dt": dt,
        "max_substep": _number(data, "max_substep", "control", 1e-6, dt, min(dt, 0.001)),
    }


def _end(data: Mapping[str, Any]) -> EndConditions:
    _only(data, "end", ("t_max", "stop_speed", "distance"))
    distance = data.get("distance")
    return EndConditions(
        t_max=_number(data, "t_max", "end", 1e-3, 1e5, 120.0),
        stop_speed=_number(data, "stop_speed", "end", 0.0, 50.0, 0.0),
        distance=None if distance is None else _number(data, "distance", "end", 0.0, 1e7),
    )


TOP_LEVEL_KEYS = (
    "name",
    "description",
    "vehicle",
    "track",
    "adhesion",
    "initial",
    "driver",
    "controller",
    "controller_failure",
    "control",
    "sensors",
    "end",
)


def scenario_fields(data: object) -> dict[str, Any]:
    """The keyword arguments of Scenario from a parsed scenario document, validated."""
    data = _mapping(data, "<document>")
    _only(data, "", TOP_LEVEL_KEYS)
    vehicle = _vehicle(_mapping(data.get("vehicle"), "vehicle"))
    fields = {
        "name": _name(data),
        "description": _description(data),
        **vehicle,
        "segments": _track(_mapping(data.get("track"), "track"), 2.0 * vehicle["params"].a),
        **_initial(_mapping(data.get("initial"), "initial")),
        **_control(_mapping(data.get("control"), "control")),
        "sensors": _sensors(_mapping(data.get("sensors"), "sensors")),
        "end": _end(_mapping(data.get("end"), "end")),
        **_adhesion(_mapping(data.get("adhesion"), "adhesion")),
        **_driver(_mapping(data.get("driver"), "driver")),
        **_controller(data.get("controller", "none")),
        "controller_failure_time": _controller_failure(data.get("controller_failure")),
    }
    _check_fault_axles(fields)
    _check_reachable(fields)
    return fields


def _check_reachable(fields: Mapping[str, Any]) -> None:
    """Every fault and unit failure can act: its time before end.t_max, its position before
    end.distance where the run ends there."""
    end: EndConditions = fields["end"]
    bounds = {"time": ("end.t_max", end.t_max), "position": ("end.distance", end.distance)}
    for i, fault in enumerate(fields["sensors"].faults):
        name, bound = bounds[fault.trigger]
        if bound is not None and fault.start >= bound:
            allowed = f"a {fault.trigger} before {name} = {bound:g}: the run ends before it acts"
            raise ScenarioError(f"sensors.faults[{i}].{fault.trigger}", fault.start, allowed)
    failure = fields["controller_failure_time"]
    if failure is not None and failure >= end.t_max:
        allowed = f"a time before end.t_max = {end.t_max:g}: the run ends before it acts"
        raise ScenarioError("controller_failure.time", failure, allowed)


def _check_fault_axles(fields: Mapping[str, Any]) -> None:
    """Every sensor fault names an axle the vehicle has."""
    n_axles = fields["params"].n_axles
    for i, fault in enumerate(fields["sensors"].faults):
        if fault.axle >= n_axles:
            allowed = f"an axle index in [0, {n_axles - 1}] ({n_axles} axle(s))"
            raise ScenarioError(f"sensors.faults[{i}].axle", fault.axle, allowed)
