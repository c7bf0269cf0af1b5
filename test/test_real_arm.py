"""A robot that is not servo_sim, end to end: a stand-in ros2_control-style driver (separate process,
test/urdf_arm_driver.py) whose joint zero is straight (URDF habit), with its own joint names in
its own order on a global, RELIABLE /joint_states, Float64MultiArray commands in a third order
and no hand; joint_command_bridge and hand_fk (separate processes) adapt it; `artforms
check-driver` passes 10 of 10 runs, each a fresh DDS participant (so discovery, and the first
command racing it, happen every time). Domains 70..79, this file only."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from artforms_ros.check_driver import RULES, CheckOptions, check_driver  # noqa: E402
from artforms_ros.launcher import node_env  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = 70 + (os.getpid() % 5) * 2          # 70..79: DOMAIN (the arm), DOMAIN + 1 (in-process hand_fk)
NAMES = ["shoulder", "elbow", "wrist"]         # the planner's order, base to hand
JS_ORDER = ["wrist", "shoulder", "elbow"]      # the driver's joint_states order
CTRL_ORDER = ["elbow", "wrist", "shoulder"]    # the controller's command order
URDF_CFG = """artforms:
  joint_offsets_deg: [0.0, 180.0, 180.0]   # zero = straight: the planner's 180
  home_posture_deg: [90.0, 120.0, 120.0]
"""


def _spawn(argv, env, log):
    return subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(procs):
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, 2)
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, 9)
            p.wait()


@pytest.fixture()
def urdf_arm(tmp_path, monkeypatch):
    """driver + bridge + hand_fk processes in /arm; yields (config path, env)."""
    cfg = tmp_path / "urdf_arm.yaml"
    cfg.write_text(URDF_CFG)
    env = node_env(DOMAIN)
    for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(k, env[k])
    names = "[" + ", ".join(f"'{n}'" for n in NAMES) + "]"
    ctrl = "[" + ", ".join(f"'{n}'" for n in CTRL_ORDER) + "]"
    log = open(tmp_path / "nodes.log", "wb")
    procs = [
        _spawn([sys.executable, str(ROOT / "test" / "urdf_arm_driver.py"), "--ns", "/arm", "--names", ",".join(NAMES),
                "--order", ",".join(JS_ORDER), "--controller", ",".join(CTRL_ORDER), "--home", "90,-60,-60",
                "--lower", "10,-170,-170", "--upper", "210,30,30"], env, log),
        _spawn([sys.executable, "-m", "servo_sim.bridge_node", "--ros-args", "-r", "__ns:=/arm",
                "-p", f"config_file:={cfg}", "-p", f"joint_names:={names}", "-p", f"controller_joints:={ctrl}",
                "-p", "output:=forward"], env, log),
        _spawn([sys.executable, "-m", "artforms_ros.hand_fk_node", "--ros-args", "-r", "__ns:=/arm",
                "-p", f"config_file:={cfg}", "-p", f"joint_names:={names}", "-p", "joint_states_topic:=/joint_states",
                "-p", "hand_type:=point_stamped"], env, log),
    ]
    try:
        yield cfg, tmp_path / "nodes.log"
    finally:
        _stop(procs)
        log.close()
        text = (tmp_path / "nodes.log").read_text(errors="replace")
        assert "Traceback" not in text, text


def test_check_driver_passes_10_of_10_on_a_zero_is_straight_robot(urdf_arm):
    cfg, log = urdf_arm
    opts = CheckOptions(timeout=15.0, stale_s=1.0, joint_states_topic="/joint_states", hand_type="point_stamped")
    passed, reports = 0, []
    for _ in range(10):
        rep = check_driver("/arm", cfg, joint_names=NAMES, options=opts)
        reports.append(rep)
        passed += rep.passed
    failed = [r.text() for r in reports if not r.passed]
    assert passed == 10, "\n\n".join(failed) + "\n" + log.read_text(errors="replace")[-3000:]
    resent = sum(c["sends"] - 1 for r in reports for c in r.result("reaches_commands").details["commands"])
    print(f"10/10 check-driver runs passed; commands re-sent {resent} times over the 10 runs")
    rep = reports[-1]
    assert [r.rule for r in rep.results] == list(RULES)
    # the robot reported 90/-60/-60 deg: mapped, the planner's 90/120/120 (inside the stops)
    first = reports[0].result("inside_stops").details["posture_deg"]
    assert first == pytest.approx([90.0, 120.0, 120.0], abs=0.1)
    assert "clamped" in rep.result("honours_limits").reason
    hand = rep.result("hand_position").details
    assert hand["worst_distance"] < 1e-6 and len(hand["postures"]) >= 5     # hand_fk: exact FK of the pair


def test_check_driver_without_the_mapping_refuses_to_move_the_robot(urdf_arm):
    """The same robot checked with the identity mapping: its posture (90/-60/-60) is outside the
    stops; the check says so, suggests the offsets and commands nothing."""
    cfg, _ = urdf_arm
    plain = cfg.with_name("identity.yaml")
    plain.write_text("artforms:\n  home_posture_deg: [90.0, 120.0, 120.0]\n")
    rep = check_driver("/arm", plain, joint_names=NAMES,
                       options=CheckOptions(timeout=15.0, joint_states_topic="/joint_states",
                                            hand_type="point_stamped"))
    assert rep.result("responds").passed and not rep.passed
    r = rep.result("inside_stops")
    assert not r.passed and "elbow -60.0 deg" in r.reason and "joint_offsets_deg [0, 180, 180" in r.reason
    assert all(x.reason.startswith("not checked") for x in rep.results[2:])
    # and the robot did not move: a second, mapped check starts from its home posture
    again = check_driver("/arm", cfg, joint_names=NAMES, options=CheckOptions(
        timeout=15.0, joint_states_topic="/joint_states", hand_type="point_stamped", stale_s=0.3))
    assert again.result("inside_stops").details["posture_deg"] == pytest.approx([90.0, 120.0, 120.0], abs=1e-6)


def test_hand_fk_maps_matches_by_name_and_rejects_bad_joint_states(monkeypatch, tmp_path):
    """In-process: robot-convention joint_states in any order -> the planner FK hand as
    PoseStamped with the joint sample's stamp; bad samples rejected and counted."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from artforms_ros.arm import fk
    from artforms_ros.hand import hand_xy
    from artforms_ros.hand_fk_node import HandFkNode
    from artforms_ros.ros_util import qos

    cfg = tmp_path / "urdf_arm.yaml"
    cfg.write_text(URDF_CFG)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN + 1)
    ex = SingleThreadedExecutor(context=ctx)
    try:
        node = HandFkNode(context=ctx, parameter_overrides=[
            Parameter("config_file", value=str(cfg)), Parameter("joint_names", value=NAMES),
            Parameter("hand_type", value="pose_stamped"), Parameter("frame_id", value="arm_base")])
        probe = Node("probe", context=ctx)
        got = []
        probe.create_subscription(PoseStamped, "hand_position", got.append, qos("hand_position", 100))
        pub = probe.create_publisher(JointState, "joint_states", qos("joint_states"))
        ex.add_node(node)
        ex.add_node(probe)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not (pub.get_subscription_count() and node.pub.get_subscription_count()):
            ex.spin_once(timeout_sec=0.01)
        robot = {"shoulder": 1.2, "elbow": -0.7, "wrist": -0.4}
        m = JointState(name=JS_ORDER, position=[robot[n] for n in JS_ORDER])
        m.header.stamp.sec, m.header.stamp.nanosec = 42, 7
        for bad in (JointState(name=["a", "b", "c"], position=[0.0] * 3), JointState(name=NAMES, position=[math.nan] * 3)):
            pub.publish(bad)
        pub.publish(m)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and not got:
            ex.spin_once(timeout_sec=0.01)
        assert len(got) == 1
        planner = np.array([robot["shoulder"], robot["elbow"] + math.pi, robot["wrist"] + math.pi])
        assert hand_xy(got[0]) == pytest.approx(fk(planner, np.array([10.0, 12.0, 15.0])), abs=1e-9)
        assert (got[0].header.stamp.sec, got[0].header.stamp.nanosec) == (42, 7)
        assert got[0].header.frame_id == "arm_base"
        assert node.filter.rejected_total == 2 and node.counts["published"] == 1
        for n in (node, probe):
            ex.remove_node(n)
            n.destroy_node()
    finally:
        ex.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown(context=ctx)
