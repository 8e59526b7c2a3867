"""The plant node's messages: built from the model's outputs for the first message of each topic
(later ones are packed from the same records, rail_abs_controller.ros.PackedPublisher), and the
BrakeCommand fields the plant reads from a command's bytes."""

from __future__ import annotations

from array import array
from dataclasses import dataclass
from typing import Any, NamedTuple

from builtin_interfaces.msg import Time

from rail_abs_msgs.msg import (
    AxleSpeed,
    BrakeStatus,
    ControlTiming,
    SupervisionEvent,
    TruthState,
)
from rail_abs_sim.model.outputs import TruthSample
from rail_abs_sim.model.sensors import AxleSpeedSample

# TruthSample's fields are named like TruthState's (the annotations do not tell: mypyc evaluates
# them, CPython keeps them as strings)
TRUTH_KINDS = TruthState.get_fields_and_field_types()
TRUTH_ARRAYS = tuple(name for name, kind in TRUTH_KINDS.items() if kind == "sequence<double>")
TRUTH_SCALARS = tuple(name for name, kind in TRUTH_KINDS.items() if kind == "double")


class CommandView(NamedTuple):
    """The BrakeCommand fields the plant reads, straight from the message's CDR bytes
    (rail_abs_controller.cdr.FieldReader: 1.4 us in process, where rclpy's deserialisation took
    12 us, on the path from the command to the next state)."""

    answers_ns: int  # stamp of the state it answers (ns)
    pressure: tuple[float, ...]  # valve command per axle (Pa)
    mode: tuple[int, ...]  # valve mode per axle, BrakeCommand.MODE_* (-)


COMMAND_FIELDS = ("answers_stamp.sec", "answers_stamp.nanosec", "pressure", "mode")


@dataclass(frozen=True)
class TimingFields:
    """ControlTiming's fields after its header."""

    step: int  # step index k (-)
    latency: float  # wall time from publishing state k to its command (s); NaN if none came
    deadline_miss: bool  # no command answering k came before step k + 1

    def message(self, stamp: Any) -> ControlTiming:
        msg = ControlTiming(step=self.step, latency=self.latency, deadline_miss=self.deadline_miss)
        msg.header.stamp = stamp
        return msg


@dataclass(frozen=True)
class BrakeFields:
    """BrakeStatus's fields after its header."""

    demand_pressure: float  # (Pa)
    pressure: tuple[float, ...]  # (Pa)
    pressure_command: tuple[float, ...]  # (Pa)
    torque: tuple[float, ...]  # (N m)
    vent_time: tuple[float, ...]  # (s)
    supervision: tuple[int, ...]  # BrakeStatus.SUPERVISION_* (-)
    events: tuple[Any, ...]  # supervision events of this period
    commands_rejected: int  # (-)
    commands_clamped: int  # (-)
    commands_stale: int  # (-)
    valve_mode: tuple[int, ...]  # BrakeCommand.MODE_* (-)
    air_used: tuple[float, ...]  # free air (L)
    valve_type: int  # BrakeStatus.VALVE_* (-)

    def message(self, stamp: Any) -> BrakeStatus:
        msg = BrakeStatus()
        msg.header.stamp = stamp
        msg.header.frame_id = "track"
        msg.demand_pressure = self.demand_pressure
        msg.pressure = array("d", self.pressure)
        msg.pressure_command = array("d", self.pressure_command)
        msg.torque = array("d", self.torque)
        msg.vent_time = array("d", self.vent_time)
        msg.supervision = array("B", self.supervision)
        msg.events = [event_message(e) for e in self.events]
        msg.commands_rejected = self.commands_rejected
        msg.commands_clamped = self.commands_clamped
        msg.commands_stale = self.commands_stale
        msg.valve_mode = array("B", self.valve_mode)
        msg.air_used = array("d", self.air_used)
        msg.valve_type = self.valve_type
        return msg


def truth_message(truth: TruthSample, stamp: Any) -> TruthState:
    msg = TruthState()
    msg.header.stamp = stamp
    msg.header.frame_id = "track"
    msg.step = truth.step
    for name in TRUTH_SCALARS:
        setattr(msg, name, float(getattr(truth, name)))
    for name in TRUTH_ARRAYS:
        setattr(msg, name, array("d", getattr(truth, name)))
    msg.bogie = array("B", truth.bogie)
    msg.sensor_fault = array("B", truth.sensor_fault)
    return msg


def sensors_message(sample: AxleSpeedSample, stamp: Any) -> AxleSpeed:
    msg = AxleSpeed()
    msg.header.stamp = stamp
    msg.header.frame_id = "track"
    msg.step = sample.step
    msg.axle_speed = array("d", sample.axle_speed)
    msg.valid = [bool(v) for v in sample.valid]
    msg.has_ground_speed = bool(sample.has_ground_speed)
    msg.ground_speed = float(sample.ground_speed)
    msg.has_accelerometer = bool(sample.has_accelerometer)
    msg.acceleration = float(sample.acceleration)
    return msg


def event_message(event: Any) -> SupervisionEvent:
    msg = SupervisionEvent()
    msg.kind = event.kind
    msg.axle = event.axle
    msg.value = float(event.value)
    msg.detail = event.detail
    return msg


def stamp_at(t_ns: int) -> Time:
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
