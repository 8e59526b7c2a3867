"""The node set of a run, declared once: which nodes, in which order, with which parameters.

`run_scenario` starts it as processes (runner.node_processes), and `launch/graph.launch.py`
launches the same list in a ROS 2 install (`ros2 launch rail_abs_sim graph.launch.py`), so that
the two cannot drift apart; tests/sim/test_launch_file.py compares them.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from rail_abs_controller import plugin_loader
from rail_abs_controller.host import PARAMS_PREFIX
from rail_abs_sim.model.scenario import Scenario

LIVE_VIEW_HOST = "127.0.0.1"  # where the live view serves Foxglove's WebSocket protocol


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph."""

    name: str  # the runner's name for it (its log is logs/<name>.log)
    package: str
    executable: str  # the console script, also the ROS node's name
    parameters: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    critical: bool = True  # a death stops the run (False: the run goes on without it)
    command: tuple[str, ...] = ()  # a node of one's own: its command line, not package's
    cpus: str = ""  # the CPUs its process runs on, as `taskset --cpu-list` takes them; "": any


@dataclass(frozen=True)
class GraphOptions:
    """How the nodes of one run are set up, besides the scenario."""

    mode: str = "lockstep"  # lockstep or realtime
    driver_every_step: bool = False  # the driver answers every state (same results)
    sched_priority: int = 0  # SCHED_FIFO priority of plant and controller; 0: default scheduler
    live_view_port: int | None = None  # serve every topic to Foxglove on this port; None: off
    use_sim_time: bool = False  # every node but the plant (the clock's source) follows /clock
    # a controller node of one's own, its command line, in the plugin host's place: it speaks
    # the topic contract (docs/controllers.md section 6) and reads the truth and the demand
    controller_node: tuple[str, ...] = ()
    pin_cpus: bool = True  # the plant and the controller each on a CPU of their own (lockstep_cpus)


def run_nodes(
    scenario: Scenario, scenario_path: Path, bag: Path, options: GraphOptions
) -> tuple[NodeSpec, ...]:
    """The nodes of a run of scenario (read from scenario_path), recording into bag: the
    controller host (where the scenario has a controller), the driver, the plant, the recorder
    and, where asked, the live view.

    sched_priority > 0 runs the plant and the controller, whom the lock-step cycle waits on in
    turn, at that SCHED_FIFO priority, and the recorder one below (recorder_priority). The
    driver, which answers rarely, keeps the default scheduler. With the default scheduler the
    recorder's DDS threads run at SCHED_IDLE, and the plant and the controller each on a CPU of
    their own (lockstep_cpus)."""
    own = bool(options.controller_node)
    plant_cpus, controller_cpus = lockstep_cpus(options)
    has_controller = own or scenario.controller is not None
    reads_truth = own or (has_controller and scenario.truth_inputs)
    # a controller without the truth cannot check a demand's position horizon (host.py)
    every_step = options.driver_every_step or (has_controller and not reads_truth)
    clocked = {"use_sim_time": options.use_sim_time}
    nodes = [controller_node(scenario, options, controller_cpus)] if has_controller else []
    nodes += [
        NodeSpec(
            "driver",
            "rail_abs_sim",
            "driver",  # its demand goes to the plant, the recorder and the controller, if any
            {
                "scenario": str(scenario_path),
                "expected_subscribers": 2 + has_controller,
                "every_step": every_step,
                **clocked,
            },
        ),
        NodeSpec(
            "plant",
            "rail_abs_sim",
            "plant",
            {
                "scenario": str(scenario_path),
                "mode": options.mode,
                "expect_controller": has_controller,
                "controller_inputs": "" if own else controller_inputs(scenario),
                "controller_reads_truth": reads_truth,
                "expect_recorder": True,
                "stay_after_end": True,
                "sched_priority": options.sched_priority,
            },
            cpus=plant_cpus,
        ),
        # The recorder starts after the nodes that answer, so that each writer tends to match
        # it after them: Fast DDS sends a sample to its readers one after the other, and a send
        # that wakes a sleeping process costs tens of us here (bench/bench_graph.py).
        # Nothing depends on it: plant, controller and driver wait for the recorder.
        NodeSpec(
            "recorder",
            "rail_abs_sim",
            "recorder",
            {
                "bag": str(bag),
                "lockstep": options.mode == "lockstep" and has_controller,
                "nice": 10,
                "idle_dds_threads": options.sched_priority == 0,
                "sched_priority": recorder_priority(options.sched_priority),
                **clocked,
            },
        ),
    ]
    if options.live_view_port is not None:  # last: each writer matches it after the rest
        view = {"host": LIVE_VIEW_HOST, "port": options.live_view_port, **clocked}
        nodes.append(NodeSpec("live_view", "rail_abs_sim", "live_view", view, critical=False))
    return tuple(nodes)


def lockstep_cpus(options: GraphOptions) -> tuple[str, str]:
    """The CPUs of the plant and of the controller (as NodeSpec.cpus): the first two this
    process may run on, one each, where options.pin_cpus asks for it, there are two, and the
    scheduler is the default one; any CPU otherwise.

    The lock-step cycle waits on the two in turn, while every message of a step also reaches
    the recorder. On a CPU of its own, each node is woken on it, not moved to wherever the
    recorder just ran (docs/benchmarks.md). Runs side by side share the two CPUs. Not at
    SCHED_FIFO: there a thread of a node that spins (a DDS thread did, while its node stopped
    after its peers) would hold the node's one CPU against every other thread of it, the one
    that ends the process included."""
    cpus = sorted(os.sched_getaffinity(0))
    if not options.pin_cpus or options.sched_priority or len(cpus) < 2:
        return "", ""
    return str(cpus[0]), str(cpus[1])


def controller_node(scenario: Scenario, options: GraphOptions, cpus: str = "") -> NodeSpec:
    """The controller host with the scenario's plugin, or the node of one's own that
    options.controller_node runs, on cpus. Not critical: the plant's supervision covers its
    death, and the run goes on on the driver's demand."""
    if options.controller_node:
        return NodeSpec(
            "controller", "", "", critical=False, command=options.controller_node, cpus=cpus
        )
    parameters = {
        **controller_parameters(scenario),
        "expected_subscribers": 2,  # plant, recorder
        "sched_priority": options.sched_priority,
        "use_sim_time": options.use_sim_time,
    }
    return NodeSpec(
        "controller", "rail_abs_controller", "controller_host", parameters, False, cpus=cpus
    )


def recorder_priority(sched_priority: int) -> int:
    """The recorder's SCHED_FIFO priority beside plant and controller at sched_priority: one
    below, so that it never delays them, yet still at FIFO. Left at the default scheduler, it
    was starved behind them, fell steps behind, and lost the samples in flight when a node died
    (a SIGKILLed controller, a SIGTERM to the runner)."""
    return max(sched_priority - 1, 1) if sched_priority else 0


def controller_parameters(scenario: Scenario) -> dict[str, Any]:
    """Controller host parameters from the scenario's controller section."""
    assert scenario.controller is not None
    params: dict[str, Any] = {"plugin": scenario.controller}
    params.update(plugin_parameters(scenario.controller_params))
    params["wheel_radius"] = float(scenario.params.r0)
    params["truth_inputs"] = scenario.truth_inputs
    failure = scenario.controller_failure_time
    params["fails_at"] = -1.0 if failure is None else float(failure)
    return params


def plugin_parameters(values: Mapping[str, float]) -> dict[str, float]:
    """A plugin's parameters as the host declares them, under PARAMS_PREFIX."""
    return {PARAMS_PREFIX + key: float(value) for key, value in values.items()}


def controller_inputs(scenario: Scenario) -> str:
    """The optional inputs the scenario's controller reads, as the plant's parameter wants them
    (the sensors always, without the truth: the host answers each sample)."""
    if scenario.controller is None:
        return ""
    inputs = set(plugin_loader.load(scenario.controller).INPUTS)
    return ",".join(sorted(inputs if scenario.truth_inputs else inputs | {"sensors"}))
