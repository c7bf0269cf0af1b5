"""``hand_fk``: the hand position of an arm that has encoders only, from its joint_states.

A ros2_control robot publishes ``joint_states`` (joint_state_broadcaster) but no hand; PRIM and
TASK need one. This node subscribes the robot's joint states (``joint_states_topic``, default
the relative ``joint_states``; ``/joint_states`` for a global broadcaster; best effort, so a
reliable or a best-effort publisher matches), maps them to the planner's convention
(``joint_directions`` / ``joint_offsets_deg``, artforms_ros/core/joint_map.py; joints matched by name,
``joint_names``), and publishes the forward kinematics of the configured ``linkages`` on
``hand_topic`` (default ``hand_position``) as ``hand_type`` (``point``, ``point_stamped`` or
``pose_stamped``, stamped with the joint sample's stamp and ``frame_id``), one hand per joint
sample, just after it.

What it means for "model-free": the planner still learns its inverse kinematics without a model
(the CMAC is trained on what the arm did); only the *observation* of the hand is computed from
the link lengths. Errors in the links then show up as a hand that is not where the arm is, i.e.
as a biased teacher: use a tracked end point (TF of a motion-capture marker) where that matters.

Bad joint_states (wrong names or length, non-finite) are rejected with a throttled log line and
counted; ``diagnostics`` every ``diagnostics_period`` (``hand_fk: health``, hardware_id = the
node's full name). Ctrl-C stops it with exit code 0.

Run: ``hand_fk --ros-args -r __ns:=/arm -p config_file:=my_arm.yaml -p joint_names:="['shoulder',
'elbow', 'wrist']" -p joint_states_topic:=/joint_states``.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from rclpy.node import Node

from artforms_ros.core.arm import hand_position
from artforms_ros.ros.hand_fk_params import NODE_NAME, PARAMS


class HandFkNode(Node):
    """joint_states (robot convention) -> hand (planner FK); ``**kwargs`` go to rclpy's Node."""

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs: Any):
        super().__init__(node_name, **kwargs)
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState

        from artforms_ros.core.contract import DIAGNOSTICS_TOPIC
        from artforms_ros.ros.hand import hand_message_type
        from artforms_ros.ros.ros_contract import health_timer, qos
        from artforms_ros.ros.ros_params import load_node_config
        from artforms_ros.ros.inputs import JointStateFilter, Throttle

        s = load_node_config(self, PARAMS)
        self.cfg, self.p, self.names, self.jmap = s.cfg, s.params, s.joint_names, s.jmap
        self.links = np.asarray(self.cfg["linkages"], dtype=np.float64)
        self.kind = str(self.p["hand_type"])
        self.filter = JointStateFilter(self.names)
        self.throttle = Throttle(2.0)
        self.counts = {"published": 0, "publish_errors": 0}
        from artforms_ros.ros.ros_sources import ControlGuard

        ControlGuard(self, self.p["control_sources"], self.counts).guard_parameter_writes()
        self.pub = self.create_publisher(hand_message_type(self.kind), str(self.p["hand_topic"]),
                                         qos("hand_position"))
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos("diagnostics"))
        self.sub = self.create_subscription(JointState, str(self.p["joint_states_topic"]), self._on_js,
                                            qos("joint_states", 100))
        self.health_timer = health_timer(self, self.pub_diag)
        self.get_logger().info(f"{self.sub.topic_name} -> {self.pub.topic_name} ({self.kind}); joints {self.names}, "
                               f"links {self.cfg['linkages']}, joint mapping {self.jmap.describe()}")

    def _on_js(self, msg) -> None:
        from artforms_ros.ros.hand import hand_message
        from artforms_ros.ros.inputs import planner_posture
        from artforms_ros.ros.ros_contract import safe_publish

        q = planner_posture(msg, self.filter, self.jmap, "joint_states", warn=self.get_logger().warning,
                            throttle=self.throttle)
        if q is None:
            return
        x, y = hand_position(q, self.links)
        stamp = msg.header.stamp if (msg.header.stamp.sec or msg.header.stamp.nanosec) else \
            self.get_clock().now().to_msg()
        if safe_publish(self.pub, hand_message(self.kind, x, y, str(self.p["frame_id"]), stamp), self.counts):
            self.counts["published"] += 1

    def health(self) -> dict[str, Any]:
        return {**self.counts, "rejected": self.filter.rejected_total, **self.filter.stats()}


def main(args: list[str] | None = None) -> int:
    from artforms_ros.ros.node_main import run_node

    return run_node(lambda: HandFkNode(), args, NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
