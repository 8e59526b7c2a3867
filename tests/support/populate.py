"""Fill any ROS message with deterministic, field-specific values, and check them on arrival.

Used by the cross-process round-trip test: the publisher and the checker regenerate the same
values from the same seed, so every field of every type is compared, nested ones included.
"""

from __future__ import annotations

import importlib
import math
import re
from typing import Any

_ARRAY = re.compile(r"^sequence<(.+?)(?:, ?\d+)?>$|^(.+?)\[(\d+)\]$")
_SIZES = 3  # entries in every unbounded sequence


def message_class(type_name: str) -> type:
    """`pkg/msg/Name` -> the generated Python class."""
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _scalar(kind: str, seed: int) -> Any:
    if kind == "boolean":
        return seed % 2 == 1
    if kind in ("float", "double"):
        return seed * 1.25 + 0.5
    if kind == "string":
        return f"value-{seed}"
    if kind in ("octet", "uint8", "char", "byte"):
        return seed % 251
    if kind.startswith("uint"):
        return seed * 7 + 3
    if kind.startswith("int"):
        return -(seed * 5 + 2)
    return None  # a nested message


def populate(msg: Any, seed: int = 1) -> Any:
    """Set every field of msg from seed; nested messages and sequences recurse."""
    for index, (field, kind) in enumerate(msg.get_fields_and_field_types().items()):
        setattr(msg, field, _value(getattr(msg, field), kind, seed * 31 + index))
    return msg


def _value(current: Any, kind: str, seed: int) -> Any:
    match = _ARRAY.match(kind)
    if match:
        element = match.group(1) or match.group(2)
        count = int(match.group(3)) if match.group(3) else _SIZES
        if _scalar(element, 0) is None:
            cls = message_class(_ros_name(element))
            return [populate(cls(), seed + i) for i in range(count)]
        values = [_scalar(element, seed + i) for i in range(count)]
        return bytes(values) if element in ("octet", "byte") else values
    scalar = _scalar(kind, seed)
    if scalar is None:
        return populate(current, seed)
    return scalar


def _ros_name(kind: str) -> str:
    pkg, name = kind.split("/")
    return f"{pkg}/msg/{name}"


def differences(got: Any, want: Any, prefix: str = "") -> list[str]:
    """Field paths where got and want differ (empty when identical)."""
    if hasattr(want, "get_fields_and_field_types"):
        out: list[str] = []
        for field in want.get_fields_and_field_types():
            out += differences(getattr(got, field), getattr(want, field), f"{prefix}.{field}")
        return out
    if isinstance(want, (list, tuple)) or (hasattr(want, "__len__") and not isinstance(want, str)):
        got_list, want_list = list(got), list(want)
        if len(got_list) != len(want_list):
            return [f"{prefix}: length {len(got_list)} != {len(want_list)}"]
        out = []
        for i, (g, w) in enumerate(zip(got_list, want_list, strict=True)):
            out += differences(g, w, f"{prefix}[{i}]")
        return out
    if isinstance(want, float) and math.isclose(got, want, rel_tol=0, abs_tol=0):
        return []
    return [] if got == want else [f"{prefix}: {got!r} != {want!r}"]
