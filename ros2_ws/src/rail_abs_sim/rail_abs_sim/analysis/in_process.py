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
from pathlib import Path
from typing import Any

import numpy as np

from rail_abs_controller.api import FAULT_FAILED, fail_safe, failure_detail

from ..bag.reader import BagData, TopicSeries
from ..model import kernel
from ..model.outputs import BrakeSample, TruthSample
from ..model.plant import Plant
from ..model.scenario import Scenario
from ..model.sensors import AxleSpeedSample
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


class _Topic:
    """One topic's messages: the step each stamps, and its other fields' values as a tuple in
    the order of names (the header's and the answer's stamps follow from the step)."""

    def __init__(self, names: tuple[str, ...]) -> None:
        self.names = names
        self.steps: list[int] = []
        self.rows: list[tuple[Any, ...]] = []

    def add(self, k: int, values: tuple[Any, ...]) -> None:
        self.steps.append(k)
        self.rows.append(values)


def _names(record: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(record))


_SENSOR_FIELDS = _names(AxleSpeedSample)
_BRAKE_FIELDS = _names(BrakeSample)
_sensor_values = operator.attrgetter(*_SENSOR_FIELDS)
_brake_values = operator.attrgetter(*_BRAKE_FIELDS)
_ANSWERED = ("answers_stamp", "answers_stamp_ns")
_SUPERVISION = ("vent_time", "supervision", "events", "commands_rejected", "commands_clamped",
                "commands_stale")  # fmt: skip
_ABS = ("controller", "slip", "mode", "threshold", "hysteresis", "active", "fault",
        "fault_detail", "sensor_fault")  # fmt: skip
_NAMES = {  # each topic's fields after the header, as its message orders them
    m.SENSORS: _SENSOR_FIELDS,
    m.BRAKE: _BRAKE_FIELDS + _SUPERVISION,
    m.DEMAND: ("demand", "emergency", "pressure", "valid_until_time", "valid_until_distance"),
    m.COMMAND: (*_ANSWERED, "answers_step", "pressure", "mode"),
    m.ABS: _ANSWERED + _ABS,
}
_FROM_STEP = ("answers_stamp", "answers_stamp_ns", "answers_step")  # not in a topic's rows
_OBJECTS = {"events", "topics", "header.frame_id", "controller", "fault_detail", "detail"}


class _Recorder:
    """Observer and valve hook of one run: the supervised valves and every topic's messages
    (the truth's as the kernel's rows, the others as tuples of their fields)."""

    def __init__(self, n_axles: int, valve_type: str, dt: float) -> None:
        self.supervisor = Supervisor(n_axles, valve_type=valve_type)
        self.dt_ns = round(dt * 1e9)
        self.n_axles = n_axles
        self.truth = _Rows(kernel.truth_width(n_axles))
        self.steps: list[int] = []  # the truth's step per row
        self.faults: list[tuple[int, ...]] = []  # and its sensor faults
        self.truth_constants: tuple[float, tuple[int, ...]] = (0.0, ())  # nadal_limit, bogie
        self.topics = {topic: _Topic(names) for topic, names in _NAMES.items()}
        self._valves: ValveState | None = None  # the supervision of the period ending at t_k
        self._pending: ValveState | None = None  # that of the period starting at t_k
        # before any supervision: vent_time, supervision and events
        self._idle: tuple[Any, Any, tuple[dict[str, Any], ...]] = ((0.0,) * n_axles,
                                                                   (0,) * n_axles, ())  # fmt: skip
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
        if not self.steps:  # the run's first state
            self.truth_constants = plant.truth_constants
        plant.truth_into(self.truth.next())
        self.steps.append(k)
        self.faults.append(plant.sensor_faults)
        self.topics[m.SENSORS].add(k, _sensor_values(plant.sensor_sample))
        self.topics[m.BRAKE].add(k, _brake_values(plant.brake_sample()) + self._supervision())
        fraction, emergency, pressure = plant.scenario.demand_at(t, plant.s)
        self.topics[m.DEMAND].add(k, (fraction, emergency, pressure, 0.0, 0.0))
        failed = unit_failed(plant.scenario, t)
        if answer is None and self.instance is not None:  # the last state: the graph's
            inp = controller_view(plant.scenario)(plant, demand)  # controller answers it too
            answer = fail_safe(inp) if failed else self.instance.step(inp)
        if answer is not None:
            fault = failure_detail(plant.scenario.controller_failure_time or 0.0) if failed else ""
            self._answer(k, answer, fault)
        self._valves = self._pending

    def _supervision(self) -> tuple[Any, ...]:
        """The brake status's supervision fields: of the period ending at t_k, and the counts."""
        valves, counters = self._valves, self.supervisor.counters
        if valves is None:
            vent_time, supervision, events = self._idle
        else:
            vent_time, supervision = valves.vent_time, valves.supervision
            events = tuple([dataclasses.asdict(e) for e in valves.events])
        return (vent_time, supervision, events, counters.rejected, counters.clamped,
                counters.stale_steps)  # fmt: skip

    def _answer(self, k: int, answer: Any, fault: str) -> None:
        """The command and the AbsStatus of an answer; fault: the failed unit's detail."""
        mode = tuple(answer.mode)
        self.topics[m.COMMAND].add(k, (tuple(answer.pressure), mode))
        found = tuple(answer.sensor_fault) or (False,) * self.n_axles
        self.topics[m.ABS].add(k, (self.controller, tuple(answer.slip), mode, self.threshold,
                                   self.hysteresis, bool(answer.active),
                                   FAULT_FAILED if fault else 0, fault, found))  # fmt: skip


def record_run(
    scenario: Scenario, controller: Any = FROM_SCENARIO, **options: Any
) -> tuple[RunResult, BagData]:
    """Run the scenario in process (simulate.run, the plant's supervised valves) and return the
    result with the run recorded as a bag (not written). options go to simulate.run; the bag
    holds the time series, so the result's stay empty unless options ask for them (record)."""
    p = options.get("params") or scenario.params
    recorder = _Recorder(p.n_axles, p.valve_type, options.get("dt") or scenario.dt)
    instance = resolve_controller(scenario, controller, p.n_axles)
    if instance is not None:
        recorder.instance = instance
        recorder.controller = instance.NAME
        recorder.threshold = _number(instance.threshold)
        recorder.hysteresis = _number(instance.hysteresis)
    options = {"record": False, **options}
    result = run(scenario, instance, valve=recorder.valve, observer=recorder.observe, **options)
    return result, _bag(recorder, result, scenario)


def _number(method: Any) -> float:
    try:
        return float(method())
    except Exception:  # a controller that cannot say reports NaN, as the host does
        return math.nan


def _bag(recorder: _Recorder, result: RunResult, scenario: Scenario) -> BagData:
    series = {m.TRUTH: _truth_series(recorder)}
    for topic, messages in recorder.topics.items():
        if messages.steps:
            series[topic] = _topic_series(topic, messages, recorder.dt_ns)
    step = recorder.steps[-1]
    stamp_ns = step * recorder.dt_ns
    plant = [t for t in (m.TRUTH, m.SENSORS, m.BRAKE) if t in series]
    topics = (*plant, m.SIM)
    counts = (*(len(series[t]) for t in plant), 2)  # the final status counts itself
    finished = {
        "header.stamp": stamp_ns * 1e-9,
        "header.stamp_ns": stamp_ns,
        "header.frame_id": "",
        "phase": PHASE_FINISHED,
        "end_reason": END_REASONS.get(result.end_reason, 0),
        "detail": f"in process: {result.end_reason}",
        "step": step,
        "topics": topics,
        "published": counts,
    }
    start = {**finished, "phase": PHASE_RUNNING, "end_reason": 0, "detail": "in process"}
    status = [start, finished]
    series[m.SIM] = _series(m.SIM, tuple(finished), [tuple(r.values()) for r in status])
    msgtypes = {topic: _MSGTYPES[topic] for topic in series}
    return BagData(Path(f"<in process: {scenario.name}>"), series, msgtypes=msgtypes)


def _stamps(steps: list[int], dt_ns: int) -> dict[str, np.ndarray]:
    """The header's fields of messages stamped at these steps."""
    stamp_ns = np.asarray(steps, dtype=np.int64) * dt_ns
    frame = np.empty(len(steps), dtype=object)
    frame[:] = "track"
    return {"header.stamp": stamp_ns * 1e-9, "header.stamp_ns": stamp_ns, "header.frame_id": frame}


def _truth_series(recorder: _Recorder) -> TopicSeries:
    """The truth's series from the recorder's rows, its fields in TruthState's order."""
    rows, n, count = recorder.truth.array(), recorder.n_axles, len(recorder.steps)
    nadal, bogie = recorder.truth_constants
    m0 = kernel.TRUTH_OFFSET
    columns: dict[str, np.ndarray] = {
        **{name: rows[:, j].copy() for j, name in enumerate(kernel.TRUTH_SCALARS)},
        **{
            name: rows[:, m0 + j * n : m0 + (j + 1) * n].copy()
            for j, name in enumerate(kernel.TRUTH_AXLES)
        },
        "step": np.asarray(recorder.steps, dtype=np.int64),
        "nadal_limit": np.full(count, nadal),
        "bogie": np.tile(np.asarray(bogie, dtype=np.uint8), (count, 1)),
        "sensor_fault": np.asarray(recorder.faults, dtype=np.uint8).reshape(count, n),
    }
    fields = _stamps(recorder.steps, recorder.dt_ns)
    fields |= {f.name: columns[f.name] for f in dataclasses.fields(TruthSample)}
    return TopicSeries(m.TRUTH, _MSGTYPES[m.TRUTH], fields["header.stamp"].copy(), fields)


def _topic_series(topic: str, messages: _Topic, dt_ns: int) -> TopicSeries:
    """A topic's series: the header and the answer's stamps from the steps, then the rows."""
    header = _stamps(messages.steps, dt_ns)
    answered = {
        "answers_stamp": header["header.stamp"].copy(),
        "answers_stamp_ns": header["header.stamp_ns"].copy(),
        "answers_step": np.asarray(messages.steps, dtype=np.int64),
    }
    stored = [name for name in messages.names if name not in _FROM_STEP]
    columns = dict(_columns(stored, messages.rows))
    fields = header | {
        name: answered[name] if name in _FROM_STEP else columns[name] for name in messages.names
    }
    return TopicSeries(topic, _MSGTYPES[topic], header["header.stamp"].copy(), fields)


def _series(topic: str, names: tuple[str, ...], rows: list[tuple[Any, ...]]) -> TopicSeries:
    """A series of rows holding every field, the header's included."""
    fields = dict(_columns(list(names), rows))
    return TopicSeries(topic, _MSGTYPES[topic], fields["header.stamp"].copy(), fields)


def _columns(names: list[str], rows: list[tuple[Any, ...]]) -> list[tuple[str, np.ndarray]]:
    """Each field's column of rows (tuples in the order of names), typed as a bag's reader
    types it."""
    out = []
    for name, values in zip(names, zip(*rows, strict=True), strict=True):
        if name in _OBJECTS:
            column = np.empty(len(values), dtype=object)
            column[:] = values if name != "topics" else [tuple(v) for v in values]
        else:
            column = np.asarray(values, dtype=np.uint8 if name in _AXLE_UINT8 else None)
        out.append((name, column))
    return out
