"""``joint_command_bridge``: drive a ros2_control robot from the hierarchy's ``joint_command``.

Subscribes ``joint_command`` (sensor_msgs/JointState, the contract's reliable QoS; names in any
order), executes only what comes from a node named in ``command_sources`` (as ``servo_sim`` does:
default PRIM and ``artforms check-driver`` of this namespace, matched by publisher gid; any other
publisher's command is refused, counted in ``refused_source`` and logged naming it), validates it
like ``servo_sim`` does (wrong length, unknown/missing names, NaN/inf ->
rejected with a throttled log line and counted; the node keeps running), matches it by name to
the configured ``joint_names`` (default ``joint_1 .. joint_n``; set them to the robot's names),
checks it against the configuration's joint stops in the planner's convention (through the joint
mapping ``joint_directions`` / ``joint_offsets_deg``, artforms_ros/core/joint_map.py: ``joint_command``
is in the robot's convention): beyond a stop by more than ``command_margin_deg`` -> refused
(counted, logged), otherwise clamped onto it (``clamp_to_limits``, counted); and publishes, in
the order of ``controller_joints`` (the controller's own ``joints`` list; default
``joint_names``), by ``output``:

* ``trajectory`` -- trajectory_msgs/JointTrajectory on ``output_topic`` (default
  ``joint_trajectory_controller/joint_trajectory``): ``joint_names`` set, header stamp 0
  ("start now"), ONE point with the positions, zero velocities (the controller then plans a
  spline that ends at rest) and ``time_from_start = step_time``. Each new command replaces the
  controller's current trajectory (joint_trajectory_controller's usual behaviour), so PRIM's
  stop-and-go steps become short, smooth moves.
* ``forward`` -- std_msgs/Float64MultiArray on ``output_topic`` (default
  ``forward_position_controller/commands``): ``data`` = the positions in ``joint_names`` order
  (what forward_command_controller's position variant expects; no layout).

Outputs are published reliable / volatile / keep-last 10, which matches the default QoS of both
controllers' subscriptions. Angles are radians in the robot's convention. ``diagnostics`` every
``diagnostics_period`` (``<node>: health``, hardware_id = the node's full name: accepted,
rejected per reason, refused_out_of_range, refused_source, clamped, published, publish_errors).

Run: ``joint_command_bridge --ros-args -p config_file:=my_arm.yaml -p output:=trajectory
-p joint_names:="['shoulder', 'elbow', 'wrist']"``.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np
from rclpy.node import Node

from artforms_ros.core.errors import JointStateError
from servo_sim.bridge_params import NODE_NAME, PARAMS

DEFAULT_TOPICS = {"trajectory": "joint_trajectory_controller/joint_trajectory",
                  "forward": "forward_position_controller/commands"}


class JointCommandBridge(Node):
    """joint_command -> JointTrajectory | Float64MultiArray; ``**kwargs`` go to rclpy's Node."""

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs: Any):
        super().__init__(node_name, **kwargs)
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState

        from artforms_ros.core.contract import DIAGNOSTICS_TOPIC
        from artforms_ros.ros.ros_contract import health_timer, qos, qos_profile
        from artforms_ros.ros.command_sources import DISCOVERY_HOLD_S, HeldMessages
        from artforms_ros.ros.ros_sources import ControlGuard, command_gate
        from artforms_ros.ros.ros_params import load_node_config
        from artforms_ros.ros.inputs import JointStateFilter, Throttle

        s = load_node_config(self, PARAMS)
        self.cfg, self.p, self.names, self.jmap = s.cfg, s.params, s.joint_names, s.jmap
        self.out_names = [str(x) for x in self.p["controller_joints"]] or list(self.names)
        try:
            self.out_order = self.jmap.robot_order(self.out_names)
        except JointStateError as e:
            from artforms_ros.core.errors import ConfigError

            raise ConfigError(f"parameter 'controller_joints': {e}") from None
        self.lo = np.radians(np.asarray(self.cfg["min_joints_deg"], dtype=np.float64))
        self.hi = np.radians(np.asarray(self.cfg["max_joints_deg"], dtype=np.float64))
        self.output = str(self.p["output"])
        self.topic = str(self.p["output_topic"]) or DEFAULT_TOPICS[self.output]
        self.filter = JointStateFilter(self.names)
        self.throttle = Throttle(2.0)
        self.counts = {"published": 0, "clamped": 0, "refused_out_of_range": 0, "refused_source": 0,
                       "held_for_discovery": 0,
                       "publish_errors": 0}

        ControlGuard(self, self.p["control_sources"], self.counts).guard_parameter_writes()
        if self.output == "trajectory":
            from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

            self._JT, self._JTP = JointTrajectory, JointTrajectoryPoint
            self.pub = self.create_publisher(JointTrajectory, self.topic, qos_profile("reliable"))
        else:
            from std_msgs.msg import Float64MultiArray

            self._F64 = Float64MultiArray
            self.pub = self.create_publisher(Float64MultiArray, self.topic, qos_profile("reliable"))
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos("diagnostics"))
        self.sources = command_gate(self, self.p["command_sources"])
        # a command whose publisher discovery has not named yet (its first ones, typically) waits
        # for the name a bounded time, counted, instead of being refused with a WARN
        self.commands = HeldMessages(self.sources, self._take_command, self._refuse_source, hold_s=DISCOVERY_HOLD_S)
        self.commands.poll_with_timer(self)
        self.create_subscription(JointState, "joint_command", self._on_command, qos("joint_command", 100))
        self.health_timer = health_timer(self, self.pub_diag)
        self.get_logger().info(f"joint_command -> {self.pub.topic_name} "
                               f"({'JointTrajectory' if self.output == 'trajectory' else 'Float64MultiArray'}), "
                               f"joints {self.out_names}, step_time {self.p['step_time']} s, "
                               f"clamp_to_limits {self.p['clamp_to_limits']}, joint mapping {self.jmap.describe()}")

    def _on_command(self, msg, info) -> None:
        """A joint_command with its MessageInfo (two arguments: rclpy then passes the info)."""
        from artforms_ros.ros.ros_sources import message_gid

        held = len(self.commands)
        self.commands.offer(message_gid(info), msg)
        if len(self.commands) > held:
            self.counts["held_for_discovery"] += 1

    def _refuse_source(self, source) -> None:
        self.counts["refused_source"] += 1
        if self.throttle.ok("refused_source"):
            self.get_logger().warning(self.sources.refusal(source, "joint_command refused",
                                                           self.counts["refused_source"]))

    def _take_command(self, msg) -> None:
        """A joint_command from a command source: checked against the stops, mapped, published."""
        from artforms_ros.core.joint_map import degrees_text, limit_command
        from artforms_ros.ros.inputs import planner_posture
        from artforms_ros.ros.ros_contract import safe_publish

        q = planner_posture(msg, self.filter, self.jmap, "joint_command", warn=self.get_logger().warning,
                            throttle=self.throttle)
        if q is None:
            return
        qc, verdict = limit_command(q, self.lo, self.hi, math.radians(self.p["command_margin_deg"]))
        if verdict == "refused":
            self.counts["refused_out_of_range"] += 1
            if self.throttle.ok("refused"):
                self.get_logger().warning(f"joint_command refused: {degrees_text(q)} deg (planner "
                                          f"convention) is beyond the joint stops by more than command_margin_deg "
                                          f"= {self.p['command_margin_deg']} [{self.counts['refused_out_of_range']} "
                                          f"so far]")
            return
        if self.p["clamp_to_limits"] and verdict == "clamped":
            self.counts["clamped"] += 1
            if self.throttle.ok("clamped"):
                self.get_logger().info(f"joint_command clamped to the joint stops [{self.counts['clamped']} so far]")
            q = qc
        out = self.convert(self.jmap.to_robot(q)[self.out_order])
        if safe_publish(self.pub, out, self.counts):
            self.counts["published"] += 1

    def convert(self, q: np.ndarray):
        """The output message for robot positions ``q`` (rad, in controller_joints order)."""
        if self.output == "trajectory":
            from builtin_interfaces.msg import Duration

            t = float(self.p["step_time"])
            sec = int(math.floor(t))
            m = self._JT()
            m.joint_names = list(self.out_names)
            pt = self._JTP()
            pt.positions = [float(v) for v in q]
            pt.velocities = [0.0] * len(self.out_names)
            pt.time_from_start = Duration(sec=sec, nanosec=int(round((t - sec) * 1e9)))
            m.points = [pt]
            return m
        m = self._F64()
        m.data = [float(v) for v in q]
        return m

    def health(self) -> dict[str, Any]:
        return {"output": self.output, "topic": self.pub.topic_name, **self.counts,
                "rejected": self.filter.rejected_total, **self.filter.stats()}


def main(args: list[str] | None = None) -> int:
    from artforms_ros.ros.node_main import run_node

    return run_node(lambda: JointCommandBridge(), args, NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
