"""WSP test programme files: a base scenario, the pass criteria every case shares, and the cases,
each a set of changes to the base plus criteria of its own; validated whole, every case's
scenario built, before any case runs.

    name: coach_en15595_style
    description: ...
    base: coach_wsp_base.yaml         # beside the file, or a shipped scenario
    reference:                        # the oracle's strategies: each case's reference is the
      strategies:                     # shortest stop of them (default: peak alone)
        - {name: peak, params: {}}
        - {name: conditioning, params: {condition_axles: 2, condition_slip: 0.3}}
    criteria:                         # metric: {max or min: limit, source: where it comes from}
      stopping_distance_extension: {max: 25.0, source: project default}
      wheel_lock_time_max: {max: 0.0, source: project default}
    cases:
      - name: low_zone_160
        description: emergency from 160 km/h into a low-adhesion zone the wheels clean
        set: {initial.speed: 44.4444, adhesion.contamination.zones.0.level: low}
        criteria:                     # a case's own: replaces the shared one, null drops it
          stopping_distance_extension: {max: 40.0, source: project default}

The base's controller section is ignored: the controller under test and the oracle replace it.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from rail_abs_controller import plugin_loader
from rail_abs_controller.errors import ControllerError
from rail_abs_controller.host import check_plugin
from rail_abs_sim.model.errors import ModelError, bounded_repr, shortened
from rail_abs_sim.model.scenario import scenario_document, scenario_from_mapping
from rail_abs_sim.model.scenario_yaml import parse, read_text
from rail_abs_sim.sweep.spec import SweepError, find_base, set_path

# what a criterion can bound: the analysis's scalar metrics the scorecard shows, and the
# stopping-distance extension over the reference (%)
CRITERION_METRICS = (
    "stopping_distance",
    "stopping_distance_extension",
    "mean_deceleration",
    "adhesion_utilisation",
    "wheel_lock_events",
    "wheel_lock_time_max",
    "wheel_lock_time_total",
    "lock_slide_distance_max",
    "time_above_slip_threshold",
    "air_vented",
    "air_consumption",
    "vent_cycles",
    "supervision_events",
    "max_y_q",
    "controller_fault_time",
)
TOP_KEYS = ("name", "description", "base", "reference", "criteria", "cases")
STRATEGY_KEYS = ("name", "params")
CASE_KEYS = ("name", "description", "set", "criteria")


class ProgrammeError(ValueError):
    """A programme file is malformed; the message names the field, the value and what is
    allowed."""

    def __init__(self, field: str, value: object, allowed: str) -> None:
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(
            f"programme field {field} = {bounded_repr(value)} is invalid: allowed "
            f"{shortened(allowed)}"
        )


@dataclass(frozen=True)
class Criterion:
    """A pass criterion: the metric's value at most (bound "max") or at least ("min") limit."""

    metric: str
    bound: str  # "max" or "min"
    limit: float  # in the metric's unit
    source: str  # where the limit comes from, or "project default"

    def passed(self, value: float | None) -> bool:
        """A missing or NaN value fails: what cannot be measured is not passed."""
        if value is None or math.isnan(value):
            return False
        return value <= self.limit if self.bound == "max" else value >= self.limit


@dataclass(frozen=True)
class Strategy:
    """One way the oracle brakes: a name and the oracle plugin's parameters."""

    name: str
    params: Mapping[str, float]


PEAK = Strategy("peak", MappingProxyType({}))


@dataclass(frozen=True)
class ProgrammeCase:
    """One run of the programme: its scenario without a controller, and its criteria."""

    name: str
    description: str
    document: Mapping[str, Any]  # the scenario document, validated, controller None
    criteria: tuple[Criterion, ...]


@dataclass(frozen=True)
class Programme:
    """A validated programme."""

    name: str
    description: str
    path: Path
    cases: tuple[ProgrammeCase, ...]
    strategies: tuple[Strategy, ...] = (PEAK,)  # the reference: the shortest stop of these


def programme_hash(programme: Programme) -> str:
    """A hash of what the programme runs and judges: every case's whole scenario and criteria,
    and the reference's strategies (not the file's layout or comments)."""
    content = {"name": programme.name, "cases": programme.cases, "strategies": programme.strategies}
    text = json.dumps(_plain(content), sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _plain(value: Any) -> Any:
    """value as JSON's types: dataclasses and mappings as dicts, tuples as lists."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def default_programme() -> Path:
    """The shipped coach programme (programmes/coach_en15595_style.yaml)."""
    here = Path(__file__).resolve().parents[1]
    for folder in (here.parent / "programmes", *_installed()):
        if (folder / "coach_en15595_style.yaml").is_file():
            return folder / "coach_en15595_style.yaml"
    raise ProgrammeError("--programme", None, "a programme file (the shipped one was not found)")


def _installed() -> list[Path]:
    try:
        from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

        return [Path(get_package_share_directory("rail_abs_sim")) / "programmes"]
    except (ImportError, LookupError, ValueError):
        return []


def load_programme(path: str | Path) -> Programme:
    """Read and validate a programme file; ProgrammeError names the bad field."""
    path = Path(path)
    try:
        data = parse(read_text(path), str(path))
    except ModelError as err:
        raise ProgrammeError("<file>", str(path), str(err)) from None
    return programme_from_mapping(data, path)


def programme_from_mapping(data: object, path: Path) -> Programme:
    mapping = _mapping(data, "<document>", "a mapping of " + ", ".join(TOP_KEYS))
    _only(mapping, TOP_KEYS, "")
    name = mapping.get("name")
    if not isinstance(name, str) or not name:
        raise ProgrammeError("name", name, "a non-empty string")
    try:
        base = find_base(mapping.get("base"), path)
    except SweepError as err:
        raise ProgrammeError(err.field, err.value, err.allowed) from None
    shared = _criteria(mapping.get("criteria", {}), "criteria")
    raw = mapping.get("cases")
    if not isinstance(raw, list) or not raw:
        raise ProgrammeError("cases", raw, "a non-empty list of {name, description, set, criteria}")
    cases = tuple(_case(item, f"cases[{i}]", base, shared) for i, item in enumerate(raw))
    _unique([case.name for case in cases], "cases")
    n_axles = scenario_from_mapping(cases[0].document).params.n_axles
    default = {"strategies": [{"name": PEAK.name}]}
    strategies = _strategies(mapping.get("reference", default), n_axles)
    return Programme(name, str(mapping.get("description", "")), path, cases, strategies)


def _unique(names: list[str], field: str) -> None:
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ProgrammeError(field, twice[0], "names that appear once")


def _strategies(raw: object, n_axles: int) -> tuple[Strategy, ...]:
    """The reference's strategies, each checked against the oracle plugin's parameters."""
    section = _mapping(raw, "reference", "a mapping {strategies: [{name, params}, ...]}")
    _only(section, ("strategies",), "reference.")
    items = section.get("strategies")
    if not isinstance(items, list) or not items:
        raise ProgrammeError("reference.strategies", items, "a non-empty list of {name, params}")
    oracle = plugin_loader.load("oracle")
    out = []
    for i, item in enumerate(items):
        where = f"reference.strategies[{i}]"
        entry = _mapping(item, where, "a mapping {name, params}")
        _only(entry, STRATEGY_KEYS, f"{where}.")
        name = entry.get("name")
        if not isinstance(name, str) or not name.isidentifier():
            raise ProgrammeError(f"{where}.name", name, "a name of letters, digits and _")
        params = _mapping(entry.get("params", {}), f"{where}.params", "a mapping of name: value")
        try:
            check_plugin(oracle, dict(params), n_axles)
        except (ControllerError, TypeError, ValueError) as err:
            raise ProgrammeError(f"{where}.params", dict(params), str(err)) from None
        out.append(Strategy(name, MappingProxyType(dict(params))))
    _unique([strategy.name for strategy in out], "reference.strategies")
    return tuple(out)


def _case(
    item: object, where: str, base: Mapping[str, Any], shared: Mapping[str, Criterion | None]
) -> ProgrammeCase:
    entry = _mapping(item, where, "a mapping of " + ", ".join(CASE_KEYS))
    _only(entry, CASE_KEYS, f"{where}.")
    name = entry.get("name")
    if not isinstance(name, str) or not name.isidentifier():
        raise ProgrammeError(f"{where}.name", name, "a name of letters, digits and _")
    changes = _mapping(entry.get("set", {}), f"{where}.set", "a mapping of dotted path: value")
    document = copy.deepcopy(dict(base))
    document["controller"] = None
    for key, value in changes.items():
        try:
            set_path(document, str(key), value, where=f"{where}.set")
        except SweepError as err:
            raise ProgrammeError(err.field, err.value, err.allowed) from None
    try:
        scenario = scenario_from_mapping(document)
    except ModelError as err:
        raise ProgrammeError(f"{where}.set", dict(changes), f"a valid scenario ({err})") from None
    own = _criteria(entry.get("criteria", {}), f"{where}.criteria")
    merged = {**shared, **own}
    criteria = tuple(c for c in merged.values() if c is not None)
    description = str(entry.get("description", ""))
    return ProgrammeCase(name, description, scenario_document(scenario), criteria)


def _criteria(raw: object, where: str) -> dict[str, Criterion | None]:
    mapping = _mapping(raw, where, "a mapping of metric: {max or min, source}")
    out: dict[str, Criterion | None] = {}
    for metric, spec in mapping.items():
        here = f"{where}.{metric}"
        if metric not in CRITERION_METRICS:
            raise ProgrammeError(here, metric, f"one of {list(CRITERION_METRICS)}")
        if spec is None:
            out[metric] = None  # a case's null drops the shared criterion
            continue
        entry = _mapping(spec, here, "{max: limit, source} or {min: limit, source}")
        _only(entry, ("max", "min", "source"), f"{here}.")
        bounds = [b for b in ("max", "min") if b in entry]
        if len(bounds) != 1:
            raise ProgrammeError(here, dict(entry), "exactly one of max or min")
        limit = entry[bounds[0]]
        if (
            isinstance(limit, bool)
            or not isinstance(limit, int | float)
            or not math.isfinite(limit)
        ):
            raise ProgrammeError(f"{here}.{bounds[0]}", limit, "a finite number")
        source = entry.get("source")
        if not isinstance(source, str) or not source:
            raise ProgrammeError(f"{here}.source", source, 'a source, or "project default"')
        out[metric] = Criterion(metric, bounds[0], float(limit), source)
    return out


def _mapping(value: object, where: str, allowed: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ProgrammeError(where, value, allowed)
    return value


def _only(mapping: Mapping[str, Any], keys: tuple[str, ...], prefix: str) -> None:
    unknown = sorted((k for k in mapping if k not in keys), key=str)  # 1: x is an int key
    if unknown:
        raise ProgrammeError(f"{prefix}{unknown[0]}", mapping[unknown[0]], f"one of {list(keys)}")
