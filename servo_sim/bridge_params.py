"""The bridge's name and own parameters (controller output, joint order, limits), beside bridge_node.py."""

from __future__ import annotations

from artforms_ros.ros.command_sources import COMMAND_SOURCES_PARAM, CONTROL_SOURCES_PARAM
from artforms_ros.core.params import Change, ParamSpec as P, spec_table

NODE_NAME = "joint_command_bridge"
PARAMS: tuple[P, ...] = spec_table((
    P("output", "trajectory", "str", "'trajectory': trajectory_msgs/JointTrajectory for a "
      "joint_trajectory_controller; 'forward': std_msgs/Float64MultiArray for a forward position controller",
      choices=("trajectory", "forward"), change=Change.READ_ONLY),
    P("output_topic", "", "str", "topic to publish on ('' = joint_trajectory_controller/joint_trajectory "
      "or forward_position_controller/commands)", change=Change.READ_ONLY),
    P("step_time", 0.15, "float", "time_from_start of the single trajectory point", "s", 0.001, 60.0,
      change=Change.RUNTIME),
    P("clamp_to_limits", True, "bool", "clamp commands to the configuration's joint stops (reported)",
      change=Change.RUNTIME),
    P("command_margin_deg", 10.0, "float", "a joint_command beyond a joint stop by more than this is refused "
      "(counted, logged), not clamped", "deg", 0.0, 360.0),
    COMMAND_SOURCES_PARAM,
    P("controller_joints", [], "str_list", "joint order of the controller's Float64MultiArray data / "
      "JointTrajectory joint_names (its 'joints' parameter; empty: joint_names)", change=Change.READ_ONLY),
    P("diagnostics_period", 1.0, "float", "period of the health status on diagnostics", "s", 0.01, 3600.0,
      change=Change.RUNTIME),
    CONTROL_SOURCES_PARAM,
))
