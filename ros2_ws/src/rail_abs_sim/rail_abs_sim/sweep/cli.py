"""`sweep SPEC.yaml --out DIR`: a sweep from the command line (a thin shell over sweep.run_spec).

    sweep SPEC.yaml --out DIR [--scheduler tcp://HOST:PORT] [--workers N] [--serial] [--graph]
          [--metric NAME] [--print-case N] [--max-cases N] [--quiet]

Exit status: 0 every case ran; 5 the sweep finished but some cases failed (each a row with its
error, listed in summary.md); 4 the cluster did not run some cases (a scheduler gone, workers
killed past Dask's retries): none of them is stored, every finished case is kept, and a rerun
computes the rest; 3 a results file could not be written (a full disk: the path named), every
finished case is kept; 2 bad input (the results folder included), nothing ran; 130 interrupted
(SIGINT or SIGTERM): every finished case is kept, and a rerun computes only the rest.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import yaml

from rail_abs_sim.sweep import ClusterLostError, SweepError, load_sweep, run_spec
from rail_abs_sim.sweep.cluster import cluster_timeout, scheduler_address_error
from rail_abs_sim.sweep.output import ResultsWriteError, output_folder_error
from rail_abs_sim.sweep.report import metric_error
from rail_abs_sim.sweep.spec import MAX_CASES

EXIT_OK, EXIT_BAD_INPUT, EXIT_WRITE_FAILED, EXIT_CLUSTER_LOST = 0, 2, 3, 4
EXIT_CASES_FAILED, EXIT_INTERRUPTED = 5, 130


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="sweep", description=__doc__.split("\n\n")[0])
    parser.add_argument("spec", type=Path, help="sweep YAML file")
    parser.add_argument("--out", type=Path, help="results folder (kept: a rerun resumes)")
    parser.add_argument("--scheduler", help="a Dask scheduler's address, tcp://host:port")
    parser.add_argument("--workers", type=int, help="embedded cluster's workers (default: cores)")
    parser.add_argument("--serial", action="store_true", help="a plain loop, no Dask")
    parser.add_argument(
        "--graph", action="store_true",
        help="each case through the ROS node graph (run_scenario, a domain of its own)",
    )  # fmt: skip
    parser.add_argument("--metric", default="stopping_distance", help="heat map and worst cases")
    parser.add_argument("--print-case", type=int, metavar="N", help="print case N's scenario")
    parser.add_argument(
        "--max-cases", type=int, default=MAX_CASES, metavar="N",
        help=f"refuse a sweep of more cases (default {MAX_CASES})",
    )  # fmt: skip
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    return ended("sweep", "case", lambda: _main(argv))


def ended(prog: str, unit: str, command: Callable[[], int]) -> int:
    """command()'s exit status, and the endings that keep every finished unit (a case, a run)
    as one line each and their own status: interrupted (130, SIGINT or SIGTERM, also while the
    command reads its input), the cluster lost (4), a results file not written (3)."""
    try:
        return command()
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; the finished {unit}s are kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ClusterLostError as lost:
        print(f"{prog}: {lost}", file=sys.stderr)
        return EXIT_CLUSTER_LOST
    except ResultsWriteError as err:
        print(f"{prog}: {err.strerror}; every finished {unit} is kept", file=sys.stderr)
        return EXIT_WRITE_FAILED


def _main(argv: Sequence[str] | None) -> int:
    args = parse_args(argv)
    try:
        if args.max_cases < 1:
            raise SweepError("--max-cases", args.max_cases, "an integer >= 1")
        spec = load_sweep(args.spec, args.max_cases)
        _check(args, len(spec.cases))
        if error := metric_error(spec, args.metric):
            raise SweepError("--metric", args.metric, error)
    except (SweepError, ValueError) as err:
        print(f"sweep: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.print_case is not None:
        print(yaml.safe_dump(dict(spec.cases[args.print_case].document), sort_keys=False), end="")
        return EXIT_OK
    bar = None if args.quiet else ProgressBar(len(spec.cases))
    try:
        result = run_spec(
            spec, args.out, scheduler=args.scheduler, workers=args.workers, serial=args.serial,
            graph=args.graph, metric=args.metric, progress=None if bar is None else bar.update,
        )  # fmt: skip
    finally:
        if bar is not None:
            bar.close()
    print(f"sweep {spec.name}: {len(result.frame)} cases, {result.computed} computed now, "
          f"{result.failed} failed", file=sys.stderr)  # fmt: skip
    print_damaged("sweep", result.damaged)
    for path in result.files:
        print(path)
    return EXIT_CASES_FAILED if result.failed else EXIT_OK


def _check(args: argparse.Namespace, cases: int) -> None:
    if args.workers is not None and not 1 <= args.workers <= 256:
        raise SweepError("--workers", args.workers, "1 to 256")
    if args.print_case is not None and not 0 <= args.print_case < cases:
        raise SweepError("--print-case", args.print_case, f"a case index 0 to {cases - 1}")
    if args.print_case is None and args.out is None:
        raise SweepError("--out", None, "a results folder")
    if args.scheduler is not None and (error := scheduler_address_error(args.scheduler)):
        raise SweepError("--scheduler", args.scheduler, error)
    cluster_timeout()  # ValueError where RAIL_ABS_CLUSTER_TIMEOUT is not a number of seconds
    if args.print_case is None and (error := output_folder_error(args.out)):
        raise SweepError("--out", str(args.out), error)


def print_damaged(prog: str, damaged: Sequence[Path]) -> None:
    """The stored case files that were no valid record (and were computed again), named."""
    if damaged:
        print(f"{prog}: {len(damaged)} stored case file(s) were not valid records and were "
              f"computed again, such as {damaged[0]}", file=sys.stderr)  # fmt: skip


class ProgressBar:
    """tqdm with the failed count, rate and ETA."""

    def __init__(self, total: int) -> None:
        from tqdm import tqdm  # noqa: PLC0415

        self.bar = tqdm(total=total, unit="case", file=sys.stderr, dynamic_ncols=True)

    def update(self, done: int, failed: int) -> None:
        self.bar.n = done
        self.bar.set_postfix(failed=failed, refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        self.bar.close()


if __name__ == "__main__":
    sys.exit(main())
