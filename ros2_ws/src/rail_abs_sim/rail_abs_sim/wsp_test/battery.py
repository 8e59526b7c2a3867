"""Running a programme for one controller: every case with the controller under test and with
each of the oracle's strategies (the programme's reference), on the sweep engine (Dask, or a
serial loop); then each case scored against its criteria.

The stopping-distance extension of a case is 100 (d / d_oracle - 1) %, with d the controller's
stopping distance and d_oracle the shortest of the oracle's strategies' on the same case.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import math
import shlex
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

from rail_abs_controller import plugin_loader
from rail_abs_controller.api import check_truth_access
from rail_abs_controller.errors import ControllerError
from rail_abs_controller.host import check_plugin
from rail_abs_controller.plugins.oracle import CONDITIONING
from rail_abs_sim.model.errors import ModelError
from rail_abs_sim.model.scenario import scenario_document, scenario_from_mapping
from rail_abs_sim.sweep.engine import (
    CaseStore,
    Job,
    Part,
    Progress,
    execute_parts,
    run_case,
    run_case_graph,
)
from rail_abs_sim.sweep.spec import Case, SweepSpec
from rail_abs_sim.wsp_test.figures import FIGURE, case_figure
from rail_abs_sim.wsp_test.programme import (
    Criterion,
    Programme,
    ProgrammeCase,
    ProgrammeError,
    Strategy,
)

ORACLE = "oracle"
TESTED = "tested"  # the role of the tested run of a case; the oracle's: reference_role()
IN_PROCESS_JOB = Job(functools.partial(run_case, extra=case_figure), "wsp-test")
REFERENCE_JOB = Job(run_case, "wsp-test-reference")  # the oracle's runs: no figure


@dataclass(frozen=True)
class ControllerUnderTest:
    """The controller a battery scores: a plugin name (or "none": WSP off), its parameters and
    whether it sees the truth (None: only where the plugin needs it, NEEDS_TRUTH); or, with
    node, a controller node of one's own (its command line, run_scenario --controller-node),
    name its label, through the graph only."""

    name: str
    params: Mapping[str, float]
    truth_inputs: bool | None = None
    node: tuple[str, ...] = ()

    def section(self) -> dict[str, Any] | None:
        """The scenario's controller section, None for WSP off or a node of one's own."""
        if self.name == "none" or self.node:
            return None
        truth = self.truth_inputs
        if truth is None:
            truth = bool(plugin_loader.load(self.name).NEEDS_TRUTH)
        return {"name": self.name, "params": dict(self.params), "truth_inputs": truth}


@dataclass(frozen=True)
class CaseScore:
    """One case's outcome: its metrics, the oracle's, and each criterion's verdict."""

    name: str
    description: str
    metrics: Mapping[str, Any]  # the tested run's row, with stopping_distance_extension
    oracle: Mapping[str, Any]  # the reference's row: the oracle's strategy that stopped shortest
    verdicts: tuple[tuple[Criterion, float | None, bool], ...]  # criterion, value, passed
    reference: str  # that strategy's name
    references: Mapping[str, Mapping[str, Any]]  # every strategy's row, by name

    @property
    def passed(self) -> bool:
        return not self.metrics.get("error") and all(ok for *_, ok in self.verdicts)


@dataclass(frozen=True)
class Scorecard:
    """A controller's scores over a programme."""

    programme: Programme
    controller: ControllerUnderTest
    graph: bool
    cases: tuple[CaseScore, ...]
    computed: int  # runs computed now (the rest were stored)
    damaged: tuple[Path, ...] = ()  # stored runs that were no valid record: computed again

    @property
    def passed(self) -> int:
        return sum(case.passed for case in self.cases)


def reference_role(strategy: Strategy) -> str:
    """The role of the oracle's run of a case with this strategy."""
    return f"{ORACLE}:{strategy.name}"


def _oracle_section(strategy: Strategy) -> dict[str, Any]:
    return {"name": ORACLE, "params": dict(strategy.params), "truth_inputs": True}


def battery_spec(programme: Programme, controller: ControllerUnderTest) -> SweepSpec:
    """The programme's runs as a sweep: each case with the controller, then with each of the
    oracle's strategies."""
    n_axles = scenario_from_mapping(programme.cases[0].document).params.n_axles
    tested = _checked(controller, n_axles)
    runs = [(TESTED, controller.name, tested)] + [
        (reference_role(s), ORACLE, _oracle_section(s)) for s in programme.strategies
    ]
    cases: list[Case] = []
    for case in programme.cases:
        for role, name, section in runs:
            document = _run_document(case, role, section)
            factors = {"programme_case": case.name, "role": role}
            cases.append(Case(len(cases), factors, name, None, document))
    names = tuple(case.name for case in programme.cases)
    roles = tuple(role for role, *_ in runs)
    matrix: dict[str, tuple[Any, ...]] = {"programme_case": names, "role": roles}
    return SweepSpec(
        programme.name, programme.path, matrix, (controller.name, ORACLE), tuple(cases)
    )


def _run_document(case: ProgrammeCase, role: str, section: dict[str, Any] | None) -> dict[str, Any]:
    """The scenario of the case's run in this role, checked; a ProgrammeError where invalid.
    An oracle's run of a case where no zone is cleaned drops the conditioning parameters, which
    act nowhere there: it is then the same scenario as the strategy without them, run once."""
    document = copy.deepcopy(dict(case.document))
    document["controller"] = section
    if role != TESTED:  # a perfect WSP never fails and reads the truth, not sensors
        document.pop("controller_failure", None)
        document["sensors"] = {**document["sensors"], "faults": []}
    try:
        scenario = scenario_from_mapping(document)
    except ModelError as err:
        raise ProgrammeError(f"case {case.name}", role, f"a valid scenario ({err})") from None
    if role != TESTED and not any(zone.cleaning for zone in scenario.contamination):
        assert section is not None
        params = {k: v for k, v in section["params"].items() if k not in CONDITIONING}
        document["controller"] = {**section, "params": params}
        scenario = scenario_from_mapping(document)
    return scenario_document(scenario)


def _checked(controller: ControllerUnderTest, n_axles: int) -> dict[str, Any] | None:
    """The controller's scenario section, its plugin, parameters and truth access checked."""
    if controller.node and controller.params:
        raise ProgrammeError("--params", dict(controller.params), "none for a node of one's own")
    try:
        section = controller.section()
        if section is not None:
            cls = plugin_loader.load(controller.name)
            check_plugin(cls, dict(controller.params), n_axles)
            check_truth_access(cls, section["truth_inputs"])
    except ControllerError as err:
        raise ProgrammeError("--controller", controller.name, str(err)) from None
    return section


def run_battery(
    programme: Programme,
    controller: ControllerUnderTest,
    out: Path | None = None,
    *,
    graph: bool = False,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    progress: Progress | None = None,
    references: Path | None = None,
) -> Scorecard:
    """Every case of the programme with the controller and the oracle's strategies, scored.
    With out, each finished run is stored under out/cases (a rerun computes only what is
    missing); the oracle's under references/cases where given, which batteries of other
    controllers on the programme can share. graph: the controller's runs through the ROS node
    graph (the oracle's stay in process)."""
    spec = battery_spec(programme, controller)
    if controller.node and not graph:
        raise ProgrammeError("--controller-node", shlex.join(controller.node), "with --graph")
    stores = (CaseStore(out), CaseStore(out if references is None else references))
    job = graph_job(controller.node) if graph else IN_PROCESS_JOB
    rows, computed = _rows(spec, stores, job, scheduler, workers, serial, progress)
    by_case: dict[tuple[str, str], Mapping[str, Any]] = {
        (row["programme_case"], row["role"]): row for row in rows
    }
    scores = tuple(
        score_case(
            case,
            by_case[case.name, TESTED],
            {s.name: by_case[case.name, reference_role(s)] for s in programme.strategies},
        )
        for case in programme.cases
    )
    damaged = tuple(sorted(stores[0].damaged | stores[1].damaged))
    return Scorecard(programme, controller, graph, scores, computed, damaged)


def graph_job(node: tuple[str, ...] = ()) -> Job:
    """The tested runs through the ROS node graph; with node, a node of one's own there."""
    if not node:
        return Job(functools.partial(run_case_graph, extra=case_figure), "wsp-test-graph")
    command = shlex.join(node)
    tag = "wsp-test-node-" + hashlib.sha256(command.encode()).hexdigest()[:12]
    runner_args = ("--controller-node", command)
    return Job(functools.partial(run_case_graph, extra=case_figure, runner_args=runner_args), tag)


def _rows(
    spec: SweepSpec,
    stores: tuple[CaseStore, CaseStore],
    job: Job,
    scheduler: str | None,
    workers: int | None,
    serial: bool,
    progress: Progress | None,
) -> tuple[list[dict[str, Any]], int]:
    """Every run's row: the oracle's always in process, into stores[1], and the tested ones by
    job, into stores[0], on one cluster."""
    store, reference_store = stores
    (oracle, oracle_job), (tested, tested_job) = battery_parts(spec, job)
    parts = (Part(oracle, reference_store, oracle_job), Part(tested, store, tested_job))
    (oracle_rows, tested_rows), computed = execute_parts(
        parts, scheduler=scheduler, workers=workers, serial=serial, progress=progress
    )
    return oracle_rows + tested_rows, computed


def battery_parts(
    spec: SweepSpec, job: Job = IN_PROCESS_JOB
) -> tuple[tuple[SweepSpec, Job], tuple[SweepSpec, Job]]:
    """The battery's two parts, each with what its runs run: the oracle's runs (in process, no
    figure), then the tested ones (job)."""
    oracle = tuple(case for case in spec.cases if case.factors["role"] != TESTED)
    tested = tuple(case for case in spec.cases if case.factors["role"] == TESTED)
    return (replace(spec, cases=oracle), REFERENCE_JOB), (replace(spec, cases=tested), job)


def score_case(
    case: ProgrammeCase, tested: Mapping[str, Any], references: Mapping[str, Mapping[str, Any]]
) -> CaseScore:
    """The case's verdicts against its reference, the strategy of the oracle's runs
    (references, by strategy) that stopped shortest; the tested row gains
    stopping_distance_extension (%)."""
    stops = {name: _stop(row) for name, row in references.items()}
    best = min(stops, key=lambda name: (math.isnan(stops[name]), stops[name]))
    oracle = references[best]
    metrics = {**tested, "stopping_distance_extension": extension(tested, oracle)}
    verdicts = []
    for criterion in case.criteria:
        value = _value(metrics, criterion.metric)
        verdicts.append((criterion, value, criterion.passed(value)))
    return CaseScore(
        case.name, case.description, metrics, oracle, tuple(verdicts), best,
        MappingProxyType(dict(references)),
    )  # fmt: skip


def _stop(row: Mapping[str, Any]) -> float:
    value = _value(row, "stopping_distance")
    return math.nan if value is None else value


def extension(tested: Mapping[str, Any], oracle: Mapping[str, Any]) -> float:
    """100 (d / d_oracle - 1) (%), NaN where either run did not stop."""
    d, reference = _value(tested, "stopping_distance"), _value(oracle, "stopping_distance")
    if d is None or reference is None or math.isnan(d) or math.isnan(reference):
        return math.nan
    return 100.0 * (d / reference - 1.0)


def _value(row: Mapping[str, Any], metric: str) -> float | None:
    value = row.get(metric)
    return None if value is None else float(value)


__all__ = [
    "FIGURE",
    "CaseScore",
    "ControllerUnderTest",
    "Scorecard",
    "battery_parts",
    "battery_spec",
    "extension",
    "run_battery",
    "score_case",
]
