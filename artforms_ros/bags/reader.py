"""Reading rosbag2 bags without ROS: the own fast MCAP reader, and rosbags for the rest.

MCAP bags (a rosbag2 directory or a bare ``.mcap`` file) are read by :class:`McapScanner`, one
linear pass per file that checks every CRC the file carries (chunks, data section, summary).
A file that ends with the MCAP magic is *complete*: any inconsistency in it is corruption
(:class:`BagCRCError`, :class:`BagCorruptError`). A file that does not is *cut short*: every
message before the first byte that does not add up is returned and a warning says where
reading stopped and why: :class:`BagTruncatedWarning` when the file just ends (the writer was
killed; the messages of a cut-off uncompressed chunk are salvaged record by record, with no CRC
to check), :class:`BagDamagedWarning` when it ends in bytes that are not MCAP (a garbage tail).
``strict=True`` raises :class:`BagTruncatedError` instead. A zero-byte file raises
:class:`BagEmptyError`.

sqlite3 bags (and any rosbag2 storage rosbags knows) are read through rosbags, a dependency;
``reader="rosbags"`` uses rosbags for MCAP bags too.

Messages come in file order, which is recording order for bags written by
:class:`~artforms_ros.bags.writer.BagWriter` and by rosbag2. Timestamps are log (receive) times.
"""

from __future__ import annotations

import logging
import os
import struct
import warnings
import zlib
from pathlib import Path
from typing import Iterable, Iterator

import yaml

from artforms_ros.bags.errors import (AmbiguousTopicError, BagCorruptError, BagCRCError, BagDamagedWarning, BagEmptyError, BagError,
                     BagFormatError, BagMissingError, BagTruncatedError, BagTruncatedWarning, MessageDecodeError,
                     NotABagError)
from artforms_ros.bags.messages import fresh_typestore, register_definition
from artforms_ros.bags.records import BagInfo, BagMessage, ChannelRecord, Damage, RawMessage, SchemaRecord, TopicInfo
from artforms_ros.bags.writer import MCAP_MAGIC

__all__ = ["McapScanner", "BagSource", "open_bag", "read_raw", "read_messages", "bag_info", "find_topic",
           "topic_candidates"]

_log = logging.getLogger(__name__)

_OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x02, 0x03, 0x04, 0x05, 0x06
_OP_DATA_END = 0x0F
_OP_MAX_DEFINED = 0x10   # 0x11-0x7F are reserved: such a record is not MCAP
READERS = ("auto", "artforms", "rosbags")


class _Stop(Exception):
    """Internal: the record at ``offset`` does not add up (``why``)."""

    def __init__(self, offset: int, why: str, crc: bool = False, garbage: bool = True):
        super().__init__(why)
        self.offset, self.why, self.crc, self.garbage = offset, why, crc, garbage


class McapScanner:
    """One linear pass over an MCAP file, checking every CRC the file carries.

    After (or during) :meth:`records`: ``schemas`` and ``channels`` (typed records by id),
    ``truncated`` (the file did not end properly), ``damage`` (where and why reading stopped)
    and ``salvaged_unverified`` (messages taken from a cut-off chunk without a CRC)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.schemas: dict[int, SchemaRecord] = {}
        self.channels: dict[int, ChannelRecord] = {}
        self.truncated = False
        self.damage: Damage | None = None
        self.salvaged_unverified = 0

    def records(self) -> Iterator[tuple[int, int, int, bytes]]:
        """Yield (channel_id, log_time, publish_time, data) for each message in file order."""
        try:
            size = self.path.stat().st_size
            fh = open(self.path, "rb")
        except OSError as exc:
            raise BagMissingError(f"cannot open bag file {self.path}: {exc}") from exc
        with fh:
            head = fh.read(8)
            if size == 0 or (head != MCAP_MAGIC and MCAP_MAGIC.startswith(head)):
                raise BagEmptyError(f"bag file {self.path} is {'empty (0 bytes)' if size == 0 else f'{size} bytes'}: "
                                    "the writer died before recording anything; there is nothing to read or recover")
            if head != MCAP_MAGIC:
                raise NotABagError(f"{self.path} is not an MCAP file (bad magic {head[:8]!r})")
            # The closing magic is the last thing a writer puts down: a file that ends with it was
            # written completely, so any inconsistency in it is corruption, not truncation.
            fh.seek(size - 8)
            complete = size >= 16 and fh.read(8) == MCAP_MAGIC
            fh.seek(8)
            try:
                yield from self._records(fh, size, complete)
            except _Stop as stop:
                if complete:
                    kind = BagCRCError if stop.crc else BagCorruptError
                    raise kind(f"{self.path}: corrupt MCAP data: {stop.why}") from None
                self.truncated = True
                self.damage = Damage(self.path, stop.offset, size, stop.why, stop.garbage)

    def _records(self, fh, size: int, complete: bool):
        crc = zlib.crc32(MCAP_MAGIC)
        summary_crc = None  # running CRC of the summary section once DataEnd has been seen
        pos = 8
        while True:
            hdr = fh.read(9)
            if len(hdr) < 9:
                raise _Stop(pos, f"the file ends at byte {size} inside a record header" if hdr else
                            f"the file ends at byte {size} without a footer", garbage=False)
            opcode, length = struct.unpack("<BQ", hdr)
            if opcode == 0 or (_OP_MAX_DEFINED < opcode < 0x80):
                raise _Stop(pos, f"byte {pos} holds no MCAP record (opcode {opcode:#x})")
            if length > size - pos - 9:
                if opcode == _OP_CHUNK and not complete:
                    yield from self._salvage_chunk(fh.read(), pos)
                raise _Stop(pos, f"record (opcode {opcode:#x}) at byte {pos} claims {length} bytes, beyond the "
                            f"end of the file ({size} bytes)", garbage=opcode not in (_OP_CHUNK, _OP_MESSAGE))
            body = fh.read(length)
            if opcode == _OP_DATA_END:
                if length < 4:
                    raise _Stop(pos, "short DataEnd record")
                (expected,) = struct.unpack_from("<I", body)
                if expected and expected != crc:
                    raise _Stop(pos, f"data section CRC mismatch (stored {expected:#010x}, computed {crc:#010x})",
                                crc=True)
                summary_crc = 0
                pos += 9 + length
                continue
            if opcode == _OP_FOOTER:
                if length != 20:
                    raise _Stop(pos, "bad footer length")
                _, _, stored = struct.unpack_from("<QQI", body)
                if summary_crc is None:
                    raise _Stop(pos, "footer without a DataEnd record before it")
                summary_crc = zlib.crc32(hdr + body[:16], summary_crc)
                if stored and stored != summary_crc:
                    raise _Stop(pos, f"summary CRC mismatch (stored {stored:#010x}, computed {summary_crc:#010x})",
                                crc=True)
                end = pos + 9 + length
                rest = fh.read(8)
                if rest != MCAP_MAGIC:
                    if MCAP_MAGIC.startswith(rest):
                        raise _Stop(end, "the file ends inside its closing magic (every message is there)",
                                    garbage=False)
                    raise _Stop(end, "bytes after the footer are not the closing magic")
                if end + 8 != size:
                    raise _Stop(end + 8, f"{size - end - 8} bytes after the closing magic")
                return
            if summary_crc is None:
                crc = zlib.crc32(body, zlib.crc32(hdr, crc))
            else:
                summary_crc = zlib.crc32(body, zlib.crc32(hdr, summary_crc))
            if opcode == _OP_CHUNK:
                yield from self._chunk(body, pos, complete)
            else:
                try:
                    msg = self._record(opcode, body)
                except (struct.error, ValueError, UnicodeDecodeError) as exc:
                    raise _Stop(pos, f"cannot parse record (opcode {opcode:#x}) at byte {pos}: {exc}") from None
                if msg is not None:
                    self._check_channel(msg[0], pos)
                    yield msg
            pos += 9 + length

    def _check_channel(self, cid: int, pos: int) -> None:
        if cid not in self.channels:
            raise _Stop(pos, f"message at byte {pos} on channel {cid}, which was never declared")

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
                self.schemas[sid] = SchemaRecord(sid, name, enc, bytes(data))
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
            self.channels[cid] = ChannelRecord(cid, topic, sid, enc, meta)
        elif opcode == _OP_MESSAGE:
            cid, _seq, log_time, pub_time = struct.unpack_from("<HIQQ", body, 0)
            return cid, log_time, pub_time, body[22:]
        return None

    def _chunk(self, body: bytes, pos: int, complete: bool):
        try:
            _start, _end, usize, ucrc = struct.unpack_from("<QQQI", body, 0)
            comp, off = _str(body, 28)
            (clen,) = struct.unpack_from("<Q", body, off)
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            raise _Stop(pos, f"chunk at byte {pos} has a bad header: {exc}") from None
        data = body[off + 8: off + 8 + clen]
        if len(data) != clen:
            raise _Stop(pos, f"chunk at byte {pos}: data cut short")
        if comp == "zstd":
            import zstandard
            data = zstandard.ZstdDecompressor().decompress(data, max_output_size=usize)
        elif comp == "lz4":
            import lz4.frame
            data = lz4.frame.decompress(data)
        elif comp:
            raise BagFormatError(f"{self.path}: unsupported chunk compression {comp!r}")
        bad = (f"chunk at byte {pos}: size mismatch ({len(data)} != {usize})" if len(data) != usize else
               f"chunk CRC mismatch (chunk at byte {pos})" if ucrc and zlib.crc32(data) != ucrc else None)
        if bad is not None:
            # In a file that does not end properly this is where foreign bytes begin (a cut
            # followed by junk): nothing in the chunk can be told apart from them, so the chunk
            # is dropped whole rather than risk returning a message that was never written.
            raise _Stop(pos, bad + ("; the chunk is dropped whole (it cannot be verified)" if not complete else ""),
                        crc=True)
        # parse the whole (verified) chunk before yielding, so a bad chunk yields nothing
        yield from list(self._inner(data, pos))

    def _inner(self, data: bytes, pos: int):
        """The records of a verified chunk; anything that does not parse is corruption."""
        off = 0
        while off < len(data):
            if off + 9 > len(data):
                raise _Stop(pos, f"chunk at byte {pos}: record header cut short")
            opcode, length = struct.unpack_from("<BQ", data, off)
            if off + 9 + length > len(data):
                raise _Stop(pos, f"chunk at byte {pos}: a record overruns the chunk")
            try:
                msg = self._record(opcode, data[off + 9: off + 9 + length])
            except (struct.error, ValueError, UnicodeDecodeError) as exc:
                raise _Stop(pos, f"chunk at byte {pos}: cannot parse a record: {exc}") from None
            off += 9 + length
            if msg is not None:
                if msg[0] not in self.channels:
                    raise _Stop(pos, f"chunk at byte {pos}: message on channel {msg[0]}, which was never declared")
                yield msg

    def _partial(self, data: bytes) -> tuple[list, bool]:
        """The messages of a chunk cut off by the end of the file (no CRC to check), and whether
        the data simply ran out (True) or ended in something that is not a chunk record (False:
        foreign bytes follow the cut, so the last record parsed may hold some of them)."""
        out: list = []
        off = 0
        while True:
            if off + 9 > len(data):
                return out, True
            opcode, length = struct.unpack_from("<BQ", data, off)
            if opcode not in (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE):  # a chunk holds only these
                return out, False
            if off + 9 + length > len(data):
                return out, True
            try:
                msg = self._record(opcode, data[off + 9: off + 9 + length])
            except (struct.error, ValueError, UnicodeDecodeError):
                return out, False
            off += 9 + length
            if msg is not None:
                if msg[0] not in self.channels:
                    return out, False
                out.append(msg)

    def _salvage_chunk(self, rest: bytes, pos: int):
        """Messages of a chunk cut off by the end of the file (uncompressed chunks only)."""
        try:
            _s, _e, _usize, _ucrc = struct.unpack_from("<QQQI", rest, 0)
            comp, off = _str(rest, 28)
        except (struct.error, ValueError, UnicodeDecodeError):
            return
        if comp:
            _log.warning("%s: the cut-off last chunk is %s-compressed; its messages are lost", self.path, comp)
            return
        msgs, ran_out = self._partial(rest[off + 8:])
        if not ran_out and msgs:
            msgs.pop()   # it may straddle the cut, its payload completed by the foreign bytes
        self.salvaged_unverified += len(msgs)
        yield from msgs


def _str(buf: bytes, off: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, off)
    raw = buf[off + 4: off + 4 + n]
    if len(raw) != n:
        raise ValueError("string cut short")
    return raw.decode("utf-8"), off + 4 + n


# ---------------------------------------------------------------------------------------------
# Bag sources: which files, which storage

class BagSource:
    """A bag on disk: its path, storage ('mcap' or what rosbags reads), MCAP files and metadata."""

    def __init__(self, path: str | os.PathLike, reader: str = "auto"):
        if reader not in READERS:
            raise BagFormatError(f"reader must be one of {READERS}, got {reader!r}")
        self.path = Path(path)
        p = self.path
        if not p.exists():
            raise BagMissingError(f"bag {p} does not exist")
        self.metadata: dict | None = None
        self.storage = "mcap"
        self.files: list[Path] = []
        if p.is_file():
            if p.suffix == ".db3":
                raise BagFormatError(f"{p} is a sqlite3 bag file: give its directory (with metadata.yaml)")
            self.files = [p]
            if reader == "rosbags":
                raise BagFormatError(f"{p}: the rosbags reader needs a rosbag2 directory, not a bare file")
            self.use_rosbags = False
            return
        meta = p / "metadata.yaml"
        if meta.is_file():
            try:
                self.metadata = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
                self.storage = str(self.metadata.get("storage_identifier", "mcap"))
                rel = self.metadata.get("relative_file_paths") or []
            except Exception as exc:
                raise NotABagError(f"{meta} is not a rosbag2 metadata file: {exc}") from exc
            if self.metadata.get("compression_mode"):
                raise BagFormatError(f"bag {p} uses rosbag2 {self.metadata.get('compression_mode')} compression "
                                     f"({self.metadata.get('compression_format')}); decompress it first "
                                     "(ros2 bag convert)")
            missing = [r for r in rel if not (p / r).is_file()]
            if missing:
                raise BagMissingError(f"bag {p}: files listed in metadata.yaml are missing: {missing}")
            self.files = [p / r for r in rel]
        elif any(p.glob("*.db3")):
            raise BagFormatError(f"{p} holds sqlite3 files but no metadata.yaml; rebuild it with "
                                 "`ros2 bag reindex` first")
        if self.storage == "mcap" and not self.files:
            self.files = sorted(p.glob("*.mcap"))
        if not self.files:
            raise NotABagError(f"{p} holds no .mcap file (and no usable metadata.yaml): not a bag")
        self.use_rosbags = self.storage != "mcap" or reader == "rosbags"

    def declared_topics(self) -> list[str]:
        if self.metadata is not None:
            try:
                return [t["topic_metadata"]["name"] for t in self.metadata.get("topics_with_message_count") or []]
            except (KeyError, TypeError):
                pass
        return list(bag_info(self.path).topics)


def open_bag(path: str | os.PathLike | BagSource, reader: str = "auto") -> BagSource:
    return path if isinstance(path, BagSource) else BagSource(path, reader)


# ---------------------------------------------------------------------------------------------
# Topic names

def topic_candidates(available: Iterable[str], name: str) -> list[str]:
    """Every topic of ``available`` that a relative ``name`` can mean ('/name' or '/ns/.../name')."""
    available = list(available)
    if name in available:
        return [name]
    if name.startswith("/"):
        return []
    return sorted(t for t in available if t == "/" + name or t.endswith("/" + name))


def find_topic(available: Iterable[str], name: str, namespace: str | None = None) -> str | None:
    """Match a topic name against a bag's topics: exact; else a relative name matches the one
    topic that is ``/name`` or ends in ``/name``; ``namespace`` ('/arm_left') picks
    ``<namespace>/name``. Several candidates -> AmbiguousTopicError listing them."""
    available = list(available)
    if namespace:
        ns = "/" + namespace.strip("/")
        full = name if name.startswith("/") else f"{ns}/{name}"
        return full if full in available else None
    cands = topic_candidates(available, name)
    if len(cands) > 1:
        if "/" + name in cands:
            return "/" + name
        raise AmbiguousTopicError(f"topic {name!r} is ambiguous in this bag: {cands}; choose a namespace "
                                  f"(--namespace) or give the full name", cands)
    return cands[0] if cands else None


def _wanted(src: BagSource, topics: Iterable[str] | str | None) -> set[str] | None:
    if topics is None:
        return None
    if isinstance(topics, str):
        topics = [topics]
    available = src.declared_topics()
    out = set()
    for t in topics:
        m = find_topic(available, t)
        out.add(m if m is not None else t)
    return out


# ---------------------------------------------------------------------------------------------
# Reading

def _report(sc: McapScanner, strict: bool, stacklevel: int = 4) -> None:
    if not sc.truncated:
        return
    d = sc.damage
    where = (f"stopped at byte {d.offset} of {d.size} ({d.reason}; {d.dropped_bytes} bytes not used)"
             if d is not None else "no footer")
    unverified = f", {sc.salvaged_unverified} of them from a cut-off chunk without CRC" if sc.salvaged_unverified else ""
    text = (f"{sc.path} does not end properly: {where}; returned every message before that point{unverified}. "
            "`artforms bag recover` rewrites it into a valid bag.")
    if strict:
        raise BagTruncatedError(text)
    warnings.warn(text, BagDamagedWarning if (d is not None and d.garbage) else BagTruncatedWarning,
                  stacklevel=stacklevel)


def _iter_mcap(src: BagSource, want: set[str] | None, strict: bool):
    """(scanner, channel record, log time, data) of the wanted topics' messages, file by file."""
    for f in src.files:
        sc = McapScanner(f)
        selected: dict[int, bool] = {}
        for cid, log_time, _pub, data in sc.records():
            sel = selected.get(cid)
            if sel is None:
                sel = selected[cid] = want is None or sc.channels[cid].topic in want
            if sel:
                yield sc, sc.channels[cid], log_time, data
        _report(sc, strict, stacklevel=5)


def _rosbags_reader(src: BagSource):
    from rosbags.rosbag2 import Reader
    try:
        return Reader(src.path)
    except Exception as exc:
        raise BagFormatError(f"rosbags cannot open {src.path} (storage {src.storage!r}): {exc}") from exc


def read_raw(path, topics: Iterable[str] | str | None = None, *, strict: bool = False,
             reader: str = "auto") -> Iterator[RawMessage]:
    """Iterate RawMessage(topic, msgtype, timestamp_ns, cdr_bytes) from a bag dir or .mcap file."""
    src = open_bag(path, reader)
    want = _wanted(src, topics)
    if src.use_rosbags:
        with _rosbags_reader(src) as rb:
            conns = [c for c in rb.connections if want is None or c.topic in want]
            for c, t, raw in (rb.messages(connections=conns) if conns else ()):
                yield RawMessage(c.topic, c.msgtype, t, bytes(raw))
        return
    for sc, ch, log_time, data in _iter_mcap(src, want, strict):
        sch = sc.schemas.get(ch.schema_id)
        yield RawMessage(ch.topic, sch.name if sch else "", log_time, data)


def read_messages(path, topics: Iterable[str] | str | None = None, *, strict: bool = False,
                  reader: str = "auto") -> Iterator[BagMessage]:
    """Iterate BagMessage(topic, timestamp_ns, message) with rosbags message objects.

    ``path`` is a rosbag2 directory (MCAP or sqlite3) or a bare .mcap file; ``topics`` filters by
    name (a relative name such as 'joint_states' matches '/joint_states' or '/ns/joint_states').
    Types the bag brings along in its definitions are registered from the bag itself. A missing
    path, a non-bag file or corrupt data raises a BagError subclass; a file cut short or with a
    garbage tail yields what is intact and warns (module docstring).
    """
    src = open_bag(path, reader)
    want = _wanted(src, topics)
    store = fresh_typestore()
    if src.use_rosbags:
        with _rosbags_reader(src) as rb:
            conns = [c for c in rb.connections if want is None or c.topic in want]
            for c in conns:
                if c.msgtype not in store.fielddefs:
                    register_definition(store, c.msgtype, c.msgdef.format.name.lower() if c.msgdef.format else "",
                                        c.msgdef.data)
            for c, t, raw in (rb.messages(connections=conns) if conns else ()):
                yield BagMessage(c.topic, t, _decode(store, raw, c.msgtype, src.path, c.topic, t))
        return
    known: dict[tuple[Path, int], str] = {}
    for sc, ch, log_time, data in _iter_mcap(src, want, strict):
        key = (sc.path, ch.id)
        msgtype = known.get(key)
        if msgtype is None:
            msgtype = known[key] = _channel_type(store, sc, ch)
        yield BagMessage(ch.topic, log_time, _decode(store, data, msgtype, sc.path, ch.topic, log_time))


def _decode(store, data, msgtype: str, where: Path, topic: str, t: int):
    try:
        return store.deserialize_cdr(data, msgtype)
    except Exception as exc:
        raise MessageDecodeError(f"{where}: cannot decode a {msgtype} message on {topic} at t={t} ns: {exc}") from exc


def _channel_type(store, sc: McapScanner, ch: ChannelRecord) -> str:
    if ch.message_encoding != "cdr":
        raise BagFormatError(f"{sc.path}: topic {ch.topic} has message encoding {ch.message_encoding!r}; only cdr "
                             "(ROS 2) is supported")
    sch = sc.schemas.get(ch.schema_id)
    if sch is None:
        raise BagFormatError(f"{sc.path}: topic {ch.topic} has no schema (schema id {ch.schema_id}); cannot tell "
                             "its type")
    try:
        register_definition(store, sch.name, sch.encoding, sch.data.decode("utf-8"))
    except BagError as exc:
        raise BagFormatError(f"{sc.path}: {exc}") from exc
    return sch.name


def bag_info(path, *, reader: str = "auto") -> BagInfo:
    """Topics (types, QoS, definitions, counts), time range and the state of the files, from
    one pass (MCAP) or the rosbags index (other storage). Never warns: the state is in the result."""
    src = open_bag(path, reader)
    if src.use_rosbags:
        return _rosbags_info(src)
    topics: dict[str, TopicInfo] = {}
    info = BagInfo(list(src.files), topics, False, 0, None, None, "mcap")
    for f in src.files:
        sc = McapScanner(f)
        per: dict[int, int] = {}
        for cid, log_time, _pub, _data in sc.records():
            per[cid] = per.get(cid, 0) + 1
            info.message_count += 1
            info.start_ns = log_time if info.start_ns is None else min(info.start_ns, log_time)
            info.end_ns = log_time if info.end_ns is None else max(info.end_ns, log_time)
        info.truncated |= sc.truncated
        info.salvaged_unverified += sc.salvaged_unverified
        if sc.damage is not None:
            info.damage.append(sc.damage)
        for cid, ch in sc.channels.items():
            if ch.topic not in topics:
                sch = sc.schemas.get(ch.schema_id, SchemaRecord(0, "", "", b""))
                try:
                    qos = yaml.safe_load(ch.metadata.get("offered_qos_profiles", "")) or []
                    if not isinstance(qos, list):
                        qos = []
                except yaml.YAMLError:
                    qos = []
                topics[ch.topic] = TopicInfo(ch.topic, sch.name, qos, sch.data.decode("utf-8", "replace"),
                                             sch.encoding or "ros2msg", ch.metadata.get("topic_type_hash", ""))
            topics[ch.topic].count += per.get(cid, 0)
    return info


def _rosbags_info(src: BagSource) -> BagInfo:
    with _rosbags_reader(src) as rb:
        topics: dict[str, TopicInfo] = {}
        for c in rb.connections:
            t = topics.setdefault(c.topic, TopicInfo(c.topic, c.msgtype, [], c.msgdef.data,
                                                     "ros2msg", c.digest or ""))
            t.count += c.msgcount
        count = sum(t.count for t in topics.values())
        start = rb.start_time if count else None
        end = rb.end_time if count else None
        files = list(src.files) or [Path(p) for p in getattr(rb, "paths", [])]   # metadata.yaml's files
        return BagInfo(files, topics, False, count, start, end, src.storage)
