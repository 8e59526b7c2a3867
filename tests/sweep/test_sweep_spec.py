"""Sweep files are validated whole before any case runs; each case is a plain
scenario; the serial engine's table, resume and failing cases."""

from __future__ import annotations

import copy
import subprocess
import sys

import numpy as np
import pytest
import yaml

from rail_abs_sim import sweep
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.sweep import SweepError, load_sweep

from .conftest import SMALL, write_sweep


def test_the_matrix_is_every_combination_and_each_case_a_scenario(small_sweep, tmp_path):
    spec = load_sweep(small_sweep)
    assert len(spec.cases) == 12
    assert spec.factors["initial.speed"] == (10.0, 15.0, 20.0)
    case = spec.cases[7]
    assert (case.controller, case.factors["adhesion.condition"]) == ("none", "low")
    written = tmp_path / "case.yaml"
    written.write_text(yaml.safe_dump(dict(case.document)))
    scenario = load_scenario(written)  # runnable alone, with run_scenario too
    assert scenario.controller is None and scenario.v0 == 15.0 and scenario.dt == 0.01


def test_a_random_design_is_seeded(tmp_path):
    doc = {**SMALL, "design": {"random": 4, "seed": 3}}
    first = load_sweep(write_sweep(tmp_path, doc))
    again = load_sweep(write_sweep(tmp_path, doc, "again.yaml"))
    assert len(first.cases) == 2 * 4
    assert [c.factors for c in first.cases] == [c.factors for c in again.cases]


def _with(path: str, value) -> dict:
    doc = copy.deepcopy(SMALL)
    here = doc
    keys = path.split("/")
    for key in keys[:-1]:
        here = here[key]
    here[keys[-1]] = value
    return doc


@pytest.mark.parametrize(
    ("doc", "field"),
    [
        (_with("factors/initial.sped", [10.0]), "factors.initial.sped"),  # unknown path
        (_with("factors/initial.speed", [10.0, -5.0]), "factors.initial.speed"),  # out of range
        (_with("factors/adhesion.condition", []), "factors.adhesion.condition"),  # empty
        (_with("controllers", ["bang_bang", "no_such"]), "controllers[1].name"),
        (
            _with("factors/controller.params.threshold", [2.0]),
            "factors.controller.params.threshold",
        ),
        # the controllers axis set twice would run rule_based under the labels bang_bang and
        # none
        (_with("factors/controller.name", ["rule_based"]), "factors.controller.name"),
        (_with("factors/controller", [{"name": "rule_based"}]), "factors.controller"),
        (_with("design", {"random": 99}), "design.random"),
        (_with("base", "missing.yaml"), "base"),
        (_with("seeds", [-1]), "seeds"),
        ({**SMALL, "colour": "red"}, "colour"),
    ],
)
def test_a_bad_sweep_names_its_field(tmp_path, doc, field):
    with pytest.raises(SweepError) as err:
        load_sweep(write_sweep(tmp_path, doc))
    assert err.value.field == field


def test_the_command_refuses_a_bad_sweep_with_exit_2_and_no_traceback(tmp_path):
    path = write_sweep(tmp_path, _with("factors/initial.speed", [10.0, -5.0]))
    done = subprocess.run(
        [sys.executable, "-m", "rail_abs_sim.sweep.cli", str(path), "--out", str(tmp_path / "o")],
        capture_output=True, text=True, check=False, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2
    assert "factors.initial.speed" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "o").exists()  # nothing ran


def test_serial_sweep_table_resume_and_a_failing_case(tmp_path, small_sweep):
    out = tmp_path / "out"
    first = sweep.run_spec(small_sweep, out, serial=True)
    assert first.computed == 12 and first.failed == 0
    frame = first.frame
    assert list(frame["case"]) == list(range(12))
    assert {"stopping_distance", "wheel_lock_time_total", "end_reason", "wall_time"} <= set(frame)
    for name in ("results.parquet", "results.csv", "summary.md", "heatmap_stopping_distance.png"):
        assert (out / name).exists(), name
    stored = sweep.run_spec(small_sweep, out, serial=True)
    assert stored.computed == 0  # every case was stored under its hash
    columns = [c for c in frame.columns if c != "wall_time"]
    assert stored.frame[columns].equals(frame[columns])
    import pandas as pd  # noqa: PLC0415

    parquet = pd.read_parquet(out / "results.parquet")
    assert np.array_equal(parquet["stopping_distance"], frame["stopping_distance"])
    off = frame[(frame["controller"] == "none") & (frame["adhesion.condition"] == "low")]
    on = frame[(frame["controller"] == "bang_bang") & (frame["adhesion.condition"] == "low")]
    assert (on["stopping_distance"].to_numpy() < off["stopping_distance"].to_numpy()).all()


def test_a_failing_case_is_a_row_with_its_error(tmp_path):
    doc = {**SMALL, "controllers": ["bang_bang", "support.hostile:Raises"]}
    result = sweep.run_spec(write_sweep(tmp_path, doc), tmp_path / "out", serial=True)
    frame = result.frame
    failing = frame[frame["controller"] == "support.hostile:Raises"]
    assert result.failed == len(failing) == 6
    assert failing["error"].str.contains("ZeroDivisionError").all()
    assert (failing["end_reason"] == "error").all()
    assert not frame[frame["controller"] == "bang_bang"]["error"].astype(bool).any()
    assert "Failed cases" in (tmp_path / "out" / "summary.md").read_text()


def test_cases_of_the_same_scenario_run_once_and_each_gets_its_row(tmp_path):
    doc = {**SMALL, "factors": {"control.dt": [0.01], "initial.speed": [12.0, 12.0, 14.0]},
           "controllers": ["none"]}  # fmt: skip
    result = sweep.run_spec(write_sweep(tmp_path, doc), tmp_path / "out", serial=True)
    assert list(result.frame["case"]) == [0, 1, 2] and result.computed == 2
    first, again, other = (result.frame.iloc[i] for i in range(3))
    assert first["stopping_distance"] == again["stopping_distance"] != other["stopping_distance"]
