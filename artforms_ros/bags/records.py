"""Typed records of :mod:`artforms_ros.bags`: what a bag holds, as the reader and writer share it."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

__all__ = ["SchemaRecord", "ChannelRecord", "RawMessage", "BagMessage", "TopicInfo", "BagInfo", "Damage"]


class SchemaRecord(NamedTuple):
    """An MCAP Schema record: the message type's name, definition encoding and text."""

    id: int
    name: str
    encoding: str
    data: bytes


class ChannelRecord(NamedTuple):
    """An MCAP Channel record: topic, schema id, message encoding and rosbag2 channel metadata."""

    id: int
    topic: str
    schema_id: int
    message_encoding: str
    metadata: dict[str, str]


class RawMessage(NamedTuple):
    """One message as stored: topic, type, log (receive) time in ns, CDR bytes."""

    topic: str
    msgtype: str
    timestamp_ns: int
    data: bytes


class BagMessage(NamedTuple):
    """One decoded message: topic, log (receive) time in ns, rosbags message object."""

    topic: str
    timestamp_ns: int
    message: Any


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


@dataclass(frozen=True)
class Damage:
    """Where and why reading a file that does not end properly stopped."""

    file: Path
    offset: int          # byte offset of the first byte not used
    size: int            # file size
    reason: str
    garbage: bool        # True: bytes that are not MCAP; False: the file just ends early

    @property
    def dropped_bytes(self) -> int:
        return self.size - self.offset


@dataclass
class BagInfo:
    """What a pass over a bag found."""

    files: list[Path]
    topics: dict[str, TopicInfo]
    truncated: bool
    message_count: int
    start_ns: int | None
    end_ns: int | None
    storage: str = "mcap"
    damage: list[Damage] = field(default_factory=list)
    salvaged_unverified: int = 0   # messages taken from a cut-off chunk (no CRC to check)

    @property
    def healthy(self) -> bool:
        return not self.truncated and not self.damage
