"""The in-process hierarchy of the node tests: TASK, PRIM and SERVO on one private rclpy Context
(``NodeHarness``, bounded spinning) and a probe node that publishes what a test sends; the ``ros``
fixture of test/artforms_ros/conftest.py gives a test one."""

from __future__ import annotations

from pathlib import Path

from ros_testing import NodeHarness

from geometry_msgs.msg import Point
from sensor_msgs.msg import JointState

from artforms_ros.core.contract import DEFAULT_CONTROL_SOURCES
from artforms_ros.ros.prim_node import PrimNode
from artforms_ros.ros.ros_contract import qos
from servo_sim.servo_node import ServoNode
from task_sim.task_node import TaskNode

#: the probe publishes targets and calls services as the test's own tool: a control source here
PROBE_CONTROL = [*DEFAULT_CONTROL_SOURCES, "/probe"]


class Harness(NodeHarness):
    def __init__(self, ctx, tmp: Path):
        super().__init__(ctx, tmp)
        self.pub_target = self.probe.create_publisher(Point, "target", qos("target"))
        self.pub_js = self.probe.create_publisher(JointState, "joint_states", qos("joint_states"))
        self.pub_cmd = self.probe.create_publisher(JointState, "joint_command", qos("joint_command"))
        self.pub_hand = self.probe.create_publisher(Point, "hand_position", qos("hand_position"))

    def prim(self, **kw):
        kw.setdefault("output_dir", str(self.tmp / "prim"))
        kw.setdefault("autosave_period", 0.0)
        kw.setdefault("control_sources", PROBE_CONTROL)
        return self.add(PrimNode(context=self.ctx, parameter_overrides=self.params(**kw)))

    def servo(self, **kw):
        kw.setdefault("control_sources", PROBE_CONTROL)
        return self.add(ServoNode(context=self.ctx, parameter_overrides=self.params(**kw)))

    def task(self, **kw):
        kw.setdefault("output_dir", str(self.tmp / "task"))
        kw.setdefault("exit_when_done", True)
        return self.add(TaskNode(context=self.ctx, parameter_overrides=self.params(**kw)))


def js(names, pos):
    m = JointState()
    m.name = list(names)
    m.position = [float(p) for p in pos]
    return m
