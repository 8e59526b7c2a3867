"""The driver node: the scenario's brake-demand profile, answered for every plant state.

Each TruthState (step k, stamp t_k, position s_k) gets one BrakeDemand with the same stamp, so the
plant and the controller can join demand and state exactly (lock-step), and the profile may be
keyed on time or on position along the track.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from rclpy.node import Node

from rail_abs_controller.ros import (
    LOSSLESS_QOS,
    declare_int,
    declare_str,
    spin_node,
    wait_for_subscribers,
)
from rail_abs_msgs.msg import BrakeDemand, TruthState
from rail_abs_sim import topics
from rail_abs_sim.model.scenario import load_scenario


class Driver(Node):
    """Thin adapter over Scenario.demand_at."""

    def __init__(self) -> None:
        super().__init__("driver")
        path = declare_str(self, "scenario", "", "scenario YAML file with the driver profile")
        if not path:
            msg = "parameter scenario = '': give the scenario file, e.g. -p scenario:=paper.yaml"
            raise ValueError(msg)
        self.scenario = load_scenario(path)
        self._subscribers = declare_int(
            self, "expected_subscribers", 1, "subscribers to wait for before answering", 1, 100
        )
        self._pub = self.create_publisher(BrakeDemand, topics.DEMAND, LOSSLESS_QOS)
        self.create_subscription(TruthState, topics.TRUTH, self._answer, LOSSLESS_QOS)
        self.get_logger().info(f"driver profile of scenario {self.scenario.name!r}")

    def _answer(self, state: TruthState) -> None:
        if self._subscribers:
            wait_for_subscribers(self, self._pub, self._subscribers)
            self._subscribers = 0
        t = state.header.stamp.sec + state.header.stamp.nanosec * 1e-9
        fraction, emergency, pressure = self.scenario.demand_at(t, state.s)
        demand = BrakeDemand()
        demand.header.stamp = state.header.stamp
        demand.header.frame_id = state.header.frame_id
        demand.demand = float(fraction)
        demand.emergency = bool(emergency)
        demand.pressure = float(pressure)
        self._pub.publish(demand)


def main(args: Sequence[str] | None = None) -> int:
    """`ros2 run rail_abs_sim driver --ros-args -p scenario:=<file>`."""
    return spin_node(Driver, args)


if __name__ == "__main__":
    sys.exit(main())
