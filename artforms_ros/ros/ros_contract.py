"""The rclpy side of the topic contract (:mod:`artforms_ros.core.contract`): QoSProfile objects, the
diagnostics hardware_id and a node's health status. The only place that turns the contract's plain QoS data into rclpy
objects; nodes, the recorder, check_driver and the tests build their profiles here.
"""

from __future__ import annotations

from typing import Any, Sequence

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from artforms_ros.core.contract import DIAGNOSTICS_TOPIC, QosSpec, StatusKind, qos_spec, status_name, topic

__all__ = ["qos_profile", "publisher_qos", "subscription_qos", "qos", "rosbag2_qos", "offered_qos_profiles",
           "hardware_id", "publish_health", "health_timer", "safe_publish", "message_class", "contract_topics",
           "DIAGNOSTICS_TOPIC"]


def message_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Name``."""
    import importlib

    pkg, sub, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{sub}"), name)


def contract_topics(node: Any, names: Sequence[str], hand_type: str) -> dict[str, Any]:
    """The contract's TopicSpec of each of ``names``, keyed by the name ``node`` resolves it to
    (relative names in its namespace; the contract's global ones as the contract has them), with
    ``hand_position`` of the run's ``hand_type``. Raises ContractError for a name the contract
    does not have."""
    from dataclasses import replace

    from artforms_ros.ros.hand import HAND_TYPES

    out: dict[str, Any] = {}
    for name in names:
        spec = topic(name)
        if spec.name == "hand_position":   # the hand's type is the run's (hand_type), not always Point
            spec = replace(spec, msgtype=HAND_TYPES[str(hand_type)])
        full = node.resolve_topic_name(name if name.startswith("/") or not spec.name.startswith("/") else spec.name)
        out[full] = spec
    return out


def safe_publish(pub: Any, msg: Any, counter: dict | None = None, key: str = "publish_errors") -> bool:
    """publish(); an RCLError (flood, shutdown) is counted in ``counter[key]`` and swallowed
    (docs/architecture.md: ``publish()`` can raise under flood; never fatal)."""
    try:
        pub.publish(msg)
        return True
    except Exception:  # rclpy._rclpy_pybind11.RCLError and friends
        if counter is not None:
            counter[key] = counter.get(key, 0) + 1
        return False


def qos_profile(name: str | QosSpec, depth: int | None = None) -> QoSProfile:
    """The QoSProfile of a named contract profile ('latched', 'reliable', 'sensor_data', 'clock')
    or of a QosSpec; ``depth`` overrides the profile's history depth (at least 1)."""
    spec = name if isinstance(name, QosSpec) else qos_spec(name)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(1, int(spec.depth if depth is None else depth)),
        reliability=ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local else DurabilityPolicy.VOLATILE,
    )


def publisher_qos(name: str, depth: int | None = None) -> QoSProfile:
    """What a publisher of contract topic ``name`` offers (``joint_states``: reliable)."""
    return qos_profile(topic(name).offered, depth)


def subscription_qos(name: str, depth: int | None = None) -> QoSProfile:
    """What a subscriber of contract topic ``name`` requests (``joint_states``: best effort, which
    matches reliable and best-effort publishers)."""
    return qos_profile(topic(name).requested, depth)


#: The profile for either side where both sides use the same one (every topic but joint_states).
qos = subscription_qos


def rosbag2_qos(profile: QoSProfile) -> dict[str, Any]:
    """An rclpy QoSProfile in rosbag2's metadata form (version 9, as QosSpec.rosbag2): policies
    by their lower-case names, durations as sec/nsec (an endpoint's unset duration is reported
    as infinite, 9223372036 s 854775807 ns, and recorded so, as rosbag2 does)."""
    def dur(d: Any) -> dict[str, int]:
        ns = int(d.nanoseconds)
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}

    return {"history": profile.history.name.lower(), "depth": int(profile.depth),
            "reliability": profile.reliability.name.lower(), "durability": profile.durability.name.lower(),
            "deadline": dur(profile.deadline), "lifespan": dur(profile.lifespan),
            "liveliness": profile.liveliness.name.lower(),
            "liveliness_lease_duration": dur(profile.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions)}


def offered_qos_profiles(node: Any, topic_name: str) -> list[dict[str, Any]]:
    """What the publishers of ``topic_name`` that ``node`` has discovered offer, one rosbag2
    dict each (what ``ros2 bag record`` writes as ``offered_qos_profiles``); [] when none is
    known yet. DDS discovery carries reliability, durability, deadline, lifespan and liveliness
    but not the writer's history: that is reported as ``unknown`` with depth 0."""
    try:
        infos = node.get_publishers_info_by_topic(topic_name)
    except Exception:   # the context is shutting down: nothing is known any more
        return []
    return [rosbag2_qos(i.qos_profile) for i in infos]


def hardware_id(node: Any) -> str:
    """The ``hardware_id`` of a node's DiagnosticStatus: its fully qualified name
    (namespace + name, e.g. ``/arm_left/artforms_prim``), unique per arm on one domain."""
    return str(node.get_fully_qualified_name())


def publish_health(node: Any, pub: Any, values: Any, counts: dict[str, int] | None = None, level: int = 0,
                   message: str = "") -> bool:
    """Publish ``node``'s periodic health status (``"<node>: health"``, StatusKind.HEALTH, with
    ``values`` as its key/values) on ``pub``, a /diagnostics publisher; False when the publish
    failed (counted in ``counts``, see :func:`safe_publish`)."""
    from artforms_ros.ros.diagnostics import diag_array, diag_status

    status = diag_status(status_name(node.get_name(), StatusKind.HEALTH), values, level, message, hardware_id(node))
    return safe_publish(pub, diag_array(node, [status]), counts)


def health_timer(node: Any, pub: Any, period_param: str = "diagnostics_period") -> Any:
    """A timer that publishes ``node.health()`` (failures counted in ``node.counts``) as the
    node's health status on ``pub`` every ``node.p[period_param]`` seconds. It reads the period
    again after each status, so a run-time change of the parameter takes effect from the next one."""
    def tick() -> None:
        publish_health(node, pub, node.health(), node.counts)
        period_ns = int(float(node.p[period_param]) * 1e9)
        if timer.timer_period_ns != period_ns:
            timer.timer_period_ns = period_ns

    timer = node.create_timer(float(node.p[period_param]), tick)
    return timer
