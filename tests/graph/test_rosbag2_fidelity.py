"""A run's bag as rosbag2 (Jazzy) writes one, checked with other libraries than the project's
own: the `mcap` reader for the records, `mcap-ros2-support` for decoding, and the type
descriptions (RIHS01 hashes) that rosidl installed with each message package.

rosbag2's MCAP storage plugin gives every channel the metadata keys `offered_qos_profiles`
and `topic_type_hash`, and rebuilds the bag's topic list from them when metadata.yaml is
missing (`ros2 bag reindex`); metadata.yaml says `ros_distro: jazzy`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
import yaml
from ament_index_python.packages import get_package_share_directory
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from rail_abs_sim.bag.types import typestore
from rail_abs_sim.runner import EXIT_OK
from support.graph_run import GRAPH_DT, explain, run_graph

pytestmark = [pytest.mark.graph, pytest.mark.slow]

QOS_KEYS = {
    "history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
    "liveliness_lease_duration", "avoid_ros_namespace_conventions",
}  # fmt: skip


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fidelity") / "run"
    result = run_graph("paper.yaml", out, "--dt", str(GRAPH_DT))
    assert result.returncode == EXIT_OK, result.stderr + explain(out)
    return out / "bag"


def mcap_file(bag: Path) -> Path:
    (path,) = bag.glob("*.mcap")
    return path


def installed_hash(msgtype: str) -> str:
    """The RIHS01 hash rosidl wrote into <share>/<package>/msg/<Type>.json for msgtype."""
    package, _, name = msgtype.split("/")
    description = Path(get_package_share_directory(package)) / "msg" / f"{name}.json"
    hashes = json.loads(description.read_text())["type_hashes"]
    return next(h["hash_string"] for h in hashes if h["type_name"] == msgtype)


def test_every_channel_carries_the_qos_profiles_and_the_installed_type_hash(bag):
    with mcap_file(bag).open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.channels
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert (schema.encoding, channel.message_encoding) == ("ros2msg", "cdr"), channel.topic
        assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}, channel.topic
        assert channel.metadata["topic_type_hash"] == installed_hash(schema.name), channel.topic
        profiles = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert isinstance(profiles, list) and len(profiles) == 1, channel.topic
        assert set(profiles[0]) == QOS_KEYS, channel.topic


def test_metadata_yaml_and_the_mcap_say_jazzy_and_list_the_same_topics(bag):
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["ros_distro"] == "jazzy"
    with mcap_file(bag).open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        (record,) = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
    assert summary is not None
    serialized = yaml.safe_load(record.metadata["serialized_metadata"])
    assert serialized["ros_distro"] == "jazzy"
    channels = {
        c.topic: (summary.schemas[c.schema_id].name, c.metadata["topic_type_hash"])
        for c in summary.channels.values()
    }
    listed = {
        t["topic_metadata"]["name"]: (
            t["topic_metadata"]["type"],
            t["topic_metadata"]["type_description_hash"],
        )
        for t in info["topics_with_message_count"]
    }
    assert listed == channels
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }
    assert summary.statistics is not None
    in_mcap = summary.statistics.channel_message_counts
    assert counts == {c.topic: in_mcap[c.id] for c in summary.channels.values()}


def test_mcap_ros2_decodes_every_message_as_rosbags_does(bag):
    """Two independent CDR decoders agree on every field of every message."""
    store = typestore()
    decoded = 0
    with mcap_file(bag).open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, message, ros_msg in reader.iter_decoded_messages():
            theirs = store.deserialize_cdr(message.data, schema.name)
            assert_same(ros_msg, theirs, f"{channel.topic}[{message.sequence}]")
            decoded += 1
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert decoded == info["message_count"] > 0


def assert_same(ours: Any, theirs: Any, where: str) -> None:
    """Field by field: numbers (NaN equal to NaN), strings, sequences and nested messages."""
    fields = getattr(ours, "__slots__", None)  # mcap_ros2's messages: the fields, no constants
    if fields is not None:
        assert fields, where
        for name in fields:
            assert_same(getattr(ours, name), getattr(theirs, name), f"{where}.{name}")
        return
    if isinstance(theirs, (str, bytes)):
        assert ours == theirs, where
        return
    if hasattr(theirs, "__len__"):
        assert len(ours) == len(theirs), where
        for i, (a, b) in enumerate(zip(ours, theirs, strict=True)):
            assert_same(a, b, f"{where}[{i}]")
        return
    if isinstance(theirs, float) and math.isnan(theirs):
        assert math.isnan(ours), where
        return
    assert ours == theirs, where
