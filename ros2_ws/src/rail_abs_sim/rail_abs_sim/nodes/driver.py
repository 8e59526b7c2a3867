"""The driver node: the scenario's brake-demand profile, published when it changes.

The driver reads every TruthState (stamp t_k, position s_k). When its last demand does not cover
that state, it publishes a BrakeDemand stamped t_k, with the horizons up to which it holds: the
next time and the next position at which the profile steps (Scenario.demand_horizon). The plant
and the controller then know the demand of every state exactly (lock-step) without the driver
answering each one, and the profile may be keyed on time or on position along the track. Once
it has sent the final demand, whose horizons are both infinite, no later state needs an answer:
the driver leaves the truth topic, and the plant no longer delivers each state to it. With
`every_step` the driver answers every state instead, each demand covering its own stamp only.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence

from rclpy.node import Node

from rail_abs_controller.ros import (
    LOSSLESS_QOS,
    MessageLoop,
    declare_bool,
    declare_int,
    declare_str,
    demand_holds,
    qos_for,
    run_node,
    stamp_seconds,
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
        self._every_step = declare_bool(
            self, "every_step", False, "answer every state, not only where the demand changes"
        )
        self._last: BrakeDemand | None = None
        self._pub = self.create_publisher(BrakeDemand, topics.DEMAND, qos_for(topics.DEMAND))
        self._states = self.create_subscription(
            TruthState, topics.TRUTH, self._answer, LOSSLESS_QOS
        )
        self.final_demand_sent = False
        self.get_logger().info(f"driver profile of scenario {self.scenario.name!r}")

    def _answer(self, state: TruthState) -> None:
        if self._subscribers:
            wait_for_subscribers(self, self._pub, self._subscribers)
            self._subscribers = 0
        if self._last is not None and demand_holds(self._last, state.header.stamp, state.s):
            return
        t = stamp_seconds(state.header.stamp)
        fraction, emergency, pressure = self.scenario.demand_at(t, state.s)
        demand = BrakeDemand()
        demand.header.stamp = state.header.stamp
        demand.header.frame_id = state.header.frame_id
        demand.demand = float(fraction)
        demand.emergency = bool(emergency)
        demand.pressure = float(pressure)
        if not self._every_step:
            demand.valid_until_time, demand.valid_until_distance = self.scenario.demand_horizon(
                t, state.s
            )
        self._pub.publish(demand)
        self._last = demand
        horizons = (demand.valid_until_time, demand.valid_until_distance)
        self.final_demand_sent = not self._every_step and horizons == (math.inf, math.inf)

    def stop_listening(self, loop: MessageLoop) -> None:
        """After the final demand, which holds for every later state: no state needs an answer,
        so the driver leaves the truth topic and its readers' deliveries stop."""
        self.destroy_subscription(self._states)
        loop.refresh()
        self.get_logger().info("final demand sent: no longer reading the truth state")


def drive(node: Driver, loop: MessageLoop) -> None:
    """Answer states until the final demand, then serve until SIGINT or SIGTERM."""
    while not node.final_demand_sent:
        loop.spin_once(0.1)
    node.stop_listening(loop)
    loop.spin_until(lambda: False)


def main(args: Sequence[str] | None = None) -> int:
    """`ros2 run rail_abs_sim driver --ros-args -p scenario:=<file>`."""
    return run_node(Driver, drive, args)


if __name__ == "__main__":
    sys.exit(main())
