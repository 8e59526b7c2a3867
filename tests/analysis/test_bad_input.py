"""Missing, corrupt and truncated bags; bags written by another MCAP writer (ros2 bag record)."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from analysis_runs import BagFactory
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from rail_abs_sim.analysis.cli import report_main
from rail_abs_sim.analysis.synthetic import TOPICS, SyntheticRun
from rail_abs_sim.bag import BagReadError, message_definition, read_bag, typestore


def _chunk_offsets(mcap: Path) -> list[tuple[int, int]]:
    with mcap.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    return [(c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes]


def _copy(bag: Path, tmp_path: Path) -> Path:
    target = tmp_path / bag.name
    shutil.copytree(bag, target)
    return target


def _truncate_mid_chunk(bag: Path, chunk: int) -> tuple[int, int]:
    """Cut the bag's .mcap in the middle of its chunk number `chunk`. Returns (cut, chunks)."""
    mcap = next(bag.glob("*.mcap"))
    chunks = _chunk_offsets(mcap)
    start, length = chunks[chunk]
    cut = start + length // 2
    with mcap.open("r+b") as stream:
        stream.truncate(cut)
    return cut, len(chunks)


def _messages_per_chunk(mcap: Path) -> list[int]:
    """Message count of each chunk of a complete .mcap, in file order."""
    counts = []
    with mcap.open("rb") as stream:
        for record in StreamReader(stream, emit_chunks=True).records:
            if isinstance(record, Chunk):
                counts.append(sum(isinstance(r, Message) for r in breakup_chunk(record)))
    return counts


def test_missing_bag_names_the_path(tmp_path: Path) -> None:
    with pytest.raises(BagReadError, match=r"nothere.*no such file") as caught:
        read_bag(tmp_path / "nothere")
    assert isinstance(caught.value, OSError)


def test_folder_that_is_no_bag(tmp_path: Path) -> None:
    (tmp_path / "x").mkdir()
    with pytest.raises(BagReadError, match="not a rosbag2 folder"):
        read_bag(tmp_path / "x")


def test_corrupt_metadata(short_bag: Path, tmp_path: Path) -> None:
    bag = _copy(short_bag, tmp_path)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed")
    with pytest.raises(BagReadError, match=rf"{bag}.*YAML"):
        read_bag(bag)


def test_garbage_mcap(tmp_path: Path) -> None:
    bad = tmp_path / "junk.mcap"
    bad.write_bytes(b"this is not an mcap file at all" * 10)
    with pytest.raises(BagReadError, match=r"junk.mcap.*truncated or corrupt"):
        read_bag(bad)
    with pytest.raises(BagReadError, match="not an MCAP file"):
        read_bag(bad, partial=True)


def test_truncated_mid_chunk_is_an_error_by_default(short_bag: Path, tmp_path: Path) -> None:
    bag = _copy(short_bag, tmp_path)
    _truncate_mid_chunk(bag, 1)
    with pytest.raises(BagReadError, match=r"bag.mcap is truncated or corrupt.*partial=True"):
        read_bag(bag)


@pytest.mark.parametrize("chunk", [0, 1, 2])
def test_truncated_mid_chunk_partial_read_keeps_the_complete_chunks(
    synthetic_bag: BagFactory, tmp_path: Path, chunk: int
) -> None:
    long_bag = synthetic_bag(SyntheticRun())  # 25 s at 100 Hz on 8 topics: 4 chunks
    full = read_bag(long_bag)
    bag = _copy(long_bag, tmp_path)
    per_chunk = _messages_per_chunk(next(bag.glob("*.mcap")))
    assert len(per_chunk) >= 3
    kept_expected = sum(per_chunk[:chunk])
    _truncate_mid_chunk(bag, chunk)
    data = read_bag(bag, partial=True)
    assert data.partial
    assert data.problem is not None and "truncated" in data.problem
    assert data.message_count == kept_expected < full.message_count
    for topic in data.topics:
        n = len(data[topic])
        assert (data[topic].t == full[topic].t[:n]).all()


def test_missing_metadata_yaml(short_bag: Path, tmp_path: Path) -> None:
    bag = _copy(short_bag, tmp_path)
    (bag / "metadata.yaml").unlink()
    with pytest.raises(BagReadError, match=r"metadata\.yaml is missing"):
        read_bag(bag)
    data = read_bag(bag, partial=True)
    assert data.partial and data.message_count == read_bag(short_bag).message_count


def test_cli_reports_truncation_without_traceback(
    short_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = _copy(short_bag, tmp_path)
    _truncate_mid_chunk(bag, 1)
    assert report_main([str(bag), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"cannot read bag {bag}" in err and "truncated" in err
    assert "Traceback" not in err
    assert report_main([str(bag), "--partial", "--out", str(tmp_path / "out"), "--no-plots"]) == 0
    captured = capsys.readouterr()
    assert "warning: partial read" in captured.err
    assert "PARTIAL READ" in captured.out


@pytest.mark.parametrize("argv", [["/definitely/not/here"], ["--threshold", "x", "b"], []])
def test_cli_bad_arguments_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert report_main(argv) == 2
    err = capsys.readouterr().err
    assert err and "Traceback" not in err


def test_reads_a_bag_from_another_mcap_writer(tmp_path: Path) -> None:
    """Like `ros2 bag record`: mcap library writer, ros2msg schemas, log time != header stamp."""
    store = typestore()
    msgtype = TOPICS["/rail/brake/demand"]
    types = store.types
    path = tmp_path / "recorded_0.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="rosbag2-like")
        schema = writer.register_schema(msgtype, "ros2msg", message_definition(msgtype).encode())
        channel = writer.register_channel(
            "/rail/brake/demand", "cdr", schema, {"offered_qos_profiles": ""}
        )
        for k in range(5):
            stamp = types["builtin_interfaces/msg/Time"](sec=k, nanosec=0)
            header = types["std_msgs/msg/Header"](stamp=stamp, frame_id="")
            msg = types[msgtype](
                header=header,
                demand=0.2 * k,
                emergency=False,
                pressure=1e4 * k,
                valid_until_time=k + 1.0,
                valid_until_distance=math.inf,
            )
            raw = store.serialize_cdr(msg, msgtype)
            writer.add_message(
                channel, log_time=10**12 + k, data=bytes(raw), publish_time=10**12 + k
            )
        writer.finish()
    series = read_bag(path)["/rail/brake/demand"]
    assert list(series["header.stamp"]) == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert series.t[0] == pytest.approx(1000.0)
    assert list(series["demand"]) == pytest.approx([0.0, 0.2, 0.4, 0.6, 0.8])


def test_killed_recorder_no_metadata_and_cut_mcap(
    synthetic_bag: BagFactory, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A recorder killed mid-run: no metadata.yaml, the MCAP ends inside a chunk."""
    bag = _copy(synthetic_bag(SyntheticRun()), tmp_path)
    (bag / "metadata.yaml").unlink()
    _truncate_mid_chunk(bag, 2)
    with pytest.raises(BagReadError, match=r"metadata\.yaml is missing"):
        read_bag(bag)
    data = read_bag(bag, partial=True)
    assert data.partial and data.message_count > 0
    assert report_main([str(bag), "--quiet", "--no-plots", "--out", str(tmp_path / "o")]) == 2
    assert "Traceback" not in capsys.readouterr().err
    assert (
        report_main([str(bag), "--partial", "--quiet", "--no-plots", "--out", str(tmp_path / "o")])
        == 0
    )


NEWER_TRUTH_FIELDS = (  # the flange and load fields, and sensor_fault
    "sensor_fault",
    "wheel_load_left",
    "wheel_load_right",
    "flange_force_left",
    "flange_force_right",
    "y_q_left",
    "y_q_right",
    "nadal_limit",
)


def _field_name(line: str) -> str | None:
    """The field a .msg line declares ("float64[] y  # ..." -> "y"), None for other lines."""
    words = line.split("#", 1)[0].split()
    return words[1] if len(words) >= 2 else None


@pytest.mark.parametrize("cut", [False, True])
def test_reads_a_bag_recorded_before_the_flange_fields(tmp_path: Path, cut: bool) -> None:
    """A bag whose TruthState schema predates the flange fields (no wheel loads, flange forces,
    Y/Q or Nadal limit), whole or cut before its summary: the reader decodes it with its embedded
    schema (the scan of a cut file registered the project's types first, and refused the older
    definition), and the analysis reports the new metrics as missing, with the reason."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: PLC0415

    from rail_abs_sim.analysis.metrics import compute_metrics  # noqa: PLC0415

    msgtype = "rail_abs_msgs/msg/TruthState"
    old = "\n".join(
        line
        for line in message_definition(msgtype).splitlines()
        if _field_name(line) not in NEWER_TRUTH_FIELDS
    )
    assert "nadal_limit" not in old and "y_q_left" not in old
    store = get_typestore(Stores.EMPTY)
    store.register({k: v for k, v in typestore().fielddefs.items() if k != msgtype})
    store.register(get_types_from_msg(old, msgtype))
    types = store.types
    fields = [name for name, _ in store.fielddefs[msgtype][1]]
    path = tmp_path / "old_0.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream, use_chunking=not cut)
        writer.start(profile="ros2", library="rail-abs, TruthState without the flange fields")
        schema = writer.register_schema(msgtype, "ros2msg", old.encode())
        channel = writer.register_channel("/rail/truth/state", "cdr", schema, {})
        for k in range(20):
            values = {name: np.full(1, 1.0 + 0.1 * k) for name in fields}
            stamp = types["builtin_interfaces/msg/Time"](sec=0, nanosec=10_000_000 * k)
            values.update(
                header=types["std_msgs/msg/Header"](stamp=stamp, frame_id="track"),
                step=k, s=float(k), v=20.0 - k, acceleration=-1.0, curvature=0.0, cant=0.0,
                gradient=0.0, bogie=np.zeros(1, dtype=np.uint8),
            )  # fmt: skip
            raw = store.serialize_cdr(types[msgtype](**values), msgtype)
            writer.add_message(channel, log_time=k, data=bytes(raw), publish_time=k)
        if not cut:  # a cut file has no summary: the reader scans it with its embedded schemas
            writer.finish()
    bag = read_bag(path, partial=cut)
    truth = bag["/rail/truth/state"]
    assert "y_q_left" not in truth.fields
    assert list(truth["v"]) == pytest.approx([20.0 - k for k in range(20)])
    report = compute_metrics(bag)
    for name in ("max_y_q", "nadal_margin", "flange_contact_time"):
        metric = report[name]
        assert metric.value is None and "older bag" in metric.reason, (name, metric)
