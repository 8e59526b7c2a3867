"""Every node is a standard executable where `ros2 run` looks, and behaves as one."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from rail_abs_controller.entry import NODE_LOG_ENV
from rail_abs_sim.analysis.synthetic import write_synthetic_bag
from rail_abs_sim.bag import read_bag
from support.graph_run import SCENARIOS, fifo_or_skip
from support.ros_env import executable, isolated_env

pytestmark = pytest.mark.graph

PAPER = str(SCENARIOS / "paper.yaml")


def node_argv(package: str, name: str, params: dict[str, str]) -> list[str]:
    argv = [str(executable(package, name)), "--ros-args"]
    for key, value in params.items():
        argv += ["-p", f"{key}:={value}"]
    return argv


STARTED = {  # what each node logs once it handles signals
    "plant": "waiting for the graph",
    "driver": "driver profile",
    "recorder": "recording",
    "player": "playing",
    "bang_bang": "controller plugin",
    "controller_host": "controller plugin",
}


def start(argv: list[str], log: Path, marker: str, timeout: float = 60.0) -> subprocess.Popen:
    """Start a node with its output in log; return once the log shows marker."""
    process = subprocess.Popen(
        argv, env=isolated_env(), stdout=log.open("w"), stderr=subprocess.STDOUT, text=True
    )
    deadline = time.monotonic() + timeout
    while marker not in log.read_text():
        assert process.poll() is None, log.read_text()
        assert time.monotonic() < deadline, f"no {marker!r} in {timeout} s: {log.read_text()}"
        time.sleep(0.05)
    return process


def nodes(tmp_path):
    return {
        "plant": ("rail_abs_sim", "plant", {"scenario": PAPER}),
        "driver": ("rail_abs_sim", "driver", {"scenario": PAPER}),
        "recorder": ("rail_abs_sim", "recorder", {"bag": str(tmp_path / "bag")}),
        "player": ("rail_abs_sim", "player", {"bag": str(tmp_path / "recorded")}),
        "bang_bang": ("rail_abs_controller", "bang_bang", {}),
        "controller_host": ("rail_abs_controller", "controller_host", {"plugin": "rule_based"}),
    }


@pytest.mark.parametrize(
    "node", ["plant", "driver", "recorder", "player", "bang_bang", "controller_host"]
)
def test_node_starts_and_exits_0_on_sigint(node, tmp_path):
    package, name, params = nodes(tmp_path)[node]
    assert executable(package, name).exists()
    if node == "player":
        write_synthetic_bag(tmp_path / "recorded")
    log = tmp_path / "node.log"
    process = start(node_argv(package, name, params), log, STARTED[node])
    process.send_signal(signal.SIGINT)
    process.wait(timeout=20)
    assert process.returncode == 0, log.read_text()
    if node == "recorder":
        assert (tmp_path / "bag" / "metadata.yaml").exists(), "the bag was not closed"


@pytest.mark.parametrize(
    ("package", "name", "params", "named"),
    [
        ("rail_abs_sim", "plant", {"scenario": PAPER, "mode": "fast"}, "mode"),
        ("rail_abs_sim", "plant", {"scenario": "/no/such.yaml"}, "/no/such.yaml"),
        (
            "rail_abs_sim",
            "plant",
            {"scenario": PAPER, "command_timeout": "-1.0"},
            "command_timeout",
        ),
        (
            "rail_abs_sim",
            "plant",
            {"scenario": PAPER, "controller_inputs": "sensors,lidar"},
            "controller_inputs",
        ),
        ("rail_abs_sim", "driver", {}, "scenario"),
        ("rail_abs_sim", "recorder", {}, "bag"),
        ("rail_abs_sim", "player", {"bag": "/no/such/bag"}, "bag"),
        ("rail_abs_controller", "bang_bang", {"threshold": "1.5"}, "threshold"),
        ("rail_abs_controller", "bang_bang", {"threshold": "1"}, "threshold"),  # int, not float
        ("rail_abs_controller", "controller_host", {"plugin": "nope"}, "plugin"),
        ("rail_abs_sim", "plant", {"scenario": PAPER, "sched_priority": "100"}, "sched_priority"),
        ("rail_abs_controller", "bang_bang", {"sched_priority": "-1"}, "sched_priority"),
    ],
)
def test_bad_parameter_refuses_to_start(package, name, params, named):
    assert named in refusal(node_argv(package, name, params))


def refusal(argv: list[str]) -> str:
    """Run a node that must refuse to start: exit status 2 and no traceback; its stderr."""
    result = subprocess.run(
        argv, env=isolated_env(), capture_output=True, text=True, timeout=60, check=False
    )
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    return result.stderr


STOP_SIGNALS = [signal.SIGINT, signal.SIGTERM]


@pytest.mark.parametrize("sig", STOP_SIGNALS, ids=lambda s: s.name)
@pytest.mark.parametrize(
    ("delay", "said"), [(5.0, "interrupted while starting"), (0.0, "interrupted")]
)
def test_a_stop_signal_while_starting_or_running_exits_0(delay, said, sig):
    """run_node, which every node uses: SIGINT or SIGTERM inside the node's constructor or in its
    loop ends the process with exit 0 and a line on stderr, never a traceback."""
    process = start_slow_node(delay)
    assert process.stdout is not None
    marker = "constructing" if delay else "constructed"
    while (line := process.stdout.readline()) and marker not in line:
        pass
    time.sleep(0.3)  # inside the constructor's sleep, or in the loop
    process.send_signal(sig)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 0, stderr
    assert said in stderr
    assert "Traceback" not in stderr


@pytest.mark.parametrize("sig", STOP_SIGNALS, ids=lambda s: s.name)
def test_a_stop_signal_while_the_executor_starts_exits_0(sig):
    """The signal lands between the constructor and the body, inside the executor's
    construction: a traceback from rclpy's Executor.__del__, or an RCLError and exit 1 where
    rclpy's handler had shut the context down, before run_node held the signals back there."""
    process = start_slow_node(0.0, sig.name)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 0, stderr
    assert "interrupted while starting" in stderr
    assert "Traceback" not in stderr


@pytest.mark.parametrize("into", ["stderr", "log"])
def test_a_node_whose_teardown_hangs_still_exits_and_says_where(into, tmp_path):
    """run_node bounds the teardown (ros.stop_within): a node stuck there after its stop signal
    exits with status 1 once its stop grace has passed, with its threads' stacks. So no node
    outlives a runner that died, whatever holds its teardown. The stacks go to stderr, or, where
    the runner names the node's log (NODE_LOG_ENV), to the end of that log, which a dead
    runner's pipe would have lost."""
    log = tmp_path / "node.log"
    log.write_text("the runner's lines\n")
    named = {NODE_LOG_ENV: str(log)} if into == "log" else {}
    process = start_slow_node(0.0, "hang", "2.0", env=named)
    assert process.stdout is not None
    while (line := process.stdout.readline()) and "constructed" not in line:
        pass
    time.sleep(0.3)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 1, stderr
    assert "tearing down" in stderr
    dump = stderr if into == "stderr" else log.read_text()
    assert "Timeout (0:00:02)!" in dump, stderr  # faulthandler's dump, the stuck frame named
    assert "in destroy_node" in dump
    if into == "log":
        assert dump.startswith("the runner's lines\n")  # appended
        assert "Timeout (" not in stderr


def start_slow_node(
    delay: float, *extra: str, env: dict[str, str] | None = None
) -> subprocess.Popen[str]:
    script = Path(__file__).parents[1] / "support" / "slow_start_node.py"
    return subprocess.Popen(
        [sys.executable, str(script), str(delay), *extra],
        env={**without(isolated_env(), NODE_LOG_ENV), **(env or {})},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_recorder_nice_lowers_its_writer_thread_only(tmp_path):
    """`nice` is for the Python thread that writes the bag; the DDS threads keep their
    priority (idle_dds_threads, below, is what lowers them)."""
    params = {"bag": str(tmp_path / "bag"), "nice": 7}
    log = tmp_path / "node.log"
    process = start(node_argv("rail_abs_sim", "recorder", params), log, STARTED["recorder"])
    try:
        tasks = Path(f"/proc/{process.pid}/task")
        niceness = {
            int(task.name): int((task / "stat").read_text().rsplit(")", 1)[1].split()[16])
            for task in tasks.iterdir()
        }
    finally:
        process.send_signal(signal.SIGINT)
        process.wait(timeout=20)
    assert niceness.pop(process.pid) == 7, "the main thread"
    assert len(niceness) > 5, niceness  # the DDS threads
    assert set(niceness.values()) == {0}, niceness
    assert process.returncode == 0, log.read_text()


def test_recorder_idle_dds_threads_puts_all_but_its_writer_thread_on_sched_idle(tmp_path):
    """What run_scenario sets with the default scheduler: the DDS threads take every message
    of the run on CPU time that the lock-step nodes leave; the thread that writes the bag keeps
    the default policy, and its niceness."""
    params = {"bag": str(tmp_path / "bag"), "nice": 7, "idle_dds_threads": "true"}
    log = tmp_path / "node.log"
    process = start(node_argv("rail_abs_sim", "recorder", params), log, STARTED["recorder"])
    try:
        tids = [int(task.name) for task in Path(f"/proc/{process.pid}/task").iterdir()]
        policies = {tid: os.sched_getscheduler(tid) for tid in tids}
    finally:
        process.send_signal(signal.SIGINT)
        process.wait(timeout=20)
    assert policies.pop(process.pid) == os.SCHED_OTHER, "the main thread"
    assert len(policies) > 5, policies  # the DDS threads
    assert set(policies.values()) == {os.SCHED_IDLE}, policies
    assert process.returncode == 0, log.read_text()


def test_recorder_refuses_idle_dds_threads_at_fifo(tmp_path):
    fifo_or_skip(7)
    params = {"bag": str(tmp_path / "bag"), "idle_dds_threads": "true", "sched_priority": 7}
    assert "idle_dds_threads" in refusal(node_argv("rail_abs_sim", "recorder", params))


FIFO_NODES = ["plant", "controller_host", "recorder"]  # what --sched-priority sets


@pytest.mark.parametrize("node", FIFO_NODES)
def test_sched_priority_puts_every_thread_on_fifo(node, tmp_path):
    """Its DDS threads too: the one that receives the command is on the cycle's path."""
    fifo_or_skip(7)
    package, name, params = nodes(tmp_path)[node]
    log = tmp_path / "node.log"
    process = start(node_argv(package, name, {**params, "sched_priority": 7}), log, STARTED[node])
    try:
        tids = [int(task.name) for task in Path(f"/proc/{process.pid}/task").iterdir()]
        policies = {tid: (os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority)
                    for tid in tids}  # fmt: skip
    finally:
        process.send_signal(signal.SIGINT)
        process.wait(timeout=20)
    assert len(policies) > 5, policies  # the main thread and the DDS threads
    assert set(policies.values()) == {(os.SCHED_FIFO, 7)}, policies
    assert process.returncode == 0, log.read_text()


def without_fifo() -> list[str]:
    """An argv prefix that takes SCHED_FIFO away: an rtprio limit of 0 (util-linux prlimit),
    and no CAP_SYS_NICE (setpriv), without which root may use it anyway."""
    prlimit, setpriv = shutil.which("prlimit"), shutil.which("setpriv")
    if prlimit is None or (setpriv is None and os.geteuid() == 0):
        pytest.skip("util-linux's prlimit and setpriv are needed to take SCHED_FIFO away")
    prefix = [setpriv, "--inh-caps=-sys_nice", "--bounding-set=-sys_nice"] if setpriv else []
    return [*prefix, prlimit, "--rtprio=0:0"]


@pytest.mark.parametrize("node", FIFO_NODES)
def test_refused_sched_priority_stops_the_node_with_the_reason(node, tmp_path):
    package, name, params = nodes(tmp_path)[node]
    argv = [*without_fifo(), *node_argv(package, name, {**params, "sched_priority": 7})]
    assert "sched_priority = 7: SCHED_FIFO refused" in refusal(argv)


@pytest.mark.parametrize(
    ("priority", "named", "refuse"),
    [("100", "outside [0, 99]", False), ("5", "SCHED_FIFO refused", True)],
)
def test_runner_refuses_a_sched_priority_it_cannot_use(priority, named, refuse, tmp_path):
    prefix = without_fifo() if refuse else []
    out = tmp_path / "run"
    result = subprocess.run(
        [*prefix, str(executable("rail_abs_sim", "run_scenario")), PAPER, "--out", str(out),
         "--sched-priority", priority],
        env=isolated_env(),
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )  # fmt: skip
    assert result.returncode == 2, result.stderr
    assert f"--sched-priority = {priority}" in result.stderr
    assert named in result.stderr
    assert not out.exists(), "nothing may start"


def test_recorder_never_overwrites_a_bag(tmp_path):
    (tmp_path / "bag").mkdir()
    result = subprocess.run(
        node_argv("rail_abs_sim", "recorder", {"bag": str(tmp_path / "bag")}),
        env=isolated_env(),
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode != 0
    assert "exists already" in result.stderr


@pytest.mark.parametrize(
    ("edit", "named"),
    [
        ({"initial": {"speed": -3.0}}, "initial.speed"),
        ({"controller": {"name": "bang_bang", "params": {"threshold": 2.0}}}, "threshold"),
        ({"controller": {"name": "no_such_plugin"}}, "no_such_plugin"),
        ({"adhesion": {"condition": "ice"}}, "adhesion.condition"),
    ],
)
def test_runner_refuses_a_bad_scenario_before_starting_anything(edit, named, tmp_path):
    scenario = yaml.safe_load((SCENARIOS / "paper.yaml").read_text())
    scenario.update(edit)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(scenario))
    out = tmp_path / "run"
    result = subprocess.run(
        [str(executable("rail_abs_sim", "run_scenario")), str(path), "--out", str(out)],
        env=isolated_env(),
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 2
    assert named in result.stderr
    assert not out.exists(), "nothing may start for a bad scenario"


def test_recorder_closes_a_readable_bag_on_sigterm(tmp_path):
    bag = tmp_path / "bag"
    log = tmp_path / "recorder.log"
    process = start(node_argv("rail_abs_sim", "recorder", {"bag": str(bag)}), log, "recording")
    process.send_signal(signal.SIGTERM)
    process.wait(timeout=20)
    output = log.read_text()
    assert process.returncode == 0, output
    assert "closed bag" in output
    assert read_bag(bag).message_count == 0


def without(env: dict[str, str], name: str) -> dict[str, str]:
    """env without one variable, whatever the test run inherited."""
    return {key: value for key, value in env.items() if key != name}
