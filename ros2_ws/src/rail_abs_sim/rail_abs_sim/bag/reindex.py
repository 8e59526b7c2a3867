"""``reindex BAG_DIR``: make a cut-off recording a complete rosbag2 bag again, like
``ros2 bag reindex``.

A recorder killed with SIGKILL leaves its .mcap without summary and footer, often ending inside
a chunk, and no metadata.yaml. reindex reads what the .mcap holds in one pass (every complete
chunk, its CRC verified; the incomplete end is dropped and reported) and writes it again with
the mcap library as a complete MCAP: the same schemas, the channels with their metadata
(offered_qos_profiles and whatever else they carry), the messages in file order, zstd chunks
with CRCs, a summary and a footer. The original is kept as ``<name>.mcap.damaged``. Then
metadata.yaml is written in rosbag2 version 9 as rosbags' writer (BagWriter) writes it.

A .mcap that is complete already is kept as it is; only metadata.yaml is written. An existing
metadata.yaml that differs from the new one is kept as ``metadata.yaml.orig``. Nothing is
renamed or replaced before the whole file has been read and rewritten.

Exit codes of main: 0 done; 2 bad input (no such folder, no or several .mcap files, not MCAP,
empty, corrupt, nothing to recover, a backup name taken), one line on stderr, no traceback;
3 an unexpected internal error, also without a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from io import StringIO
from pathlib import Path
from typing import Any, BinaryIO

from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from ruamel.yaml import YAML

from .errors import BagError, BagReadError, BagWriteError
from .mcapscan import McapScan
from .writer import ROS_DISTRO

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3
CHUNK_SIZE = 2**20  # uncompressed bytes per chunk, as rosbags' MCAP storage cuts them
NO_TIME = 2**63 - 1  # rosbags' starting time of a bag without messages (ns)
DAMAGED = ".damaged"  # suffix of the kept original .mcap
ORIGINAL = ".orig"  # suffix of a replaced metadata.yaml
TEMPORARY = ".reindex.tmp"  # suffix of the .mcap being written
ROSBAG2_METADATA = "rosbag2"  # name of the MCAP metadata record rosbags writes at the close


@dataclass(frozen=True)
class ReindexResult:
    """What reindex did to one bag folder."""

    bag: Path
    mcap: Path  # the bag's .mcap now: rewritten, or kept as it was when complete
    message_counts: Mapping[str, int]  # per topic, every topic of the bag (also those with 0)
    complete: bool  # the .mcap had its summary and footer before reindex and was kept
    damaged: Path | None  # where the original .mcap was kept (None when complete)
    dropped: str | None  # where the original ended (None when complete)
    metadata: Path

    @property
    def message_count(self) -> int:
        return sum(self.message_counts.values())


def reindex(bag_dir: Path | str) -> ReindexResult:
    """Rewrite a cut-off bag in bag_dir as a complete one; see the module docstring.
    Raises BagReadError (or BagCorruptError) on bad input and BagWriteError when a backup name
    is taken; the folder is left as it was then."""
    bag = Path(bag_dir)
    mcap = _the_mcap(bag)
    tmp = mcap.with_name(mcap.name + TEMPORARY)
    try:
        copy = _rewrite(bag, mcap, tmp)
        text = _metadata_text(mcap.name, copy)
        damaged = None if copy.complete else mcap.with_name(mcap.name + DAMAGED)
        keep_metadata = _metadata_backup(bag, text)
        _refuse_taken(bag, damaged, keep_metadata)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _swap(mcap, tmp, damaged)
    metadata = _write_metadata(bag, text, keep_metadata)
    counts = copy.topic_counts()
    return ReindexResult(bag, mcap, counts, copy.complete, damaged, copy.tail, metadata)


def main(argv: Sequence[str] | None = None) -> int:
    """``reindex BAG_DIR``."""
    parser = argparse.ArgumentParser(
        prog="reindex",
        description="Make a cut-off rail-abs recording (no metadata.yaml, .mcap without its "
        "summary) a complete rosbag2 bag; the original .mcap is kept as <name>.mcap.damaged.",
    )
    parser.add_argument("bag", type=Path, metavar="BAG_DIR", help="rosbag2 folder")
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:
        return exit_.code if isinstance(exit_.code, int) else EXIT_BAD_INPUT
    try:
        result = reindex(args.bag)
    except (BagError, OSError) as err:
        print(f"reindex: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as err:
        print(f"reindex: internal error: {type(err).__name__}: {err}", file=sys.stderr)
        return EXIT_INTERNAL
    _print_result(result)
    return EXIT_OK


def _print_result(result: ReindexResult) -> None:
    held = f"{result.message_count} messages on {len(result.message_counts)} topics"
    if result.damaged is None:
        print(f"{result.bag}: {result.mcap.name} was complete ({held}); wrote metadata.yaml")
        return
    print(
        f"warning: {result.mcap.name}: dropped the incomplete end: {result.dropped}",
        file=sys.stderr,
    )
    print(
        f"{result.bag}: rewrote {result.mcap.name} with {held} and wrote metadata.yaml; "
        f"the original is kept as {result.damaged.name}"
    )


def _the_mcap(bag: Path) -> Path:
    if not bag.exists():
        raise BagReadError(bag, "no such file or folder")
    if not bag.is_dir():
        raise BagReadError(bag, "not a folder; reindex takes a rosbag2 folder")
    found = sorted(bag.glob("*.mcap"))
    if not found:
        raise BagReadError(bag, "no .mcap file in the folder")
    if len(found) > 1:
        names = ", ".join(p.name for p in found)
        raise BagReadError(bag, f"several .mcap files ({names}); reindex handles one")
    return found[0]


@dataclass
class _Copy:
    """What the pass over the original found; ids are those of the original file."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    new_ids: dict[tuple[int, int], int] = field(default_factory=dict)  # (opcode, old) -> new
    counts: Counter[int] = field(default_factory=Counter)  # messages per channel
    start_ns: int = NO_TIME  # earliest message log time
    end_ns: int = 0  # latest message log time
    started: bool = False  # the header was copied
    complete: bool = False
    tail: str | None = None

    def topic_counts(self) -> dict[str, int]:
        counts: Counter[str] = Counter()
        for cid, channel in self.channels.items():
            counts[channel.topic] += self.counts[cid]
        return dict(counts)


def _rewrite(bag: Path, mcap: Path, tmp: Path) -> _Copy:
    """Copy every record of mcap that the scan reaches to a new MCAP at tmp."""
    scan = McapScan(mcap, bag)
    copy = _Copy()
    with tmp.open("wb") as stream:
        writer = _writer(stream)
        for opcode, data, start, end, offset in scan.views():
            copier = _COPIERS.get(opcode)
            if copier is None:  # indexes, statistics, summary: written anew
                continue
            if not copy.started and opcode != Opcode.HEADER:
                raise scan.corrupt(offset, "the file does not begin with a header record")
            problem = copier(writer, copy, scan.parse(opcode, data, start, end, offset))
            if problem:
                raise scan.corrupt(offset, problem)
        copy.complete, copy.tail = scan.complete, scan.tail
        if not copy.complete and not copy.counts:
            raise BagReadError(bag, f"{mcap.name} holds no complete message: {scan.tail}")
        writer.flush()
        writer.add_metadata(ROSBAG2_METADATA, {"serialized_metadata": _serialized(mcap, copy)})
        writer.finish()
    return copy


def _writer(stream: BinaryIO) -> Writer:
    return Writer(
        stream,
        chunk_size=CHUNK_SIZE,
        compression=CompressionType.ZSTD,
        enable_crcs=True,
        enable_data_crcs=True,
    )


def _copy_header(writer: Writer, copy: _Copy, record: Header) -> str | None:
    if copy.started:
        return "a second header record"
    writer.start(record.profile, f"{record.library}; reindexed with {LIBRARY_IDENTIFIER}")
    copy.started = True
    return None


def _copy_schema(writer: Writer, copy: _Copy, record: Schema) -> str | None:
    if record.id not in copy.schemas:  # MCAP allows repeating a record
        copy.schemas[record.id] = record
        new = writer.register_schema(record.name, record.encoding, record.data)
        copy.new_ids[Opcode.SCHEMA, record.id] = new
    return None


def _copy_channel(writer: Writer, copy: _Copy, record: Channel) -> str | None:
    if record.id in copy.channels:
        return None
    schema = copy.new_ids.get((Opcode.SCHEMA, record.schema_id), 0)
    if record.schema_id and not schema:
        return f"channel {record.topic} refers to schema {record.schema_id}, not defined before"
    copy.channels[record.id] = record
    new = writer.register_channel(record.topic, record.message_encoding, schema, record.metadata)
    copy.new_ids[Opcode.CHANNEL, record.id] = new
    return None


def _copy_message(writer: Writer, copy: _Copy, record: Message) -> str | None:
    channel = copy.new_ids.get((Opcode.CHANNEL, record.channel_id))
    if channel is None:
        return f"a message on channel {record.channel_id}, not defined before"
    writer.add_message(channel, record.log_time, record.data, record.publish_time, record.sequence)
    copy.counts[record.channel_id] += 1
    copy.start_ns = min(copy.start_ns, record.log_time)
    copy.end_ns = max(copy.end_ns, record.log_time)
    return None


def _copy_metadata(writer: Writer, copy: _Copy, record: Metadata) -> str | None:
    if record.name != ROSBAG2_METADATA:  # rosbags' own is written anew with the new counts
        writer.add_metadata(record.name, record.metadata)
    return None


def _copy_attachment(writer: Writer, copy: _Copy, record: Attachment) -> str | None:
    writer.add_attachment(
        record.create_time, record.log_time, record.name, record.media_type, record.data
    )
    return None


_COPIERS: dict[int, Any] = {  # each returns a problem with the record, or None
    Opcode.HEADER: _copy_header,
    Opcode.MESSAGE: _copy_message,
    Opcode.SCHEMA: _copy_schema,
    Opcode.CHANNEL: _copy_channel,
    Opcode.METADATA: _copy_metadata,
    Opcode.ATTACHMENT: _copy_attachment,
}


# --- metadata.yaml as rosbags' Writer.close() writes it (rosbags 0.11.9, version 9) ------------


def _information(name: str, copy: _Copy) -> dict[str, Any]:
    start = copy.start_ns
    duration = max(0, copy.end_ns - copy.start_ns)
    count = copy.counts.total()
    return {
        "version": 9,
        "storage_identifier": "mcap",
        "relative_file_paths": [name],
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": _topic_metadata(channel, copy), "message_count": copy.counts[cid]}
            for cid, channel in copy.channels.items()
        ],
        "compression_format": "",  # chunk compression ("storage" mode) is written as ''
        "compression_mode": "",
        "files": [
            {
                "path": name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            },
        ],
        "custom_data": None,
        "ros_distro": ROS_DISTRO,
    }


def _topic_metadata(channel: Channel, copy: _Copy) -> dict[str, Any]:
    schema = copy.schemas.get(channel.schema_id)
    qos = parse_qos(channel.metadata.get("offered_qos_profiles", ""))
    return {
        "name": channel.topic,
        "type": schema.name if schema is not None else "",
        "serialization_format": channel.message_encoding,
        "offered_qos_profiles": dump_qos_v9(qos),
        "type_description_hash": channel.metadata.get("topic_type_hash") or _rihs01(schema),
    }


def _rihs01(schema: Schema | None) -> str:
    """The type hash of a ros2msg schema ('' if there is none or it does not parse)."""
    if schema is None or schema.encoding != "ros2msg":
        return ""
    store = get_typestore(Stores.EMPTY)
    try:
        store.register(get_types_from_msg(schema.data.decode("utf-8"), schema.name))
        return str(store.hash_rihs01(schema.name))
    except Exception:  # rosbags' parser raises several types on text it cannot take
        return ""


def _dump(data: Mapping[str, Any]) -> str:
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    stream = StringIO()
    yaml.dump(data, stream)
    return stream.getvalue()


def _metadata_text(name: str, copy: _Copy) -> str:
    return _dump({"rosbag2_bagfile_information": _information(name, copy)})


def _serialized(mcap: Path, copy: _Copy) -> str:
    """The serialized_metadata of the MCAP's rosbag2 metadata record."""
    return _dump(_information(mcap.name, copy)).strip()


def _metadata_backup(bag: Path, text: str) -> Path | None:
    """Where to keep the current metadata.yaml: None if there is none or it says the same."""
    current = bag / "metadata.yaml"
    if not current.exists():
        return None
    if current.read_bytes() == text.encode("utf-8"):
        return None
    return current.with_name(current.name + ORIGINAL)


def _refuse_taken(bag: Path, *targets: Path | None) -> None:
    for target in targets:
        if target is not None and target.exists():
            raise BagWriteError(f"cannot reindex {bag}: {target.name} exists already; move it away")


def _swap(mcap: Path, tmp: Path, damaged: Path | None) -> None:
    """Keep the original .mcap as damaged and put the rewritten one in its place; or, when the
    original was complete (damaged None), drop the rewritten one."""
    if damaged is None:
        tmp.unlink()
        return
    mcap.rename(damaged)
    tmp.replace(mcap)


def _write_metadata(bag: Path, text: str, keep: Path | None) -> Path:
    path = bag / "metadata.yaml"
    if keep is not None:
        path.rename(keep)
    tmp = path.with_name(path.name + TEMPORARY)
    tmp.write_text(text, "utf-8")
    tmp.replace(path)
    return path
