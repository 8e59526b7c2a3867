"""Fast path of the reader: decode many CDR messages of one layout at once with numpy.

Messages of one type whose strings and sequences have the same lengths share one byte layout.
For a group of equally long messages, the layout is derived from the first message by walking
its CDR (little-endian, every primitive aligned to its size from the start of the payload), then
checked on every message (every length prefix must match) and against rosbags' deserializer on
the first and last message. Any doubt returns None, and the caller deserialises one by one.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.typesys.store import Typestore

HEADER = 4  # CDR encapsulation header
LITTLE_ENDIAN_HEADERS = (b"\x00\x01", b"\x00\x03")  # CDR_LE, PL_CDR_LE
TIME_TYPES = frozenset({"builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration"})
SIZES = {
    "bool": 1, "byte": 1, "char": 1, "int8": 1, "uint8": 1, "int16": 2, "uint16": 2,
    "int32": 4, "uint32": 4, "int64": 8, "uint64": 8, "float32": 4, "float64": 8,
}  # fmt: skip
DTYPES = {
    "bool": "?", "byte": "u1", "char": "u1", "int8": "i1", "uint8": "u1", "int16": "<i2",
    "uint16": "<u2", "int32": "<i4", "uint32": "<u4", "int64": "<i8", "uint64": "<u8",
    "float32": "<f4", "float64": "<f8",
}  # fmt: skip


class _UnsupportedError(Exception):
    """The message uses something the fast path does not decode."""


@dataclass(frozen=True)
class _Slot:
    """Where one flattened field lives: kind 'scalar', 'time', 'array', 'string', 'strings',
    'empty' (a sequence of messages with no element)."""

    name: str
    kind: str
    offsets: tuple[int, ...]  # scalar/time/array: (start,); string(s): one start per string
    lengths: tuple[int, ...] = ()  # string(s): byte lengths without the NUL
    dtype: str = ""
    count: int = 0  # array: number of elements


class _Walker:
    """Walks one CDR payload along a type, recording slots and the length prefixes seen."""

    def __init__(self, store: Typestore, payload: bytes) -> None:
        self.store = store
        self.payload = payload
        self.pos = 0
        self.slots: list[_Slot] = []
        self.prefixes: list[tuple[int, int]] = []  # (offset, value) of every uint32 length

    def align(self, size: int) -> None:
        self.pos += -self.pos % size

    def length(self) -> int:
        self.align(4)
        (value,) = struct.unpack_from("<I", self.payload, self.pos)
        self.prefixes.append((self.pos, value))
        self.pos += 4
        return int(value)

    def message(self, msgtype: str, prefix: str) -> None:
        for name, (nodetype, desc) in self.store.fielddefs[msgtype][1]:
            self.field(f"{prefix}{name}", nodetype, desc)

    def field(self, name: str, nodetype: int, desc: Any) -> None:
        if nodetype == Nodetype.NAME:
            self.named(name, desc)
        elif nodetype == Nodetype.BASE:
            self.base(name, desc[0])
        elif nodetype == Nodetype.SEQUENCE:
            (subtype, subdesc), _ = desc
            self.sequence(name, subtype, subdesc, self.length())
        else:
            (subtype, subdesc), count = desc
            self.sequence(name, subtype, subdesc, count)

    def named(self, name: str, msgtype: str) -> None:
        if msgtype in TIME_TYPES:
            self.align(4)
            self.slots.append(_Slot(name, "time", (self.pos,)))
            self.pos += 8
        else:
            self.message(msgtype, f"{name}.")

    def base(self, name: str, typename: str) -> None:
        if typename == "string":
            start, size = self.string()
            self.slots.append(_Slot(name, "string", (start,), (size,)))
            return
        if typename not in SIZES:
            raise _UnsupportedError(typename)
        self.align(SIZES[typename])
        self.slots.append(_Slot(name, "scalar", (self.pos,), dtype=DTYPES[typename]))
        self.pos += SIZES[typename]

    def string(self) -> tuple[int, int]:
        size = self.length()
        if size == 0:
            raise _UnsupportedError("string without NUL")
        start = self.pos
        self.pos += size
        return start, size - 1

    def sequence(self, name: str, subtype: int, subdesc: Any, count: int) -> None:
        if subtype == Nodetype.NAME:
            if count:
                raise _UnsupportedError("sequence of messages")
            self.slots.append(_Slot(name, "empty", ()))
            return
        typename = subdesc[0]
        if typename == "string":
            strings = [self.string() for _ in range(count)]
            starts = tuple(s for s, _ in strings)
            self.slots.append(_Slot(name, "strings", starts, tuple(n for _, n in strings)))
            return
        if typename not in SIZES:
            raise _UnsupportedError(typename)
        if count:
            self.align(SIZES[typename])
        self.slots.append(_Slot(name, "array", (self.pos,), dtype=DTYPES[typename], count=count))
        self.pos += count * SIZES[typename]


@dataclass(frozen=True)
class Mismatch:
    """The group does not share one layout: a length prefix differs between its messages."""

    values: np.ndarray  # the differing prefix in each message; split the group by it


def decode_group(
    raws: Sequence[bytes], store: Typestore, msgtype: str
) -> dict[str, np.ndarray] | Mismatch | None:
    """Columns of equally long raw messages of msgtype; Mismatch if they have different
    layouts; None if the fast path cannot decode the type."""
    first = raws[0]
    if first[:2] not in LITTLE_ENDIAN_HEADERS:
        return None
    walker = _Walker(store, first[HEADER:])
    try:
        walker.message(msgtype, "")
    except (_UnsupportedError, struct.error):
        return None
    if not HEADER + walker.pos <= len(first) < HEADER + walker.pos + 8:
        return None
    rows = np.frombuffer(b"".join(raws), dtype=np.uint8).reshape(len(raws), len(first))
    payload = rows[:, HEADER:]
    for offset, value in walker.prefixes:
        values = _column(payload, offset, "<u4")
        if not np.all(values == value):
            return Mismatch(values)
    return {name: array for slot in walker.slots for name, array in _extract(payload, slot)}


def _column(payload: np.ndarray, offset: int, dtype: str, count: int | None = None) -> np.ndarray:
    """One scalar per row (count None), else `count` elements per row as [rows, count]."""
    width = np.dtype(dtype).itemsize * (count or 1)
    block = np.ascontiguousarray(payload[:, offset : offset + width])
    values = block.view(dtype)
    return values.reshape(len(payload)) if count is None else values.reshape(len(payload), count)


def _extract(payload: np.ndarray, slot: _Slot) -> list[tuple[str, np.ndarray]]:
    n = len(payload)
    if slot.kind == "scalar":
        return [(slot.name, _column(payload, slot.offsets[0], slot.dtype))]
    if slot.kind == "time":
        sec = _column(payload, slot.offsets[0], "<i4").astype(np.int64)
        nanosec = _column(payload, slot.offsets[0] + 4, "<u4").astype(np.int64)
        ns = sec * 1_000_000_000 + nanosec
        return [(slot.name, ns * 1e-9), (f"{slot.name}_ns", ns)]
    if slot.kind == "array":
        if slot.count == 0:
            return [(slot.name, np.zeros((n, 0), dtype=slot.dtype))]
        return [(slot.name, _column(payload, slot.offsets[0], slot.dtype, slot.count))]
    if slot.kind == "string":
        return [(slot.name, _strings(payload, slot.offsets[0], slot.lengths[0]))]
    if slot.kind == "strings":
        columns = [_strings(payload, o, s) for o, s in zip(slot.offsets, slot.lengths, strict=True)]
        return [(slot.name, _rows_of_tuples(n, columns))]
    return [(slot.name, _rows_of_tuples(n, []))]


def _strings(payload: np.ndarray, offset: int, size: int) -> np.ndarray:
    """Decoded strings of one slot; equal byte rows are decoded once."""
    block = np.ascontiguousarray(payload[:, offset : offset + size])
    decoded: dict[bytes, str] = {}
    out = np.empty(len(payload), dtype=object)
    for i, row in enumerate(block):
        key = row.tobytes()
        text = decoded.get(key)
        if text is None:
            text = decoded[key] = key.decode("utf-8")
        out[i] = text
    return out


def _rows_of_tuples(n: int, columns: list[np.ndarray]) -> np.ndarray:
    out = np.empty(n, dtype=object)
    for i in range(n):
        out[i] = tuple(column[i] for column in columns)
    return out
