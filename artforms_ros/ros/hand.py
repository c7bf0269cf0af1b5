"""The hand as a message: Point, PointStamped or PoseStamped -> (x, y), and back.

PRIM and TASK need the observed hand. servo_sim publishes a ``geometry_msgs/Point``; a motion
capture system publishes ``PointStamped`` or ``PoseStamped``; ``hand_fk`` publishes any of the
three (its ``hand_type``). :func:`hand_xy` reads every one of them (and the rosbags-deserialised
equivalents, which have the same fields), so one subscription type setting covers them:

    from artforms_ros.ros.hand import hand_message_type, hand_xy
    sub = node.create_subscription(hand_message_type(kind), "hand_position", cb, qos)
    def cb(msg): x, y = hand_xy(msg)

``kind`` is one of :data:`HAND_TYPES` (``point``, ``point_stamped``, ``pose_stamped``). The
orientation of a pose is ignored; z is ignored (the arm is planar). ROS-free: the message classes
are imported only by :func:`hand_message_type` / :func:`hand_message`.
"""

from __future__ import annotations

from typing import Any

from artforms_ros.core.params import Change, ParamSpec

__all__ = ["HAND_TYPES", "HAND_TYPE_PARAM", "hand_xy", "hand_message_type", "hand_message"]

#: hand message kinds -> ROS message type names
HAND_TYPES: dict[str, str] = {
    "point": "geometry_msgs/msg/Point",
    "point_stamped": "geometry_msgs/msg/PointStamped",
    "pose_stamped": "geometry_msgs/msg/PoseStamped",
}
#: the hand's message type as a node parameter: one spec for every node that reads or writes the hand
HAND_TYPE_PARAM = ParamSpec("hand_type", "point", "str", "message type of the hand topic: geometry_msgs Point "
                            "(servo_sim), PointStamped or PoseStamped (a motion-capture system, hand_fk); z and "
                            "orientation are ignored", choices=tuple(HAND_TYPES), change=Change.READ_ONLY)

# the fields that lead from a message to its position, tried in order
_PATHS = (("x",), ("point",), ("pose", "position"), ("position",), ("pose", "pose", "position"),
          ("transform", "translation"))


def hand_xy(msg: Any) -> tuple[float, float]:
    """(x, y) of a Point, PointStamped, PoseStamped (also Pose, PoseWithCovarianceStamped,
    TransformStamped). Values are returned as they are (check finiteness yourself); a message
    without a position raises TypeError naming its type."""
    for path in _PATHS:
        obj = msg
        try:
            if path != ("x",):
                for attr in path:
                    obj = getattr(obj, attr)
            return float(obj.x), float(obj.y)
        except AttributeError:
            continue
    raise TypeError(f"a {type(msg).__name__} message holds no hand position (expected one of "
                    f"{sorted(HAND_TYPES.values())})")


def _check_kind(kind: str) -> str:
    if kind not in HAND_TYPES:
        from artforms_ros.core.errors import ConfigError

        raise ConfigError(f"hand message type {kind!r} is not one of {list(HAND_TYPES)}")
    return kind


def hand_message_type(kind: str = "point"):
    """The rclpy message class of a hand kind (imports geometry_msgs)."""
    from geometry_msgs import msg as g

    return {"point": g.Point, "point_stamped": g.PointStamped, "pose_stamped": g.PoseStamped}[_check_kind(kind)]


def hand_message(kind: str, x: float, y: float, frame_id: str = "", stamp: Any = None):
    """A hand message of ``kind`` at (x, y, 0); stamped kinds get ``frame_id`` and ``stamp``
    (a builtin_interfaces/Time; None leaves it zero). A pose has the identity orientation."""
    cls = hand_message_type(kind)
    m = cls()
    if kind == "point":
        m.x, m.y, m.z = float(x), float(y), 0.0
        return m
    m.header.frame_id = frame_id
    if stamp is not None:
        m.header.stamp = stamp
    if kind == "point_stamped":
        m.point.x, m.point.y = float(x), float(y)
    else:
        m.pose.position.x, m.pose.position.y = float(x), float(y)
        m.pose.orientation.w = 1.0
    return m
