"""The driver publishes its demand where it changes, with horizons; the graph gives the same run
as with a driver that answers every state, and as the in-process run.

The scenario steps the demand by time and by position, so both horizons are crossed mid-stop.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from rail_abs_sim.analysis.metrics import demand_in_force
from rail_abs_sim.bag import read_bag
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.model.simulate import run as run_in_process
from support.graph_run import GRAPH_DT, SCENARIOS, explain, run_graph

pytestmark = [pytest.mark.graph, pytest.mark.slow]

STEPS = [  # service braking, emergency from 30 m on (at about 2 s), eased to 0.8 at 4 s
    {"time": 0.0, "demand": 0.6},
    {"position": 30.0, "demand": 1.0, "emergency": True},
    {"time": 4.0, "demand": 0.8},
]


@pytest.fixture(scope="module")
def stepped(tmp_path_factory) -> Path:
    data = yaml.safe_load((SCENARIOS / "paper.yaml").read_text())
    data["name"] = "stepped_demand"
    data["initial"]["speed"] = 60.0 / 3.6  # a shorter stop than the paper's
    data["driver"]["steps"] = STEPS
    path = tmp_path_factory.mktemp("stepped") / "stepped.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def runs(stepped, tmp_path_factory):
    """The stepped scenario through the graph, with the driver on change and on every step."""
    bags = {}
    for label, extra in (("on_change", ()), ("every_step", ("--driver-every-step",))):
        out = tmp_path_factory.mktemp(label) / "run"
        result = run_graph(str(stepped), out, "--dt", str(GRAPH_DT), *extra)
        assert result.returncode == 0, result.stderr + result.stdout + explain(out)
        bags[label] = read_bag(out / "bag")
        bags[f"{label} driver log"] = (out / "logs" / "driver.log").read_text()
    return bags


def test_each_state_has_the_profiles_demand_in_force(stepped, runs):
    scenario = load_scenario(stepped)
    bag = runs["on_change"]
    truth, demand = bag["/rail/truth/state"], bag["/rail/brake/demand"]
    t = truth["header.stamp"]
    index = demand_in_force(demand, t)
    assert np.all(index >= 0), "a state before the first demand"
    expected = [scenario.demand_at(tk, sk)[2] for tk, sk in zip(t, truth["s"], strict=True)]
    np.testing.assert_array_equal(demand["pressure"][index], expected)
    until_t, until_s = demand["valid_until_time"][index], demand["valid_until_distance"][index]
    covered = (demand["header.stamp"][index] == t) | ((t < until_t) & (truth["s"] < until_s))
    assert covered.all(), "a state that its demand in force does not cover"


def test_the_driver_publishes_only_where_the_demand_changes(runs):
    on_change, every = runs["on_change"], runs["every_step"]
    pressures = on_change["/rail/brake/demand"]["pressure"]
    assert len(pressures) == len(STEPS), pressures  # 0.6 at 0 s, emergency at 30 m, 0.8 at 4 s
    assert len(every["/rail/brake/demand"]) == len(every["/rail/truth/state"])


def test_the_driver_leaves_the_truth_topic_after_its_final_demand(runs):
    """The last demand holds for good, so the driver stops taking states (the three demands
    above show that it answered until then)."""
    assert "final demand sent: no longer reading the truth state" in runs["on_change driver log"]
    assert "no longer reading" not in runs["every_step driver log"]


@pytest.mark.parametrize(
    "topic", ["/rail/truth/state", "/rail/brake/command", "/rail/brake/status", "/rail/abs/status"]
)
def test_the_drivers_publishing_changes_nothing_else(runs, topic):
    on_change, every = runs["on_change"][topic], runs["every_step"][topic]
    assert len(on_change) == len(every)
    for name, column in on_change.fields.items():
        other = every[name]
        if isinstance(column, np.ndarray) and column.dtype != object:
            np.testing.assert_array_equal(column, other, err_msg=f"{topic} {name}")
        else:
            assert list(column) == list(other), f"{topic} {name}"


def test_stepped_run_matches_the_in_process_run(stepped, runs):
    scenario = load_scenario(stepped).replace(dt=GRAPH_DT)
    reference = run_in_process(scenario)
    truth = runs["on_change"]["/rail/truth/state"]
    assert truth["s"][-1] == pytest.approx(reference.s[-1], rel=1e-3)
    assert len(truth) == len(reference.t)
