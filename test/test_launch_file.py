"""launch/hierarchy_launch.py without a ROS 2 distribution: ``launch`` / ``launch_ros`` are replaced by
recording stand-ins, so what the file asks the launch system for (nodes, their namespace and
parameters, the recorder's bag) is checked; the launch system itself is not exercised here."""

from __future__ import annotations

import importlib.util
import os
import re
import sys
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _Config(_Recorded):
    def perform(self, context):
        return context[self.args[0]]


@pytest.fixture()
def launch_file(monkeypatch):
    mods = {"launch": ["LaunchDescription"],
            "launch.actions": ["DeclareLaunchArgument", "EmitEvent", "LogInfo", "OpaqueFunction",
                               "RegisterEventHandler", "SetEnvironmentVariable"],
            "launch.event_handlers": ["OnProcessExit"], "launch.events": ["Shutdown"],
            "launch.substitutions": [], "launch_ros": [], "launch_ros.actions": ["Node"]}
    for name, classes in mods.items():
        m = types.ModuleType(name)
        for c in classes:
            setattr(m, c, type(c, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, name, m)
    sys.modules["launch.substitutions"].LaunchConfiguration = _Config
    spec = importlib.util.spec_from_file_location("hierarchy_launch", ROOT / "launch" / "hierarchy_launch.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _actions(mod, **given):
    desc = mod.generate_launch_description()
    items = desc.args[0]
    context = {a.args[0]: a.kwargs["default_value"] for a in items if type(a).__name__ == "DeclareLaunchArgument"}
    context.update(given)
    fn = next(a for a in items if type(a).__name__ == "OpaqueFunction").kwargs["function"]
    return {a.kwargs["name"]: a for a in fn(context) if type(a).__name__ == "Node"}, context


def test_launch_takes_namespace_joint_names_and_names_its_own_bag(launch_file):
    nodes, ctx = _actions(launch_file, namespace="/arm_left", joint_names="shoulder, elbow,wrist", segments="20")
    assert set(nodes) == {"servo_sim", "artforms_prim", "task_sim", "bag_recorder"}
    assert {n.kwargs["namespace"] for n in nodes.values()} == {"/arm_left"}
    for name in ("servo_sim", "artforms_prim", "task_sim"):
        assert nodes[name].kwargs["parameters"][0]["joint_names"] == ["shoulder", "elbow", "wrist"]
    assert nodes["task_sim"].kwargs["parameters"][0]["segments"] == 20
    bag = nodes["bag_recorder"].kwargs["parameters"][0]["output"]
    out = nodes["artforms_prim"].kwargs["parameters"][0]["output_dir"]
    assert re.fullmatch(rf"bags/run_\d{{8}}_\d{{6}}_{os.getpid()}", bag), bag
    assert re.fullmatch(rf"runs/launch_\d{{8}}_\d{{6}}_{os.getpid()}", out), out
    assert nodes["servo_sim"].kwargs["parameters"][0]["feedforward_file"] == f"{out}/servo_feedforward.npz"
    assert ctx["bag"] == "" and ctx["joint_names"] != ""


def test_launch_defaults_and_explicit_values(launch_file):
    nodes, _ = _actions(launch_file)
    assert {n.kwargs["namespace"] for n in nodes.values()} == {""}
    assert all("joint_names" not in n.kwargs["parameters"][0] for name, n in nodes.items() if name != "bag_recorder")
    nodes, _ = _actions(launch_file, bag="bags/mine", output_dir="runs/mine", record="false",
                        joint_names="['a', 'b', 'c']")
    assert "bag_recorder" not in nodes
    assert nodes["artforms_prim"].kwargs["parameters"][0]["output_dir"] == "runs/mine"
    assert nodes["servo_sim"].kwargs["parameters"][0]["joint_names"] == ["a", "b", "c"]
    assert launch_file.joint_names_argument("") == [] and launch_file.joint_names_argument("[x,y]") == ["x", "y"]
