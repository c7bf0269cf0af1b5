"""A robot that is not servo_sim, end to end: a stand-in ros2_control-style driver (separate process,
test/urdf_arm_driver.py) whose joint zero is straight (URDF habit), with its own joint names in
its own order on a global, RELIABLE /joint_states, Float64MultiArray commands in a third order
and no hand; joint_command_bridge and hand_fk (separate processes) adapt it; `artforms
check-driver` passes 10 of 10 runs, each a fresh DDS participant (so discovery, and the first
command racing it, happen every time); then PRIM and TASK (separate processes, the hand as
PointStamped from hand_fk) complete every segment of a run on it. Leased domains."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from artforms_ros.ros.check_driver import RULES, CheckOptions, check_driver  # noqa: E402
from artforms_ros.run.processes import node_env  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
NAMES = ["shoulder", "elbow", "wrist"]         # the planner's order, base to hand
JS_ORDER = ["wrist", "shoulder", "elbow"]      # the driver's joint_states order
CTRL_ORDER = ["elbow", "wrist", "shoulder"]    # the controller's command order
#: the shipped 3-joint configuration (eight targets, home 90/120/120 deg) for a robot whose zero is
#: straight: offsets 0/180/180 (the planner's 180 deg = straight)
URDF_OFFSETS_DEG = [0.0, 180.0, 180.0]


def urdf_config_text() -> str:
    import yaml

    doc = yaml.safe_load((ROOT / "config" / "seed_3joint_chained.yaml").read_text())
    a = doc["artforms"]
    a["target_file_name"] = str(ROOT / "config" / a["target_file_name"])
    a["joint_offsets_deg"] = URDF_OFFSETS_DEG
    return yaml.safe_dump(doc, sort_keys=False)


URDF_CFG = urdf_config_text()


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
def urdf_arm(tmp_path, monkeypatch, ros_domain):
    """driver + bridge + hand_fk processes in /arm; yields (config path, node log, node environment)."""
    cfg = tmp_path / "urdf_arm.yaml"
    cfg.write_text(URDF_CFG)
    env = node_env(ros_domain)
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
        _spawn([sys.executable, "-m", "artforms_ros.ros.hand_fk_node", "--ros-args", "-r", "__ns:=/arm",
                "-p", f"config_file:={cfg}", "-p", f"joint_names:={names}", "-p", "joint_states_topic:=/joint_states",
                "-p", "hand_type:=point_stamped"], env, log),
    ]
    try:
        yield cfg, tmp_path / "nodes.log", env
    finally:
        _stop(procs)
        log.close()
        text = (tmp_path / "nodes.log").read_text(errors="replace")
        assert "Traceback" not in text, text


def test_check_driver_passes_10_of_10_on_a_zero_is_straight_robot(urdf_arm):
    cfg, log, _ = urdf_arm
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
    cfg, _, _ = urdf_arm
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


def test_hand_fk_maps_matches_by_name_and_rejects_bad_joint_states(ros_context, tmp_path):
    """In-process: robot-convention joint_states in any order -> the planner FK hand as
    PoseStamped with the joint sample's stamp; bad samples rejected and counted."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from artforms_ros.core.arm import _fk
    from artforms_ros.ros.hand import hand_xy
    from artforms_ros.ros.hand_fk_node import HandFkNode
    from artforms_ros.ros.ros_contract import qos

    cfg = tmp_path / "urdf_arm.yaml"
    cfg.write_text(URDF_CFG)
    ctx = ros_context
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
        assert hand_xy(got[0]) == pytest.approx(_fk(planner, np.array([10.0, 12.0, 15.0])), abs=1e-9)
        assert (got[0].header.stamp.sec, got[0].header.stamp.nanosec) == (42, 7)
        assert got[0].header.frame_id == "arm_base"
        assert node.filter.rejected_total == 2 and node.counts["published"] == 1
        for n in (node, probe):
            ex.remove_node(n)
            n.destroy_node()
    finally:
        ex.shutdown(timeout_sec=1.0)


E2E_SEGMENTS = 24


def _ros_list(names) -> str:
    return "[" + ", ".join(f"'{n}'" for n in names) + "]"


def test_prim_and_task_complete_every_segment_on_the_zero_is_straight_robot(urdf_arm, tmp_path):
    """The must-show of a real arm: check-driver passes, then PRIM + TASK (separate processes in
    /arm; PRIM hears the driver's global /joint_states, both take hand_fk's PointStamped hand)
    complete every segment; the robot only ever saw its own convention (nothing refused)."""
    import json

    from artforms_ros.core.metrics import read_metric_rows

    cfg, log, env = urdf_arm
    rep = check_driver("/arm", cfg, joint_names=NAMES, options=CheckOptions(
        timeout=15.0, stale_s=1.0, joint_states_topic="/joint_states", hand_type="point_stamped"))
    assert rep.passed, rep.text()
    out = tmp_path / "run"
    common = ["--ros-args", "-r", "__ns:=/arm", "-p", f"config_file:={cfg}", "-p", f"joint_names:={_ros_list(NAMES)}",
              "-p", "hand_type:=point_stamped", "-p", f"output_dir:={out}"]
    node_log = open(tmp_path / "hierarchy.log", "wb")
    prim = _spawn([sys.executable, "-m", "artforms_ros.ros.prim_node", *common, "-r", "joint_states:=/joint_states",
                   "-p", "autosave_period:=0.0"], env, node_log)
    task = _spawn([sys.executable, "-m", "task_sim.task_node", *common, "-p", f"segments:={E2E_SEGMENTS}",
                   "-p", "startup_timeout:=120.0"], env, node_log)
    try:
        try:
            rc_task = task.wait(timeout=420)
        except subprocess.TimeoutExpired:
            rc_task = None
        _stop([prim])
        _stop([task])
    finally:
        node_log.close()
    text = (tmp_path / "hierarchy.log").read_text(errors="replace")
    assert rc_task == 0 and prim.returncode == 0, f"task {rc_task}, prim {prim.returncode}:\n{text[-4000:]}"
    assert "Traceback" not in text, text[-4000:]
    doc = json.loads((out / "task.json").read_text())
    assert [r["reached"] for r in doc["results"]] == [True] * E2E_SEGMENTS, doc["results"]
    rows = read_metric_rows(out / "metrics.csv")
    assert len(rows) == E2E_SEGMENTS and all(r.completed for r in rows), [r.completed for r in rows]
    summary = json.loads((out / "summary.json").read_text())
    rejected = {k: v for k, v in summary.items() if k.startswith("joint_states_rejected")}
    assert summary["joint_states_accepted"] > 100 and not any(rejected.values()), rejected
    assert summary["rejected_hand"] == 0 and summary["total_steps"] > E2E_SEGMENTS
    print(f"{E2E_SEGMENTS}/{E2E_SEGMENTS} segments on the zero-is-straight robot, {summary['total_steps']} steps, "
          f"{summary.get('hand_fallbacks', 0)} hand fallbacks, {doc['elapsed_s']:.1f} s")


def _driver_alone(tmp_path, env, settings: bool = False):
    """The zero-is-straight configuration, a ROS parameter file for the bridge (its controller's
    joint order, Float64MultiArray out; with ``settings`` the shipped config/ros_params_real_arm.yaml,
    which also gives the arm's joint names, its hand type and, in hand_fk's own section, where the
    driver publishes its joint states) and the stand-in
    driver started alone in /arm: (config, parameter file, the driver's log file, the driver's process)."""
    cfg = tmp_path / "urdf_arm.yaml"
    cfg.write_text(URDF_CFG)
    if settings:    # the shipped example is written for this robot
        params = ROOT / "config" / "ros_params_real_arm.yaml"
    else:
        params = tmp_path / "arm_params.yaml"
        params.write_text("/**:\n  ros__parameters:\n    output: forward\n    controller_joints: "
                          + "[" + ", ".join(f"'{n}'" for n in CTRL_ORDER) + "]\n")
    log = open(tmp_path / "driver.log", "wb")
    driver = _spawn([sys.executable, str(ROOT / "test" / "urdf_arm_driver.py"), "--ns", "/arm", "--names",
                     ",".join(NAMES), "--order", ",".join(JS_ORDER), "--controller", ",".join(CTRL_ORDER), "--home",
                     "90,-60,-60", "--lower", "10,-170,-170", "--upper", "210,30,30"], env, log)
    return cfg, params, log, driver


def test_one_artforms_run_command_against_a_driver_that_is_already_up(tmp_path, monkeypatch, ros_domain):
    """Only the stand-in driver is started by hand; one `artforms run --driver external` then
    starts the bridge, hand_fk, the recorder, check-driver (which passes), PRIM and TASK in
    /arm, reaches every segment and records the bag; the arm's joint names, hand type and
    joint-states topic are given once, in the parameter file every node gets (before, the check
    and the launcher did not read them there: "no joint_states on /arm/joint_states"); a driver
    that fails the check stops the run with the report and starts nothing against it."""
    from artforms_ros.core.errors import HierarchyError
    from artforms_ros import bags
    from artforms_ros.run.launcher import run_hierarchy

    env = node_env(ros_domain)
    for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(k, env[k])
    cfg, params, log, driver = _driver_alone(tmp_path, env, settings=True)
    common = dict(domain_id=ros_domain, progress=False, timeout_s=300, driver="external", namespace="/arm",
                  bridge=True, hand_fk=True, params_file=params, check_timeout=15.0)
    try:
        res = run_hierarchy(cfg, segments=8, record=tmp_path / "bag", out_dir=tmp_path / "run", **common)
        assert res.task["reached"] == 8 and res.task["failed"] == 0, res.task
        import json

        report = json.loads((tmp_path / "run" / "check_driver.json").read_text())
        assert report["passed"] and all(r["passed"] for r in report["results"])
        topics = bags.bag_info(tmp_path / "bag").topics
        assert topics["/arm/joint_command"].count > 0 and topics["/joint_states"].count > 0, sorted(topics)
        assert "servo_sim" not in res.returncodes
        # the same run against the robot without its joint mapping: check-driver fails, nothing starts
        plain = tmp_path / "identity.yaml"
        plain.write_text(URDF_CFG.replace("- 180.0", "- 0.0"))
        with pytest.raises(HierarchyError, match="failed artforms check-driver"):
            run_hierarchy(plain, segments=2, record=False, out_dir=tmp_path / "run2", **common)
        assert not (tmp_path / "run2" / "metrics.csv").exists()
    finally:
        _stop([driver])
        log.close()


def test_ctrl_c_stops_an_external_driver_run_cleanly_and_leaves_the_driver_up(tmp_path, monkeypatch, ros_domain):
    """`artforms run --driver external` interrupted by Ctrl-C while it steps: exit 130 (the
    interrupted run, as the README says), every process it started stopped (the bridge, hand_fk,
    the recorder, PRIM, TASK), the memory saved and the bag openable; the driver it did not start
    is still running."""
    import signal
    import time

    from artforms_ros import bags
    from artforms_ros.core.cmac import CMAC

    env = node_env(ros_domain)
    cfg, params, log, driver = _driver_alone(tmp_path, env)
    out, bag = tmp_path / "run", tmp_path / "bag"
    run_log = open(tmp_path / "run.log", "wb")
    run = _spawn([sys.executable, "-m", "artforms_ros.cli.main", "run", "--config", str(cfg), "--segments", "200",
                  "--driver", "external", "--namespace", "/arm", "--joint-names", ",".join(NAMES), "--bridge",
                  "--hand-fk", "--joint-states-topic", "/joint_states", "--hand-type", "point_stamped",
                  "--params-file", str(params), "--domain-id", str(ros_domain), "--out", str(out),
                  "--record", str(bag)], env, run_log)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and run.poll() is None:
            m = out / "metrics.csv"
            if m.is_file() and len(m.read_text().splitlines()) > 3:   # a header and three segments
                break
            time.sleep(0.2)
        assert run.poll() is None, (tmp_path / "run.log").read_text()[-3000:]
        os.killpg(run.pid, signal.SIGINT)
        rc = run.wait(timeout=60)
        text = (tmp_path / "run.log").read_text(errors="replace")
        assert rc == 130, text[-3000:]
        assert "interrupted; every node was stopped" in text and "Traceback" not in text, text[-3000:]
        left = [int(x) for x in subprocess.run(["pgrep", "-f", str(tmp_path)], capture_output=True,
                                               text=True).stdout.split() if int(x) != driver.pid]
        assert not left, left                                  # nothing it started outlives it
        assert driver.poll() is None                           # the driver is not the run's to stop
        assert CMAC.load(out / "memory.npz").memory_vectors() > 0
        assert bags.bag_info(bag).topics["/arm/joint_command"].count > 0
    finally:
        if run.poll() is None:
            os.killpg(run.pid, 9)
            run.wait()
        run_log.close()
        _stop([driver])
        log.close()
