"""TASK's name and own parameters (segments, timeouts, task.json), beside task_node.py."""

from __future__ import annotations

from artforms_ros.ros.command_sources import CONTROL_SOURCES_PARAM
from artforms_ros.core.contract import PRIM_NODE_NAME, TASK_NODE_NAME
from artforms_ros.ros.hand import HAND_TYPE_PARAM
from artforms_ros.core.params import Change, ParamSpec as P, spec_table

NODE_NAME = TASK_NODE_NAME
PARAMS: tuple[P, ...] = spec_table((
    P("segments", 0, "int", "path segments to run (0 = max_passes of the configuration)", "segments", 0, 10**8),
    P("segment_timeout", 30.0, "float", "a segment not reached after this long is reported failed", "s", 0.01,
      1e6, change=Change.RUNTIME),
    P("startup_timeout", 60.0, "float", "give up when PRIM and SERVO are not up after this long", "s", 0.1, 1e6),
    P("restart_timeout", 15.0, "float", "wait this long for go_home / go_segment_start", "s", 0.1, 1e6),
    P("progress_every", 10, "int", "log a progress line every this many segments", "segments", 1, 10**8,
      change=Change.RUNTIME),
    P("output_dir", "", "str", "write task.json (per-segment results) here ('' = nowhere)"),
    P("exit_when_done", True, "bool", "exit (code 0) when every segment is done"),
    P("settle_delay", 0.0, "float", "pause after a segment before the next target", "s", 0.0, 3600.0,
      change=Change.RUNTIME),
    P("wait_for_nodes", [], "str_list", "before the first target, wait until these nodes (e.g. the recorder "
      "'bag_recorder') subscribe to target and are matched"),
    P("start_delay", 0.0, "float", "extra wait after everything is up, before the first target (lets a "
      "recorder finish matching the other nodes' publishers)", "s", 0.0, 3600.0),
    P("prim_node", PRIM_NODE_NAME, "str", "PRIM's node name (relative to this node's namespace): its services "
      "and its statuses on diagnostics", change=Change.READ_ONLY),
    P("ack_timeout", 1.0, "float", "publish the target again when PRIM has not acknowledged it after this long",
      "s", 0.01, 3600.0, change=Change.RUNTIME),
    P("resume", True, "bool", "continue an existing task.json in output_dir (as PRIM continues its metrics.csv)"),
    P("diagnostics_period", 1.0, "float", "period of the progress status on diagnostics (also sent after every "
      "segment)", "s", 0.01, 3600.0),
    HAND_TYPE_PARAM,
    CONTROL_SOURCES_PARAM,
))
