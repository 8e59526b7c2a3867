"""One sequential pass over an MCAP file, trusting nothing at its end.

Records come in file order. Chunks are decompressed and their CRC-32 verified (a chunk with CRC 0
carries none and is counted as unverified); a non-zero data section CRC (DataEnd) and summary
CRC (Footer) are verified too. A file that ends inside a record or before its footer, as a
killed recorder leaves it, ends the scan quietly: ``complete`` stays False and ``tail`` says
where the file stopped. Used by partial reads, check_bag and reindex, and to find the damage
when rosbags fails on a chunk.

Errors name the file and the byte offset of the record: BagCorruptError for a record that is
there but wrong, BagReadError for a file that is no MCAP at all.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import Any

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema, Statistics

from .errors import BagCorruptError, BagReadError

MAGIC = b"\x89MCAP0\r\n"
HEAD = struct.Struct("<BQ")  # opcode, record length (bytes)
CHUNK_HEAD = struct.Struct("<QQQII")  # start and end time (ns), size (bytes), CRC, len(compression)
MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time (ns), publish time (ns)
MAX_CHUNK = 2**31  # larger uncompressed sizes are taken for corruption (bytes)
FOOTER_CRC_PART = 16  # footer bytes the summary CRC covers: summary start, summary offset start
PARSERS: dict[int, Any] = {
    Opcode.HEADER: Header.read,
    Opcode.SCHEMA: Schema.read,
    Opcode.CHANNEL: Channel.read,
    Opcode.METADATA: Metadata.read,
    Opcode.ATTACHMENT: Attachment.read,
    Opcode.STATISTICS: Statistics.read,
}


@dataclass(frozen=True)
class RawRecord:
    """A top-level record as it is in the file."""

    offset: int  # of its opcode, from the start of the file (bytes)
    opcode: int
    body: bytes


@dataclass(frozen=True)
class ChunkData:
    """The records of one chunk, decompressed and (when it carries a CRC) verified."""

    index: int  # chunk number in file order, from 0
    offset: int  # of the chunk record in the file (bytes)
    records: bytes


class McapScan:
    """One pass over mcap; errors name bag (default: the file itself)."""

    def __init__(self, mcap: Path, bag: Path | None = None) -> None:
        self.mcap = mcap
        self.bag = bag if bag is not None else mcap
        self.complete = False  # the footer and the closing magic were read
        self.tail: str | None = None  # where an incomplete file stops
        self.chunks = 0
        self.unverified = 0  # chunks without a CRC

    def raw(self) -> Iterator[RawRecord]:
        """The top-level records up to and including the footer."""
        try:
            size = self.mcap.stat().st_size
            stream = self.mcap.open("rb")
        except OSError as err:
            raise BagReadError(self.bag, f"cannot open {self.mcap.name}: {err.strerror}") from None
        with stream:
            self._magic(stream.read(len(MAGIC)), size)
            yield from self._records(stream, size)

    def _magic(self, head: bytes, size: int) -> None:
        if size == 0:
            raise BagReadError(self.bag, f"{self.mcap.name} is empty (0 bytes)")
        if head != MAGIC:
            raise BagReadError(self.bag, f"{self.mcap.name} is not an MCAP file (bad magic)")

    def _records(self, stream: Any, size: int) -> Iterator[RawRecord]:
        offset = len(MAGIC)
        crc = zlib.crc32(MAGIC)  # data section CRC until DataEnd, then summary CRC
        while True:
            head = stream.read(HEAD.size)
            if len(head) < HEAD.size:
                self._cut(offset, size, None, stream)
                return
            opcode, length = HEAD.unpack(head)
            if length > size - offset - HEAD.size:
                self._cut(offset, size, HEAD.size + length, stream)
                return
            record = RawRecord(offset, opcode, stream.read(length))
            crc = self._check_crc(record, head, crc)
            yield record
            offset += HEAD.size + length
            if opcode == Opcode.FOOTER:
                self._closing_magic(stream.read(), offset)
                return

    def _check_crc(self, record: RawRecord, head: bytes, crc: int) -> int:
        """Verify DataEnd's and Footer's CRCs; the running CRC to pass to the next record."""
        try:
            if record.opcode == Opcode.DATA_END:
                (stored,) = struct.unpack_from("<I", record.body)
                self._compare(record, "data section", stored, crc)
                return 0
            if record.opcode == Opcode.FOOTER:
                crc = zlib.crc32(head + record.body[:FOOTER_CRC_PART], crc)
                (stored,) = struct.unpack_from("<I", record.body, FOOTER_CRC_PART)
                self._compare(record, "summary", stored, crc)
                return 0
        except struct.error:
            name = Opcode(record.opcode).name.lower()
            raise self.corrupt(record.offset, f"the {name} record is too short") from None
        return zlib.crc32(record.body, zlib.crc32(head, crc))

    def _compare(self, record: RawRecord, what: str, stored: int, computed: int) -> None:
        if stored and stored != computed:
            problem = f"{what} CRC mismatch (stored {stored:#010x}, computed {computed:#010x})"
            raise self.corrupt(record.offset, problem)

    def _cut(self, offset: int, size: int, needed: int | None, stream: Any) -> None:
        """The file ends at size (bytes) inside the record at offset, which needs `needed`
        bytes (None: its header is cut), or right before it."""
        if _ends_with_magic(stream, size):  # a complete-looking file: a length field is wrong
            raise self.corrupt(offset, f"a record runs past the end of the file ({size} bytes)")
        if offset == size:
            self.tail = f"the file ends after byte {size} without its summary and footer"
        elif needed is None:
            self.tail = f"the file ends inside the header of the record at byte offset {offset}"
        else:
            self.tail = (
                f"the file ends inside the record at byte offset {offset} "
                f"({size - offset} of its {needed} bytes present)"
            )

    def _closing_magic(self, rest: bytes, offset: int) -> None:
        if rest != MAGIC:
            raise self.corrupt(offset, "the footer is not followed by the closing magic")
        self.complete = True

    def chunk(self, record: RawRecord) -> ChunkData:
        """The decompressed records of a chunk record, its CRC verified."""
        index = self.chunks
        self.chunks += 1
        try:
            size, crc, compression, data = _chunk_fields(record.body)
            records = _decompress(compression, data, size)
        except (struct.error, ValueError, zstandard.ZstdError, RuntimeError) as err:
            problem = f"chunk {index} does not decompress ({err})"
            raise self.corrupt(record.offset, problem) from None
        if len(records) != size:
            problem = f"chunk {index} decompresses to {len(records)} bytes, not {size}"
            raise self.corrupt(record.offset, problem)
        if not crc:
            self.unverified += 1
        elif (computed := zlib.crc32(records)) != crc:
            stored = f"stored {crc:#010x}, computed {computed:#010x}"
            problem = f"CRC mismatch in chunk {index} ({stored})"
            raise self.corrupt(record.offset, problem)
        return ChunkData(index, record.offset, records)

    def views(self) -> Iterator[tuple[int, bytes, int, int, int]]:
        """(opcode, data, start, end, offset) of every record in file order, the records of
        each chunk in place of the chunk: the record's body is data[start:end], offset is that
        of the top-level record holding it (for errors)."""
        for record in self.raw():
            if record.opcode != Opcode.CHUNK:
                yield record.opcode, record.body, 0, len(record.body), record.offset
                continue
            chunk = self.chunk(record)
            for opcode, start, end in self._inner(chunk):
                yield opcode, chunk.records, start, end, chunk.offset

    def records(self) -> Iterator[Any]:
        """Parsed mcap records (Header, Schema, Channel, Message, Metadata, Attachment,
        Statistics) as views() finds them; records of other kinds are skipped."""
        for opcode, data, start, end, offset in self.views():
            if opcode in PARSERS or opcode == Opcode.MESSAGE:
                yield self.parse(opcode, data, start, end, offset)

    def parse(self, opcode: int, data: bytes, start: int, end: int, offset: int) -> Any:
        """The record of that opcode whose body is data[start:end]."""
        try:
            if opcode == Opcode.MESSAGE:
                if start + MESSAGE_HEAD.size > end:
                    raise ValueError("shorter than its fixed fields")
                channel, sequence, log_time, publish_time = MESSAGE_HEAD.unpack_from(data, start)
                return Message(
                    channel_id=channel,
                    log_time=log_time,
                    data=data[start + MESSAGE_HEAD.size : end],
                    publish_time=publish_time,
                    sequence=sequence,
                )
            return PARSERS[opcode](_StrictStream(BytesIO(data[start:end])))
        except (struct.error, ValueError, McapError) as err:
            problem = f"a {Opcode(opcode).name.lower()} record does not parse ({err})"
            raise self.corrupt(offset, problem) from None

    def _inner(self, chunk: ChunkData) -> Iterator[tuple[int, int, int]]:
        """(opcode, body start, body end) of each record in a chunk (offsets in its records)."""
        data = chunk.records
        unpack = HEAD.unpack_from
        pos, size = 0, len(data)
        while pos < size:
            if pos + HEAD.size > size:
                raise self.corrupt(chunk.offset, f"chunk {chunk.index} ends inside a record")
            opcode, length = unpack(data, pos)
            start = pos + HEAD.size
            pos = start + length
            if pos > size:
                problem = f"a record runs past the end of chunk {chunk.index}"
                raise self.corrupt(chunk.offset, problem)
            yield opcode, start, pos

    def corrupt(self, offset: int, problem: str) -> BagCorruptError:
        """The error for a bad record at offset of the file."""
        text = f"{problem} at byte offset {offset} of {self.mcap.name}: the file is corrupt"
        return BagCorruptError(self.bag, text, offset=offset)


class _StrictStream(ReadDataStream):
    """mcap's record stream, failing on a short read instead of returning fewer bytes."""

    def read(self, length: int) -> bytes:
        data = super().read(length)
        if len(data) != length:
            raise EndOfFile()
        return data


def find_damage(bag: Path, mcap: Path | None) -> BagReadError | None:
    """The first problem a scan of mcap finds (None if none or no file), for an error message
    when a reader failed without saying where."""
    if mcap is None:
        return None
    try:
        for _ in McapScan(mcap, bag).views():
            pass
    except BagReadError as err:
        return err
    return None


def _chunk_fields(body: bytes) -> tuple[int, int, str, bytes]:
    """(uncompressed size, CRC, compression, compressed records) of a chunk record's body."""
    _, _, size, crc, name_length = CHUNK_HEAD.unpack_from(body)
    pos = CHUNK_HEAD.size
    name = body[pos : pos + name_length]
    (data_length,) = struct.unpack_from("<Q", body, pos + name_length)
    start = pos + name_length + 8
    if start + data_length > len(body):
        raise ValueError("its fields run past the end of the record")
    compression = name.decode("utf-8")
    if size > MAX_CHUNK:
        raise ValueError(f"it claims {size} bytes uncompressed")
    return size, crc, compression, body[start : start + data_length]


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        return bytes(zstandard.ZstdDecompressor().decompress(data, max_output_size=size))
    if compression == "lz4":
        return bytes(lz4.frame.decompress(data))
    raise ValueError(f"unknown compression {compression!r}")


def _ends_with_magic(stream: Any, size: int) -> bool:
    if size < 2 * len(MAGIC):
        return False
    stream.seek(size - len(MAGIC))
    return bool(stream.read() == MAGIC)
