"""The sample bag and the damaged-file helpers the bags tests share (fixture ``sample`` in conftest.py)."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from artforms_ros import bags


N = 120


def write_sample(path: Path, chunk_size: int = 4096) -> Path:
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


def expected_js(i: int):
    return [0.1 * i, 2.0, -1.5 - i]


def rosbags_joint_states(path: Path, storage: str, topic: str, n: int) -> Path:
    """A bag from rosbags' own writer (no CRCs): n JointStates with positions [i, -i] at t = 100 + i."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9 if storage == "mcap" else 8, storage_plugin=plugin) as w:
        c = w.add_connection(topic, "sensor_msgs/msg/JointState", typestore=bags.typestore())
        for i in range(n):
            w.write(c, 100 + i, bags.serialize(bags.joint_state(["a", "b"], [i, -i])))
    return path


def message_ends(data: bytes, payloads: list[bytes]) -> list[int]:
    """Byte offset just past each message's payload (uncompressed chunks hold payloads verbatim)."""
    ends, pos = [], 0
    for p in payloads:
        i = data.find(p, pos)
        assert i >= 0
        ends.append(i + len(p))
        pos = i + len(p)
    return ends


def rosbags_count(path: Path) -> int:
    from rosbags.rosbag2 import Reader
    with Reader(path) as r:
        return sum(1 for _ in r.messages())


def mcap_count(f: Path) -> int:
    from mcap.reader import make_reader
    with open(f, "rb") as fh:
        return sum(1 for _ in make_reader(fh, validate_crcs=True).iter_messages())


def chunk_ends(data: bytes) -> list[int]:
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


def guaranteed(ends: list[int], chunks: list[int], cut: int) -> int:
    """Messages whose whole chunk lies before ``cut``: these come back whatever follows the cut."""
    done = max([c for c in chunks if c <= cut], default=0)
    return sum(1 for e in ends if e <= done)
