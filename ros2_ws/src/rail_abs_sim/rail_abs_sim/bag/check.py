"""check_bag: validate a rosbag2 folder before anything uses it (replay_bag calls it first).

One sequential pass over every .mcap listed in metadata.yaml: each record is framed, each chunk
decompressed and its CRC verified, each message counted per topic without decoding its CDR.
The counts must match metadata.yaml and the MCAP statistics, the bag must hold messages, and
every required topic must be there with at least one message. Any problem raises BagReadError
(BagCorruptError for a damaged record, BagTopicError for a required topic) with a message
naming the bag and the problem.
"""

from __future__ import annotations

import struct
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePath
from typing import Any

import numpy as np
from mcap.opcode import Opcode
from mcap.records import Channel, Schema

from rail_abs_sim.model.errors import ModelError
from rail_abs_sim.model.scenario_yaml import parse, read_text

from .errors import BagReadError, BagTopicError
from .mcapscan import HEAD, MESSAGE_HEAD, McapScan

NO_TIME = 2**63 - 1  # rosbag2's starting time of a bag without messages (ns)
DEFINITIONS = (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.STATISTICS)
COUNTED = frozenset({*DEFINITIONS, Opcode.MESSAGE})
LOG_TIME = 6  # offset of log_time in a message record's body: after channel id and sequence


@dataclass(frozen=True)
class BagSummary:
    """What check_bag found. Times are bag (log) times of the messages in ns."""

    path: Path
    message_counts: Mapping[str, int]  # per topic, every topic of the bag (also those with 0)
    msgtypes: Mapping[str, str]  # per topic, e.g. 'rail_abs_msgs/msg/TruthState'
    start_ns: int  # earliest message
    end_ns: int  # latest message
    chunks: int
    chunks_without_crc: int  # chunks written before chunk CRCs (not verifiable)

    @property
    def message_count(self) -> int:
        return sum(self.message_counts.values())

    @property
    def duration(self) -> float:
        """From the first to the last message (s)."""
        return (self.end_ns - self.start_ns) * 1e-9


def check_bag(bag_dir: Path | str, topics_required: Sequence[str] = ()) -> BagSummary:
    """Validate the bag folder bag_dir; see the module docstring. A required topic matches the
    bag's topic of that name, or the one topic under a namespace ending with it."""
    bag = Path(bag_dir)
    info = _metadata(bag)
    tally = _Tally()
    for mcap in _files(bag, info):
        _scan(bag, mcap, tally)
    summary = tally.summary(bag)
    _compare(bag, info, summary)
    if summary.message_count == 0:
        raise BagReadError(bag, "the bag holds no messages")
    for topic in topics_required:
        _require(summary, topic)
    return summary


def _metadata(bag: Path) -> Mapping[str, Any]:
    if not bag.exists():
        raise BagReadError(bag, "no such file or folder")
    if not bag.is_dir():
        raise BagReadError(bag, "not a rosbag2 folder (it is a file)")
    path = bag / "metadata.yaml"
    if not path.is_file():
        if any(bag.glob("*.mcap")):
            problem = f"metadata.yaml is missing (was the recording cut off? run: reindex {bag})"
            raise BagReadError(bag, problem)
        raise BagReadError(bag, "not a rosbag2 folder: no metadata.yaml and no .mcap file")
    try:  # the scenario files' loader: aliases bounded, as in every YAML file the tools read
        document = parse(read_text(path), str(path))
        info = document["rosbag2_bagfile_information"]
    except ModelError as err:
        raise BagReadError(bag, f"metadata.yaml is unreadable ({err})") from None
    except (KeyError, TypeError) as err:
        raise BagReadError(bag, f"metadata.yaml is unreadable ({type(err).__name__})") from None
    if not isinstance(info, Mapping):
        raise BagReadError(bag, "metadata.yaml has no rosbag2_bagfile_information mapping")
    return info


def _files(bag: Path, info: Mapping[str, Any]) -> list[Path]:
    storage = info.get("storage_identifier")
    if storage != "mcap":
        raise BagReadError(bag, f"storage {storage!r} is not supported; only MCAP bags are")
    if info.get("compression_mode") == "file":
        raise BagReadError(bag, "whole-file compression is not supported; only chunk compression")
    names = info.get("relative_file_paths")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise BagReadError(bag, "metadata.yaml lists no files (relative_file_paths)")
    paths = [bag / PurePath(name).name for name in names]
    for path in paths:
        if not path.is_file():
            raise BagReadError(bag, f"metadata.yaml lists {path.name}, which is missing")
    return paths


@dataclass
class _Tally:
    """Counts of all files so far, by topic."""

    counts: Counter[str] = field(default_factory=Counter)
    msgtypes: dict[str, str] = field(default_factory=dict)
    start_ns: int = NO_TIME
    end_ns: int = 0
    chunks: int = 0
    unverified: int = 0

    def summary(self, bag: Path) -> BagSummary:
        counts = {topic: self.counts[topic] for topic in self.msgtypes}
        return BagSummary(
            bag, counts, dict(self.msgtypes), self.start_ns, self.end_ns, self.chunks,
            self.unverified,
        )  # fmt: skip


@dataclass
class _File:
    """What one .mcap holds, by channel id."""

    channels: dict[int, Any] = field(default_factory=dict)  # mcap Channel records
    schemas: dict[int, str] = field(default_factory=dict)  # schema id -> message type
    counts: Counter[int] = field(default_factory=Counter)
    statistics: Any = None  # the mcap Statistics record, if the file has one
    start_ns: int = NO_TIME
    end_ns: int = 0


def _scan(bag: Path, mcap: Path, tally: _Tally) -> None:
    scan = McapScan(mcap, bag)
    found = _File()
    for record in scan.raw():
        if record.opcode == Opcode.CHUNK:
            _count(scan, scan.chunk(record).records, record.offset, found)
        elif record.opcode in COUNTED:  # a record outside chunks: as a chunk of one record
            head = HEAD.pack(record.opcode, len(record.body))
            _count(scan, head + record.body, record.offset, found)
    if not scan.complete:
        raise BagReadError(bag, f"{mcap.name} is truncated: {scan.tail}; run: reindex {bag}")
    _check_file(bag, mcap, found)
    _add(tally, scan, found)


def _count(scan: McapScan, data: bytes, offset: int, found: _File) -> None:
    """Count the messages among the records in data (those of the chunk at offset) with numpy,
    and take its schemas and channels."""
    positions = _positions(scan, data, offset)
    raw = np.frombuffer(data, dtype=np.uint8)
    opcodes = raw[positions]
    lengths = np.diff(positions, append=len(data)) - HEAD.size
    is_message = opcodes == Opcode.MESSAGE
    if np.any(lengths[is_message] < MESSAGE_HEAD.size):
        raise scan.corrupt(offset, "a message record is shorter than its fixed fields")
    bodies = positions[is_message] + HEAD.size
    channels, counts = np.unique(_gather(raw, bodies, "<u2"), return_counts=True)
    found.counts.update(dict(zip(channels.tolist(), counts.tolist(), strict=True)))
    if len(bodies):
        log_times = _gather(raw, bodies + LOG_TIME, "<u8")
        found.start_ns = min(found.start_ns, int(log_times.min()))
        found.end_ns = max(found.end_ns, int(log_times.max()))
    for index in np.flatnonzero(np.isin(opcodes, DEFINITIONS)).tolist():
        start = int(positions[index]) + HEAD.size
        record = scan.parse(int(opcodes[index]), data, start, start + int(lengths[index]), offset)
        _define(found, record)


def _positions(scan: McapScan, data: bytes, offset: int) -> np.ndarray:
    """Start of each record in data: the one loop over records in Python (bytes)."""
    unpack = HEAD.unpack_from
    positions: list[int] = []
    append = positions.append
    pos, size = 0, len(data)
    try:
        while pos < size:
            _, length = unpack(data, pos)
            append(pos)
            pos += HEAD.size + length
    except struct.error:
        raise scan.corrupt(offset, "a chunk ends inside a record header") from None
    if pos != size:
        raise scan.corrupt(offset, "a record runs past the end of its chunk")
    return np.asarray(positions, dtype=np.int64)


def _gather(raw: np.ndarray, starts: np.ndarray, dtype: str) -> np.ndarray:
    """The little-endian integer of dtype at each start in raw."""
    width = np.dtype(dtype).itemsize
    return raw[starts[:, None] + np.arange(width)].view(dtype).ravel()


def _define(found: _File, record: Any) -> None:
    if isinstance(record, Schema):
        found.schemas[record.id] = record.name
    elif isinstance(record, Channel):
        found.channels[record.id] = record
    else:
        found.statistics = record


def _check_file(bag: Path, mcap: Path, found: _File) -> None:
    """Every message on a known channel; the counts as the file's statistics say."""
    unknown = sorted(set(found.counts) - set(found.channels))
    if unknown:
        raise BagReadError(bag, f"{mcap.name} has messages on undefined channels {unknown}")
    stats = found.statistics
    if stats is None:
        return
    stated = {cid: n for cid, n in stats.channel_message_counts.items() if n}
    if stated != dict(found.counts) or stats.message_count != found.counts.total():
        problem = (
            f"the statistics in {mcap.name} say {stats.message_count} messages, its chunks "
            f"hold {found.counts.total()} (or the counts per channel differ)"
        )
        raise BagReadError(bag, problem)


def _add(tally: _Tally, scan: McapScan, found: _File) -> None:
    for cid, channel in found.channels.items():
        tally.msgtypes.setdefault(channel.topic, found.schemas.get(channel.schema_id, ""))
        tally.counts[channel.topic] += found.counts[cid]
    if found.counts:
        tally.start_ns = min(tally.start_ns, found.start_ns)
        tally.end_ns = max(tally.end_ns, found.end_ns)
    tally.chunks += scan.chunks
    tally.unverified += scan.unverified


def _compare(bag: Path, info: Mapping[str, Any], summary: BagSummary) -> None:
    """The counts of metadata.yaml against those of the files."""
    try:
        stated = {
            entry["topic_metadata"]["name"]: int(entry["message_count"])
            for entry in info.get("topics_with_message_count") or ()
        }
        total = int(info["message_count"])
    except (KeyError, TypeError, ValueError) as err:
        raise BagReadError(bag, f"metadata.yaml lacks message counts ({err!r})") from None
    if total != summary.message_count:
        problem = f"metadata.yaml says {total} messages, the .mcap holds {summary.message_count}"
        raise BagReadError(bag, problem)
    for topic, count in summary.message_counts.items():
        if stated.get(topic, 0) != count:
            problem = f"metadata.yaml says {stated.get(topic, 0)} messages on {topic}, "
            raise BagReadError(bag, problem + f"the .mcap holds {count}")


def _require(summary: BagSummary, topic: str) -> None:
    names = [name for name in summary.message_counts if _matches(name, topic)]
    exact = [name for name in names if name == topic]
    if len(exact or names) != 1:
        present = ", ".join(summary.message_counts) or "none"
        found = "is not in the bag" if not names else f"is ambiguous ({', '.join(names)})"
        problem = f"required topic {topic} {found} (topics present: {present})"
        raise BagTopicError(summary.path, topic, problem)
    name = (exact or names)[0]
    if summary.message_counts[name] == 0:
        problem = f"required topic {name} has no messages"
        raise BagTopicError(summary.path, topic, problem)


def _matches(name: str, topic: str) -> bool:
    """name is topic, or topic under a namespace ('/train1/rail/truth/state')."""
    return name == topic or (topic.startswith("/") and name.endswith(topic))
