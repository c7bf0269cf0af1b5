"""ros.prim_node: PRIM in the in-process hierarchy (hierarchy_testing): bad targets rejected while
everything runs on, the memory services and go_home, the markers, the kinematic fallback without
hand_position, a second joint_states publisher reported, the autosave by time."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hierarchy_testing import js

from geometry_msgs.msg import Point  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from artforms_ros.core.cmac import CMAC  # noqa: E402
from artforms_ros.ros.prim_node import LEVEL_COLOURS  # noqa: E402
from artforms_ros.ros.ros_contract import qos  # noqa: E402


def test_nan_inf_target_rejected_with_log_and_everything_keeps_running(ros, capfd):
    prim = ros.prim()
    servo = ros.servo()
    task = ros.task(segments=4, progress_every=1)
    assert ros.spin_until(lambda: task.state == "reaching" and prim.planner.total_steps > 0, 10.0)
    for k, bad in enumerate((Point(x=math.nan, y=1.0), Point(x=math.inf, y=0.0), Point(x=1.0, y=-math.inf))):
        ros.pub_target.publish(bad)
        ros.pub_hand.publish(bad)      # TASK and PRIM must reject a non-finite hand too
        # the target topic keeps only the last sample (latched, depth 1): let each one arrive
        assert ros.spin_until(lambda: prim.counts["rejected_targets"] > k, 5.0), prim.counts
    ros.pub_js.publish(js(["joint_1", "joint_2", "joint_3"], [math.nan] * 3))
    n_task, n_prim = task.counts["rejected_hand"], prim.counts["rejected_hand"]
    for _ in range(20):                             # finite, but no hand of this arm is there (best effort: repeat)
        ros.pub_hand.publish(Point(x=1e308, y=0.0))
        if ros.spin_until(lambda: task.counts["rejected_hand"] > n_task and prim.counts["rejected_hand"] > n_prim,
                          0.2):
            break
    assert task.counts["rejected_hand"] > n_task and prim.counts["rejected_hand"] > n_prim
    assert ros.spin_until(lambda: task.done, 30.0), task.results
    assert prim.counts["rejected_targets"] == 3
    assert task.counts["rejected_hand"] >= 1 and prim.counts["rejected_hand"] >= 1
    assert [r["reached"] for r in task.results] == [True] * 4
    assert servo.counts["commands"] > 0
    err = capfd.readouterr().err
    assert "target rejected and ignored" in err and "not a finite" in err.replace("must be a finite", "not a finite")
    assert "hand_position rejected" in err


def test_memory_services_and_go_home(ros):
    from std_srvs.srv import Trigger

    prim = ros.prim()
    servo = ros.servo()
    ros.pub_target.publish(Point(x=9.0, y=22.0))
    assert ros.spin_until(lambda: prim.mode == "reached", 15.0)
    vectors = prim.planner.ltm.memory_vectors()
    assert vectors > 0

    def call(name):
        cli = ros.probe.create_client(Trigger, f"artforms_prim/{name}")
        assert ros.spin_until(cli.service_is_ready, 5.0)
        fut = cli.call_async(Trigger.Request())
        assert ros.spin_until(fut.done, 15.0)
        return fut.result()

    r = call("save_memory")
    assert r.success, r.message
    assert CMAC.load(prim.memory_path).memory_vectors() == vectors
    r = call("go_home")
    assert r.success, r.message
    assert np.allclose(servo.plant.q, prim.planner.home)
    r = call("clear_memory")
    assert r.success and prim.planner.ltm.memory_vectors() == 0
    assert CMAC.load(prim.memory_path).memory_vectors() == vectors   # the file keeps the saved memory


def test_markers_show_arm_coloured_by_experience_target_and_obstacle(ros):
    from visualization_msgs.msg import Marker, MarkerArray

    got = []
    ros.probe.create_subscription(MarkerArray, "markers", got.append, qos("markers"))
    from artforms_ros.ros.ros_contract import qos_profile
    pub_obs = ros.probe.create_publisher(Point, "obstacle", qos_profile("latched", 4))
    prim = ros.prim(marker_rate=20.0, marker_scale=0.01)      # 1 lu shown as 1 cm
    ros.servo()
    pub_obs.publish(Point(x=-4.7, y=1.7, z=1.0))
    ros.pub_target.publish(Point(x=9.0, y=22.0))
    assert ros.spin_until(lambda: prim.mode == "reached" and len(prim.obstacles) == 1, 15.0)
    n0 = len(got)
    assert ros.spin_until(lambda: len(got) > n0, 5.0)
    first = got[-1].markers[0]
    assert first.action == Marker.DELETEALL       # markers of an earlier run (or more obstacles) go
    ms = {(m.ns, m.id): m for m in got[-1].markers[1:]}
    arm = ms[("arm", 0)]
    assert arm.type == Marker.LINE_STRIP and len(arm.points) == prim.cfg.n + 1
    assert arm.header.frame_id == "base_link"
    assert (round(arm.color.r, 3), round(arm.color.g, 3), round(arm.color.b, 3)) in \
        {tuple(round(c, 3) for c in col) for col in LEVEL_COLOURS}
    assert arm.text != "grey"          # trained along the path just driven
    label = ms[("arm", 2)]
    assert label.type == Marker.TEXT_VIEW_FACING and label.text.startswith(arm.text)
    assert ms[("target", 0)].type == Marker.SPHERE and ms[("target", 0)].pose.position.x == pytest.approx(0.09)
    assert ms[("obstacles", 0)].type == Marker.CYLINDER
    assert ms[("obstacles", 0)].scale.x == pytest.approx(0.02)
    assert max(abs(p.y) for p in arm.points) <= 0.37 + 1e-9    # reach 37 lu = 0.37 m


def test_prim_without_hand_position_falls_back_to_kinematics(ros, capfd):
    """A real arm's driver may publish joint_states only: PRIM logs it and uses forward kinematics."""
    prim = ros.prim()
    ros.probe.create_subscription(JointState, "joint_command", lambda m: ros.pub_js.publish(m), qos("joint_command"))
    home = prim.planner.home
    assert ros.spin_until(lambda: ros.pub_js.get_subscription_count() > 0)
    ros.pub_js.publish(js(["joint_1", "joint_2", "joint_3"], home))
    ros.pub_target.publish(Point(x=9.0, y=22.0))
    assert ros.spin_until(lambda: prim.mode == "reached", 15.0), prim.mode
    assert prim.counts["hand_fallbacks"] > 0 and prim.planner.total_steps > 5
    assert "using forward kinematics" in capfd.readouterr().err


def test_second_publisher_on_joint_states_is_reported(ros, capfd):
    prim = ros.prim()
    ros.servo()                                      # the one legitimate publisher ...
    assert ros.spin_until(lambda: prim.theta is not None)
    # ... and the probe's pub_js: another program on the domain
    assert ros.spin_until(lambda: prim.counts["extra_publishers"] > 0, 5.0), prim.counts
    err = capfd.readouterr().err
    assert "publishers on joint_states, expected one" in err and "/probe" in err and "/servo_sim" in err


def test_prim_autosaves_by_time_what_it_learned_and_not_while_idle(ros):
    """With the default autosave_period and no saving by segments, what PRIM learned reaches the
    disk within a few periods (a kill loses at most that much), and an idle PRIM does not rewrite
    an unchanged memory."""
    from artforms_ros.ros.prim_params import PARAMS as PRIM_PARAMS

    period = next(p.default for p in PRIM_PARAMS if p.name == "autosave_period")
    assert 0 < period <= 5.0, "a kill must lose at most a few seconds of training by default"
    prim = ros.prim(autosave_segments=0, autosave_period=period)
    ros.servo()
    ros.pub_target.publish(Point(x=9.0, y=22.0))
    assert ros.spin_until(lambda: prim.mode == "reached", 15.0)
    vectors = prim.planner.ltm.memory_vectors()
    assert vectors > 0
    saves = prim.counts["autosaves"]
    assert ros.spin_until(lambda: prim.counts["autosaves"] > saves
                          and CMAC.load(prim.memory_path).memory_vectors() == vectors, 5 * period + 5.0), \
        (period, prim.counts["autosaves"])
    saves = prim.counts["autosaves"]
    ros.spin_for(2.5 * period)                   # idle: nothing new to save
    assert prim.counts["autosaves"] == saves
