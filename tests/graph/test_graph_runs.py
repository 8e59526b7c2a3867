"""The product through its real node graph: separate processes, real DDS, real bags on disk.

Assertions read the bags the recorder wrote.
"""

from __future__ import annotations

import ast
import json
import re
import signal
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from rail_abs_controller.ros import STOP_GRACE
from rail_abs_sim.analysis.metrics import MetricParams, compute_metrics
from rail_abs_sim.analysis.regression import compare_commands
from rail_abs_sim.bag import read_bag
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.model.simulate import run as run_in_process
from rail_abs_sim.supervision import STALE_COMMAND, supervised_valve
from support.graph_run import (
    GRAPH_DT,
    MID_RUN_DT,
    SCENARIOS,
    disturb_mid_run,
    disturb_with_stalled_recorder,
    explain,
    fifo_or_skip,
    kill,
    pid_of,
    replay_graph,
    run_graph,
    start_graph,
    wait_for_sim_time,
)

pytestmark = [pytest.mark.graph, pytest.mark.slow]

THRESHOLD = 0.18  # the paper scenario's bang-bang threshold (-)
CUTOUT = 1.0  # the paper scenario's cut-out speed (m/s)
# Stated overshoot allowance (-): the valve acts after a 20 ms dead time and a 0.1 s vent lag, and
# the slip keeps rising meanwhile; at low speed the same wheel deceleration is a larger slip, so
# the overshoot grows towards the cut-out speed (0.03 at 15 m/s, 0.06 near 1.2 m/s at 100 Hz).
# The spin moment on the wheel's spin (docs/model.md section 6) brakes the wheel a little more:
# the worst overshoot is 0.0618 (at 1.5 m/s; the same in process), 0.0598 without it.
SLIP_MARGIN = 0.065
TIMED_TOPICS = {"/rail/sim/timing"}  # wall-clock measurements: differ between runs by design


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper") / "run"
    result = run_graph("paper.yaml", out, "--dt", str(GRAPH_DT))
    assert result.returncode == 0, result.stderr + result.stdout + explain(out)
    return out, result


def truth(bag):
    return bag["/rail/truth/state"]


def test_paper_run_summary_and_files(paper_run):
    out, result = paper_run
    for name in ("bag/metadata.yaml", "summary.md", "summary.json", "speed_slip.png", "brake.png"):
        assert (out / name).exists(), name
    assert "stopping_distance" in result.stdout
    assert f"bag: {out / 'bag'}" in result.stdout


def test_paper_run_no_lock_above_cutout(paper_run):
    state = truth(read_bag(paper_run[0] / "bag"))
    above = state["v"] > CUTOUT
    omega = np.minimum(state["omega_left"], state["omega_right"]).min(axis=1)
    assert above.any()
    assert omega[above].min() > 0.5, "a wheel stopped turning above the cut-out speed"


def test_paper_run_slip_bounded_by_threshold_plus_margin(paper_run):
    state = truth(read_bag(paper_run[0] / "bag"))
    slip = np.maximum(state["creepage_resultant_left"], state["creepage_resultant_right"]).max(
        axis=1
    )
    above = state["v"] > CUTOUT
    worst = int(np.argmax(np.where(above, slip, -1.0)))
    assert slip[worst] <= THRESHOLD + SLIP_MARGIN, (
        f"slip {slip[worst]:.3f} at t = {state.t[worst]:.2f} s above {THRESHOLD} + {SLIP_MARGIN}"
    )
    assert slip[above].max() >= THRESHOLD, "the controller never reached its threshold"


def test_paper_run_wheel_at_rest_within_13_to_14_s(paper_run):
    state = truth(read_bag(paper_run[0] / "bag"))
    turning = np.maximum(state["omega_left"], state["omega_right"]).max(axis=1) > 0.0
    rest = state.t[np.flatnonzero(turning)[-1] + 1]
    assert 13.0 <= rest <= 14.0, f"wheel at rest at {rest:.2f} s"


def test_paper_run_lost_no_message(paper_run):
    bag = read_bag(paper_run[0] / "bag")
    status = bag["/rail/sim/status"]
    topics = status["topics"][-1]
    published = status["published"][-1]
    for topic, count in zip(topics, published, strict=True):
        assert len(bag[topic]) == count, topic
    timing = bag["/rail/sim/timing"]
    assert not timing["deadline_miss"].any()
    assert len(bag["/rail/brake/command"]) == len(truth(bag))
    assert len(bag["/rail/brake/demand"]) == 1  # the driver publishes changes only: one, at 0 s


def test_lockstep_runs_are_identical(paper_run, tmp_path):
    result = run_graph("paper.yaml", tmp_path / "again", "--dt", str(GRAPH_DT))
    assert result.returncode == 0, result.stderr
    _assert_same_messages(read_bag(paper_run[0] / "bag"), read_bag(tmp_path / "again" / "bag"))


def test_lockstep_run_at_fifo_priority_is_identical(paper_run, tmp_path):
    """Real-time scheduling of the plant and the controller changes the speed, not the data."""
    out = tmp_path / "fifo"
    result = run_graph("paper.yaml", out, "--dt", str(GRAPH_DT), *fifo_or_skip(10))
    assert result.returncode == 0, result.stderr + explain(out)
    assert "threads at SCHED_FIFO priority 10" in (out / "logs" / "plant.log").read_text()
    assert "at SCHED_FIFO priority 10" in (out / "logs" / "controller.log").read_text()
    assert "threads at SCHED_FIFO priority 9" in (out / "logs" / "recorder.log").read_text()
    _assert_same_messages(read_bag(paper_run[0] / "bag"), read_bag(out / "bag"))


def _assert_same_messages(first, second) -> None:
    """Every message of two bags equal, field by field, but the wall-clock timing."""
    assert set(first.topics) == set(second.topics)
    for topic in sorted(set(first.topics) - TIMED_TOPICS):
        a, b = first[topic], second[topic]
        assert len(a) == len(b), topic
        np.testing.assert_array_equal(a.t, b.t, err_msg=topic)
        for field in a.fields:
            np.testing.assert_array_equal(a[field], b[field], err_msg=f"{topic}.{field}")


def test_graph_agrees_with_in_process_run(paper_run):
    report = compute_metrics(read_bag(paper_run[0] / "bag"), MetricParams(slip_threshold=THRESHOLD))
    scenario = load_scenario(SCENARIOS / "paper.yaml")
    library = run_in_process(scenario, dt=GRAPH_DT, valve=supervised_valve(scenario.params.n_axles))
    graph_distance = report.value("stopping_distance")
    assert graph_distance == pytest.approx(library.stopping_distance, rel=1e-3)


def _assert_truth_is_the_in_process_run(bag_dir: Path, scenario) -> None:
    """Every state of the graph's bag equals the library's run of the scenario, to the bit."""
    library = run_in_process(scenario, dt=GRAPH_DT, valve=supervised_valve(scenario.params.n_axles))
    state = truth(read_bag(bag_dir))
    assert len(state) == len(library.v)
    np.testing.assert_allclose(state.t, library.t, rtol=0.0, atol=1e-12)  # stamps: whole ns
    np.testing.assert_array_equal(state["s"], library.s)
    np.testing.assert_array_equal(state["v"], library.v)
    axle_omega = 0.5 * (state["omega_left"] + state["omega_right"])
    np.testing.assert_array_equal(axle_omega, library.omega)


def test_graph_truth_is_the_in_process_run_to_the_bit(paper_run):
    scenario = load_scenario(SCENARIOS / "paper.yaml")
    assert Plant.from_scenario(scenario.replace(dt=GRAPH_DT)).lookahead  # integrated ahead
    _assert_truth_is_the_in_process_run(paper_run[0] / "bag", scenario)


def test_without_lookahead_the_graph_is_the_in_process_run_to_the_bit(tmp_path):
    document = yaml.safe_load((SCENARIOS / "paper.yaml").read_text())
    document["vehicle"]["overrides"] = {"dead_time": 0.0}
    path = tmp_path / "no_dead_time.yaml"
    path.write_text(yaml.safe_dump(document))
    scenario = load_scenario(path)
    assert not Plant.from_scenario(scenario.replace(dt=GRAPH_DT)).lookahead  # steps after
    result = run_graph(str(path), tmp_path / "run", "--dt", str(GRAPH_DT))
    assert result.returncode == 0, result.stderr + explain(tmp_path / "run")
    _assert_truth_is_the_in_process_run(tmp_path / "run" / "bag", scenario)


SCHEDULERS = ["default", "fifo"]  # at FIFO the recorder runs below plant and controller
# the plant log's line on SIGINT or SIGTERM, with its published counts per topic
INTERRUPTED = re.compile(r"interrupted at step \d+: published (\{.*\})")
# the recorder's warning on commands a dying controller took along
TAKEN_ALONG = re.compile(
    r"commands for (?P<count>\d+) step\(s\) from (?P<first>\d+) to (?P<last>\d+) reached the plant"
)


def scheduler_args(scheduler: str) -> tuple[str, ...]:
    return fifo_or_skip() if scheduler == "fifo" else ()


@pytest.mark.serial
@pytest.mark.parametrize("scheduler", SCHEDULERS)
def test_killed_controller_falls_back_to_the_driver(scheduler, tmp_path):
    out = tmp_path / "kill"
    rc, stderr = disturb_mid_run(
        out,
        4.0,
        lambda _: kill(pid_of(out, "controller")),
        *scheduler_args(scheduler),
        dt=MID_RUN_DT,
    )
    assert rc == 3, stderr + explain(out)
    assert "controller died" in stderr
    bag = read_bag(out / "bag")
    state = truth(bag)
    assert state["v"][-1] == 0.0, "the train did not stop"
    assert bag["/rail/sim/status"]["end_reason"][-1] == 1  # END_STOPPED
    events = [e for events in bag["/rail/brake/status"]["events"] for e in events]
    stale = [e for e in events if e["kind"] == STALE_COMMAND]
    assert stale, "no stale-command supervision event in the bag"
    brake = bag["/rail/brake/status"]
    stale_at = next(
        t
        for t, evs in zip(brake.t, brake["events"], strict=True)
        if any(e["kind"] == STALE_COMMAND for e in evs)
    )
    after = brake.t >= stale_at  # from the stale event on, the valve follows the demand
    assert after.sum() > 100
    np.testing.assert_allclose(
        brake["pressure_command"][after][:, 0], brake["demand_pressure"][after]
    )


@pytest.mark.serial
@pytest.mark.parametrize("scheduler", SCHEDULERS)
def test_sigterm_to_runner_leaves_a_readable_bag(scheduler, tmp_path):
    """Readable, and nothing the plant sent lost: every plant topic holds a message per state,
    but the one a stop may cut between two publishes, and a command answers each state."""
    out = tmp_path / "term"
    rc, stderr = disturb_mid_run(
        out,
        3.0,
        lambda runner: runner.send_signal(signal.SIGTERM),
        *scheduler_args(scheduler),
        dt=MID_RUN_DT,
    )
    assert rc == 130, stderr + explain(out)
    assert "interrupted" in stderr
    bag = read_bag(out / "bag")
    assert not bag.partial
    steps = len(truth(bag))
    assert 3.0 <= truth(bag).t[-1] < 13.0
    for topic in ("/clock", "/rail/sensors/axle_speed", "/rail/brake/status", "/rail/sim/timing"):
        assert steps - 2 <= len(bag[topic]) <= steps, (topic, len(bag[topic]), steps)
    assert steps - 1 <= len(bag["/rail/brake/command"]) <= steps


@pytest.mark.serial
def test_an_interrupted_plant_waits_until_a_stalled_recorder_has_everything(tmp_path):
    """The recorder is stopped (SIGSTOP) while the plant runs on; SIGTERM to the runner; the
    recorder resumes a second later. The plant, stopped first, must wait for the recorder's
    acknowledgements: the bag holds every message the plant says it published."""
    out = tmp_path / "stalled"
    rc, stderr = disturb_with_stalled_recorder(
        out, lambda runner: runner.send_signal(signal.SIGTERM), resume_after=1.0
    )
    assert rc == 130, stderr + explain(out)
    said = INTERRUPTED.search((out / "logs" / "plant.log").read_text())
    assert said is not None, explain(out)
    published = ast.literal_eval(said.group(1))
    bag = read_bag(out / "bag")
    assert not bag.partial
    sent = {topic.lstrip("/"): n for topic, n in published.items()}
    recorded = {topic.lstrip("/"): len(bag[topic]) for topic in bag.topics}
    assert sent == {topic: recorded.get(topic) for topic in sent}, explain(out)
    assert published["rail/truth/state"] > 4000  # the plant ran on while the recorder stalled


@pytest.mark.serial
def test_commands_a_killed_controller_took_along_are_named_not_lost(tmp_path):
    """The recorder is stopped (SIGSTOP) while the controller answers on, then the controller is
    SIGKILLed: the commands still in flight to the recorder die with it. The recorder resumes
    and must name them as taken along by a dead sender, not fail the run as a loss; the plant's
    brake status still records every valve command it applied."""
    out = tmp_path / "stalled-kill"
    rc, stderr = disturb_with_stalled_recorder(
        out, lambda _: kill(pid_of(out, "controller")), resume_after=0.5
    )
    assert rc == 3, stderr + explain(out)
    log = (out / "logs" / "recorder.log").read_text()
    taken = TAKEN_ALONG.search(log)
    assert taken is not None, explain(out)
    bag = read_bag(out / "bag")
    commands = bag["/rail/brake/command"]["answers_step"]
    first, last = int(taken.group("first")), int(taken.group("last"))
    assert int(taken.group("count")) == last - first + 1 > 1
    assert commands.max() == first - 1  # the bag holds the dead writer's commands up to the gap
    brake = bag["/rail/brake/status"]
    assert len(brake) == len(truth(bag))  # what the plant applied, at every step


def test_playback_regression_catches_a_changed_threshold(paper_run, tmp_path):
    recorded = paper_run[0] / "bag"
    same = replay_graph(recorded, tmp_path / "same")
    assert same.returncode == 0, same.stderr + same.stdout
    assert "commands identical" in same.stdout
    changed = replay_graph(recorded, tmp_path / "changed", "-p", "threshold=0.15")
    assert changed.returncode == 4, changed.stderr + changed.stdout
    divergence = compare_commands(recorded, tmp_path / "changed" / "bag")
    assert divergence is not None
    assert divergence.field == "mode"
    assert f"first divergence: {divergence}" in changed.stdout
    # the first divergence is the first state whose slip lies between the two thresholds
    state = truth(read_bag(recorded))
    slip = np.maximum(state["creepage_resultant_left"], state["creepage_resultant_right"])[:, 0]
    assert divergence.step == int(np.flatnonzero(slip > 0.15)[0])


def test_real_time_mode_runs_and_measures_latency(tmp_path):
    # on the wall clock a command late by more than the stale timeout, which load makes happen,
    # is a named fallback (exit 5): allowed here, where only the measurement is tested
    result = run_graph(
        "paper.yaml", tmp_path / "rt", "--dt", str(GRAPH_DT), "--mode", "realtime",
        "--allow-fallback",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    bag = read_bag(tmp_path / "rt" / "bag")
    timing = bag["/rail/sim/timing"]
    assert len(timing) == len(truth(bag))
    answered = np.isfinite(timing["latency"])
    assert answered.any()  # how many answers beat the deadline depends on load: not asserted
    assert (timing["latency"][answered] > 0.0).all()
    assert truth(bag)["v"][-1] == 0.0
    report = compute_metrics(bag)
    assert report.value("messages_lost") == 0
    assert report.value("wall_deadline_misses") == int(timing["deadline_miss"].sum())


@pytest.mark.serial
def test_a_dead_plant_is_named_and_the_bag_stays_readable(tmp_path):
    out = tmp_path / "dead"
    rc, stderr = disturb_mid_run(out, 3.0, lambda _: kill(pid_of(out, "plant")), dt=MID_RUN_DT)
    assert rc == 1, stderr + explain(out)
    assert "plant died mid-run (exit -9)" in stderr
    bag = read_bag(out / "bag")
    assert not bag.partial
    assert truth(bag).t[-1] >= 3.0


@pytest.mark.serial
def test_no_node_outlives_a_killed_runner(tmp_path):
    out = tmp_path / "orphans"
    runner = start_graph("paper.yaml", out, "--dt", str(MID_RUN_DT))
    wait_for_sim_time(out, 2.0)
    pids = json.loads((out / "pids.json").read_text())
    runner.kill()  # SIGKILL: the runner can do nothing; the kernel tells the nodes
    runner.wait(timeout=20)
    # a node stuck in its teardown ends itself after STOP_GRACE (one was seen left behind)
    deadline = time.monotonic() + STOP_GRACE + 10.0
    alive = dict(pids)
    while alive and time.monotonic() < deadline:
        alive = {
            name: pid
            for name, pid in alive.items()
            if Path(f"/proc/{pid}").exists()
            and "zombie" not in Path(f"/proc/{pid}/status").read_text().lower()
        }
        time.sleep(0.1)
    assert not alive, f"nodes outlived the runner: {alive}"
    assert not read_bag(out / "bag").partial  # the recorder closed its bag on the SIGINT
    for name in pids:  # a node that needed its bound says where its teardown hung
        log = (out / "logs" / f"{name}.log").read_text(errors="replace")
        if "Timeout (" in log:
            warnings.warn(f"{name}'s teardown hung; its stacks:\n{log}", stacklevel=1)
