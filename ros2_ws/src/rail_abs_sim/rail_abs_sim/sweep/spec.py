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

import collections
import copy
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from rail_abs_controller import plugin_loader
from rail_abs_controller.api import check_truth_access
from rail_abs_controller.errors import ControllerError
from rail_abs_controller.host import check_plugin
from rail_abs_sim.model.errors import ModelError, bounded_repr, shortened
from rail_abs_sim.model.scenario import (
    Scenario,
    scenario_dir,
    scenario_document,
    scenario_from_mapping,
)
from rail_abs_sim.model.scenario_yaml import parse, read_text

T = TypeVar("T")
CONTROLLERS_AXIS = ("controller", "controller.name")  # what the controllers key sets


class SweepError(ValueError):
    """A sweep file is malformed; the message names the field, the value and what is allowed."""

    def __init__(self, field: str, value: object, allowed: str) -> None:
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(
            f"sweep field {field} = {bounded_repr(value)} is invalid: allowed {shortened(allowed)}"
        )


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
    cases: Sequence[Case]  # Cases, made when asked for; or a tuple


TOP_KEYS = ("name", "description", "base", "factors", "design", "controllers", "seeds")
MAX_CASES = 10_000  # the most cases a sweep file may give, unless raised (sweep --max-cases)


def load_sweep(path: str | Path, max_cases: int = MAX_CASES) -> SweepSpec:
    """Read and validate a sweep file of at most max_cases cases; SweepError names the bad
    field."""
    path = Path(path)
    try:
        data = parse(read_text(path), str(path))
    except ModelError as err:
        raise SweepError("<file>", str(path), str(err)) from None
    return sweep_from_mapping(data, path, max_cases)


def sweep_from_mapping(data: object, path: Path, max_cases: int = MAX_CASES) -> SweepSpec:
    if not isinstance(data, Mapping):
        raise SweepError("<document>", data, "a mapping of " + ", ".join(TOP_KEYS))
    unknown = sorted((k for k in data if k not in TOP_KEYS), key=str)
    if unknown:
        raise SweepError(str(unknown[0]), data[unknown[0]], f"one of {list(TOP_KEYS)}")
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise SweepError("name", name, "a non-empty string")
    base = find_base(data.get("base"), path)
    factors = _factors(data.get("factors"), max_cases)
    controllers = _controllers(data.get("controllers"), base)
    seeds = _seeds(data.get("seeds"))
    grid = _design(data.get("design", "full"), tuple(factors.values()), max_cases)
    _check_count(len(controllers) * len(seeds) * len(grid), max_cases, grid, controllers, seeds)
    cases = Cases(base, tuple(factors), controllers, seeds, grid)
    cases.check()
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


def _factors(value: object, max_cases: int) -> dict[str, tuple[Any, ...]]:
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
        values = _values(raw, here, max_cases)
        if not values:
            raise SweepError(here, raw, "at least one value")
        factors[key] = values
    return factors


def _values(raw: object, here: str, max_cases: int) -> tuple[Any, ...]:
    if isinstance(raw, list):
        return tuple(raw)
    if not isinstance(raw, Mapping) or set(raw) - {"from", "to", "count", "step"}:
        raise SweepError(here, raw, "a list of values, or {from, to, count} or {from, to, step}")
    start, stop = _finite(raw, "from", here), _finite(raw, "to", here)
    if ("count" in raw) == ("step" in raw):
        raise SweepError(here, raw, "exactly one of count or step")
    if "count" in raw:
        count = raw["count"]
        if not isinstance(count, int) or isinstance(count, bool) or not 1 <= count <= max_cases:
            allowed = f"an integer from 1 to {max_cases} (--max-cases)"
            raise SweepError(f"{here}.count", count, allowed)
        return tuple(float(v) for v in np.linspace(start, stop, count))
    step = _finite(raw, "step", here)
    if step <= 0.0 or stop < start:
        raise SweepError(f"{here}.step", step, "> 0, with to >= from")
    steps = (stop - start) / step
    if steps >= max_cases:
        allowed = f"a step giving at most {max_cases} values (--max-cases); it gives {steps:.3g}"
        raise SweepError(f"{here}.step", step, allowed)
    count = math.floor(steps + 1e-9) + 1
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


class MadeWhenAsked(Sequence[T]):
    """A sequence whose items are made when asked for (make(i)), never held together."""

    item = "item"  # what an item is called in an IndexError

    def make(self, i: int) -> T:
        raise NotImplementedError

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        if not -len(self) <= i < len(self):
            raise IndexError(f"{self.item} {i} of {len(self)}")
        return self.make(i % len(self))


class Grid(MadeWhenAsked[tuple[Any, ...]]):
    """The factors' combinations in itertools.product's order (the last factor fastest), or the
    chosen ones of them, each made when asked for: a grid is never held whole."""

    item = "combination"

    def __init__(self, values: tuple[tuple[Any, ...], ...], chosen: Sequence[int] | None = None):
        self.values, self.size = values, math.prod(len(v) for v in values)
        self.chosen = chosen

    def __len__(self) -> int:
        return self.size if self.chosen is None else len(self.chosen)

    def make(self, i: int) -> tuple[Any, ...]:
        index = i if self.chosen is None else self.chosen[i]
        combination = []
        for values in reversed(self.values):
            index, at = divmod(index, len(values))
            combination.append(values[at])
        return tuple(reversed(combination))


class Cases(MadeWhenAsked[Case]):
    """Every case of a sweep (the controllers, then the seeds, then the grid, the last fastest),
    each made from the base when asked for: the cases' documents are never held together."""

    item = "case"

    def __init__(
        self,
        base: Mapping[str, Any],
        paths: tuple[str, ...],
        controllers: Sequence[Mapping[str, Any]],
        seeds: Sequence[int | None],
        grid: Grid,
    ) -> None:
        self.base, self.paths, self.grid = base, paths, grid
        self.controllers, self.seeds = tuple(controllers), tuple(seeds)

    def __len__(self) -> int:
        return len(self.controllers) * len(self.seeds) * len(self.grid)

    def make(self, i: int) -> Case:
        rest, at_grid = divmod(i, len(self.grid))
        at_controller, at_seed = divmod(rest, len(self.seeds))
        factors = dict(zip(self.paths, self.grid[at_grid], strict=True))
        controller, seed = self.controllers[at_controller], self.seeds[at_seed]
        return _case(i, self.base, factors, controller, seed)

    def check(self) -> None:
        """Make every case once: one that is no valid scenario raises its SweepError now."""
        collections.deque(self, maxlen=0)  # each made, and dropped


def _design(value: object, values: tuple[tuple[Any, ...], ...], max_cases: int) -> Grid:
    grid = Grid(values)
    if value == "full":
        return grid
    if not isinstance(value, Mapping) or set(value) - {"random", "seed"} or "random" not in value:
        raise SweepError("design", value, "full, or {random: N, seed: S}")
    n, seed = value["random"], value.get("seed", 0)
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= min(len(grid), max_cases):
        allowed = f"an integer in [1, {min(len(grid), max_cases)}] (the grid has {len(grid)})"
        raise SweepError("design.random", n, allowed)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise SweepError("design.seed", seed, "an integer >= 0")
    chosen = np.random.default_rng(seed).choice(len(grid), size=n, replace=False)
    return Grid(values, sorted(chosen.tolist()))


def _check_count(
    count: int, max_cases: int, grid: Grid, controllers: Sequence[Any], seeds: Sequence[Any]
) -> None:
    """Refuse more than max_cases cases, before any is built."""
    if count > max_cases:
        how = f"{len(grid)} combinations x {len(controllers)} controllers x {len(seeds)} seeds"
        allowed = f"at most {max_cases} cases (sweep --max-cases N raises it); {how}"
        raise SweepError("<cases>", count, allowed)


def _case(
    index: int,
    base: Mapping[str, Any],
    factors: dict[str, Any],
    controller: Mapping[str, Any],
    seed: int | None,
) -> Case:
    document = copied_along(base, factors)
    document["controller"] = (
        None if controller["name"] == "none" else copy.deepcopy(dict(controller))
    )
    for path, value in factors.items():
        set_path(document, path, value)
    if seed is not None:
        document.setdefault("sensors", {})
        document["sensors"] = {**(document["sensors"] or {}), "seed": seed}
    where = ", ".join(f"{k} = {bounded_repr(v)}" for k, v in factors.items()) or "the base"
    try:
        scenario = scenario_from_mapping(document)
    except ModelError as err:
        field = _blame(str(err), factors)
        raise SweepError(
            field, where, f"a valid scenario for {controller['name']} ({err})"
        ) from None
    _check_controller(scenario, controller["name"], factors)
    return Case(index, factors, controller["name"], seed, scenario_document(scenario))


def factor_label(value: Any) -> Any:
    """A factor's value as its column in the results holds it: a scalar as it is, a list or a
    mapping (a sensor's faults, say) as JSON text."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return json.dumps(value, sort_keys=True, default=str)


def copied_along(base: Mapping[str, Any], paths: Iterable[str]) -> dict[str, Any]:
    """base, with the mappings and lists on each dotted path copied (the rest shared), so that
    set_path along them leaves base as it was (a whole deep copy per case would take most of a
    sweep's check)."""
    document = dict(base)
    for path in paths:
        here: Any = document
        for part in path.split(".")[:-1]:
            key: Any = int(part) if isinstance(here, list) and part.isdigit() else part
            try:
                child = here[key]
            except (KeyError, IndexError, TypeError):
                break
            if not isinstance(child, dict | list):
                break
            here[key] = child = copy.copy(child)
            here = child
    return document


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
