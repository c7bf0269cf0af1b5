"""The bag recorder's name and parameters (it reads no configuration), beside recorder_node.py.

ROS-free: ``artforms params`` and docs/parameters.md read it without rclpy. All are fixed
for one bag; the defaults of ``output`` and ``topics`` shown are placeholders (a time stamp,
the contract's topics)."""

from __future__ import annotations

from artforms_ros.ros.command_sources import CONTROL_SOURCES_PARAM
from artforms_ros.ros.hand import HAND_TYPE_PARAM
from artforms_ros.core.params import Change, ParamSpec as P, spec_table

NODE_NAME = "bag_recorder"
PARAMS: tuple[P, ...] = spec_table((
    P("output", "runs/bag_<time>", "str", "bag directory (must not exist)", change=Change.READ_ONLY),
    P("topics", ["<the contract's topics>"], "str_list", "topics to record; relative names resolve in the node's "
      "namespace (default: the whole contract, /diagnostics and /clock included)", change=Change.READ_ONLY),
    P("flush_period", 0.25, "float", "write the pending chunk and a closing tail this often (a killed recorder "
      "leaves a bag that opens up to the last flush)", "s", 0.0, change=Change.READ_ONLY),
    P("ready_topics", [], "str_list", "report a ready status on /diagnostics (bag_recorder: ready, state "
      "'recording', then 'matched' once each of these topics has a matched publisher), every 0.5 s; '[]' = no "
      "status (artforms run waits for it before it starts TASK)", change=Change.READ_ONLY),
    P("queue_depth", 100, "int", "samples each subscription holds to ride out bursts", "samples", 1,
      change=Change.READ_ONLY),
    HAND_TYPE_PARAM,   # hand_position is recorded with this type (a driver's hand_fk may publish PointStamped)
    CONTROL_SOURCES_PARAM,
))
