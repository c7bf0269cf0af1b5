"""bags.messages: message types named either way, the builders round-trip through CDR, and a bad
type or bad bytes are named errors."""

import pytest

from artforms_ros.bags.errors import BagFormatError, MessageDecodeError
from artforms_ros.bags.messages import (clock, deserialize, joint_state, msg_class, normalize_msgtype, point_stamped,
                                        pose_stamped, serialize)


def test_a_type_is_named_with_or_without_msg_and_an_unknown_one_is_refused():
    assert normalize_msgtype("geometry_msgs/Point") == normalize_msgtype(" geometry_msgs/msg/Point ") \
        == "geometry_msgs/msg/Point"
    for bad in ("Point", "a/b/c/d", "geometry_msgs//Point"):
        with pytest.raises(BagFormatError, match="pkg/msg/Name"):
            normalize_msgtype(bad)
    with pytest.raises(BagFormatError, match="not known"):
        msg_class("no_such_pkg/msg/Thing")


def test_the_builders_round_trip_through_cdr():
    js = joint_state(["a", "b"], [0.5, -1.0], [0.1, 0.2], stamp_ns=1_500_000_001)
    back = deserialize(serialize(js), "sensor_msgs/msg/JointState")
    assert list(back.name) == ["a", "b"] and list(back.position) == [0.5, -1.0] and list(back.velocity) == [0.1, 0.2]
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (1, 500_000_001)
    ps = deserialize(serialize(point_stamped(1.0, 2.0, 3.0, stamp_ns=7, frame_id="base")),
                     "geometry_msgs/PointStamped")
    assert (ps.point.x, ps.point.y, ps.point.z, ps.header.frame_id, ps.header.stamp.nanosec) == (1.0, 2.0, 3.0, "base", 7)
    pose = deserialize(serialize(pose_stamped(4.0, 5.0)), "geometry_msgs/msg/PoseStamped")
    assert (pose.pose.position.x, pose.pose.position.y, pose.pose.orientation.w) == (4.0, 5.0, 1.0)
    c = deserialize(serialize(clock(3_000_000_000)), "rosgraph_msgs/msg/Clock")
    assert c.clock.sec == 3


def test_bytes_that_are_not_the_type_are_a_decode_error_naming_it():
    with pytest.raises(MessageDecodeError, match="sensor_msgs/msg/JointState"):
        deserialize(b"\x00\x01\x00\x00\x05", "sensor_msgs/JointState")
