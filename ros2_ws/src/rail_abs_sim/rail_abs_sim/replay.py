"""Replay a recorded run into a controller under test, open loop (`replay_bag`).

    replay_bag BAG --out RUN_DIR [--plugin NAME] [-p KEY=VALUE ...] [--rate R] [--domain-id N]

The bag and every argument are checked before anything starts: a bag that is missing, empty,
damaged (truncated, CRC mismatch) or lacks the truth state and the demand is refused (exit 2).
The player then plays the bag's states into the controller, the recorder records its answers,
and the first command that differs from the recorded one is reported (exit 4), or none (0).
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rail_abs_controller import plugin_loader
from rail_abs_controller.errors import ControllerError
from rail_abs_controller.host import check_plugin
from rail_abs_sim.analysis.regression import compare_commands
from rail_abs_sim.bag import check_bag
from rail_abs_sim.bag.errors import BagReadError
from rail_abs_sim.domain import DomainError
from rail_abs_sim.graph import (
    STOP_TIMEOUT,
    Graph,
    RunnerError,
    claimed_graph,
    isolated_env,
    node_process,
    signals_to,
)
from rail_abs_sim.graph_description import plugin_parameters
from rail_abs_sim.runner import (
    EXIT_BAD_INPUT,
    EXIT_DIVERGED,
    EXIT_INTERRUPTED,
    EXIT_NODE_FAILED,
    EXIT_OK,
)

# what the player plays, and the commands the answers are compared with
REQUIRED_TOPICS = ("/rail/truth/state", "/rail/brake/demand", "/rail/brake/command")
MAX_RATE = 1000.0  # the player's rate parameter allows up to this (x real time)


class ReplayArgumentError(ValueError):
    """A replay_bag argument is outside what it allows."""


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
    parser.add_argument(
        "--domain-id", type=int, help="ROS_DOMAIN_ID for the graph (0-101; default: a free one)"
    )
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
    check_plugin(plugin_loader.load(args.plugin), params)
    return {"plugin": args.plugin, "wheel_radius": args.wheel_radius, **plugin_parameters(params)}


def check_arguments(args: argparse.Namespace) -> None:
    """ReplayArgumentError naming the first argument outside what it allows."""
    if not (math.isfinite(args.rate) and 0.0 <= args.rate <= MAX_RATE):
        msg = f"--rate = {args.rate!r} is outside [0, {MAX_RATE}] (0: lock-step)"
        raise ReplayArgumentError(msg)
    if not (math.isfinite(args.atol) and args.atol >= 0.0):
        msg = f"--atol = {args.atol!r} Pa must be finite and >= 0"
        raise ReplayArgumentError(msg)
    if not (math.isfinite(args.wheel_radius) and 0.1 <= args.wheel_radius <= 1.5):
        msg = f"--wheel-radius = {args.wheel_radius!r} m is outside [0.1, 1.5]"
        raise ReplayArgumentError(msg)
    if args.out.exists():
        msg = f"run folder {args.out} exists; choose another --out"
        raise ReplayArgumentError(msg)


def replay_main(argv: Sequence[str] | None = None) -> int:
    """`replay_bag BAG --out DIR [--plugin NAME] [-p threshold=0.15]`."""
    args = parse_replay_args(argv)
    try:
        check_arguments(args)
        controller = replay_parameters(args)
        check_bag(args.bag, REQUIRED_TOPICS)
        return replay(args, controller)
    except (ReplayArgumentError, ControllerError, BagReadError, DomainError, OSError) as exc:
        print(f"replay_bag: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RunnerError as exc:
        print(f"replay_bag: error: {exc}", file=sys.stderr)
        return EXIT_NODE_FAILED


def replay(args: argparse.Namespace, controller: dict[str, Any]) -> int:
    """Play the bag into the controller and compare its answers with the recorded ones."""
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
    ]  # the recorder last, as in runner.node_processes
    nodes = [node_process(args.out, name, pkg, exe, params) for name, pkg, exe, params in specs]
    graph = Graph(nodes, isolated_env(None))
    with signals_to(graph):
        try:
            with claimed_graph(graph, args.domain_id):
                graph.run_until_recorded()
                codes = {"recorder": graph.node("recorder").wait(STOP_TIMEOUT)}
                codes.update(graph.stop(["player", "controller"]))
        except DomainError:
            shutil.rmtree(args.out, ignore_errors=True)  # nothing ran: nothing to keep
            raise
    if graph.interrupted:
        print(f"replay_bag: interrupted by signal {graph.interrupted}", file=sys.stderr)
        return EXIT_INTERRUPTED
    if any(codes.values()):
        errors = [f"{n} exit {rc}: {graph.node(n).last_error()}" for n, rc in codes.items() if rc]
        print(f"replay_bag: {'; '.join(errors)}; see {args.out / 'logs'}", file=sys.stderr)
        return EXIT_NODE_FAILED
    divergence = compare_commands(args.bag, args.out / "bag", atol=args.atol)
    if divergence is None:
        print(f"replay_bag: commands identical to {args.bag}")
        return EXIT_OK
    print(f"replay_bag: first divergence: {divergence}")
    return EXIT_DIVERGED


if __name__ == "__main__":
    sys.exit(replay_main())
