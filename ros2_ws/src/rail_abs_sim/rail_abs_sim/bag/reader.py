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
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader  # plain mcap: no DeprecationWarning (mcap_ros2 has one)
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from .errors import BagReadError, TopicMissingError
from .types import typestore as project_typestore

MCAP_MAGIC = b"\x89MCAP0\r\n"
TIME_TYPES = frozenset({"builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration"})
NUMPY_DTYPES = {
    "bool": np.bool_,
    "byte": np.uint8,
    "char": np.uint8,
    "int8": np.int8,
    "uint8": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}
PROGRESS_EVERY = 20_000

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

    def __contains__(self, topic: object) -> bool:
        return topic in self.series

    def __getitem__(self, topic: str) -> TopicSeries:
        try:
            return self.series[topic]
        except KeyError:
            raise TopicMissingError(topic, self.topics) from None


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
        if not partial or mcap is None:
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
            connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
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
        raise BagReadError(path, _describe(err)) from err
    return BagData(path, columns, msgtypes=msgtypes)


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
    stop = "the file ends inside a record"
    with mcap.open("rb") as stream:
        try:
            for record in StreamReader(stream, record_size_limit=2**30).records:
                _take_record(record, schemas, channels, messages, wanted)
        except Exception as err:
            stop = _describe(err)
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
        if channel is not None and (wanted is None or channel[0] in wanted):
            messages.append((channel[0], record.log_time, record.data))
    elif isinstance(record, Channel):
        schema = schemas.get(record.schema_id)
        msgtype = schema.name if schema is not None else ""
        channels[record.id] = (record.topic, msgtype)
    elif isinstance(record, Schema):
        schemas[record.id] = record


def _store_from_schemas(schemas: Mapping[int, Any]) -> Typestore:
    store = get_typestore(Stores.EMPTY)
    store.register(dict(project_typestore().fielddefs))
    for schema in schemas.values():
        if schema.encoding == "ros2msg":
            store.register(get_types_from_msg(schema.data.decode("utf-8"), schema.name))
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
    layouts = {topic: _columns(store, msgtype, "") for topic, msgtype in msgtypes.items()}
    stamps: dict[str, list[int]] = {topic: [] for topic in msgtypes}
    values: dict[str, list[list[Any]]] = {t: [[] for _ in cols] for t, cols in layouts.items()}
    deserialize = store.deserialize_cdr
    for done, (topic, t_ns, raw) in enumerate(stream, start=1):
        msg = deserialize(raw, msgtypes[topic])
        stamps[topic].append(t_ns)
        for column, bucket in zip(layouts[topic], values[topic], strict=True):
            bucket.append(column.get(msg))
        if progress is not None and done % PROGRESS_EVERY == 0:
            progress(done, total)
    read = sum(len(s) for s in stamps.values())
    if progress is not None and (read == 0 or read % PROGRESS_EVERY):
        progress(read, total)
    return {
        topic: _series(topic, msgtypes[topic], stamps[topic], layouts[topic], values[topic])
        for topic in msgtypes
    }


def _series(
    topic: str, msgtype: str, stamps: list[int], layout: tuple[_Column, ...], values: list[Any]
) -> TopicSeries:
    fields: dict[str, np.ndarray] = {}
    for column, bucket in zip(layout, values, strict=True):
        fields.update(_to_arrays(column, bucket))
    t = np.asarray(stamps, dtype=np.int64) * 1e-9
    return TopicSeries(topic, msgtype, t, fields)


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
