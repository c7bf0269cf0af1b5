"""bags.py: rosbag2/MCAP writing and reading without ROS, checked against rosbags and mcap_ros2."""

from __future__ import annotations

import shutil
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from artforms_ros import bags
from artforms_ros.contract import ContractError
from artforms_ros.errors import BagError

N = 120


def _write_sample(path: Path, chunk_size: int = 4096) -> Path:
    topics = bags.contract_topics(["target", "joint_states", "hand_position", "diagnostics", "/clock"])
    diag = bags.msg_class("diagnostic_msgs/msg/DiagnosticArray")
    status = bags.msg_class("diagnostic_msgs/msg/DiagnosticStatus")
    kv = bags.msg_class("diagnostic_msgs/msg/KeyValue")
    with bags.BagWriter(path, topics, chunk_size=chunk_size) as w:
        w.write_msg("/clock", 1_000, bags.clock(5_000_000_123))
        w.write_msg("target", 2_000, bags.point(3.5, -2.25, 0.0))
        for i in range(N):
            t = 10_000 + 1_000 * i
            w.write_msg("joint_states", t, bags.joint_state(["j1", "j2", "j3"], [0.1 * i, 2.0, -1.5 - i],
                                                           velocity=[1.0, 0.0, 0.5], stamp_ns=t + 7))
            # raw CDR path, as the recorder uses it
            w.write("hand_position", t + 100, bags.serialize(bags.point(i * 0.25, 1.0 / (i + 1), 0.0)))
        w.write_msg("diagnostics", 500_000, diag(header=bags.header(500_000, "arm"), status=[status(
            level=1, name="segment", message="done", hardware_id="sim",
            values=[kv(key="postural_error", value="0.125")])]))
    return path


@pytest.fixture()
def sample(tmp_path: Path) -> Path:
    return _write_sample(tmp_path / "run1")


def _expected_js(i: int):
    return [0.1 * i, 2.0, -1.5 - i]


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
        np.testing.assert_array_equal(m.position, _expected_js(i))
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
        assert list(m.ros_msg.position) == _expected_js(i)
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


def test_read_messages_values_and_filter(sample: Path):
    msgs = list(bags.read_messages(sample))
    assert len(msgs) == 2 * N + 3
    js = list(bags.read_messages(sample, topics=["joint_states"]))
    assert [m.topic for m in js] == ["joint_states"] * N
    assert [m.timestamp_ns for m in js] == [10_000 + 1_000 * i for i in range(N)]
    for i, (_topic, _t, m) in enumerate(js):
        np.testing.assert_array_equal(m.position, _expected_js(i))
        np.testing.assert_array_equal(m.velocity, [1.0, 0.0, 0.5])
    # bare .mcap file and topic given as absolute name of a relative topic is not matched by accident
    assert len(list(bags.read_messages(sample / "run1_0.mcap", topics="hand_position"))) == N
    assert list(bags.read_messages(sample, topics=["nonexistent"])) == []


def _rosbags_joint_states(path: Path, storage: str, topic: str, n: int) -> Path:
    """A bag from rosbags' own writer (no CRCs): n JointStates with positions [i, -i] at t = 100 + i."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9 if storage == "mcap" else 8, storage_plugin=plugin) as w:
        c = w.add_connection(topic, "sensor_msgs/msg/JointState", typestore=bags.typestore())
        for i in range(n):
            w.write(c, 100 + i, bags.serialize(bags.joint_state(["a", "b"], [i, -i])))
    return path


def test_reads_foreign_writers(tmp_path: Path):
    """Bags from rosbags' own writer (no CRCs) and bare files from mcap_ros2 (zstd) read too."""
    from mcap_ros2.writer import Writer as McapRos2Writer
    _rosbags_joint_states(tmp_path / "rb", "mcap", "/joint_states", 5)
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


def _message_ends(data: bytes, payloads: list[bytes]) -> list[int]:
    """Byte offset just past each message's payload (uncompressed chunks hold payloads verbatim)."""
    ends, pos = [], 0
    for p in payloads:
        i = data.find(p, pos)
        assert i >= 0
        ends.append(i + len(p))
        pos = i + len(p)
    return ends


def test_truncated_copy_yields_every_complete_message_and_recovers(sample: Path, tmp_path: Path):
    src = sample / "run1_0.mcap"
    data = src.read_bytes()
    full = list(bags.read_raw(sample))
    ends = _message_ends(data, [m.data for m in full])
    rng = np.random.default_rng(3)
    cuts = sorted(set(rng.integers(9, ends[-1] + 200, size=60).tolist()) | {ends[N], ends[N] - 1, len(data) - 1})
    cut_dir = tmp_path / "cut"
    cut_dir.mkdir()
    for cut in cuts:
        f = cut_dir / "killed.mcap"
        f.write_bytes(data[:cut])
        with pytest.warns(bags.BagTruncatedWarning):
            got = list(bags.read_raw(f))
        complete = sum(1 for e in ends if e <= cut)
        assert got == full[:complete], f"cut at {cut}: got {len(got)}, expected {complete}"

    # a killed recorder leaves a directory with the .mcap and no metadata.yaml
    killed = tmp_path / "killed"
    killed.mkdir()
    cut = ends[N]  # somewhere in the middle
    (killed / "killed_0.mcap").write_bytes(data[:cut])
    complete = sum(1 for e in ends if e <= cut)
    with pytest.warns(bags.BagTruncatedWarning):
        decoded = list(bags.read_messages(killed))
    assert len(decoded) == complete
    info = bags.recover_bag(killed, tmp_path / "fixed")
    assert not info.truncated and info.message_count == complete
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a recovered bag reads without any warning
        again = list(bags.read_raw(tmp_path / "fixed"))
    assert again == full[:complete]
    # and the recovered bag is a proper rosbag2 bag for rosbags, with QoS kept
    from rosbags.rosbag2 import Reader
    with Reader(tmp_path / "fixed") as reader:
        assert sum(c.msgcount for c in reader.connections) == complete
        conns = {c.topic: c for c in reader.connections}
        assert conns["target"].ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
        assert len(list(reader.messages())) == complete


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


def test_core_modules_do_not_import_rclpy():
    import subprocess
    import sys
    code = ("import sys, artforms_ros.bags, artforms_ros.bags.cli, artforms_ros.contract, artforms_ros.playback; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rosbag2_py')]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)


# ---------------------------------------------------------------------------------------------
# Damaged files: garbage tails, empty files, a writer killed between checkpoints


def _rosbags_count(path: Path) -> int:
    from rosbags.rosbag2 import Reader
    with Reader(path) as r:
        return sum(1 for _ in r.messages())


def _mcap_count(f: Path) -> int:
    from mcap.reader import make_reader
    with open(f, "rb") as fh:
        return sum(1 for _ in make_reader(fh, validate_crcs=True).iter_messages())


def _chunk_ends(data: bytes) -> list[int]:
    """Byte offsets just past each chunk record of an MCAP file's data section."""
    out, pos = [], 8
    while pos + 9 <= len(data):
        op, length = struct.unpack_from("<BQ", data, pos)
        if op == 0x0F:
            break
        if op == 0x06:
            out.append(pos + 9 + length)
        pos += 9 + length
    return out


def _guaranteed(ends: list[int], chunk_ends: list[int], cut: int) -> int:
    """Messages whose whole chunk lies before ``cut``: these come back whatever follows the cut."""
    done = max([c for c in chunk_ends if c <= cut], default=0)
    return sum(1 for e in ends if e <= done)


@pytest.mark.parametrize("where", ["after_footer", "after_cut"])
def test_garbage_tail_is_salvaged_and_recovered(sample: Path, tmp_path: Path, where: str):
    full = list(bags.read_raw(sample))
    data = (sample / "run1_0.mcap").read_bytes()
    ends = _message_ends(data, [m.data for m in full])
    rng = np.random.default_rng(5)
    cut = len(data) if where == "after_footer" else ends[N] + 3  # killed mid-write, then junk
    bad = tmp_path / "bad"
    shutil.copytree(sample, bad)
    (bad / "run1_0.mcap").write_bytes(data[:cut] + rng.integers(0, 256, size=3000, dtype=np.uint8).tobytes())
    with pytest.warns(bags.BagTruncatedWarning, match="does not end properly"):
        got = list(bags.read_raw(bad))
    if where == "after_footer":
        assert got == full            # every byte before the junk checks out
    else:
        assert got == full[:len(got)] and len(got) >= _guaranteed(ends, _chunk_ends(data), cut) > N // 2
    expect = len(got)
    with pytest.raises(bags.BagTruncatedError):
        list(bags.read_raw(bad, strict=True))
    rep = bags.check_bag(bad)
    assert not rep.ok and rep.info.damage and rep.info.message_count == expect
    fixed = bags.recover_bag(bad, tmp_path / "fixed")
    assert fixed.healthy and fixed.message_count == expect
    assert bags.check_bag(tmp_path / "fixed").ok
    assert _rosbags_count(tmp_path / "fixed") == expect
    assert _mcap_count(tmp_path / "fixed" / "fixed_0.mcap") == expect


def test_zero_byte_bag_says_so(tmp_path: Path):
    from artforms_ros.playback import extract_motion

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


def test_writer_killed_between_checkpoints_leaves_an_openable_bag(tmp_path: Path):
    """A snapshot of the directory while the writer is still open is what a SIGKILL leaves:
    metadata.yaml is there and rosbags, mcap and the own reader open it without repair."""
    topics = bags.contract_topics(["joint_states", "hand_position", "/clock"])
    w = bags.BagWriter(tmp_path / "live", topics, chunk_size=2048, optional=["/clock"])
    try:
        snap = tmp_path / "snap0"
        shutil.copytree(tmp_path / "live", snap)  # right after opening: an empty, valid bag
        assert _rosbags_count(snap) == 0 and list(bags.read_raw(snap)) == []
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
    assert _rosbags_count(snap) == len(on_disk)
    assert _mcap_count(snap / "live_0.mcap") == len(on_disk)
    meta = yaml.safe_load((snap / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == len(on_disk)
    # /clock was declared optional and never written: no empty topic in the bag
    assert set(bags.bag_info(tmp_path / "live").topics) == {"joint_states", "hand_position"}


def test_sqlite3_bag_via_rosbags(tmp_path: Path):
    _rosbags_joint_states(tmp_path / "db", "sqlite3", "/arm/joint_states", 6)
    info = bags.bag_info(tmp_path / "db")
    assert info.storage == "sqlite3" and info.topics["/arm/joint_states"].count == 6
    got = list(bags.read_messages(tmp_path / "db", topics="joint_states"))
    assert [(m.timestamp_ns, list(m.message.position)) for m in got] == [(100 + i, [i, -i]) for i in range(6)]
    # the own MCAP bags read through rosbags too, with the same result
    assert [m.timestamp_ns for m in bags.read_raw(tmp_path / "db", reader="rosbags")] == [100 + i for i in range(6)]


def test_bag_cli_check_and_recover(sample: Path, tmp_path: Path, capsys):
    from artforms_ros.cli import main

    assert main(["bag", "check", str(sample)]) == 0
    assert main(["bag", "info", str(sample)]) == 0
    assert "joint_states" in capsys.readouterr().out
    bad = tmp_path / "bad"
    shutil.copytree(sample, bad)
    with open(bad / "run1_0.mcap", "ab") as fh:
        fh.write(b"\x00garbage" * 50)
    (bad / "metadata.yaml").unlink()
    assert main(["bag", "check", str(bad)]) == 1
    out = capsys.readouterr().out
    assert "no metadata.yaml" in out and "NOT OK" in out
    assert main(["bag", "recover", str(bad)]) == 0
    assert bags.check_bag(tmp_path / "bad_recovered").ok
    assert main(["bag", "recover", str(bad)]) == 2  # refuses to overwrite
    assert "exists already" in capsys.readouterr().err
    empty = tmp_path / "e.mcap"
    empty.write_bytes(b"")
    assert main(["bag", "info", str(empty)]) == 2
    assert "empty (0 bytes)" in capsys.readouterr().err


def test_fuzz_cut_and_garbage_tails_give_a_prefix_of_the_messages(sample: Path, tmp_path: Path):
    """Cut anywhere, then append zeros (a crashed file system), random bytes, or a copy of other
    bytes of the file (they look like MCAP records): every message from a CRC-checked chunk is
    the original in order, the messages of every chunk that ends before the cut come back, and
    after zeros nothing else does (a cut chunk's records are salvaged up to the cut)."""
    data = (sample / "run1_0.mcap").read_bytes()
    full = list(bags.read_raw(sample))
    ends = _message_ends(data, [m.data for m in full])
    chunk_ends = _chunk_ends(data)
    rng = np.random.default_rng(17)
    f = tmp_path / "fuzz.mcap"
    exact = complete = 0
    for trial in range(150):
        cut = int(rng.integers(9, len(data)))
        kind = trial % 3
        size = int(rng.integers(1, 5000))
        if kind == 0:
            junk = bytes(size)
        elif kind == 1:
            junk = rng.integers(0, 256, size=size, dtype=np.uint8).tobytes()
        else:
            start = int(rng.integers(8, len(data) - 10))
            junk = data[start:start + size]
        f.write_bytes(data[:cut] + junk)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                got = list(bags.read_raw(f))
                unverified = bags.bag_info(f).salvaged_unverified
            except BagError as exc:  # only a file that happens to end in the magic counts as complete
                assert f.read_bytes().endswith(data[-8:]), (trial, cut, exc)
                complete += 1
                continue
        verified = len(got) - unverified
        assert got[:verified] == full[:verified], (trial, cut)
        assert len(got) >= _guaranteed(ends, chunk_ends, cut), (trial, cut)
        assert caught and all(issubclass(w.category, bags.BagTruncatedWarning) for w in caught)
        if kind == 0:
            assert got == full[:len(got)], (trial, cut)
        exact += got == full[:len(got)]
    print(f"\n{150 - complete} damaged files read, {exact} of them with only genuine messages "
          f"({complete} ended in the magic by chance: refused as corrupt)")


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
