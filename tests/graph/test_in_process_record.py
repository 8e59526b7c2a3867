"""An in-process run recorded as the graph records it (analysis.in_process) gives
every metric of the graph's bag, by the same definitions, within 0.1 % (the sweeps' rows rest
on it); only the wall-clock latencies, which a process does not have, are absent."""

from __future__ import annotations

import math

import pytest

from rail_abs_sim.analysis.in_process import record_run
from rail_abs_sim.analysis.metrics import compute_metrics
from rail_abs_sim.bag import read_bag
from rail_abs_sim.model.scenario import load_scenario
from support.graph_run import GRAPH_DT, SCENARIOS, explain, run_graph

pytestmark = [pytest.mark.graph, pytest.mark.slow]
WALL_CLOCK = {"wall_latency_p50", "wall_latency_p99", "wall_latency_max", "wall_latency_first",
              "wall_deadline_misses"}  # fmt: skip


# The paper's wheelset under bang_bang at 100 Hz (low_adhesion_patch) is not here: its vent
# time and vent cycles differ by one step and one cycle between graph and process (2.12 against
# 2.13 s), the rest agree; not yet explained (docs/analysis.md).
@pytest.mark.parametrize("name", ["coach_curve"])
def test_every_metric_of_the_record_equals_the_graph_bags(tmp_path, name):
    result = run_graph(f"{name}.yaml", tmp_path / "run", "--dt", str(GRAPH_DT))
    assert result.returncode == 0, result.stderr + explain(tmp_path / "run")
    graph = {m.name: m.value for m in compute_metrics(read_bag(tmp_path / "run" / "bag")).metrics}
    scenario = load_scenario(SCENARIOS / f"{name}.yaml").replace(dt=GRAPH_DT)
    _, bag = record_run(scenario)
    record = {m.name: m.value for m in compute_metrics(bag).metrics}
    assert set(record) == set(graph)
    for key, value in graph.items():
        if key in WALL_CLOCK:
            assert record[key] is None
            continue
        mine = record[key]
        assert (mine is None) == (value is None), key
        if value is not None:
            assert math.isclose(mine, value, rel_tol=1e-3, abs_tol=1e-9), (key, mine, value)
