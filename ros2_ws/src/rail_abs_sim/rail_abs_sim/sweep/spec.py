"""Sweep files: a base scenario, factors over it, the controllers and seeds; validated whole,
every case built and checked, before any case runs.

    name: paper_adhesion_speed
    base: paper.yaml                 # a path beside the sweep file, or a shipped scenario
    factors:                         # dotted paths into the scenario document
      adhesion.condition: [dry, wet, paper, low, very_low]
      initial.speed: {from: 10.0, to: 30.0, count: 5}     # or {from, to, step}
      controller.params.threshold: [0.15, 0.18]
    design: full                     # or {random: 100, seed: 1}: that many cases of the grid
    controllers: [bang_bang, {name: rule_based, params: {slip_vent: 0.1}}, none]
    seeds: [0, 1]                    # sensors.seed of each case (default: the base's)

A path's list indices are numbers (driver.steps.0.demand). controller.params.<key> sets a
parameter of each case's controller; controller.truth_inputs the measured-only switch. Each case
is a plain scenario document (Case.document), runnable alone with run_scenario.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rail_abs_controller import plugin_loader
from rail_abs_controller.api import check_truth_access
from rail_abs_controller.errors import ControllerError
from rail_abs_controller.host import check_plugin
from rail_abs_sim.model.errors import ModelError
from rail_abs_sim.model.scenario import (
    Scenario,
    scenario_dir,
    scenario_document,
    scenario_from_mapping,
)
from rail_abs_sim.model.scenario_yaml import parse, read_text

CONTROLLERS_AXIS = ("controller", "controller.name")  # what the controllers key sets


class SweepError(ValueError):
    """A sweep file is malformed; the message names the field, the value and what is allowed."""

    def __init__(self, field: str, value: object, allowed: str) -> None:
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(f"sweep field {field} = {value!r} is invalid: allowed {allowed}")


@dataclass(frozen=True)
class Case:
    """One run of the sweep: where it sits in the matrix, and its whole scenario."""

    index: int  # position in the sweep (-)
    factors: Mapping[str, Any]  # factor path: value
    controller: str  # plugin name, or "none"
    seed: int | None  # sensors.seed, None: the base's
    document: Mapping[str, Any]  # the scenario document, validated (scenario_document)

    def scenario(self) -> Scenario:
        return scenario_from_mapping(self.document)


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: its name, file and every case."""

    name: str
    path: Path  # the sweep file
    factors: Mapping[str, tuple[Any, ...]]  # path: its values
    controllers: tuple[str, ...]
    cases: tuple[Case, ...]


TOP_KEYS = ("name", "description", "base", "factors", "design", "controllers", "seeds")


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file; SweepError names the bad field."""
    path = Path(path)
    try:
        data = parse(read_text(path), str(path))
    except ModelError as err:
        raise SweepError("<file>", str(path), str(err)) from None
    return sweep_from_mapping(data, path)


def sweep_from_mapping(data: object, path: Path) -> SweepSpec:
    if not isinstance(data, Mapping):
        raise SweepError("<document>", data, "a mapping of " + ", ".join(TOP_KEYS))
    unknown = sorted(set(map(str, data)) - set(TOP_KEYS))
    if unknown:
        raise SweepError(unknown[0], data[unknown[0]], f"one of {list(TOP_KEYS)}")
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise SweepError("name", name, "a non-empty string")
    base = find_base(data.get("base"), path)
    factors = _factors(data.get("factors"))
    controllers = _controllers(data.get("controllers"), base)
    seeds = _seeds(data.get("seeds"))
    grid = list(itertools.product(*factors.values())) if factors else [()]
    grid = _design(data.get("design", "full"), grid)
    combos = itertools.product(controllers, seeds, grid)
    cases = tuple(
        _case(i, base, dict(zip(factors, values, strict=True)), controller, seed)
        for i, (controller, seed, values) in enumerate(combos)
    )
    names = tuple(c["name"] for c in controllers)
    return SweepSpec(name, path, factors, names, cases)


def find_base(value: object, path: Path) -> dict[str, Any]:
    if not isinstance(value, str) or not value:
        raise SweepError("base", value, "a scenario file beside the sweep file, or a shipped one")
    for candidate in (path.parent / value, *(folder / value for folder in shipped_dirs())):
        if candidate.is_file():
            try:
                document = parse(read_text(candidate), str(candidate))
                scenario_from_mapping(document)
            except ModelError as err:
                raise SweepError("base", value, f"a valid scenario ({err})") from None
            return document
    folders = ", ".join(str(f) for f in shipped_dirs())
    raise SweepError("base", value, f"a file beside {path.name} or in {folders}")


def shipped_dirs() -> list[Path]:
    """Where the shipped scenarios are: the source tree's folder, or the installed share."""
    folders = [scenario_dir()]
    try:
        from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

        folders.append(Path(get_package_share_directory("rail_abs_sim")) / "scenarios")
    except (ImportError, LookupError, ValueError):
        pass
    return [f for f in folders if f.is_dir()]


def _factors(value: object) -> dict[str, tuple[Any, ...]]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise SweepError("factors", value, "a mapping of dotted path: values")
    factors = {}
    for key, raw in value.items():
        here = f"factors.{key}"
        if not isinstance(key, str) or not key or any(not p for p in key.split(".")):
            raise SweepError("factors", key, "a dotted path such as initial.speed")
        if key in CONTROLLERS_AXIS:  # it would run another plugin than the row's label names
            raise SweepError(here, raw, "no factor: list the plugins under controllers: [...]")
        values = _values(raw, here)
        if not values:
            raise SweepError(here, raw, "at least one value")
        factors[key] = values
    return factors


def _values(raw: object, here: str) -> tuple[Any, ...]:
    if isinstance(raw, list):
        return tuple(raw)
    if not isinstance(raw, Mapping) or set(raw) - {"from", "to", "count", "step"}:
        raise SweepError(here, raw, "a list of values, or {from, to, count} or {from, to, step}")
    start, stop = _finite(raw, "from", here), _finite(raw, "to", here)
    if ("count" in raw) == ("step" in raw):
        raise SweepError(here, raw, "exactly one of count or step")
    if "count" in raw:
        count = raw["count"]
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise SweepError(f"{here}.count", count, "an integer >= 1")
        return tuple(float(v) for v in np.linspace(start, stop, count))
    step = _finite(raw, "step", here)
    if step <= 0.0 or stop < start:
        raise SweepError(f"{here}.step", step, "> 0, with to >= from")
    count = math.floor((stop - start) / step + 1e-9) + 1
    return tuple(start + i * step for i in range(count))


def _finite(raw: Mapping[str, Any], key: str, here: str) -> float:
    value = raw.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SweepError(f"{here}.{key}", value, "a finite number")
    return float(value)


def _controllers(value: object, base: Mapping[str, Any]) -> list[dict[str, Any]]:
    if value is None:
        section = base.get("controller")
        return [{"name": "none"}] if section in (None, "none") else [dict(section)]
    if not isinstance(value, list) or not value:
        raise SweepError("controllers", value, "a non-empty list of names or {name, params}")
    out = []
    for i, item in enumerate(value):
        entry = {"name": item} if isinstance(item, str) or item is None else item
        if not isinstance(entry, Mapping) or not isinstance(entry.get("name", "none"), str):
            raise SweepError(f"controllers[{i}]", item, "a plugin name, none, or {name, params}")
        name = entry.get("name") or "none"
        if name != "none":
            try:
                plugin_loader.load(name)
            except ControllerError as err:
                raise SweepError(f"controllers[{i}].name", name, str(err)) from None
        out.append({**entry, "name": name})
    return out


def _seeds(value: object) -> list[int | None]:
    if value is None:
        return [None]
    if not isinstance(value, list) or not value:
        raise SweepError("seeds", value, "a non-empty list of integers >= 0")
    seeds: list[int | None] = []
    for seed in value:
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise SweepError("seeds", value, "a non-empty list of integers >= 0")
        seeds.append(seed)
    return seeds


def _design(value: object, grid: list[tuple[Any, ...]]) -> list[tuple[Any, ...]]:
    if value == "full":
        return grid
    if not isinstance(value, Mapping) or set(value) - {"random", "seed"} or "random" not in value:
        raise SweepError("design", value, "full, or {random: N, seed: S}")
    n, seed = value["random"], value.get("seed", 0)
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= len(grid):
        raise SweepError("design.random", n, f"an integer in [1, {len(grid)}] (the grid's size)")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise SweepError("design.seed", seed, "an integer >= 0")
    chosen = np.random.default_rng(seed).choice(len(grid), size=n, replace=False)
    return [grid[i] for i in sorted(chosen.tolist())]


def _case(
    index: int,
    base: Mapping[str, Any],
    factors: dict[str, Any],
    controller: Mapping[str, Any],
    seed: int | None,
) -> Case:
    document = copy.deepcopy(dict(base))
    document["controller"] = (
        None if controller["name"] == "none" else copy.deepcopy(dict(controller))
    )
    for path, value in factors.items():
        set_path(document, path, value)
    if seed is not None:
        document.setdefault("sensors", {})
        document["sensors"] = {**(document["sensors"] or {}), "seed": seed}
    where = ", ".join(f"{k} = {v!r}" for k, v in factors.items()) or "the base"
    try:
        scenario = scenario_from_mapping(document)
    except ModelError as err:
        field = _blame(str(err), factors)
        raise SweepError(
            field, where, f"a valid scenario for {controller['name']} ({err})"
        ) from None
    _check_controller(scenario, controller["name"], factors)
    return Case(index, factors, controller["name"], seed, scenario_document(scenario))


def set_path(document: dict[str, Any], path: str, value: Any, where: str = "factors") -> None:
    """document at the dotted path = value; mappings missing on the way are created. A bad
    path is a SweepError on the field where.path."""
    parts = path.split(".")
    here: Any = document
    for i, part in enumerate(parts):
        at = ".".join(parts[:i]) or "the document"
        key: Any = part
        if isinstance(here, list):
            if not (part.isdigit() and int(part) < len(here)):
                allowed = f"an index of {at} (0 to {len(here) - 1})"
                raise SweepError(f"{where}.{path}", part, allowed)
            key = int(part)
        elif not isinstance(here, dict):
            raise SweepError(f"{where}.{path}", part, f"a path into a mapping ({at} is not)")
        if i == len(parts) - 1:
            here[key] = value
            return
        if isinstance(here, dict) and here.get(key) is None:
            here[key] = {}
        here = here[key]


def _blame(message: str, factors: Mapping[str, Any]) -> str:
    """The factor the scenario error is about (by its field), else factors."""
    named = message.split(" = ", 1)[0].removeprefix("scenario field ")
    for path in factors:  # the factor the field is, else the one it lies in
        if named == path:
            return f"factors.{path}"
    for path in factors:
        if named.startswith(path) or path.startswith(named):
            return f"factors.{path}"
    return "factors" if factors else "base"


def _check_controller(scenario: Scenario, name: str, factors: Mapping[str, Any]) -> None:
    if scenario.controller is None:
        return
    field = next((f"factors.{p}" for p in factors if p.startswith("controller.")), "controllers")
    try:
        cls = plugin_loader.load(scenario.controller)
        check_plugin(cls, dict(scenario.controller_params), scenario.params.n_axles)
        check_truth_access(cls, scenario.truth_inputs)
    except ControllerError as err:
        raise SweepError(field, name, str(err)) from None
