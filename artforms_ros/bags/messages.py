"""ROS 2 message types without ROS: the rosbags typestore (ROS 2 Jazzy definitions), CDR
serialization and builders of the messages the contract uses."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from artforms_ros.bags.errors import BagFormatError, MessageDecodeError

__all__ = ["typestore", "fresh_typestore", "normalize_msgtype", "msg_class", "serialize", "deserialize",
           "register_definition", "time_msg", "header", "point", "point_stamped", "pose_stamped", "joint_state",
           "clock"]

_TYPESTORE = None


def fresh_typestore():
    """A new rosbags typestore with the ROS 2 Jazzy message definitions."""
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def typestore():
    """The shared rosbags typestore (ROS 2 Jazzy message definitions)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = fresh_typestore()
    return _TYPESTORE


def normalize_msgtype(msgtype: str) -> str:
    """'geometry_msgs/Point' or 'geometry_msgs/msg/Point' -> 'geometry_msgs/msg/Point'."""
    parts = msgtype.strip().split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise BagFormatError(f"message type {msgtype!r} is not of the form pkg/msg/Name")
    return "/".join(parts)


def msg_class(msgtype: str):
    """The rosbags dataclass of ``msgtype``."""
    msgtype = normalize_msgtype(msgtype)
    try:
        return typestore().types[msgtype]
    except KeyError:
        raise BagFormatError(f"message type {msgtype!r} is not known to the rosbags typestore") from None


def serialize(msg: Any, msgtype: str | None = None) -> bytes:
    """CDR bytes of a rosbags message object (as rclpy's serialize_message would give)."""
    msgtype = normalize_msgtype(msgtype or msg.__msgtype__)
    return bytes(typestore().serialize_cdr(msg, msgtype))


def deserialize(data: bytes | memoryview, msgtype: str) -> Any:
    """Decode CDR bytes into a rosbags message object."""
    msgtype = normalize_msgtype(msgtype)
    try:
        return typestore().deserialize_cdr(data, msgtype)
    except Exception as exc:  # rosbags raises several types for bad data
        raise MessageDecodeError(f"cannot decode {len(data)} bytes as {msgtype}: {exc}") from exc


def register_definition(store, name: str, encoding: str, text: str) -> None:
    """Teach ``store`` the type ``name`` from a definition a bag carries (ros2msg or ros2idl)."""
    if name in store.fielddefs:
        return
    from rosbags.typesys import get_types_from_idl, get_types_from_msg
    try:
        if encoding in ("ros2msg", "msg", ""):
            store.register(get_types_from_msg(text, name))
        elif encoding in ("ros2idl", "idl"):
            sep = "=" * 80 + "\n"
            typs: dict = {}
            for part in (text.split(sep)[1:] if text.startswith(sep + "IDL: ") else [text]):
                typs.update(get_types_from_idl(part.split("\n", 1)[1] if part.startswith("IDL: ") else part))
            store.register(typs)
        else:
            raise BagFormatError(f"type {name}: unsupported schema encoding {encoding!r}")
    except BagFormatError:
        raise
    except Exception as exc:
        raise BagFormatError(f"cannot use the embedded definition of {name}: {exc}") from exc


def time_msg(stamp_ns: int = 0):
    """builtin_interfaces/Time from integer nanoseconds."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return msg_class("builtin_interfaces/msg/Time")(sec=sec, nanosec=nsec)


def header(stamp_ns: int = 0, frame_id: str = ""):
    return msg_class("std_msgs/msg/Header")(stamp=time_msg(stamp_ns), frame_id=frame_id)


def point(x: float = 0.0, y: float = 0.0, z: float = 0.0):
    """geometry_msgs/Point."""
    return msg_class("geometry_msgs/msg/Point")(x=float(x), y=float(y), z=float(z))


def point_stamped(x: float = 0.0, y: float = 0.0, z: float = 0.0, stamp_ns: int = 0, frame_id: str = ""):
    """geometry_msgs/PointStamped."""
    return msg_class("geometry_msgs/msg/PointStamped")(header=header(stamp_ns, frame_id), point=point(x, y, z))


def pose_stamped(x: float = 0.0, y: float = 0.0, z: float = 0.0, stamp_ns: int = 0, frame_id: str = ""):
    """geometry_msgs/PoseStamped at (x, y, z) with the identity orientation."""
    q = msg_class("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=0.0, w=1.0)
    pose = msg_class("geometry_msgs/msg/Pose")(position=point(x, y, z), orientation=q)
    return msg_class("geometry_msgs/msg/PoseStamped")(header=header(stamp_ns, frame_id), pose=pose)


def joint_state(names: Sequence[str] = (), position: Sequence[float] = (), velocity: Sequence[float] = (),
                effort: Sequence[float] = (), stamp_ns: int = 0, frame_id: str = ""):
    """sensor_msgs/JointState (arrays as float64; empty velocity/effort allowed as in ROS)."""
    return msg_class("sensor_msgs/msg/JointState")(
        header=header(stamp_ns, frame_id), name=[str(n) for n in names],
        position=np.ascontiguousarray(position, dtype=np.float64).reshape(-1),
        velocity=np.ascontiguousarray(velocity, dtype=np.float64).reshape(-1),
        effort=np.ascontiguousarray(effort, dtype=np.float64).reshape(-1))


def clock(stamp_ns: int):
    """rosgraph_msgs/Clock."""
    return msg_class("rosgraph_msgs/msg/Clock")(clock=time_msg(stamp_ns))
