"""Write the generated parts of the manual from the code that declares them: the topic contract
(topics.TYPES, who publishes each, rail_abs_controller.ros.qos_for) and the node set of a run
(graph_description.run_nodes), between the markers of docs/ros.md.

Usage:  source env.sh; python scripts/docs_reference.py [--check]
--check: write nothing; exit 1, naming the page, where the page differs from the code.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from rail_abs_controller.ros import qos_for
from rail_abs_sim import topics
from rail_abs_sim.graph_description import GraphOptions, run_nodes
from rail_abs_sim.model.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "ros.md"
BEGIN, END = "<!-- begin generated: {} -->", "<!-- end generated: {} -->"


def described(qos: QoSProfile) -> str:
    """A QoS profile in words: reliability, history and depth, durability."""
    reliability = {ReliabilityPolicy.RELIABLE: "reliable", ReliabilityPolicy.BEST_EFFORT:
                   "best-effort"}[qos.reliability]  # fmt: skip
    history = {HistoryPolicy.KEEP_LAST: f"keep-last {qos.depth}", HistoryPolicy.KEEP_ALL:
               "keep-all"}[qos.history]  # fmt: skip
    durability = {DurabilityPolicy.VOLATILE: "volatile", DurabilityPolicy.TRANSIENT_LOCAL:
                  "**transient-local**"}[qos.durability]  # fmt: skip
    return f"{reliability}, {history}, {durability}"


def topic_table() -> str:
    lines = ["| topic | type | published by | QoS |", "|---|---|---|---|"]
    for topic, msgtype in topics.TYPES.items():
        package, _, name = msgtype.split("/")
        lines.append(f"| `{topic}` | {package}/{name} | {topics.PUBLISHER[topic]} | "
                     f"{described(qos_for(topic))} |")  # fmt: skip
    return "\n".join(lines)


def node_table() -> str:
    path = ROOT / "ros2_ws" / "src" / "rail_abs_sim" / "scenarios" / "paper.yaml"
    nodes = run_nodes(load_scenario(path), path, Path("runs/paper/bag"), GraphOptions())
    lines = ["| node | package | executable | critical | parameters `run_scenario` gives |",
             "|---|---|---|---|---|"]  # fmt: skip
    for node in nodes:
        given = ", ".join(f"`{key}`" for key in node.parameters)
        critical = "yes" if node.critical else "no: the run goes on without it"
        lines.append(f"| {node.name} | {node.package} | `{node.executable}` | {critical} | "
                     f"{given} |")  # fmt: skip
    return "\n".join(lines)


PARTS = {"topics": topic_table, "nodes": node_table}


def rendered(text: str) -> str:
    """text with each generated part replaced by the code's."""
    for name, make in PARTS.items():
        begin, end = BEGIN.format(name), END.format(name)
        head, found, rest = text.partition(begin)
        if not found or end not in rest:
            raise SystemExit(f"{PAGE}: no {begin} ... {end} markers")
        text = f"{head}{begin}\n{make()}\n{end}{rest.partition(end)[2]}"
    return text


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare, write nothing")
    args = parser.parse_args()
    text = PAGE.read_text()
    new = rendered(text)
    if args.check:
        if new != text:
            print(
                f"{PAGE} differs from the code: run python scripts/docs_reference.py",
                file=sys.stderr,
            )
            return 1
        return 0
    PAGE.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
