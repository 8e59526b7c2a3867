"""Cross-talk: a topic of the run with more publishers than the run has nodes for it.

Two graphs in one ROS domain hear each other: each plant would take the other's commands, each
recorder would record both runs. The runner keeps a domain to one run (runner.claim_domain);
the plant and the recorder check the topic contract's publishers and fail the run, naming what
they found, should another graph join anyway.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

from rclpy.node import Node

CHECK_PERIOD = 0.5  # wall time between two looks for foreign publishers (s)


def foreign_publishers(node: Node, allowed: Mapping[str, int]) -> str | None:
    """The error for the first topic with more publishers than allowed[topic], naming them;
    None where every topic has at most its allowed count."""
    for topic, count in allowed.items():
        if node.count_publishers(topic) > count:
            return foreign_detail(node, topic, count)
    return None


def foreign_detail(node: Node, topic: str, allowed: int) -> str:
    """The error for a topic with more publishers than allowed, naming them."""
    name = node.resolve_topic_name(topic)
    found = [
        f"{info.node_namespace.rstrip('/')}/{info.node_name}"
        for info in node.get_publishers_info_by_topic(name)
    ]
    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    return (
        f"foreign publisher on {name}: {len(found)} publishers {found} where the run has "
        f"{allowed}; another graph shares ROS_DOMAIN_ID {domain}"
    )
