"""ROS parameters of the hierarchy's nodes, declared from the ONE schema (``config.SCHEMA``).

Every node (``task_sim``, ``artforms_prim``, ``servo_sim``) declares

* ``config_file`` (string): a configuration YAML, as a path or as the name of a shipped file in
  ``config/`` (default ``seed_3joint_chained.yaml``);
* every parameter of ``config.SCHEMA``, with a ParameterDescriptor built from the schema entry:
  the description names the unit and the seed's ARM.INI name, ``FloatingPointRange`` /
  ``IntegerRange`` where the schema sets ``low``/``high`` (scalars only: ROS ranges do not apply
  to arrays, the array bounds are checked by ``config.make_config``), the choices and list
  lengths in ``additional_constraints``, ``read_only`` for structural parameters (they shape the
  memories), dynamic typing off. The declared default is the value from ``config_file``, so
  ``ros2 param get`` shows what the node really uses;
* its node-specific parameters (:data:`NODE_PARAMS`).

Start-up (:func:`load_node_config`): load ``config_file`` with ``config.load_config``, then the
explicitly set ROS parameters (``--ros-args -p name:=value``, a ``--params-file``, or
``parameter_overrides=`` in tests) override it, and the whole set is validated by
``config.make_config``. Anything wrong raises :class:`~artforms_ros.errors.ConfigError` with a
message naming the parameter; so does a parameter that no node declares (rclpy itself ignores
those silently), e.g. ``-p bogus:=1``, or one in this node's own section of a ``--params-file``.
Names that come only from a wildcard section (``/**:``) of a parameters file are ignored when
this node does not declare them (one shared file configures every node; those are the other
nodes' parameters), with one line naming them. Integer values given for double parameters
(``-p acura:=1``) are accepted as doubles. ``targets`` and ``obstacles`` (lists of points in YAML) are flat
double arrays ``[x0, y0, x1, y1, ...]`` as ROS parameters; setting it explicitly disables a
``target_file_name`` that came from the config file. ``cmac_seed`` follows ``seed`` as in a
configuration file: ``-p seed:=N`` re-derives it (``N mod 2^31``) unless ``cmac_seed`` is given
(by ``-p`` or in the file).

At run time the schema parameters that are not structural may be set (``ros2 param set``): the
set is validated as a whole -- every node-specific value checked, the new configuration built
with ``make_config`` and handed to the node's ``apply_config(cfg)`` (which raises before it
changes anything) -- and only then is anything changed: a refused ``SetParametersAtomically``
changes nothing. Nodes that cannot apply a change refuse it with a reason, ``use_sim_time``
included (the clock source is chosen at start-up). :func:`guard_parameters` gives a node
without the schema (the recorder) the same behaviour for its own parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping

from .config import SCHEMA, SCHEMA_BY_NAME, Config, Param, load_config, make_config
from .contract import DEFAULT_COMMAND_SOURCES, PRIM_NODE_NAME
from .errors import ConfigError
from .hand import HAND_TYPES
from .paths import DEFAULT_CONFIG, config_file

__all__ = ["NodeParam", "COMMON_PARAMS", "NODE_PARAMS", "RECORDER_PARAMS", "DOCUMENTED_NODE_PARAMS",
           "node_parameters_markdown", "describe_node_parameters", "declare_node_parameters", "load_node_config",
           "default_joint_names", "NodeSetup", "guard_parameters", "wildcard_only_names"]

INT64_MAX = 2**63 - 1


@dataclass(frozen=True)
class NodeParam:
    """A node-specific parameter (not part of the shared configuration)."""

    name: str
    default: Any
    kind: str            # int | float | bool | str | float_list | str_list
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    read_only: bool = False
    choices: tuple[Any, ...] | None = None


N = NodeParam
COMMON_PARAMS: tuple[NodeParam, ...] = (
    N("config_file", DEFAULT_CONFIG, "str", "configuration YAML: a path or the name of a shipped file in config/",
      read_only=True),
    N("joint_names", [], "str_list", "joint names in arm order (empty: joint_1 .. joint_n)", read_only=True),
)

#: the hand's message type: one definition for every node that reads or writes the hand
HAND_TYPE = N("hand_type", "point", "str", "message type of the hand topic: geometry_msgs Point (servo_sim), "
              "PointStamped or PoseStamped (a motion-capture system, hand_fk); z and orientation are ignored",
              read_only=True, choices=tuple(HAND_TYPES))

#: whose joint_command a command consumer executes: one definition for servo_sim and the bridge
COMMAND_SOURCES = N("command_sources", list(DEFAULT_COMMAND_SOURCES), "str_list", "node names whose joint_command "
                    "is executed (relative to this node's namespace, or absolute); a command from any other "
                    "publisher is refused (counted in refused_source, WARN naming it), matched by its publisher "
                    "gid; '*' or an empty list: every publisher (a start-up WARN). Not settable at run time",
                    read_only=True)

NODE_PARAMS: dict[str, tuple[NodeParam, ...]] = {
    "artforms_prim": (
        N("output_dir", "runs/prim", "str", "where metrics.csv, summary.json and (by default) memory.npz go"),
        N("step_timeout", 0.25, "float", "step anyway when the arm has not settled this long after a command",
          "s", 1e-3, 3600.0),
        N("settle_tolerance_deg", 0.05, "float", "the arm has settled when every joint is this close to the "
          "command", "deg", 0.0, 90.0),
        N("settle_velocity", 1e-3, "float", "... or when it moved and every joint is slower than this", "rad/s",
          0.0, 1e3),
        N("hand_timeout", 0.5, "float", "hand_position older than this is stale: use forward kinematics "
          "(logged)", "s", 1e-3, 3600.0),
        N("follow_margin_deg", 0.5, "float", "a step is trained on only if every joint ends between where it was "
          "and where it was commanded, by at most this (plus half the commanded step) outside: motion PRIM did not "
          "command is not learned", "deg", 0.0, 180.0),
        N("joint_margin_deg", 5.0, "float", "joint_states beyond the configured stops by more than this are "
          "refused", "deg", 0.0, 360.0, read_only=True),
        N("autosave_period", 30.0, "float", "save the memory atomically this often (0 = only by segments and on "
          "shutdown)", "s", 0.0, 1e6),
        N("autosave_segments", 5, "int", "save the memory after this many segments and every this many after "
          "(0 = only by time and on shutdown)", "segments", 0, 10**8),
        N("home_timeout", 10.0, "float", "go_home / go_segment_start give up after this long", "s", 0.01, 3600.0),
        N("frame_id", "base_link", "str", "frame of the markers"),
        N("marker_scale", 1.0, "float", "display units per lu in the markers (e.g. 0.01 shows 1 lu as 1 cm)", "m/lu",
          1e-9, 1e9),
        N("marker_rate", 10.0, "float", "markers are published at most this often (and at each segment end; "
          "0 = segment ends only)", "Hz", 0.0, 1000.0),
        N("diagnostics_period", 1.0, "float", "period of the health status on diagnostics", "s", 0.01, 3600.0),
        N("resume", True, "bool", "append to an existing metrics.csv (a restarted PRIM resumes its run)"),
        HAND_TYPE,
    ),
    "servo_sim": (
        # -- the plant and its clock
        N("plant", "dynamic", "str", "arm model: 'dynamic' (rigid-body dynamics driven by PD + CMAC feedforward "
          "at 1 kHz) or 'kinematic' (moves to each command at once; fast tests, comparisons)", read_only=True,
          choices=("dynamic", "kinematic")),
        N("real_time_factor", 0.0, "float", "simulated seconds per wall second: 1 = wall clock, > 1 faster, "
          "0 = event-driven (each command is simulated until the arm settles, as fast as the hierarchy steps); "
          "dynamic plant only", "", 0.0, 1000.0, read_only=True),
        N("publish_clock", False, "bool", "publish /clock (the simulated time, also in the joint_states stamps) "
          "when real_time_factor != 1; off: stamps are the node's clock and there is no /clock (one clock per "
          "domain: turn it on for one arm at most)", read_only=True),
        N("step_time", 0.15, "float", "interpolation time from the current desired state to a new command "
          "(quintic, ending at rest); also scales the feedforward CMAC's velocity/acceleration fields",
          "s", 0.002, 10.0, read_only=True),
        N("settle_tolerance_deg", 0.0005, "float", "a command is reached (settled) when its interpolation has "
          "ended and every joint is this close to it ...", "deg", 1e-6, 90.0),
        N("settle_velocity", 1e-3, "float", "... and slower than this", "rad/s", 1e-6, 1e3),
        N("rest_tolerance_deg", 0.01, "float", "... or, once every joint is within this of the command, when "
          "rest_time more did not settle it (at rest: pressed on a joint stop, ringing at the 0.001-deg level)",
          "deg", 1e-6, 90.0),
        N("rest_time", 0.1, "float", "see rest_tolerance_deg", "s", 0.0, 60.0),
        N("settle_timeout", 2.0, "float", "give up waiting for the arm to settle on a command this much simulated "
          "time after its interpolation ended (event-driven mode: bounds the time simulated per command)", "s",
          0.001, 600.0),
        N("max_joint_velocity", 1.0, "float", "peak joint speed of the interpolation: a command is interpolated "
          "over max(step_time, 1.875 x its largest joint change / max_joint_velocity); 0 = always step_time",
          "rad/s", 0.0, 1e3),
        N("command_timeout", 0.1, "float", "watchdog: no joint_command for this long after the last command was "
          "executed (settled or settle_timeout) -> hold the current posture, reported; wall time when "
          "real_time_factor = 0, simulated time otherwise", "s", 0.001, 3600.0),
        N("rate_limit_deg", 0.0, "float", "largest joint change executed per command (0 = none)", "deg", 0.0,
          360.0),
        N("command_margin_deg", 10.0, "float", "a joint_command beyond a joint stop by at most this is clamped "
          "onto it, by more (e.g. a forged 1e308) refused: counted, logged, posture held", "deg", 0.0, 360.0),
        COMMAND_SOURCES,
        N("publish_rate", 50.0, "float", "periodic joint_states/hand_position (besides the one after each "
          "executed command): late joiners, stale commands, motion while running against the clock", "Hz",
          0.0, 1000.0, read_only=True),
        N("link_radius", 0.0, "float", "thickness of the links for contact detection", "lu", 0.0, 1e6),
        N("contact_period", 0.02, "float", "contact is published at most this often", "s", 0.0, 3600.0),
        # -- dynamics (plant 'dynamic')
        N("link_masses", [], "float_list", "mass of each link (empty: mass_per_length x link length)", "kg",
          read_only=True),
        N("mass_per_length", 0.1, "float", "link mass per unit length when link_masses is empty", "kg/lu", 1e-9,
          1e9, read_only=True),
        N("link_model", "rod", "str", "mass distribution: uniform rod or point mass at the link's end",
          read_only=True, choices=("rod", "point")),
        N("friction", [], "float_list", "viscous joint friction, one value or one per joint (empty: 0.5 /s x "
          "each joint's inertia M_jj at the home posture)", "N lu s/rad", read_only=True),
        N("torque_limits", [], "float_list", "joint torque limits, one value or one per joint (empty: 300 "
          "rad/s^2 x M_jj at home + the largest gravity torque on the joint)", "N lu", read_only=True),
        N("gravity", 0.0, "float", "gravity along -y (0: the arm moves in a horizontal plane)", "lu/s^2", -1e6,
          1e6, read_only=True),
        # -- controller
        N("bandwidth_hz", 16.0, "float", "PD bandwidth when kp/kd are empty (fixed gains Kp = w^2 M(home), "
          "Kd = 2 damping w M(home) for gain_mode 'coupled')", "Hz", 0.01, 100.0, read_only=True),
        N("damping", 1.0, "float", "PD damping ratio when kp/kd are empty", "", 0.01, 10.0, read_only=True),
        N("gain_mode", "coupled", "str", "gain matrices from the inertia at home ('coupled') or per-joint "
          "effective inertia ('decoupled')", read_only=True, choices=("coupled", "decoupled")),
        N("gain_schedule", True, "bool", "derive the PD gains (bandwidth_hz, damping, gain_mode) from the inertia "
          "at the posture each command starts from, so every mode keeps its bandwidth across the workspace (fixed "
          "while a command runs); false: the gains of the home posture throughout, whose slow modes the "
          "feedforward's integral action destabilises on long chains far from home (9-joint config)",
          read_only=True),
        N("kp", [], "float_list", "explicit proportional gains, one value or one per joint (with kd; empty: "
          "from bandwidth_hz)", "N lu/rad", read_only=True),
        N("kd", [], "float_list", "explicit derivative gains, one value or one per joint (with kp)",
          "N lu s/rad", read_only=True),
        # -- CMAC feedforward
        N("feedforward", True, "bool", "add the CMAC inverse-dynamics torque"),
        N("feedforward_learning", True, "bool", "train the CMAC (feedback-error learning) while the arm moves"),
        N("feedforward_eta", 0.2, "float", "CMAC learning rate per 1 ms tick", "", 1e-6, 1.0),
        N("feedforward_training", "desired", "str", "training state: 'desired' (feedback-error learning) or "
          "'observed' (Miller/Glanz/Kraft)", read_only=True, choices=("desired", "observed")),
        N("feedforward_generalization", 64, "int", "CMAC generalization C (overlapping layers)", "cells", 1, 4096,
          read_only=True),
        N("feedforward_memory_size", 1 << 18, "int", "CMAC physical memory", "vectors", 1, 1 << 28,
          read_only=True),
        N("feedforward_quantization", [], "float_list", "CMAC units per codon for (q, qd, qdd), 3 values or 3 per "
          "joint (empty: derived from step_time)", "rad, rad/s, rad/s^2", read_only=True),
        N("feedforward_file", "", "str", "load the learned CMAC from this file at start if it exists (a corrupt "
          "or mismatched file stops start-up), save it atomically every autosave_period and on shutdown "
          "('' = not persisted)", read_only=True),
        N("autosave_period", 30.0, "float", "save the feedforward this often (0 = only on shutdown)", "s", 0.0,
          1e6),
    ),
    "joint_command_bridge": (
        N("output", "trajectory", "str", "'trajectory': trajectory_msgs/JointTrajectory for a "
          "joint_trajectory_controller; 'forward': std_msgs/Float64MultiArray for a forward position controller",
          read_only=True, choices=("trajectory", "forward")),
        N("output_topic", "", "str", "topic to publish on ('' = joint_trajectory_controller/joint_trajectory "
          "or forward_position_controller/commands)", read_only=True),
        N("step_time", 0.15, "float", "time_from_start of the single trajectory point", "s", 0.001, 60.0),
        N("clamp_to_limits", True, "bool", "clamp commands to the configuration's joint stops (reported)"),
        N("command_margin_deg", 10.0, "float", "a joint_command beyond a joint stop by more than this is refused "
          "(counted, logged), not clamped", "deg", 0.0, 360.0),
        COMMAND_SOURCES,
        N("controller_joints", [], "str_list", "joint order of the controller's Float64MultiArray data / "
          "JointTrajectory joint_names (its 'joints' parameter; empty: joint_names)", read_only=True),
        N("diagnostics_period", 1.0, "float", "period of the health status on diagnostics", "s", 0.01, 3600.0),
    ),
    "hand_fk": (
        N("joint_states_topic", "joint_states", "str", "the robot's joint_states (e.g. /joint_states of a "
          "joint_state_broadcaster), in the robot's convention: joint_directions / joint_offsets_deg apply",
          read_only=True),
        N("hand_topic", "hand_position", "str", "where the hand goes", read_only=True),
        HAND_TYPE,
        N("frame_id", "base_link", "str", "frame of a stamped hand", read_only=True),
        N("diagnostics_period", 1.0, "float", "period of the health status on diagnostics", "s", 0.01, 3600.0),
    ),
    "task_sim": (
        N("segments", 0, "int", "path segments to run (0 = max_passes of the configuration)", "segments", 0,
          10**8),
        N("segment_timeout", 30.0, "float", "a segment not reached after this long is reported failed", "s",
          0.01, 1e6),
        N("startup_timeout", 60.0, "float", "give up when PRIM and SERVO are not up after this long", "s", 0.1,
          1e6),
        N("restart_timeout", 15.0, "float", "wait this long for go_home / go_segment_start", "s", 0.1, 1e6),
        N("progress_every", 10, "int", "log a progress line every this many segments", "segments", 1, 10**8),
        N("output_dir", "", "str", "write task.json (per-segment results) here ('' = nowhere)"),
        N("exit_when_done", True, "bool", "exit (code 0) when every segment is done"),
        N("settle_delay", 0.0, "float", "pause after a segment before the next target", "s", 0.0, 3600.0),
        N("wait_for_nodes", [], "str_list", "before the first target, wait until these nodes (e.g. the recorder "
          "'bag_recorder') subscribe to target and are matched"),
        N("start_delay", 0.0, "float", "extra wait after everything is up, before the first target (lets a "
          "recorder finish matching the other nodes' publishers)", "s", 0.0, 3600.0),
        N("prim_node", PRIM_NODE_NAME, "str", "PRIM's node name (relative to this node's namespace): its services "
          "and its statuses on diagnostics", read_only=True),
        N("ack_timeout", 1.0, "float", "publish the target again when PRIM has not acknowledged it after this long",
          "s", 0.01, 3600.0),
        N("resume", True, "bool", "continue an existing task.json in output_dir (as PRIM continues its metrics.csv)"),
        N("diagnostics_period", 1.0, "float", "period of the progress status on diagnostics (also sent after every "
          "segment)", "s", 0.01, 3600.0),
        HAND_TYPE,
    ),
}


#: the recorder (artforms_ros/recorder_node.py, ``artforms_record``) declares its own parameters
#: without the configuration schema; they are listed here so the documentation covers every node
RECORDER_PARAMS: tuple[NodeParam, ...] = (
    N("output", "runs/bag_<time>", "str", "bag directory (must not exist)", read_only=True),
    N("topics", ["<the contract's topics>"], "str_list", "topics to record; relative names resolve in the node's "
      "namespace (default: the whole contract, /diagnostics and /clock included)", read_only=True),
    N("flush_period", 1.0, "float", "write the pending chunk and a closing tail this often (a killed recorder "
      "leaves a bag that opens up to the last flush)", "s", 0.0, read_only=True),
    N("queue_depth", 100, "int", "samples each subscription holds to ride out bursts", "samples", 1,
      read_only=True),
)
#: every node's own parameters, by node (console script) name, for the documentation
DOCUMENTED_NODE_PARAMS: dict[str, tuple[NodeParam, ...]] = {**NODE_PARAMS, "artforms_record": RECORDER_PARAMS}


def _range_of(p: NodeParam) -> str:
    if p.choices is not None:
        return ", ".join(map(str, p.choices))
    if p.low is not None or p.high is not None:
        return f"[{p.low if p.low is not None else '-inf'}, {p.high if p.high is not None else 'inf'}]"
    return ""


def node_parameters_markdown() -> Iterable[str]:
    """Every node's own parameters as Markdown tables (the second part of docs/parameters.md)."""
    yield "## Node parameters"
    yield ""
    yield ("Besides the configuration parameters above (declared by `task_sim`, `artforms_prim`, `servo_sim`, "
           "`joint_command_bridge` and `hand_fk`), each node declares its own. Read-only ones are fixed at "
           "start-up; a node refuses any other change it cannot apply at run time, with the reason.")
    yield ""
    sections = [("every node above", COMMON_PARAMS)] + list(DOCUMENTED_NODE_PARAMS.items())
    for node, params in sections:
        yield f"### `{node}`" if node in DOCUMENTED_NODE_PARAMS else f"### {node}"
        yield ""
        yield "| parameter | default | unit | range / choices | read-only | description |"
        yield "|---|---|---|---|---|---|"
        for p in params:
            yield (f"| `{p.name}` | `{p.default!r}` | {p.unit} | {_range_of(p)} | {'yes' if p.read_only else ''} "
                   f"| {p.description.replace('|', '/')} |")
        yield ""


def describe_node_parameters() -> Iterable[str]:
    """Lines documenting every node's own parameters (for ``artforms params``)."""
    sections = [("every node (task_sim, artforms_prim, servo_sim, joint_command_bridge, hand_fk)", COMMON_PARAMS)]
    for node, params in [*sections, *DOCUMENTED_NODE_PARAMS.items()]:
        yield ""
        yield f"node parameters of {node}:"
        for p in params:
            unit = f" [{p.unit}]" if p.unit else ""
            rng = _range_of(p)
            rng = f" one of [{rng}]" if p.choices is not None else (f" range {rng}" if rng else "")
            yield f"  {p.name}{unit} = {p.default!r}{rng}{' (read-only)' if p.read_only else ''}: {p.description}"


def default_joint_names(n: int) -> list[str]:
    return [f"joint_{i + 1}" for i in range(n)]


# ---------------------------------------------------------------------------------------------
# ROS <-> schema value conversion

def _to_ros(kind: str, value: Any) -> Any:
    if kind in ("point_list", "points"):
        return [float(c) for pt in value for c in pt]
    if kind == "float_list":
        return [float(v) for v in value]
    if kind == "float":
        return float(value)
    if kind == "str_list":
        return [str(v) for v in value]
    return value


def _from_ros(name: str, kind: str, value: Any) -> Any:
    if kind in ("point_list", "points"):
        flat = list(value)
        if len(flat) % 2:
            raise ConfigError(f"parameter '{name}' must be a flat list [x0, y0, x1, y1, ...] with an even number "
                              f"of entries, got {len(flat)}")
        return [[flat[i], flat[i + 1]] for i in range(0, len(flat), 2)]
    if kind in ("float_list", "str_list"):
        return list(value)
    return value


def _ros_type(kind: str):
    from rclpy.parameter import Parameter

    return {"int": Parameter.Type.INTEGER, "float": Parameter.Type.DOUBLE, "bool": Parameter.Type.BOOL,
            "str": Parameter.Type.STRING, "float_list": Parameter.Type.DOUBLE_ARRAY,
            "point_list": Parameter.Type.DOUBLE_ARRAY, "points": Parameter.Type.DOUBLE_ARRAY, "str_list": Parameter.Type.STRING_ARRAY}[kind]


def _descriptor(name: str, kind: str, description: str, unit: str, low, high, read_only: bool, choices,
                extra: str = ""):
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    text = description + (f" [{unit}]" if unit else "")
    d = ParameterDescriptor(name=name, type=int(_ros_type(kind).value), description=text, read_only=read_only,
                            dynamic_typing=False)
    cons = []
    if choices is not None:
        cons.append(f"one of {list(choices)}")
    if extra:
        cons.append(extra)
    if kind == "float" and (low is not None or high is not None):
        d.floating_point_range = [FloatingPointRange(from_value=float(-math.inf if low is None else low),
                                                     to_value=float(math.inf if high is None else high), step=0.0)]
    elif kind == "int" and (low is not None or high is not None) and choices is None:
        d.integer_range = [IntegerRange(from_value=int(-INT64_MAX if low is None else low),
                                        to_value=int(INT64_MAX if high is None else min(high, INT64_MAX)), step=1)]
    elif kind in ("float_list", "point_list", "points") and (low is not None or high is not None):
        cons.append(f"each entry in [{'-inf' if low is None else low}, {'inf' if high is None else high}]")
    d.additional_constraints = "; ".join(cons)
    return d


def _schema_descriptor(p: Param):
    extra = ""
    if p.length is not None:
        extra = f"{'num_joints' if p.length == 'n' else 'num_joints - 1'} entries"
    if p.kind in ("point_list", "points"):
        extra = "flat list [x0, y0, x1, y1, ...]"
    desc = p.description + (f" (ARM.INI: {p.arm_ini})" if p.arm_ini else "")
    if p.structural:
        desc += "; structural: fixed while the node runs"
    return _descriptor(p.name, p.kind, desc, p.unit, p.low, p.high, p.structural, p.choices, extra)


def _declare(node, name: str, kind: str, default: Any, descriptor) -> Any:
    """Declare one parameter; return its value (the override if one was given) in schema form."""
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    ros_default = _to_ros(kind, default)
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    try:
        if isinstance(ros_default, list) and not ros_default:
            # rclpy cannot infer an array type from []: declare it typed and set [] if not overridden
            node.declare_parameter(name, _ros_type(kind), descriptor)
            if name not in overrides:
                return []
        else:
            node.declare_parameter(name, ros_default, descriptor)
    except InvalidParameterTypeException:
        ov = overrides.get(name)
        given = ov.value if ov is not None else None
        coerced = None
        if kind == "float" and isinstance(given, int) and not isinstance(given, bool):
            coerced = float(given)
        elif kind in ("float_list", "point_list", "points") and isinstance(given, (list, tuple)) and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in given):
            coerced = [float(v) for v in given]
        if coerced is None:
            want = _ros_type(kind).name.lower()
            raise ConfigError(f"parameter '{name}' must be of type {want}, got {given!r}") from None
        if name in node._parameters:  # declared typed-uninitialized before the error
            node.undeclare_parameter(name)
        try:
            node.declare_parameter(name, coerced, descriptor, ignore_override=True)
        except InvalidParameterValueException as e:
            raise ConfigError(f"parameter '{name}' = {given!r} is invalid: {e}") from None
    except InvalidParameterValueException as e:
        ov = overrides.get(name)
        raise ConfigError(f"parameter '{name}' = {getattr(ov, 'value', '?')!r} is out of range or invalid "
                          f"({descriptor.additional_constraints or _range_text(descriptor)})") from e
    return _from_ros(name, kind, node.get_parameter(name).value)


def _range_text(d) -> str:
    if d.floating_point_range:
        r = d.floating_point_range[0]
        return f"range [{r.from_value}, {r.to_value}]"
    if d.integer_range:
        r = d.integer_range[0]
        return f"range [{r.from_value}, {r.to_value}]"
    return "see its description"


def _check_node_param(p: NodeParam, v: Any) -> Any:
    if p.kind == "float":
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(float(v)):
            raise ConfigError(f"parameter '{p.name}' must be a finite number, got {v!r}")
        v = float(v)
    if p.kind in ("float", "int") and (p.low is not None and v < p.low or p.high is not None and v > p.high):
        raise ConfigError(f"parameter '{p.name}' = {v} is out of range [{p.low}, {p.high}]"
                          + (f" ({p.unit})" if p.unit else ""))
    if p.kind == "float_list" and not all(math.isfinite(float(x)) for x in v):
        raise ConfigError(f"parameter '{p.name}' must hold finite numbers, got {v!r}")
    if p.choices is not None and v not in p.choices:
        raise ConfigError(f"parameter '{p.name}' = {v!r} is not one of {list(p.choices)}")
    return v


@dataclass
class NodeSetup:
    """What :func:`load_node_config` returns: the validated configuration, the node-specific
    parameter values, the joint names and the resolved configuration file."""

    cfg: Config
    params: dict[str, Any]
    joint_names: list[str]
    config_path: str


def wildcard_only_names(argv: Iterable[str], node_name: str, fq_name: str) -> set[str]:
    """Parameter names that ``argv``'s ``--params-file`` files give only in wildcard sections
    (a key with ``*``, e.g. ``/**``), not in a section for this node nor by ``-p``."""
    import yaml

    args = list(argv)
    wild: set[str] = set()
    mine: set[str] = set()
    for i, a in enumerate(args):
        if a in ("-p", "--param") and i + 1 < len(args):
            name = args[i + 1].split(":=", 1)[0]
            mine.add(name.rsplit(":", 1)[-1])
        elif a == "--params-file" and i + 1 < len(args):
            try:
                with open(args[i + 1], "rb") as f:
                    doc = yaml.safe_load(f) or {}
            except (OSError, yaml.YAMLError, UnicodeDecodeError):
                continue   # rcl has read it already; its own error would have stopped the node
            if not isinstance(doc, dict):
                continue
            for key, sec in doc.items():
                params = sec.get("ros__parameters", {}) if isinstance(sec, dict) else {}
                if not isinstance(params, dict):
                    continue
                k = str(key)
                if "*" in k:
                    wild.update(params)
                elif k.strip("/") in (node_name, fq_name.strip("/")):
                    mine.update(params)
    return wild - mine


def declare_node_parameters(node, node_kind: str, argv: Iterable[str] | None = None) -> NodeSetup:
    """Declare and validate every parameter of ``node`` (see the module docstring). ``argv``:
    the command line the node was started with (default ``sys.argv``), for its parameter files.

    Raises ConfigError naming the parameter on anything wrong, including unknown parameters."""
    import sys

    if node_kind not in NODE_PARAMS:
        raise ValueError(f"unknown node kind {node_kind!r}")
    own = COMMON_PARAMS + NODE_PARAMS[node_kind]
    overrides = dict(getattr(node, "_parameter_overrides", {}) or {})
    known = {p.name for p in own} | set(SCHEMA_BY_NAME) | {"use_sim_time", "start_type_description_service"}
    foreign = sorted((set(overrides) - known) & wildcard_only_names(sys.argv if argv is None else argv,
                                                                    node.get_name(),
                                                                    node.get_fully_qualified_name()))
    if foreign:
        node.get_logger().info(f"ignoring {foreign}: set in a wildcard (/**) section of a parameters file, "
                               "not parameters of this node")
        for name in foreign:
            overrides.pop(name)
    unknown = sorted(set(overrides) - known)
    if unknown:
        others = sorted({p.name for kind, ps in NODE_PARAMS.items() if kind != node_kind for p in ps} & set(unknown))
        hint = f" ({others} belong to other nodes)" if others else ""
        raise ConfigError(f"unknown parameter(s) {unknown} for node {node.get_name()}{hint}; this node declares "
                          f"{sorted(p.name for p in own)} and the configuration parameters listed by "
                          f"`artforms params`")
    values: dict[str, Any] = {}
    for p in own[:1]:  # config_file first: it supplies the defaults of the rest
        values[p.name] = _declare(node, p.name, p.kind, p.default,
                                  _descriptor(p.name, p.kind, p.description, p.unit, p.low, p.high, p.read_only,
                                              p.choices))
    path = config_file(values["config_file"])
    base = load_config(path)
    cfg_values: dict[str, Any] = {}
    for sp in SCHEMA:
        if sp.name != "cmac_seed":
            cfg_values[sp.name] = _declare(node, sp.name, sp.kind, base[sp.name], _schema_descriptor(sp))
    # cmac_seed follows `seed` as in a configuration file: `-p seed:=N` re-derives it (seed mod 2^31)
    # unless cmac_seed is given, by -p or by the file (then the file's value stays)
    derived = base["cmac_seed"] if cfg_values["seed"] == base["seed"] else \
        load_config(path, {"seed": cfg_values["seed"]})["cmac_seed"]
    sp = SCHEMA_BY_NAME["cmac_seed"]
    cfg_values[sp.name] = _declare(node, sp.name, sp.kind, derived, _schema_descriptor(sp))
    if "targets" in overrides and "target_file_name" not in overrides:
        cfg_values["target_file_name"] = ""   # explicit targets win over the file's target file
    cfg = make_config(cfg_values, source=f"{path} + ROS parameters of {node.get_name()}")
    for p in own[1:]:
        v = _declare(node, p.name, p.kind, p.default,
                     _descriptor(p.name, p.kind, p.description, p.unit, p.low, p.high, p.read_only, p.choices))
        values[p.name] = _check_node_param(p, v)
    names = [str(x) for x in values.pop("joint_names")] or default_joint_names(cfg.n)
    if len(names) != cfg.n or len(set(names)) != len(names) or not all(names):
        raise ConfigError(f"parameter 'joint_names' must hold {cfg.n} distinct non-empty names (num_joints = "
                          f"{cfg.n}), got {names}")
    return NodeSetup(cfg=cfg, params=values, joint_names=names, config_path=str(path))


def _refuse_sim_time(node, prm) -> str | None:
    if prm.name != "use_sim_time":
        return None
    try:
        current = bool(node.get_parameter("use_sim_time").value)
    except Exception:
        current = False
    if bool(prm.value) != current:
        return "'use_sim_time' takes effect only at start-up; restart the node with it"
    return ""


def guard_parameters(node, checks: Mapping[str, Callable[[Any], Any]], on_change: Callable[[dict], None] | None = None
                     ) -> None:
    """Install a set-parameters callback that validates a whole set before anything changes:
    a parameter not in ``checks`` (name -> validator returning the value or raising
    ConfigError) is refused as start-up only, ``use_sim_time`` changes are refused, and only
    when every value passed is ``on_change(values)`` called (it may raise ConfigError to
    refuse). For nodes without the configuration schema (the recorder)."""
    from rcl_interfaces.msg import SetParametersResult

    def on_set(params) -> SetParametersResult:
        staged: dict[str, Any] = {}
        for prm in params:
            why = _refuse_sim_time(node, prm)
            if why == "":
                continue
            if why:
                return SetParametersResult(successful=False, reason=why)
            if prm.name not in checks:
                return SetParametersResult(successful=False,
                                           reason=f"'{prm.name}' takes effect only at start-up; restart the node")
            try:
                staged[prm.name] = checks[prm.name](prm.value)
            except ConfigError as e:
                return SetParametersResult(successful=False, reason=str(e))
        if staged and on_change is not None:
            try:
                on_change(staged)
            except ConfigError as e:
                return SetParametersResult(successful=False, reason=str(e))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def load_node_config(node, node_kind: str, apply: Callable[[Config], None] | None = None,
                     runtime: Iterable[str] = (), argv: Iterable[str] | None = None) -> NodeSetup:
    """Declare + validate (:func:`declare_node_parameters`) and install a set-parameters
    callback that checks the whole set before changing anything: schema parameters are
    validated with make_config and given to ``apply`` (refused when ``apply`` is None);
    node-specific parameters in ``runtime`` may change (the node reads them again), the others
    are refused, and so is a change of ``use_sim_time``."""
    from rcl_interfaces.msg import SetParametersResult

    setup = declare_node_parameters(node, node_kind, argv)
    own = {p.name: p for p in COMMON_PARAMS + NODE_PARAMS[node_kind]}
    runtime = set(runtime)

    def on_set(params) -> SetParametersResult:
        changed_cfg: dict[str, Any] = {}
        staged: dict[str, Any] = {}
        for prm in params:
            why = _refuse_sim_time(node, prm)
            if why:
                return SetParametersResult(successful=False, reason=why)
            if prm.name in SCHEMA_BY_NAME:
                sp = SCHEMA_BY_NAME[prm.name]
                changed_cfg[prm.name] = _from_ros(sp.name, sp.kind, prm.value)
            elif prm.name in own:
                if prm.name not in runtime:
                    return SetParametersResult(successful=False,
                                               reason=f"'{prm.name}' takes effect only at start-up; restart the node")
                try:
                    staged[prm.name] = _check_node_param(own[prm.name], prm.value)
                except ConfigError as e:
                    return SetParametersResult(successful=False, reason=str(e))
        new = None
        if changed_cfg:
            if apply is None:
                return SetParametersResult(successful=False,
                                           reason="this node applies configuration changes only at start-up")
            try:
                new = make_config({**setup.cfg, **changed_cfg}, source="parameter change")
                apply(new)        # raises before it changes anything
            except ConfigError as e:
                return SetParametersResult(successful=False, reason=str(e))
        # everything passed: only now does anything change
        if new is not None:
            setup.cfg = new
        setup.params.update(staged)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return setup


def ros_args_for(params: Mapping[str, Any]) -> list[str]:
    """``--ros-args -p name:=value ...`` for a subprocess (values JSON-encoded, a YAML subset)."""
    import json

    out = ["--ros-args"]
    for k, v in params.items():
        if k.startswith("__"):
            out += ["-r", f"{k}:={v}"]
        else:
            out += ["-p", f"{k}:={json.dumps(v)}"]
    return out
