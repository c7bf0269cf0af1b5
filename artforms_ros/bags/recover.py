"""Checking and repairing bags: :func:`check_bag` (does every reader open it, is every byte
used) and :func:`recover_bag` (rewrite what is intact into a new, valid bag)."""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from artforms_ros.bags.errors import BagError, BagExistsError, BagTruncatedWarning
from artforms_ros.bags.reader import bag_info, read_raw
from artforms_ros.bags.records import BagInfo, TopicInfo
from artforms_ros.bags.writer import BagWriter

__all__ = ["CheckReport", "check_bag", "recover_bag"]


@dataclass
class CheckReport:
    """What :func:`check_bag` found. ``ok``: the own reader used every byte (all CRCs right) and
    rosbags and mcap (with CRC validation) both read every message."""

    path: Path
    info: BagInfo | None
    problems: list[str] = field(default_factory=list)
    readers: dict[str, str] = field(default_factory=dict)   # reader -> "ok (N messages)" or the error

    @property
    def ok(self) -> bool:
        return not self.problems


def _rosbags_count(path: Path) -> int:
    from rosbags.rosbag2 import Reader
    with Reader(path) as r:
        return sum(1 for _ in r.messages())


def _mcap_count(files: list[Path]) -> int:
    from mcap.reader import make_reader
    n = 0
    for f in files:
        with open(f, "rb") as fh:
            n += sum(1 for _ in make_reader(fh, validate_crcs=True).iter_messages())
    return n


def check_bag(path: str | os.PathLike) -> CheckReport:
    """Read ``path`` with the own reader, rosbags and mcap and report every disagreement."""
    path = Path(path)
    try:
        info = bag_info(path)
    except BagError as exc:
        return CheckReport(path, None, [str(exc)], {"artforms": f"error: {exc}"})
    rep = CheckReport(path, info)
    rep.readers["artforms"] = f"ok ({info.message_count} messages)"
    for d in info.damage:
        rep.problems.append(f"{d.file.name}: reading stopped at byte {d.offset} of {d.size}: {d.reason}")
    if info.truncated and not info.damage:
        rep.problems.append("a file ends without its footer")
    if info.salvaged_unverified:
        rep.problems.append(f"{info.salvaged_unverified} messages come from a cut-off chunk (no CRC to check)")
    if info.storage != "mcap":
        rep.readers["rosbags"] = f"ok ({info.message_count} messages, storage {info.storage})"
        return rep
    checks = [("mcap", lambda: _mcap_count(info.files))]
    if path.is_dir():
        checks.insert(0, ("rosbags", lambda: _rosbags_count(path)))
        if not (path / "metadata.yaml").is_file():
            rep.problems.append("no metadata.yaml: rosbag2 tools and rosbags cannot open the directory")
    for name, count in checks:
        try:
            n = count()
        except Exception as exc:  # a foreign reader's own exception types
            rep.readers[name] = f"error: {type(exc).__name__}: {exc}"
            rep.problems.append(f"{name} cannot read it: {type(exc).__name__}: {exc}")
            continue
        rep.readers[name] = f"ok ({n} messages)"
        if n != info.message_count:
            rep.problems.append(f"{name} reads {n} messages, the own reader {info.message_count}")
    return rep


def recover_bag(src: str | os.PathLike, dst: str | os.PathLike) -> BagInfo:
    """Rewrite every intact message of ``src`` (a bag cut short, with a garbage tail, or without
    metadata.yaml) into a new, valid bag at ``dst``, keeping topics, types, embedded definitions
    and offered QoS. Returns the new bag's info. Raises a BagError subclass if ``src`` is
    corrupt (a CRC failure in a complete file) or empty, or if ``dst`` exists."""
    src, dst = Path(src), Path(dst)
    if dst.exists() and (not dst.is_dir() or any(dst.iterdir())):
        raise BagExistsError(f"recovery output {dst} exists already; choose a new path")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagTruncatedWarning)
        info = bag_info(src)
        topics = {name: TopicInfo(name, t.msgtype, t.qos, t.msgdef, t.encoding, t.type_hash)
                  for name, t in info.topics.items() if t.msgtype}
        if not topics:
            raise BagError(f"{src} declares no topic with a type; there is nothing to recover")
        writer = BagWriter(dst, topics, custom_data={"recovered_from": str(src.resolve())})
        try:
            for m in read_raw(src):
                if m.topic in topics:
                    writer.write(m.topic, m.timestamp_ns, m.data)
        finally:
            writer.close()
    return bag_info(dst)
