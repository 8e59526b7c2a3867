"""Launch the graph of one scenario in a ROS 2 install, as run_scenario starts it: the same
nodes, in the same order, with the same parameters (rail_abs_sim.graph_description).

    ros2 launch rail_abs_sim graph.launch.py scenario:=/abs/path/scenario.yaml bag:=/abs/path/bag
        [mode:=lockstep|realtime] [live_view_port:=8765] [use_sim_time:=true] [pin_cpus:=false]

What run_scenario adds around the graph is not here: the checks of every input before start,
a ROS domain of its own (set ROS_DOMAIN_ID yourself), the nodes released together, the stop in
order and the report (`report BAG`). This file is installed to share/rail_abs_sim/launch; the
test suite compares its nodes with the runner's (tests/sim/test_launch_file.py), since this
machine has no `launch` package to run it.
"""

from __future__ import annotations

from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from rail_abs_sim.graph_description import GraphOptions, run_nodes
from rail_abs_sim.model.scenario import load_scenario

ARGUMENTS = {
    "scenario": ("", "scenario YAML file (absolute path)"),
    "bag": ("", "bag folder to record into (absolute path; must not exist)"),
    "mode": ("lockstep", "lockstep or realtime"),
    "live_view_port": ("", "serve every topic to Foxglove on this port (empty: no live view)"),
    "use_sim_time": ("false", "every node but the plant follows /clock (true or false)"),
    "pin_cpus": ("true", "the plant and the controller each on a CPU of their own (true or false)"),
}


def nodes(context: object) -> list[Node]:
    """The graph's nodes, from the launch arguments."""
    value = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    scenario_path = Path(value["scenario"])
    port = int(value["live_view_port"]) if value["live_view_port"] else None
    sim_time = value["use_sim_time"].lower() == "true"
    pin = value["pin_cpus"].lower() == "true"
    options = GraphOptions(
        mode=value["mode"], live_view_port=port, use_sim_time=sim_time, pin_cpus=pin
    )
    specs = run_nodes(load_scenario(scenario_path), scenario_path, Path(value["bag"]), options)
    return [
        Node(
            package=spec.package,
            executable=spec.executable,
            name=spec.executable,
            parameters=[dict(spec.parameters)],
            prefix=f"taskset --cpu-list {spec.cpus}" if spec.cpus else None,
            output="screen",
        )
        for spec in specs
    ]


def generate_launch_description() -> LaunchDescription:
    declared = [
        DeclareLaunchArgument(name, default_value=default, description=text)
        for name, (default, text) in ARGUMENTS.items()
    ]
    return LaunchDescription([*declared, OpaqueFunction(function=nodes)])
