"""ros.ros_contract: the named QoS profiles as rclpy profiles, the contract's topics resolved in a
namespace with the run's hand type, and a publish that raises counted instead of raised."""

import pytest
from ros_testing import NodeHarness

from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy  # noqa: E402

from artforms_ros.ros.ros_contract import contract_topics, message_class, qos_profile, safe_publish  # noqa: E402


def test_the_named_profiles_and_a_depth_override():
    latched = qos_profile("latched")
    assert latched.durability == DurabilityPolicy.TRANSIENT_LOCAL and latched.reliability == ReliabilityPolicy.RELIABLE
    assert qos_profile("sensor_data").reliability == ReliabilityPolicy.BEST_EFFORT
    assert qos_profile("reliable", 0).depth == 1 and qos_profile("reliable", 50).depth == 50


def test_contract_topics_resolve_in_the_namespace_with_the_runs_hand_type(ros_context, tmp_path):
    with NodeHarness(ros_context, tmp_path) as h:
        node = h.add(Node("probe2", namespace="/arm_left", context=ros_context))
        t = contract_topics(node, ["joint_states", "hand_position"], "point_stamped")
    assert set(t) == {"/arm_left/joint_states", "/arm_left/hand_position"}
    assert t["/arm_left/hand_position"].msgtype == "geometry_msgs/msg/PointStamped"
    assert message_class(t["/arm_left/joint_states"].msgtype).__name__ == "JointState"
    with pytest.raises(Exception, match="nope"):
        contract_topics(node, ["nope"], "point")


def test_a_publish_that_raises_is_counted_not_raised():
    class Flooded:
        def publish(self, msg):
            raise RuntimeError("publisher's context is invalid")

    class Fine:
        def __init__(self):
            self.got = []

        def publish(self, msg):
            self.got.append(msg)

    counts: dict[str, int] = {}
    assert safe_publish(Flooded(), object(), counts) is False and counts == {"publish_errors": 1}
    ok = Fine()
    assert safe_publish(ok, 5, counts) is True and ok.got == [5] and counts == {"publish_errors": 1}
