"""Programme files are validated whole, every case's scenario built, before any run;
a bad one is refused with the field named (exit 2, no traceback)."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from rail_abs_sim.sweep.engine import case_keys
from rail_abs_sim.wsp_test import (
    ControllerUnderTest,
    ProgrammeError,
    battery_spec,
    default_programme,
    load_programme,
)
from rail_abs_sim.wsp_test.battery import REFERENCE_JOB
from rail_abs_sim.wsp_test.programme import PEAK

SHIPPED = default_programme()


def _shipped() -> dict:
    return yaml.safe_load(SHIPPED.read_text())


def _write(folder: Path, document: dict) -> Path:
    (folder / "coach_wsp_base.yaml").write_text(
        (SHIPPED.parent / "coach_wsp_base.yaml").read_text()
    )
    path = folder / "programme.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def test_the_shipped_programme_covers_the_issue_list():
    programme = load_programme(SHIPPED)
    names = [case.name for case in programme.cases]
    for kind in ("dry_", "low_emergency", "very_low", "high_to_low", "low_to_high",
                 "intermittent", "sensor_", "_service_"):  # fmt: skip
        assert any(kind in name for name in names), kind
    speeds = {case.document["initial"]["speed"] for case in programme.cases}
    assert max(speeds) == pytest.approx(200 / 3.6, rel=1e-5)  # the coach's maximum
    for case in programme.cases:
        assert case.document["controller"] is None  # the tested one and the oracle replace it
        assert {c.metric for c in case.criteria} >= {"stopping_distance_extension"}
        assert all(c.source for c in case.criteria)


def test_a_case_criterion_replaces_the_shared_one_and_null_drops_it(tmp_path):
    doc = _shipped()
    doc["cases"] = [
        {"name": "a", "set": {}, "criteria": {"wheel_lock_time_max": {"max": 3.0, "source": "x"},
                                              "max_y_q": None}},
    ]  # fmt: skip
    (case,) = load_programme(_write(tmp_path, doc)).cases
    limits = {c.metric: c.limit for c in case.criteria}
    assert limits["wheel_lock_time_max"] == 3.0 and "max_y_q" not in limits
    assert limits["stopping_distance_extension"] == 25.0  # the shared one


def test_the_reference_is_the_peak_alone_unless_the_programme_names_strategies(tmp_path):
    shipped = load_programme(SHIPPED).strategies
    assert [(s.name, dict(s.params)) for s in shipped] == [
        ("peak", {}),
        ("conditioning", {"condition_axles": 2, "condition_slip": 0.3}),
        ("sliding", {"condition_axles": 4, "condition_slip": 0.15}),
        ("demand", {"act": 0}),
    ]
    doc = _shipped()
    del doc["reference"]
    assert load_programme(_write(tmp_path, doc)).strategies == (PEAK,)


def _with(path: str, value) -> dict:
    doc = _shipped()
    here = doc
    keys = path.split("/")
    for key in keys[:-1]:
        here = here[int(key)] if isinstance(here, list) else here[key]
    here[keys[-1]] = value
    return copy.deepcopy(doc)


@pytest.mark.parametrize(
    ("doc", "field"),
    [
        (_with("cases/0/set", {"initial.sped": 10.0}), "cases[0].set"),
        (_with("cases/1/set", {"initial.speed": -5.0}), "cases[1].set"),
        (_with("cases/0/set", {"driver.steps.5.demand": 1.0}),
         "cases[0].set.driver.steps.5.demand"),
        (_with("criteria/stopping_distance", {"below": 3.0, "source": "x"}),
         "criteria.stopping_distance.below"),
        (_with("criteria/no_such_metric", {"max": 1.0, "source": "x"}), "criteria.no_such_metric"),
        (_with("criteria/max_y_q", {"max": 0.8}), "criteria.max_y_q.source"),
        (_with("criteria/max_y_q", {"max": 0.8, "min": 0.1, "source": "x"}), "criteria.max_y_q"),
        (_with("cases/2/criteria", {"max_y_q": {"max": "high", "source": "x"}}),
         "cases[2].criteria.max_y_q.max"),
        (_with("cases/0/name", "two words"), "cases[0].name"),
        (_with("cases/1/name", "dry_emergency_200"), "cases"),  # twice
        (_with("cases", []), "cases"),
        (_with("base", "missing.yaml"), "base"),
        (_with("colour", "red"), "colour"),
        (_with("reference/strategies", []), "reference.strategies"),
        (_with("reference/strategies/1/params", {"condition_axles": 5}),
         "reference.strategies[1].params"),  # the coach has 4
        (_with("reference/strategies/1/params", {"condition_axles": 1.5}),
         "reference.strategies[1].params"),
        (_with("reference/strategies/1/params", {"condition_slip": 1.2}),
         "reference.strategies[1].params"),
        (_with("reference/strategies/0/params", {"speed": 1.0}), "reference.strategies[0].params"),
        (_with("reference/strategies/1/name", "peak"), "reference.strategies"),  # twice
        (_with("reference/strategies/0/name", "a b"), "reference.strategies[0].name"),
        (_with("reference/strategies/0/colour", 1), "reference.strategies[0].colour"),
        (_with("reference/colour", 1), "reference.colour"),
    ],
)  # fmt: skip
def test_a_bad_programme_names_its_field(tmp_path, doc, field):
    with pytest.raises(ProgrammeError) as err:
        load_programme(_write(tmp_path, doc))
    assert err.value.field == field


def _wsp_test(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rail_abs_sim.wsp_test.cli", *args],
        capture_output=True, text=True, check=False, timeout=120,
    )  # fmt: skip


def test_the_command_refuses_a_bad_programme_with_exit_2_and_no_traceback(tmp_path):
    path = _write(tmp_path, _with("cases/1/set", {"initial.speed": -5.0}))
    done = _wsp_test("--controller", "rule_based", "--programme", str(path), "--out",
                     str(tmp_path / "out"))  # fmt: skip
    assert done.returncode == 2
    assert "cases[1].set" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()  # nothing ran


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (("--controller", "no_such"), "--controller"),
        (("--controller", "bang_bang", "--truth-inputs", "false"), "--controller"),
        (("--controller", "rule_based", "--params", "threshold=high"), "--params"),
        (("--controller", "rule_based", "--params", "no_such_param=1"), "--controller"),
    ],
)
def test_the_command_refuses_a_bad_controller_before_any_run(tmp_path, args, named):
    done = _wsp_test(*args, "--out", str(tmp_path / "out"))
    assert done.returncode == 2, done.stderr
    assert named in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()


def test_the_oracle_is_refused_outside_the_in_process_plant(tmp_path):
    """Its peaks are held by an in-process plant: run_scenario refuses it before any start."""
    from support.ros_env import REPO  # noqa: PLC0415

    scenario = REPO / "ros2_ws" / "src" / "rail_abs_sim" / "scenarios" / "coach_emergency_160.yaml"
    done = subprocess.run(
        [sys.executable, "-m", "rail_abs_sim.runner", str(scenario), "--controller", "oracle",
         "--out", str(tmp_path / "run")],
        capture_output=True, text=True, check=False, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2
    assert "in process only" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "run").exists()


def test_a_strategy_that_acts_nowhere_on_a_case_shares_the_peak_run():
    """Conditioning acts on cleaned zones only: on a dry case its run is the scenario of the
    peak's (one key, run once); on a case with a cleaned zone it is a run of its own."""
    programme = load_programme(SHIPPED)
    spec = battery_spec(programme, ControllerUnderTest("none", {}))
    runs = ((c.factors["programme_case"], c.factors["role"]) for c in spec.cases)
    key = dict(zip(runs, case_keys(spec, REFERENCE_JOB), strict=True))
    dry, cleaned = "dry_emergency_200", "low_emergency_80"
    assert key[dry, "oracle:conditioning"] == key[dry, "oracle:peak"]
    assert key[cleaned, "oracle:conditioning"] != key[cleaned, "oracle:peak"]
