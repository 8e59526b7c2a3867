"""Chunk CRCs, check_bag and reindex: flipped bits, cut-off recordings, bags unfit for replay."""

from __future__ import annotations

import dataclasses
import re
import shutil
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
import zstandard
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader

from rail_abs_sim.analysis.cli import report_main
from rail_abs_sim.bag import (
    BagCorruptError,
    BagData,
    BagReadError,
    BagSummary,
    BagTopicError,
    BagWriter,
    check_bag,
    read_bag,
    typestore,
)
from rail_abs_sim.bag.reindex import ReindexResult, main, reindex

T = typestore().types
CLOCK, DEMAND = "/clock", "/rail/brake/demand"
STEPS = 40_000  # 40000 clock and 20000 demand messages: three full chunks and a short fourth
STEP_NS = 1_000_000  # 1 ms
# Chunk record: opcode, length, start and end time, uncompressed size, CRC (bytes before the
# compression name), then the name and the length of the compressed records.
CHUNK_FIXED = 1 + 8 + 8 + 8 + 8 + 4 + 4


def _write(path: Path, steps: int, demands: bool = True) -> Path:
    """A bag of /clock at every step and /rail/brake/demand at every other (if demands)."""
    time = T["builtin_interfaces/msg/Time"]
    with BagWriter(path) as bag:
        bag.add_topic(CLOCK, "rosgraph_msgs/msg/Clock")
        bag.add_topic(DEMAND, "rail_abs_msgs/msg/BrakeDemand", {"history": "keep_last", "depth": 7})
        for k in range(steps):
            t_ns = k * STEP_NS
            bag.write(CLOCK, t_ns, T["rosgraph_msgs/msg/Clock"](clock=time(sec=k, nanosec=k)))
            if demands and k % 2:
                bag.write(DEMAND, t_ns + 1, _demand(k))
    return path


def _demand(k: int) -> Any:
    header = T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=k, nanosec=0), frame_id="base"
    )
    return T["rail_abs_msgs/msg/BrakeDemand"](
        header=header,
        demand=(k % 100) / 100,
        emergency=k % 7 == 0,
        pressure=1000.0 * k,
        valid_until_time=k * 1e-3 + 0.05,
        valid_until_distance=float("inf"),
    )


@pytest.fixture(scope="session")
def base_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write(tmp_path_factory.mktemp("integrity") / "bag", STEPS)


@pytest.fixture
def bag(base_bag: Path, tmp_path: Path) -> Path:
    """A fresh copy of the base bag."""
    target = tmp_path / "bag"
    shutil.copytree(base_bag, target)
    return target


def _mcap(bag: Path) -> Path:
    return bag / "bag.mcap"


def _chunks(mcap: Path) -> list[Any]:
    with mcap.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    return list(summary.chunk_indexes)


def _compressed_span(mcap: Path, chunk: int) -> tuple[int, int, int]:
    """(file offset, length, uncompressed size) of the compressed records of a chunk."""
    index = _chunks(mcap)[chunk]
    start = index.chunk_start_offset + CHUNK_FIXED + len(index.compression) + 8
    return start, index.compressed_size, index.uncompressed_size


def _flip_silent_bit(mcap: Path, chunk: int) -> int:
    """Flip one bit in the compressed records of a chunk such that zstd still decompresses
    them, to the same size but other bytes: only the CRC can tell. Returns the chunk's offset."""
    start, length, size = _compressed_span(mcap, chunk)
    raw = bytearray(mcap.read_bytes())
    original = zstandard.decompress(bytes(raw[start : start + length]), max_output_size=size)
    for position in range(start + length // 2, start + length):
        for bit in range(8):
            raw[position] ^= 1 << bit
            try:
                out = zstandard.ZstdDecompressor().decompress(
                    bytes(raw[start : start + length]), max_output_size=size
                )
            except zstandard.ZstdError:
                out = original
            if len(out) == size and out != original:
                mcap.write_bytes(raw)
                return int(_chunks(mcap)[chunk].chunk_start_offset)
            raw[position] ^= 1 << bit
    raise AssertionError("no bit flip that zstd decodes silently")


def _truncate_mid_chunk(mcap: Path, chunk: int) -> None:
    index = _chunks(mcap)[chunk]
    with mcap.open("r+b") as stream:
        stream.truncate(index.chunk_start_offset + index.chunk_length // 2)


def _kill(bag: Path) -> bytes:
    """Leave bag as a SIGKILLed recorder does: no metadata.yaml, the .mcap cut inside its last
    chunk (after the last complete one). Returns the bytes of the cut .mcap."""
    mcap = _mcap(bag)
    _truncate_mid_chunk(mcap, len(_chunks(mcap)) - 1)
    (bag / "metadata.yaml").unlink()
    return mcap.read_bytes()


def _assert_same_messages(got: BagData, want: BagData) -> None:
    assert got.topics == want.topics
    for topic in want.topics:
        np.testing.assert_array_equal(got[topic].t, want[topic].t)
        assert set(got[topic].fields) == set(want[topic].fields)
        for name, column in want[topic].fields.items():
            np.testing.assert_array_equal(got[topic][name], column, err_msg=f"{topic} {name}")


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())} if folder.is_dir() else {}


# --- item 10: chunk CRCs ----------------------------------------------------------------------


def test_every_chunk_carries_the_crc_of_its_records(base_bag: Path) -> None:
    crcs = []
    with _mcap(base_bag).open("rb") as stream:
        for record in StreamReader(stream, emit_chunks=True).records:
            if isinstance(record, Chunk):
                records = zstandard.decompress(record.data, record.uncompressed_size)
                crcs.append((record.uncompressed_crc, zlib.crc32(records)))
    assert len(crcs) == 4
    assert all(stored == computed != 0 for stored, computed in crcs)


def test_intact_bag_reads_and_checks(base_bag: Path) -> None:
    data = read_bag(base_bag)
    assert not data.partial
    assert (len(data[CLOCK]), len(data[DEMAND])) == (STEPS, STEPS // 2)
    summary = check_bag(base_bag, [CLOCK, DEMAND])
    assert summary.chunks == 4 and summary.chunks_without_crc == 0


READERS: dict[str, Callable[[Path], object]] = {
    "read_bag": read_bag,
    "read_bag one topic": lambda path: read_bag(path, topics=[DEMAND]),
    "check_bag": check_bag,
}


@pytest.mark.parametrize("reader", READERS.values(), ids=READERS.keys())
def test_flipped_bit_in_a_chunk_is_a_crc_error(bag: Path, reader: Callable[[Path], object]) -> None:
    offset = _flip_silent_bit(_mcap(bag), 1)
    with pytest.raises(BagCorruptError) as caught:
        reader(bag)
    message = str(caught.value)
    assert f"cannot read bag {bag}" in message
    assert "CRC mismatch in chunk 1 (stored 0x" in message
    assert f"at byte offset {offset} of bag.mcap" in message
    assert caught.value.offset == offset
    assert isinstance(caught.value, BagReadError) and isinstance(caught.value, OSError)


def test_report_exits_2_on_a_crc_error(
    bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _flip_silent_bit(_mcap(bag), 2)
    argv = [str(bag), "--quiet", "--no-plots", "--out", str(tmp_path / "out")]
    assert report_main(argv) == 2
    err = capsys.readouterr().err
    assert f"error: cannot read bag {bag}: CRC mismatch in chunk 2" in err
    assert "Traceback" not in err


def test_partial_read_does_not_hide_a_corrupt_chunk(bag: Path) -> None:
    _flip_silent_bit(_mcap(bag), 1)
    _kill(bag)
    with pytest.raises(BagCorruptError, match="CRC mismatch in chunk 1"):
        read_bag(bag, partial=True)


def test_undecodable_chunk_names_the_chunk(bag: Path) -> None:
    start, _, _ = _compressed_span(_mcap(bag), 1)
    raw = bytearray(_mcap(bag).read_bytes())
    raw[start] ^= 0xFF  # the zstd frame magic: zstd refuses it before any CRC
    _mcap(bag).write_bytes(raw)
    offset = _chunks(_mcap(bag))[1].chunk_start_offset
    with pytest.raises(BagCorruptError, match=rf"chunk 1 does not decompress .* offset {offset}"):
        read_bag(bag)


def test_a_bag_from_before_chunk_crcs_still_reads(bag: Path) -> None:
    """CRC 0 means "no CRC" in MCAP: such chunks are read and counted as unverified."""
    raw = bytearray(_mcap(bag).read_bytes())
    crc_at = _chunks(_mcap(bag))[2].chunk_start_offset + 33
    raw[crc_at : crc_at + 4] = bytes(4)
    _mcap(bag).write_bytes(raw)
    assert check_bag(bag).chunks_without_crc == 1
    assert read_bag(bag).message_count == STEPS * 3 // 2


def test_data_section_crc_of_a_reindexed_bag_is_verified(bag: Path) -> None:
    """reindex writes a data section CRC, which covers the message indexes too."""
    _kill(bag)
    reindex(bag)
    index = next(iter(_chunks(_mcap(bag))[0].message_index_offsets.values()))
    raw = bytearray(_mcap(bag).read_bytes())
    raw[index + 9 + 2 + 4 + 3] ^= 0x10  # a timestamp in the first message index record
    _mcap(bag).write_bytes(raw)
    with pytest.raises(BagCorruptError, match="data section CRC mismatch"):
        check_bag(bag)


# --- item 9: reindex --------------------------------------------------------------------------


def test_reindex_makes_a_killed_recording_complete(
    bag: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cut = _kill(bag)
    with pytest.raises(BagReadError, match=r"metadata\.yaml is missing"):
        read_bag(bag)
    partial = read_bag(bag, partial=True)
    assert partial.partial and 0 < partial.message_count < STEPS * 3 // 2
    assert main([str(bag)]) == 0
    captured = capsys.readouterr()
    assert "dropped the incomplete end: the file ends inside the record" in captured.err
    assert "kept as bag.mcap.damaged" in captured.out
    assert (bag / "bag.mcap.damaged").read_bytes() == cut
    full = read_bag(bag)
    assert not full.partial
    _assert_same_messages(full, partial)
    assert check_bag(bag, [CLOCK, DEMAND]).message_count == partial.message_count


def test_reindex_keeps_schemas_channel_metadata_and_crcs(bag: Path, base_bag: Path) -> None:
    _kill(bag)
    reindex(bag)
    with _mcap(base_bag).open("rb") as stream:
        before = make_reader(stream).get_summary()
    with _mcap(bag).open("rb") as stream:
        after = make_reader(stream, validate_crcs=True).get_summary()
    assert before is not None and after is not None

    def channels(summary: Any) -> list[tuple[str, str, dict[str, str], str]]:
        schemas = summary.schemas
        return [
            (c.topic, c.message_encoding, c.metadata, schemas[c.schema_id].data)
            for c in summary.channels.values()
        ]

    assert channels(after) == channels(before)
    with _mcap(bag).open("rb") as stream:
        chunks = [r for r in StreamReader(stream, emit_chunks=True).records if isinstance(r, Chunk)]
    assert chunks and all(c.uncompressed_crc != 0 for c in chunks)


def test_reindexed_metadata_is_what_bag_writer_writes(bag: Path, base_bag: Path) -> None:
    """The counts, start and duration of what was kept; every other entry as BagWriter's."""
    _kill(bag)
    partial = read_bag(bag, partial=True)
    result = reindex(bag)
    expected = yaml.safe_load((base_bag / "metadata.yaml").read_text())
    info = expected["rosbag2_bagfile_information"]
    first = min(round(partial[t].t[0] * 1e9) for t in partial.topics)  # ns
    last = max(round(partial[t].t[-1] * 1e9) for t in partial.topics)
    count = partial.message_count
    for entry in info["topics_with_message_count"]:
        entry["message_count"] = len(partial[entry["topic_metadata"]["name"]])
    info["message_count"] = info["files"][0]["message_count"] = count
    info["duration"] = info["files"][0]["duration"] = {"nanoseconds": last - first}
    info["starting_time"] = info["files"][0]["starting_time"] = {"nanoseconds_since_epoch": first}
    assert yaml.safe_load((bag / "metadata.yaml").read_text()) == expected
    assert result.message_counts == {CLOCK: len(partial[CLOCK]), DEMAND: len(partial[DEMAND])}


def test_reindex_of_a_complete_mcap_writes_bag_writers_metadata(bag: Path, base_bag: Path) -> None:
    (bag / "metadata.yaml").unlink()
    result = reindex(bag)
    assert result == ReindexResult(
        bag=bag,
        mcap=_mcap(bag),
        message_counts={CLOCK: STEPS, DEMAND: STEPS // 2},
        complete=True,
        damaged=None,
        dropped=None,
        metadata=bag / "metadata.yaml",
    )
    assert _files(bag) == _files(base_bag)  # byte for byte, metadata.yaml included


def test_reindex_result_of_a_cut_recording(bag: Path) -> None:
    _kill(bag)
    result = reindex(bag)
    assert not result.complete
    assert result.mcap == _mcap(bag) and result.damaged == bag / "bag.mcap.damaged"
    assert result.dropped is not None and "ends inside the record" in result.dropped
    assert result.message_count == read_bag(bag).message_count
    assert sorted(p.name for p in bag.iterdir()) == [
        "bag.mcap",
        "bag.mcap.damaged",
        "metadata.yaml",
    ]


def _no_mcap(bag: Path) -> None:
    _mcap(bag).unlink()


def _text(bag: Path) -> None:
    _mcap(bag).write_text("these are the notes of the test run, not a recording\n" * 20)


def _empty(bag: Path) -> None:
    _mcap(bag).write_bytes(b"")


def _inside_first_chunk(bag: Path) -> None:
    _truncate_mid_chunk(_mcap(bag), 0)


def _crc(bag: Path) -> None:
    _flip_silent_bit(_mcap(bag), 0)
    _kill(bag)


def _damaged_exists(bag: Path) -> None:
    _kill(bag)
    (bag / "bag.mcap.damaged").write_bytes(b"an earlier original")


BAD_FOR_REINDEX: dict[str, tuple[Callable[[Path], None], str]] = {
    "no .mcap": (_no_mcap, "no .mcap file in the folder"),
    "text file": (_text, r"bag\.mcap is not an MCAP file \(bad magic\)"),
    "empty file": (_empty, r"bag\.mcap is empty \(0 bytes\)"),
    "nothing complete": (_inside_first_chunk, "holds no complete message"),
    "crc mismatch": (_crc, "CRC mismatch in chunk 0"),
    "backup name taken": (_damaged_exists, r"bag\.mcap\.damaged exists already"),
}


@pytest.mark.parametrize("damage, problem", BAD_FOR_REINDEX.values(), ids=BAD_FOR_REINDEX.keys())
def test_reindex_bad_input_exits_2_and_changes_nothing(
    bag: Path,
    damage: Callable[[Path], None],
    problem: str,
    capsys: pytest.CaptureFixture[str],
) -> None:
    damage(bag)
    before = _files(bag)
    assert main([str(bag)]) == 2
    err = capsys.readouterr().err
    assert str(bag) in err
    assert re.search(problem, err), err
    assert "Traceback" not in err
    assert _files(bag) == before


@pytest.mark.parametrize("make", ["missing", "file"])
def test_reindex_needs_a_folder(
    tmp_path: Path, make: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bag"
    if make == "file":
        path.write_text("x")
    assert main([str(path)]) == 2
    err = capsys.readouterr().err
    assert f"reindex: error: cannot read bag {path}: " in err and "Traceback" not in err
    assert main([]) == 2  # argparse: BAG_DIR is required


# --- item 11: check_bag -----------------------------------------------------------------------


def test_check_bag_summarises_a_good_bag(base_bag: Path) -> None:
    summary = check_bag(base_bag, ["/rail/brake/demand"])
    assert summary == BagSummary(
        path=base_bag,
        message_counts={CLOCK: STEPS, DEMAND: STEPS // 2},
        msgtypes={CLOCK: "rosgraph_msgs/msg/Clock", DEMAND: "rail_abs_msgs/msg/BrakeDemand"},
        start_ns=0,
        end_ns=(STEPS - 1) * STEP_NS + 1,
        chunks=4,
        chunks_without_crc=0,
    )
    assert summary.message_count == STEPS * 3 // 2
    assert summary.duration == pytest.approx((STEPS - 1) * 1e-3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        summary.chunks = 0  # type: ignore[misc]


def test_check_bag_finds_a_required_topic_under_a_namespace(tmp_path: Path) -> None:
    path = tmp_path / "bag"
    with BagWriter(path) as bag:
        bag.add_topic("/train1/rail/brake/demand", "rail_abs_msgs/msg/BrakeDemand")
        bag.write("/train1/rail/brake/demand", 5, _demand(1))
    assert check_bag(path, [DEMAND]).message_counts == {"/train1/rail/brake/demand": 1}


def _missing_folder(bag: Path) -> None:
    shutil.rmtree(bag)


def _no_metadata(bag: Path) -> None:
    (bag / "metadata.yaml").unlink()


def _bag_is_a_text_file(bag: Path) -> None:
    shutil.rmtree(bag)
    bag.write_text("not a bag\n")


def _truncated(bag: Path) -> None:
    _truncate_mid_chunk(_mcap(bag), 3)


def _flipped(bag: Path) -> None:
    _flip_silent_bit(_mcap(bag), 3)


def _count_off(bag: Path) -> None:
    path = bag / "metadata.yaml"
    path.write_text(path.read_text().replace("message_count: 60000", "message_count: 60001"))


BAD_FOR_CHECK: dict[str, tuple[Callable[[Path], None], str]] = {
    "missing folder": (_missing_folder, "no such file or folder"),
    "no metadata.yaml": (_no_metadata, r"metadata\.yaml is missing .* reindex"),
    "empty .mcap": (_empty, r"bag\.mcap is empty \(0 bytes\)"),
    "text .mcap": (_text, r"bag\.mcap is not an MCAP file \(bad magic\)"),
    "text file for a folder": (_bag_is_a_text_file, r"not a rosbag2 folder \(it is a file\)"),
    "truncated": (_truncated, r"bag\.mcap is truncated: the file ends inside .* reindex"),
    "crc mismatch": (_flipped, r"CRC mismatch in chunk 3 .* byte offset \d+ of bag\.mcap"),
    "counts differ from metadata.yaml": (_count_off, "metadata.yaml says 60001 messages"),
}


@pytest.mark.parametrize("damage, problem", BAD_FOR_CHECK.values(), ids=BAD_FOR_CHECK.keys())
def test_check_bag_refuses_a_bad_bag(
    bag: Path, damage: Callable[[Path], None], problem: str
) -> None:
    damage(bag)
    with pytest.raises(BagReadError, match=rf"^cannot read bag {bag}: {problem}"):
        check_bag(bag)


def test_check_bag_refuses_a_bag_without_messages(tmp_path: Path) -> None:
    path = _write(tmp_path / "bag", 0)
    with pytest.raises(BagReadError, match="the bag holds no messages"):
        check_bag(path)


def test_check_bag_refuses_a_missing_or_silent_required_topic(tmp_path: Path) -> None:
    path = _write(tmp_path / "bag", 10, demands=False)
    assert check_bag(path, [CLOCK]).message_counts == {CLOCK: 10, DEMAND: 0}
    with pytest.raises(BagTopicError, match=f"required topic {DEMAND} has no messages") as caught:
        check_bag(path, [CLOCK, DEMAND])
    assert caught.value.topic == DEMAND
    with pytest.raises(
        BagTopicError, match=r"required topic /rail/truth/state is not in the bag \(topics pre"
    ):
        check_bag(path, ["/rail/truth/state"])
