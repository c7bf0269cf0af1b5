"""PRIM's name and own parameters (stepping, settling, autosave, markers), beside prim_node.py."""

from __future__ import annotations

from artforms_ros.ros.command_sources import CONTROL_SOURCES_PARAM
from artforms_ros.core.contract import PRIM_NODE_NAME
from artforms_ros.ros.hand import HAND_TYPE_PARAM
from artforms_ros.core.params import Change, ParamSpec as P, spec_table

NODE_NAME = PRIM_NODE_NAME
PARAMS: tuple[P, ...] = spec_table((
    P("output_dir", "runs/prim", "str", "where metrics.csv, summary.json and (by default) memory.npz go"),
    P("step_timeout", 0.25, "float", "step anyway when the arm has not settled this long after a command", "s",
      1e-3, 3600.0, change=Change.RUNTIME),
    P("settle_tolerance_deg", 0.05, "float", "the arm has settled when every joint is this close to the "
      "command", "deg", 0.0, 90.0, change=Change.RUNTIME),
    P("settle_velocity", 1e-3, "float", "... or when it moved and every joint is slower than this", "rad/s", 0.0,
      1e3, change=Change.RUNTIME),
    P("hand_timeout", 0.5, "float", "hand_position older than this is stale: use forward kinematics "
      "(logged)", "s", 1e-3, 3600.0, change=Change.RUNTIME),
    P("follow_margin_deg", 0.5, "float", "a step is trained on only if every joint ends between where it was "
      "and where it was commanded, by at most this (plus half the commanded step) outside: motion PRIM did not "
      "command is not learned", "deg", 0.0, 180.0, change=Change.RUNTIME),
    P("joint_margin_deg", 5.0, "float", "joint_states beyond the configured stops by more than this are "
      "refused", "deg", 0.0, 360.0, change=Change.READ_ONLY),
    P("autosave_period", 2.0, "float", "save the memory atomically this often while it learns (so a kill loses at "
      "most this much training; 0 = only by segments and on shutdown)", "s", 0.0, 1e6),
    P("autosave_segments", 5, "int", "save the memory after this many segments and every this many after "
      "(0 = only by time and on shutdown)", "segments", 0, 10**8),
    P("home_timeout", 10.0, "float", "go_home / go_segment_start give up after this long", "s", 0.01, 3600.0,
      change=Change.RUNTIME),
    P("frame_id", "base_link", "str", "frame of the markers"),
    P("marker_scale", 1.0, "float", "display units per lu in the markers (e.g. 0.01 shows 1 lu as 1 cm)", "m/lu",
      1e-9, 1e9, change=Change.RUNTIME),
    P("marker_rate", 10.0, "float", "markers are published at most this often (and at each segment end; "
      "0 = segment ends only)", "Hz", 0.0, 1000.0, change=Change.RUNTIME),
    P("diagnostics_period", 1.0, "float", "period of the health status on diagnostics", "s", 0.01, 3600.0),
    P("resume", True, "bool", "append to an existing metrics.csv (a restarted PRIM resumes its run)"),
    HAND_TYPE_PARAM,
    CONTROL_SOURCES_PARAM,
))
