"""joint_command_bridge: joint_command -> JointTrajectory (joint_trajectory_controller) or
Float64MultiArray (forward position controller); validation, ordering, clamping. In-process with
a private rclpy Context on a leased domain."""

from __future__ import annotations

import math

import pytest
from ros_testing import NodeHarness

from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from artforms_ros.core.errors import ConfigError  # noqa: E402
from artforms_ros.ros.ros_contract import qos, qos_profile  # noqa: E402
from servo_sim.bridge_node import JointCommandBridge  # noqa: E402

ROBOT = ["shoulder", "elbow", "wrist"]
PROBE = "/probe"   # the harness's probe node sends the commands


@pytest.fixture()
def ctx(ros_context):
    return ros_context


def js(names, pos):
    m = JointState()
    m.name = list(names)
    m.position = [float(p) for p in pos]
    return m


def wire(h: NodeHarness, bridge, msg_type):
    """The probe subscribed to the bridge's output and publishing joint_command, both matched:
    (joint_command publisher, list of the bridge's output messages)."""
    got: list = []
    h.probe.create_subscription(msg_type, bridge.pub.topic_name, got.append, qos_profile("reliable"))
    pub = h.probe.create_publisher(JointState, "joint_command", qos("joint_command"))
    assert h.spin_until(lambda: pub.get_subscription_count() > 0 and bridge.pub.get_subscription_count() > 0)
    return pub, got


@pytest.mark.parametrize("output, msg_type, topic", [
    ("trajectory", JointTrajectory, "/joint_trajectory_controller/joint_trajectory"),
    ("forward", Float64MultiArray, "/forward_position_controller/commands"),
])
def test_bridge_outputs_ordered_commands_and_rejects_bad_ones(ctx, tmp_path, output, msg_type, topic):
    with NodeHarness(ctx, tmp_path) as h:
        bridge = h.add(JointCommandBridge(context=ctx, parameter_overrides=[
            Parameter("output", value=output), Parameter("joint_names", value=ROBOT),
            Parameter("step_time", value=0.2), Parameter("command_sources", value=[PROBE])]))
        assert bridge.pub.topic_name == topic
        pub, got = wire(h, bridge, msg_type)
        q = [math.radians(91.0), math.radians(121.0), math.radians(119.0)]
        pub.publish(js(["wrist", "shoulder", "elbow"], [q[2], q[0], q[1]]))      # any order in
        assert h.spin_until(lambda: len(got) == 1)
        m = got[0]
        if output == "trajectory":
            assert list(m.joint_names) == ROBOT and len(m.points) == 1
            assert list(m.points[0].positions) == pytest.approx(q)                 # ordered by joint_names
            assert list(m.points[0].velocities) == [0.0, 0.0, 0.0]
            assert (m.points[0].time_from_start.sec, m.points[0].time_from_start.nanosec) == (0, 200_000_000)
            assert (m.header.stamp.sec, m.header.stamp.nanosec) == (0, 0)          # start now
        else:
            assert list(m.data) == pytest.approx(q)
        # invalid commands: rejected, counted, nothing published, the bridge keeps running
        for bad in (js(ROBOT, [math.nan, 1.0, 1.0]), js(ROBOT[:2], [1.0, 1.0]), js(["a", "b", "c"], [1.0, 1.0, 1.0]),
                    js(ROBOT, [1.0, math.inf, 1.0])):
            pub.publish(bad)
        assert h.spin_until(lambda: bridge.filter.rejected_total == 4)
        assert bridge.filter.rejected == {"wrong_length": 1, "unknown_names": 1, "non_finite": 2, "unnamed": 0}
        # far beyond the configuration's stops [10, 210] deg (a forged 1e308, 40 deg): refused, not clamped
        pub.publish(js(ROBOT, [1e308, q[1], q[2]]))
        pub.publish(js(ROBOT, [math.radians(250.0), q[1], q[2]]))
        assert h.spin_until(lambda: bridge.counts["refused_out_of_range"] == 2)
        # within command_margin_deg (10) of them: clamped and counted
        pub.publish(js(ROBOT, [math.radians(215.0), q[1], math.radians(5.0)]))
        assert h.spin_until(lambda: len(got) == 2)
        vals = list(got[1].points[0].positions) if output == "trajectory" else list(got[1].data)
        assert vals == pytest.approx([math.radians(210.0), q[1], math.radians(10.0)])
        assert bridge.counts["clamped"] == 1 and bridge.counts["published"] == 2
        health = bridge.health()
        assert health["rejected"] == 4 and health["accepted"] == 4 and health["output"] == output


def test_bridge_custom_topic_and_bad_parameters(ctx):
    b = JointCommandBridge(context=ctx, parameter_overrides=[Parameter("output", value="forward"),
                                                             Parameter("output_topic", value="arm/commands"),
                                                             Parameter("clamp_to_limits", value=False)])
    try:
        assert b.pub.topic_name == "/arm/commands"
        assert b.convert([1.0, 2.0, 3.0]).data.tolist() == [1.0, 2.0, 3.0]
    finally:
        b.destroy_node()
    with pytest.raises(ConfigError, match="output"):
        JointCommandBridge(context=ctx, parameter_overrides=[Parameter("output", value="velocity")])
    with pytest.raises(ConfigError, match="joint_names"):
        JointCommandBridge(context=ctx, parameter_overrides=[Parameter("joint_names", value=["a", "b"])])


def test_bridge_maps_a_zero_is_straight_robot_in_its_controller_order(ctx, tmp_path):
    """URDF arm (zero = straight): joint_command and the output are in the robot's convention, the
    stops are checked in the planner's; Float64MultiArray data in the controller's joint order."""
    cfg = tmp_path / "urdf_arm.yaml"
    cfg.write_text("artforms:\n  joint_offsets_deg: [0.0, 180.0, 180.0]\n")
    ctrl = ["wrist", "shoulder", "elbow"]
    with NodeHarness(ctx, tmp_path) as h:
        bridge = h.add(JointCommandBridge(context=ctx, parameter_overrides=[
            Parameter("config_file", value=str(cfg)), Parameter("output", value="forward"),
            Parameter("joint_names", value=ROBOT), Parameter("controller_joints", value=ctrl),
            Parameter("command_sources", value=[PROBE])]))
        pub, got = wire(h, bridge, Float64MultiArray)
        robot = {"shoulder": math.radians(90.0), "elbow": math.radians(-60.0), "wrist": math.radians(-60.0)}
        pub.publish(js(["elbow", "wrist", "shoulder"], [robot["elbow"], robot["wrist"], robot["shoulder"]]))
        assert h.spin_until(lambda: len(got) == 1)
        assert list(got[0].data) == pytest.approx([robot[n] for n in ctrl])       # unchanged, controller order
        assert bridge.counts["clamped"] == 0
        # robot elbow +40 deg = planner 220 deg: beyond the 210 stop by 10 -> clamped to robot +30 deg
        pub.publish(js(ROBOT, [robot["shoulder"], math.radians(39.0), robot["wrist"]]))
        assert h.spin_until(lambda: len(got) == 2)
        assert list(got[1].data) == pytest.approx([robot["wrist"], robot["shoulder"], math.radians(30.0)])
        assert bridge.counts["clamped"] == 1
    with pytest.raises(ConfigError, match="controller_joints"):
        JointCommandBridge(context=ctx, parameter_overrides=[Parameter("joint_names", value=ROBOT),
                                                             Parameter("controller_joints", value=["a", "b", "c"])])


def test_bridge_forwards_only_commands_of_its_command_sources(ctx, tmp_path, capfd):
    """Default command_sources (PRIM and check-driver of the bridge's namespace): an in-range
    joint_command of any other node -- the probe, a node named like PRIM in another namespace --
    is refused (counted, a WARN naming it and its gid) and reaches no controller; PRIM's is
    forwarded."""
    from rclpy.node import Node

    from artforms_ros.ros.command_sources import gid_text
    from artforms_ros.core.contract import PRIM_NODE_NAME

    with NodeHarness(ctx, tmp_path) as h:
        bridge = h.add(JointCommandBridge(context=ctx, namespace="/arm", parameter_overrides=[
            Parameter("output", value="forward"), Parameter("joint_names", value=ROBOT)]))
        prim = h.add(Node(PRIM_NODE_NAME, namespace="/arm", context=ctx))
        other = h.add(Node(PRIM_NODE_NAME, namespace="/elsewhere", context=ctx))
        got: list = []
        h.probe.create_subscription(Float64MultiArray, bridge.pub.topic_name, got.append, qos_profile("reliable"))
        pubs = {n: n.create_publisher(JointState, "/arm/joint_command", qos("joint_command"))
                for n in (h.probe, prim, other)}
        assert h.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values())
                            and bridge.pub.get_subscription_count() > 0)
        q = [math.radians(91.0), math.radians(121.0), math.radians(119.0)]
        pubs[h.probe].publish(js(ROBOT, q))
        pubs[other].publish(js(ROBOT, q))
        h.spin_until(lambda: got or bridge.counts.get("refused_source") == 2)
        h.spin_for(0.2)
        assert got == [], "a foreign node's command reached the controller"
        assert bridge.counts["refused_source"] == 2 and bridge.counts["published"] == 0, bridge.counts
        pubs[prim].publish(js(ROBOT, q))
        assert h.spin_until(lambda: len(got) == 1)
        assert list(got[0].data) == pytest.approx(q) and bridge.counts["refused_source"] == 2
        assert bridge.health()["refused_source"] == 2
        err = capfd.readouterr().err
        assert "joint_command refused" in err and "/probe" in err
        probe_gid = [bytes(i.endpoint_gid) for i in bridge.get_publishers_info_by_topic("/arm/joint_command")
                     if i.node_name == "probe"]
        assert len(probe_gid) == 1 and gid_text(probe_gid[0]) in err


def test_a_command_that_comes_before_its_publisher_is_discovered_waits_for_the_name(ctx, tmp_path, capfd):
    """A joint_command whose publisher the graph does not name yet (its first commands, before
    discovery completes) was refused with a WARN that read like an attack; it now waits for the
    name (held_for_discovery) and is forwarded once PRIM is named; a publisher still unnamed
    after DISCOVERY_HOLD_S is refused, with the WARN."""
    from rclpy.node import Node

    from artforms_ros.core.contract import PRIM_NODE_NAME
    from artforms_ros.ros.command_sources import DISCOVERY_HOLD_S

    with NodeHarness(ctx, tmp_path) as h:
        bridge = h.add(JointCommandBridge(context=ctx, namespace="/arm", parameter_overrides=[
            Parameter("output", value="forward"), Parameter("joint_names", value=ROBOT)]))
        prim = h.add(Node(PRIM_NODE_NAME, namespace="/arm", context=ctx))
        got: list = []
        h.probe.create_subscription(Float64MultiArray, bridge.pub.topic_name, got.append, qos_profile("reliable"))
        pub = prim.create_publisher(JointState, "/arm/joint_command", qos("joint_command"))
        assert h.spin_until(lambda: pub.get_subscription_count() > 0 and bridge.pub.get_subscription_count() > 0)
        graph = bridge.sources.lookup
        bridge.sources.lookup = lambda: []              # discovery has not named PRIM yet
        q = [math.radians(91.0), math.radians(121.0), math.radians(119.0)]
        pub.publish(js(ROBOT, q))
        assert h.spin_until(lambda: bridge.counts["held_for_discovery"] == 1)
        h.spin_for(0.1)
        assert got == [] and bridge.counts["refused_source"] == 0
        bridge.sources.lookup = graph                   # now it does
        assert h.spin_until(lambda: len(got) == 1, timeout=DISCOVERY_HOLD_S)
        assert list(got[0].data) == pytest.approx(q) and bridge.counts["refused_source"] == 0
        assert "joint_command refused" not in capfd.readouterr().err
        ghost = h.add(Node("ghost", namespace="/arm", context=ctx)).create_publisher(
            JointState, "/arm/joint_command", qos("joint_command"))
        assert h.spin_until(lambda: ghost.get_subscription_count() > 0)
        bridge.sources.lookup = lambda: []              # a publisher the graph never names
        ghost.publish(js(ROBOT, q))
        assert h.spin_until(lambda: bridge.counts["refused_source"] == 1, timeout=DISCOVERY_HOLD_S + 2.0)
        assert len(got) == 1 and bridge.counts["held_for_discovery"] == 2
        err = capfd.readouterr().err
        assert f"still did not name after {DISCOVERY_HOLD_S:g} s" in err and "(yet)" not in err, err
