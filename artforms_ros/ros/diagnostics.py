"""The typed side of ``/diagnostics``: a DiagnosticArray as :class:`Status` records (node, kind,
state, values; :func:`read_statuses`, ROS-free) so TASK and the launcher act on named fields,
never on log text; the message builders :func:`diag_status` and :func:`diag_array`; the ``ready``
status of a node that must hear the run from its first step (:func:`announce_ready`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from artforms_ros.core.contract import KEY_SEQ, KEY_STATE, split_status_name

__all__ = ["Status", "read_statuses", "diag_status", "diag_array", "announce_ready", "MATCHED"]

#: the ``ready`` state of a node whose every ``ready_topics`` subscription has a matched publisher
MATCHED = "matched"


def diag_status(name: str, values: Mapping[str, Any], level: int = 0, message: str = "", hardware_id: str = ""):
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    s = DiagnosticStatus()
    s.level = bytes([int(level)])
    s.name = name
    s.message = message
    s.hardware_id = hardware_id
    s.values = [KeyValue(key=str(k), value=(f"{v:.6g}" if isinstance(v, float) else str(v)))
                for k, v in values.items()]
    return s


def diag_array(node, statuses: Sequence[Any]):
    """The DiagnosticArray of ``statuses``, stamped now; a status without a ``hardware_id`` gets
    the node's (ros_contract.hardware_id: namespace + name)."""
    from diagnostic_msgs.msg import DiagnosticArray

    from artforms_ros.ros.ros_contract import hardware_id

    for s in statuses:
        if not s.hardware_id:
            s.hardware_id = hardware_id(node)
    a = DiagnosticArray()
    a.header.stamp = node.get_clock().now().to_msg()
    a.status = list(statuses)
    return a


def announce_ready(node, subscriptions: Sequence[Any], topics: Sequence[str], waiting: str) -> Any:
    """A ``ready`` status of ``node`` on ``/diagnostics`` every 0.5 s: state ``waiting`` until each
    of its ``subscriptions`` on ``topics`` (relative names resolve in its namespace) has a matched
    publisher, then ``matched`` (:data:`MATCHED`, said once in the log too). ``artforms run``
    waits for it before TASK starts (the recorder, the Foxglove relay). Returns the node's timer
    that does it (None for ``topics`` empty: no status). ValueError naming the subscribed topics
    when one of ``topics`` is not among them."""
    import time

    from diagnostic_msgs.msg import DiagnosticArray

    from artforms_ros.core.contract import DIAGNOSTICS_TOPIC, StatusKind, status_name
    from artforms_ros.ros.ros_contract import hardware_id, qos, safe_publish

    if not topics:
        return None
    want = {node.resolve_topic_name(t) for t in topics}
    have = {s.topic_name for s in subscriptions}
    if want - have:
        raise ValueError(f"'ready_topics': {sorted(want - have)} are not subscribed (topics: {sorted(have)})")
    subs = [s for s in subscriptions if s.topic_name in want]
    pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos(DIAGNOSTICS_TOPIC))
    state = {"matched": False, "next": 0.0}

    def check() -> None:
        now = time.monotonic()
        if not state["matched"] and all(s.get_publisher_count() > 0 for s in subs):
            state["matched"] = True
            state["next"] = 0.0
            node.get_logger().info(f"matched publishers on {sorted(want)}")
        if now >= state["next"]:
            state["next"] = now + 0.5
            st = diag_status(status_name(node.get_name(), StatusKind.READY),
                             {KEY_STATE: MATCHED if state["matched"] else waiting}, hardware_id=hardware_id(node))
            safe_publish(pub, diag_array(node, [st]))

    return node.create_timer(0.05, check)


@dataclass(frozen=True)
class Status:
    """One DiagnosticStatus of the contract (named ``"<node>: <kind>"``), typed."""

    node: str
    kind: str
    level: int
    message: str
    values: Mapping[str, str]
    hardware_id: str = ""     # the publishing node's fully qualified name (contract convention)

    @property
    def state(self) -> str:
        return self.values.get(KEY_STATE, "")

    def number(self, key: str, default: float = math.nan) -> float:
        """A numeric value (``default`` when missing or not a number)."""
        try:
            return float(self.values[key])
        except (KeyError, ValueError):
            return default

    @property
    def seq(self) -> float:
        return self.number(KEY_SEQ, 0.0)


def read_statuses(msg: Any) -> list[Status]:
    """The statuses of a DiagnosticArray as :class:`Status` records."""
    out = []
    for s in msg.status:
        node, kind = split_status_name(s.name)
        level = s.level[0] if isinstance(s.level, (bytes, bytearray)) else int(s.level)
        out.append(Status(node=node, kind=kind, level=int(level), message=s.message,
                          values={kv.key: kv.value for kv in s.values}, hardware_id=s.hardware_id))
    return out
