"""PRIM and TASK at the robot boundary, in one process with a private rclpy Context.

* the joint mapping: a robot whose zero is straight (URDF habit), with its own joint names, played
  by servo_sim with the same mapping; PRIM maps joint_states in and joint_command out, so the
  wire carries the robot's angles and the planner's posture is the planner's;
* the hand as PointStamped / PoseStamped (``hand_type``): hand_fk publishes it from the robot's
  joint_states, servo_sim's own Point hand is remapped away, PRIM and TASK complete their
  segments on the stamped hand (no forward-kinematics fallback in PRIM);
* a JointState without names is refused when the arm's joint names are configured.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ros_testing import NodeHarness

from geometry_msgs.msg import Point, PointStamped, PoseStamped  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from artforms_ros.core.errors import JointStateError  # noqa: E402
from artforms_ros.ros.hand_fk_node import HandFkNode  # noqa: E402
from artforms_ros.core.joint_map import JointMap  # noqa: E402
from artforms_ros.ros.prim_node import PrimNode  # noqa: E402
from artforms_ros.ros.inputs import JointStateFilter  # noqa: E402
from artforms_ros.ros.ros_contract import qos  # noqa: E402
from servo_sim.servo_node import ServoNode  # noqa: E402
from task_sim.task_node import TaskNode  # noqa: E402

NAMES = ["shoulder", "elbow", "wrist"]
URDF_CFG = "artforms:\n  joint_offsets_deg: [0.0, 180.0, 180.0]   # zero = straight\n  targets: [[0.0, 25.0]]\n"


@pytest.fixture()
def ros(ros_context, tmp_path):
    with NodeHarness(ros_context, tmp_path) as h:
        cfg = tmp_path / "urdf_arm.yaml"
        cfg.write_text(URDF_CFG)
        h.cfg = str(cfg)
        yield h


def _add(h, cls, cli_args=None, **kw):
    kw.setdefault("config_file", h.cfg)
    kw.setdefault("joint_names", NAMES)
    extra = {"cli_args": ["--ros-args", *cli_args]} if cli_args else {}
    return h.add(cls(context=h.ctx, parameter_overrides=h.params(**kw), **extra))


def _prim(h, **kw):
    kw.setdefault("output_dir", str(h.tmp / "prim"))
    kw.setdefault("autosave_period", 0.0)
    return _add(h, PrimNode, **kw)


def _task(h, **kw):
    kw.setdefault("output_dir", str(h.tmp / "task"))
    return _add(h, TaskNode, **kw)


def test_prim_maps_joint_states_in_and_commands_out(ros):
    servo = _add(ros, ServoNode, plant="kinematic")
    prim = _prim(ros)
    cmds: list[JointState] = []
    states: list[JointState] = []
    ros.probe.create_subscription(JointState, "joint_command", cmds.append, qos("joint_command", 1000))
    ros.probe.create_subscription(JointState, "joint_states", states.append, qos("joint_states", 100))
    task = _task(ros, segments=4)
    assert ros.spin_until(lambda: task.done, 60.0), (task.state, task.results)
    assert [r["reached"] for r in task.results] == [True] * 4, task.results
    jm = JointMap(NAMES, offset_rad=np.radians([0.0, 180.0, 180.0]))
    assert prim.jmap.describe() == jm.describe() and not prim.jmap.identity
    # the wire is in the robot's convention: every command within the robot's stops (give or take
    # SERVO's command margin, which clamps a step past a stop), elbow and wrist always negative
    lo, hi = jm.limits_to_robot(np.radians(prim.cfg["min_joints_deg"]), np.radians(prim.cfg["max_joints_deg"]))
    assert len(cmds) > 10 and servo.counts["refused_out_of_range"] == 0
    q = np.array([[m.position[m.name.index(n)] for n in NAMES] for m in cmds])
    margin = math.radians(servo.p["command_margin_deg"])
    assert np.all(q >= lo - margin) and np.all(q <= hi + margin)
    assert np.all(q[:, 1:] < 0.0), np.degrees(q[:3])
    # PRIM's posture is the planner's: the mapped robot posture SERVO last published
    ros.spin_until(lambda: False, 0.3)          # SERVO republishes the final posture (publish_rate)
    last = states[-1]
    robot = np.array([last.position[last.name.index(n)] for n in NAMES])
    assert prim.theta == pytest.approx(jm.to_planner(robot), abs=1e-9)
    assert prim.theta == pytest.approx(servo.plant.q, abs=1e-9)
    assert np.all(prim.theta[1:] > math.pi / 2)            # curled the planner's way, 180 = straight
    assert prim.filter.rejected_total == 0


@pytest.mark.parametrize("kind, cls", [("point_stamped", PointStamped), ("pose_stamped", PoseStamped)])
def test_prim_and_task_take_a_stamped_hand(ros, kind, cls):
    # servo_sim's own Point hand goes elsewhere: the hand comes from hand_fk as `kind`
    _add(ros, ServoNode, cli_args=["-r", "hand_position:=servo_hand"], plant="kinematic")
    fk = _add(ros, HandFkNode, hand_type=kind, frame_id="arm_base")
    prim = _prim(ros, hand_type=kind, hand_timeout=5.0)
    seen: list = []
    ros.probe.create_subscription(cls, "hand_position", seen.append, qos("hand_position", 100))
    task = _task(ros, segments=3, hand_type=kind)
    assert ros.spin_until(lambda: task.done, 60.0), (task.state, task.results)
    assert [r["reached"] for r in task.results] == [True] * 3, task.results
    assert fk.counts["published"] > 10 and seen and seen[-1].header.frame_id == "arm_base"
    assert prim.counts.get("hand_fallbacks", 0) == 0          # every step had the stamped hand
    assert prim.planner.total_steps > 0
    # a non-finite stamped hand is refused by PRIM and TASK, counted, and both keep running
    pub = ros.probe.create_publisher(cls, "hand_position", qos("hand_position"))
    bad = cls()
    pos = bad.point if kind == "point_stamped" else bad.pose.position
    pos.x, pos.y = math.nan, 1.0

    def refused() -> bool:       # best effort: published until both have seen one
        pub.publish(bad)
        return prim.counts["rejected_hand"] >= 1 and task.counts["rejected_hand"] >= 1

    assert ros.spin_until(refused, 10.0), (prim.counts["rejected_hand"], task.counts["rejected_hand"])


def test_point_hand_type_is_the_default_and_a_bad_kind_is_refused(ros):
    from artforms_ros.core.errors import ConfigError

    prim = _prim(ros)
    assert prim.p["hand_type"] == "point"
    infos = prim.get_subscriptions_info_by_topic(prim.resolve_topic_name("hand_position"))
    assert {i.topic_type for i in infos} == {"geometry_msgs/msg/Point"}
    with pytest.raises(ConfigError, match="hand_type"):
        _task(ros, hand_type="pose")


def test_unnamed_joint_states_refused_when_names_are_configured():
    def js(names, pos):
        return JointState(name=list(names), position=[float(p) for p in pos])

    f = JointStateFilter(NAMES)
    with pytest.raises(JointStateError, match="matched by name"):
        f.position(js([], [1, 2, 3]))
    assert f.rejected["unnamed"] == 1 and f.accepted == 0
    assert f.position(js(["wrist", "shoulder", "elbow"], [3, 1, 2])).tolist() == [1, 2, 3]
    # the default names (servo_sim's own arm) are still taken in arm order, or by explicit choice
    assert JointStateFilter(["joint_1", "joint_2"]).position(js([], [1, 2])).tolist() == [1, 2]
    assert JointStateFilter(NAMES, by_position=True).position(js([], [1, 2, 3])).tolist() == [1, 2, 3]
    with pytest.raises(JointStateError, match="matched by name"):
        JointStateFilter(["joint_1", "joint_2"], by_position=False).position(js([], [1, 2]))
    # a wrong name is named in the error
    with pytest.raises(JointStateError, match=r"missing \['elbow'\].*extra \['gripper'\]"):
        f.position(js(["wrist", "shoulder", "gripper"], [3, 1, 2]))
    assert f.rejected["unknown_names"] == 1


def test_prim_refuses_unnamed_joint_states_of_a_named_arm(ros, capfd):
    prim = _prim(ros)
    pub = ros.probe.create_publisher(JointState, "joint_states", qos("joint_states"))
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0)
    pub.publish(JointState(position=[1.5, -1.0, -1.0]))
    assert ros.spin_until(lambda: prim.filter.rejected["unnamed"] == 1, 5.0)
    assert prim.theta is None
    assert "matched by name" in capfd.readouterr().err
