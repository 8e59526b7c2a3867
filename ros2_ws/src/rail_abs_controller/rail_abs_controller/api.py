"""The controller plugin interface: plain Python, no rclpy.

A controller sees one `ControllerInput` per control period and answers with one
`ControllerOutput`. The host node builds the input from messages and publishes the output, and the
in-process runner of `rail_abs_sim` calls the same `step`, so one class serves both routes.

Write your own controller by subclassing `Controller`, listing its parameters in `PARAMETERS` and
the optional inputs it reads in `INPUTS`, and registering the class in the
`rail_abs_controller.plugins` entry-point group.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from types import MappingProxyType
from typing import Any, ClassVar

from rail_abs_controller.errors import ControllerParameterError, TruthAccessError

# Valve modes, as BrakeCommand.MODE_*. A dump/hold valve pair does what the mode says; a
# pressure-following valve goes to the pressure whatever the mode (docs/controllers.md).
MODE_APPLY = 0  # dump/hold: fill toward the driver's demand
MODE_HOLD = 1  # dump/hold: hold the present pressure (less a stated leak)
MODE_VENT = 2  # dump/hold: vent the cylinder

# Optional inputs a controller may read, with their topics: ControllerInput.axle_speed_measured
# comes from the sensors, ControllerInput.pressure from the brake status.
OPTIONAL_INPUTS: Mapping[str, str] = MappingProxyType(
    {"sensors": "rail/sensors/axle_speed", "brake_status": "rail/brake/status"}
)


@dataclass(frozen=True)
class ParamSpec:
    """A controller parameter: default, range and meaning."""

    default: float  # default value, in the unit of the description
    minimum: float  # smallest allowed value
    maximum: float  # largest allowed value
    description: str  # meaning and unit


@dataclass(frozen=True)
class ControllerInput:
    """What a controller sees at step k. Tuples hold one entry per axle.

    The fields of TRUTH_FIELDS come from the plant's truth state; with truth inputs off
    (`measured_only`) they are NaN, as a unit on a train never has them.
    """

    t: float  # simulated time of the state answered (s)
    step: int  # step index k of the state answered (-)
    v: float  # vehicle speed from the truth state (m/s); truth
    acceleration: float  # vehicle longitudinal acceleration (m/s^2); truth
    demand_pressure: float  # driver's demanded cylinder pressure (Pa)
    wheel_radius: float  # nominal rolling radius r0 (m)
    omega: tuple[float, ...]  # true wheel spin per axle, mean of left and right (rad/s); truth
    axle_speed_measured: tuple[float, ...]  # sensor axle speed per axle (rad/s); "sensors"
    creepage_x: tuple[float, ...]  # longitudinal creepage per axle, the larger wheel (-); truth
    creepage_y: tuple[float, ...]  # lateral creepage per axle (-); truth
    slip_resultant: tuple[float, ...]  # resultant creepage per axle, the larger wheel (-); truth
    pressure: tuple[float, ...]  # present cylinder pressure per axle (Pa); "brake_status"
    # the sample's flag per axle: False where it dropped out or had no pulse (-); "sensors"
    axle_speed_valid: tuple[bool, ...] = ()
    # the longitudinal accelerometer (m/s^2); NaN where none is fitted or read; "sensors"
    acceleration_measured: float = math.nan

    @classmethod
    def of(cls, *values: Any) -> ControllerInput:
        """The input of every field's value, in order: the value ControllerInput(*values)
        builds (equal, as immutable), in half its time (the in-process runner's every step)."""
        inp = object.__new__(cls)
        inp.__dict__.update(zip(_INPUT_FIELDS, values, strict=True))
        return inp


_INPUT_FIELDS = tuple(f.name for f in fields(ControllerInput))  # of() relies on no __post_init__


FAULT_FAILED = 4  # AbsStatus.FAULT_FAILED: the unit failed (a scenario's controller_failure)


def failure_detail(time: float) -> str:
    """AbsStatus.fault_detail of a unit that failed at time (s), in the graph and in process."""
    return f"the unit failed at {time:g} s (the scenario's controller_failure): the demand"


@dataclass(frozen=True)
class ControllerOutput:
    """A controller's answer. Tuples hold one entry per axle."""

    pressure: tuple[float, ...]  # commanded cylinder pressure (Pa), 0 <= p <= demand
    mode: tuple[int, ...]  # valve mode, MODE_*
    slip: tuple[float, ...]  # slip the controller acted on (-)
    active: bool  # False below the cut-out speed (demand passed through)
    # per axle: the controller found the sensor faulty, its valve at the demand; () unknown
    sensor_fault: tuple[bool, ...] = ()


def fail_safe(inp: ControllerInput) -> ControllerOutput:
    """The driver's demand on every axle, the WSP out of the loop: the answer of a failed unit,
    or of a controller whose answer is refused (the host's fallback), in the graph and in
    process alike."""
    n = len(inp.slip_resultant)
    return ControllerOutput(
        (inp.demand_pressure,) * n, (MODE_APPLY,) * n, inp.slip_resultant, False
    )


class Controller(ABC):
    """Base of every controller plugin. Subclasses set NAME and PARAMETERS and define step()."""

    NAME: ClassVar[str]
    PARAMETERS: ClassVar[Mapping[str, ParamSpec]]
    # the optional inputs step() reads, from OPTIONAL_INPUTS; the host subscribes to these only
    # and fills the fields of the others with NaN (truth state and demand always come)
    INPUTS: ClassVar[frozenset[str]] = frozenset(OPTIONAL_INPUTS)
    # True where step() cannot work without the truth (the paper's bang_bang): such a plugin
    # refuses to run with truth inputs off (check_truth_access)
    NEEDS_TRUTH: ClassVar[bool] = False
    # True for the oracle only: the plant itself caps each axle's cylinder pressure at what its
    # peak creep force can hold (Plant peak_hold; a reference, not a unit: in process only)
    PEAK_HOLD: ClassVar[bool] = False

    def __init__(self, n_axles: int, params: Mapping[str, float] | None = None) -> None:
        if n_axles < 1:
            msg = f"n_axles = {n_axles!r}: a controller needs at least one axle"
            raise ControllerParameterError(msg)
        self.n_axles = n_axles
        self.params = resolve_params(self.NAME, self.PARAMETERS, params or {})

    @abstractmethod
    def step(self, inp: ControllerInput) -> ControllerOutput:
        """Answer the state of step k with one pressure command per axle."""

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget internal state before a new run. Stateless controllers need not override."""

    def threshold(self) -> float:
        """The slip threshold reported in AbsStatus, or NaN where the controller has none."""
        return float(self.params.get("threshold", math.nan))

    def hysteresis(self) -> float:
        """The hysteresis band reported in AbsStatus, or NaN where the controller has none."""
        return float(self.params.get("hysteresis", math.nan))


TRUTH_FIELDS = ("v", "acceleration", "omega", "creepage_x", "creepage_y", "slip_resultant")


def measured_only(inp: ControllerInput) -> ControllerInput:
    """inp with every field of TRUTH_FIELDS NaN: what a controller sees with truth inputs off."""
    nan_axles = (math.nan,) * len(inp.omega)
    blank: dict[str, Any] = {
        name: nan_axles if isinstance(getattr(inp, name), tuple) else math.nan
        for name in TRUTH_FIELDS
    }
    return replace(inp, **blank)


def check_truth_access(cls: type[Controller], truth_inputs: bool) -> None:
    """TruthAccessError where cls needs the truth and truth inputs are off."""
    if cls.NEEDS_TRUTH and not truth_inputs:
        msg = (
            f"controller {cls.NAME!r} reads the true creepages and vehicle speed, which a unit on "
            "a train never measures; it cannot run with truth_inputs false (allowed: true, or "
            "a controller that works on the sensors, such as rule_based)"
        )
        raise TruthAccessError(msg)


def resolve_params(
    name: str, specs: Mapping[str, ParamSpec], given: Mapping[str, float]
) -> dict[str, float]:
    """Defaults overlaid with `given`; every value finite and inside its range."""
    unknown = sorted(set(given) - set(specs))
    if unknown:
        msg = f"controller {name!r}: unknown parameter(s) {unknown}; allowed: {sorted(specs)}"
        raise ControllerParameterError(msg)
    values = {key: spec.default for key, spec in specs.items()}
    for key, raw in given.items():
        spec = specs[key]
        value = float(raw)
        if not (math.isfinite(value) and spec.minimum <= value <= spec.maximum):
            msg = (
                f"controller {name!r}: parameter {key} = {raw!r} is outside "
                f"[{spec.minimum}, {spec.maximum}] ({spec.description})"
            )
            raise ControllerParameterError(msg)
        values[key] = value
    return values
