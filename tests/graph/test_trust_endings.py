"""Every way a run ends, through the real graph: the exit status, the bag, and the
message loss the analysis reports, which is 0 or honestly unknown (a Metric with a reason), never
negative. Also a full disk, a SIGKILLed recorder and `reindex`, and kills and signals while the
nodes start or after the run is over.

One run per ending (a module-scoped cache), at 1 kHz where a signal must land mid-run.
"""

from __future__ import annotations

import contextlib
import re
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from rail_abs_sim.analysis.metrics import compute_metrics
from rail_abs_sim.analysis.sim_status import END_INTERRUPTED
from rail_abs_sim.bag import read_bag
from rail_abs_sim.bag.reader import BagData
from rail_abs_sim.graph import start_with_stop_signals_blocked
from rail_abs_sim.runner import (
    EXIT_CONTROLLER_DIED,
    EXIT_INTERRUPTED,
    EXIT_NODE_FAILED,
    EXIT_OK,
)
from support.graph_run import (
    GRAPH_DT,
    MID_RUN_DT,
    SCENARIOS,
    disturb_mid_run,
    explain,
    kill,
    pid_of,
    run_graph,
    start_graph,
)
from support.ros_env import executable, isolated_env

# endings at wall-clock moments
pytestmark = [pytest.mark.graph, pytest.mark.slow, pytest.mark.serial]

END_STOPPED = 1  # SimStatus.END_STOPPED
DISK = "1m"  # a tmpfs this size holds the params and logs, and fills at about 2 s of a 1 kHz run
NO_SPACE = re.compile(r"recorder exit 1: .*cannot write bag \S+: \[Errno 28\] No space left")
LOST_ROW = re.compile(r"^messages_lost +(\S+) +count *(.*)$", re.MULTILINE)


@dataclass
class Ending:
    """One run that ended one way: the runner's exit status and stderr, and the bag to analyse
    (reindexed, or read partially, where the recorder could not close it)."""

    name: str
    out: Path
    rc: int
    stderr: str
    bag: BagData
    bag_dir: Path
    partial: bool  # the bag is read with partial=True (report --partial)
    wall: float  # s, printed only


MID_RUN = {  # ending: what happens at t = 3 s of a 1 kHz run: a signal to the runner, or a
    # node SIGKILLed
    "sigint_runner": signal.SIGINT,
    "sigterm_runner": signal.SIGTERM,
    "plant_killed": "plant",
    "controller_killed": "controller",
    "driver_killed": "driver",
    "recorder_killed": "recorder",
}
# What each ending must exit with, and the loss that can be known: 0 where the plant published
# its final SimStatus and the recorder took it in, None (unknown) where it could not be.
EXPECTED = {
    "normal": (EXIT_OK, 0),
    "sigint_runner": (EXIT_INTERRUPTED, 0),
    "sigterm_runner": (EXIT_INTERRUPTED, 0),
    "plant_killed": (EXIT_NODE_FAILED, None),
    "controller_killed": (EXIT_CONTROLLER_DIED, 0),
    "driver_killed": (EXIT_NODE_FAILED, 0),
    "recorder_killed": (EXIT_NODE_FAILED, None),
    "disk_full": (EXIT_NODE_FAILED, None),
}
END_REASONS = {"normal": END_STOPPED, "sigint_runner": END_INTERRUPTED,
               "sigterm_runner": END_INTERRUPTED, "controller_killed": END_STOPPED,
               "driver_killed": END_INTERRUPTED}  # fmt: skip


def _disturbed(out: Path, name: str) -> tuple[int, str]:
    what = MID_RUN[name]

    def disturb(runner: subprocess.Popen[str]) -> None:
        if isinstance(what, signal.Signals):
            runner.send_signal(what)
        else:
            kill(pid_of(out, what))

    return disturb_mid_run(out, 3.0, disturb, dt=MID_RUN_DT)


def _disk_full(root: Path) -> tuple[Path, int, str]:
    """A 1 kHz run whose run folder is on a DISK-sized tmpfs; the run folder copied out."""
    mount = root / "small"
    mount.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={DISK}", "tmpfs", str(mount)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {mounted.stderr.strip()}")
    try:
        result = run_graph("paper.yaml", mount / "run", "--dt", str(MID_RUN_DT))
        shutil.copytree(mount / "run", root / "run")
    finally:
        subprocess.run(["umount", str(mount)], check=False)
    return root / "run", result.returncode, result.stderr


@pytest.fixture(scope="module")
def ending(tmp_path_factory):
    """ending(name): the Ending of that name, run once per module."""
    done: dict[str, Ending] = {}

    def get(name: str) -> Ending:
        if name in done:
            return done[name]
        root = tmp_path_factory.mktemp(name)
        start = time.monotonic()
        if name == "normal":
            result = run_graph("paper.yaml", root / "run", "--dt", str(GRAPH_DT))
            out, rc, stderr = root / "run", result.returncode, result.stderr
        elif name == "disk_full":
            out, rc, stderr = _disk_full(root)
        else:
            out = root / "run"
            rc, stderr = _disturbed(out, name)
        wall = time.monotonic() - start
        last = stderr.strip().splitlines()[-1] if stderr.strip() else ""
        print(f"\n{name}: rc {rc}, {wall:.1f} s of wall time; {last[:300]}")
        bag_dir, partial = out / "bag", False
        if name == "recorder_killed":
            subprocess.run([str(executable("rail_abs_sim", "reindex")), str(bag_dir)],
                           capture_output=True, text=True, check=False)  # fmt: skip
        if name == "disk_full":
            partial = True
        bag = read_bag(bag_dir, partial=partial)
        done[name] = Ending(name, out, rc, stderr, bag, bag_dir, partial, wall)
        return done[name]

    return get


@pytest.mark.parametrize("name", list(EXPECTED))
def test_each_ending_has_its_exit_status(ending, name):
    run = ending(name)
    assert run.rc == EXPECTED[name][0], run.stderr + explain(run.out)
    assert "Traceback" not in run.stderr


@pytest.mark.parametrize("name", list(EXPECTED))
def test_the_loss_is_zero_or_honestly_unknown_never_negative(ending, name):
    run = ending(name)
    lost = compute_metrics(run.bag)["messages_lost"]
    print(f"{name}: messages_lost {lost.value} ({lost.reason})")
    if lost.value is None:
        assert lost.reason, "an unknown loss must say why"
    else:
        assert lost.value >= 0
    assert lost.value == EXPECTED[name][1], f"{lost}\n{run.stderr}{explain(run.out)}"


@pytest.mark.parametrize("name", list(EXPECTED))
def test_report_prints_the_same_loss(ending, name, tmp_path):
    run = ending(name)
    argv = [str(executable("rail_abs_sim", "report")), str(run.bag_dir), "--out", str(tmp_path),
            "--no-plots", "--quiet", *(["--partial"] if run.partial else [])]  # fmt: skip
    result = subprocess.run(argv, capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 0, result.stderr
    row = LOST_ROW.search(result.stdout)
    assert row is not None, result.stdout
    value, note = row.groups()
    expected = EXPECTED[name][1]
    assert value == ("n/a" if expected is None else str(expected)), row.group(0)
    assert bool(note) == (expected is None), row.group(0)  # an unknown value says why


@pytest.mark.parametrize("name", list(END_REASONS))
def test_a_final_status_names_how_the_run_ended(ending, name):
    assert compute_metrics(ending(name).bag).value("end_reason") == END_REASONS[name]


def test_a_killed_recorders_bag_is_named_incomplete_and_reindex_makes_it_whole(ending, tmp_path):
    run = ending("recorder_killed")
    bag = run.out / "bag"
    assert f"bag {bag} is incomplete" in run.stderr
    assert f"`reindex {bag}`" in run.stderr
    assert (bag / "bag.mcap.damaged").exists(), "reindex did not rewrite the .mcap"
    again = subprocess.run([str(executable("rail_abs_sim", "reindex")), str(bag)],
                           capture_output=True, text=True, check=False)  # fmt: skip
    assert again.returncode == 0, again.stderr  # now complete: kept, metadata written again
    assert not run.bag.partial
    # the chunk the recorder had open is lost with it: about 1 s of a 1 kHz run
    assert 1.0 <= run.bag["/rail/truth/state"].t[-1] <= 3.5
    report = subprocess.run(
        [str(executable("rail_abs_sim", "report")), str(bag), "--out", str(tmp_path), "--quiet"],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert report.returncode == 0, report.stderr
    assert "stopping_distance" in report.stdout


def test_a_full_disk_fails_the_run_naming_the_recorder_and_the_error(ending):
    run = ending("disk_full")
    assert NO_SPACE.search(run.stderr), run.stderr + explain(run.out)
    assert "cannot write bag" in (run.out / "logs" / "recorder.log").read_text()
    for node in ("plant", "controller", "driver", "recorder"):
        assert (run.out / "params" / f"{node}.yaml").stat().st_size > 0, node
    state = run.bag["/rail/truth/state"]
    print(f"disk full: {len(state)} states kept, to t = {state.t[-1] if len(state) else None} s")
    assert run.bag.partial
    assert len(state) > 0, "the disk filled before the first chunk"
    assert state.t[-1] < 12.0, "the disk did not fill mid-run"


# --- start-up and after the end ---------------------------------------------------------------


def controller_pid_at_once(out: Path, runner: subprocess.Popen[str]) -> int:
    """The controller's pid, as soon as the runner has written pids.json (whole)."""
    while True:
        assert runner.poll() is None, runner.communicate()[1]
        with contextlib.suppress(FileNotFoundError, ValueError, KeyError):
            return pid_of(out, "controller")  # ValueError: the file is still being written
        time.sleep(0.005)


def test_a_controller_killed_at_start_up_fails_the_run_at_once(tmp_path):
    out = tmp_path / "run"
    start = time.monotonic()
    runner = start_graph("paper.yaml", out, "--dt", str(GRAPH_DT))
    try:
        kill(controller_pid_at_once(out, runner))
        _, stderr = runner.communicate(timeout=120)
    finally:
        if runner.poll() is None:
            runner.kill()
    print(f"killed at start-up: rc {runner.returncode}, {time.monotonic() - start:.1f} s")
    assert runner.returncode == EXIT_NODE_FAILED, stderr + explain(out)
    assert "controller died during start-up (exit -9)" in stderr
    # the other nodes, still starting, stopped on the runner's SIGINT: quietly, and without the
    # stack dump (SIGUSR1) the runner asks for before it SIGKILLs a node that did not stop
    for log in sorted((out / "logs").glob("*.log")):
        text = log.read_text()
        assert "most recent call first" not in text, f"{log.name} was killed:\n{text}"
        assert "Traceback" not in text, f"{log.name}:\n{text}"


@pytest.mark.parametrize("delay", [0.05, 0.3, 1.0, 2.0])
def test_sigint_while_the_plant_starts_exits_0_without_a_traceback(delay):
    """From the first instant, as the runner starts a node: with SIGINT and SIGTERM blocked until
    the node has its handlers (rail_abs_controller.entry)."""
    argv = [str(executable("rail_abs_sim", "plant")), "--ros-args",
            "-p", f"scenario:={SCENARIOS / 'paper.yaml'}"]  # fmt: skip
    plant = start_with_stop_signals_blocked(argv, isolated_env())  # as the runner starts it
    time.sleep(delay)
    plant.send_signal(signal.SIGINT)
    try:
        output, _ = plant.communicate(timeout=90)
    finally:
        if plant.poll() is None:
            plant.kill()
    assert plant.returncode == 0, output
    assert "Traceback" not in output, output
    assert "interrupted" in output, output


def test_a_controller_killed_after_the_run_is_over_is_no_mid_run_death(tmp_path):
    out = tmp_path / "run"
    runner = start_graph("paper.yaml", out, "--dt", str(GRAPH_DT))
    log = out / "logs" / "plant.log"
    try:
        while not (log.exists() and " run over: " in log.read_text()):
            assert runner.poll() is None, runner.communicate()[1]
            time.sleep(0.005)
        kill(pid_of(out, "controller"))
        _, stderr = runner.communicate(timeout=120)
    finally:
        if runner.poll() is None:
            runner.kill()
    print(f"killed after the end: rc {runner.returncode}; {stderr.strip().splitlines()[-1]}")
    assert "died mid-run" not in stderr
    assert runner.returncode in (EXIT_OK, EXIT_NODE_FAILED), stderr + explain(out)
    if runner.returncode == EXIT_NODE_FAILED:
        assert "controller" in stderr
    bag = read_bag(out / "bag")
    assert not bag.partial
    assert compute_metrics(bag).value("messages_lost") == 0
    assert bag["/rail/truth/state"]["v"][-1] == 0.0
