"""A scorecard's figures for one case equal `report` on that case's bag through the
ROS node graph, within 0.1 %."""

from __future__ import annotations

import json
import math
import subprocess

import pytest
import yaml

from rail_abs_sim import wsp_test
from rail_abs_sim.wsp_test import load_programme
from rail_abs_sim.wsp_test.battery import TESTED, battery_spec
from rail_abs_sim.wsp_test.scorecard import COLUMNS
from support.graph_run import run_graph
from support.ros_env import executable

from .test_battery import RULE_BASED, _shipped_subset

pytestmark = [pytest.mark.graph, pytest.mark.slow]
CASE = "low_emergency_80"  # rule_based acts throughout, and its wheels lock at the end


def test_a_scorecard_case_equals_report_on_its_graph_bag(tmp_path):
    programme = load_programme(_shipped_subset(tmp_path, (CASE,)))
    card, _ = wsp_test.run(programme, RULE_BASED, tmp_path / "card", serial=True)
    (case,) = card.cases
    document = next(c.document for c in battery_spec(programme, RULE_BASED).cases
                    if c.factors["role"] == TESTED)  # fmt: skip
    scenario = tmp_path / "case.yaml"
    scenario.write_text(yaml.safe_dump(dict(document), sort_keys=False))
    done = run_graph(str(scenario), tmp_path / "run")
    assert done.returncode == 0, done.stderr[-2000:]
    report = subprocess.run(
        [str(executable("rail_abs_sim", "report")), str(tmp_path / "run" / "bag"), "--out",
         str(tmp_path / "report"), "--no-plots", "--quiet"],
        capture_output=True, text=True, check=False, timeout=300,
    )  # fmt: skip
    assert report.returncode == 0, report.stderr
    metrics = json.loads((tmp_path / "report" / "metrics.json").read_text())["metrics"]
    compared = [metric for metric, *_ in COLUMNS if metric != "stopping_distance_extension"]
    for metric in compared:
        ours, theirs = case.metrics[metric], metrics[metric]["value"]
        assert math.isclose(ours, theirs, rel_tol=1e-3, abs_tol=1e-9), (metric, ours, theirs)
