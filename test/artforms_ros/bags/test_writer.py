"""bags.writer: the rosbag2/MCAP layout, checked against rosbags and mcap_ros2; checkpoints, metadata, close in finally."""

from __future__ import annotations

import shutil
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from artforms_ros import bags
from artforms_ros.core.errors import BagError

from bag_samples import N, expected_js, rosbags_count, mcap_count


def test_layout_one_mcap_and_metadata(sample: Path):
    files = sorted(p.name for p in sample.iterdir())
    assert files == ["metadata.yaml", "run1_0.mcap"]
    meta = yaml.safe_load((sample / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["run1_0.mcap"]
    assert meta["message_count"] == 2 * N + 3
    by = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert by["joint_states"]["topic_metadata"]["type"] == "sensor_msgs/msg/JointState"
    assert by["joint_states"]["message_count"] == N
    assert by["hand_position"]["message_count"] == N
    assert by["target"]["message_count"] == 1
    assert by["/clock"]["topic_metadata"]["type"] == "rosgraph_msgs/msg/Clock"
    tq = by["target"]["topic_metadata"]["offered_qos_profiles"][0]
    assert (tq["reliability"], tq["durability"], tq["depth"]) == ("reliable", "transient_local", 1)
    jq = by["joint_states"]["topic_metadata"]["offered_qos_profiles"][0]
    assert jq["reliability"] == "reliable"  # offered as joint_state_broadcaster does
    assert by["target"]["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
    assert meta["starting_time"]["nanoseconds_since_epoch"] == 1_000
    assert meta["duration"]["nanoseconds"] == 500_000 - 1_000
    assert "&id" not in (sample / "metadata.yaml").read_text()  # no YAML aliases


def test_roundtrip_rosbags(sample: Path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(sample) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert conns["joint_states"].msgcount == N
        assert conns["target"].ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
        js, hand = [], []
        for c, t, raw in reader.messages():
            msg = store.deserialize_cdr(raw, c.msgtype)
            if c.topic == "joint_states":
                js.append((t, msg))
            elif c.topic == "hand_position":
                hand.append((t, msg))
            elif c.topic == "target":
                assert (msg.x, msg.y) == (3.5, -2.25)
    assert len(js) == N and len(hand) == N
    for i, (t, m) in enumerate(js):
        assert t == 10_000 + 1_000 * i
        assert list(m.name) == ["j1", "j2", "j3"]
        np.testing.assert_array_equal(m.position, expected_js(i))
        assert m.header.stamp.nanosec == t + 7
    for i, (t, m) in enumerate(hand):
        assert (m.x, m.y) == (i * 0.25, 1.0 / (i + 1))


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # mcap_ros2.reader's own notice
def test_roundtrip_mcap_ros2_with_crcs(sample: Path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from mcap_ros2.reader import read_ros2_messages

    mcap_file = sample / "run1_0.mcap"
    js = [m for m in read_ros2_messages(str(mcap_file), topics=["joint_states"])]
    assert len(js) == N
    for i, m in enumerate(js):
        assert list(m.ros_msg.position) == expected_js(i)
        assert m.log_time_ns == 10_000 + 1_000 * i
        assert m.schema.encoding == "ros2msg" and m.schema.name == "sensor_msgs/msg/JointState"
    with open(mcap_file, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        assert summary.statistics.message_count == 2 * N + 3
        assert all(ci.compression == "" for ci in summary.chunk_indexes)
        assert len(summary.chunk_indexes) > 1  # small chunks: several, each with a CRC
        chans = {c.topic: c for c in summary.channels.values()}
        assert "transient_local" in chans["target"].metadata["offered_qos_profiles"]
        assert chans["target"].metadata["topic_type_hash"].startswith("RIHS01_")
        decoded = {ch.topic: m for _s, ch, _r, m in reader.iter_decoded_messages(topics=["diagnostics", "/clock"])}
        assert decoded["diagnostics"].status[0].values[0].value == "0.125"
        assert decoded["/clock"].clock.sec == 5 and decoded["/clock"].clock.nanosec == 123
        names = {m.name for m in reader.iter_metadata()}
        assert "rosbag2" in names
    # every chunk really carries a CRC
    with open(mcap_file, "rb") as fh:
        for ci in summary.chunk_indexes:
            fh.seek(ci.chunk_start_offset + 9 + 24)
            assert struct.unpack("<I", fh.read(4))[0] != 0


def test_close_in_finally_after_error(tmp_path: Path):
    w = bags.BagWriter(tmp_path / "e", {"target": ("geometry_msgs/msg/Point", "latched")})
    try:
        w.write_msg("target", 1, bags.point(1, 2))
        with pytest.raises(BagError, match="not declared"):
            w.write("markers", 2, b"")
    finally:
        w.close()
    w.close()  # idempotent
    with pytest.raises(BagError, match="closed"):
        w.write_msg("target", 3, bags.point())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert [m.message.y for m in bags.read_messages(tmp_path / "e")] == [2.0]


def test_writer_killed_between_checkpoints_leaves_an_openable_bag(tmp_path: Path):
    """A snapshot of the directory while the writer is still open is what a SIGKILL leaves:
    metadata.yaml is there and rosbags, mcap and the own reader open it without repair."""
    topics = bags.contract_topics(["joint_states", "hand_position", "/clock"])
    w = bags.BagWriter(tmp_path / "live", topics, chunk_size=2048, optional=["/clock"])
    try:
        snap = tmp_path / "snap0"
        shutil.copytree(tmp_path / "live", snap)  # right after opening: an empty, valid bag
        assert rosbags_count(snap) == 0 and list(bags.read_raw(snap)) == []
        for i in range(300):
            w.write_msg("joint_states", 1000 * i, bags.joint_state(["a", "b"], [i, 0.5]))
            w.write_msg("hand_position", 1000 * i + 1, bags.point(i, 1))
            if i == 199:
                w.flush()
        snap = tmp_path / "snap1"
        shutil.copytree(tmp_path / "live", snap)
    finally:
        w.close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a checkpointed file is not truncated
        on_disk = list(bags.read_raw(snap))
    assert len(on_disk) >= 400  # everything up to the explicit flush, plus full chunks since
    assert on_disk == list(bags.read_raw(tmp_path / "live"))[:len(on_disk)]
    assert rosbags_count(snap) == len(on_disk)
    assert mcap_count(snap / "live_0.mcap") == len(on_disk)
    meta = yaml.safe_load((snap / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == len(on_disk)
    # /clock was declared optional and never written: no empty topic in the bag
    assert set(bags.bag_info(tmp_path / "live").topics) == {"joint_states", "hand_position"}


def test_a_readable_checkpoint_is_listed_in_metadata(tmp_path: Path, monkeypatch):
    """Whenever the MCAP file's closing tail is on disk (the file reads as complete), metadata.yaml
    already lists every topic with messages in it: a recorder killed right after a checkpoint
    (late channels: a topic's channel starts with its first message) leaves a directory that
    rosbag2 tools read in full, not one whose metadata hides a new topic."""
    from artforms_ros.bags import writer as bag_writer

    out = tmp_path / "late"
    seen: list[tuple[set, set]] = []
    put_tail = bag_writer._CheckpointFile.put_tail

    def checked_put_tail(self):
        put_tail(self)
        if (out / "metadata.yaml").is_file():
            meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
            listed = {t["topic_metadata"]["name"] for t in meta["topics_with_message_count"]}
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", bags.BagTruncatedWarning)
                in_file = {m.topic for m in bags.read_raw(out / "late_0.mcap")}
            seen.append((in_file, listed))

    monkeypatch.setattr(bag_writer._CheckpointFile, "put_tail", checked_put_tail)
    topics = bags.contract_topics(["joint_states", "hand_position"])
    with bags.BagWriter(out, topics, chunk_size=512, late_channels=True) as w:
        for i in range(40):
            w.write_msg("joint_states", 1_000 * (i + 1), bags.joint_state(["a", "b"], [0.1 * i, 1.0]))
            if i >= 20:
                w.write("hand_position", 1_000 * (i + 1) + 1, bags.serialize(bags.point(i, 1.0, 0.0)))
    assert len(seen) > 3 and any(in_file for in_file, _ in seen)
    assert all(in_file <= listed for in_file, listed in seen), seen


def test_a_metadata_period_rewrites_metadata_when_a_topic_appears_and_otherwise_at_most_that_often(tmp_path: Path):
    """metadata_period_s: a killed bag's metadata lists every topic whose messages are readable
    (rewritten when a channel appears), while its counts may lag by up to the period."""
    topics = bags.contract_topics(["joint_states", "hand_position"])
    w = bags.BagWriter(tmp_path / "b", topics, late_channels=True, metadata_period_s=3600.0)

    def meta():
        m = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        return {t["topic_metadata"]["name"]: t["message_count"] for t in m["topics_with_message_count"]}

    try:
        w.write_msg("joint_states", 1, bags.joint_state(["a"], [0.0]))
        w.flush()
        assert meta() == {"joint_states": 1}                       # a new channel: rewritten
        for i in range(5):
            w.write_msg("joint_states", 10 + i, bags.joint_state(["a"], [float(i)]))
        w.flush()
        assert meta() == {"joint_states": 1}                       # within the period: counts lag
        assert len(list(bags.read_raw(tmp_path / "b"))) == 6       # ... the messages are readable
        w.write_msg("hand_position", 20, bags.point(1.0, 2.0))
        w.flush()
        assert meta() == {"joint_states": 6, "hand_position": 1}   # a topic appeared: listed at once
    finally:
        w.close()
    assert meta() == {"joint_states": 6, "hand_position": 1}
