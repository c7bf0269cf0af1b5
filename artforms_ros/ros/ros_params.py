"""ROS parameters of the hierarchy's nodes, declared from their specs
(:class:`~artforms_ros.core.params.ParamSpec`): the configuration schema (``config.SCHEMA``) and
each node's own table (``PARAMS`` in the ROS-free module beside the node, e.g. ``prim_params``).

Every node that reads the configuration (``task_sim``, ``artforms_prim``, ``servo_sim``,
``joint_command_bridge``, ``hand_fk``) declares

* ``config_file`` (string): a configuration YAML, as a path or as the name of a shipped file in
  ``config/`` (default ``seed_3joint_chained.yaml``);
* every parameter of ``config.SCHEMA``, with a ParameterDescriptor built from the schema entry:
  the description names the unit and the seed's ARM.INI name, ``FloatingPointRange`` /
  ``IntegerRange`` where the schema sets ``low``/``high`` (scalars only: ROS ranges do not apply
  to arrays, the array bounds are checked by ``config.make_config``), the choices and list
  lengths in ``additional_constraints``, ``read_only`` for ``Change.READ_ONLY`` (they shape the
  memories), dynamic typing off. The declared default is the value from ``config_file``, so
  ``ros2 param get`` shows what the node really uses;
* its own parameters (``PARAMS`` beside it, passed to :func:`load_node_config`), with
  descriptors made the same way (:func:`descriptor`).

Start-up (:func:`load_node_config`): load ``config_file`` with ``config.load_config``, then the
explicitly set ROS parameters (``--ros-args -p name:=value``, a ``--params-file``, or
``parameter_overrides=`` in tests) override it, and the whole set is validated by
``config.make_config``. Anything wrong raises :class:`~artforms_ros.core.errors.ConfigError` with a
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

At run time (``ros2 param set``) what may change is read off each spec's ``change``
(``RUNTIME``; no list of names elsewhere): the set is validated as a whole -- every node value
checked with its spec, the new configuration built with ``make_config``, refused when it
changes a configuration parameter that is not ``RUNTIME``, and handed to the node's
``apply(cfg)`` (which raises before it changes anything) -- and only then is anything changed:
a refused ``SetParametersAtomically`` changes nothing. Nodes without ``apply`` refuse every
configuration change with the reason; ``use_sim_time`` changes are refused (the clock source is
chosen at start-up). :func:`guard_parameters` gives a node without the schema (the recorder) the
same behaviour for its own parameters.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping

from artforms_ros.core.config import SCHEMA, SCHEMA_BY_NAME, Config, load_config, make_config
from artforms_ros.core.errors import ConfigError
from artforms_ros.core.joint_map import JointMap, default_joint_names, joint_map_from_config
from artforms_ros.core.params import Change, ParamSpec, coerce, describe_line, markdown_rows, runtime_names, spec_table
from artforms_ros.core.paths import DEFAULT_CONFIG, config_file

__all__ = ["COMMON_PARAMS", "NODE_TABLES", "node_tables", "own_parameters", "NODE_PARAMS", "RECORDER_PARAMS",
           "DOCUMENTED_NODE_PARAMS", "node_parameters_markdown", "describe_node_parameters", "descriptor", "declare",
           "declare_node_parameters", "load_node_config", "default_joint_names", "NodeSetup", "guard_parameters",
           "runtime_checks", "wildcard_only_names"]

INT64_MAX = 2**63 - 1

P = ParamSpec
#: declared by every node that reads the configuration (before the configuration parameters)
COMMON_PARAMS: tuple[ParamSpec, ...] = (
    P("config_file", DEFAULT_CONFIG, "str", "configuration YAML: a path or the name of a shipped file in config/",
      change=Change.READ_ONLY),
    P("joint_names", [], "str_list", "joint names in arm order (empty: joint_1 .. joint_n)", change=Change.READ_ONLY),
)

#: the nodes that read the configuration, by node (console script) name -> the ROS-free module
#: beside the node (``x_node.py`` -> ``x_params.py``) that holds its ``NODE_NAME`` and ``PARAMS``
NODE_TABLES: dict[str, str] = {
    "artforms_prim": "artforms_ros.ros.prim_params",
    "servo_sim": "servo_sim.servo_params",
    "joint_command_bridge": "servo_sim.bridge_params",
    "hand_fk": "artforms_ros.ros.hand_fk_params",
    "task_sim": "task_sim.task_params",
}
#: the recorder and the Foxglove relay declare no configuration, only their own ``PARAMS``
RECORDER_TABLE = ("artforms_record", "artforms_ros.ros.recorder_params")
FOXGLOVE_TABLE = ("artforms_foxglove", "artforms_ros.ros.foxglove_params")
_ALL_TABLES: dict[str, str] = {**NODE_TABLES, RECORDER_TABLE[0]: RECORDER_TABLE[1], FOXGLOVE_TABLE[0]: FOXGLOVE_TABLE[1]}


@functools.cache
def node_tables() -> dict[str, tuple[ParamSpec, ...]]:
    """Every node's own table by node (console script) name, the recorder's and the Foxglove
    relay's last."""
    import importlib

    return {name: tuple(importlib.import_module(mod).PARAMS) for name, mod in _ALL_TABLES.items()}


def own_parameters(name: str) -> tuple[ParamSpec, ...]:
    """Everything node ``name`` (console script or node name) declares besides the configuration:
    :data:`COMMON_PARAMS` + its table for a configured node, its table for the recorder."""
    import importlib

    for console, mod in _ALL_TABLES.items():
        if name in (console, importlib.import_module(mod).NODE_NAME):
            return (COMMON_PARAMS if console in NODE_TABLES else ()) + node_tables()[console]
    raise KeyError(f"no node named {name!r}")


def __getattr__(name: str) -> Any:
    """``NODE_PARAMS`` (the configured nodes' tables), ``RECORDER_PARAMS`` and
    ``DOCUMENTED_NODE_PARAMS`` (all of them), read from the node modules when first asked for."""
    if name == "NODE_PARAMS":
        return {k: v for k, v in node_tables().items() if k in NODE_TABLES}
    if name == "RECORDER_PARAMS":
        return node_tables()[RECORDER_TABLE[0]]
    if name == "DOCUMENTED_NODE_PARAMS":
        return node_tables()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def node_parameters_markdown() -> Iterable[str]:
    """Every node's own parameters as Markdown tables (the second part of docs/parameters.md)."""
    yield "## Node parameters"
    yield ""
    yield ("Besides the configuration parameters above (declared by `task_sim`, `artforms_prim`, `servo_sim`, "
           "`joint_command_bridge` and `hand_fk`), each node declares its own, from the table `PARAMS` in the "
           "module beside it (`prim_node.py` -> `prim_params.py`). At run time *changeable* ones take a new value (`artforms param`; a set is checked as a "
           "whole before anything changes), *read-only* ones are declared read-only, the others are refused "
           "with the reason: restart the node with the new value.")
    yield ""
    sections = [("every node above", COMMON_PARAMS)] + list(node_tables().items())
    for node, params in sections:
        yield f"### `{node}`" if node in node_tables() else f"### {node}"
        yield ""
        yield from markdown_rows(params)
        yield ""


def describe_node_parameters() -> Iterable[str]:
    """Lines documenting every node's own parameters (for ``artforms params``)."""
    sections = [("every node (task_sim, artforms_prim, servo_sim, joint_command_bridge, hand_fk)", COMMON_PARAMS)]
    for node, params in [*sections, *node_tables().items()]:
        yield ""
        yield f"node parameters of {node}:"
        for p in params:
            yield "  " + describe_line(p)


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


def descriptor(p: ParamSpec):
    """The ParameterDescriptor of a spec: description with unit and ARM.INI name, the ROS range
    of a scalar (arrays: in ``additional_constraints``, checked by :func:`coerce`), choices, list
    lengths, ``read_only`` for :attr:`Change.READ_ONLY`, dynamic typing off."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    text = p.description + (f" (ARM.INI: {p.arm_ini})" if p.arm_ini else "")
    if p.read_only:
        text += "; read-only: fixed while the node runs"
    text += f" [{p.unit}]" if p.unit else ""
    d = ParameterDescriptor(name=p.name, type=int(_ros_type(p.kind).value), description=text,
                            read_only=p.read_only, dynamic_typing=False)
    cons = []
    if p.choices is not None:
        cons.append(f"one of {list(p.choices)}")
    if p.length is not None:
        cons.append(f"{'num_joints' if p.length == 'n' else 'num_joints - 1'} entries")
    if p.kind in ("point_list", "points"):
        cons.append("flat list [x0, y0, x1, y1, ...]")
    low, high = p.low, p.high
    if p.kind == "float" and (low is not None or high is not None):
        d.floating_point_range = [FloatingPointRange(from_value=float(-math.inf if low is None else low),
                                                     to_value=float(math.inf if high is None else high), step=0.0)]
    elif p.kind == "int" and (low is not None or high is not None) and p.choices is None:
        d.integer_range = [IntegerRange(from_value=int(-INT64_MAX if low is None else low),
                                        to_value=int(INT64_MAX if high is None else min(high, INT64_MAX)), step=1)]
    elif low is not None or high is not None:
        cons.append(f"each entry in [{'-inf' if low is None else low}, {'inf' if high is None else high}]")
    d.additional_constraints = "; ".join(cons)
    return d


def declare(node, p: ParamSpec, default: Any = None) -> Any:
    """Declare one parameter from its spec (``default``: instead of the spec's, e.g. the value
    from the configuration file); return its value (the override if one was given) in spec
    form, checked with :func:`coerce`. ConfigError naming the parameter otherwise."""
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    name, kind, desc = p.name, p.kind, descriptor(p)
    default = p.default if default is None else default

    ros_default = _to_ros(kind, default)
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    try:
        if isinstance(ros_default, list) and not ros_default:
            # rclpy cannot infer an array type from []: declare it typed and set [] if not overridden
            node.declare_parameter(name, _ros_type(kind), desc)
            if name not in overrides:
                return []
        else:
            node.declare_parameter(name, ros_default, desc)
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
            node.declare_parameter(name, coerced, desc, ignore_override=True)
        except InvalidParameterValueException as e:
            raise ConfigError(f"parameter '{name}' = {given!r} is invalid: {e}") from None
    except InvalidParameterValueException as e:
        ov = overrides.get(name)
        raise ConfigError(f"parameter '{name}' = {getattr(ov, 'value', '?')!r} is out of range or invalid "
                          f"({desc.additional_constraints or _range_text(desc)})") from e
    return coerce(p, _from_ros(name, kind, node.get_parameter(name).value))


def _range_text(d) -> str:
    if d.floating_point_range:
        r = d.floating_point_range[0]
        return f"range [{r.from_value}, {r.to_value}]"
    if d.integer_range:
        r = d.integer_range[0]
        return f"range [{r.from_value}, {r.to_value}]"
    return "see its description"


@dataclass
class NodeSetup:
    """What :func:`load_node_config` returns: the validated configuration, the node-specific
    parameter values, the joint names, the joint mapping between the robot's convention and the
    planner's (``joint_directions`` / ``joint_offsets_deg``, read-only) and the resolved
    configuration file."""

    cfg: Config
    params: dict[str, Any]
    joint_names: list[str]
    jmap: JointMap
    config_path: str


def params_file_sections(path: str | os.PathLike) -> list[tuple[str, dict[str, Any]]]:
    """(section key, its ``ros__parameters``) of each section of a ROS 2 parameter file, in file
    order. ConfigError naming the file when it cannot be read or is not a parameter file."""
    import yaml

    try:
        with open(path, "rb") as f:
            doc = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError, UnicodeDecodeError) as e:
        raise ConfigError(f"parameter file {path}: {e}") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"parameter file {path}: not a mapping of node names to ros__parameters")
    out = []
    for key, sec in doc.items():
        params = sec.get("ros__parameters", {}) if isinstance(sec, dict) else {}
        if isinstance(params, dict):
            out.append((str(key), params))
    return out


def _section_is_for(key: str, node_name: str, fq_name: str) -> bool:
    return key.strip("/") in (node_name, fq_name.strip("/"))


def params_file_value(path: str | os.PathLike, name: str, node_name: str, namespace: str = "") -> Any:
    """The value parameter ``name`` of node ``node_name`` in ``namespace`` gets from a parameter
    file: its own section (its fully qualified name, ``/ns/node``; ``node`` alone is ``/node``)
    over a wildcard one (a key with ``*``, e.g. ``/**``); None when the file does not give it. ConfigError as
    :func:`params_file_sections`."""
    fq = "/" + "/".join(x for x in (namespace.strip("/"), node_name) if x)
    wild = mine = None
    for key, params in params_file_sections(path):
        if name not in params:
            continue
        if "*" in key:
            wild = params[name]
        elif "/" + key.strip("/") == fq:   # as rcl reads a section's name: fully qualified
            mine = params[name]
    return mine if mine is not None else wild


def wildcard_only_names(argv: Iterable[str], node_name: str, fq_name: str) -> set[str]:
    """Parameter names that ``argv``'s ``--params-file`` files give only in wildcard sections
    (a key with ``*``, e.g. ``/**``), not in a section for this node nor by ``-p``."""
    args = list(argv)
    wild: set[str] = set()
    mine: set[str] = set()
    for i, a in enumerate(args):
        if a in ("-p", "--param") and i + 1 < len(args):
            name = args[i + 1].split(":=", 1)[0]
            mine.add(name.rsplit(":", 1)[-1])
        elif a == "--params-file" and i + 1 < len(args):
            try:
                sections = params_file_sections(args[i + 1])
            except ConfigError:
                continue   # rcl has read it already; its own error would have stopped the node
            for key, params in sections:
                if "*" in key:
                    wild.update(params)
                elif _section_is_for(key, node_name, fq_name):
                    mine.update(params)
    return wild - mine


def _own_table(params: Iterable[ParamSpec]) -> dict[str, ParamSpec]:
    own = spec_table(COMMON_PARAMS, params)
    clash = sorted({p.name for p in own} & set(SCHEMA_BY_NAME))
    if clash:
        raise ConfigError(f"node parameters {clash} are configuration parameters too; rename them")
    return {p.name: p for p in own}


def declare_node_parameters(node, params: Iterable[ParamSpec], argv: Iterable[str] | None = None) -> NodeSetup:
    """Declare and validate every parameter of ``node``: :data:`COMMON_PARAMS`, the
    configuration schema and ``params``, the node's own table (see the module docstring).
    ``argv``: the command line the node was started with (default ``sys.argv``), for its
    parameter files.

    Raises ConfigError naming the parameter on anything wrong, including unknown parameters."""
    import sys

    own = _own_table(params)
    overrides = dict(getattr(node, "_parameter_overrides", {}) or {})
    known = set(own) | set(SCHEMA_BY_NAME) | {"use_sim_time", "start_type_description_service"}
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
        others = sorted({p.name for ps in node_tables().values() for p in ps} & set(unknown))
        hint = f" ({others} belong to other nodes)" if others else ""
        raise ConfigError(f"unknown parameter(s) {unknown} for node {node.get_name()}{hint}; this node declares "
                          f"{sorted(own)} and the configuration parameters listed by `artforms params`")
    # config_file first: it supplies the defaults of the configuration parameters
    path = config_file(declare(node, own["config_file"]))
    base = load_config(path)
    cfg_values: dict[str, Any] = {}
    for sp in SCHEMA:
        if sp.name != "cmac_seed":
            cfg_values[sp.name] = declare(node, sp, base[sp.name])
    # cmac_seed follows `seed` as in a configuration file: `-p seed:=N` re-derives it (seed mod 2^31)
    # unless cmac_seed is given, by -p or by the file (then the file's value stays)
    derived = base["cmac_seed"] if cfg_values["seed"] == base["seed"] else \
        load_config(path, {"seed": cfg_values["seed"]})["cmac_seed"]
    cfg_values["cmac_seed"] = declare(node, SCHEMA_BY_NAME["cmac_seed"], derived)
    if "targets" in overrides and "target_file_name" not in overrides:
        cfg_values["target_file_name"] = ""   # explicit targets win over the file's target file
    cfg = make_config(cfg_values, source=f"{path} + ROS parameters of {node.get_name()}")
    if not ({"targets", "target_file_name"} & set(overrides)):
        cfg.task_source = base.task_source   # a file without targets stays one (config.require_targets)
    values = {name: declare(node, p) for name, p in own.items() if name != "config_file"}
    values["config_file"] = node.get_parameter("config_file").value
    names = [str(x) for x in values.pop("joint_names")] or default_joint_names(cfg.n)
    if len(names) != cfg.n or len(set(names)) != len(names) or not all(names):
        raise ConfigError(f"parameter 'joint_names' must hold {cfg.n} distinct non-empty names (num_joints = "
                          f"{cfg.n}), got {names}")
    return NodeSetup(cfg=cfg, params=values, joint_names=names, jmap=joint_map_from_config(cfg, names),
                     config_path=str(path))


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


def _start_up_only(name: str) -> str:
    return f"'{name}' takes effect only at start-up; restart the node"


def runtime_checks(params: Iterable[ParamSpec]) -> dict[str, Callable[[Any], Any]]:
    """name -> value check (ROS value in, spec form out) of the specs that may change at run time."""
    return {p.name: functools.partial(lambda p, v: coerce(p, _from_ros(p.name, p.kind, v)), p)
            for p in params if p.runtime_changeable}


def guard_parameters(node, checks: Mapping[str, Callable[[Any], Any]], on_change: Callable[[dict], None] | None = None
                     ) -> None:
    """Install a set-parameters callback that validates a whole set before anything changes:
    a parameter not in ``checks`` (name -> validator returning the value or raising
    ConfigError; :func:`runtime_checks` makes them from a node's table) is refused as start-up
    only, ``use_sim_time`` changes are refused, and only when every value passed is
    ``on_change(values)`` called (it may raise ConfigError to refuse). For nodes without the
    configuration schema (the recorder)."""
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
                return SetParametersResult(successful=False, reason=_start_up_only(prm.name))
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


def load_node_config(node, params: Iterable[ParamSpec], apply: Callable[[Config], None] | None = None,
                     argv: Iterable[str] | None = None) -> NodeSetup:
    """Declare + validate (:func:`declare_node_parameters`) and install a set-parameters
    callback that checks the whole set before changing anything. What may change is read off
    the specs (:attr:`ParamSpec.change`): read-only ones ROS refuses; configuration parameters
    marked RUNTIME are validated with make_config and given to ``apply`` (every configuration
    change is refused when ``apply`` is None, the others always); the node's own RUNTIME
    parameters are checked and stored in ``setup.params`` (the node reads them from there when
    it uses them), the others are refused, and so is a change of ``use_sim_time``."""
    from rcl_interfaces.msg import SetParametersResult

    params = tuple(params)
    setup = declare_node_parameters(node, params, argv)
    checks = runtime_checks(_own_table(params).values())
    schema_runtime = runtime_names(SCHEMA)

    def on_set(prms) -> SetParametersResult:
        changed_cfg: dict[str, Any] = {}
        staged: dict[str, Any] = {}
        for prm in prms:
            why = _refuse_sim_time(node, prm)
            if why:
                return SetParametersResult(successful=False, reason=why)
            if prm.name in SCHEMA_BY_NAME:
                sp = SCHEMA_BY_NAME[prm.name]
                changed_cfg[prm.name] = _from_ros(sp.name, sp.kind, prm.value)
            elif prm.name in checks:
                try:
                    staged[prm.name] = checks[prm.name](prm.value)
                except ConfigError as e:
                    return SetParametersResult(successful=False, reason=str(e))
            elif why is None:
                return SetParametersResult(successful=False, reason=_start_up_only(prm.name))
        new = None
        if changed_cfg:
            if apply is None:
                return SetParametersResult(successful=False,
                                           reason="this node applies configuration changes only at start-up")
            if "targets" in changed_cfg and "target_file_name" not in changed_cfg:
                changed_cfg["target_file_name"] = ""   # as at start-up: explicit targets win over the file
            try:
                new = make_config({**setup.cfg, **changed_cfg}, source="parameter change")
                bad = sorted(k for k in new if new[k] != setup.cfg[k] and k not in schema_runtime)
                if bad:
                    raise ConfigError(f"{bad} cannot change while {node.get_name()} runs; restart it")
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
    """``--ros-args [--params-file F] -r ... -p name:=value ...`` for a subprocess (values
    JSON-encoded, a YAML subset). Keys ``__node`` / ``__ns`` are the node's name and namespace,
    ``__remap:FROM`` a topic remapping (``-r FROM:=value``), ``__params_file`` a parameter file
    (the ``-p`` values after it win)."""
    import json

    out = ["--ros-args"]
    if params.get("__params_file"):
        out += ["--params-file", str(params["__params_file"])]
    for k, v in params.items():
        if k == "__params_file":
            continue
        if k.startswith("__remap:"):
            out += ["-r", f"{k[len('__remap:'):]}:={v}"]
        elif k.startswith("__"):
            out += ["-r", f"{k}:={v}"]
        else:
            out += ["-p", f"{k}:={json.dumps(v)}"]
    return out
