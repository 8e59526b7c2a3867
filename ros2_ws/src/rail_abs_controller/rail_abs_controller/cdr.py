"""Fixed-layout CDR: a message type's bytes packed and unpacked with one `struct`, for hot paths.

Messages of one type whose strings and sequences keep their lengths (a run's frame id, its axle
count) share one byte layout. `FixedLayout.of(sample)` derives it from a sample message, as
rmw_fastrtps writes it: little-endian CDR after a 4-byte encapsulation header, every primitive
aligned to its size from the end of that header, strings and sequences prefixed by a uint32
length. It then checks the layout against rclpy's own serialisation of the sample, and refuses
(CdrLayoutError) where they differ, so a wrong layout is never used.

The layout's slots are the message's variable values in field order: `header.stamp.sec`,
`header.stamp.nanosec`, then every number, and every sequence as `count` numbers. Strings and
sequence lengths are fixed by the sample: a sequence of numbers at one or more elements, a
sequence of messages only at none. `encode(values)` packs the slots into message bytes
(padding zeroed) that rclpy publishes as they are. `decode(data)` returns the slots, or None for
bytes of another layout (another length somewhere), which the caller then deserialises the
usual way.
"""

from __future__ import annotations

import re
import struct
from array import array
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from operator import attrgetter, itemgetter
from typing import Any

from rclpy.serialization import deserialize_message, serialize_message

from rail_abs_controller.errors import CdrLayoutError

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR little-endian
_CODES = {
    "boolean": "?", "octet": "B", "char": "B", "uint8": "B", "int8": "b", "uint16": "H",
    "int16": "h", "uint32": "I", "int32": "i", "uint64": "Q", "int64": "q", "float": "f",
    "double": "d",
}  # fmt: skip
_SEQUENCE = re.compile(r"sequence<(\w+)(?:, *\d+)?>")
_ARRAY = re.compile(r"(\w+)\[(\d+)\]")
_STRING = re.compile(r"string(?:<=\d+)?")


@dataclass(frozen=True)
class Slot:
    """One field's place among the slots: start index, and the count of a sequence or array
    (None for a single value)."""

    name: str  # dotted field name, e.g. "header.stamp.sec"
    start: int  # index of its first value among the slots
    count: int | None  # number of values of a sequence or array; None for a scalar


class _Builder:
    """Walks a sample message, laying out its fields as struct codes with their alignment."""

    def __init__(self) -> None:
        self.codes: list[str] = []
        self.template: list[Any] = []  # every struct argument, constants filled in
        self.variable: list[int] = []  # positions in template of the slots
        self.slots: list[Slot] = []
        self.offset = 0  # from the end of the encapsulation header

    def _put(self, code: str, size: int, count: int, value: Any = None, slot: bool = True) -> None:
        pad = -self.offset % size
        if pad:
            self.codes.append(f"{pad}x")
        self.codes.append(code * count)
        self.offset += pad + size * count
        for _ in range(count):
            if slot:
                self.variable.append(len(self.template))
            self.template.append(value)

    def number(self, name: str, code: str, count: int | None = None) -> None:
        self.slots.append(Slot(name, len(self.variable), count))
        self._put(code, struct.calcsize(code), 1 if count is None else count)

    def length(self, value: int) -> None:
        self._put("I", 4, 1, value, slot=False)

    def string(self, name: str, text: str) -> None:
        if "\x00" in text:
            msg = f"field {name}: a string holding NUL (rclpy cuts it there) has no fixed layout"
            raise CdrLayoutError(msg)
        data = text.encode() + b"\x00"
        self.length(len(data))
        self.codes.append(f"{len(data)}s")
        self.template.append(data)
        self.offset += len(data)

    def message(self, msg: Any, prefix: str = "") -> None:
        for field, kind in msg.get_fields_and_field_types().items():
            self.field(f"{prefix}{field}", kind, getattr(msg, field))

    def field(self, name: str, kind: str, value: Any) -> None:
        if kind in _CODES:
            self.number(name, _CODES[kind])
        elif _STRING.fullmatch(kind):
            self.string(name, value)
        elif (seq := _SEQUENCE.fullmatch(kind)) and seq.group(1) in _CODES:
            if len(value) == 0:
                # Fast CDR writes no padding after an empty sequence, but rclpy's length counts
                # it, so its bytes end in unwritten ones: nothing to check a layout against
                msg = f"field {name}: an empty sequence of numbers has no checkable layout"
                raise CdrLayoutError(msg)
            self.length(len(value))
            self.number(name, _CODES[seq.group(1)], len(value))
        elif (arr := _ARRAY.fullmatch(kind)) and arr.group(1) in _CODES:
            self.number(name, _CODES[arr.group(1)], int(arr.group(2)))
        elif "/" in kind and "<" not in kind and "[" not in kind:
            self.message(value, f"{name}.")
        elif kind.startswith("sequence<") and len(value) == 0:
            self.length(0)  # a sequence of messages, empty in the sample: fixed at empty
        else:
            msg = f"field {name}: {kind!r} has no fixed layout (a non-empty sequence of messages)"
            raise CdrLayoutError(msg)


class FixedLayout:
    """The byte layout of one message type at fixed string and sequence lengths."""

    def __init__(self, builder: _Builder) -> None:
        self._struct = struct.Struct("<" + "".join(builder.codes))
        self._template = tuple(builder.template)
        self._variable = tuple(builder.variable)
        variable = set(builder.variable)
        constants = [i for i in range(len(builder.template)) if i not in variable]
        self._constants = tuple(builder.template[i] for i in constants)
        self._pick_constants = _picker(constants)
        self._pick_variable = _picker(self._variable)
        self._runs = _runs(self._variable)
        self.slots = {slot.name: slot for slot in builder.slots}
        # the slots after the stamp, with their getters (values_from)
        self._tail = tuple((slot, attrgetter(slot.name)) for slot in builder.slots[2:])
        self._padding = b""
        self.size = len(ENCAPSULATION) + self._struct.size

    @classmethod
    def of(cls, sample: Any) -> FixedLayout:
        """The layout of sample's type at sample's lengths, checked against rclpy's bytes."""
        builder = _Builder()
        builder.message(sample)
        layout = cls(builder)
        expected = serialize_message(sample)
        tail = len(expected) - layout.size
        if not 0 <= tail <= 3:  # rmw may pad the end to a multiple of 4 bytes
            msg = (
                f"{type(sample).__name__}: {len(expected)} bytes from rclpy, {layout.size} laid out"
            )
            raise CdrLayoutError(msg)
        layout._padding = bytes(tail)
        layout.size = len(expected)
        # padding bytes are not compared: rclpy leaves whatever was in memory there
        values = layout._values_of(sample)
        decoded = layout.decode(expected)  # compared as bytes: NaN != NaN
        if decoded is None or layout.encode(decoded) != layout.encode(values):
            msg = f"{type(sample).__name__}: the derived layout disagrees with rclpy's CDR"
            raise CdrLayoutError(msg)
        return layout

    def _values_of(self, msg: Any) -> list[Any]:
        values: list[Any] = []
        for slot in self.slots.values():
            value = attrgetter(slot.name)(msg)
            if slot.count is None:
                values.append(value)
            else:
                values.extend(value)
        return values

    def values_from(self, source: Any, sec: int, nanosec: int) -> list[Any]:
        """Slot values for encode: the first two slots (a header stamp, a Clock's time) from sec
        and nanosec, every other slot from source's attribute of the same (dotted) name."""
        values: list[Any] = [sec, nanosec]
        for slot, get in self._tail:
            value = get(source)
            if slot.count is None:
                values.append(value)
            elif len(value) == slot.count:
                values.extend(value)
            else:
                msg = f"{slot.name}: {len(value)} values for a layout of {slot.count}"
                raise CdrLayoutError(msg)
        return values

    def index(self, name: str) -> int | slice:
        """Where a field's values are among the slots: an index, or a slice for a sequence."""
        slot = self.slots[name]
        return slot.start if slot.count is None else slice(slot.start, slot.start + slot.count)

    def encode(self, values: Sequence[Any]) -> bytes:
        """Message bytes from the slot values, in field order."""
        if len(values) != len(self._variable):
            msg = f"{len(values)} values for a layout of {len(self._variable)} slots"
            raise CdrLayoutError(msg)
        args = list(self._template)
        for position, start, count in self._runs:
            args[position : position + count] = values[start : start + count]
        return ENCAPSULATION + self._struct.pack(*args) + self._padding

    def decode(self, data: bytes) -> tuple[Any, ...] | None:
        """The slot values of message bytes, or None if the bytes have another layout. Bytes
        received from DDS may end in up to 3 more, the padding to a multiple of 4."""
        if not self.size <= len(data) <= self.size + 3 or data[:4] != ENCAPSULATION:
            return None
        args = self._struct.unpack_from(data, 4)
        if self._pick_constants(args) != self._constants:
            return None
        return self._pick_variable(args)


def _picker(positions: Sequence[int]) -> Callable[[Sequence[Any]], tuple[Any, ...]]:
    """The items at positions, as a tuple (operator.itemgetter, which gives one item bare)."""
    if not positions:
        return lambda _: ()
    get = itemgetter(*positions)
    return get if len(positions) > 1 else lambda seq: (get(seq),)


def _runs(positions: Sequence[int]) -> tuple[tuple[int, int, int], ...]:
    """The runs of consecutive positions: (first position, its index in positions, length)."""
    runs: list[tuple[int, int, int]] = []
    for index, position in enumerate(positions):
        if runs and runs[-1][0] + runs[-1][2] == position:
            first, start, count = runs[-1]
            runs[-1] = (first, start, count + 1)
        else:
            runs.append((position, index, 1))
    return tuple(runs)


class FieldReader:
    """Reads some number or sequence fields of raw messages of one type, fast: through the fixed
    layout of the first message, deserialising only a message that does not fit it (which then
    gives the layout for the next ones)."""

    def __init__(self, msg_type: type, names: Sequence[str]) -> None:
        self._type = msg_type
        self._names = tuple(names)
        self._layout: FixedLayout | None = None
        self._where: tuple[int | slice, ...] = ()
        self.message: Any = None  # the last message deserialised: its strings hold for the rest
        self.deserialised = 0  # messages that did not fit the layout (the first included)

    def read(self, data: bytes) -> tuple[Any, ...]:
        """The named fields (dotted for nested ones) of one message, in the order given,
        sequences as tuples."""
        if self._layout is not None and (values := self._layout.decode(data)) is not None:
            return tuple(values[i] for i in self._where)
        self.message = msg = deserialize_message(data, self._type)
        self.deserialised += 1
        try:
            self._layout = FixedLayout.of(msg)
            self._where = tuple(self._layout.index(name) for name in self._names)
        except CdrLayoutError:
            self._layout = None
        return tuple(_plain(attrgetter(name)(msg)) for name in self._names)


def _plain(value: Any) -> Any:
    """A field as decode gives it: sequences as tuples."""
    return tuple(value) if isinstance(value, list | tuple | array) else value
