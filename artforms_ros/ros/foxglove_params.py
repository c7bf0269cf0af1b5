"""The Foxglove relay's name and parameters, beside foxglove_node.py (ROS-free: ``artforms
params`` and docs/parameters.md read it without rclpy)."""

from __future__ import annotations

from artforms_ros.core.params import Change, ParamSpec as P, spec_table
from artforms_ros.ros.command_sources import CONTROL_SOURCES_PARAM
from artforms_ros.ros.hand import HAND_TYPE_PARAM

NODE_NAME = "foxglove_relay"
#: Foxglove's default WebSocket port
DEFAULT_PORT = 8765
PARAMS: tuple[P, ...] = spec_table((
    P("host", "127.0.0.1", "str", "address the WebSocket server listens on (0.0.0.0: every interface; the "
      "stream is unauthenticated, so keep it on this machine unless the network is yours)",
      change=Change.READ_ONLY),
    P("port", DEFAULT_PORT, "int", "its TCP port (0: any free port, logged)", "", 0, 65535, change=Change.READ_ONLY),
    P("topics", ["<the contract's topics>"], "str_list", "topics relayed; relative names resolve in the node's "
      "namespace (default: what a recording holds, /diagnostics and /clock included)", change=Change.READ_ONLY),
    P("ready_topics", [], "str_list", "report a ready status on /diagnostics (foxglove_relay: ready, state "
      "'relaying', then 'matched' once each of these topics has a matched publisher), every 0.5 s; '[]' = no "
      "status (artforms run waits for it before it starts TASK, so Foxglove sees the run from its first step)",
      change=Change.READ_ONLY),
    P("queue_depth", 10, "int", "samples each subscription holds", "samples", 1, change=Change.READ_ONLY),
    HAND_TYPE_PARAM,   # hand_position is relayed with this type (a driver's hand_fk may publish PointStamped)
    CONTROL_SOURCES_PARAM,
))
