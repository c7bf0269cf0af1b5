"""Which publishers may command the arm (ROS-free; the nodes supply the ROS graph).

The command consumers (``servo_sim``, ``joint_command_bridge``) execute a ``joint_command``
only when it comes from a *command source*: a node whose name is listed in their
``command_sources`` parameter (default :data:`artforms_ros.contract.DEFAULT_COMMAND_SOURCES`,
PRIM and ``artforms check-driver`` of the consumer's namespace). A relative entry
(``artforms_prim``) resolves in the consumer's namespace, an absolute one (``/arm/artforms_prim``)
is taken as it is; ``'*'`` (or an empty list) accepts every publisher, as before this check
existed.

How a message is attributed: the subscription receives each message with its MessageInfo, whose
``publisher_gid`` is the endpoint gid of the DDS writer that sent it (rclpy >= 9.1, ROS 2
Kilted). The ROS graph (``get_publishers_info_by_topic``) names the node of every publisher
endpoint. :class:`SourceGate` keeps gid -> publisher in a cache and asks the graph again only
when a gid it does not know arrives (a new publisher), so the steady stream of PRIM's commands
costs a dictionary look-up, not a graph query (about 70 times as costly, docs/architecture.md).
A gid the graph does not list yet, or lists without a node name (Fast DDS announces the node
of an endpoint separately from the endpoint), is refused -- never executed -- and looked up
again at most every ``retry_s``.

Where rclpy does not give the publisher's gid (Jazzy's rclpy 7.1 and older), a message cannot
be attributed: :meth:`SourceGate.check` is then given ``gid=None`` and accepts the command only
while *every* publisher on the topic is a command source (the graph is asked on each such
message: exact, at the price of one graph query per command); while a foreign publisher is
present every command is refused and the arm holds its posture, which is safe but lets the
foreign publisher stop the arm.

What this does not do: a process may take a command source's node name (``-r
__node:=artforms_prim``) and is then a command source. Authentication needs DDS-Security
(SROS2), see the README's Security section.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

from .contract import DEFAULT_COMMAND_SOURCES
from .errors import ConfigError
from .params import Change, ParamSpec

__all__ = ["COMMAND_SOURCES_PARAM", "ANY_SOURCE", "UNKNOWN_NODE_NAME", "Publisher", "SourceVerdict",
           "resolve_sources", "SourceGate", "gid_text"]

#: whose joint_command a command consumer executes, as a node parameter: one spec for servo_sim and the bridge
COMMAND_SOURCES_PARAM = ParamSpec(
    "command_sources", list(DEFAULT_COMMAND_SOURCES), "str_list", "node names whose joint_command is executed "
    "(relative to this node's namespace, or absolute); a command from any other publisher is refused (counted in "
    "refused_source, WARN naming it), matched by its publisher gid; '*' or an empty list: every publisher (a "
    "start-up WARN). Not settable at run time", change=Change.READ_ONLY)

#: the ``command_sources`` entry that accepts every publisher
ANY_SOURCE = "*"
#: the node name rmw reports for an endpoint whose node is not known (yet)
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"


def gid_text(gid: bytes | None) -> str:
    """A gid as hex (``'-'`` for none), as the log lines and the graph tools print it."""
    return "-" if gid is None else bytes(gid).hex()


@dataclass(frozen=True)
class Publisher:
    """One publisher endpoint of the ROS graph."""

    namespace: str
    name: str
    gid: bytes

    @property
    def fq_name(self) -> str:
        """``/ns/node`` (``/node`` in the root namespace)."""
        return f"{self.namespace.rstrip('/')}/{self.name}"

    @property
    def named(self) -> bool:
        return bool(self.name) and self.name != UNKNOWN_NODE_NAME


@dataclass(frozen=True)
class SourceVerdict:
    """What :meth:`SourceGate.check` decided: ``allowed``, ``who`` sent it (``/ns/node``, or a
    description when unknown), its ``gid`` (None when rclpy does not give it) and, when
    refused, the ``reason``."""

    allowed: bool
    who: str
    gid: bytes | None
    reason: str = ""


def resolve_sources(sources: Sequence[str], namespace: str) -> frozenset[str] | None:
    """The fully qualified node names of ``sources`` (relative entries resolve in ``namespace``);
    None when every publisher is accepted (``'*'`` among them, or none given). ConfigError on an
    entry that is not a node name."""
    entries = [str(s).strip() for s in sources]
    if not entries or ANY_SOURCE in entries:
        return None
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    out = set()
    for e in entries:
        if not e or e.endswith("/") or any(c.isspace() or c in "*?~{}" for c in e) or "//" in e:
            raise ConfigError(f"parameter 'command_sources': {e!r} is not a node name (give node names, "
                              f"relative to this node's namespace or absolute like '/arm/artforms_prim', or "
                              f"'{ANY_SOURCE}' to accept every publisher)")
        out.add(e if e.startswith("/") else f"{ns}/{e}")
    return frozenset(out)


class SourceGate:
    """Decides per message whether its publisher is a command source (see the module docstring).

    ``lookup()`` lists the publishers on the command topic (the node's graph query); ``clock``
    is monotonic seconds. ``allowed`` = :func:`resolve_sources` (None: accept everything)."""

    def __init__(self, allowed: frozenset[str] | None, lookup: Callable[[], Iterable[Publisher]], *,
                 retry_s: float = 0.05, max_cache: int = 4096, clock: Callable[[], float] = time.monotonic):
        self.allowed = allowed
        self.lookup = lookup
        self.retry_s = float(retry_s)
        self.max_cache = int(max_cache)
        self.clock = clock
        self._known: dict[bytes, Publisher] = {}
        self._unknown: dict[bytes, float] = {}   # gid -> when the graph last did not name it
        self.graph_queries = 0

    @property
    def accepts_any(self) -> bool:
        return self.allowed is None

    def describe(self) -> str:
        return "any publisher" if self.allowed is None else ", ".join(sorted(self.allowed))

    def is_source(self, pub: Publisher) -> bool:
        return self.allowed is None or (pub.named and pub.fq_name in self.allowed)

    def _refresh(self) -> list[Publisher]:
        self.graph_queries += 1
        pubs = list(self.lookup())
        if len(self._known) + len(self._unknown) > self.max_cache:   # publishers that came and went
            self._known.clear()
            self._unknown.clear()
        for p in pubs:
            if p.named:
                self._known[bytes(p.gid)] = p
                self._unknown.pop(bytes(p.gid), None)
        return pubs

    def check(self, gid: bytes | None) -> SourceVerdict:
        """The verdict on a message from the publisher with endpoint ``gid`` (None: unknown to
        this rclpy, see the module docstring)."""
        if self.allowed is None:
            return SourceVerdict(True, "any publisher", gid)
        if gid is None:
            return self._check_unattributed()
        gid = bytes(gid)
        pub = self._known.get(gid)
        if pub is None:
            now = self.clock()
            last = self._unknown.get(gid)
            if last is None or now - last >= self.retry_s:
                self._refresh()
                pub = self._known.get(gid)
                if pub is None:
                    self._unknown[gid] = now
        if pub is None:
            return SourceVerdict(False, "a publisher the ROS graph does not name (yet)", gid,
                                 "its node is not known, so it is not a command source")
        if self.is_source(pub):
            return SourceVerdict(True, pub.fq_name, gid)
        return SourceVerdict(False, pub.fq_name, gid, "not a command source")

    def refusal(self, v: SourceVerdict, what: str, refused: int) -> str:
        """The log line of a refused message (``what``: e.g. 'joint_command ... refused')."""
        return (f"{what}: it comes from {v.who} (publisher gid {gid_text(v.gid)}), {v.reason}; command_sources: "
                f"{self.describe()} [{refused} refused so far]")

    def _check_unattributed(self) -> SourceVerdict:
        pubs = self._refresh()
        foreign = sorted({p.fq_name if p.named else f"<unnamed {gid_text(p.gid)[:12]}..>"
                          for p in pubs if not self.is_source(p)})
        if not foreign:
            return SourceVerdict(True, "a command source (every publisher on the topic is one)", None)
        return SourceVerdict(False, "an unattributed publisher", None,
                             f"this rclpy gives no publisher gid, so commands are executed only while every "
                             f"publisher on the topic is a command source; others present: {', '.join(foreign)}")
