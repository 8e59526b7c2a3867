"""Run one scenario through the node graph: each node its own process, in an isolated domain.

    run_scenario SCENARIO.yaml [--out RUN_DIR] [--mode lockstep|realtime] [--domain-id N]
                 [--sched-priority P]

The runner validates the scenario before starting anything, starts the controller (unless the
scenario has none), the driver, the plant and the recorder, shows progress, and stops everything
when the plant reports the end. It then verifies the bag and writes the run folder:
`bag/` (rosbag2/MCAP), `summary.md`, `summary.json`, `speed_slip.png` (Figure-6-style),
`brake.png`, and `logs/` with every node's output. If a node dies, the runner names it, stops
the rest (the recorder closes the bag) and exits non-zero. A dead controller is the case the
plant's supervision exists for, so the run goes on to the end on the driver's demand, and the
runner still exits non-zero.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml
from ament_index_python.packages import (
    PackageNotFoundError,
    get_package_prefix,
    get_package_share_directory,
)

from rail_abs_controller import plugin_loader
from rail_abs_controller.errors import ControllerError
from rail_abs_sim.analysis.regression import compare_commands
from rail_abs_sim.model.errors import ScenarioError
from rail_abs_sim.model.scenario import Scenario, load_scenario
from rail_abs_sim.run_report import write_run_report

EXIT_OK = 0
EXIT_NODE_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_CONTROLLER_DIED = 3
EXIT_DIVERGED = 4
EXIT_INTERRUPTED = 130
STOP_TIMEOUT = 20.0  # wall time a node gets to exit after SIGINT (s)
DEPARTURE_TIME = 0.1  # wall time for the other nodes to take in one node's exit (s)
SOURCES = ("plant", "player")  # the nodes a run's messages start from
DDS_PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"  # read by Fast DDS 2.x, Jazzy's
PROGRESS_PREFIX = "progress:"
# util-linux's setpriv makes the kernel send the node SIGINT when the runner dies, even by
# SIGKILL, so that no node outlives it (where setpriv is missing, nodes start without it)
SETPRIV = shutil.which("setpriv")
DIE_WITH_RUNNER = [SETPRIV, "--pdeathsig", "INT"] if SETPRIV else []


class RunnerError(RuntimeError):
    """The graph could not be started or run."""


@dataclass
class NodeProcess:
    """One node of the graph as a child process."""

    name: str
    argv: list[str]
    log: Path
    critical: bool = True  # a death stops the run (False: the controller, which supervision covers)
    process: subprocess.Popen[str] | None = None
    stopped_by_runner: bool = False
    pump: threading.Thread | None = None

    def start(self, env: dict[str, str], on_line: Any = None) -> None:
        self.log.parent.mkdir(parents=True, exist_ok=True)
        log = self.log.open("w")
        self.process = subprocess.Popen(
            self.argv,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        self.pump = threading.Thread(
            target=_pump, args=(self.process.stdout, log, on_line), daemon=True
        )
        self.pump.start()

    @property
    def returncode(self) -> int | None:
        assert self.process is not None
        return self.process.poll()

    def interrupt(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.stopped_by_runner = True
            self.process.send_signal(signal.SIGINT)

    def wait(self, timeout: float, abort: Any = None) -> int:
        """Exit status. After timeout s, or once abort() turns true (a signal to the runner), the
        node gets SIGINT and STOP_TIMEOUT s more to stop cleanly (the recorder closes its bag);
        then SIGUSR1 for a stack dump in its log, and SIGKILL."""
        assert self.process is not None
        deadline = time.monotonic() + timeout
        interrupted = False
        while (rc := self.process.poll()) is None:
            if not interrupted and (time.monotonic() > deadline or (abort is not None and abort())):
                self.interrupt()
                interrupted = True
                deadline = time.monotonic() + STOP_TIMEOUT
            if time.monotonic() > deadline:
                self.process.send_signal(signal.SIGUSR1)  # the node dumps its stacks into its log
                time.sleep(1.0)
                self.process.kill()
                rc = self.process.wait()
                break
            time.sleep(0.02)
        if self.pump is not None:
            self.pump.join(timeout=5.0)  # the log is complete
        return rc


def _pump(stream: IO[str], log: IO[str], on_line: Any) -> None:
    with log:
        for line in stream:
            log.write(line)
            log.flush()
            if on_line is not None:
                on_line(line)


def executable(package: str, name: str) -> str:
    """Where ros2 run finds a node: <prefix>/lib/<package>/<name>."""
    try:
        path = Path(get_package_prefix(package)) / "lib" / package / name
    except PackageNotFoundError as exc:
        msg = f"package {package} is not installed; source env.sh first"
        raise RunnerError(msg) from exc
    if not path.exists():
        msg = f"executable {path} not found; build the workspace (scripts/setup.sh)"
        raise RunnerError(msg)
    return str(path)


@dataclass
class Graph:
    """The node processes of one run."""

    nodes: list[NodeProcess]
    env: dict[str, str]
    progress: Any = None
    interrupted: int = 0
    dead: list[str] = field(default_factory=list)

    def start(self) -> None:
        for node in self.nodes:
            on_line = self.progress if node.name == "plant" else None
            node.start(self.env, on_line)

    def node(self, name: str) -> NodeProcess:
        return next(n for n in self.nodes if n.name == name)

    def run_until_recorded(self, poll: float = 0.05) -> None:
        """Until the recorder has checked and closed the bag (it ends on the end status), a
        critical node has died, or a signal came. The source of the run (plant or player) runs
        with stay_after_end, so that it outlives the delivery of its last messages."""
        recorder = self.node("recorder")
        while recorder.returncode is None and not self.interrupted:
            for node in self.nodes:
                if node is recorder or node.returncode is None or node.name in self.dead:
                    continue
                self.dead.append(node.name)
                if node.critical:
                    return
            time.sleep(poll)

    def stop(self, names: Sequence[str] | None = None) -> dict[str, int]:
        """Interrupt the chosen nodes (in the order given) one at a time, each once the one
        before has exited and its departure has reached the rest.

        Nodes interrupted together destroy their DDS participants while each still takes in
        the others' departure, and Fast DDS 2.14 with rmw_fastrtps then deadlocked here a few times
        in some hundreds of node exits: rmw's destroy_participant waits in set_listener for a
        discovery callback that waits for a lock (seen with gdb; the node then needed SIGKILL)."""
        chosen = [self.node(n) for n in names] if names is not None else list(self.nodes)
        codes = {}
        for node in chosen:
            running = node.returncode is None
            node.interrupt()
            codes[node.name] = node.wait(STOP_TIMEOUT)
            if running:
                time.sleep(DEPARTURE_TIME)
        return codes

    def stop_in_order(self) -> dict[str, int]:
        """Stop a run cut short: the source (plant or player) first, so that nothing new is
        sent; then the nodes that answer it; the recorder last, which takes what is still in
        flight into the bag before it closes it."""
        names = [n.name for n in self.nodes if n.process is not None]
        sources = [n for n in names if n in SOURCES]
        answering = [n for n in names if n not in SOURCES and n != "recorder"]
        return self.stop([*sources, *answering, *(n for n in names if n == "recorder")])


def node_processes(
    scenario: Scenario,
    scenario_path: Path,
    run_dir: Path,
    mode: str,
    dt: float = 0.0,
    driver_every_step: bool = False,
    sched_priority: int = 0,
) -> list[NodeProcess]:
    """The graph for a scenario, with one params file per node under run_dir/params.

    sched_priority > 0 runs the plant and the controller, whom the lock-step cycle waits on in
    turn, at that SCHED_FIFO priority, and the recorder one below (recorder_priority). The
    driver, which answers rarely, keeps the default scheduler."""
    params_dir = run_dir / "params"
    params_dir.mkdir(parents=True)
    has_controller = scenario.controller is not None
    specs: list[tuple[str, str, str, dict[str, Any], bool]] = []
    if has_controller:
        specs.append(
            (
                "controller",
                "rail_abs_controller",
                "controller_host",
                {
                    **controller_parameters(scenario),
                    "expected_subscribers": 2,  # plant, recorder
                    "sched_priority": sched_priority,
                },
                False,
            )
        )
    specs += [
        (
            "driver",
            "rail_abs_sim",
            "driver",  # its demand goes to the plant, the recorder and the controller, if any
            {
                "scenario": str(scenario_path),
                "expected_subscribers": 2 + has_controller,
                "every_step": driver_every_step,
            },
            True,
        ),
        (
            "plant",
            "rail_abs_sim",
            "plant",
            {
                "scenario": str(scenario_path),
                "mode": mode,
                "expect_controller": has_controller,
                "controller_inputs": controller_inputs(scenario),
                "expect_recorder": True,
                "dt": dt,
                "stay_after_end": True,
                "sched_priority": sched_priority,
            },
            True,
        ),
        # The recorder starts last, so that each writer tends to match it after the nodes that
        # answer: Fast DDS sends a sample to its readers one after the other, and a send that
        # wakes a sleeping process costs tens of us here (measured gain: docs/benchmarks.md).
        # Nothing depends on it: plant, controller and driver wait for the recorder.
        (
            "recorder",
            "rail_abs_sim",
            "recorder",
            {
                "bag": str(run_dir / "bag"),
                "lockstep": mode == "lockstep" and has_controller,
                "nice": 10,
                "sched_priority": recorder_priority(sched_priority),
            },
            True,
        ),
    ]
    return [
        node_process(run_dir, name, package, exe, params, critical)
        for name, package, exe, params, critical in specs
    ]


def recorder_priority(sched_priority: int) -> int:
    """The recorder's SCHED_FIFO priority beside plant and controller at sched_priority: one
    below, so that it never delays them, yet still at FIFO. Left at the default scheduler, it
    was starved behind them, fell steps behind, and lost the samples in flight when a node died
    (a SIGKILLed controller, a SIGTERM to the runner; docs/benchmarks.md)."""
    return max(sched_priority - 1, 1) if sched_priority else 0


def node_process(
    run_dir: Path, name: str, package: str, exe: str, params: dict[str, Any], critical: bool = True
) -> NodeProcess:
    """One node: its params file under run_dir/params, its log under run_dir/logs."""
    params_file = run_dir / "params" / f"{name}.yaml"  # the node's name is its executable's
    params_file.write_text(yaml.safe_dump({exe: {"ros__parameters": params}}))
    argv = [
        *DIE_WITH_RUNNER,
        executable(package, exe),
        "--ros-args",
        "--params-file",
        str(params_file),
    ]
    return NodeProcess(name, argv, run_dir / "logs" / f"{name}.log", critical)


def controller_parameters(scenario: Scenario) -> dict[str, Any]:
    """Controller host parameters from the scenario's controller section."""
    assert scenario.controller is not None
    params: dict[str, Any] = {"plugin": scenario.controller}
    params.update({key: float(value) for key, value in scenario.controller_params.items()})
    params["wheel_radius"] = float(scenario.params.r0)
    return params


def controller_inputs(scenario: Scenario) -> str:
    """The optional inputs the scenario's controller reads, as the plant's parameter wants them."""
    if scenario.controller is None:
        return ""
    return ",".join(sorted(plugin_loader.load(scenario.controller).INPUTS))


def check_controller(scenario: Scenario) -> None:
    """Refuse an unknown plugin or bad plugin parameters before any process starts."""
    if scenario.controller is None:
        return
    try:
        cls = plugin_loader.load(scenario.controller)
        cls(scenario.params.n_axles, dict(scenario.controller_params))
    except ControllerError as exc:
        msg = f"scenario field controller: {exc}"
        raise ControllerError(msg) from exc


def dds_profile() -> str:
    """The project's Fast DDS profile (config/fastdds.xml in rail_abs_sim's share folder)."""
    return str(Path(get_package_share_directory("rail_abs_sim")) / "config" / "fastdds.xml")


def isolated_env(domain_id: int | None) -> dict[str, str]:
    """The nodes' environment: their own ROS domain on this host, and the project's Fast DDS
    profile unless one is set already."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id if domain_id is not None else 1 + os.getpid() % 100)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault(DDS_PROFILE_ENV, dds_profile())
    return env


class Progress:
    """Shows the plant's progress lines on one terminal line (or one line each, if not a tty)."""

    def __init__(self, stream: IO[str], quiet: bool) -> None:
        self.stream = stream
        self.quiet = quiet
        self.last = ""

    def __call__(self, line: str) -> None:
        if not line.startswith(PROGRESS_PREFIX):
            return
        self.last = line[len(PROGRESS_PREFIX) :].strip()
        if self.quiet:
            return
        if self.stream.isatty():
            self.stream.write(f"\r{self.last}   ")
        else:
            self.stream.write(self.last + "\n")
        self.stream.flush()


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="run_scenario", description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", type=Path, help="scenario YAML file")
    parser.add_argument(
        "--out", type=Path, help="run folder to create (default runs/<name>-<time>)"
    )
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    parser.add_argument("--dt", type=float, default=0.0, help="control period override (s)")
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID for the graph (0-101)")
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
    return parser.parse_args(argv)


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


def default_run_dir(scenario: Scenario) -> Path:
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{scenario.name}-{stamp}"


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        check_controller(scenario)
    except (ScenarioError, ControllerError, OSError) as exc:
        print(f"run_scenario: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.domain_id is not None and not 0 <= args.domain_id <= 101:
        print(
            f"run_scenario: error: --domain-id = {args.domain_id} is outside [0, 101]",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    if (error := sched_priority_error(args.sched_priority)) is not None:
        print(f"run_scenario: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    run_dir = args.out or default_run_dir(scenario)
    if run_dir.exists():
        print(
            f"run_scenario: error: run folder {run_dir} exists; choose another --out",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    try:
        return run(scenario, args.scenario.resolve(), run_dir, args)
    except RunnerError as exc:
        print(f"run_scenario: error: {exc}", file=sys.stderr)
        return EXIT_NODE_FAILED


def run(scenario: Scenario, scenario_path: Path, run_dir: Path, args: argparse.Namespace) -> int:
    run_dir.mkdir(parents=True)
    graph = Graph(
        node_processes(
            scenario,
            scenario_path,
            run_dir,
            args.mode,
            args.dt,
            args.driver_every_step,
            args.sched_priority,
        ),
        isolated_env(args.domain_id),
        Progress(sys.stderr, args.quiet),
    )

    with signals_to(graph):
        graph.start()
        (run_dir / "pids.json").write_text(
            json.dumps({n.name: n.process.pid for n in graph.nodes if n.process is not None})
        )
        graph.run_until_recorded()
        return finish(graph, run_dir, scenario)


@contextmanager
def signals_to(graph: Graph) -> Iterator[None]:
    """SIGINT and SIGTERM set graph.interrupted while the graph runs; whatever happens, no
    node outlives the runner (the nodes run in sessions of their own, so signals to the
    runner's terminal do not reach them)."""

    def on_signal(signum: int, _frame: object) -> None:
        graph.interrupted = signum

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        graph.stop_in_order()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def finish(graph: Graph, run_dir: Path, scenario: Scenario) -> int:
    """Stop the graph in order, verify the bag, write the summary; the run's exit status."""
    if graph.interrupted:
        codes = graph.stop_in_order()
        print(
            f"\nrun_scenario: interrupted by signal {graph.interrupted}; stopped {codes}; "
            f"bag kept at {run_dir / 'bag'}",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    failed_critical = [n for n in graph.dead if graph.node(n).critical]
    if failed_critical:
        died = {name: graph.node(name).returncode for name in graph.dead}
        graph.stop_in_order()
        print(
            f"\nrun_scenario: node(s) died: {died}; see {run_dir / 'logs'}; "
            f"bag kept at {run_dir / 'bag'}",
            file=sys.stderr,
        )
        return EXIT_NODE_FAILED

    recorder_rc = graph.node("recorder").wait(STOP_TIMEOUT)  # it has ended: the bag is done
    others = {n: rc for n, rc in graph.stop_in_order().items() if n != "recorder"}
    codes = {"recorder": recorder_rc, **others}
    print("", file=sys.stderr)
    if recorder_rc != 0 or any(rc != 0 for name, rc in others.items() if name not in graph.dead):
        print(f"run_scenario: node exit codes {codes}; see {run_dir / 'logs'}", file=sys.stderr)
        return EXIT_NODE_FAILED
    summary = write_run_report(run_dir, scenario)
    print(summary, file=sys.stdout)
    for label, name in (("bag", "bag"), ("plot", "speed_slip.png"), ("summary", "summary.md")):
        print(f"{label}: {run_dir / name}")
    if graph.dead:
        print(
            f"run_scenario: controller died mid-run (exit {codes.get('controller')}); the plant "
            "fell back to the driver's demand",
            file=sys.stderr,
        )
        return EXIT_CONTROLLER_DIED
    return EXIT_OK


def parse_replay_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="replay_bag",
        description="Play a recorded run into a controller, record its answers, and report the "
        "first command that differs from the recorded one (open-loop regression).",
    )
    parser.add_argument("bag", type=Path, help="recorded bag folder")
    parser.add_argument("--out", type=Path, required=True, help="run folder to create")
    parser.add_argument("--plugin", default="bang_bang", help="controller plugin or module:Class")
    parser.add_argument(
        "-p",
        "--param",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="controller parameter, repeatable",
    )
    parser.add_argument("--wheel-radius", type=float, default=0.42, help="r0 (m)")
    parser.add_argument("--rate", type=float, default=0.0, help="0: lock-step; >0: x real time")
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID for the graph (0-101)")
    parser.add_argument("--atol", type=float, default=1.0, help="pressure tolerance (Pa)")
    return parser.parse_args(argv)


def replay_parameters(args: argparse.Namespace) -> dict[str, Any]:
    """Controller host parameters from --plugin and -p KEY=VALUE, validated by the plugin."""
    params: dict[str, float] = {}
    for item in args.param:
        key, sep, value = item.partition("=")
        try:
            params[key] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            msg = f"-p {item!r}: expected KEY=VALUE with a number"
            raise ControllerError(msg)
    plugin_loader.load(args.plugin)(1, params)
    return {"plugin": args.plugin, "wheel_radius": args.wheel_radius, **params}


def replay_main(argv: Sequence[str] | None = None) -> int:
    """`replay_bag BAG --out DIR [--plugin NAME] [-p threshold=0.15]`."""
    args = parse_replay_args(argv)
    try:
        controller = replay_parameters(args)
    except ControllerError as exc:
        print(f"replay_bag: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not (args.bag / "metadata.yaml").exists():
        print(f"replay_bag: error: {args.bag} is not a rosbag2 folder", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.out.exists():
        print(f"replay_bag: error: run folder {args.out} exists", file=sys.stderr)
        return EXIT_BAD_INPUT
    params_dir = args.out / "params"
    params_dir.mkdir(parents=True)
    specs = [
        (
            "controller",
            "rail_abs_controller",
            "controller_host",
            {**controller, "expected_subscribers": 2},
        ),  # player, recorder
        (
            "player",
            "rail_abs_sim",
            "player",
            {"bag": str(args.bag.resolve()), "rate": args.rate, "stay_after_end": True},
        ),
        ("recorder", "rail_abs_sim", "recorder", {"bag": str(args.out / "bag"), "lockstep": False}),
    ]  # the recorder last, as in node_processes
    try:
        nodes = [node_process(args.out, name, pkg, exe, params) for name, pkg, exe, params in specs]
    except RunnerError as exc:
        print(f"replay_bag: error: {exc}", file=sys.stderr)
        return EXIT_NODE_FAILED
    graph = Graph(nodes, isolated_env(args.domain_id))
    with signals_to(graph):
        graph.start()
        graph.run_until_recorded()
        codes = {"recorder": graph.node("recorder").wait(STOP_TIMEOUT)}
        codes.update(graph.stop(["player", "controller"]))
    if graph.interrupted:
        print(f"replay_bag: interrupted by signal {graph.interrupted}", file=sys.stderr)
        return EXIT_INTERRUPTED
    if any(codes.values()):
        print(f"replay_bag: node exit codes {codes}; see {args.out / 'logs'}", file=sys.stderr)
        return EXIT_NODE_FAILED
    divergence = compare_commands(args.bag, args.out / "bag", atol=args.atol)
    if divergence is None:
        print(f"replay_bag: commands identical to {args.bag}")
        return EXIT_OK
    print(f"replay_bag: first divergence: {divergence}")
    return EXIT_DIVERGED


if __name__ == "__main__":
    sys.exit(main())
