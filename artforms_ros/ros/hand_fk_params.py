"""hand_fk's name and own parameters (its topics, the hand's message type), beside hand_fk_node.py."""

from __future__ import annotations

from artforms_ros.ros.command_sources import CONTROL_SOURCES_PARAM
from artforms_ros.ros.hand import HAND_TYPE_PARAM
from artforms_ros.core.params import Change, ParamSpec as P, spec_table

NODE_NAME = "hand_fk"
PARAMS: tuple[P, ...] = spec_table((
    P("joint_states_topic", "joint_states", "str", "the robot's joint_states (e.g. /joint_states of a "
      "joint_state_broadcaster), in the robot's convention: joint_directions / joint_offsets_deg apply",
      change=Change.READ_ONLY),
    P("hand_topic", "hand_position", "str", "where the hand goes", change=Change.READ_ONLY),
    HAND_TYPE_PARAM,
    P("frame_id", "base_link", "str", "frame of a stamped hand", change=Change.READ_ONLY),
    P("diagnostics_period", 1.0, "float", "period of the health status on diagnostics", "s", 0.01, 3600.0,
      change=Change.RUNTIME),
    CONTROL_SOURCES_PARAM,
))
