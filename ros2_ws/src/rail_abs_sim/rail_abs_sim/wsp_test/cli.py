"""`wsp_test --controller NAME --out DIR`: the WSP test programme from the command line (a thin
shell over wsp_test.run).

    wsp_test --controller NAME [--params k=v ...] [--truth-inputs true|false]
             [--programme FILE] --out DIR [--references DIR] [--graph] [--scheduler ADDR]
             [--workers N] [--serial]
    wsp_test --controller-node COMMAND [--controller LABEL] --graph --out DIR ...
    wsp_test --compare DIR_A DIR_B ... [--allow-mixed] --out DIR

Exit status: 0 every case passed; 6 the battery ran and some cases failed their criteria (the
scorecard says which); 5 some runs raised (each case with its error); 4 the cluster did not run
some runs (none of them is stored; every finished run is kept, a rerun computes the rest); 3 a
results file could not be written (a full disk: the path named), every finished run is kept; 2
bad input (the folders included), nothing ran; 130 interrupted (every finished run is kept, a
rerun computes only the rest).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from rail_abs_sim.runner import node_command, param_pair
from rail_abs_sim.sweep.cli import ProgressBar, ended, print_damaged
from rail_abs_sim.sweep.cluster import (
    CLUSTER_TIMEOUT_ENV,
    cluster_timeout,
    scheduler_address_error,
)
from rail_abs_sim.sweep.output import output_folder_error
from rail_abs_sim.wsp_test import ControllerUnderTest, ProgrammeError, load_programme, run
from rail_abs_sim.wsp_test.programme import default_programme
from rail_abs_sim.wsp_test.scorecard import compare, scorecard_problem

EXIT_OK, EXIT_BAD_INPUT, EXIT_RUNS_FAILED, EXIT_CASES_FAILED = 0, 2, 5, 6  # 3, 4, 130: ended


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="wsp_test", description=__doc__.split("\n\n")[0])
    parser.add_argument("--controller", help="plugin name, or none (WSP off); a node's label")
    parser.add_argument(
        "--controller-node",
        metavar="COMMAND",
        help="a controller node of one's own (its command line; with --graph)",
    )
    parser.add_argument("--params", nargs="*", default=(), metavar="K=V", help="its parameters")
    parser.add_argument(
        "--truth-inputs",
        choices=("true", "false"),
        help="default: true only for a plugin that needs the truth",
    )
    parser.add_argument("--programme", type=Path, help="programme YAML (default: the shipped one)")
    parser.add_argument("--out", type=Path, help="scorecard folder (kept: a rerun resumes)")
    parser.add_argument(
        "--references",
        type=Path,
        metavar="DIR",
        help="where the oracle's runs are kept, shared by batteries (default: --out)",
    )
    parser.add_argument("--graph", action="store_true", help="runs through the ROS node graph")
    parser.add_argument("--scheduler", help="a Dask scheduler's address, tcp://host:port")
    parser.add_argument("--workers", type=int, help="embedded cluster's workers (default: cores)")
    parser.add_argument("--serial", action="store_true", help="a plain loop, no Dask")
    parser.add_argument(
        "--compare",
        nargs="+",
        type=Path,
        metavar="DIR",
        help="scorecard folders to put side by side",
    )
    parser.add_argument(
        "--allow-mixed",
        action="store_true",
        help="with --compare: scorecards of different programmes too, each marked",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    return ended("wsp_test", "run", lambda: _main(argv))


def _main(argv: Sequence[str] | None) -> int:
    args = parse_args(argv)
    if args.compare:
        return _compare(args)
    try:
        controller = _controller(args)
        programme = load_programme(args.programme or default_programme())
        _check(args)
    except ProgrammeError as err:
        print(f"wsp_test: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    runs = (1 + len(programme.strategies)) * len(programme.cases)
    bar = None if args.quiet else ProgressBar(runs)
    try:
        result = run(
            programme,
            controller,
            args.out,
            graph=args.graph,
            scheduler=args.scheduler,
            workers=args.workers,
            serial=args.serial,
            progress=None if bar is None else bar.update,
            references=args.references,
        )
    except ProgrammeError as err:
        print(f"wsp_test: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        if bar is not None:
            bar.close()
    card, files = result
    errors = sum(
        bool(row.get("error"))
        for case in card.cases
        for row in (case.metrics, *case.references.values())
    )
    print(
        f"wsp_test {programme.name}, {controller.name}: {card.passed} of {len(card.cases)} "
        f"cases passed, {errors} runs raised, {card.computed} runs computed now",
        file=sys.stderr,
    )
    print_damaged("wsp_test", card.damaged)
    for path in files:
        print(path)
    if errors:
        return EXIT_RUNS_FAILED
    return EXIT_OK if card.passed == len(card.cases) else EXIT_CASES_FAILED


def _controller(args: argparse.Namespace) -> ControllerUnderTest:
    node: tuple[str, ...] = ()
    if args.controller_node is not None:
        node = node_command(args.controller_node)
        if not node:
            raise ProgrammeError("--controller-node", args.controller_node, "a command line")
        args.controller = args.controller or "node"
    if not args.controller:
        raise ProgrammeError("--controller", args.controller, "a plugin name, or none")
    params = {}
    for item in args.params:
        parsed = param_pair(item)
        if parsed is None:
            raise ProgrammeError("--params", item, "key=value with a finite number")
        params[parsed[0]] = parsed[1]
    if args.controller == "none" and not node and params:
        raise ProgrammeError("--params", " ".join(args.params), "none with --controller none")
    truth = None if args.truth_inputs is None else args.truth_inputs == "true"
    return ControllerUnderTest(args.controller, params, truth, node)


def _check(args: argparse.Namespace) -> None:
    if args.out is None:
        raise ProgrammeError("--out", None, "a scorecard folder")
    if args.workers is not None and not 1 <= args.workers <= 256:
        raise ProgrammeError("--workers", args.workers, "1 to 256")
    if args.scheduler is not None and (error := scheduler_address_error(args.scheduler)):
        raise ProgrammeError("--scheduler", args.scheduler, error)
    try:
        cluster_timeout()
    except ValueError as err:
        value = os.environ[CLUSTER_TIMEOUT_ENV]
        raise ProgrammeError(CLUSTER_TIMEOUT_ENV, value, "1 to 600 (s)") from err
    for flag, folder in (("--out", args.out), ("--references", args.references)):
        if folder is not None and (error := output_folder_error(folder)):
            raise ProgrammeError(flag, str(folder), error)


def _compare(args: argparse.Namespace) -> int:
    cards = []
    for folder in args.compare:
        path = folder / "scorecard.json"
        try:
            card = json.loads(path.read_text())
        except (OSError, ValueError) as err:
            return _bad_compare(f"{folder}: no readable scorecard.json ({err})")
        if (problem := scorecard_problem(card)) is not None:
            return _bad_compare(f"{path} is not a scorecard ({problem})")
        cards.append(card)
    programmes = {(c["programme"], c.get("programme_hash")) for c in cards}
    if len(programmes) > 1 and not args.allow_mixed:
        found = "; ".join(
            f"{folder}: {c['programme']} ({c.get('programme_hash') or 'no hash'})"
            for folder, c in zip(args.compare, cards, strict=True)
        )
        return _bad_compare(f"scorecards of different programmes ({found}); --allow-mixed "
                            "puts them side by side all the same, marked")  # fmt: skip
    text = compare(cards)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "compare.md").write_text(text)
        print(args.out / "compare.md")
    else:
        print(text, end="")
    return EXIT_OK


def _bad_compare(reason: str) -> int:
    print(f"wsp_test: --compare {reason}", file=sys.stderr)
    return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
