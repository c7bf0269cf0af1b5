"""Who may command the arm, and who may control a node (ROS-free; the nodes supply the ROS graph).

Two lists, both node names:

* ``command_sources`` (servo_sim, joint_command_bridge): whose ``joint_command`` is executed.
* ``control_sources`` (every node of the hierarchy): whose *control inputs* are taken -- the
  inputs that change learning or the task: PRIM's ``target`` and ``obstacle`` topics, SERVO's
  ``obstacle``, PRIM's services (``save_memory``, ``clear_memory``, ``go_home``,
  ``go_segment_start``) and every node's parameter writes (``set_parameters``,
  ``set_parameters_atomically``; reading parameters stays open). Default
  :data:`artforms_ros.core.contract.DEFAULT_CONTROL_SOURCES`: the run's own TASK (``task_sim``) and
  the tools ``artforms call`` / ``artforms param`` start (``artforms_tool``), in the node's
  namespace. What is refused is counted (``refused_control`` in ``diagnostics``) and logged once
  per source and input.

An entry is a node name relative to the node's namespace (``artforms_prim``), absolute
(``/arm/artforms_prim``), or a glob over absolute names (``/_ros2cli_*`` admits ``ros2 param set``
and ``ros2 service call``, whose node is named ``_ros2cli_<pid>``); ``'*'`` (or an empty list)
accepts everyone, as before these checks existed.

Topics (``joint_command``, ``target``, ``obstacle``):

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

Services: rclpy does not give a service callback the identity of the client (the request
header's writer gid is not exposed to Python), so :class:`ClientGate` judges the service's
clients instead: a request is executed only while the ROS graph lists at least one client of the
service (a DDS writer on its request topic) and every client it lists is a control source. A
foreign client present refuses every request until it leaves: safe, but it lets the foreign
client block the service; a foreign client that sends and is gone before the request is handled
is not seen (a race of a few milliseconds, which DDS-Security closes).

Messages the graph cannot attribute yet (a publisher not yet named: one that arrives before
discovery has finished) are *held* (:class:`HeldMessages`), ``joint_command`` at SERVO and the
bridge and the control topics alike, silently and counted (``held_for_discovery``): each waits
until the graph names its publisher (at most ``hold_s``) and is then taken or refused, in order;
only a message whose publisher is still unnamed after the wait, or is named and not a source, is
refused with a warning.

What this does not do: a process may take a command source's node name (``-r
__node:=artforms_prim``) and is then a command source. Authentication needs DDS-Security
(SROS2), see the README's Security section.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass
from fnmatch import fnmatchcase
from typing import Any, Callable, Iterable, Sequence

from artforms_ros.core.contract import DEFAULT_COMMAND_SOURCES, DEFAULT_CONTROL_SOURCES
from artforms_ros.core.errors import ConfigError
from artforms_ros.core.params import Change, ParamSpec

__all__ = ["COMMAND_SOURCES_PARAM", "CONTROL_SOURCES_PARAM", "ANY_SOURCE", "UNKNOWN_NODE_NAME", "Publisher",
           "SourceVerdict", "resolve_sources", "is_listed", "SourceGate", "ClientGate", "HeldMessages", "RefusalBook",
           "gid_text"]

#: whose joint_command a command consumer executes, as a node parameter: one spec for servo_sim and the bridge
COMMAND_SOURCES_PARAM = ParamSpec(
    "command_sources", list(DEFAULT_COMMAND_SOURCES), "str_list", "node names whose joint_command is executed "
    "(relative to this node's namespace, or absolute); a command from any other publisher is refused (counted in "
    "refused_source, WARN naming it), matched by its publisher gid; '*' or an empty list: every publisher (a "
    "start-up WARN). Not settable at run time", change=Change.READ_ONLY)

#: who may control a node (targets, obstacles, services, parameter writes), as a node parameter of every node
CONTROL_SOURCES_PARAM = ParamSpec(
    "control_sources", list(DEFAULT_CONTROL_SOURCES), "str_list", "node names whose control inputs this node "
    "takes: targets, obstacles, service calls (save_memory, clear_memory, go_home, go_segment_start) and "
    "parameter writes (relative to this node's namespace, absolute, or a glob such as '/_ros2cli_*' for ros2 "
    "param set / ros2 service call); the rest is refused (counted in refused_control, a WARN once per source); "
    "'*' or an empty list: everyone (a start-up WARN). Not settable at run time", change=Change.READ_ONLY)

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
    #: refused only because the graph does not name the publisher yet (it may later)
    pending: bool = False


def resolve_sources(sources: Sequence[str], namespace: str, param: str = "command_sources") -> frozenset[str] | None:
    """The fully qualified node names of ``sources`` (relative entries resolve in ``namespace``;
    an entry with ``*`` or ``?`` is a glob over fully qualified names and must be absolute); None
    when everyone is accepted (``'*'`` among them, or none given). ConfigError, naming
    ``param``, on an entry that is not a node name or a glob."""
    entries = [str(s).strip() for s in sources]
    if not entries or ANY_SOURCE in entries:
        return None
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    out = set()
    for e in entries:
        glob = any(c in "*?" for c in e)
        if (not e or e.endswith("/") or any(c.isspace() or c in "~{}[]" for c in e) or "//" in e
                or (glob and not e.startswith("/"))):
            raise ConfigError(f"parameter {param!r}: {e!r} is not a node name (give node names, relative to this "
                              f"node's namespace or absolute like '/arm/artforms_prim', an absolute glob like "
                              f"'/_ros2cli_*', or '{ANY_SOURCE}' to accept everyone)")
        out.add(e if e.startswith("/") else f"{ns}/{e}")
    return frozenset(out)


def is_listed(allowed: frozenset[str] | None, fq_name: str) -> bool:
    """Whether the node ``fq_name`` (``/ns/node``) is among ``allowed`` (None: everyone)."""
    if allowed is None:
        return True
    return fq_name in allowed or any(("*" in a or "?" in a) and fnmatchcase(fq_name, a) for a in allowed)


def _others(pubs: Iterable[Publisher], is_source: Callable[[Publisher], bool]) -> list[str]:
    """The endpoints of ``pubs`` that are not sources, by node name (unnamed ones by gid), sorted."""
    return sorted({p.fq_name if p.named else f"<unnamed {gid_text(p.gid)[:12]}..>" for p in pubs
                   if not is_source(p)})


class SourceGate:
    """Decides per message whether its publisher is a command source (see the module docstring).

    ``lookup()`` lists the publishers on the command topic (the node's graph query); ``clock``
    is monotonic seconds. ``allowed`` = :func:`resolve_sources` (None: accept everything)."""

    def __init__(self, allowed: frozenset[str] | None, lookup: Callable[[], Iterable[Publisher]], *,
                 retry_s: float = 0.05, max_cache: int = 4096, clock: Callable[[], float] = time.monotonic,
                 role: str = "command source"):
        self.allowed = allowed
        self.role = role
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
        return self.allowed is None or (pub.named and is_listed(self.allowed, pub.fq_name))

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
                                 "its node is not known, so it is not a source", pending=True)
        if self.is_source(pub):
            return SourceVerdict(True, pub.fq_name, gid)
        return SourceVerdict(False, pub.fq_name, gid, f"not a {self.role}")

    def refusal(self, v: SourceVerdict, what: str, refused: int) -> str:
        """The log line of a refused message (``what``: e.g. 'joint_command ... refused')."""
        return (f"{what}: it comes from {v.who} (publisher gid {gid_text(v.gid)}), {v.reason}; command_sources: "
                f"{self.describe()} [{refused} refused so far]")

    def _check_unattributed(self) -> SourceVerdict:
        foreign = _others(self._refresh(), self.is_source)
        if not foreign:
            return SourceVerdict(True, "a command source (every publisher on the topic is one)", None)
        return SourceVerdict(False, "an unattributed publisher", None,
                             f"this rclpy gives no publisher gid, so commands are executed only while every "
                             f"publisher on the topic is a command source; others present: {', '.join(foreign)}")


class ClientGate:
    """Decides whether a service request is executed (see the module docstring): only while the
    graph lists a client of the service and every listed client is a control source.
    ``lookup()`` lists the writers of the service's request topic."""

    def __init__(self, allowed: frozenset[str] | None, lookup: Callable[[], Iterable[Publisher]]):
        self.allowed = allowed
        self.lookup = lookup

    def check(self) -> SourceVerdict:
        if self.allowed is None:
            return SourceVerdict(True, "any client", None)
        clients = list(self.lookup())
        foreign = _others(clients, lambda p: p.named and is_listed(self.allowed, p.fq_name))
        if foreign:
            return SourceVerdict(False, ", ".join(foreign), None,
                                 "a client that is not a control source is on this service (a request cannot be "
                                 "attributed to its client, so none is executed while one is present)")
        if not clients:
            return SourceVerdict(False, "a client the ROS graph does not list", None,
                                 "the caller is not known, so it is not a control source")
        return SourceVerdict(True, ", ".join(sorted({p.fq_name for p in clients})), None)


class RefusalBook:
    """Counts refused control inputs and says when to log one: the first refusal of each source
    for each input (``what``), so a flood costs one line per source, not one per message."""

    def __init__(self) -> None:
        self.refused = 0
        self.by_input: dict[str, int] = {}
        self._logged: set[tuple[str, str]] = set()

    def refuse(self, what: str, who: str) -> bool:
        """Count a refusal of ``what`` from ``who``; True when it is the first of that pair."""
        self.refused += 1
        self.by_input[what] = self.by_input.get(what, 0) + 1
        key = (what, who)
        if key in self._logged:
            return False
        if len(self._logged) < 4096:
            self._logged.add(key)
        return True


#: how long a message whose publisher discovery has not named yet waits for the name (s), and how
#: often the nodes look again (s)
DISCOVERY_HOLD_S = 2.0
HOLD_POLL_S = 0.02


@dataclass
class _Held:
    gid: bytes
    since: float
    message: Any


class HeldMessages:
    """Messages of control topics whose publisher the graph does not name yet, held in arrival
    order until it does (then taken or refused) or until ``hold_s`` has passed (refused).
    ``offer`` is called per message; ``poll`` from a timer. ``take(message)`` handles an accepted
    message, ``refuse(verdict)`` a refused one."""

    def __init__(self, gate: SourceGate, take: Callable[[Any], None], refuse: Callable[[SourceVerdict], None], *,
                 hold_s: float = 2.0, max_held: int = 256):
        self.gate = gate
        self.take = take
        self.refuse = refuse
        self.hold_s = float(hold_s)
        self.max_held = int(max_held)
        self._held: deque[_Held] = deque()
        self._timer: Any = None

    def poll_with_timer(self, node: Any, period: float = HOLD_POLL_S) -> None:
        """Poll from a timer of ``node`` that runs only while something is held (a timer that
        ran all the time would wake the node's executor ``1 / period`` times a second for
        nothing: each wake costs a wait-set round on the step path)."""
        self._timer = node.create_timer(period, self.poll)
        self._timer.cancel()

    def _hold(self, h: _Held) -> None:
        self._held.append(h)
        if self._timer is not None and self._timer.is_canceled():
            self._timer.reset()

    def __len__(self) -> int:
        return len(self._held)

    def offer(self, gid: bytes | None, message: Any) -> None:
        if self._held:   # keep the order: behind what is already held
            if len(self._held) >= self.max_held:
                self.refuse(SourceVerdict(False, "a publisher the ROS graph does not name (yet)", gid,
                                          f"{self.max_held} messages already wait for their publishers to be named"))
                return
            self._hold(_Held(b"" if gid is None else bytes(gid), self.gate.clock(), message))
            self.poll()
            return
        v = self.gate.check(gid)
        if v.allowed:
            self.take(message)
        elif v.pending:
            self._hold(_Held(bytes(gid), self.gate.clock(), message))
        else:
            self.refuse(v)

    def poll(self) -> None:
        """Decide what can be decided, in order: stop at the first message still unattributed."""
        while self._held:
            h = self._held[0]
            v = self.gate.check(h.gid or None)
            if v.pending and self.gate.clock() - h.since < self.hold_s:
                return
            self._held.popleft()
            if v.allowed:
                self.take(h.message)
            elif v.pending:    # waited hold_s for a name that never came: say so, not "(yet)"
                self.refuse(SourceVerdict(False, f"a publisher the ROS graph still did not name after "
                                          f"{self.hold_s:g} s", v.gid, "so it cannot be a source (one that "
                                          "published and left at once, or discovery slower than the wait)"))
            else:
                self.refuse(v)
        if self._timer is not None and not self._held:
            self._timer.cancel()
