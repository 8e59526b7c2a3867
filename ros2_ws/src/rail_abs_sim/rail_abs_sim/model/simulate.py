"""In-process scenario runner: a whole stop with a Python controller and no ROS.

Order per control step k (the lock-step graph order): observe the state k -> the controller
answers state k -> the valve hook turns the answer into the valve command -> the plant steps with
it to k + 1. A valve hook takes (t, pressures, demand, modes) and gives (pressures, modes), the
command the valves carry out. The default hook clamps the pressures into [0, demand] and passes
the modes through; the plant's supervision can be inserted as `valve=`
(rail_abs_sim.supervision.supervised_valve).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rail_abs_controller import plugin_loader
from rail_abs_controller.api import (
    ControllerInput,
    check_truth_access,
    fail_safe,
)
from rail_abs_controller.errors import PluginNotFoundError
from rail_abs_sim.model.errors import ScenarioError
from rail_abs_sim.model.oracle import OracleParams
from rail_abs_sim.model.params import VehicleParams
from rail_abs_sim.model.plant import AxleValues, Plant
from rail_abs_sim.model.scenario import Scenario

Modes = tuple[int, ...]
ValveHook = Callable[[float, tuple[float, ...], float, Modes], tuple[Sequence[float], Modes]]
# called at every step k before the plant advances: (plant at k, demand pressure, the
# controller's answer or None (ABS off, or the last step), the valve command and modes)
Observer = Callable[[Plant, float, Any, tuple[float, ...], Modes], None]


class _FromScenario:
    """Sentinel: use the controller the scenario names."""

    def __repr__(self) -> str:
        return "FROM_SCENARIO"


FROM_SCENARIO: Any = _FromScenario()


def clamp_to_demand(
    t: float, command: tuple[float, ...], demand_pressure: float, modes: Modes
) -> tuple[tuple[float, ...], Modes]:
    """Default valve hook: each axle's pressure clamped into [0, demand pressure], the valve
    modes as given."""
    del t
    return tuple(min(max(c, 0.0), demand_pressure) for c in command), modes


@dataclass(frozen=True)
class RunResult:
    """Time series (one row per control instant t_k) and summary of one run."""

    scenario: str
    controller: str | None
    t: np.ndarray  # (s)
    s: np.ndarray  # (m)
    v: np.ndarray  # (m/s)
    acceleration: np.ndarray  # (m/s^2)
    omega: np.ndarray  # mean axle spin, shape (n, n_axles) (rad/s)
    creepage_x: np.ndarray  # per axle, the larger wheel (-)
    creepage_y: np.ndarray  # per axle (-)
    slip_resultant: np.ndarray  # per axle, the larger wheel (-)
    pressure: np.ndarray  # cylinder pressure per axle (Pa)
    command: np.ndarray  # valve command answering state k, after the hook (Pa)
    torque: np.ndarray  # brake torque per axle (N m)
    demand_pressure: np.ndarray  # (Pa)
    y: np.ndarray  # lateral displacement per axle (m)
    psi: np.ndarray  # yaw per axle (rad)
    stopping_distance: float  # distance from the first brake demand to rest or end (m)
    stopping_time: float  # time from the first brake demand to rest or end (s)
    end_reason: str  # stopped | time_limit | distance | stop_speed
    wheel_rest_time: float  # when every wheel last came to rest and stayed (s), NaN if never
    steps: int  # control steps run (-)
    wall_time: float  # wall-clock time of the loop (s)


def load_controller(name: str, n_axles: int, params: dict[str, float] | None = None) -> Any:
    """Instantiate a controller plugin by entry-point name or `module:Class` (plugin_loader)."""
    try:
        cls = plugin_loader.load(name)
    except PluginNotFoundError as err:
        raise ScenarioError("controller.name", name, str(err)) from err
    return cls(n_axles, params or {})


def resolve_controller(scenario: Scenario, controller: Any, n_axles: int) -> Any:
    """run()'s controller: FROM_SCENARIO builds the scenario's plugin (None: ABS off); any
    other value is used as given."""
    if controller is not FROM_SCENARIO:
        return controller
    if scenario.controller is None:
        return None
    return load_controller(scenario.controller, n_axles, dict(scenario.controller_params))


def unit_failed(scenario: Scenario, t: float) -> bool:
    """The controller unit has failed by t (the scenario's controller_failure)."""
    failure = scenario.controller_failure_time
    return failure is not None and t >= failure


def peak_hold(controller: Any) -> OracleParams | None:
    """The plant's peak_hold for this controller: the oracle's strategy, else None."""
    if controller is None or not getattr(type(controller), "PEAK_HOLD", False):
        return None
    params = controller.params
    return OracleParams(
        act=bool(params["act"]),
        margin=float(params["margin"]),
        slide_through=bool(params["slide_through"]),
        condition_axles=int(params["condition_axles"]),
        condition_slip=float(params["condition_slip"]),
    )


def controller_view(scenario: Scenario) -> Callable[..., ControllerInput]:
    """How the controller sees the plant: controller_input, or measured_only of it where the
    scenario's truth_inputs is false."""
    return controller_input if scenario.truth_inputs else _measured_input


def run(
    scenario: Scenario,
    controller: Any = FROM_SCENARIO,
    *,
    dt: float | None = None,
    max_substep: float | None = None,
    params: VehicleParams | None = None,
    valve: ValveHook | None = None,
    record: bool = True,
    observer: Observer | None = None,
) -> RunResult:
    """Run one scenario to its end condition.

    controller: FROM_SCENARIO (default) builds the scenario's plugin; None runs ABS off (the
    valve follows the demand); a Controller instance is used as given (reset first).
    dt overrides the control period, max_substep the integration step, params the vehicle.
    observer sees every step (analysis.in_process records a run as a bag from it).
    With the scenario's truth_inputs false the controller sees measurements only
    (api.measured_only); one that needs the truth raises TruthAccessError before the start.
    """
    if dt is not None:
        scenario = scenario.replace(dt=dt, max_substep=min(scenario.max_substep, dt))
    p = params or scenario.params
    controller = resolve_controller(scenario, controller, p.n_axles)
    if controller is not None:
        check_truth_access(type(controller), scenario.truth_inputs)
        controller.reset()
    view = controller_view(scenario)
    hook = valve or clamp_to_demand
    plant = Plant(p, scenario, max_substep=max_substep, peak_hold=peak_hold(controller))
    n = p.n_axles
    applying: Modes = (0,) * n  # BrakeCommand.MODE_APPLY on every axle: ABS off
    end = scenario.end
    max_steps = math.ceil(end.t_max / plant.dt - 1e-9)
    rows: list[tuple] = []
    t_start_brake = math.nan
    s_start_brake = math.nan
    rest_since = math.nan
    end_reason = ""
    stop_speed, distance = end.stop_speed, end.distance
    wall0 = time.perf_counter()
    for _ in range(max_steps + 1):
        t, s, V = plant.t, plant.s, plant.V
        demand_p = scenario.demand_at(t, s)[2]
        if demand_p > 0.0 and math.isnan(t_start_brake):
            t_start_brake, s_start_brake = t, s
        values = plant.axle_values()
        omega = values[2]
        if plant.stopped:
            rest_since = plant.stop_time if math.isnan(rest_since) else rest_since
        elif max(omega) <= 0.0:
            rest_since = t if math.isnan(rest_since) else rest_since
        else:
            rest_since = math.nan
        reason = _end_reason(plant, stop_speed, distance, scenario.s0)
        done = bool(reason) or plant.k >= max_steps
        answer = None
        if done:
            valve_cmd: tuple[float, ...] = tuple(plant.command)
            modes = tuple(plant.modes)
        elif controller is None:
            pressures, modes = hook(t, (demand_p,) * n, demand_p, applying)
            valve_cmd = tuple(pressures)
        else:
            inp = view(plant, demand_p, values)
            answer = fail_safe(inp) if unit_failed(scenario, t) else controller.step(inp)
            pressures, modes = hook(t, tuple(answer.pressure), demand_p, tuple(answer.mode))
            valve_cmd = tuple(pressures)
        if observer is not None:
            observer(plant, demand_p, answer, valve_cmd, modes)
        if record:
            rows.append((t, s, V, plant.V_dot, *values[2:],
                         valve_cmd, demand_p, tuple(plant.y.tolist()),
                         tuple(plant.psi.tolist())))  # fmt: skip
        if done:
            end_reason = reason or "time_limit"
            break
        plant.advance(valve_cmd, modes, demand_p)
    wall = time.perf_counter() - wall0
    return _result(
        scenario,
        controller,
        rows,
        plant,
        n,
        t_start_brake,
        s_start_brake,
        rest_since,
        end_reason,
        wall,
    )


def controller_input(
    plant: Plant, demand_pressure: float, values: AxleValues | None = None, *, truth: bool = True
) -> ControllerInput:
    """The ControllerInput of the plant's present state k (creepages: the larger wheel); with
    truth false, the truth fields NaN (what api.measured_only gives).

    values: plant.axle_values(), where the caller has them already.
    """
    v, acceleration, omega, cx, cy, cres, pressure = values or plant.axle_values()
    speeds, valid, accelerometer = _sensor_fields(plant, omega)
    if not truth:
        v = acceleration = math.nan
        omega = cx = cy = cres = (math.nan,) * plant.n_axles
    return ControllerInput.of(plant.t, plant.k, v, acceleration, demand_pressure, plant.params.r0,
                           omega, speeds, cx, cy, cres, pressure, valid,
                           accelerometer)  # fmt: skip


def _measured_input(
    plant: Plant, demand_pressure: float, values: AxleValues | None = None
) -> ControllerInput:
    """controller_input with truth inputs off."""
    return controller_input(plant, demand_pressure, values, truth=False)


def _sensor_fields(
    plant: Plant, omega: tuple[float, ...]
) -> tuple[tuple[float, ...], tuple[bool, ...], float]:
    """The sensors' axle speeds, their flags and the accelerometer (NaN where none is fitted)."""
    fitted = plant.scenario.sensors.accelerometer
    if plant.sensors_ideal and not fitted:
        return omega, (True,) * len(omega), math.nan
    sample = plant.sensor_sample
    return sample.axle_speed, sample.valid, sample.acceleration if fitted else math.nan


def _end_reason(plant: Plant, stop_speed: float, distance: float | None, s0: float) -> str:
    if plant.stopped:
        return "stopped"
    if stop_speed > 0.0 and plant.V <= stop_speed:  # noqa: SIM300
        return "stop_speed"
    if distance is not None and plant.s - s0 >= distance:
        return "distance"
    return ""


def _result(
    scenario: Scenario,
    controller: Any,
    rows: list[tuple],
    plant: Plant,
    n: int,
    t_brake: float,
    s_brake: float,
    rest_since: float,
    end_reason: str,
    wall: float,
) -> RunResult:
    def column(i: int, width: int | None = None) -> np.ndarray:
        if not rows:
            return np.zeros((0, width) if width else 0)
        return np.array([r[i] for r in rows], dtype=float)

    t_end = plant.stop_time if plant.stopped else plant.t
    t0 = 0.0 if math.isnan(t_brake) else t_brake
    s0 = scenario.s0 if math.isnan(s_brake) else s_brake
    p = plant.params
    pressure = column(8, n)
    return RunResult(
        scenario=scenario.name,
        controller=None
        if controller is None
        else getattr(controller, "NAME", type(controller).__name__),
        t=column(0),
        s=column(1),
        v=column(2),
        acceleration=column(3),
        omega=column(4, n),
        creepage_x=column(5, n),
        creepage_y=column(6, n),
        slip_resultant=column(7, n),
        pressure=pressure,
        command=column(9, n),
        torque=pressure * p.brake_gain,
        demand_pressure=column(10),
        y=column(11, n),
        psi=column(12, n),
        stopping_distance=plant.s - s0,
        stopping_time=t_end - t0,
        end_reason=end_reason,
        wheel_rest_time=rest_since,
        steps=plant.k,
        wall_time=wall,
    )
