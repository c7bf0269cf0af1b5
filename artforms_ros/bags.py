"""rosbag2/MCAP recording and reading without a ROS installation (DESIGN §7).

A bag is a rosbag2 directory: ``metadata.yaml`` (rosbag2 format version 9: topics, types, counts,
offered QoS profiles) next to ONE ``<name>_0.mcap`` file in the ``ros2`` MCAP profile: ``ros2msg``
schemas (the full concatenated message definitions), ``cdr`` channels carrying the rosbag2 channel
metadata (``offered_qos_profiles``, ``topic_type_hash``), a ``rosbag2`` metadata record, chunk
CRCs, a data-section CRC and a summary CRC. ``ros2 bag info/play`` (Jazzy and later), Foxglove,
rosbags and ``mcap_ros2`` open it.

This module never imports rclpy: messages are built, serialized and decoded with the rosbags
typestore (ROS 2 Jazzy definitions; types a bag brings along in its schemas are registered from
the bag itself).

Reading (:func:`read_messages`, :func:`read_raw`) is one linear pass over each file that checks
every CRC the file carries (chunks, data section, summary) and raises
:class:`~artforms_ros.errors.BagError` on anything that does not add up. A file without a footer
(the recorder was SIGKILLed) is *truncated*, not corrupt: every message that made it to disk is
returned (complete chunks CRC-checked; the messages of a cut-off uncompressed chunk are salvaged
record by record, with no CRC to check), a :class:`BagTruncatedWarning` is issued, and
:func:`recover_bag` rewrites the survivors into a valid bag. Messages come in file order, which
is recording order for bags written by :class:`BagWriter` and by rosbag2.
"""

from __future__ import annotations

import copy
import logging
import os
import struct
import warnings
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, NamedTuple, Sequence

import numpy as np
import yaml

from .errors import BagError

__all__ = [
    "QOS_PROFILES", "CONTRACT_TOPICS", "BagTruncatedWarning", "BagWriter", "BagMessage", "RawMessage",
    "TopicInfo", "BagInfo", "typestore", "normalize_msgtype", "serialize", "deserialize", "msg_class",
    "time_msg", "header", "point", "joint_state", "clock", "read_messages", "read_raw", "bag_info",
    "recover_bag", "find_topic", "contract_topics",
]

_log = logging.getLogger(__name__)

_MAGIC = b"\x89MCAP0\r\n"
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_OP_DATA_END = 0x0F
_FOOTER_LEN = 1 + 8 + 8 + 8 + 4  # opcode, length, summary_start, summary_offset_start, summary_crc


class BagTruncatedWarning(UserWarning):
    """A bag file ends without its footer (the writer died); what reached the disk was returned."""


# ---------------------------------------------------------------------------------------------
# QoS: named profiles, written in rosbag2's v9 metadata form. Durations 0/0 mean "unspecified"
# (the rmw default, i.e. infinite), as rosbag2 writes them for ordinary publishers.

def _qos(history: str, depth: int, reliability: str, durability: str) -> dict[str, Any]:
    zero = {"sec": 0, "nsec": 0}
    return {"history": history, "depth": depth, "reliability": reliability, "durability": durability,
            "deadline": dict(zero), "lifespan": dict(zero), "liveliness": "automatic",
            "liveliness_lease_duration": dict(zero), "avoid_ros_namespace_conventions": False}


#: Named QoS profiles of the topic contract (what the contract's publishers offer).
QOS_PROFILES: dict[str, dict[str, Any]] = {
    # latched: a late joiner gets the last sample (the current target)
    "latched": _qos("keep_last", 1, "reliable", "transient_local"),
    # events and commands that must not be lost in normal operation
    "reliable": _qos("keep_last", 10, "reliable", "volatile"),
    # high-rate measurements: newest wins, best effort (matches reliable and best-effort publishers)
    "sensor_data": _qos("keep_last", 10, "best_effort", "volatile"),
    # /clock, as rclcpp's ClockQoS
    "clock": _qos("keep_last", 1, "best_effort", "volatile"),
}

#: The topic contract of DESIGN §3: relative name -> (message type, QoS profile name).
CONTRACT_TOPICS: dict[str, tuple[str, str]] = {
    "target": ("geometry_msgs/msg/Point", "latched"),
    "obstacle": ("geometry_msgs/msg/Point", "latched"),   # TASK offers depth = number of obstacles
    "joint_command": ("sensor_msgs/msg/JointState", "reliable"),
    "joint_states": ("sensor_msgs/msg/JointState", "sensor_data"),
    "hand_position": ("geometry_msgs/msg/Point", "sensor_data"),
    "contact": ("geometry_msgs/msg/Point", "reliable"),
    "diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", "reliable"),
    "markers": ("visualization_msgs/msg/MarkerArray", "reliable"),
    "/clock": ("rosgraph_msgs/msg/Clock", "clock"),
}


def contract_topics(names: Iterable[str] | None = None) -> dict[str, tuple[str, str]]:
    """The contract entries for ``names`` (default: all but ``/clock``); unknown names raise BagError."""
    if names is None:
        return {k: v for k, v in CONTRACT_TOPICS.items() if k != "/clock"}
    out = {}
    for name in names:
        key = name if name in CONTRACT_TOPICS else name.lstrip("/")
        if key not in CONTRACT_TOPICS:
            raise BagError(f"topic {name!r} is not in the topic contract; known: {sorted(CONTRACT_TOPICS)}")
        out[name] = CONTRACT_TOPICS[key]
    return out


# ---------------------------------------------------------------------------------------------
# Typestore and message helpers

_TYPESTORE = None


def typestore():
    """The shared rosbags typestore (ROS 2 Jazzy message definitions)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_typestore
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def _fresh_typestore():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def normalize_msgtype(msgtype: str) -> str:
    """'geometry_msgs/Point' or 'geometry_msgs/msg/Point' -> 'geometry_msgs/msg/Point'."""
    parts = msgtype.strip().split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise BagError(f"message type {msgtype!r} is not of the form pkg/msg/Name")
    return "/".join(parts)


def msg_class(msgtype: str):
    """The rosbags dataclass of ``msgtype``."""
    msgtype = normalize_msgtype(msgtype)
    try:
        return typestore().types[msgtype]
    except KeyError:
        raise BagError(f"message type {msgtype!r} is not known to the rosbags typestore") from None


def serialize(msg: Any, msgtype: str | None = None) -> bytes:
    """CDR bytes of a rosbags message object (as rclpy's serialize_message would give)."""
    msgtype = normalize_msgtype(msgtype or msg.__msgtype__)
    return bytes(typestore().serialize_cdr(msg, msgtype))


def deserialize(data: bytes | memoryview, msgtype: str) -> Any:
    """Decode CDR bytes into a rosbags message object."""
    msgtype = normalize_msgtype(msgtype)
    try:
        return typestore().deserialize_cdr(data, msgtype)
    except Exception as exc:  # rosbags raises several types for bad data
        raise BagError(f"cannot decode {len(data)} bytes as {msgtype}: {exc}") from exc


def time_msg(stamp_ns: int = 0):
    """builtin_interfaces/Time from integer nanoseconds."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return msg_class("builtin_interfaces/msg/Time")(sec=sec, nanosec=nsec)


def header(stamp_ns: int = 0, frame_id: str = ""):
    return msg_class("std_msgs/msg/Header")(stamp=time_msg(stamp_ns), frame_id=frame_id)


def point(x: float = 0.0, y: float = 0.0, z: float = 0.0):
    """geometry_msgs/Point."""
    return msg_class("geometry_msgs/msg/Point")(x=float(x), y=float(y), z=float(z))


def joint_state(names: Sequence[str] = (), position: Sequence[float] = (), velocity: Sequence[float] = (),
                effort: Sequence[float] = (), stamp_ns: int = 0, frame_id: str = ""):
    """sensor_msgs/JointState (arrays as float64; empty velocity/effort allowed as in ROS)."""
    return msg_class("sensor_msgs/msg/JointState")(
        header=header(stamp_ns, frame_id), name=[str(n) for n in names],
        position=np.ascontiguousarray(position, dtype=np.float64).reshape(-1),
        velocity=np.ascontiguousarray(velocity, dtype=np.float64).reshape(-1),
        effort=np.ascontiguousarray(effort, dtype=np.float64).reshape(-1))


def clock(stamp_ns: int):
    """rosgraph_msgs/Clock."""
    return msg_class("rosgraph_msgs/msg/Clock")(clock=time_msg(stamp_ns))


# ---------------------------------------------------------------------------------------------
# Writing

@dataclass
class TopicInfo:
    """One topic of a bag: name, type, offered QoS (rosbag2 v9 dicts), definition, type hash, count."""

    name: str
    msgtype: str
    qos: list[dict[str, Any]] = field(default_factory=list)
    msgdef: str = ""
    encoding: str = "ros2msg"
    type_hash: str = ""
    count: int = 0


def _resolve_qos(spec: Any) -> list[dict[str, Any]]:
    if spec is None:
        return []
    if isinstance(spec, str):
        try:
            return [copy.deepcopy(QOS_PROFILES[spec])]
        except KeyError:
            raise BagError(f"unknown QoS profile name {spec!r}; known: {sorted(QOS_PROFILES)}") from None
    if isinstance(spec, Mapping):
        return [copy.deepcopy(dict(spec))]
    return [copy.deepcopy(dict(x)) for x in spec]


class BagWriter:
    """Write a rosbag2 directory holding one CRC-protected MCAP file.

    ``topics`` maps topic name -> ``(msgtype, qos)`` where ``qos`` is a :data:`QOS_PROFILES` name,
    a rosbag2 QoS dict, a list of them or None; a :class:`TopicInfo` is accepted too (keeps a
    given definition and type hash, as :func:`recover_bag` needs). The directory must not exist
    (or be empty). Use as a context manager or call :meth:`close` in ``finally``: close always
    finishes the MCAP file and writes metadata.yaml, even after an error.

    ``chunk_size`` bounds the bytes held in memory before a chunk goes to disk; :meth:`flush`
    forces the pending chunk out (the recorder calls it periodically, so a SIGKILL loses at
    most one flush period). Chunks are not compressed (rosbag2's MCAP default), which also
    lets a cut-off chunk be salvaged. Not thread-safe: write from one thread (the recorder's
    single-threaded executor does).
    """

    def __init__(self, path: str | os.PathLike, topics: Mapping[str, Any], *, chunk_size: int = 256 * 1024,
                 custom_data: Mapping[str, str] | None = None):
        from mcap.writer import CompressionType, Writer

        self.path = Path(path)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagError(f"bag directory {self.path} exists already and is not empty; choose a new path")
        if not topics:
            raise BagError("a bag needs at least one topic")
        self.topics: dict[str, TopicInfo] = {}
        for name, spec in topics.items():
            self.topics[name] = self._topic_info(name, spec)
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.path.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"
        self._file = open(self.mcap_path, "xb")
        self._closed = False
        self._start = None
        self._end = None
        self._seq: dict[str, int] = {}
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.NONE,
                              enable_crcs=True, enable_data_crcs=True)
        self._writer.start(profile="ros2", library="artforms_ros bags.py (mcap python)")
        self._file.flush()  # the file is recognisably MCAP from the start
        schema_ids: dict[str, int] = {}
        self._channel: dict[str, int] = {}
        for info in self.topics.values():
            if info.msgtype not in schema_ids:
                schema_ids[info.msgtype] = self._writer.register_schema(
                    name=info.msgtype, encoding=info.encoding, data=info.msgdef.encode("utf-8"))
            meta = {"offered_qos_profiles": _dump_qos_str(info.qos)}
            if info.type_hash:
                meta["topic_type_hash"] = info.type_hash
            self._channel[info.name] = self._writer.register_channel(
                topic=info.name, message_encoding="cdr", schema_id=schema_ids[info.msgtype], metadata=meta)
            self._seq[info.name] = 0

    @staticmethod
    def _topic_info(name: str, spec: Any) -> TopicInfo:
        if isinstance(spec, TopicInfo):
            info = TopicInfo(name, normalize_msgtype(spec.msgtype), copy.deepcopy(list(spec.qos)), spec.msgdef,
                             spec.encoding, spec.type_hash)
        else:
            if isinstance(spec, str):
                msgtype, qos = spec, None
            else:
                msgtype, qos = spec
            info = TopicInfo(name, normalize_msgtype(msgtype), _resolve_qos(qos))
        if not info.msgdef:
            store = typestore()
            if info.msgtype not in store.fielddefs:
                raise BagError(f"topic {name!r}: message type {info.msgtype!r} is unknown to the typestore "
                               "and no definition was given")
            info.msgdef, _ = store.generate_msgdef(info.msgtype, ros_version=2)
            info.encoding = "ros2msg"
            info.type_hash = store.hash_rihs01(info.msgtype)
        return info

    # -- writing
    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview,
              publish_time_ns: int | None = None) -> None:
        """Append one already CDR-serialized message; ``timestamp_ns`` is the log (receive) time."""
        if self._closed:
            raise BagError(f"bag {self.path} is closed; cannot write to {topic!r}")
        try:
            cid = self._channel[topic]
        except KeyError:
            raise BagError(f"topic {topic!r} was not declared for bag {self.path}; declared: "
                           f"{sorted(self._channel)}") from None
        ts = int(timestamp_ns)
        if ts < 0:
            raise BagError(f"timestamp must be >= 0 ns, got {ts}")
        self._seq[topic] += 1
        self._writer.add_message(channel_id=cid, log_time=ts, data=bytes(data),
                                 publish_time=ts if publish_time_ns is None else int(publish_time_ns),
                                 sequence=self._seq[topic] & 0xFFFFFFFF)
        self.topics[topic].count += 1
        self._start = ts if self._start is None else min(self._start, ts)
        self._end = ts if self._end is None else max(self._end, ts)

    def write_msg(self, topic: str, timestamp_ns: int, msg: Any) -> None:
        """Serialize a rosbags message object with the topic's type and append it."""
        if topic not in self.topics:
            raise BagError(f"topic {topic!r} was not declared for bag {self.path}; declared: {sorted(self.topics)}")
        self.write(topic, timestamp_ns, serialize(msg, self.topics[topic].msgtype))

    def flush(self, fsync: bool = False) -> None:
        """Write the pending chunk to the file (and optionally fsync)."""
        if self._closed:
            return
        self._writer.flush()
        if fsync:
            os.fsync(self._file.fileno())

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def close(self) -> None:
        """Finish the MCAP file (summary, CRCs, footer) and write metadata.yaml. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            meta = self._metadata()
            self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(
                meta["rosbag2_bagfile_information"], sort_keys=False)})
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
        finally:
            self._file.close()
        tmp = self.path / "metadata.yaml.tmp"
        with open(tmp, "w", encoding="utf-8") as fh:
            yaml.safe_dump(meta, fh, sort_keys=False)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path / "metadata.yaml")

    def _metadata(self) -> dict[str, Any]:
        start = self._start or 0
        duration = 0 if self._start is None else self._end - self._start
        count = self.message_count
        return {"rosbag2_bagfile_information": {
            "version": 9,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.msgtype, "serialization_format": "cdr",
                                    "offered_qos_profiles": t.qos, "type_description_hash": t.type_hash},
                 "message_count": t.count}
                for t in self.topics.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.mcap_path.name],
            "files": [{"path": self.mcap_path.name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": self.custom_data or None,
            "ros_distro": "artforms_ros",
        }}

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False

    def __del__(self):  # last resort; close() in finally is the contract
        try:
            if not self._closed:
                self.close()
        except Exception:
            pass


def _dump_qos_str(qos: list[dict[str, Any]]) -> str:
    return yaml.safe_dump(qos, sort_keys=False).strip() if qos else ""


# ---------------------------------------------------------------------------------------------
# Reading

class RawMessage(NamedTuple):
    topic: str
    msgtype: str
    timestamp_ns: int
    data: bytes


class BagMessage(NamedTuple):
    topic: str
    timestamp_ns: int
    message: Any


@dataclass
class BagInfo:
    """What a linear pass found in a bag."""

    files: list[Path]
    topics: dict[str, TopicInfo]
    truncated: bool
    message_count: int
    start_ns: int | None
    end_ns: int | None


def _bag_files(path: str | os.PathLike) -> list[Path]:
    p = Path(path)
    if not p.exists():
        raise BagError(f"bag {p} does not exist")
    if p.is_file():
        return [p]
    meta = p / "metadata.yaml"
    files: list[Path] = []
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            storage = info.get("storage_identifier", "mcap")
            rel = info.get("relative_file_paths") or []
        except Exception as exc:
            raise BagError(f"{meta} is not a rosbag2 metadata file: {exc}") from exc
        if storage != "mcap":
            raise BagError(f"bag {p} uses storage {storage!r}; only MCAP bags are supported "
                           "(convert with `ros2 bag convert` or rosbags-convert)")
        if info.get("compression_mode"):
            raise BagError(f"bag {p} uses rosbag2 {info.get('compression_mode')} compression "
                           f"({info.get('compression_format')}); decompress it first")
        files = [p / r for r in rel if (p / r).is_file()]
        missing = [r for r in rel if not (p / r).is_file()]
        if missing:
            raise BagError(f"bag {p}: files listed in metadata.yaml are missing: {missing}")
    if not files:
        files = sorted(p.glob("*.mcap"))
    if not files:
        raise BagError(f"{p} holds no .mcap file (and no usable metadata.yaml): not an MCAP bag")
    return files


class _Scanner:
    """One linear pass over an MCAP file, checking every CRC the file carries."""

    def __init__(self, path: Path):
        self.path = path
        self.schemas: dict[int, tuple[str, str, bytes]] = {}   # id -> (name, encoding, data)
        self.channels: dict[int, tuple[str, int, str, dict]] = {}  # id -> (topic, schema_id, encoding, meta)
        self.truncated = False
        self.salvaged_unverified = 0

    def _err(self, what: str) -> BagError:
        return BagError(f"{self.path}: corrupt MCAP data: {what}")

    def records(self) -> Iterator[tuple[int, int, int, bytes]]:
        """Yield (channel_id, log_time, publish_time, data) for each message in file order."""
        try:
            size = self.path.stat().st_size
            fh = open(self.path, "rb")
        except OSError as exc:
            raise BagError(f"cannot open bag file {self.path}: {exc}") from exc
        with fh:
            head = fh.read(8)
            if head != _MAGIC and len(head) < 8 and _MAGIC.startswith(head):
                self.truncated = True  # the writer died before (or while) writing the magic
                return
            if head != _MAGIC:
                raise BagError(f"{self.path} is not an MCAP file (bad magic {head[:8]!r})")
            # The closing magic is the last thing a writer puts down: a file that ends with it was
            # written completely, so any inconsistency in it is corruption, not truncation.
            complete = False
            if size >= 16:
                fh.seek(size - 8)
                complete = fh.read(8) == _MAGIC
                fh.seek(8)
            crc = zlib.crc32(_MAGIC)
            summary_crc = None  # running CRC of the summary section once DataEnd has been seen
            pos = 8
            while True:
                hdr = fh.read(9)
                if len(hdr) < 9:
                    if complete:
                        raise self._err(f"unexpected end of records at byte {pos}")
                    self.truncated = True
                    return
                opcode, length = struct.unpack("<BQ", hdr)
                if length > size - pos - 9:
                    if complete:
                        raise self._err(f"record (opcode {opcode:#x}) at byte {pos} claims {length} bytes, "
                                        f"beyond the end of the file")
                    self.truncated = True
                    if opcode == _OP_CHUNK:
                        yield from self._salvage_chunk(fh.read())
                    return
                body = fh.read(length)
                if opcode == _OP_DATA_END:
                    if length < 4:
                        raise self._err("short DataEnd record")
                    (expected,) = struct.unpack_from("<I", body)
                    if expected and expected != crc:
                        raise self._err(f"data section CRC mismatch (stored {expected:#010x}, "
                                        f"computed {crc:#010x})")
                    summary_crc = 0
                    pos += 9 + length
                    continue
                if opcode == _OP_FOOTER:
                    if length != 20:
                        raise self._err("bad footer length")
                    _, _, stored = struct.unpack_from("<QQI", body)
                    if summary_crc is None:
                        raise self._err("footer without a DataEnd record before it")
                    summary_crc = zlib.crc32(hdr + body[:16], summary_crc)
                    if stored and stored != summary_crc:
                        raise self._err(f"summary CRC mismatch (stored {stored:#010x}, "
                                        f"computed {summary_crc:#010x})")
                    rest = fh.read()
                    if rest != _MAGIC:
                        if complete or not _MAGIC.startswith(rest):
                            raise self._err("trailing bytes or bad magic after the footer")
                        self.truncated = True  # cut inside the closing magic: everything is there
                    return
                if summary_crc is None:
                    crc = zlib.crc32(body, zlib.crc32(hdr, crc))
                else:
                    summary_crc = zlib.crc32(body, zlib.crc32(hdr, summary_crc))
                try:
                    if opcode == _OP_CHUNK:
                        yield from self._chunk(body)
                    else:
                        msg = self._record(opcode, body)
                        if msg is not None:
                            yield msg
                except BagError:
                    raise
                except Exception as exc:
                    raise self._err(f"cannot parse record (opcode {opcode:#x}) at byte {pos}: {exc}") from exc
                pos += 9 + length

    # -- record parsing (MCAP spec, little endian)
    def _record(self, opcode: int, body: bytes):
        if opcode == _OP_SCHEMA:
            sid, = struct.unpack_from("<H", body, 0)
            name, off = _str(body, 2)
            enc, off = _str(body, off)
            (n,) = struct.unpack_from("<I", body, off)
            data = body[off + 4: off + 4 + n]
            if len(data) != n:
                raise ValueError("schema data cut short")
            if sid:
                self.schemas[sid] = (name, enc, data)
        elif opcode == _OP_CHANNEL:
            cid, sid = struct.unpack_from("<HH", body, 0)
            topic, off = _str(body, 4)
            enc, off = _str(body, off)
            (mlen,) = struct.unpack_from("<I", body, off)
            off += 4
            end = off + mlen
            meta = {}
            while off < end:
                k, off = _str(body, off)
                v, off = _str(body, off)
                meta[k] = v
            if off != end:
                raise ValueError("channel metadata overruns its length")
            self.channels[cid] = (topic, sid, enc, meta)
        elif opcode == _OP_MESSAGE:
            cid, _seq, log_time, pub_time = struct.unpack_from("<HIQQ", body, 0)
            return cid, log_time, pub_time, body[22:]
        return None

    def _chunk(self, body: bytes):
        _start, _end, usize, ucrc = struct.unpack_from("<QQQI", body, 0)
        comp, off = _str(body, 28)
        (clen,) = struct.unpack_from("<Q", body, off)
        data = body[off + 8: off + 8 + clen]
        if len(data) != clen:
            raise self._err("chunk data cut short")
        if comp == "zstd":
            import zstandard
            data = zstandard.ZstdDecompressor().decompress(data, max_output_size=usize)
        elif comp == "lz4":
            import lz4.frame
            data = lz4.frame.decompress(data)
        elif comp:
            raise BagError(f"{self.path}: unsupported chunk compression {comp!r}")
        if len(data) != usize:
            raise self._err(f"chunk size mismatch ({len(data)} != {usize})")
        if ucrc and zlib.crc32(data) != ucrc:
            raise self._err("chunk CRC mismatch")
        yield from self._inner(data, partial=False)

    def _inner(self, data: bytes, partial: bool):
        off = 0
        while off < len(data):
            if off + 9 > len(data):
                if partial:
                    return
                raise self._err("chunk record header cut short")
            opcode, length = struct.unpack_from("<BQ", data, off)
            if off + 9 + length > len(data):
                if partial:
                    return
                raise self._err("chunk record overruns the chunk")
            msg = self._record(opcode, data[off + 9: off + 9 + length])
            off += 9 + length
            if msg is not None:
                if partial:
                    self.salvaged_unverified += 1
                yield msg

    def _salvage_chunk(self, rest: bytes):
        """Messages of a chunk cut off by truncation (uncompressed chunks only; no CRC to check)."""
        try:
            _s, _e, _usize, _ucrc = struct.unpack_from("<QQQI", rest, 0)
            comp, off = _str(rest, 28)
        except (struct.error, ValueError):
            return
        if comp:
            _log.warning("%s: the cut-off last chunk is %s-compressed; its messages are lost", self.path, comp)
            return
        data = rest[off + 8:]
        yield from self._inner(data, partial=True)


def _str(buf: bytes, off: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, off)
    raw = buf[off + 4: off + 4 + n]
    if len(raw) != n:
        raise ValueError("string cut short")
    return raw.decode("utf-8"), off + 4 + n


def find_topic(available: Iterable[str], name: str) -> str | None:
    """Match a topic name against a bag's topics: exact; else a relative name matches the one
    topic that is ``/name`` or ends in ``/name`` (several candidates -> BagError, name it fully)."""
    available = list(available)
    if name in available:
        return name
    if name.startswith("/"):
        return None
    cands = [t for t in available if t == "/" + name or t.endswith("/" + name)]
    if len(cands) > 1:
        if "/" + name in cands:
            return "/" + name
        raise BagError(f"topic {name!r} is ambiguous in this bag: {sorted(cands)}; give the full name")
    return cands[0] if cands else None


def _iter_files(path, want: set[str] | None) -> Iterator[tuple[Path, _Scanner, int, int, bytes]]:
    """(file, scanner, channel id, log time, data) of the wanted topics' messages, file by file."""
    files = _bag_files(path)
    for f in files:
        sc = _Scanner(f)
        selected: dict[int, bool] = {}
        for cid, log_time, _pub, data in sc.records():
            sel = selected.get(cid)
            if sel is None:
                if cid not in sc.channels:
                    raise BagError(f"{f}: message on channel {cid} that was never declared (corrupt file)")
                topic = sc.channels[cid][0]
                sel = True if want is None else topic in want
                selected[cid] = sel
            if sel:
                yield f, sc, cid, log_time, data
        if sc.truncated:
            msg = (f"{f} is truncated (no footer: the writer was killed?); returned every message that "
                   f"reached the disk ({sc.salvaged_unverified} of them from a cut-off chunk, without CRC). "
                   "Use artforms_ros.bags.recover_bag() to rewrite it into a valid bag.")
            warnings.warn(msg, BagTruncatedWarning, stacklevel=4)


def _resolve_wanted(path, topics: Iterable[str] | None) -> set[str] | None:
    if topics is None:
        return None
    if isinstance(topics, str):
        topics = [topics]
    topics = list(topics)
    # topic names are matched against the declared topics (first, quick scan of channels);
    # relative names match their namespaced form.
    available = _declared_topics(path)
    out = set()
    for t in topics:
        m = find_topic(available, t)
        out.add(m if m is not None else t)
    return out


def _declared_topics(path) -> list[str]:
    p = Path(path)
    meta = p / "metadata.yaml" if p.is_dir() else None
    if meta is not None and meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            return [t["topic_metadata"]["name"] for t in info.get("topics_with_message_count") or []]
        except Exception:
            pass
    names = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagTruncatedWarning)
        for f in _bag_files(path):
            sc = _Scanner(f)
            for _ in sc.records():
                pass
            names += [c[0] for c in sc.channels.values()]
    return names


def read_raw(path: str | os.PathLike, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
    """Iterate RawMessage(topic, msgtype, timestamp_ns, cdr_bytes) from a bag dir or .mcap file."""
    want = _resolve_wanted(path, topics)
    for f, sc, cid, log_time, data in _iter_files(path, want):
        topic, sid, _enc, _meta = sc.channels[cid]
        msgtype = sc.schemas[sid][0] if sid in sc.schemas else ""
        yield RawMessage(topic, msgtype, log_time, data)


def read_messages(path: str | os.PathLike, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """Iterate BagMessage(topic, timestamp_ns, message) with rosbags message objects.

    ``path`` is a rosbag2 directory or a bare .mcap file; ``topics`` filters by name (a relative
    name such as 'joint_states' matches '/joint_states' or '/ns/joint_states'). The timestamp is
    the log (receive) time. CRCs are validated; a missing path, a non-bag file or corrupt data
    raises BagError; a truncated file yields what survived and warns (BagTruncatedWarning).
    """
    want = _resolve_wanted(path, topics)
    store = _fresh_typestore()
    known: dict[tuple[Path, int], str] = {}
    for f, sc, cid, log_time, data in _iter_files(path, want):
        key = (f, cid)
        msgtype = known.get(key)
        if msgtype is None:
            msgtype = _channel_type(store, sc, cid)
            known[key] = msgtype
        try:
            msg = store.deserialize_cdr(data, msgtype)
        except Exception as exc:
            raise BagError(f"{f}: cannot decode a {msgtype} message on {sc.channels[cid][0]} "
                           f"at t={log_time} ns: {exc}") from exc
        yield BagMessage(sc.channels[cid][0], log_time, msg)


def _channel_type(store, sc: _Scanner, cid: int) -> str:
    topic, sid, enc, _meta = sc.channels[cid]
    if enc != "cdr":
        raise BagError(f"{sc.path}: topic {topic} has message encoding {enc!r}; only cdr (ROS 2) is supported")
    if sid not in sc.schemas:
        raise BagError(f"{sc.path}: topic {topic} has no schema (schema id {sid}); cannot tell its type")
    name, sencoding, data = sc.schemas[sid]
    if name not in store.fielddefs:
        from rosbags.typesys import get_types_from_idl, get_types_from_msg
        text = data.decode("utf-8")
        try:
            if sencoding == "ros2msg":
                store.register(get_types_from_msg(text, name))
            elif sencoding == "ros2idl":
                sep = "=" * 80 + "\n"
                typs = {}
                for part in (text.split(sep)[1:] if text.startswith(sep + "IDL: ") else [text]):
                    typs.update(get_types_from_idl(part.split("\n", 1)[1] if part.startswith("IDL: ") else part))
                store.register(typs)
            else:
                raise BagError(f"unsupported schema encoding {sencoding!r}")
        except BagError:
            raise
        except Exception as exc:
            raise BagError(f"{sc.path}: cannot use the embedded definition of {name}: {exc}") from exc
    return name


def bag_info(path: str | os.PathLike) -> BagInfo:
    """Topics (with types, QoS, definitions, counts), truncation and time range from one pass."""
    files = _bag_files(path)
    topics: dict[str, TopicInfo] = {}
    truncated = False
    count = 0
    start = end = None
    for f in files:
        sc = _Scanner(f)
        per: dict[int, int] = {}
        for cid, log_time, _pub, _data in sc.records():
            per[cid] = per.get(cid, 0) + 1
            count += 1
            start = log_time if start is None else min(start, log_time)
            end = log_time if end is None else max(end, log_time)
        truncated |= sc.truncated
        for cid, (topic, sid, _enc, meta) in sc.channels.items():
            if topic not in topics:
                name, sencoding, data = sc.schemas.get(sid, ("", "", b""))
                try:
                    qos = yaml.safe_load(meta.get("offered_qos_profiles", "")) or []
                    if not isinstance(qos, list):
                        qos = []
                except yaml.YAMLError:
                    qos = []
                topics[topic] = TopicInfo(topic, name, qos, data.decode("utf-8"), sencoding or "ros2msg",
                                          meta.get("topic_type_hash", ""))
            topics[topic].count += per.get(cid, 0)
    return BagInfo(files, topics, truncated, count, start, end)


def recover_bag(src: str | os.PathLike, dst: str | os.PathLike) -> BagInfo:
    """Rewrite every readable message of ``src`` (typically a truncated bag) into a new, valid bag
    at ``dst`` keeping topics, types, embedded definitions and offered QoS. Returns the new bag's info.
    Raises BagError if ``src`` is corrupt (CRC failure) rather than just truncated."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagTruncatedWarning)
        info = bag_info(src)
        topics = {name: TopicInfo(name, t.msgtype, t.qos, t.msgdef, t.encoding, t.type_hash)
                  for name, t in info.topics.items() if t.msgtype}
        writer = BagWriter(dst, topics, custom_data={"recovered_from": str(Path(src).resolve())})
        try:
            for m in read_raw(src):
                if m.topic in topics:
                    writer.write(m.topic, m.timestamp_ns, m.data)
        finally:
            writer.close()
    return bag_info(dst)
