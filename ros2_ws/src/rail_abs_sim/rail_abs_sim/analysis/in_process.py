"""An in-process run recorded as the graph records it: the same topics and fields as columns of
a BagData, so that compute_metrics gives every metric by the same definitions, without ROS and
without a file (sweeps, test programmes).

Per step k, as the lock-step graph has it: the truth state, the sensors, the brake status (its
supervision that of the period ending at t_k), the demand (one per step, like a driver with
every_step), the controller's command and status answering state k, and at the end the plant's
final SimStatus with the end reason and, per topic, the count recorded (nothing is lost in a
process). The valves are the plant's supervised ones (supervision.Supervisor). Not recorded:
/rail/sim/timing (wall-clock latencies have no meaning here; those metrics say so).
"""

from __future__ import annotations

import dataclasses
import math
import operator
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from rail_abs_controller.api import FAULT_FAILED, fail_safe, failure_detail

from ..bag.reader import BagData, TopicSeries
from ..model import kernel
from ..model.outputs import TruthSample
from ..model.plant import Plant
from ..model.scenario import Scenario
from ..model.simulate import (
    FROM_SCENARIO,
    RunResult,
    controller_view,
    resolve_controller,
    run,
    unit_failed,
)
from ..supervision import Supervisor, ValveState
from ..topics import TYPES, resolved
from . import metrics as m
from .sim_status import PHASE_FINISHED, PHASE_RUNNING

END_REASONS = {"stopped": 1, "stop_speed": 1, "time_limit": 2, "distance": 4}  # SimStatus.END_*
_MSGTYPES = {resolved(topic): name for topic, name in TYPES.items()}  # by the bag's names
_AXLE_UINT8 = {"bogie", "sensor_fault", "supervision", "valve_mode", "mode"}


class _Rows:
    """Rows of floats of a fixed width, kept in blocks that grow as a run goes on."""

    BLOCK = 1024

    def __init__(self, width: int) -> None:
        self.width = width
        self._blocks: list[np.ndarray] = []
        self._used = self.BLOCK  # rows used in the last block

    def next(self) -> np.ndarray:
        """The next row, to be written."""
        if self._used == self.BLOCK:
            self._blocks.append(np.empty((self.BLOCK, self.width)))
            self._used = 0
        self._used += 1
        return self._blocks[-1][self._used - 1]

    def array(self) -> np.ndarray:
        """Every row written, in order (rows x width)."""
        if not self._blocks:
            return np.empty((0, self.width))
        return np.concatenate([*self._blocks[:-1], self._blocks[-1][: self._used]])


class _Recorder:
    """Observer and valve hook of one run: the supervised valves and every topic's rows (the
    truth's as the kernel's rows, the others as records)."""

    def __init__(self, n_axles: int, valve_type: str, dt: float) -> None:
        self.supervisor = Supervisor(n_axles, valve_type=valve_type)
        self.dt_ns = round(dt * 1e9)
        self.n_axles = n_axles
        self.truth = _Rows(kernel.truth_width(n_axles))
        self.steps: list[int] = []  # the truth's step per row
        self.faults: list[tuple[int, ...]] = []  # and its sensor faults
        self.truth_constants: tuple[float, tuple[int, ...]] = (0.0, ())  # nadal_limit, bogie
        self.rows: dict[str, list[dict[str, Any]]] = {
            topic: [] for topic in (m.SENSORS, m.BRAKE, m.DEMAND, m.COMMAND, m.ABS)
        }
        self._valves: ValveState | None = None  # the supervision of the period ending at t_k
        self._pending: ValveState | None = None  # that of the period starting at t_k
        self.instance: Any = None  # the controller (None: ABS off)
        self.controller = ""  # the controller's NAME, AbsStatus.controller
        self.threshold = math.nan  # its threshold() and hysteresis(), as the host reports them
        self.hysteresis = math.nan

    def valve(
        self, t: float, command: tuple[float, ...], demand: float, mode: tuple[int, ...]
    ) -> tuple[tuple[float, ...], tuple[int, ...]]:
        self.supervisor.accept(command, t, demand, mode)
        self._pending = self.supervisor.valve(t, demand)
        return self._pending.pressure, self._pending.mode

    def observe(
        self, plant: Plant, demand: float, answer: Any, valve: tuple[float, ...], modes: Any
    ) -> None:
        del valve, modes
        k, t = plant.k, plant.t
        stamp = self._header(k)
        plant.truth_into(self.truth.next())
        self.steps.append(k)
        self.faults.append(plant.sensor_faults)
        self.truth_constants = plant.truth_constants
        self.rows[m.SENSORS].append({**stamp, **_fields(plant.sensor_sample)})
        self.rows[m.BRAKE].append({**stamp, **self._brake(plant.brake_sample(), plant.n_axles)})
        fraction, emergency, pressure = plant.scenario.demand_at(t, plant.s)
        self.rows[m.DEMAND].append({**stamp, "demand": fraction, "emergency": emergency,
                                    "pressure": pressure, "valid_until_time": 0.0,
                                    "valid_until_distance": 0.0})  # fmt: skip
        failed = unit_failed(plant.scenario, t)
        if answer is None and self.instance is not None:  # the last state: the graph's
            inp = controller_view(plant.scenario)(plant, demand)  # controller answers it too
            answer = fail_safe(inp) if failed else self.instance.step(inp)
        if answer is not None:
            fault = failure_detail(plant.scenario.controller_failure_time or 0.0) if failed else ""
            self._answer(stamp, k, answer, plant.n_axles, fault)
        self._valves = self._pending

    def _header(self, k: int) -> dict[str, Any]:
        t_ns = k * self.dt_ns
        return {"header.stamp": t_ns * 1e-9, "header.stamp_ns": t_ns, "header.frame_id": "track"}

    def _brake(self, brake: Any, n_axles: int) -> dict[str, Any]:
        valves, counters = self._valves, self.supervisor.counters
        events = () if valves is None else tuple(dataclasses.asdict(e) for e in valves.events)
        return {
            **_fields(brake),
            "vent_time": (0.0,) * n_axles if valves is None else valves.vent_time,
            "supervision": (0,) * n_axles if valves is None else valves.supervision,
            "events": events,
            "commands_rejected": counters.rejected,
            "commands_clamped": counters.clamped,
            "commands_stale": counters.stale_steps,
        }

    def _answer(self, stamp: dict[str, Any], k: int, answer: Any, n_axles: int, fault: str) -> None:
        """The command and the AbsStatus of an answer; fault: the failed unit's detail."""
        answered = {
            "answers_stamp": stamp["header.stamp"],
            "answers_stamp_ns": stamp["header.stamp_ns"],
        }
        self.rows[m.COMMAND].append({**stamp, **answered, "answers_step": k,
                                     "pressure": tuple(answer.pressure),
                                     "mode": tuple(answer.mode)})  # fmt: skip
        found = tuple(answer.sensor_fault) or (False,) * n_axles
        self.rows[m.ABS].append({**stamp, **answered, "controller": self.controller,
                                 "slip": tuple(answer.slip), "mode": tuple(answer.mode),
                                 "threshold": self.threshold, "hysteresis": self.hysteresis,
                                 "active": bool(answer.active),
                                 "fault": FAULT_FAILED if fault else 0, "fault_detail": fault,
                                 "sensor_fault": found})  # fmt: skip


def _fields(record: Any) -> dict[str, Any]:
    """A flat record's fields (a shallow dataclasses.asdict: its tuples are immutable)."""
    reader = _READERS.get(type(record))
    if reader is None:
        names = tuple(f.name for f in dataclasses.fields(record))
        reader = _READERS[type(record)] = (names, operator.attrgetter(*names))
    names, values = reader
    return dict(zip(names, values(record), strict=True))


_READERS: dict[type, tuple[tuple[str, ...], Callable[[Any], tuple[Any, ...]]]] = {}


def record_run(
    scenario: Scenario, controller: Any = FROM_SCENARIO, **options: Any
) -> tuple[RunResult, BagData]:
    """Run the scenario in process (simulate.run, the plant's supervised valves) and return the
    result with the run recorded as a bag (not written). options go to simulate.run."""
    p = options.get("params") or scenario.params
    recorder = _Recorder(p.n_axles, p.valve_type, options.get("dt") or scenario.dt)
    instance = resolve_controller(scenario, controller, p.n_axles)
    if instance is not None:
        recorder.instance = instance
        recorder.controller = instance.NAME
        recorder.threshold = _number(instance.threshold)
        recorder.hysteresis = _number(instance.hysteresis)
    result = run(scenario, instance, valve=recorder.valve, observer=recorder.observe, **options)
    return result, _bag(recorder, result, scenario)


def _number(method: Any) -> float:
    try:
        return float(method())
    except Exception:  # a controller that cannot say reports NaN, as the host does
        return math.nan


def _bag(recorder: _Recorder, result: RunResult, scenario: Scenario) -> BagData:
    series = {m.TRUTH: _truth_series(recorder)}
    series |= {topic: _series(topic, rows) for topic, rows in recorder.rows.items() if rows}
    last = {**recorder._header(recorder.steps[-1]), "step": recorder.steps[-1]}
    plant = [t for t in (m.TRUTH, m.SENSORS, m.BRAKE) if t in series]
    topics = (*plant, m.SIM)
    counts = (*(len(series[t]) for t in plant), 2)  # the final status counts itself
    finished = {
        **{key: last[key] for key in ("header.stamp", "header.stamp_ns")},
        "header.frame_id": "",
        "phase": PHASE_FINISHED,
        "end_reason": END_REASONS.get(result.end_reason, 0),
        "detail": f"in process: {result.end_reason}",
        "step": int(last["step"]),
        "topics": topics,
        "published": counts,
    }
    start = {**finished, "phase": PHASE_RUNNING, "end_reason": 0, "detail": "in process"}
    series[m.SIM] = _series(m.SIM, [start, finished])
    msgtypes = {topic: _MSGTYPES[topic] for topic in series}
    return BagData(Path(f"<in process: {scenario.name}>"), series, msgtypes=msgtypes)


def _truth_series(recorder: _Recorder) -> TopicSeries:
    """The truth's series from the recorder's rows, its fields in TruthState's order."""
    rows, n = recorder.truth.array(), recorder.n_axles
    steps = np.asarray(recorder.steps)
    stamp_ns = steps * recorder.dt_ns
    frame = np.empty(len(steps), dtype=object)
    frame[:] = "track"
    nadal, bogie = recorder.truth_constants
    m0 = len(kernel.TRUTH_SCALARS)
    columns: dict[str, np.ndarray] = {
        **{name: rows[:, j].copy() for j, name in enumerate(kernel.TRUTH_SCALARS)},
        **{
            name: rows[:, m0 + j * n : m0 + (j + 1) * n].copy()
            for j, name in enumerate(kernel.TRUTH_AXLES)
        },
        "step": steps,
        "nadal_limit": np.full(len(steps), nadal),
        "bogie": np.tile(np.asarray(bogie, dtype=np.uint8), (len(steps), 1)),
        "sensor_fault": np.asarray(recorder.faults, dtype=np.uint8).reshape(len(steps), n),
    }
    fields = {"header.stamp": stamp_ns * 1e-9, "header.stamp_ns": stamp_ns,
              "header.frame_id": frame}  # fmt: skip
    fields |= {f.name: columns[f.name] for f in dataclasses.fields(TruthSample)}
    return TopicSeries(m.TRUTH, _MSGTYPES[m.TRUTH], fields["header.stamp"].copy(), fields)


def _series(topic: str, rows: list[dict[str, Any]]) -> TopicSeries:
    names = tuple(rows[0])
    fields = {}
    columns = zip(*map(operator.itemgetter(*names), rows), strict=True)  # each row's, in order
    for name, values in zip(names, columns, strict=True):
        if name in ("events", "topics", "header.frame_id", "controller", "fault_detail", "detail"):
            column = np.empty(len(values), dtype=object)
            column[:] = values if name != "topics" else [tuple(v) for v in values]
        else:
            column = np.asarray(values, dtype=np.uint8 if name in _AXLE_UINT8 else None)
        fields[name] = column
    return TopicSeries(topic, _MSGTYPES[topic], fields["header.stamp"].copy(), fields)
