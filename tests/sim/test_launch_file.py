"""launch/graph.launch.py launches the nodes that run_scenario starts: the same nodes, in the
same order, with the same parameters, from the one description (rail_abs_sim.graph_description).

This machine has no `launch` or `launch_ros` package (ROS 2 comes as wheels, without them), so
the launch file runs here against stand-ins of the four names it uses, which record what it asks
for; the comparison is with the parameter files the runner writes for its node processes.
"""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path
from typing import Any

import pytest
import yaml

from rail_abs_sim.graph_description import GraphOptions
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.runner import node_processes
from support.graph_run import SCENARIOS
from support.ros_env import REPO

LAUNCH_FILE = REPO / "ros2_ws" / "src" / "rail_abs_sim" / "launch" / "graph.launch.py"


class Recorded:
    """A stand-in of a launch action: it keeps its arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


class LaunchConfiguration:
    values: dict[str, str] = {}  # noqa: RUF012 - set per test

    def __init__(self, name: str) -> None:
        self.name = name

    def perform(self, _context: object) -> str:
        return self.values.get(self.name, "")


@pytest.fixture
def launch_module(monkeypatch):
    """The launch file, imported with stand-ins for launch and launch_ros."""
    stand_ins = {
        "launch": {"LaunchDescription": Recorded},
        "launch.actions": {"DeclareLaunchArgument": Recorded, "OpaqueFunction": Recorded},
        "launch.substitutions": {"LaunchConfiguration": LaunchConfiguration},
        "launch_ros": {},
        "launch_ros.actions": {"Node": Recorded},
    }
    for name, attributes in stand_ins.items():
        module = types.ModuleType(name)
        for attribute, value in attributes.items():
            setattr(module, attribute, value)
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location("graph_launch", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def launched(launch_module, values: dict[str, str]) -> list[tuple]:
    """(package, executable, name, parameters, prefix) of each node the launch file launches."""
    LaunchConfiguration.values = values
    description = launch_module.generate_launch_description()
    (actions,) = description.args
    declared = {a.args[0] for a in actions if a.kwargs.get("default_value") is not None}
    assert declared == set(values)
    (opaque,) = [a for a in actions if "function" in a.kwargs]
    return [
        (n.kwargs["package"], n.kwargs["executable"], n.kwargs["name"], n.kwargs["parameters"][0],
         n.kwargs["prefix"])
        for n in opaque.kwargs["function"](object())
    ]  # fmt: skip


def started(scenario_path: Path, run_dir: Path, options: GraphOptions) -> list[tuple]:
    """(package, executable, name, parameters, prefix) of each node run_scenario starts, from
    the parameter files it writes for them and its command line (prefix: its CPUs, or None)."""
    scenario = load_scenario(scenario_path)
    nodes = node_processes(scenario, scenario_path, run_dir, options)
    rows = []
    for node in nodes:
        params_file = Path(node.argv[node.argv.index("--params-file") + 1])
        ((name, section),) = yaml.safe_load(params_file.read_text()).items()
        package, executable = Path(node.argv[-4]).parts[-2:]
        cpus = node.argv[node.argv.index("--cpu-list") + 1] if "--cpu-list" in node.argv else None
        prefix = None if cpus is None else f"taskset --cpu-list {cpus}"
        rows.append((package, executable, name, section["ros__parameters"], prefix))
    return rows


@pytest.mark.parametrize(
    ("scenario", "options"),
    [
        pytest.param("paper.yaml", GraphOptions(), id="paper, lock-step"),
        pytest.param("abs_off.yaml", GraphOptions(mode="realtime"), id="no controller"),
        pytest.param(
            "paper.yaml",
            GraphOptions(live_view_port=8766, use_sim_time=True),
            id="with the live view, on sim time",
        ),
        pytest.param("paper.yaml", GraphOptions(pin_cpus=False), id="on any CPU"),
    ],
)
def test_the_launch_file_launches_what_the_runner_starts(
    launch_module, tmp_path, scenario, options
):
    path = SCENARIOS / scenario
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    values = {
        "scenario": str(path),
        "bag": str(run_dir / "bag"),
        "mode": options.mode,
        "live_view_port": "" if options.live_view_port is None else str(options.live_view_port),
        "use_sim_time": str(options.use_sim_time).lower(),
        "pin_cpus": str(options.pin_cpus).lower(),
    }
    want = started(path, run_dir, options)
    got = launched(launch_module, values)
    assert [row[:3] for row in got] == [row[:3] for row in want]
    assert got == want
