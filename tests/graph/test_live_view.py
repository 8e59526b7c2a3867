"""The live view (`run_scenario --foxglove`): a real WebSocket client joins a lock-step run over
Foxglove's WebSocket protocol, subscribes to every channel and decodes what it receives by the
schema the server advertises. A live view killed mid-run is named, and the run completes.
`--foxglove` is checked before anything starts. And the layout for Foxglove names fields of
the bag's types.

foxglove-sdk serves the protocol as subprotocol `foxglove.sdk.v1`, which Foxglove describes as
`foxglove.websocket.v1` under a new name; the SDK's server refuses the old name (HTTP 400). The
client offers both, as a client of either generation of servers would.
"""

from __future__ import annotations

import itertools
import json
import socket
import struct
import subprocess
import time
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from rosbags.interfaces import Nodetype
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import ClientConnection, connect

from rail_abs_sim import topics
from rail_abs_sim.bag.types import message_definition, typestore
from support.graph_run import (
    MID_RUN_DT,
    disturb_mid_run,
    explain,
    free_port,
    kill,
    pid_of,
    run_graph,
    start_graph,
    wait_for_sim_time,
)
from support.ros_env import REPO

pytestmark = [pytest.mark.graph, pytest.mark.slow]

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
LAYOUT = REPO / "docs" / "foxglove" / "rail-abs-layout.json"
MESSAGE_DATA, TIME = 0x01, 0x02  # server binary opcodes
KEPT = 300  # payloads kept per topic to decode (every log time is kept)
JOIN_AT = 1.0  # sim time at which the client connects (s): after the demand was sent


@dataclass
class Watched:
    """What a client received: the advertised channels, then per topic every log time and the
    first KEPT payloads and the last one; and the server's time broadcasts."""

    channels: dict[int, dict[str, Any]] = field(default_factory=dict)
    log_times: dict[str, list[int]] = field(default_factory=lambda: defaultdict(list))
    payloads: dict[str, list[tuple[int, bytes]]] = field(default_factory=lambda: defaultdict(list))
    last: dict[str, tuple[int, bytes]] = field(default_factory=dict)
    times: list[int] = field(default_factory=list)
    subprotocol: str | None = None

    def take(self, frame: bytes) -> None:
        if frame[0] == TIME:
            self.times.append(struct.unpack_from("<Q", frame, 1)[0])
            return
        assert frame[0] == MESSAGE_DATA, f"unexpected binary opcode {frame[0]}"
        subscription, log_time = struct.unpack_from("<IQ", frame, 1)
        topic = self.channels[subscription]["topic"]  # subscription id = channel id
        payload = bytes(frame[13:])
        self.log_times[topic].append(log_time)
        if len(self.payloads[topic]) < KEPT:
            self.payloads[topic].append((log_time, payload))
        self.last[topic] = (log_time, payload)

    def decoded(self, topic: str) -> list[tuple[int, Any]]:
        """(log time, message) of the kept messages of topic and of its last, each decoded by
        the advertised ros2msg schema."""
        channel = next(c for c in self.channels.values() if c["topic"] == topic)
        schema = Schema(
            id=channel["id"],
            name=channel["schemaName"],
            encoding=channel["schemaEncoding"],
            data=channel["schema"].encode(),
        )
        decode = DecoderFactory().decoder_for(channel["encoding"], schema)
        assert decode is not None, f"{topic}: no decoder for {channel['encoding']}"
        kept = list(self.payloads[topic])
        if len(self.log_times[topic]) > len(kept):  # the last is not among the kept already
            kept.append(self.last[topic])
        return [(t, decode(p)) for t, p in kept]

    def messages(self, topic: str) -> list[Any]:
        return [message for _, message in self.decoded(topic)]


@contextmanager
def connected(port: int, runner: subprocess.Popen[str], timeout: float = 120.0) -> Iterator[Any]:
    """A client connection to the live view, tried until it is up (the runner is still running)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            ws = connect(
                f"ws://127.0.0.1:{port}",
                subprotocols=list(SUBPROTOCOLS),  # type: ignore[arg-type]
                open_timeout=5,
                max_size=None,
            )
            break
        except (OSError, InvalidStatus, TimeoutError):
            assert runner.poll() is None, f"runner exited {runner.returncode} before serving"
            assert time.monotonic() < deadline, f"no live view at port {port} in {timeout} s"
            time.sleep(0.1)
    with ws:
        yield ws


def watch(ws: ClientConnection, watched: Watched, timeout: float = 300.0) -> None:
    """Read the advertisement, subscribe to every channel, then take every frame until the server
    closes the connection (the runner stops the live view after the end of the run)."""
    watched.subprotocol = ws.subprotocol
    deadline = time.monotonic() + timeout
    while not watched.channels:
        op = json.loads(ws.recv(timeout=30))
        if op["op"] == "advertise":
            watched.channels = {c["id"]: c for c in op["channels"]}
    ws.send(
        json.dumps(
            {
                "op": "subscribe",
                "subscriptions": [{"id": i, "channelId": i} for i in watched.channels],
            }
        )
    )
    while time.monotonic() < deadline:
        try:
            frame = ws.recv(timeout=max(deadline - time.monotonic(), 0.1))
        except (ConnectionClosed, TimeoutError):
            return
        if isinstance(frame, bytes):
            watched.take(frame)


def stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def increasing(values: list[int]) -> bool:
    return all(a < b for a, b in itertools.pairwise(values))


def test_a_client_decodes_every_topic_of_a_lock_step_run_live(tmp_path):
    port, out = free_port(), tmp_path / "run"
    runner = start_graph("paper.yaml", out, "--dt", "0.001", "--foxglove", str(port))
    watched = Watched()
    try:
        wait_for_sim_time(out, JOIN_AT)  # a client that joins mid-run
        with connected(port, runner) as ws:
            watch(ws, watched)
        _, stderr = runner.communicate(timeout=300)
    finally:
        if runner.poll() is None:
            runner.kill()
    assert runner.returncode == 0, f"exit {runner.returncode}\n{stderr}\n{explain(out)}"
    assert f"live view at ws://127.0.0.1:{port}" in stderr
    assert watched.subprotocol == "foxglove.sdk.v1"

    # every topic advertised, with the bag's ros2msg schema, as CDR
    names = {topics.resolved(t): msgtype for t, msgtype in topics.TYPES.items()}
    advertised = {c["topic"]: c for c in watched.channels.values()}
    assert set(advertised) == set(names)
    for name, channel in advertised.items():
        assert channel["encoding"] == "cdr"
        assert channel["schemaEncoding"] == "ros2msg"
        assert channel["schemaName"] == names[name]
        assert channel["schema"] == message_definition(names[name])

    # each topic decoded: the per-step ones from where the client joined, the demand (sent at
    # t = 0, repeated for clients that join later) and the final status at the end of the run
    assert set(watched.last) == set(names), f"no message on {set(names) - set(watched.last)}"
    step_topics = [topics.resolved(t) for t in topics.PLANT_TOPICS if t != topics.SIM_STATUS]
    step_topics += [topics.resolved(topics.COMMAND), topics.resolved(topics.ABS_STATUS)]
    for name in step_topics:
        assert len(watched.log_times[name]) > 100, f"{name}: {len(watched.log_times[name])}"
        assert increasing(watched.log_times[name]), f"{name}: log times not increasing"

    truth = watched.decoded(topics.resolved(topics.TRUTH))
    assert all(stamp_ns(m.header.stamp) == t for t, m in truth), "log time = header stamp"
    assert truth[0][0] >= JOIN_AT * 1e9, "the client joined mid-run"
    assert increasing([m.step for _, m in truth])
    assert all(0.0 <= m.v <= 22.3 for _, m in truth)
    assert truth[0][1].v > 0.0 and truth[0][1].v > truth[-1][1].v, "the train brakes"
    assert all(len(m.omega_left) == 1 and m.omega_left[0] >= 0.0 for _, m in truth)
    assert all(stamp_ns(m.clock) == t for t, m in watched.decoded("/clock"))
    sensors = watched.messages(topics.resolved(topics.SENSORS))
    assert all(len(m.axle_speed) == 1 and m.axle_speed[0] >= 0.0 for m in sensors)
    status = watched.messages(topics.resolved(topics.BRAKE_STATUS))
    assert all(len(m.pressure) == 1 and 0.0 <= m.pressure[0] <= 4.5e5 for m in status)
    commands = watched.messages(topics.resolved(topics.COMMAND))
    assert all(mode in (0, 1, 2) for m in commands for mode in m.mode)
    abs_status = watched.messages(topics.resolved(topics.ABS_STATUS))
    assert {(m.controller, m.threshold) for m in abs_status} == {("bang_bang", 0.18)}
    demand = watched.messages(topics.resolved(topics.DEMAND))[-1]
    assert demand.pressure == pytest.approx(4.0e5) and demand.emergency
    final = watched.messages(topics.resolved(topics.SIM_STATUS))[-1]
    assert final.phase == 2 and final.end_reason != 0, final  # PHASE_FINISHED, with its reason
    timing = watched.messages(topics.resolved(topics.TIMING))
    assert all(m.latency >= 0.0 for m in timing), "every step answered (lock-step)"

    # the server's clock follows sim time (Foxglove's `time` capability)
    assert watched.times and increasing(watched.times)
    assert watched.times[-1] <= watched.log_times["/clock"][-1]
    print(
        f"received {sum(map(len, watched.log_times.values()))} messages; per topic "
        f"{ {t: len(v) for t, v in watched.log_times.items()} }"
    )


@pytest.mark.serial
def test_a_live_view_killed_mid_run_is_named_and_the_run_completes(tmp_path):
    out = tmp_path / "run"

    def kill_live_view(_runner: subprocess.Popen[str]) -> None:
        kill(pid_of(out, "live_view"))

    rc, stderr = disturb_mid_run(
        out, 1.0, kill_live_view, "--foxglove", str(free_port()), dt=MID_RUN_DT
    )
    assert rc == 0, f"exit {rc}\n{stderr}\n{explain(out)}"
    assert "run_scenario: live_view died mid-run (exit -9)" in stderr, stderr
    assert "controller died" not in stderr, stderr
    log = (out / "logs" / "live_view.log").read_text()
    assert "subscribed to" not in log, "with no client it reads no topic sent at every step"


def refused(tmp_path: Path, *extra: str) -> str:
    """run_scenario with extra arguments refused as bad input before anything starts: stderr."""
    out = tmp_path / "run"
    done = run_graph("paper.yaml", out, *extra, timeout=60)
    assert done.returncode == 2, f"exit {done.returncode}\n{done.stderr}"
    assert "Traceback" not in done.stderr
    assert "ROS_DOMAIN_ID" not in done.stderr, "a domain was claimed"
    assert not out.exists(), "a run folder was made"
    return done.stderr


@pytest.mark.parametrize("value", ["70000", "0", "-1"])
def test_a_port_outside_the_range_is_refused(tmp_path, value):
    stderr = refused(tmp_path, "--foxglove", value)
    assert f"--foxglove = {value} is outside [1, 65535]" in stderr


def test_a_port_that_is_no_number_is_refused(tmp_path):
    stderr = refused(tmp_path, "--foxglove", "ws")
    assert "--foxglove" in stderr and "'ws' is not a port number" in stderr and "1-65535" in stderr


def test_a_port_in_use_is_refused(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        stderr = refused(tmp_path, "--foxglove", str(port))
    assert f"--foxglove = {port}: cannot listen on 127.0.0.1:{port}" in stderr
    assert "in use" in stderr and "[1, 65535]" in stderr


def leaves(node: Any) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert set(node) <= {"direction", "first", "second", "splitPercentage"}, node
    assert node["direction"] in ("row", "column") and 0 < node["splitPercentage"] < 100
    return leaves(node["first"]) + leaves(node["second"])


def field_names(msgtype: str) -> dict[str, str | None]:
    """A message type's fields: name -> the nested message type, or None for a builtin."""
    result: dict[str, str | None] = {}
    for name, (kind, spec) in typestore().fielddefs[msgtype][1]:
        if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            kind, spec = spec[0]  # noqa: PLW2901
        result[name] = spec if kind == Nodetype.NAME else None
    return result


def check_path(path: str) -> None:
    """A Foxglove message path of the layout names a topic of the run and fields of its type."""
    names = {topics.resolved(t): msgtype for t, msgtype in topics.TYPES.items()}
    topic = next((n for n in sorted(names, key=len, reverse=True) if path.startswith(n)), None)
    assert topic is not None, f"{path}: no topic of the run"
    msgtype: str | None = names[topic]
    for part in filter(None, path[len(topic) :].split(".")):
        name = part.split("[")[0]
        assert msgtype is not None, f"{path}: {name} of a builtin"
        fields = field_names(msgtype)
        assert name in fields, f"{path}: {msgtype} has no field {name}"
        msgtype = fields[name]


def test_the_layout_loads_and_plots_fields_of_the_bag():
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    assert set(layout) >= {"configById", "layout", "globalVariables", "userNodes"}
    panels = layout["configById"]
    assert sorted(leaves(layout["layout"])) == sorted(panels)
    kinds = {panel.split("!")[0] for panel in panels}
    assert kinds == {"Plot", "StateTransitions", "RawMessages"}
    paths = [p["value"] for c in panels.values() for p in c.get("paths", [])]
    paths += [c["topicPath"] for c in panels.values() if "topicPath" in c]
    for path in paths:
        check_path(path)
    plotted = " ".join(paths)
    for wanted in ("state.v", "omega_left", "axle_speed", "abs/status.slip", "threshold",
                   "brake/status.pressure", "command.mode", "brake/status.events"):  # fmt: skip
        assert wanted in plotted, wanted
