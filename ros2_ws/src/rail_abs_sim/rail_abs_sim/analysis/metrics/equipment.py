"""The equipment's metrics: brake and air, supervision, control and timing, the run, the sensors."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np

from ...bag.reader import TopicSeries
from ...model.brake import MODE_VENT
from ..errors import MissingInputError
from ..sim_status import final_status, messages_lost
from .context import Context, make_metric, runs, sample_durations, stamps
from .records import (
    ABS,
    ATMOSPHERE,
    BRAKE,
    COMMAND,
    EVENT_KINDS,
    SENSORS,
    TIMING,
    TRUTH,
    VALVE_DUMP_HOLD,
    Metric,
)

# --- brake ------------------------------------------------------------------------------------


def brake_metrics(c: Context) -> list[Metric]:
    def vent_mask() -> tuple[np.ndarray, np.ndarray]:
        """Per sample and axle, whether the valve the plant applied vented, by the
        supervision's own rule: a dump/hold valve in vent mode (BrakeStatus.valve_mode), a
        pressure-following one with its command after supervision below vent_fraction x the
        demand, whatever the controller's modes; and each sample's duration."""
        brake = c.topic(BRAKE)
        demand = np.asarray(brake["demand_pressure"], dtype=float)[:, None]
        if dump_hold(brake):
            opened = np.asarray(brake["valve_mode"]) == MODE_VENT
        else:
            command = np.asarray(brake["pressure_command"], dtype=float)
            opened = command < c.params.vent_fraction * demand
        return (demand > 0.0) & opened, sample_durations(stamps(brake))

    def air_vented() -> float:
        brake = c.topic(BRAKE)
        if "air_used" not in brake.fields:
            raise MissingInputError("the bag's BrakeStatus has no air_used (an older bag)")
        used = np.asarray(brake["air_used"], dtype=float)
        return float(np.sum(used[-1])) / 1000.0 if used.size else 0.0

    def vent_time_total() -> float:
        venting, held = vent_mask()
        return float(np.sum(venting * held[:, None]))

    def vent_cycles() -> int:
        venting, _ = vent_mask()
        return sum(sum(1 for _ in runs(venting[:, axle])) for axle in range(venting.shape[1]))

    def vent_time_max() -> float:
        return float(np.max(c.topic(BRAKE)["vent_time"], initial=0.0))

    def increments() -> float:
        pressure = np.asarray(c.topic(BRAKE)["pressure"], dtype=float)
        return float(np.sum(np.clip(np.diff(pressure, axis=0), 0.0, None)))

    def air() -> float:
        return c.params.cylinder_volume * increments() / ATMOSPHERE

    return [
        make_metric(
            "vent_time_total",
            "s",
            "sum over axles of time venting (dump/hold: vent mode; else applied command < "
            "vent_fraction x demand)",
            vent_time_total,
        ),
        make_metric(
            "vent_cycles", "count", "number of entries into venting, all axles", vent_cycles
        ),
        make_metric(
            "vent_time_max",
            "s",
            "max BrakeStatus.vent_time (longest continuous vent)",
            vent_time_max,
        ),
        make_metric(
            "pressure_rise_total",
            "Pa",
            "sum over axles of positive cylinder-pressure steps",
            increments,
        ),
        make_metric(
            "air_consumption",
            "m^3",
            "cylinder_volume * pressure_rise_total / p_atm (free air)",
            air,
        ),
        make_metric(
            "air_vented",
            "m^3",
            "free air the cylinders exhausted, from the plant (final BrakeStatus.air_used)",
            air_vented,
        ),
    ]


def dump_hold(brake: TopicSeries) -> bool:
    """Whether the run's valves were dump/hold pairs (BrakeStatus.valve_type; older bags, which
    lack it, had pressure-following valves only)."""
    if "valve_type" not in brake.fields or not len(brake):
        return False
    return bool(np.asarray(brake["valve_type"])[0] == VALVE_DUMP_HOLD)


# --- supervision ------------------------------------------------------------------------------


def supervision_metrics(c: Context) -> list[Metric]:
    def count(kind: int | None) -> Callable[[], int]:
        return lambda: sum(1 for e in c.supervision() if kind is None or e.kind == kind)

    def last(name: str) -> Callable[[], int]:
        return lambda: int(np.asarray(c.topic(BRAKE)[name])[-1])

    metrics = [
        make_metric("supervision_events", "count", "events in BrakeStatus.events", count(None))
    ]
    for kind, name in EVENT_KINDS.items():
        metrics.append(
            make_metric(f"{name}_events", "count", f"events of kind {kind} ({name})", count(kind))
        )
    for name in ("commands_rejected", "commands_clamped", "commands_stale"):
        metrics.append(make_metric(name, "count", f"last BrakeStatus.{name}", last(name)))
    return metrics


# --- control ----------------------------------------------------------------------------------


def control_metrics(c: Context) -> list[Metric]:
    def latency() -> np.ndarray:
        command = c.topic(COMMAND)
        ns = np.asarray(command["header.stamp_ns"]) - np.asarray(command["answers_stamp_ns"])
        return ns * 1e-9

    def deadline() -> float:
        if c.params.deadline is not None:
            return c.params.deadline
        t = c.truth_time()
        if len(t) < 2:
            raise MissingInputError("cannot derive the control period from fewer than 2 states")
        return float(np.median(np.diff(t)))

    def misses() -> int:
        return int(np.sum(latency() > deadline() + 1e-9))

    def unanswered() -> int:
        answered = set(np.asarray(c.topic(COMMAND)["answers_step"]).tolist())
        steps = np.asarray(c.topic(TRUTH)["step"]).tolist()
        return sum(1 for step in steps if step not in answered)

    return [
        make_metric(
            "command_latency_p50",
            "s",
            "median of command stamp - answers_stamp",
            lambda: np.percentile(latency(), 50),
        ),
        make_metric(
            "command_latency_p99",
            "s",
            "99th percentile of the latency",
            lambda: np.percentile(latency(), 99),
        ),
        make_metric("command_latency_max", "s", "max of the latency", lambda: latency().max()),
        make_metric("deadline", "s", "deadline: parameter, else the median state period", deadline),
        make_metric("deadline_misses", "count", "commands with latency > deadline", misses),
        make_metric("unanswered_steps", "count", "TruthState steps no command answers", unanswered),
        make_metric(
            "controller_fault_time",
            "s",
            "time the controller's answers were the host's fallback (AbsStatus.fault > 0)",
            partial(controller_fault_time, c),
        ),
        *wall_timing_metrics(c),
    ]


def controller_fault_time(c: Context) -> float:
    """Total duration of the AbsStatus samples with a fault (the demand in the unit's place)."""
    status = c.topic(ABS)
    faulty = np.asarray(status["fault"]) > 0
    return float(np.sum(sample_durations(stamps(status))[faulty]))


def wall_timing_metrics(c: Context) -> list[Metric]:
    """From the plant's ControlTiming (real-time mode): latency on the wall clock."""

    def latencies() -> tuple[np.ndarray, np.ndarray]:
        timing = c.topic(TIMING)
        return np.asarray(timing["step"]), np.asarray(timing["latency"], dtype=float)

    def wall_latency() -> np.ndarray:
        """The answered steps' latencies after step 0, whose answer waits on the start-up."""
        step, latency = latencies()
        answered = latency[(step > 0) & np.isfinite(latency)]
        if answered.size == 0:
            raise MissingInputError(f"no finite latency after step 0 in {TIMING}")
        return answered

    def first_latency() -> float:
        step, latency = latencies()
        first = latency[step == 0]
        if first.size == 0 or not np.isfinite(first[0]):
            raise MissingInputError(f"no answer to step 0 in {TIMING}")
        return float(first[0])

    def wall_misses() -> int:
        return int(np.sum(np.asarray(c.topic(TIMING)["deadline_miss"], dtype=bool)))

    return [
        make_metric(
            "wall_latency_p50",
            "s",
            "median ControlTiming.latency after step 0 (wall clock, NaN = no answer excluded)",
            lambda: np.percentile(wall_latency(), 50),
        ),
        make_metric(
            "wall_latency_p99",
            "s",
            "99th percentile of ControlTiming.latency after step 0",
            lambda: np.percentile(wall_latency(), 99),
        ),
        make_metric(
            "wall_latency_max",
            "s",
            "max of ControlTiming.latency after step 0",
            lambda: wall_latency().max(),
        ),
        make_metric(
            "wall_latency_first",
            "s",
            "ControlTiming.latency of step 0, which includes the start-up (apart from the rest)",
            first_latency,
        ),
        make_metric(
            "wall_deadline_misses", "count", "states with ControlTiming.deadline_miss", wall_misses
        ),
    ]


# --- run --------------------------------------------------------------------------------------


def run_metrics(c: Context) -> list[Metric]:
    def end_reason() -> int:
        return final_status(c.bag).end_reason

    def lost() -> int:
        return sum(messages_lost(c.bag).values())

    def duration() -> float:
        t = c.truth_time()
        return float(t[-1] - t[0])

    return [
        make_metric("run_duration", "s", "last - first TruthState stamp", duration),
        make_metric(
            "end_reason",
            "-",
            "end_reason (END_*) of the final SimStatus (PHASE_FINISHED)",
            end_reason,
        ),
        make_metric(
            "messages_lost",
            "count",
            "sum over topics of published (final SimStatus) - recorded",
            lost,
        ),
    ]


def sensor_metrics(c: Context) -> list[Metric]:
    def faults() -> np.ndarray:
        """Per sample and axle, the sensor fault code (TruthState.sensor_fault)."""
        truth = c.topic(TRUTH)
        if "sensor_fault" not in truth.fields:
            raise MissingInputError("the bag's TruthState has no sensor_fault (an older bag)")
        return np.asarray(truth["sensor_fault"])

    def fault_time() -> float:
        codes = faults()
        faulty = np.any(codes > 0, axis=1) if codes.size else np.zeros(len(codes), bool)
        return float(np.sum(sample_durations(c.truth_time())[faulty]))

    def fault_events() -> int:
        codes = faults()
        return sum(sum(1 for _ in runs(codes[:, axle] > 0)) for axle in range(codes.shape[1]))

    def speed_error() -> float:
        """max |measured - true axle speed| over the samples both topics have, V > v_min."""
        truth, sensors = c.topic(TRUTH), c.topic(SENSORS)
        both, at_truth, at_sensor = np.intersect1d(
            stamps(truth), stamps(sensors), assume_unique=True, return_indices=True
        )
        moving = np.asarray(truth["v"], dtype=float)[at_truth] > c.params.v_min
        if not both.size or not moving.any():
            raise MissingInputError(f"no sensor sample at a truth state with V > {c.params.v_min}")
        spin = np.asarray(truth["omega_left"]) + np.asarray(truth["omega_right"])
        true = 0.5 * spin[at_truth]
        measured = np.asarray(sensors["axle_speed"], dtype=float)[at_sensor]
        return float(np.max(np.abs(measured - true)[moving]))

    return [
        make_metric(
            "sensor_fault_time", "s", "time with any axle speed sensor faulted", fault_time
        ),
        make_metric(
            "axle_speed_error_max",
            "rad/s",
            "max |AxleSpeed.axle_speed - the truth's mean wheel spin| per axle, V > v_min",
            speed_error,
        ),
        make_metric(
            "sensor_fault_events",
            "count",
            "onsets of sensor faults (TruthState.sensor_fault > 0), summed over axles",
            fault_events,
        ),
    ]
