"""The shipped battery, in process on the embedded Dask cluster, for rule_based
(measured only), bang_bang (with the truth) and WSP off; each scored against the reference, the
shortest stop of the oracle's strategies, whose runs the three batteries share."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest
import yaml

from rail_abs_sim import wsp_test
from rail_abs_sim.sweep.engine import case_keys
from rail_abs_sim.wsp_test import (
    ControllerUnderTest,
    battery_spec,
    default_programme,
    load_programme,
)
from rail_abs_sim.wsp_test.battery import battery_parts

pytestmark = pytest.mark.slow

RULE_BASED = ControllerUnderTest(
    "rule_based", {"reference_decel": 1.8, "cutout_speed": 4.0, "pulse_speed": 3.7}, False
)
CONTROLLERS = {
    "rule_based": RULE_BASED,
    "bang_bang": ControllerUnderTest("bang_bang", {}),
    "none": ControllerUnderTest("none", {}),
}
DEGRADED = ("low_emergency", "low_service", "very_low_emergency")


@pytest.fixture(scope="module")
def cards(tmp_path_factory):
    """Each controller's scorecard of the shipped programme, and its folder; the oracle's runs
    kept in one folder of references for the three."""
    out = {}
    references = tmp_path_factory.mktemp("references")
    for name, controller in CONTROLLERS.items():
        folder = tmp_path_factory.mktemp(name)
        card, files = wsp_test.run(None, controller, folder, workers=2, references=references)
        out[name] = (card, folder, files)
    return out


def _distinct_runs(controller: ControllerUnderTest, tested: bool) -> int:
    spec = battery_spec(load_programme(default_programme()), controller)
    part, job = battery_parts(spec)[1 if tested else 0]
    return len(set(case_keys(part, job)))


def test_every_case_runs_and_is_written_for_each_controller(cards):
    programme = load_programme(default_programme())
    for card, folder, files in cards.values():
        assert [case.name for case in card.cases] == [case.name for case in programme.cases]
        assert all(not case.metrics["error"] for case in card.cases)
        assert {p.name for p in files} == {"scorecard.json", "scorecard.md", "scorecard.html"}
        figures = sorted(p.stem for p in (folder / "figures").glob("*.png"))
        assert figures == sorted(case.name for case in card.cases)
        page = (folder / "scorecard.html").read_text()
        assert page.count("data:image/png;base64,") == len(card.cases)  # self-contained


def test_wsp_off_fails_every_degraded_case_on_lock(cards):
    card = cards["none"][0]
    for case in card.cases:
        if case.name.startswith(DEGRADED):
            failed = {c.metric for c, _, ok in case.verdicts if not ok}
            assert not case.passed and "wheel_lock_time_max" in failed, case.name


def test_no_controller_lengthens_a_stop_on_dry_rail(cards):
    for card, *_ in cards.values():
        for case in card.cases:
            if case.name.startswith("dry_"):
                assert case.passed, (card.controller.name, case.name)
                assert abs(case.metrics["stopping_distance_extension"]) < 0.05


def test_the_reference_beats_every_controller_on_every_case(cards):
    """No controller stops shorter than the reference; on dry rail all stop alike."""
    for card, *_ in cards.values():
        for case in card.cases:
            extension = case.metrics["stopping_distance_extension"]
            assert math.isfinite(extension) and extension >= 0.0, (card.controller.name, case.name)
            assert case.oracle == case.references[case.reference]
            stops = [row["stopping_distance"] for row in case.references.values()]
            assert case.oracle["stopping_distance"] == min(stops)


def test_the_oracle_peak_holds_without_a_lock_and_conditions_by_sliding(cards):
    """On the continuous zones the peak strategy neither locks nor slides past the threshold;
    the conditioning one slides its leading bogie by design; neither vents air."""
    for case in cards["none"][0].cases:
        peak, conditioning = case.references["peak"], case.references["conditioning"]
        assert peak["air_vented"] == conditioning["air_vented"] == 0.0  # caps are not valves
        if case.name.startswith(DEGRADED):
            assert peak["wheel_lock_events"] == 0, case.name
            assert peak["time_above_slip_threshold"] == 0.0, case.name
            assert conditioning["time_above_slip_threshold"] > 1.0, case.name
    chosen = {case.reference for case in cards["none"][0].cases if case.name.startswith(DEGRADED)}
    assert chosen == {"peak", "conditioning", "sliding"}  # on the continuous zones
    everywhere = {case.reference for case in cards["none"][0].cases}
    assert everywhere == {"peak", "conditioning", "sliding", "demand"}  # each shortest somewhere


def test_the_references_are_shared_and_the_same_battery_twice_gives_the_same_scorecard(
    cards, tmp_path
):
    card, folder, _ = cards["rule_based"]
    oracle_runs = _distinct_runs(RULE_BASED, tested=False)
    assert card.computed == _distinct_runs(RULE_BASED, tested=True) + oracle_runs
    # the oracle's runs of cases on the same rail once: the failure's and the stuck sensor's
    # share low_emergency_160's, and a strategy acting nowhere on a case shares the peak's
    strategies = len(load_programme(default_programme()).strategies)
    assert oracle_runs <= strategies * len(card.cases) - 2 * strategies
    for name in ("bang_bang", "none"):  # the references were kept: their own runs alone
        assert cards[name][0].computed == _distinct_runs(CONTROLLERS[name], tested=True)
    again, _ = wsp_test.run(None, RULE_BASED, tmp_path / "again", workers=2)
    assert again.computed == card.computed  # all computed anew, nothing reused
    first = _without_wall_times(json.loads((folder / "scorecard.json").read_text()))
    second = _without_wall_times(json.loads((tmp_path / "again" / "scorecard.json").read_text()))
    assert first == second


def _without_wall_times(data: dict) -> dict:
    for case in data["cases"]:
        for row in (case["metrics"], case["oracle"]):
            row.pop("wall_time")
    return data


def _shipped_subset(folder: Path, names: tuple[str, ...]) -> Path:
    """The shipped programme with only the named cases (the graph tests' programme)."""
    document = yaml.safe_load(default_programme().read_text())
    document["base"] = str(default_programme().parent / document["base"])
    document["cases"] = [copy.deepcopy(c) for c in document["cases"] if c["name"] in names]
    assert [c["name"] for c in document["cases"]] == list(names)
    path = folder / "programme.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def test_compare_puts_the_scorecards_side_by_side(cards, tmp_path):
    """compare puts the three side by side from their JSON alone."""
    from rail_abs_sim.wsp_test.cli import main  # noqa: PLC0415

    folders = [str(cards[name][1]) for name in CONTROLLERS]
    assert main(["--compare", *folders, "--out", str(tmp_path)]) == 0
    table = (tmp_path / "compare.md").read_text()
    for name in CONTROLLERS:
        assert f"**{name}**" in table
    low = next(line for line in table.splitlines() if line.startswith("| low_emergency_160 |"))
    assert low.count("FAIL") >= 1  # WSP off's lock, at least


def test_compare_refuses_what_is_no_scorecard_and_mixed_programmes_unless_allowed(
    cards, tmp_path, capsys
):
    """A JSON that is not a scorecard, and scorecards of two programmes (the shipped one and a
    one-case programme of its own, run for real), are bad input; --allow-mixed marks them."""
    from rail_abs_sim.wsp_test.cli import main  # noqa: PLC0415

    shipped = str(cards["none"][1])
    for text in ('{"cases": 1}', "[1, 2]"):
        (tmp_path / "not_a_card").mkdir(exist_ok=True)
        (tmp_path / "not_a_card" / "scorecard.json").write_text(text)
        assert main(["--compare", shipped, str(tmp_path / "not_a_card")]) == 2
        assert "is not a scorecard (" in capsys.readouterr().err
    programme = _shipped_subset(tmp_path, ("dry_emergency_120",))
    other = tmp_path / "other"
    wsp_test.run(load_programme(programme), CONTROLLERS["none"], other, workers=2)
    assert main(["--compare", shipped, str(other)]) == 2
    err = capsys.readouterr().err
    assert "scorecards of different programmes" in err and "--allow-mixed" in err
    assert main(["--compare", shipped, str(other), "--allow-mixed", "--out", str(tmp_path)]) == 0
    table = (tmp_path / "compare.md").read_text()
    assert "**Mixed programmes**" in table and table.count(", programme ") == 2
