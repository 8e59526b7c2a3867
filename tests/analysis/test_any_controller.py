"""The analysis for any controller.

Vent cycles and vent time are counted from the valve command the plant applied (BrakeStatus),
by the supervision's own rule (below vent_fraction x demand), not from the controller's
MODE_VENT, which a pressure-modulating controller never sends. The threshold drawn and used is
the one the controller reports in AbsStatus, and none where it reports none."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rail_abs_sim.analysis.metrics import (
    ABS,
    BRAKE,
    COMMAND,
    TIMING,
    MetricParams,
    compute_metrics,
    reported_threshold,
)
from rail_abs_sim.bag import BagWriter, read_bag, typestore

T = typestore().types
DT = 0.01  # s
DEMAND = 3e5  # Pa
MODE_APPLY = 0


def write_modulating_bag(path: Path, commands: np.ndarray) -> None:
    """A bag whose controller only ever sends MODE_APPLY with the pressures commands[k, axle],
    which the plant applied unchanged (no supervision)."""
    with BagWriter(path) as bag:
        bag.add_topic(BRAKE, "rail_abs_msgs/msg/BrakeStatus")
        bag.add_topic(COMMAND, "rail_abs_msgs/msg/BrakeCommand")
        n_axles = commands.shape[1]
        for k, row in enumerate(commands):
            t_ns = round(k * DT * 1e9)
            stamp = T["builtin_interfaces/msg/Time"](sec=t_ns // 10**9, nanosec=t_ns % 10**9)
            header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="track")
            status = T["rail_abs_msgs/msg/BrakeStatus"](
                header=header, demand_pressure=DEMAND, pressure=row.copy(),
                pressure_command=row.copy(), torque=np.zeros(n_axles),
                vent_time=np.zeros(n_axles), supervision=np.zeros(n_axles, dtype=np.uint8),
                events=[], commands_rejected=0, commands_clamped=0, commands_stale=0,
                valve_mode=np.zeros(n_axles, dtype=np.uint8), air_used=np.zeros(n_axles),
                valve_type=0,
            )  # fmt: skip
            command = T["rail_abs_msgs/msg/BrakeCommand"](
                header=header, answers_stamp=stamp, answers_step=k, pressure=row.copy(),
                mode=np.full(n_axles, MODE_APPLY, dtype=np.uint8),
            )  # fmt: skip
            bag.write(BRAKE, t_ns, status)
            bag.write(COMMAND, t_ns, command)


def test_a_controller_that_modulates_pressure_without_vent_mode_has_its_vent_cycles(tmp_path):
    steps = 300
    commands = np.full((steps, 2), DEMAND)
    commands[50:80, 0] = 0.3 * DEMAND  # axle 0: three dips below half the demand
    commands[120:125, 0] = 0.1 * DEMAND
    commands[200:260, 0] = 0.45 * DEMAND
    commands[100:150, 1] = 0.6 * DEMAND  # axle 1: reduced, but never below half
    write_modulating_bag(tmp_path / "bag", commands)
    report = compute_metrics(read_bag(tmp_path / "bag"))
    assert report.value("vent_cycles") == 3
    assert report.value("vent_time_total") == pytest.approx((30 + 5 + 60) * DT)


def test_the_vent_fraction_is_the_rule_the_cycles_follow(tmp_path):
    commands = np.full((100, 1), DEMAND)
    commands[20:40, 0] = 0.6 * DEMAND
    write_modulating_bag(tmp_path / "bag", commands)
    bag = read_bag(tmp_path / "bag")
    assert compute_metrics(bag).value("vent_cycles") == 0
    assert compute_metrics(bag, MetricParams(vent_fraction=0.7)).value("vent_cycles") == 1


def write_abs_status_bag(path: Path, thresholds: list[float]) -> None:
    with BagWriter(path) as bag:
        bag.add_topic(ABS, "rail_abs_msgs/msg/AbsStatus")
        for k, threshold in enumerate(thresholds):
            t_ns = round(k * DT * 1e9)
            stamp = T["builtin_interfaces/msg/Time"](sec=0, nanosec=t_ns)
            status = T["rail_abs_msgs/msg/AbsStatus"](
                header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=""), answers_stamp=stamp,
                controller="x", slip=np.zeros(1), mode=np.zeros(1, dtype=np.uint8),
                threshold=threshold, hysteresis=float("nan"), active=True, fault=0,
                fault_detail="", sensor_fault=np.zeros(1, dtype=bool),
            )  # fmt: skip
            bag.write(ABS, t_ns, status)


@pytest.mark.parametrize(
    ("thresholds", "reported"),
    [
        pytest.param([0.2, 0.25], 0.25, id="its last one"),
        pytest.param([float("nan")] * 3, None, id="a controller without a threshold"),
    ],
)
def test_the_threshold_is_the_one_the_controller_reports(tmp_path, thresholds, reported):
    write_abs_status_bag(tmp_path / "bag", thresholds)
    assert reported_threshold(read_bag(tmp_path / "bag")) == reported


def test_without_a_controller_there_is_no_threshold(tmp_path):
    write_modulating_bag(tmp_path / "bag", np.full((10, 1), DEMAND))
    assert reported_threshold(read_bag(tmp_path / "bag")) is None


def test_the_start_up_stays_out_of_the_wall_latency_and_is_reported_apart(tmp_path):
    latencies = [4.2, 0.001, 0.003, float("nan"), 0.002]  # step 0 waits on the start-up
    with BagWriter(tmp_path / "bag") as bag:
        bag.add_topic(TIMING, "rail_abs_msgs/msg/ControlTiming")
        for k, latency in enumerate(latencies):
            t_ns = round(k * DT * 1e9)
            stamp = T["builtin_interfaces/msg/Time"](sec=0, nanosec=t_ns)
            timing = T["rail_abs_msgs/msg/ControlTiming"](
                header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=""), step=k,
                latency=latency, deadline_miss=False,
            )  # fmt: skip
            bag.write(TIMING, t_ns, timing)
    report = compute_metrics(read_bag(tmp_path / "bag"))
    assert report.value("wall_latency_max") == pytest.approx(0.003)
    assert report.value("wall_latency_first") == pytest.approx(4.2)
