"""The topic contract (docs/ros.md): names, relative so that a namespace separates
runs, and types."""

from __future__ import annotations

CLOCK = "/clock"
TRUTH = "rail/truth/state"
SENSORS = "rail/sensors/axle_speed"
DEMAND = "rail/brake/demand"
COMMAND = "rail/brake/command"
BRAKE_STATUS = "rail/brake/status"
ABS_STATUS = "rail/abs/status"
SIM_STATUS = "rail/sim/status"
TIMING = "rail/sim/timing"

TYPES: dict[str, str] = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    TRUTH: "rail_abs_msgs/msg/TruthState",
    SENSORS: "rail_abs_msgs/msg/AxleSpeed",
    DEMAND: "rail_abs_msgs/msg/BrakeDemand",
    COMMAND: "rail_abs_msgs/msg/BrakeCommand",
    BRAKE_STATUS: "rail_abs_msgs/msg/BrakeStatus",
    ABS_STATUS: "rail_abs_msgs/msg/AbsStatus",
    SIM_STATUS: "rail_abs_msgs/msg/SimStatus",
    TIMING: "rail_abs_msgs/msg/ControlTiming",
}

# Topics the plant publishes; SimStatus reports a published count for each.
PLANT_TOPICS = (CLOCK, TRUTH, SENSORS, BRAKE_STATUS, SIM_STATUS, TIMING)

# The node of the graph that publishes each topic (docs/ros.md)
PUBLISHER: dict[str, str] = {
    **dict.fromkeys(PLANT_TOPICS, "plant"),
    DEMAND: "driver",
    COMMAND: "controller",
    ABS_STATUS: "controller",
}


def resolved(topic: str, namespace: str = "/") -> str:
    """Absolute name of a relative topic under namespace (what a bag records)."""
    if topic.startswith("/"):
        return topic
    base = namespace.rstrip("/")
    return f"{base}/{topic}" if base else f"/{topic}"
