"""Trust in a run, through the real graph: one run per ROS domain, no cross-talk,
foreign publishers fail the run, and bad input (run_scenario's --dt and --out, replay_bag's bag
and --rate, the controller host's parameters) is refused with exit 2 before anything starts.

The endings of a run and their loss accounting are in test_trust_endings.py.
"""

from __future__ import annotations

import contextlib
import fcntl
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from rail_abs_sim.bag import read_bag
from rail_abs_sim.bag.mcapscan import McapScan
from rail_abs_sim.domain import lock_path
from rail_abs_sim.runner import EXIT_BAD_INPUT, EXIT_NODE_FAILED, EXIT_OK
from support.graph_run import (
    DOMAIN_LINE,
    GRAPH_DT,
    MID_RUN_DT,
    SCENARIOS,
    domain_of,
    explain,
    replay_graph,
    run_graph,
    runner_argv,
    start_graph,
    wait_for_sim_time,
)
from support.ros_env import executable, isolated_env, new_domain_id

pytestmark = [pytest.mark.graph, pytest.mark.slow]

TRUTH = "/rail/truth/state"
REFUSED = ("another run holds it", "the domain has ROS nodes already")
CHUNK = 6  # MCAP opcode of a chunk record
SQUATTER = """
import time, rclpy
rclpy.init()
node = rclpy.create_node("squatter")
print("ready", flush=True)
time.sleep(300)
"""
INTRUDER = """
import time, rclpy
from rail_abs_msgs.msg import BrakeCommand
rclpy.init()
node = rclpy.create_node("intruder")
publisher = node.create_publisher(BrakeCommand, "/rail/brake/command", 10)
print("publishing", flush=True)
while True:
    publisher.publish(BrakeCommand())
    time.sleep(0.1)
"""


def timed(label: str, start: float) -> None:
    print(f"\n{label}: {time.monotonic() - start:.1f} s of wall time")


@pytest.fixture(scope="module")
def alone(tmp_path_factory):
    """The paper's stop at 100 Hz, run alone: the reference bag."""
    out = tmp_path_factory.mktemp("alone") / "run"
    start = time.monotonic()
    result = run_graph("paper.yaml", out, "--dt", str(GRAPH_DT))
    timed("alone", start)
    assert result.returncode == EXIT_OK, result.stderr + explain(out)
    return out / "bag"


def assert_same_truth(bag_dir: Path, reference: Path) -> None:
    """Every field of every TruthState equal to the reference's, to the bit."""
    got, want = read_bag(bag_dir)[TRUTH], read_bag(reference)[TRUTH]
    assert len(got) == len(want)
    assert np.array_equal(got.t, want.t)
    assert want.fields
    for field in want.fields:
        assert np.array_equal(got[field], want[field]), field


def started(argv: list[str], domain_id: int | None = None) -> subprocess.Popen[str]:
    """run_scenario started: on --domain-id domain_id, or without one (a free domain)."""
    if domain_id is not None:
        argv = [*argv, "--domain-id", str(domain_id)]
    return subprocess.Popen(
        argv, env=isolated_env(domain_id), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


@contextlib.contextmanager
def background(script: str, domain_id: int, ready: str):
    """A python process running script in domain_id, once it has printed ready."""
    process = subprocess.Popen(
        [sys.executable, "-c", script], env=isolated_env(domain_id),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        assert process.stdout is not None
        line = process.stdout.readline()
        assert ready in line, line + process.stdout.read()
        yield process
    finally:
        process.kill()
        process.wait()


# --- one run per domain -----------------------------------------------------------------------


def test_two_runs_on_one_domain_one_is_refused_the_other_is_the_run_alone(alone, tmp_path):
    domain = new_domain_id()
    start = time.monotonic()
    runs = [
        started(runner_argv("paper.yaml", tmp_path / name, "--dt", str(GRAPH_DT)), domain)
        for name in ("first", "second")
    ]
    stderrs = [run.communicate(timeout=300)[1] for run in runs]
    timed("two runs on one domain", start)
    codes = {run.returncode: name for run, name in zip(runs, ("first", "second"), strict=True)}
    assert sorted(codes) == [EXIT_OK, EXIT_BAD_INPUT], stderrs
    refused = stderrs[runs.index(next(r for r in runs if r.returncode == EXIT_BAD_INPUT))]
    ok = codes[EXIT_OK]
    print(refused.strip().splitlines()[-1])
    assert any(reason in refused for reason in REFUSED), refused
    assert_same_truth(tmp_path / ok / "bag", alone)


def test_a_domain_locked_by_another_run_is_refused(tmp_path):
    domain = new_domain_id()
    lock_path(domain).parent.mkdir(parents=True, exist_ok=True)
    with lock_path(domain).open("a+") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        result = subprocess.run(
            runner_argv("paper.yaml", tmp_path / "run", "--domain-id", str(domain)),
            env=isolated_env(domain), capture_output=True, text=True, timeout=60, check=False,
        )  # fmt: skip
    assert result.returncode == EXIT_BAD_INPUT, result.stderr
    assert "another run holds it" in result.stderr
    assert not (tmp_path / "run").exists()


def test_a_domain_with_a_node_in_it_is_refused_naming_the_node(tmp_path):
    domain = new_domain_id()
    with background(SQUATTER, domain, "ready"):
        result = subprocess.run(
            runner_argv("paper.yaml", tmp_path / "run", "--domain-id", str(domain)),
            env=isolated_env(domain), capture_output=True, text=True, timeout=60, check=False,
        )  # fmt: skip
    assert result.returncode == EXIT_BAD_INPUT, result.stderr
    assert "the domain has ROS nodes already" in result.stderr
    assert "/squatter" in result.stderr
    assert not (tmp_path / "run").exists()


def test_two_runs_without_a_domain_id_take_different_domains(alone, tmp_path):
    start = time.monotonic()
    runs = [
        started(runner_argv("paper.yaml", tmp_path / name, "--dt", str(GRAPH_DT)))
        for name in ("first", "second")
    ]
    stderrs = [run.communicate(timeout=300)[1] for run in runs]
    timed("two runs on free domains", start)
    assert [run.returncode for run in runs] == [EXIT_OK, EXIT_OK], stderrs
    domains = [DOMAIN_LINE.search(stderr) for stderr in stderrs]
    assert all(domains), stderrs
    assert domains[0].group(1) != domains[1].group(1)
    for name in ("first", "second"):
        assert_same_truth(tmp_path / name / "bag", alone)


@pytest.mark.serial
def test_a_foreign_publisher_joining_mid_run_fails_the_run(tmp_path):
    out = tmp_path / "run"
    runner = start_graph("paper.yaml", out, "--dt", str(MID_RUN_DT))
    domain = domain_of(runner)
    try:
        wait_for_sim_time(out, 2.0)
        with background(INTRUDER, domain, "publishing"):
            _, stderr = runner.communicate(timeout=300)
    finally:
        if runner.poll() is None:
            runner.kill()
    print(stderr.strip().splitlines()[-1])
    assert runner.returncode == EXIT_NODE_FAILED, stderr + explain(out)
    assert "foreign publisher on /rail/brake/command" in stderr
    assert f"another graph shares ROS_DOMAIN_ID {domain}" in stderr


# --- bad input, refused before anything starts ------------------------------------------------


def short_scenario(tmp_path: Path) -> Path:
    document = yaml.safe_load((SCENARIOS / "paper.yaml").read_text())
    document["end"]["t_max"] = 0.05
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


@pytest.mark.parametrize(
    ("dt", "says"),
    [("0", "outside [1e-05, 0.1] s"), ("-0.01", "outside [1e-05, 0.1] s"),
     ("nan", "outside [1e-05, 0.1] s"), ("inf", "outside [1e-05, 0.1] s"),
     ("1e-06", "outside [1e-05, 0.1] s"), ("0.2", "outside [1e-05, 0.1] s"),
     ("0.08", "longer than the scenario's t_max = 0.05 s")],
)  # fmt: skip
def test_a_bad_dt_is_refused_before_anything_starts(dt, says, tmp_path):
    scenario = str(short_scenario(tmp_path)) if "t_max" in says else "paper.yaml"
    result = run_graph(scenario, tmp_path / "run", "--dt", dt, timeout=60)
    assert result.returncode == EXIT_BAD_INPUT, result.stderr
    assert f"--dt = {float(dt)!r}" in result.stderr
    assert says in result.stderr
    assert "Traceback" not in result.stderr
    assert not DOMAIN_LINE.search(result.stderr), "a domain was claimed"
    assert not (tmp_path / "run").exists()


def test_a_run_folder_under_a_regular_file_is_refused(tmp_path):
    (tmp_path / "file").write_text("not a folder")
    result = run_graph("paper.yaml", tmp_path / "file" / "run", timeout=60)
    assert result.returncode == EXIT_BAD_INPUT, result.stderr
    assert "cannot create the run folder: Not a directory" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_run_folder_on_a_read_only_filesystem_is_refused(tmp_path):
    mount = tmp_path / "ro"
    mount.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(mount)],
                             capture_output=True, text=True, check=False)  # fmt: skip
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a read-only tmpfs: {mounted.stderr.strip()}")
    try:
        result = run_graph("paper.yaml", mount / "run", timeout=60)
    finally:
        subprocess.run(["umount", str(mount)], check=False)
    assert result.returncode == EXIT_BAD_INPUT, result.stderr
    assert "cannot create the run folder: Read-only file system" in result.stderr
    assert "Traceback" not in result.stderr


def host_argv(*params: str) -> list[str]:
    argv = [str(executable("rail_abs_controller", "controller_host")), "--ros-args"]
    for param in ("plugin:=bang_bang", *params):
        argv += ["-p", param]
    return argv


def test_the_host_refuses_a_plugin_parameter_without_its_prefix():
    result = subprocess.run(host_argv("threshold:=0.15"), env=isolated_env(),
                            capture_output=True, text=True, timeout=60, check=False)  # fmt: skip
    assert result.returncode == EXIT_BAD_INPUT, result.stderr
    assert "['threshold'] not declared by controller_host" in result.stderr
    assert "params.threshold" in result.stderr  # among the allowed ones
    assert "Traceback" not in result.stderr


def test_the_host_takes_a_plugin_parameter_with_its_prefix(tmp_path):
    log = tmp_path / "host.log"
    host = subprocess.Popen(host_argv("params.threshold:=0.15"), env=isolated_env(),
                            stdout=log.open("w"), stderr=subprocess.STDOUT, text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while "controller plugin" not in log.read_text():
            assert host.poll() is None, log.read_text()
            assert time.monotonic() < deadline, log.read_text()
            time.sleep(0.05)
        host.send_signal(signal.SIGINT)
        host.wait(timeout=30)
    finally:
        if host.poll() is None:
            host.kill()
    assert host.returncode == EXIT_OK, log.read_text()
    assert "'threshold': 0.15" in log.read_text()


# --- replay_bag refuses a bag it cannot play --------------------------------------------------


@pytest.fixture(scope="module")
def abs_off_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp("abs_off") / "run"
    start = time.monotonic()
    result = run_graph("abs_off.yaml", out, "--dt", str(GRAPH_DT))
    timed("abs_off", start)
    assert result.returncode == EXIT_OK, result.stderr + explain(out)
    return out / "bag"


def truncate(mcap: Path) -> None:
    with mcap.open("r+b") as stream:
        stream.truncate(mcap.stat().st_size // 2)


def flip_a_bit_in_a_chunk(mcap: Path) -> None:
    """One bit flipped in the middle of each chunk's compressed records. In each: a reader
    decompresses only the chunks that hold the topics it reads (the summary's chunk index),
    and which topics the largest chunk holds depends on how the recorder's writes fell."""
    data = bytearray(mcap.read_bytes())
    for chunk in (r for r in McapScan(mcap).raw() if r.opcode == CHUNK):
        data[chunk.offset + 9 + len(chunk.body) // 2] ^= 0x08  # 9: opcode and length
    mcap.write_bytes(bytes(data))


DAMAGE = {
    "truncated": (truncate, "bag.mcap is truncated"),
    "empty": (lambda mcap: mcap.write_bytes(b""), "bag.mcap is empty (0 bytes)"),
    "text": (lambda mcap: mcap.write_text("a text file\n"), "not an MCAP file"),
    "bit_flip": (flip_a_bit_in_a_chunk, "the file is corrupt"),  # and names the chunk
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_replay_refuses_a_damaged_bag_before_anything_starts(damage, alone, tmp_path):
    bag = tmp_path / "bag"
    shutil.copytree(alone, bag)
    spoil, says = DAMAGE[damage]
    spoil(bag / "bag.mcap")
    result = replay_graph(bag, tmp_path / "out", timeout=60)
    assert result.returncode == EXIT_BAD_INPUT, result.stderr + result.stdout
    assert f"replay_bag: error: cannot read bag {bag}" in result.stderr
    assert says in result.stderr
    if damage == "bit_flip":
        assert "chunk" in result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


def test_replay_refuses_a_bag_without_commands(abs_off_bag, tmp_path):
    result = replay_graph(abs_off_bag, tmp_path / "out", timeout=60)
    assert result.returncode == EXIT_BAD_INPUT, result.stderr + result.stdout
    assert "required topic /rail/brake/command" in result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("rate", ["-1", "nan"])
def test_replay_refuses_a_bad_rate(rate, alone, tmp_path):
    result = replay_graph(alone, tmp_path / "out", "--rate", rate, timeout=60)
    assert result.returncode == EXIT_BAD_INPUT, result.stderr + result.stdout
    assert f"--rate = {float(rate)!r} is outside [0, 1000.0]" in result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()
