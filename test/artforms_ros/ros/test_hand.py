"""artforms_ros.ros.hand: a hand from Point, PointStamped, PoseStamped (rclpy or rosbags messages)."""

from types import SimpleNamespace as NS

import pytest

from artforms_ros.core.errors import ConfigError
from artforms_ros.ros.hand import HAND_TYPES, hand_message, hand_message_type, hand_xy


def test_hand_xy_reads_every_shape_of_position_message():
    p = NS(x=1.5, y=-2.0, z=9.0)
    assert hand_xy(p) == (1.5, -2.0)
    assert hand_xy(NS(header=NS(), point=p)) == (1.5, -2.0)                                  # PointStamped
    assert hand_xy(NS(header=NS(), pose=NS(position=p, orientation=NS(w=1.0)))) == (1.5, -2.0)  # PoseStamped
    assert hand_xy(NS(position=p, orientation=NS())) == (1.5, -2.0)                           # Pose
    assert hand_xy(NS(pose=NS(pose=NS(position=p), covariance=[]))) == (1.5, -2.0)            # ...WithCovariance
    assert hand_xy(NS(transform=NS(translation=p))) == (1.5, -2.0)                            # TransformStamped
    with pytest.raises(TypeError, match="holds no hand position"):
        hand_xy(NS(data=[1.0, 2.0]))


def test_hand_messages_round_trip():
    pytest.importorskip("geometry_msgs")
    for kind in HAND_TYPES:
        m = hand_message(kind, 3.0, 4.0, "base")
        assert type(m) is hand_message_type(kind)
        assert hand_xy(m) == (3.0, 4.0)
        if kind != "point":
            assert m.header.frame_id == "base"
    with pytest.raises(ConfigError, match="not one of"):
        hand_message_type("twist")
