"""bags.reader: reading our own and foreign bags, custom types, CRCs, damaged files and the errors they give."""

from __future__ import annotations

import shutil
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest

from artforms_ros import bags
from artforms_ros.core.contract import ContractError
from artforms_ros.core.errors import BagError

from bag_samples import N, expected_js, rosbags_joint_states


def test_read_messages_values_and_filter(sample: Path):
    msgs = list(bags.read_messages(sample))
    assert len(msgs) == 2 * N + 3
    js = list(bags.read_messages(sample, topics=["joint_states"]))
    assert [m.topic for m in js] == ["joint_states"] * N
    assert [m.timestamp_ns for m in js] == [10_000 + 1_000 * i for i in range(N)]
    for i, (_topic, _t, m) in enumerate(js):
        np.testing.assert_array_equal(m.position, expected_js(i))
        np.testing.assert_array_equal(m.velocity, [1.0, 0.0, 0.5])
    # bare .mcap file and topic given as absolute name of a relative topic is not matched by accident
    assert len(list(bags.read_messages(sample / "run1_0.mcap", topics="hand_position"))) == N
    assert list(bags.read_messages(sample, topics=["nonexistent"])) == []


def test_reads_foreign_writers(tmp_path: Path):
    """Bags from rosbags' own writer (no CRCs) and bare files from mcap_ros2 (zstd) read too."""
    from mcap_ros2.writer import Writer as McapRos2Writer
    rosbags_joint_states(tmp_path / "rb", "mcap", "/joint_states", 5)
    got = list(bags.read_messages(tmp_path / "rb"))
    assert [list(m.message.position) for m in got] == [[i, -i] for i in range(5)]
    with open(tmp_path / "m2.mcap", "wb") as fh:
        w2 = McapRos2Writer(fh)
        schema = w2.register_msgdef("geometry_msgs/msg/Point", "float64 x\nfloat64 y\nfloat64 z\n")
        for i in range(7):
            w2.write_message("/hand_position", schema, {"x": float(i), "y": 2.0, "z": 0.0}, log_time=i)
        w2.finish()
    got = list(bags.read_messages(tmp_path / "m2.mcap", topics=["hand_position"]))
    assert [(m.timestamp_ns, m.message.x) for m in got] == [(i, float(i)) for i in range(7)]


def test_custom_type_from_embedded_schema(tmp_path: Path):
    """A type the typestore does not know is decoded from the definition the bag carries."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    other = get_typestore(Stores.ROS2_JAZZY)
    msgdef = "float64 torque\nstring label\n"
    other.register(get_types_from_msg(msgdef, "arm_msgs/msg/Probe"))
    cls = other.types["arm_msgs/msg/Probe"]
    info = bags.TopicInfo("probe", "arm_msgs/msg/Probe", [], msgdef, "ros2msg", "")
    with bags.BagWriter(tmp_path / "c", {"probe": info}) as w:
        w.write("probe", 5, bytes(other.serialize_cdr(cls(torque=1.5, label="x"), "arm_msgs/msg/Probe")))
    (m,) = list(bags.read_messages(tmp_path / "c"))
    assert (m.message.torque, m.message.label) == (1.5, "x")


def test_bit_flips_raise_bag_error(sample: Path, tmp_path: Path):
    data = (sample / "run1_0.mcap").read_bytes()
    f = tmp_path / "flipped.mcap"
    rng = np.random.default_rng(11)
    positions = sorted(set(rng.integers(0, len(data), size=150).tolist()) | {0, 8, 20, len(data) // 2,
                                                                               len(data) - 1, len(data) - 20})
    for pos in positions:
        for bit in (0, 7):
            b = bytearray(data)
            b[pos] ^= 1 << bit
            f.write_bytes(bytes(b))
            if pos >= len(data) - 8:
                # the closing magic itself: every record before it checks out, so this is a
                # damaged tail, not damaged data: all messages, with a warning
                with pytest.warns(bags.BagDamagedWarning, match="closing magic"):
                    assert len(list(bags.read_raw(f))) == 2 * N + 3
                continue
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # a flip must not pass as mere truncation
                with pytest.raises(BagError):
                    list(bags.read_raw(f))


def test_bit_flip_in_payload_of_a_bag_dir(sample: Path, tmp_path: Path):
    bad = tmp_path / "bad"
    shutil.copytree(sample, bad)
    f = bad / "run1_0.mcap"
    data = bytearray(f.read_bytes())
    i = data.find(bags.serialize(bags.point(10 * 0.25, 1.0 / 11, 0.0)))
    data[i + 6] ^= 0x04
    f.write_bytes(bytes(data))
    with pytest.raises(BagError, match="chunk CRC mismatch"):
        list(bags.read_messages(bad))


def test_data_section_and_summary_crcs(sample: Path, tmp_path: Path):
    """Flips outside any chunk: a message index (data section CRC) and the summary (summary CRC)."""
    data = (sample / "run1_0.mcap").read_bytes()
    pos, index_at, data_end = 8, None, None
    while data_end is None:
        op, length = struct.unpack_from("<BQ", data, pos)
        if op == 0x07 and index_at is None:
            index_at = pos
        if op == 0x0F:
            data_end = pos
        pos += 9 + length
    f = tmp_path / "x.mcap"
    for where, what in ((index_at + 9 + 8, "data section CRC"), (data_end + 9 + 4 + 30, "summary CRC")):
        b = bytearray(data)
        b[where] ^= 0x20
        f.write_bytes(bytes(b))
        with pytest.raises(BagError, match=what):
            list(bags.read_raw(f))


def test_clear_errors(tmp_path: Path, sample: Path):
    with pytest.raises(BagError, match="does not exist"):
        list(bags.read_messages(tmp_path / "nope"))
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not an mcap file at all")
    with pytest.raises(BagError, match="not an MCAP file"):
        list(bags.read_messages(junk))
    empty = tmp_path / "emptydir"
    empty.mkdir()
    with pytest.raises(BagError, match="no .mcap"):
        list(bags.read_messages(empty))
    with pytest.raises(BagError, match="exists already"):
        bags.BagWriter(sample, {"target": ("geometry_msgs/Point", "latched")})
    with pytest.raises(BagError, match="QoS"):
        bags.BagWriter(tmp_path / "q", {"target": ("geometry_msgs/Point", "nonsense")})
    with pytest.raises(ContractError, match="not in the topic contract"):
        bags.contract_topics(["elbow"])


def test_error_types(sample: Path, tmp_path: Path):
    with pytest.raises(bags.BagMissingError):
        bags.bag_info(tmp_path / "nope")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not an mcap file at all")
    with pytest.raises(bags.NotABagError):
        bags.bag_info(junk)
    bad = bytearray((sample / "run1_0.mcap").read_bytes())
    i = bad.find(bags.serialize(bags.point(10 * 0.25, 1.0 / 11, 0.0)))
    bad[i + 6] ^= 0x04
    junk.write_bytes(bytes(bad))
    with pytest.raises(bags.BagCRCError):
        bags.bag_info(junk)
    with pytest.raises(bags.BagExistsError):
        bags.BagWriter(sample, {"target": ("geometry_msgs/Point", "latched")})
    assert all(issubclass(getattr(bags, n), BagError) for n in bags.errors.__all__ if n.endswith("Error"))


def test_sqlite3_bag_via_rosbags(tmp_path: Path):
    rosbags_joint_states(tmp_path / "db", "sqlite3", "/arm/joint_states", 6)
    info = bags.bag_info(tmp_path / "db")
    assert info.storage == "sqlite3" and info.topics["/arm/joint_states"].count == 6
    assert [f.suffix for f in info.files] == [".db3"]          # `artforms bag info` said "0 file(s)"
    got = list(bags.read_messages(tmp_path / "db", topics="joint_states"))
    assert [(m.timestamp_ns, list(m.message.position)) for m in got] == [(100 + i, [i, -i]) for i in range(6)]
    # the own MCAP bags read through rosbags too, with the same result
    assert [m.timestamp_ns for m in bags.read_raw(tmp_path / "db", reader="rosbags")] == [100 + i for i in range(6)]


def test_zero_byte_bag_says_so(tmp_path: Path):
    from artforms_ros.studies.playback import extract_motion

    d = tmp_path / "zero"
    d.mkdir()
    (d / "zero_0.mcap").write_bytes(b"")
    for call in (lambda: list(bags.read_messages(d)), lambda: bags.bag_info(d), lambda: extract_motion(d),
                 lambda: bags.recover_bag(d, tmp_path / "out")):
        with pytest.raises(bags.BagEmptyError, match=r"empty \(0 bytes\)"):
            call()
    (d / "zero_0.mcap").write_bytes(b"\x89MCA")
    with pytest.raises(bags.BagEmptyError, match="4 bytes"):
        bags.bag_info(d)
