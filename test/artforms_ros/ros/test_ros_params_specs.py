"""Every node declares exactly its specs (COMMON_PARAMS + the configuration + its own PARAMS, or the
recorder's PARAMS), with read_only as the spec says, and a running node takes or refuses each
parameter as its spec's ``change`` says: RUNTIME taken (and stored), RESTART refused with the
reason, READ_ONLY refused by ROS. Nothing here lists which parameter is which: it is read off
the specs, so a spec with a wrong flag or a node that ignores its flag fails."""

from __future__ import annotations

import math

import pytest
from rclpy.parameter import Parameter

from artforms_ros.core.config import SCHEMA
from artforms_ros.core.params import Change, ParamSpec
from artforms_ros.ros.ros_params import COMMON_PARAMS, node_tables
from ros_testing import NodeHarness

IMPLICIT = {"use_sim_time", "start_type_description_service"}


def _make(kind: str, ctx, tmp_path):
    if kind == "artforms_prim":
        from artforms_ros.ros.prim_node import PrimNode

        return PrimNode(context=ctx, parameter_overrides=[Parameter("output_dir", value=str(tmp_path / "prim")),
                                                          Parameter("autosave_period", value=0.0)])
    if kind == "servo_sim":
        from servo_sim.servo_node import ServoNode

        return ServoNode(context=ctx, parameter_overrides=[Parameter("plant", value="kinematic")])
    if kind == "joint_command_bridge":
        from servo_sim.bridge_node import JointCommandBridge

        return JointCommandBridge(context=ctx)
    if kind == "hand_fk":
        from artforms_ros.ros.hand_fk_node import HandFkNode

        return HandFkNode(context=ctx)
    if kind == "task_sim":
        from task_sim.task_node import TaskNode

        return TaskNode(context=ctx, parameter_overrides=[Parameter("output_dir", value=str(tmp_path / "task")),
                                                          Parameter("exit_when_done", value=False)])
    if kind == "artforms_record":
        from artforms_ros.ros.recorder_node import BagRecorder

        return BagRecorder(str(tmp_path / "bag"), context=ctx)
    if kind == "artforms_foxglove":
        from artforms_ros.ros.foxglove_node import FoxgloveRelay

        return FoxgloveRelay(context=ctx, parameter_overrides=[Parameter("port", value=0)])
    raise AssertionError(kind)


def _other(p: ParamSpec, v):
    """A valid value of ``p`` other than ``v`` (a small step inside its range / another choice)."""
    if p.choices is not None:
        return next(c for c in p.choices if c != v)
    if p.kind == "bool":
        return not v
    if p.kind in ("int", "float"):
        step = 1 if p.kind == "int" else 1e-3 * max(1.0, abs(v))
        up = v + step
        return up if p.high is None or up <= p.high else v - step
    if p.kind == "str":
        return v + "_other"
    if p.kind == "str_list":
        return [*v, "other"]
    if p.kind == "float_list":
        return [x + (1e-3 if p.high is None or x + 1e-3 <= p.high else -1e-3) for x in v] or [1.0]
    if p.kind in ("point_list", "points"):
        return [float(c) + 0.5 for pt in v for c in pt] + [0.0, 20.0]
    raise AssertionError(p.kind)


def _ros_value(p: ParamSpec, v):
    if p.kind in ("point_list", "points") and v and isinstance(v[0], (list, tuple)):
        return [float(c) for pt in v for c in pt]
    return v


def _get(node, name: str):
    """The declared value as a list/scalar; an empty array is declared typed but uninitialised
    (rclpy cannot type [] itself), which reads as []."""
    from rclpy.exceptions import ParameterUninitializedException

    try:
        v = node.get_parameter(name).value
    except ParameterUninitializedException:
        return []
    return v if isinstance(v, (bool, int, float, str)) else list(v)


NODES = list(node_tables())


@pytest.mark.parametrize("kind", NODES)
def test_a_node_declares_its_specs_and_takes_or_refuses_each_as_its_flag_says(kind, ros_context, tmp_path):
    own = node_tables()[kind]
    configured = kind not in ("artforms_record", "artforms_foxglove")
    specs = {p.name: p for p in ((*COMMON_PARAMS, *SCHEMA, *own) if configured else own)}
    h = NodeHarness(ros_context, tmp_path)
    node = h.add(_make(kind, ros_context, tmp_path))
    try:
        # every declared parameter has a spec, every spec is declared, read_only as the spec says
        assert set(node._parameters) - IMPLICIT == set(specs)
        for name, p in specs.items():
            d = node.describe_parameter(name)
            assert d.read_only == p.read_only, name
            assert p.description.split(";")[0][:40] in d.description, name
        taken = refused = 0
        own_names = {p.name for p in own} | {p.name for p in COMMON_PARAMS}
        for name, p in specs.items():
            before = _get(node, name)
            current = node.cfg[name] if configured and name not in own_names else (
                node.p[name] if configured and name in node.p else before)
            if isinstance(current, float) and not math.isfinite(current):
                continue
            new = _other(p, list(current) if isinstance(current, (list, tuple)) else current)
            r = node.set_parameters_atomically([Parameter(name, value=_ros_value(p, new))])
            # configuration parameters change only in the node that applies them (PRIM)
            applies = name in own_names or kind == "artforms_prim"
            if p.change is Change.RUNTIME and applies:
                assert r.successful, (name, r.reason)
                stores = [node.p] if name in own_names else [node.cfg, node.planner.cfg]   # PRIM's planner too
                for store in stores:
                    assert store[name] == pytest.approx(new) if p.kind in ("float", "float_list") else \
                        store[name] == new, name
                taken += 1
            else:
                assert not r.successful, name
                if p.change is Change.READ_ONLY:
                    assert "read-only" in r.reason, (name, r.reason)
                else:
                    assert "start-up" in r.reason or "cannot change while" in r.reason or name in r.reason, \
                        (name, r.reason)
                assert _get(node, name) == before, name
                refused += 1
        assert refused > 0 and (taken > 0) == any(p.runtime_changeable for p in specs.values()
                                                  if p.name in own_names or kind == "artforms_prim")
    finally:
        h.close()


def test_a_new_diagnostics_period_takes_effect_on_a_running_node(ros_context, tmp_path):
    """hand_fk and the bridge publish health on a timer: a run-time change moves the timer."""
    from diagnostic_msgs.msg import DiagnosticArray

    from artforms_ros.ros.hand_fk_node import HandFkNode
    from servo_sim.bridge_node import JointCommandBridge

    h = NodeHarness(ros_context, tmp_path)
    try:
        nodes = [h.add(HandFkNode(context=ros_context)), h.add(JointCommandBridge(context=ros_context))]
        seen: list[str] = []
        h.probe.create_subscription(DiagnosticArray, "/diagnostics",
                                    lambda m: seen.extend(s.name for s in m.status), 100)
        for n in nodes:
            assert n.health_timer.timer_period_ns == 1_000_000_000
            assert n.set_parameters([Parameter("diagnostics_period", value=0.05)])[0].successful
        want = {"hand_fk: health", "joint_command_bridge: health"}
        assert h.spin_until(lambda: want <= set(seen) and all(n.health_timer.timer_period_ns == 50_000_000
                                                               for n in nodes), 10.0), (seen, [
            n.health_timer.timer_period_ns for n in nodes])
    finally:
        h.close()
