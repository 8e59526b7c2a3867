"""BagWriter: rosbag2 version 9 bags with MCAP storage and zstd chunk compression, via rosbags.

The recorder node calls it with raw CDR bytes from rclpy raw subscriptions. The schemas keep the
.msg comments (msgdef). Every channel carries what rosbag2's MCAP storage plugin (Jazzy) writes
in its metadata, `offered_qos_profiles` and `topic_type_hash` (RIHS01), and both the
serialized metadata in the MCAP file and metadata.yaml say `ros_distro: jazzy`.
Every chunk carries the CRC-32 of its uncompressed records, which rosbags' MCAP storage leaves 0
("no CRC"): readers verify it, so a flipped bit cannot change a value unnoticed.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping
from io import BytesIO
from pathlib import Path
from types import MappingProxyType, TracebackType
from typing import Self

from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer, WriterError
from rosbags.rosbag2.storage_mcap import Channel, McapWriter, write_channel, write_string
from rosbags.typesys import TypesysError

from .errors import BagExistsError, BagWriteError
from .types import message_definition, typestore

# rosbag2's "infinite" duration for deadline, lifespan and liveliness lease.
INFINITE = QosTime(9223372036, 854775807)
BEST_EFFORT_TOPICS = frozenset({"/clock"})
# uncompressed_crc of a Chunk record: after opcode (1), record length (8), message start and end
# time (8 + 8) and uncompressed size (8), in bytes from the start of the record.
CHUNK_CRC_OFFSET = 33
ROS_DISTRO = "jazzy"  # the distribution these bags are written for (metadata.yaml's ros_distro)
WRITTEN_DISTRO = "ros_distro: rosbags"  # what rosbags 0.11.9 writes in its place


class _CrcMcapWriter(McapWriter):
    """rosbags' MCAP storage (pinned rosbags 0.11.9), filling in each chunk's CRC-32.

    rosbags writes the chunk record with CRC 0 and offers no option for it; the CRC of the
    uncompressed records is written into that field once the record is on disk.
    """

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        """The channel as rosbag2's MCAP plugin writes it: the QoS profiles and the type hash."""
        metadata = BytesIO()
        for key, value in (
            ("offered_qos_profiles", offered_qos_profiles),
            ("topic_type_hash", connection.digest),
        ):
            write_string(metadata, key)
            write_string(metadata, value)
        serialization_format = connection.ext.serialization_format  # type: ignore[union-attr]
        channel = Channel(
            connection.id, connection.msgtype, connection.topic, serialization_format,
            metadata.getvalue(),
        )  # fmt: skip
        self.channels.append(channel)
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, channel, self.schemas)

    def close(self, version: int, metadata: str) -> None:
        super().close(version, with_distro(metadata))

    def close_chunk(self) -> None:
        crc = zlib.crc32(self.chunk.bio.getbuffer())
        start = self.bio.tell()  # rosbags writes the chunk record right here
        super().close_chunk()
        end = self.bio.tell()
        self.bio.seek(start + CHUNK_CRC_OFFSET)
        self.bio.write(crc.to_bytes(4, "little"))
        self.bio.seek(end)


class _Writer(Writer):
    """rosbags' rosbag2 writer with _CrcMcapWriter as its MCAP storage, and ROS_DISTRO in
    metadata.yaml."""

    STORAGE_PLUGINS = MappingProxyType(
        {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _CrcMcapWriter}
    )

    def close(self) -> None:
        super().close()
        metadata = self.path / "metadata.yaml"
        metadata.write_text(with_distro(metadata.read_text()))


def with_distro(metadata: str) -> str:
    """rosbags' metadata text with ROS_DISTRO as its ros_distro (one line of it, exactly)."""
    if metadata.count(WRITTEN_DISTRO) != 1:
        raise BagWriteError(f"metadata of rosbags has no single {WRITTEN_DISTRO!r} line")
    return metadata.replace(WRITTEN_DISTRO, f"ros_distro: {ROS_DISTRO}")


def qos_profile(
    *,
    reliability: str = "reliable",
    history: str = "keep_all",
    depth: int = 0,
    durability: str = "volatile",
) -> Qos:
    """A QoS profile as rosbag2 records it, from lower-case policy names like rclpy's."""
    try:
        return Qos(
            history=QosHistory[history.upper()],
            depth=depth,
            reliability=QosReliability[reliability.upper()],
            durability=QosDurability[durability.upper()],
            deadline=INFINITE,
            lifespan=INFINITE,
            liveliness=QosLiveliness.AUTOMATIC,
            liveliness_lease_duration=INFINITE,
            avoid_ros_namespace_conventions=False,
        )
    except KeyError as err:
        raise ValueError(f"unknown QoS policy value {err.args[0]!r}") from None


def default_qos(topic: str) -> Qos:
    """Reliable, keep-all, volatile; /clock best-effort keep-last 1 as rclpy's time source."""
    if topic in BEST_EFFORT_TOPICS:
        return qos_profile(reliability="best_effort", history="keep_last", depth=1)
    return qos_profile()


class BagWriter:
    """Writes one rosbag2 bag (folder with metadata.yaml and one .mcap file). Never overwrites.

    Usage::

        with BagWriter(path) as bag:
            bag.add_topic("/rail/truth/state", "rail_abs_msgs/msg/TruthState")
            bag.write_raw("/rail/truth/state", stamp_ns, cdr_bytes)

    The folder is created on construction. close() is idempotent and safe to call from a signal
    handler: if the handler interrupts a write, the close happens as soon as that write ends.
    Leaving the ``with`` block always closes (also on an exception), so the bag stays readable.
    Writing after close raises BagWriteError.
    """

    def __init__(self, path: Path | str, *, compression: bool = True) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagExistsError(self.path)
        writer = _Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compression:
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        try:
            writer.open()
        except WriterError:
            raise BagExistsError(self.path) from None
        self._writer = writer
        self._connections: dict[str, Connection] = {}
        self._writing = False
        self._close_requested = False
        self._closed = False

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def topics(self) -> tuple[str, ...]:
        return tuple(self._connections)

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic so far (a fresh dict)."""
        written = self._writer.counts
        return {topic: written[conn.id] for topic, conn in self._connections.items()}

    def add_topic(
        self, topic: str, msgtype: str, qos: Qos | Mapping[str, object] | None = None
    ) -> None:
        """Register a topic. qos: a rosbags Qos, a mapping of qos_profile() arguments, or None
        for default_qos(topic). msgtype is like 'rail_abs_msgs/msg/TruthState'."""
        self._check_open()
        if topic in self._connections:
            raise BagWriteError(f"topic {topic} was added to bag {self.path} already")
        profile = self._qos(topic, qos)
        try:
            msgdef = message_definition(msgtype)
            rihs01 = typestore().hash_rihs01(msgtype)
        except (KeyError, TypesysError):
            raise BagWriteError(f"unknown message type {msgtype} for topic {topic}") from None
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, msgdef=msgdef, rihs01=rihs01, offered_qos_profiles=[profile]
        )

    def write_raw(self, topic: str, t_ns: int, data: bytes | memoryview) -> None:
        """Write one CDR-serialised message at bag time t_ns (simulated time, ns)."""
        connection = self._connections.get(topic)
        if connection is None or self._closed:
            self._refuse(topic)
        self._writing = True
        try:
            self._writer.write(connection, t_ns, data)  # type: ignore[arg-type]
        finally:
            self._writing = False
            if self._close_requested:
                self.close()

    def write(self, topic: str, t_ns: int, msg: object) -> None:
        """Serialise a rosbags message object of the topic's type and write it."""
        connection = self._connections.get(topic)
        if connection is None or self._closed:
            self._refuse(topic)
        assert connection is not None
        self.write_raw(topic, t_ns, typestore().serialize_cdr(msg, connection.msgtype))

    def close(self) -> None:
        """Finish the MCAP file and write metadata.yaml. Idempotent."""
        if self._closed:
            return
        if self._writing:
            self._close_requested = True
            return
        self._closed = True
        self._writer.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc_val: BaseException | None,
        exc_tb: TracebackType | None,
    ) -> None:
        self.close()

    def _check_open(self) -> None:
        if self._closed:
            raise BagWriteError(f"bag {self.path} is closed")

    def _refuse(self, topic: str) -> None:
        self._check_open()
        raise BagWriteError(f"topic {topic} was not added to bag {self.path}")

    @staticmethod
    def _qos(topic: str, qos: Qos | Mapping[str, object] | None) -> Qos:
        if qos is None:
            return default_qos(topic)
        if isinstance(qos, Qos):
            return qos
        return qos_profile(**qos)  # type: ignore[arg-type]
