"""The runtime topic contract of the hierarchy, as plain data (no ROS import).

One home for what the nodes, the recorder, the bag tools and the tests must agree on: topic
names, message types, the QoS each side uses, diagnostic status names and the values of the
``state`` key. The rclpy side (QoSProfile objects, the diagnostics hardware_id) is built from
this data in :mod:`artforms_ros.ros.ros_contract`; :mod:`artforms_ros.bags` writes the offered
profiles into a bag's metadata in rosbag2's form (:meth:`QosSpec.rosbag2`).

Conventions (as ros2_control and the ROS tools expect them):

* ``joint_states`` is *published* reliable (as ``joint_state_broadcaster`` does) and
  *subscribed* best effort: a best-effort subscription matches reliable and best-effort
  publishers alike, so a driver of either kind is heard.
* diagnostics go to the absolute ``/diagnostics`` (where aggregators listen); each status
  carries the publishing node's fully qualified name as ``hardware_id``, so two arms in two
  namespaces stay apart.
* ``/clock`` is absolute too; it is recorded when someone publishes it (a bag without
  simulated time gets no empty ``/clock`` topic).
* every other name is relative, so a namespace holds one arm.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any, Iterable

from artforms_ros.core.errors import ArtformsError

__all__ = ["QosSpec", "QOS_PROFILES", "TopicSpec", "TOPICS", "CONTRACT_TOPICS", "ContractError", "topic",
           "contract_topics", "qos_spec", "recorded_topics", "StatusKind", "SegmentState", "KEY_STATE", "KEY_SEQ", "status_name", "split_status_name",
           "DIAGNOSTICS_TOPIC", "CLOCK_TOPIC", "PRIM_NODE_NAME", "CHECK_DRIVER_NODE_NAME", "DEFAULT_COMMAND_SOURCES",
           "TASK_NODE_NAME", "TOOL_NODE_NAME", "DEFAULT_CONTROL_SOURCES"]


class ContractError(ArtformsError, KeyError):
    """A topic or QoS profile name that is not part of the contract (the message lists the known ones)."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0]) if self.args else ""


@dataclass(frozen=True)
class QosSpec:
    """A QoS profile as plain data (rmw defaults for everything not listed: infinite deadline,
    lifespan and lease, automatic liveliness)."""

    depth: int
    reliable: bool
    transient_local: bool = False

    def rosbag2(self, depth: int | None = None) -> dict[str, Any]:
        """The profile in rosbag2's metadata form (version 9); durations 0/0 mean unspecified."""
        zero = {"sec": 0, "nsec": 0}
        return {"history": "keep_last", "depth": int(self.depth if depth is None else depth),
                "reliability": "reliable" if self.reliable else "best_effort",
                "durability": "transient_local" if self.transient_local else "volatile",
                "deadline": dict(zero), "lifespan": dict(zero), "liveliness": "automatic",
                "liveliness_lease_duration": dict(zero), "avoid_ros_namespace_conventions": False}


#: Named QoS profiles.
QOS_PROFILES: dict[str, QosSpec] = {
    # a late joiner gets the last sample (the current target, the obstacle set)
    "latched": QosSpec(depth=1, reliable=True, transient_local=True),
    # events, commands and states that must not be lost in normal operation
    "reliable": QosSpec(depth=10, reliable=True),
    # high-rate measurements: newest wins; as a subscription it matches both kinds of publisher
    "sensor_data": QosSpec(depth=10, reliable=False),
    # /clock, as rclcpp's ClockQoS
    "clock": QosSpec(depth=1, reliable=False),
}


@dataclass(frozen=True)
class TopicSpec:
    """One contract topic. ``name`` is what nodes pass to create_publisher / create_subscription
    (relative names resolve in the node's namespace). ``publisher_qos`` is what the contract's
    publishers offer (and what a bag's metadata records), ``subscriber_qos`` what its subscribers
    request. ``record``: part of a default recording; ``optional``: recorded only once a
    publisher exists (the bag gets no empty topic)."""

    name: str
    msgtype: str
    publisher_qos: str
    subscriber_qos: str
    record: bool = True
    optional: bool = False

    @property
    def offered(self) -> QosSpec:
        return QOS_PROFILES[self.publisher_qos]

    @property
    def requested(self) -> QosSpec:
        return QOS_PROFILES[self.subscriber_qos]


DIAGNOSTICS_TOPIC = "/diagnostics"
CLOCK_TOPIC = "/clock"

#: PRIM's node name (TASK's ``prim_node`` default; the command source of SERVO and the bridge)
PRIM_NODE_NAME = "artforms_prim"
#: the node ``artforms check-driver`` drives a driver with
CHECK_DRIVER_NODE_NAME = "artforms_check_driver"
#: whose ``joint_command`` the command consumers (servo_sim, joint_command_bridge) execute by
#: default: node names relative to the consumer's namespace (artforms_ros/ros/command_sources.py)
DEFAULT_COMMAND_SOURCES = (PRIM_NODE_NAME, CHECK_DRIVER_NODE_NAME)
#: TASK's node name (task_sim)
TASK_NODE_NAME = "task_sim"
#: the node of the tools ``artforms`` starts to call a node's services or set its parameters
#: (``artforms call``, ``artforms param``)
TOOL_NODE_NAME = "artforms_tool"
#: whose targets, obstacles, service calls and parameter writes a node accepts by default
#: (``control_sources``): the run's own TASK and the ``artforms`` tools, relative to the node's namespace
DEFAULT_CONTROL_SOURCES = (TASK_NODE_NAME, TOOL_NODE_NAME)

#: The topic contract, by key (the relative name without a leading slash).
TOPICS: dict[str, TopicSpec] = {t.name.lstrip("/"): t for t in (
    TopicSpec("target", "geometry_msgs/msg/Point", "latched", "latched"),
    # TASK offers depth = number of obstacles; subscribers ask for a depth of their own
    TopicSpec("obstacle", "geometry_msgs/msg/Point", "latched", "latched"),
    TopicSpec("joint_command", "sensor_msgs/msg/JointState", "reliable", "reliable"),
    TopicSpec("joint_states", "sensor_msgs/msg/JointState", "reliable", "sensor_data"),
    TopicSpec("hand_position", "geometry_msgs/msg/Point", "sensor_data", "sensor_data"),
    TopicSpec("contact", "geometry_msgs/msg/Point", "reliable", "reliable"),
    TopicSpec(DIAGNOSTICS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", "reliable", "reliable"),
    TopicSpec("markers", "visualization_msgs/msg/MarkerArray", "reliable", "reliable"),
    TopicSpec(CLOCK_TOPIC, "rosgraph_msgs/msg/Clock", "clock", "clock", optional=True),
)}

#: name -> (message type, offered QoS profile name), the form a bag writer takes.
CONTRACT_TOPICS: dict[str, tuple[str, str]] = {t.name: (t.msgtype, t.publisher_qos) for t in TOPICS.values()}


def topic(name: str) -> TopicSpec:
    """The contract entry of ``name`` ('joint_states', '/diagnostics', 'diagnostics', '/clock'...);
    ContractError naming the known topics otherwise."""
    spec = TOPICS.get(name.lstrip("/"))
    if spec is None:
        raise ContractError(f"topic {name!r} is not in the topic contract; known: {sorted(CONTRACT_TOPICS)}")
    return spec


def contract_topics(names: Iterable[str] | None = None) -> dict[str, tuple[str, str]]:
    """``{name: (msgtype, offered QoS name)}`` for ``names`` (default: every recorded topic that
    is not optional, i.e. what a run always has). A given name is kept as given; unknown names
    raise ContractError."""
    if names is None:
        return {t.name: (t.msgtype, t.publisher_qos) for t in TOPICS.values() if t.record and not t.optional}
    out = {}
    for name in names:
        spec = topic(name)
        out[name] = (spec.msgtype, spec.publisher_qos)
    return out


def qos_spec(name: str) -> QosSpec:
    """The named QoS profile; ContractError naming the known ones otherwise."""
    try:
        return QOS_PROFILES[name]
    except KeyError:
        raise ContractError(f"unknown QoS profile name {name!r}; known: {sorted(QOS_PROFILES)}") from None


def recorded_topics() -> list[str]:
    """The names a default recording subscribes to (optional ones included)."""
    return [t.name for t in TOPICS.values() if t.record]


class StatusKind(str, enum.Enum):
    """The ``what`` of a diagnostic status named ``"<node>: <what>"``."""

    HEALTH = "health"        # periodic counters of every node
    SEGMENT = "segment"      # PRIM: one path segment ended (key ``state``: a SegmentState)
    TARGET = "target"        # PRIM: a target was accepted (``state = accepted``, ``seq``) or refused (``rejected``)
    PROGRESS = "progress"    # TASK: segments reached / failed so far (keys segments, of, reached, failed, elapsed_s)
    READY = "ready"          # the recorder of ``artforms run``: ``state = recording`` | ``matched``


class SegmentState(str, enum.Enum):
    """Values of the ``state`` key in PRIM's segment and target statuses."""

    COMPLETED = "completed"
    FAILED = "failed"
    ABANDONED = "abandoned"
    REJECTED = "rejected"
    ACCEPTED = "accepted"    # target statuses: PRIM took the target with sequence number ``seq``


#: status keys with a meaning of their own: the state (a SegmentState) and the target's sequence
#: number (TASK numbers its targets 1, 2, ... in the target Point's z; PRIM echoes it)
KEY_STATE = "state"
KEY_SEQ = "seq"


def status_name(node_name: str, kind: StatusKind | str) -> str:
    """``"<node>: <kind>"``, the DiagnosticStatus name the nodes use."""
    return f"{node_name}: {StatusKind(kind).value}"


def split_status_name(name: str) -> tuple[str, str]:
    """``"artforms_prim: segment"`` -> ``("artforms_prim", "segment")``; ``("", name)`` without a colon."""
    node, sep, kind = name.partition(": ")
    return (node, kind) if sep else ("", name)
