"""The WSP test programme: a battery of braking tests, each case scored against its criteria and
against its reference, the shortest stop of the oracle (a perfect WSP) over its strategies
(docs/wsp_test.md).

    from rail_abs_sim import wsp_test
    card, files = wsp_test.run(
        "programmes/coach_en15595_style.yaml",
        wsp_test.ControllerUnderTest("rule_based", {}, truth_inputs=False),
        out="runs/wsp_rule_based",
    )
    print(card.passed, "of", len(card.cases))
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rail_abs_sim.wsp_test.battery import (
    CaseScore,
    ControllerUnderTest,
    Scorecard,
    battery_spec,
    run_battery,
)
from rail_abs_sim.wsp_test.programme import (
    Criterion,
    Programme,
    ProgrammeCase,
    ProgrammeError,
    Strategy,
    default_programme,
    load_programme,
)
from rail_abs_sim.wsp_test.scorecard import scorecard_dict, write_scorecard

__all__ = [
    "CaseScore",
    "ControllerUnderTest",
    "Criterion",
    "Programme",
    "ProgrammeCase",
    "ProgrammeError",
    "Scorecard",
    "Strategy",
    "battery_spec",
    "default_programme",
    "load_programme",
    "run",
    "scorecard_dict",
]


def run(
    programme: str | Path | Programme | None,
    controller: ControllerUnderTest,
    out: str | Path | None = None,
    **options: Any,
) -> tuple[Scorecard, list[Path]]:
    """The controller's scorecard on the programme (None: the shipped one) and, with out, the
    files written there (scorecard.json, .md, .html, figures). options go to run_battery: graph,
    scheduler, workers, serial, progress."""
    if not isinstance(programme, Programme):
        programme = load_programme(programme or default_programme())
    folder = None if out is None else Path(out)
    card = run_battery(programme, controller, folder, **options)
    files = [] if folder is None else write_scorecard(card, folder)
    return card, files
