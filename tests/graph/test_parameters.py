"""Controller parameters: `run_scenario --param KEY=VALUE` sets a plugin parameter,
checked before anything starts, and a parameter set at run time (`ros2 param set`) is refused,
since every node reads its parameters once, at start (rail_abs_controller.ros.READ_ONLY)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest
import yaml

from rail_abs_sim.runner import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OK
from support.graph_run import (
    DOMAIN_LINE,
    GRAPH_DT,
    MID_RUN_DT,
    SCENARIOS,
    domain_of,
    explain,
    run_graph,
    start_graph,
    wait_for_sim_time,
)
from support.ros_env import isolated_env

pytestmark = [pytest.mark.graph, pytest.mark.slow]

# set one parameter of a node through its set_parameters service, then read it back
SET_PARAMETER = """
import json, sys
import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
node_name, name, value = sys.argv[1], sys.argv[2], float(sys.argv[3])
rclpy.init()
node = rclpy.create_node("param_setter")
def call(kind, srv, request):
    client = node.create_client(kind, f"/{node_name}/{srv}")
    assert client.wait_for_service(timeout_sec=20.0), srv
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=20.0)
    return future.result()
value_msg = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
result = call(SetParameters, "set_parameters",
              SetParameters.Request(parameters=[Parameter(name=name, value=value_msg)]))
after = call(GetParameters, "get_parameters", GetParameters.Request(names=[name]))
print(json.dumps({"successful": result.results[0].successful, "reason": result.results[0].reason,
                  "after": after.values[0].double_value}), flush=True)
"""


@pytest.mark.parametrize(
    ("param", "says"),
    [
        ("nope=1", "unknown parameter(s) ['nope']"),
        ("threshold=abc", "expected KEY=VALUE with a finite number"),
        ("threshold=nan", "expected KEY=VALUE with a finite number"),
        ("threshold", "expected KEY=VALUE with a finite number"),
        ("threshold=5", "parameter threshold = 5.0 is outside [0.0, 1.0]"),
    ],
)
def test_a_bad_param_is_refused_before_anything_starts(param, says, tmp_path):
    result = run_graph("paper.yaml", tmp_path / "run", "--param", param, timeout=60)
    assert result.returncode == EXIT_BAD_INPUT, result.stderr
    assert says in result.stderr
    assert "Traceback" not in result.stderr
    assert not DOMAIN_LINE.search(result.stderr), "a domain was claimed"
    assert not (tmp_path / "run").exists()


def test_param_sets_the_plugin_parameter_the_host_uses(tmp_path):
    out = tmp_path / "run"
    result = run_graph(
        "paper.yaml", out, "--dt", str(GRAPH_DT), "--param", "threshold=0.25",
        "--param", "hysteresis=0.03",
    )  # fmt: skip
    assert result.returncode == EXIT_OK, result.stderr + explain(out)
    written = yaml.safe_load((out / "scenario.yaml").read_text())["controller"]
    paper = yaml.safe_load((SCENARIOS / "paper.yaml").read_text())["controller"]
    assert written == {
        "name": paper["name"],
        "params": {**paper.get("params", {}), "threshold": 0.25, "hysteresis": 0.03},
        "truth_inputs": True,
    }
    log = (out / "logs" / "controller.log").read_text()
    assert "'threshold': 0.25" in log and "'hysteresis': 0.03" in log, log


@pytest.mark.parametrize(
    ("node", "name", "value"),
    [("controller_host", "params.threshold", 0.3), ("plant", "dt", 0.002)],
)
def test_a_parameter_set_at_run_time_is_refused_and_keeps_its_value(node, name, value, tmp_path):
    out = tmp_path / "run"
    run = start_graph("paper.yaml", out, "--dt", str(MID_RUN_DT))
    try:
        wait_for_sim_time(out, 0.5)
        env = isolated_env(domain_of(run))
        setter = subprocess.run(
            [sys.executable, "-c", SET_PARAMETER, node, name, str(value)],
            env=env, capture_output=True, text=True, timeout=90, check=False,
        )  # fmt: skip
    finally:
        run.send_signal(signal.SIGINT)
        _, stderr = run.communicate(timeout=120)
    assert setter.returncode == 0, setter.stderr
    answer = json.loads(setter.stdout)
    assert answer["successful"] is False
    assert "read-only" in answer["reason"], answer
    assert answer["after"] != value
    assert run.returncode in (EXIT_OK, EXIT_INTERRUPTED), stderr
