"""The node processes of a run: started, watched, stopped in order, and their logs read.

Each node is a child process in a session of its own, with its output in logs/<node>.log.
`Graph` knows which of them must live for the run to mean anything (`critical`), notices a
death at once, during start-up too, and stops the nodes one at a time (`Graph.stop`).
"""

from __future__ import annotations

import contextlib
import os
import re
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

from rail_abs_controller.entry import AT_GATE, NODE_LOG_ENV, START_GATE
from rail_abs_sim.domain import DomainError, claimed_domain

STOP_TIMEOUT = 20.0  # wall time a node gets to exit after SIGINT (s)
GATE_TIMEOUT = 120.0  # wall time for every node to import and reach its start gate (s)
DEPARTURE_TIME = 0.1  # wall time for the other nodes to take in one node's exit (s)
SOURCES = ("plant", "player")  # the nodes a run's messages start from
DDS_PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"  # read by Fast DDS 2.x, Jazzy's
PROGRESS_PREFIX = "progress:"
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
RUN_OVER = " run over: "  # in the plant's log line at the end of the run
# util-linux's setpriv makes the kernel send the node SIGINT when the runner dies, even by
# SIGKILL, so that no node outlives it (where setpriv is missing, nodes start without it)
SETPRIV = shutil.which("setpriv")
DIE_WITH_RUNNER = [SETPRIV, "--pdeathsig", "INT"] if SETPRIV else []
TASKSET = shutil.which("taskset")  # util-linux: a node's CPUs (NodeSpec.cpus); without it, any
# a line that says what went wrong: rclpy's error log, a node's "error:", an exception's last
ERROR_LINE = re.compile(r"\[ERROR\]|^error: |^[A-Za-z_.]*(Error|Exception): ")


class RunnerError(RuntimeError):
    """The graph could not be started or run."""


@dataclass
class NodeProcess:
    """One node of the graph as a child process."""

    name: str
    argv: list[str]
    log: Path
    critical: bool = True  # a death stops the run (False: the controller, which supervision covers)
    stop_timeout: float = STOP_TIMEOUT  # wall time it gets to exit after SIGINT (s)
    process: subprocess.Popen[str] | None = None
    stopped_by_runner: bool = False
    killed: bool = False  # it did not stop on SIGINT within stop_timeout
    pump: threading.Thread | None = None
    at_gate: threading.Event = field(default_factory=threading.Event)  # its AT_GATE line came

    def start(self, env: dict[str, str], on_line: Any = None) -> None:
        self.log.parent.mkdir(parents=True, exist_ok=True)
        self.log.write_text("")
        log = self.log.open("a")  # appended to by the node itself too (NODE_LOG_ENV)
        env = {**env, NODE_LOG_ENV: str(self.log.resolve())}
        self.process = start_with_stop_signals_blocked(self.argv, env, gated=START_GATE in env)

        def watch(line: str) -> None:
            if line.startswith(AT_GATE):
                self.at_gate.set()
            elif on_line is not None:
                on_line(line)

        self.pump = threading.Thread(
            target=_pump, args=(self.process.stdout, log, watch), daemon=True
        )
        self.pump.start()

    def reached_gate(self) -> bool:
        """At its start gate, or past waiting for it: exited (a death the graph reports)."""
        return self.at_gate.is_set() or self.returncode is not None

    @property
    def returncode(self) -> int | None:
        assert self.process is not None
        return self.process.poll()

    def interrupt(self) -> None:
        """SIGINT to the node's process group: the node, and whatever it started (a node of
        one's own may be a shell's child, with children of its own)."""
        if self.process is not None and self.process.poll() is None:
            self.stopped_by_runner = True
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, signal.SIGINT)

    def release(self, domain_id: int | None) -> None:
        """Open the node's start gate into the domain (None: close it, the run does not start)."""
        assert self.process is not None and self.process.stdin is not None
        with contextlib.suppress(OSError):  # a node that died at the gate: seen by the graph
            if domain_id is not None:
                self.process.stdin.write(f"{domain_id}\n")
            self.process.stdin.close()

    def wait(self, timeout: float) -> int:
        """Exit status, within timeout s; after that the node gets SIGINT (stop)."""
        assert self.process is not None
        try:
            self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.interrupt()
        return self.stopped()

    def stopped(self) -> int:
        """Exit status of a node that has had SIGINT, within stop_timeout s; after that it gets
        SIGUSR1 for a stack dump in its log, and SIGKILL."""
        assert self.process is not None
        try:
            rc = self.process.wait(self.stop_timeout)
        except subprocess.TimeoutExpired:
            self.killed = True
            self.process.send_signal(signal.SIGUSR1)  # the node dumps its stacks into its log
            time.sleep(1.0)
            self.process.kill()
            rc = self.process.wait()
        end_group(self.process.pid)
        if self.pump is not None:
            self.pump.join(timeout=5.0)  # the log is complete
        return rc

    def last_error(self) -> str:
        """The last line of the node's log that says what went wrong, or ''."""
        if not self.log.exists():
            return ""
        lines = self.log.read_text(errors="replace").splitlines()
        return next((line.strip() for line in reversed(lines) if ERROR_LINE.search(line)), "")


def end_group(pgid: int, grace: float = 1.0) -> None:
    """Stop what is left of a process group whose leader has exited (a node's children, left
    running): SIGTERM, and SIGKILL after grace s."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        deadline = time.monotonic() + grace
        try:
            os.killpg(pgid, sig)
            while time.monotonic() < deadline:
                time.sleep(0.02)
                os.killpg(pgid, 0)  # ProcessLookupError: the group is gone
        except ProcessLookupError:
            return


def start_with_stop_signals_blocked(
    argv: list[str], env: dict[str, str], gated: bool = False
) -> subprocess.Popen[str]:
    """A node's process, started with SIGINT and SIGTERM blocked (a mask survives exec): they
    wait, pending, until the node can take them (rail_abs_controller.entry unblocks them).
    Before, a signal in the node's first 0.1 s, while the interpreter itself starts, printed a
    traceback or was lost, and the node then ran on to its start timeout. gated: its stdin is
    a pipe, its start gate (Graph.release)."""
    with stop_signals_held():
        return subprocess.Popen(
            argv,
            env=env,
            stdin=subprocess.PIPE if gated else subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )


@contextlib.contextmanager
def stop_signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM blocked in this thread for the block, then delivered if they came: a
    process or thread started meanwhile inherits the mask."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _pump(stream: IO[str], log: IO[str], on_line: Any) -> None:
    """Copy a node's output into its log, line by line, until the node closes it. A log that
    cannot be written (a full disk) is left, and the output still drained: the node must never
    block on a full pipe."""
    with contextlib.suppress(OSError), log:
        for line in stream:
            if on_line is not None:
                on_line(line)
            try:
                log.write(line)
                log.flush()
            except OSError as exc:
                sys.stderr.write(f"run_scenario: cannot write {log.name}: {exc}\n")
                break
    for line in stream:  # drained, and still watched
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
    """The node processes of one run. The plant's log lines say where the run is: its first
    progress line that it runs, its "run over" line that it has ended (`watch`)."""

    nodes: list[NodeProcess]
    env: dict[str, str]
    progress: Any = None
    interrupted: int = 0
    running: bool = False  # the plant has taken its first step
    ended: bool = False  # the plant has reported the end of the run
    dead: list[str] = field(default_factory=list)  # nodes that died while the run went on
    dead_after_end: list[str] = field(default_factory=list)

    def start(self) -> None:
        for node in self.nodes:
            node.start(self.env, self.watch if node.name in SOURCES else None)

    def release(self, domain_id: int | None) -> None:
        """Let every gated node join the domain, all at once when each has reached its gate
        (None: tell them the run does not start). Nodes that joined a domain one by one, as
        each had imported, lost every command from the controller to the plant in 13 of 35
        runs here (Fast DDS 2.14: the plant's subscription had matched the controller's
        publisher, and no sample came); released together, none of 8 did, nor any run of the
        test suite, which always released them together."""
        deadline = time.monotonic() + GATE_TIMEOUT
        while domain_id is not None and not all(n.reached_gate() for n in self.nodes):
            if self.interrupted or time.monotonic() > deadline:
                break  # the nodes still importing get the domain when they are done
            time.sleep(0.01)
        for node in self.nodes:
            node.release(domain_id)

    def watch(self, line: str) -> None:
        """A line of the source's log (the plant's, or the player's)."""
        if line.startswith(PROGRESS_PREFIX):
            self.running = True
        elif RUN_OVER in line:
            self.ended = True
        if self.progress is not None:
            self.progress(line)

    def node(self, name: str) -> NodeProcess:
        return next(n for n in self.nodes if n.name == name)

    def run_until_recorded(self, poll: float = 0.05) -> None:
        """Until the recorder has checked and closed the bag (it ends on the end status), a
        node has died that the run cannot do without, or a signal came. Before the first
        step every node is needed; after it, the critical ones. The source of the run (plant
        or player) runs with stay_after_end, so that it outlives the delivery of its last
        messages."""
        recorder = self.node("recorder")
        while recorder.returncode is None and not self.interrupted:
            for node in self.nodes:
                if node is recorder or node.returncode is None or self.has_died(node.name):
                    continue
                (self.dead_after_end if self.ended else self.dead).append(node.name)
                if node.critical or not self.running:
                    return
            time.sleep(poll)

    def has_died(self, name: str) -> bool:
        return name in self.dead or name in self.dead_after_end

    def failure(self) -> str | None:
        """Why the run cannot stand, where a node died: which, when, and its last error."""
        fatal = [n for n in self.dead if self.node(n).critical or not self.running]
        if not fatal:
            return None
        when = "during start-up" if not self.running else "mid-run"
        parts = []
        for name in fatal:
            node = self.node(name)
            error = node.last_error()
            parts.append(
                f"{name} died {when} (exit {node.returncode})" + (f": {error}" if error else "")
            )
        return "; ".join(parts)

    def stop(self, names: Sequence[str] | None = None) -> dict[str, int]:
        """Interrupt the chosen nodes (in the order given) one at a time, each once the one
        before has exited and its departure has reached the rest.

        Nodes interrupted together destroy their DDS participants while each still takes in
        the others' departure, and Fast DDS 2.14 with rmw_fastrtps then deadlocked here a few times
        in some hundreds of node exits: rmw's destroy_participant waits in set_listener for a
        discovery callback that waits for a lock (seen with gdb; the node then needed SIGKILL)."""
        chosen = [self.node(n) for n in names] if names is not None else list(self.nodes)
        codes = {}
        for i, node in enumerate(chosen):
            running = node.returncode is None
            node.interrupt()
            codes[node.name] = node.stopped()
            if running and any(later.returncode is None for later in chosen[i + 1 :]):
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


def on_cpus(cpus: str) -> list[str]:
    """The command prefix that runs a process, every thread of it, on cpus ("": none)."""
    return [TASKSET, "--cpu-list", cpus] if cpus and TASKSET else []


def node_process(
    run_dir: Path,
    name: str,
    package: str,
    exe: str,
    params: dict[str, Any],
    critical: bool = True,
    cpus: str = "",
) -> NodeProcess:
    """One node, on cpus: its params file under run_dir/params, its log under run_dir/logs."""
    params_file = run_dir / "params" / f"{name}.yaml"  # the node's name is its executable's
    params_file.write_text(yaml.safe_dump({exe: {"ros__parameters": params}}))
    argv = [
        *DIE_WITH_RUNNER,
        *on_cpus(cpus),
        executable(package, exe),
        "--ros-args",
        "--params-file",
        str(params_file),
    ]
    return NodeProcess(name, argv, run_dir / "logs" / f"{name}.log", critical)


def own_node_process(
    run_dir: Path, name: str, command: Sequence[str], critical: bool, cpus: str = ""
) -> NodeProcess:
    """A node of one's own (its command line) on cpus, through rail_abs_sim.own_node: the start
    gate and the stop signals as the runner's nodes have them; its log under run_dir/logs."""
    argv = [
        *DIE_WITH_RUNNER,
        *on_cpus(cpus),
        sys.executable,
        "-m",
        "rail_abs_sim.own_node",
        *command,
    ]
    return NodeProcess(name, argv, run_dir / "logs" / f"{name}.log", critical)


def dds_profile() -> str:
    """The project's Fast DDS profile (config/fastdds.xml in rail_abs_sim's share folder)."""
    return str(Path(get_package_share_directory("rail_abs_sim")) / "config" / "fastdds.xml")


def isolated_env(domain_id: int | None) -> dict[str, str]:
    """The nodes' environment: their own ROS domain on this host (domain.claimed_domain), and
    the project's Fast DDS profile unless one is set already. domain_id None: the nodes wait
    at their start gate for it (claimed_graph)."""
    env = dict(os.environ)
    if domain_id is None:
        env.pop("ROS_DOMAIN_ID", None)
        env[START_GATE] = "1"
    else:
        env["ROS_DOMAIN_ID"] = str(domain_id)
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


@contextmanager
def claimed_graph(graph: Graph, requested: int | None) -> Iterator[int]:
    """Start the graph's nodes, claim a ROS domain while they import, and release them into it.

    The nodes import while the runner claims the domain (at most a look at its UDP ports,
    and where one is bound a listen of PROBE_TIME s for the nodes there), and wait at their
    start gate (rail_abs_controller.entry) until the domain is theirs. Where it is refused
    (DomainError), the gates close and the nodes exit without having joined any domain."""
    graph.start()
    try:
        with claimed_domain(requested) as domain_id:
            graph.release(domain_id)
            yield domain_id
    except DomainError:
        graph.release(None)
        for node in graph.nodes:
            node.wait(STOP_TIMEOUT)
        raise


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
