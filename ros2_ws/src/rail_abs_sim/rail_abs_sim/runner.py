"""Run one scenario through the node graph: each node its own process, in a ROS domain of its own.

    run_scenario SCENARIO.yaml [--out RUN_DIR] [--controller NAME] [--param KEY=VALUE ...]
                 [--measured-only] [--controller-node COMMAND]
                 [--mode lockstep|realtime]
                 [--dt S] [--domain-id N] [--sched-priority P] [--no-cpu-pinning]
                 [--allow-fallback]
                 [--foxglove [PORT]]

The runner validates every input before it starts anything: the scenario (parsed once; the
nodes get the validated copy in the run folder), the controller and its parameters, --dt, the
run folder and the domain, which it claims for the run (rail_abs_sim.domain). It starts the
controller (unless the scenario has none; --controller-node: a node of one's own in the plugin
host's place), the driver, the plant and the recorder, shows
progress, and stops everything when the plant reports the end. It then verifies the bag and
writes the run folder: `bag/` (rosbag2/MCAP), `scenario.yaml`, `summary.md`, `summary.json`,
`speed_slip.png` (Figure-6-style), `brake.png`, `adhesion.png`, and `logs/` with every node's
output.

Exit status (EXIT_*): 0 the controller braked throughout; 1 a node failed (named, with its last
error); 2 bad input, nothing started; 3 the controller died mid-run (the plant's supervision
took over); 5 the run completed, but on the driver's demand in part: the controller faulted or
the supervision refused, timed out or replaced its commands (each named in the summary; 0 with
--allow-fallback); 130 interrupted by SIGINT or SIGTERM.
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib
import json
import math
import shlex
import shutil
import socket
import subprocess
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from rail_abs_controller import plugin_loader
from rail_abs_controller.api import check_truth_access
from rail_abs_controller.entry import exit_now
from rail_abs_controller.errors import ControllerError
from rail_abs_controller.host import check_plugin
from rail_abs_sim.domain import DomainError
from rail_abs_sim.graph import (
    STOP_TIMEOUT,
    Graph,
    NodeProcess,
    Progress,
    RunnerError,
    claimed_graph,
    isolated_env,
    node_process,
    own_node_process,
    signals_to,
)
from rail_abs_sim.graph_description import LIVE_VIEW_HOST, GraphOptions, run_nodes
from rail_abs_sim.model.errors import ScenarioError
from rail_abs_sim.model.scenario import Scenario, load_scenario, write_scenario

EXIT_OK = 0
EXIT_NODE_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_CONTROLLER_DIED = 3
EXIT_DIVERGED = 4
EXIT_FALLBACK = 5
EXIT_INTERRUPTED = 130
CONTROLLER_STOP_TIMEOUT = 3.0  # wall time the controller gets to stop: a hung plugin never does (s)
DT_RANGE = (1e-5, 0.1)  # what a scenario's control.dt allows (s)
# the report's modules (bag reading, analysis, plotting) take a second or more to import: they
# are imported while the nodes start and the domain claim waits (run), not before
REPORT_MODULES = ("rail_abs_sim.bag", "rail_abs_sim.faults", "rail_abs_sim.run_report")
FOXGLOVE_HOST = LIVE_VIEW_HOST  # where --foxglove serves the live view (nodes/live_view.py)
FOXGLOVE_PORT = 8765  # --foxglove without a port: Foxglove's default


class RunArgumentError(ValueError):
    """A run_scenario argument is outside what it allows, or its run folder cannot be made."""


def node_processes(
    scenario: Scenario, scenario_path: Path, run_dir: Path, options: GraphOptions
) -> list[NodeProcess]:
    """The graph for a scenario (validated, at scenario_path in the run folder), as
    graph_description declares it (the launch file reads the same), with one params file per
    node under run_dir/params."""
    (run_dir / "params").mkdir(parents=True)
    specs = run_nodes(scenario, scenario_path, run_dir / "bag", options)
    nodes = [
        own_node_process(run_dir, s.name, s.command, s.critical, s.cpus)
        if s.command
        else node_process(
            run_dir, s.name, s.package, s.executable, dict(s.parameters), s.critical, s.cpus
        )
        for s in specs
    ]
    for node in nodes:
        if node.name == "controller":  # holds nothing the bag lacks once the plant has stopped
            node.stop_timeout = CONTROLLER_STOP_TIMEOUT
    return nodes


def check_controller(scenario: Scenario) -> None:
    """Refuse an unknown plugin or bad plugin parameters before any process starts."""
    if scenario.controller is None:
        return
    try:
        cls = plugin_loader.load(scenario.controller)
        check_plugin(cls, dict(scenario.controller_params), scenario.params.n_axles)
        check_truth_access(cls, scenario.truth_inputs)
        if cls.PEAK_HOLD:
            msg = (
                f"plugin {cls.NAME!r} runs in process only (wsp_test's reference): the plant "
                "itself holds each axle at its peak, which no separate controller node can do"
            )
            raise ControllerError(msg)
    except ControllerError as exc:
        msg = f"scenario field controller: {exc}"
        raise ControllerError(msg) from exc


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="run_scenario", description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", type=Path, help="scenario YAML file")
    parser.add_argument(
        "--out", type=Path, help="run folder to create (default runs/<name>-<time>)"
    )
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    parser.add_argument(
        "--controller",
        help="controller plugin (entry-point name or module:Class), in place of the scenario's",
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a parameter of the controller plugin, in place of the scenario's (repeatable)",
    )
    parser.add_argument(
        "--controller-node",
        metavar="COMMAND",
        help="a controller node of one's own in the plugin host's place, its command line (one "
        "string, split as a shell would); it speaks the topic contract (docs/controllers.md)",
    )
    parser.add_argument(
        "--measured-only",
        action="store_true",
        help="the controller sees measurements only: its truth inputs NaN (the scenario's "
        "controller.truth_inputs: false)",
    )
    parser.add_argument(
        "--dt", type=float, help=f"control period, in place of the scenario's; {DT_RANGE} (s)"
    )
    parser.add_argument(
        "--domain-id", type=int, help="ROS_DOMAIN_ID for the graph (0-101; default: a free one)"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument(
        "--driver-every-step",
        action="store_true",
        help="the driver answers every state, not only where its demand changes (same results)",
    )
    parser.add_argument(
        "--sched-priority",
        type=int,
        default=0,
        help="run the plant and the controller at this SCHED_FIFO priority (1-99; needs "
        "CAP_SYS_NICE or an rtprio limit); 0, the default, keeps the default scheduler",
    )
    parser.add_argument(
        "--no-cpu-pinning",
        action="store_true",
        help="let the plant and the controller run on any CPU; by default each has one of its "
        "own, where there are two",
    )
    parser.add_argument(
        "--allow-fallback",
        action="store_true",
        help="exit 0 even where the controller faulted or its commands were refused, stale or "
        "replaced by the driver's demand (they are still named in the summary)",
    )
    parser.add_argument(
        "--use-sim-time",
        action="store_true",
        help="every node but the plant sets use_sim_time: its ROS clock follows /clock",
    )
    parser.add_argument(
        "--foxglove",
        nargs="?",
        const=FOXGLOVE_PORT,
        type=port_number,
        metavar="PORT",
        help=f"serve every topic live to Foxglove at ws://{FOXGLOVE_HOST}:PORT (1-65535, "
        f"default {FOXGLOVE_PORT}; Open connection, Foxglove WebSocket); put it after the "
        "scenario, or give the port",
    )
    return parser.parse_args(argv)


def port_number(text: str) -> int:
    """--foxglove's value as an integer (its range is checked with the other inputs)."""
    try:
        return int(text)
    except ValueError:
        msg = f"{text!r} is not a port number: give one of 1-65535, or none for {FOXGLOVE_PORT}"
        raise argparse.ArgumentTypeError(msg) from None


def foxglove_error(port: int | None) -> str | None:
    """The error for --foxglove, or None: a port in [1, 65535] that the live view can listen
    on. Bound and closed here, with SO_REUSEADDR as the server binds it, so that a port another
    program listens on is refused before anything starts."""
    if port is None:
        return None
    if not 1 <= port <= 65535:
        return f"--foxglove = {port} is outside [1, 65535]"
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((FOXGLOVE_HOST, port))
        except OSError as exc:
            return (
                f"--foxglove = {port}: cannot listen on {FOXGLOVE_HOST}:{port} "
                f"({exc.strerror or exc}); give a free port in [1, 65535]"
            )
    return None


def fifo_refusal(priority: int) -> str | None:
    """Why SCHED_FIFO at priority is refused here (the message, naming --sched-priority), or
    None. Tried in a throwaway child, so that the runner refuses before it starts any node."""
    probe = (
        "import sys\n"
        "from rail_abs_controller.errors import SchedulingError\n"
        "from rail_abs_controller.scheduling import use_fifo_scheduling\n"
        "try:\n"
        "    use_fifo_scheduling(int(sys.argv[1]), '--sched-priority')\n"
        "except SchedulingError as exc:\n"
        "    sys.exit(str(exc))\n"
    )
    tried = subprocess.run(
        [sys.executable, "-c", probe, str(priority)], capture_output=True, text=True, check=False
    )
    if tried.returncode == 0:
        return None
    return tried.stderr.strip() or f"SCHED_FIFO probe: exit status {tried.returncode}"


def sched_priority_error(priority: int) -> str | None:
    """The error for --sched-priority, or None when it can be used."""
    if not 0 <= priority <= 99:
        return f"--sched-priority = {priority} is outside [0, 99]"
    return fifo_refusal(priority) if priority else None


def dt_error(value: float | None, scenario: Scenario) -> str | None:
    """The error for --dt, or None: inside DT_RANGE and no longer than the run's time limit."""
    if value is None:
        return None
    lo, hi = DT_RANGE
    if not (math.isfinite(value) and lo <= value <= hi):
        return f"--dt = {value!r} is outside [{lo}, {hi}] s"
    if value > scenario.end.t_max:
        return f"--dt = {value!r} is longer than the scenario's t_max = {scenario.end.t_max} s"
    return None


def with_dt(scenario: Scenario, value: float | None) -> Scenario:
    """The scenario at control period value (None: its own); the largest integration step
    stays within the period."""
    if value is None:
        return scenario
    return scenario.replace(dt=value, max_substep=min(scenario.max_substep, value))


def with_params(scenario: Scenario, pairs: Sequence[str]) -> Scenario:
    """The scenario with --param KEY=VALUE pairs over its controller's parameters."""
    if scenario.controller is None:
        raise RunArgumentError("--param: the scenario has no controller (choose one, --controller)")
    params = dict(scenario.controller_params)
    for pair in pairs:
        parsed = param_pair(pair)
        if parsed is None:
            msg = f"--param {pair!r}: expected KEY=VALUE with a finite number as VALUE"
            raise RunArgumentError(msg)
        params[parsed[0]] = parsed[1]
    return scenario.replace(controller_params=params)


def param_pair(pair: str) -> tuple[str, float] | None:
    """A controller parameter given as KEY=VALUE: (key, value), None unless VALUE is a finite
    number and KEY is not empty."""
    key, sep, text = pair.partition("=")
    try:
        value = float(text)
    except ValueError:
        return None
    return (key, value) if sep and key and math.isfinite(value) else None


def default_run_dir(scenario: Scenario) -> Path:
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{scenario.name}-{stamp}"


def make_run_dir(run_dir: Path) -> None:
    """Create the run folder; RunArgumentError naming the cause where it cannot be."""
    if run_dir.exists():
        msg = f"run folder {run_dir} exists; choose another --out"
        raise RunArgumentError(msg)
    try:
        run_dir.mkdir(parents=True)
        (run_dir / "logs").mkdir()
    except OSError as exc:
        msg = f"--out {run_dir}: cannot create the run folder: {exc.strerror or exc}"
        raise RunArgumentError(msg) from None


def prepare(args: argparse.Namespace) -> tuple[Scenario, Path]:
    """Every input checked before anything starts: the scenario, as run, and its run folder."""
    scenario = load_scenario(args.scenario)
    if args.controller_node is not None:
        scenario = own_controller(scenario, args)
    if args.controller is not None:  # its parameters at their defaults
        scenario = scenario.replace(controller=args.controller, controller_params={})
    if args.param:
        scenario = with_params(scenario, args.param)
    if args.measured_only:
        scenario = scenario.replace(truth_inputs=False)
    check_controller(scenario)
    for error in (
        dt_error(args.dt, scenario),
        sched_priority_error(args.sched_priority),
        foxglove_error(args.foxglove),
    ):
        if error is not None:
            raise RunArgumentError(error)
    return with_dt(scenario, args.dt), args.out or default_run_dir(scenario)


def own_controller(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """The scenario without its plugin, for --controller-node, which replaces the host."""
    clashing = [flag for flag, value in (("--controller", args.controller), ("--param",
                args.param), ("--measured-only", args.measured_only)) if value]  # fmt: skip
    if clashing:
        msg = f"--controller-node runs a node of one's own: {clashing[0]} is for a plugin"
        raise RunArgumentError(msg)
    if not node_command(args.controller_node):
        msg = f"--controller-node {args.controller_node!r}: a command line, not empty"
        raise RunArgumentError(msg)
    return scenario.replace(controller=None, controller_params={})


def node_command(text: str | None) -> tuple[str, ...]:
    """--controller-node's command line, split as a shell would; () for none or a bad one."""
    try:
        return tuple(shlex.split(text or ""))
    except ValueError:
        return ()


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        scenario, run_dir = prepare(args)
        make_run_dir(run_dir)
        return run(scenario, run_dir, args)
    except (ScenarioError, ControllerError, RunArgumentError, DomainError) as exc:
        print(f"run_scenario: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (RunnerError, OSError) as exc:
        print(f"run_scenario: error: {exc}", file=sys.stderr)
        return EXIT_NODE_FAILED


def run(scenario: Scenario, run_dir: Path, args: argparse.Namespace) -> int:
    """The run in its folder; where its domain is refused, the folder goes again (DomainError)."""
    scenario_path = run_dir / "scenario.yaml"  # what the nodes read: validated, dt applied
    write_scenario(scenario, scenario_path)
    options = GraphOptions(
        mode=args.mode,
        driver_every_step=args.driver_every_step,
        sched_priority=args.sched_priority,
        live_view_port=args.foxglove,
        use_sim_time=args.use_sim_time,
        controller_node=node_command(args.controller_node),
        pin_cpus=not args.no_cpu_pinning,
    )
    nodes = node_processes(scenario, scenario_path.resolve(), run_dir, options)
    graph = Graph(nodes, isolated_env(None), Progress(sys.stderr, args.quiet))
    threading.Thread(target=import_report_modules, daemon=True).start()
    with signals_to(graph):
        try:
            with claimed_graph(graph, args.domain_id) as domain_id:
                print(
                    f"run_scenario: ROS_DOMAIN_ID {domain_id}, run folder {run_dir}",
                    file=sys.stderr,
                )
                if args.foxglove is not None:
                    print(
                        f"run_scenario: live view at ws://{FOXGLOVE_HOST}:{args.foxglove} "
                        "(Foxglove: Open connection, Foxglove WebSocket)",
                        file=sys.stderr,
                    )
                (run_dir / "pids.json").write_text(
                    json.dumps({n.name: n.process.pid for n in graph.nodes if n.process})
                )
                graph.run_until_recorded()
                return finish(graph, run_dir, scenario, args.allow_fallback)
        except DomainError:
            shutil.rmtree(run_dir, ignore_errors=True)  # nothing ran: nothing to keep
            raise


def import_report_modules() -> None:
    for module in REPORT_MODULES:
        importlib.import_module(module)


def finish(graph: Graph, run_dir: Path, scenario: Scenario, allow_fallback: bool) -> int:
    """Stop the graph in order, verify the bag, write the summary; the run's exit status."""
    bag = run_dir / "bag"
    if graph.interrupted:
        codes = graph.stop_in_order()
        print(
            f"\nrun_scenario: interrupted by signal {graph.interrupted}; stopped {codes}; "
            f"{bag_state(bag)}",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    if (failure := graph.failure()) is not None:
        graph.stop_in_order()
        print(
            f"\nrun_scenario: {failure}; logs in {run_dir / 'logs'}; {bag_state(bag)}",
            file=sys.stderr,
        )
        return EXIT_NODE_FAILED
    recorder = graph.node("recorder")
    recorder_rc = recorder.wait(STOP_TIMEOUT)  # it has ended: the bag is done
    stopping = StopInOrder(graph)  # the other nodes stop while the report is written
    stopping.start()
    print("", file=sys.stderr)
    if recorder_rc != 0:
        stopping.join()
        print(
            f"run_scenario: recorder exit {recorder_rc}: {recorder.last_error() or 'see its log'}; "
            f"logs in {run_dir / 'logs'}; {bag_state(bag)}",
            file=sys.stderr,
        )
        return EXIT_NODE_FAILED
    try:
        code = report(graph, run_dir, scenario, allow_fallback)
    finally:
        stopping.join()
    others = {n: rc for n, rc in stopping.codes.items() if n != "recorder"}
    after_end = [graph.node(n) for n, rc in others.items() if rc != 0 and n not in graph.dead]
    for node in after_end:  # the run and its bag are complete: the node failed all the same
        how = f"exited {node.returncode} after the end of the run"
        if node.killed:
            how = f"did not stop within {node.stop_timeout} s of SIGINT, and was killed"
        error = node.last_error()
        print(f"run_scenario: {node.name} {how}" + (f": {error}" if error else ""), file=sys.stderr)
    return code if code != EXIT_OK or not after_end else EXIT_NODE_FAILED


class StopInOrder(threading.Thread):
    """Graph.stop_in_order in a thread of its own; codes: each node's exit status."""

    def __init__(self, graph: Graph) -> None:
        super().__init__(name="stop-in-order", daemon=True)
        self.graph = graph
        self.codes: dict[str, int] = {}

    def run(self) -> None:
        self.codes = self.graph.stop_in_order()


def report(graph: Graph, run_dir: Path, scenario: Scenario, allow_fallback: bool) -> int:
    """The summary, with every fault and fallback named, and the exit status they give."""
    # see REPORT_MODULES
    from rail_abs_sim.bag import BagReadError, read_bag  # noqa: PLC0415
    from rail_abs_sim.faults import add_to_summary, fallbacks  # noqa: PLC0415
    from rail_abs_sim.run_report import write_run_report  # noqa: PLC0415

    try:
        bag = read_bag(run_dir / "bag")
    except BagReadError as exc:
        raise RunnerError(str(exc)) from exc
    summary, not_reached = write_run_report(run_dir, scenario, bag)
    found = fallbacks(bag)
    add_to_summary(run_dir, found)
    print(summary, file=sys.stdout)
    for label, name in (("bag", "bag"), ("plot", "speed_slip.png"), ("summary", "summary.md")):
        print(f"{label}: {run_dir / name}")
    for fallback in found:
        print(f"run_scenario: {fallback.line()}", file=sys.stderr)
    for missed in not_reached:
        print(f"run_scenario: not reached, {missed}", file=sys.stderr)
    for name in (n for n in graph.dead if n != "controller"):  # non-critical: the live view
        node = graph.node(name)
        error = node.last_error()
        print(
            f"run_scenario: {name} died mid-run (exit {node.returncode})"
            + (f": {error}" if error else "")
            + "; the run went on without it",
            file=sys.stderr,
        )
    if "controller" in graph.dead:
        print(
            f"run_scenario: controller died mid-run (exit {graph.node('controller').returncode}); "
            "the plant fell back to the driver's demand",
            file=sys.stderr,
        )
        return EXIT_CONTROLLER_DIED
    if found and not allow_fallback:
        print(
            f"run_scenario: the run stopped on the driver's demand in part (exit "
            f"{EXIT_FALLBACK}; --allow-fallback accepts it); see {run_dir / 'summary.md'}",
            file=sys.stderr,
        )
        return EXIT_FALLBACK
    return EXIT_OK


def bag_state(bag: Path) -> str:
    """Where the bag is, and whether the recorder closed it (else how to make it whole)."""
    if (bag / "metadata.yaml").exists():
        return f"bag kept at {bag}"
    if not bag.exists():
        return "no bag was recorded"
    return (
        f"bag {bag} is incomplete: the recorder did not close it (read it with "
        f"read_bag(..., partial=True), or rewrite its index with `reindex {bag}`)"
    )


def console_main() -> NoReturn:
    """run_scenario's console script: main(), and the process ends at once after it, its nodes
    stopped and its files closed (rail_abs_controller.entry.exit_now)."""
    exit_now(main())


if __name__ == "__main__":
    console_main()
