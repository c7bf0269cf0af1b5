"""BagWriter: a rosbag2 directory holding one CRC-protected MCAP file, readable at any moment.

The layout is what ``ros2 bag record -s mcap`` writes: ``metadata.yaml`` (rosbag2 version 9:
topics, types, counts, offered QoS) next to ONE ``<name>_0.mcap`` in the ``ros2`` MCAP profile
(``ros2msg`` schemas with the full message definitions, ``cdr`` channels carrying
``offered_qos_profiles`` and ``topic_type_hash``, a ``rosbag2`` metadata record, chunk CRCs, a
data-section CRC and a summary CRC). ``ros2 bag`` (Jazzy+), Foxglove, rosbags and mcap open it.

Checkpoints: whenever a chunk has gone to disk (chunk full, :meth:`BagWriter.flush`),
``metadata.yaml`` is rewritten atomically and then a closing tail (DataEnd + Footer without
summary + magic, 50 bytes) is appended, so the metadata lists every topic the readable file
holds; the next chunk overwrites the tail. So a writer
killed with SIGKILL leaves a directory that rosbags and mcap open as it is, with every message
up to the last checkpoint; only a kill during the few microseconds of a chunk write leaves a
file without a tail, which the reader still salvages and ``artforms bag recover`` repairs.
``close()`` writes the full summary (indexes, statistics) and the final metadata.
"""

from __future__ import annotations

import copy
import math
import os
import struct
import time
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

from artforms_ros.core.contract import ContractError, QosSpec, qos_spec
from artforms_ros.bags.errors import BagExistsError, BagFormatError, BagWriteError
from artforms_ros.bags.messages import normalize_msgtype, serialize, typestore
from artforms_ros.bags.records import TopicInfo

__all__ = ["BagWriter", "resolve_qos", "MCAP_MAGIC", "CHECKPOINT_TAIL"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
#: DataEnd (CRC 0 = not given) + Footer (no summary, CRC 0) + magic: a valid end of an MCAP file.
CHECKPOINT_TAIL = struct.pack("<BQI", 0x0F, 4, 0) + struct.pack("<BQQQI", 0x02, 20, 0, 0, 0) + MCAP_MAGIC


def resolve_qos(spec: Any) -> list[dict[str, Any]]:
    """Offered QoS in rosbag2 form from a contract profile name, a QosSpec, a rosbag2 dict, a
    list of them, or None (no profile recorded)."""
    if spec is None:
        return []
    if isinstance(spec, str):
        try:
            return [qos_spec(spec).rosbag2()]
        except ContractError as exc:
            raise BagFormatError(str(exc)) from None
    if isinstance(spec, QosSpec):
        return [spec.rosbag2()]
    if isinstance(spec, Mapping):
        return [copy.deepcopy(dict(spec))]
    return [copy.deepcopy(dict(x)) for x in spec]


class _CheckpointFile:
    """The file under the mcap Writer: keeps a closing tail after the last complete record
    between writes (see the module docstring). The Writer only needs write/tell/flush."""

    def __init__(self, fh):
        self.fh = fh
        self._tail_at: int | None = None
        self.dirty = False

    def write(self, data) -> int:
        if self._tail_at is not None:
            self.fh.seek(self._tail_at)
            self.fh.truncate()
            self._tail_at = None
        self.dirty = True
        return self.fh.write(data)

    def tell(self) -> int:
        return self._tail_at if self._tail_at is not None else self.fh.tell()

    def flush(self) -> None:
        self.fh.flush()

    def put_tail(self) -> None:
        if self._tail_at is None:
            self._tail_at = self.fh.tell()
            self.fh.write(CHECKPOINT_TAIL)
        self.dirty = False
        self.fh.flush()

    def drop_tail(self) -> None:
        """Remove the tail before the writer's own finish() writes the real end."""
        if self._tail_at is not None:
            self.fh.seek(self._tail_at)
            self.fh.truncate()
            self._tail_at = None


class BagWriter:
    """Write a rosbag2 directory holding one CRC-protected MCAP file.

    ``topics`` maps topic name -> ``(msgtype, qos)`` where ``qos`` is a contract QoS profile
    name (``artforms_ros.core.contract.QOS_PROFILES``), a rosbag2 QoS dict, a list of them or None; a
    :class:`TopicInfo` is accepted too (keeps a given definition and type hash, as recovery
    needs). ``optional`` names topics whose channel is only created with their first message
    (a bag without simulated time gets no empty ``/clock``). ``late_channels``: every other
    topic's channel, too, is created with its first message (or at :meth:`close`, so the bag
    still lists it), and until then :meth:`set_offered_qos` may replace its offered QoS -- a
    recorder learns what a publisher really offers only once it has discovered it, as rosbag2
    does; the channel record of an MCAP file cannot change once written. The directory must
    not exist (or be empty). Use as a context manager or call :meth:`close` in ``finally``.

    ``chunk_size`` bounds the bytes held in memory before a chunk goes to disk; :meth:`flush`
    forces the pending chunk out (the recorder calls it periodically, so a SIGKILL loses at
    most one flush period). Chunks are not compressed (rosbag2's MCAP default), which also
    lets a cut-off chunk be salvaged. Not thread-safe: write from one thread.

    ``metadata_period_s``: at a checkpoint metadata.yaml is rewritten only when a topic got its
    channel since the last rewrite or this long has passed (0: at every checkpoint). The topics are
    then always listed before their messages become readable; only the counts in a killed bag's
    metadata may be up to this old. A rewrite costs ~40 times a chunk and its tail (5 ms against
    0.14 ms, measured), so a recorder that checkpoints often sets it.
    """

    def __init__(self, path: str | os.PathLike, topics: Mapping[str, Any], *, chunk_size: int = 256 * 1024,
                 custom_data: Mapping[str, str] | None = None, optional: Iterable[str] = (),
                 late_channels: bool = False, metadata_period_s: float = 0.0):
        from mcap.writer import CompressionType, Writer

        self.path = Path(path)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagExistsError(f"bag directory {self.path} exists already and is not empty; choose a new path")
        if not topics:
            raise BagWriteError("a bag needs at least one topic")
        self.topics: dict[str, TopicInfo] = {name: self._topic_info(name, spec) for name, spec in topics.items()}
        self._optional = set(optional) & set(self.topics)
        self._late = set(self.topics) - self._optional if late_channels else set()
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.path.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"
        self._fh = open(self.mcap_path, "xb")
        self._file = _CheckpointFile(self._fh)
        self._closed = False
        self._start: int | None = None
        self._end: int | None = None
        self._seq: dict[str, int] = {}
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.NONE,
                              enable_crcs=True, enable_data_crcs=True)
        self._writer.start(profile="ros2", library="artforms_ros.bags (mcap python)")
        self._schema_ids: dict[str, int] = {}
        self._channel: dict[str, int] = {}
        self.metadata_period_s = float(metadata_period_s)
        self._metadata_at = -math.inf        # monotonic time of the last metadata.yaml rewrite
        self._metadata_channels = -1         # channels listed by it
        for info in self.topics.values():
            if info.name not in self._optional and info.name not in self._late:
                self._register(info)
        self._checkpoint()  # recognisably a bag from the start, for every reader

    @staticmethod
    def _topic_info(name: str, spec: Any) -> TopicInfo:
        if isinstance(spec, TopicInfo):
            info = TopicInfo(name, normalize_msgtype(spec.msgtype), copy.deepcopy(list(spec.qos)), spec.msgdef,
                             spec.encoding, spec.type_hash)
        else:
            msgtype, qos = (spec, None) if isinstance(spec, str) else spec
            info = TopicInfo(name, normalize_msgtype(msgtype), resolve_qos(qos))
        if not info.msgdef:
            store = typestore()
            if info.msgtype not in store.fielddefs:
                raise BagFormatError(f"topic {name!r}: message type {info.msgtype!r} is unknown to the typestore "
                                     "and no definition was given")
            info.msgdef, _ = store.generate_msgdef(info.msgtype, ros_version=2)
            info.encoding = "ros2msg"
            info.type_hash = store.hash_rihs01(info.msgtype)
        return info

    def _register(self, info: TopicInfo) -> int:
        if info.msgtype not in self._schema_ids:
            self._schema_ids[info.msgtype] = self._writer.register_schema(
                name=info.msgtype, encoding=info.encoding, data=info.msgdef.encode("utf-8"))
        meta = {"offered_qos_profiles": yaml.safe_dump(info.qos, sort_keys=False).strip() if info.qos else ""}
        if info.type_hash:
            meta["topic_type_hash"] = info.type_hash
        cid = self._writer.register_channel(topic=info.name, message_encoding="cdr",
                                            schema_id=self._schema_ids[info.msgtype], metadata=meta)
        self._channel[info.name] = cid
        self._seq[info.name] = 0
        return cid

    def set_offered_qos(self, topic: str, profiles: Any) -> bool:
        """Replace the offered QoS of ``topic`` (rosbag2 dicts, see :func:`resolve_qos`) while its
        channel is not written yet; False when it is (the QoS stays what the channel says)."""
        if topic not in self.topics:
            raise BagWriteError(f"topic {topic!r} was not declared for bag {self.path}; declared: "
                                f"{sorted(self.topics)}")
        if topic in self._channel:
            return False
        self.topics[topic].qos = resolve_qos(profiles)
        return True

    def has_channel(self, topic: str) -> bool:
        """True once ``topic``'s channel (with its offered QoS) is in the file."""
        return topic in self._channel

    # -- writing
    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview,
              publish_time_ns: int | None = None) -> None:
        """Append one already CDR-serialized message; ``timestamp_ns`` is the log (receive) time."""
        if self._closed:
            raise BagWriteError(f"bag {self.path} is closed; cannot write to {topic!r}")
        cid = self._channel.get(topic)
        if cid is None:
            if topic not in self._optional and topic not in self._late:
                raise BagWriteError(f"topic {topic!r} was not declared for bag {self.path}; declared: "
                                    f"{sorted(self.topics)}")
            cid = self._register(self.topics[topic])   # an optional or late channel: its first message
        ts = int(timestamp_ns)
        if ts < 0:
            raise BagWriteError(f"timestamp must be >= 0 ns, got {ts}")
        self._seq[topic] += 1
        self.topics[topic].count += 1
        self._start = ts if self._start is None else min(self._start, ts)
        self._end = ts if self._end is None else max(self._end, ts)
        self._writer.add_message(channel_id=cid, log_time=ts, data=bytes(data),
                                 publish_time=ts if publish_time_ns is None else int(publish_time_ns),
                                 sequence=self._seq[topic] & 0xFFFFFFFF)
        if self._file.dirty:  # a chunk went to disk: the file ends at a record boundary now
            self._checkpoint()

    def write_msg(self, topic: str, timestamp_ns: int, msg: Any) -> None:
        """Serialize a rosbags message object with the topic's type and append it."""
        if topic not in self.topics:
            raise BagWriteError(f"topic {topic!r} was not declared for bag {self.path}; declared: "
                                f"{sorted(self.topics)}")
        self.write(topic, timestamp_ns, serialize(msg, self.topics[topic].msgtype))

    def flush(self, fsync: bool = False) -> None:
        """Write the pending chunk, a closing tail and metadata.yaml (optionally fsync)."""
        if self._closed:
            return
        self._writer.flush()
        self._checkpoint()
        if fsync:
            os.fsync(self._fh.fileno())

    def _checkpoint(self) -> None:
        # metadata.yaml first: once the tail is on disk the new messages are readable, and their
        # topics must be listed by then (a kill between the two left rosbag2 tools a directory
        # whose metadata hid a topic that has messages; the other order costs only a tail-less
        # file for the moment of the metadata write, which the reader salvages)
        now = time.monotonic()
        if len(self._channel) != self._metadata_channels or now - self._metadata_at >= self.metadata_period_s:
            self._write_metadata(fsync=False)
            self._metadata_at, self._metadata_channels = now, len(self._channel)
        self._file.put_tail()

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
            for name in sorted(self._late - set(self._channel)):   # listed although no message came
                self._register(self.topics[name])
            meta = self._metadata()
            self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(
                meta["rosbag2_bagfile_information"], sort_keys=False)})
            self._file.drop_tail()
            self._writer.finish()
            self._fh.flush()
            os.fsync(self._fh.fileno())
        finally:
            self._fh.close()
        self._write_metadata(fsync=True)

    def _write_metadata(self, fsync: bool) -> None:
        tmp = self.path / "metadata.yaml.tmp"
        with open(tmp, "w", encoding="utf-8") as fh:
            yaml.safe_dump(self._metadata(), fh, sort_keys=False)
            if fsync:
                fh.flush()
                os.fsync(fh.fileno())
        os.replace(tmp, self.path / "metadata.yaml")

    def _metadata(self) -> dict[str, Any]:
        start = self._start or 0
        duration = 0 if self._start is None else self._end - self._start
        count = self.message_count
        listed = [t for t in self.topics.values() if t.name in self._channel]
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
                for t in listed],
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
