"""Generated message classes by their `pkg/msg/Name` type string."""

from __future__ import annotations

import importlib
from functools import cache


@cache
def message_class(msgtype: str) -> type:
    """`rail_abs_msgs/msg/TruthState` -> rail_abs_msgs.msg.TruthState."""
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)
