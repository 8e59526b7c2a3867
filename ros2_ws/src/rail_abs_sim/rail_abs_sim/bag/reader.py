"""Read rosbag2/MCAP bags into typed time series per topic, through rosbags.

Every field of a topic's message type becomes one numpy array with one row per message, under
its dotted path ("header.stamp", "v", "omega_left"):

- numeric and bool scalars: 1-D arrays of the field's dtype;
- builtin_interfaces Time/Duration: float64 seconds, plus "<name>_ns" as int64 nanoseconds;
- numeric sequences: 2-D arrays [n_msgs, n_axles] (an object array of 1-D arrays if the length
  changes between messages);
- strings: object arrays of str; string sequences: object arrays of tuples of str;
- sequences of messages (BrakeStatus.events): object arrays of tuples of dicts of the
  element's flattened fields.

The types come from the schemas embedded in the bag (so bags from ``ros2 bag record`` read
too), with the project's typestore as fallback for bags without schemas.

Bad input. By default (``partial=False``) a missing, corrupt or truncated bag raises
BagReadError naming the file and the problem. With ``partial=True`` a .mcap whose end is missing
(recording cut off, file truncated in the middle of a chunk, metadata.yaml not written) is read
sequentially: every message of every complete chunk is kept, the incomplete chunk and everything
after it is dropped, and the result has ``partial=True`` and ``problem`` saying what was wrong.
Chunk CRCs are verified in both modes: a corrupt chunk raises BagCorruptError naming the file,
the chunk and its byte offset, also with ``partial=True``.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.records import Channel, Message, Schema
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from .columnar import Mismatch, decode_group
from .errors import BagCorruptError, BagReadError, TopicMissingError
from .mcapscan import McapScan, find_damage
from .types import typestore as project_typestore

MCAP_MAGIC = b"\x89MCAP0\r\n"
TIME_TYPES = frozenset({"builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration"})
NUMPY_DTYPES = {
    "bool": np.bool_, "byte": np.uint8, "char": np.uint8, "int8": np.int8, "uint8": np.uint8,
    "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
    "int64": np.int64, "uint64": np.uint64, "float32": np.float32, "float64": np.float64,
}  # fmt: skip
PROGRESS_EVERY = 20_000
MAX_SPLITS = 8  # layout splits of one length group before falling back to rosbags

Progress = Callable[[int, int], None]
"""Progress callback: (messages read so far, total messages or 0 when unknown)."""


@dataclass(frozen=True)
class TopicSeries:
    """The messages of one topic as columns. t is the bag timestamp in s (simulated time)."""

    topic: str
    msgtype: str
    t: np.ndarray
    fields: Mapping[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.t)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.fields[name]
        except KeyError:
            known = ", ".join(self.fields)
            raise KeyError(f"{self.topic} has no field {name!r} (fields: {known})") from None


@dataclass(frozen=True)
class BagData:
    """A bag read into per-topic series. partial/problem: see the module docstring."""

    path: Path
    series: Mapping[str, TopicSeries]
    partial: bool = False
    problem: str | None = None
    msgtypes: Mapping[str, str] = field(default_factory=dict)

    @property
    def topics(self) -> tuple[str, ...]:
        return tuple(self.series)

    @property
    def message_count(self) -> int:
        return sum(len(s) for s in self.series.values())

    def resolve(self, topic: str) -> str | None:
        """The bag's name for topic: itself, else the one topic under a namespace ending
        with it ('/rail/truth/state' finds '/train1/rail/truth/state'); None if none or several."""
        if topic in self.series:
            return topic
        matches = [name for name in self.series if _under_namespace(name, topic)]
        return matches[0] if len(matches) == 1 else None

    def __contains__(self, topic: object) -> bool:
        return isinstance(topic, str) and self.resolve(topic) is not None

    def __getitem__(self, topic: str) -> TopicSeries:
        name = self.resolve(topic)
        if name is None:
            raise TopicMissingError(topic, self.topics)
        return self.series[name]


def _under_namespace(name: str, topic: str) -> bool:
    return topic.startswith("/") and name.endswith(topic)


def read_bag(
    path: Path | str,
    *,
    topics: Iterable[str] | None = None,
    partial: bool = False,
    progress: Progress | None = None,
) -> BagData:
    """Read a rosbag2 folder or a single .mcap file. topics: only these (default all)."""
    path = Path(path)
    wanted = frozenset(topics) if topics is not None else None
    if not path.exists():
        raise BagReadError(path, "no such file or folder")
    try:
        return _read_indexed(path, wanted, progress)
    except BagReadError as err:
        mcap = _mcap_file(path)
        if not partial or mcap is None or isinstance(err, BagCorruptError):
            raise
        if not _starts_as_mcap(mcap):
            raise BagReadError(path, f"{mcap.name} is not an MCAP file (bad magic)") from None
        if not _has_footer(mcap):
            return _read_partial(path, mcap, wanted, progress, err.problem)
        if mcap == path:  # a complete .mcap that is corrupt inside: nothing to recover
            raise
        # Only metadata.yaml is missing: the .mcap itself is complete.
        indexed = _read_indexed(mcap, wanted, progress)
        return BagData(path, indexed.series, True, err.problem, indexed.msgtypes)


# --- indexed read through rosbags AnyReader ---------------------------------------------------


def _read_indexed(path: Path, wanted: frozenset[str] | None, progress: Progress | None) -> BagData:
    problem = _precheck(path)
    if problem:
        raise BagReadError(path, problem)
    try:
        with AnyReader([path], default_typestore=project_typestore()) as reader:
            connections = [c for c in reader.connections if _wanted(c.topic, wanted)]
            msgtypes = {c.topic: c.msgtype for c in connections}
            stream = (
                (conn.topic, t_ns, raw)
                for conn, t_ns, raw in reader.messages(connections=connections)
            )
            total = sum(c.msgcount for c in connections)
            columns = _collect(stream, msgtypes, reader.typestore, total, progress)
    except BagReadError:
        raise
    except Exception as err:  # rosbags, zstd and struct raise many types on corrupt input
        # rosbags says "Chunk checksum mismatch." without where: a scan finds the chunk.
        raise find_damage(path, _mcap_file(path)) or BagReadError(path, _describe(err)) from err
    return BagData(path, columns, msgtypes=msgtypes)


def _wanted(topic: str, wanted: frozenset[str] | None) -> bool:
    """Selected: no selection, or asked for by name or by name under a namespace."""
    return wanted is None or topic in wanted or any(_under_namespace(topic, w) for w in wanted)


def _precheck(path: Path) -> str | None:
    """A clear description of the commonest problems, before rosbags meets them."""
    if path.is_dir() and not (path / "metadata.yaml").exists():
        mcap = _mcap_file(path)
        if mcap is None:
            return "not a rosbag2 folder: no metadata.yaml and no .mcap file"
        return "metadata.yaml is missing (was the recording cut off?); read with partial=True"
    mcap = _mcap_file(path)
    if mcap is not None and not _has_footer(mcap):
        size = mcap.stat().st_size
        return (
            f"{mcap.name} is truncated or corrupt: no MCAP footer at its end ({size} bytes); "
            "the recording was probably cut off. Read with partial=True to keep complete chunks"
        )
    return None


def _mcap_file(path: Path) -> Path | None:
    if path.is_file():
        return path if path.suffix == ".mcap" else None
    found = sorted(path.glob("*.mcap"))
    return found[0] if found else None


def _starts_as_mcap(mcap: Path) -> bool:
    with mcap.open("rb") as stream:
        return stream.read(len(MCAP_MAGIC)) == MCAP_MAGIC


def _has_footer(mcap: Path) -> bool:
    with mcap.open("rb") as stream:
        head = stream.read(8)
        if head != MCAP_MAGIC or mcap.stat().st_size < 2 * len(MCAP_MAGIC) + 37:
            return False
        stream.seek(-len(MCAP_MAGIC), 2)
        return stream.read() == MCAP_MAGIC


def _describe(err: BaseException) -> str:
    text = str(err) or type(err).__name__
    return f"{text} ({type(err).__name__})"


# --- partial read of the complete chunks ------------------------------------------------------


def _read_partial(
    path: Path,
    mcap: Path,
    wanted: frozenset[str] | None,
    progress: Progress | None,
    first_problem: str,
) -> BagData:
    schemas: dict[int, Any] = {}
    channels: dict[int, tuple[str, str]] = {}
    messages: list[tuple[str, int, bytes]] = []
    scan = McapScan(mcap, path)
    for record in scan.records():  # a corrupt chunk raises BagCorruptError
        _take_record(record, schemas, channels, messages, wanted)
    stop = scan.tail or "the file ends after its last complete record"
    store = _store_from_schemas(schemas)
    msgtypes = {topic: msgtype for topic, msgtype in channels.values()}
    messages.sort(key=operator.itemgetter(1))
    try:
        columns = _collect(iter(messages), msgtypes, store, len(messages), progress)
    except Exception as err:
        raise BagReadError(path, f"partial read failed: {_describe(err)}") from err
    problem = f"{first_problem}; partial read kept {len(messages)} messages ({stop})"
    return BagData(path, columns, partial=True, problem=problem, msgtypes=msgtypes)


def _take_record(
    record: Any,
    schemas: dict[int, Any],
    channels: dict[int, tuple[str, str]],
    messages: list[tuple[str, int, bytes]],
    wanted: frozenset[str] | None,
) -> None:
    if isinstance(record, Message):
        channel = channels.get(record.channel_id)
        if channel is not None and _wanted(channel[0], wanted):
            messages.append((channel[0], record.log_time, record.data))
    elif isinstance(record, Channel):
        schema = schemas.get(record.schema_id)
        msgtype = schema.name if schema is not None else ""
        channels[record.id] = (record.topic, msgtype)
    elif isinstance(record, Schema):
        schemas[record.id] = record


def _store_from_schemas(schemas: Mapping[int, Any]) -> Typestore:
    """The bag's embedded types, and the project's for the types the bag does not define: a bag
    recorded with an older definition reads with its own."""
    embedded: dict[str, Any] = {}
    for schema in schemas.values():
        if schema.encoding == "ros2msg":
            embedded.update(get_types_from_msg(schema.data.decode("utf-8"), schema.name))
    store = get_typestore(Stores.EMPTY)
    store.register({k: v for k, v in project_typestore().fielddefs.items() if k not in embedded})
    store.register(embedded)
    return store


# --- messages to columns ----------------------------------------------------------------------


@dataclass(frozen=True)
class _Column:
    name: str
    get: Callable[[Any], Any]
    kind: str  # "scalar", "string", "time", "array", "strings", "messages"
    dtype: Any = None
    element: tuple[_Column, ...] = ()


def _collect(
    stream: Iterator[tuple[str, int, bytes]],
    msgtypes: Mapping[str, str],
    store: Typestore,
    total: int,
    progress: Progress | None,
) -> dict[str, TopicSeries]:
    stamps: dict[str, list[int]] = {topic: [] for topic in msgtypes}
    raws: dict[str, list[bytes]] = {topic: [] for topic in msgtypes}
    for done, (topic, t_ns, raw) in enumerate(stream, start=1):
        stamps[topic].append(t_ns)
        raws[topic].append(raw)
        if progress is not None and done % PROGRESS_EVERY == 0:
            progress(done, total)
    read = sum(len(s) for s in stamps.values())
    if progress is not None and (read == 0 or read % PROGRESS_EVERY):
        progress(read, total)
    series = {}
    for topic, msgtype in msgtypes.items():
        fields = _topic_fields(raws[topic], msgtype, store)
        t = np.asarray(stamps[topic], dtype=np.int64) * 1e-9
        series[topic] = TopicSeries(topic, msgtype, t, fields)
    return series


def _topic_fields(raws: list[bytes], msgtype: str, store: Typestore) -> dict[str, np.ndarray]:
    """Columns of one topic. Each group of equally long messages is decoded at once by the
    columnar fast path when it can and agrees with rosbags on the group's first and last
    message; otherwise message by message through rosbags."""
    layout = _columns(store, msgtype, "")
    lengths = np.fromiter((len(r) for r in raws), dtype=np.int64, count=len(raws))
    parts: list[tuple[np.ndarray, dict[str, np.ndarray]]] = []
    for length in np.unique(lengths):
        index = np.flatnonzero(lengths == length)
        _decode(raws, index, store, msgtype, layout, parts, depth=0)
    if not parts:
        return _deserialize([], store, msgtype, layout)
    return _merge(parts, len(raws))


def _decode(
    raws: list[bytes],
    index: np.ndarray,
    store: Typestore,
    msgtype: str,
    layout: tuple[_Column, ...],
    parts: list[tuple[np.ndarray, dict[str, np.ndarray]]],
    depth: int,
) -> None:
    """Decode raws[index] into parts; split groups whose layouts differ (a few levels deep)."""
    group = [raws[i] for i in index]
    result = decode_group(group, store, msgtype)
    if isinstance(result, Mismatch) and depth < MAX_SPLITS:
        for value in np.unique(result.values):
            sub = index[result.values == value]
            _decode(raws, sub, store, msgtype, layout, parts, depth + 1)
        return
    if isinstance(result, dict) and _agrees(result, group, store, msgtype, layout):
        parts.append((index, result))
    else:
        parts.append((index, _deserialize(group, store, msgtype, layout)))


def _deserialize(
    raws: list[bytes], store: Typestore, msgtype: str, layout: tuple[_Column, ...]
) -> dict[str, np.ndarray]:
    """Columns through rosbags' deserializer, one message at a time."""
    values: list[list[Any]] = [[] for _ in layout]
    deserialize = store.deserialize_cdr
    for raw in raws:
        msg = deserialize(raw, msgtype)
        for column, bucket in zip(layout, values, strict=True):
            bucket.append(column.get(msg))
    fields: dict[str, np.ndarray] = {}
    for column, bucket in zip(layout, values, strict=True):
        fields.update(_to_arrays(column, bucket))
    return fields


def _agrees(
    fields: Mapping[str, np.ndarray],
    raws: list[bytes],
    store: Typestore,
    msgtype: str,
    layout: tuple[_Column, ...],
) -> bool:
    """The fast path's first and last rows equal rosbags' decoding of those messages."""
    picks = [0, len(raws) - 1]
    reference = _deserialize([raws[i] for i in picks], store, msgtype, layout)
    if set(reference) != set(fields):
        return False
    return all(
        _same(expected[row], fields[name][pick])
        for name, expected in reference.items()
        for row, pick in enumerate(picks)
    )


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray | np.generic) and a.dtype.kind in "biuf":
        other = np.asarray(b)
        return (
            a.shape == other.shape
            and a.dtype == other.dtype
            and bool(np.array_equal(a, other, equal_nan=a.dtype.kind == "f"))
        )
    return bool(a == b)


def _merge(parts: list[tuple[np.ndarray, dict[str, np.ndarray]]], n: int) -> dict[str, np.ndarray]:
    """Put the groups' rows back in message order."""
    if len(parts) == 1:
        return parts[0][1]
    order = np.concatenate([index for index, _ in parts])
    merged = {}
    for name in parts[0][1]:
        arrays = [fields[name] for _, fields in parts]
        if len({(a.dtype, a.shape[1:]) for a in arrays}) == 1:
            out = np.empty((n, *arrays[0].shape[1:]), dtype=arrays[0].dtype)
            out[order] = np.concatenate(arrays)
        else:  # e.g. the axle count changes: one object per row
            out = np.empty(n, dtype=object)
            for (index, _), array in zip(parts, arrays, strict=True):
                for row, i in enumerate(index):
                    out[i] = array[row]
        merged[name] = out
    return merged


def _columns(store: Typestore, msgtype: str, prefix: str) -> tuple[_Column, ...]:
    """Flatten msgtype's fields into columns with getters from the message root."""
    columns: list[_Column] = []
    for name, (nodetype, desc) in store.fielddefs[msgtype][1]:
        path = f"{prefix}{name}"
        columns.extend(_field_columns(store, path, nodetype, desc))
    return tuple(columns)


def _field_columns(store: Typestore, path: str, nodetype: int, desc: Any) -> list[_Column]:
    getter = operator.attrgetter(path)
    if nodetype == Nodetype.NAME:
        if desc in TIME_TYPES:
            return [_Column(path, getter, "time")]
        return list(_columns(store, desc, f"{path}."))
    if nodetype == Nodetype.BASE:
        base = desc[0]
        kind = "string" if base in {"string", "wstring"} else "scalar"
        return [_Column(path, getter, kind, NUMPY_DTYPES.get(base))]
    (subtype, subdesc), _ = desc
    if subtype == Nodetype.BASE:
        base = subdesc[0]
        if base in {"string", "wstring"}:
            return [_Column(path, getter, "strings")]
        return [_Column(path, getter, "array", NUMPY_DTYPES.get(base))]
    element = _columns(store, subdesc, "") if subtype == Nodetype.NAME else ()
    return [_Column(path, getter, "messages", element=element)]


def _to_arrays(column: _Column, values: list[Any]) -> dict[str, np.ndarray]:
    name = column.name
    if column.kind == "time":
        ns = np.fromiter((v.sec * 1_000_000_000 + v.nanosec for v in values), np.int64, len(values))
        return {name: ns * 1e-9, f"{name}_ns": ns}
    if column.kind == "scalar":
        return {name: np.asarray(values, dtype=column.dtype)}
    if column.kind == "array":
        return {name: _stack(values, column.dtype)}
    if column.kind == "strings":
        return {name: _objects([tuple(v) for v in values])}
    if column.kind == "messages":
        return {name: _objects([tuple(_flat(e, column.element) for e in v) for v in values])}
    return {name: _objects(values)}


def _stack(values: list[Any], dtype: Any) -> np.ndarray:
    if not values:
        return np.zeros((0, 0), dtype=dtype)
    if len({len(v) for v in values}) == 1:
        return np.asarray(np.stack(values), dtype=dtype)
    return _objects([np.asarray(v, dtype=dtype) for v in values])


def _objects(values: list[Any]) -> np.ndarray:
    array = np.empty(len(values), dtype=object)
    for i, value in enumerate(values):
        array[i] = value
    return array


def _flat(element: Any, columns: tuple[_Column, ...]) -> dict[str, Any]:
    """One message of a message sequence as a dict of its flattened fields (Time as s)."""
    flat: dict[str, Any] = {}
    for column in columns:
        value = column.get(element)
        if column.kind == "time":
            value = value.sec + value.nanosec * 1e-9
        elif column.kind == "scalar":
            value = value.item() if hasattr(value, "item") else value
        flat[column.name] = value
    return flat
