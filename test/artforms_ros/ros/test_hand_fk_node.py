"""ros.hand_fk_node: the hand computed from a robot's joint_states (its joint names, a zero-is-straight
mapping) as Point or PointStamped with the sample's stamp and the frame asked for; joint_states it
cannot use are refused and counted while it keeps publishing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ros_testing import NodeHarness

from geometry_msgs.msg import Point, PointStamped  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from artforms_ros.core.arm import _fk  # noqa: E402
from artforms_ros.ros.hand_fk_node import HandFkNode  # noqa: E402
from artforms_ros.ros.ros_contract import qos  # noqa: E402

NAMES = ["shoulder", "elbow", "wrist"]
CFG = "artforms:\n  joint_offsets_deg: [0.0, 180.0, 180.0]   # zero = straight\n  targets: [[0.0, 25.0]]\n"
LINKS = np.array([10.0, 12.0, 15.0])


def _js(names, pos, stamp_ns=0):
    m = JointState()
    m.name = list(names)
    m.position = [float(p) for p in pos]
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return m


@pytest.mark.parametrize("kind, cls", [("point", Point), ("point_stamped", PointStamped)])
def test_the_hand_is_the_planners_fk_of_the_mapped_posture(ros_context, tmp_path, kind, cls):
    cfg = tmp_path / "arm.yaml"
    cfg.write_text(CFG)
    with NodeHarness(ros_context, tmp_path) as h:
        node = h.add(HandFkNode(context=ros_context, parameter_overrides=h.params(
            config_file=str(cfg), joint_names=NAMES, hand_type=kind, frame_id="arm_base")))
        got: list = []
        h.probe.create_subscription(cls, "hand_position", got.append, qos("hand_position", 50))
        pub = h.probe.create_publisher(JointState, "joint_states", qos("joint_states"))
        robot = np.radians([90.0, -60.0, -30.0])           # the robot's angles: zero is straight
        # sent in another order than the configured one: taken by name
        assert h.spin_until(lambda: (pub.publish(_js(NAMES[::-1], robot[::-1], 2_000_000_123)), bool(got))[1])
        planner = robot + np.radians([0.0, 180.0, 180.0])
        x, y = _fk(planner, LINKS)
        p = got[-1] if kind == "point" else got[-1].point
        assert (p.x, p.y) == pytest.approx((x, y), abs=1e-9)
        if kind == "point_stamped":
            assert got[-1].header.frame_id == "arm_base"
            assert (got[-1].header.stamp.sec, got[-1].header.stamp.nanosec) == (2, 123)
        h.spin_for(0.3)                                        # the good samples sent until one came back
        n = node.counts["published"]
        for bad in (_js(NAMES, [math.nan, 0.0, 0.0]), _js(NAMES[:2], [0.0, 0.0]), _js(["a", "b", "c"], [0, 0, 0])):
            pub.publish(bad)
            h.spin_for(0.05)
        assert h.spin_until(lambda: node.filter.rejected_total >= 3), node.health()
        assert node.counts["published"] == n                  # nothing published from what it refused
        assert h.spin_until(lambda: (pub.publish(_js(NAMES, robot)), node.counts["published"] > n)[1])
