"""recorder_node.BagRecorder: in-process with a private Context, and as a process (SIGTERM, SIGKILL)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402

from artforms_ros import bags  # noqa: E402
from artforms_ros.studies.playback import extract_motion  # noqa: E402

from ros_testing import spin_until as _spin_until  # noqa: E402


@pytest.fixture(autouse=True)
def _isolated_ros(ros_domain):
    """Every test of this file on a leased domain (set in the environment the recorders inherit)."""


@pytest.fixture()
def ctx(ros_context):
    return ros_context


def test_recorder_in_process(ctx, tmp_path: Path):
    from geometry_msgs.msg import Point
    from sensor_msgs.msg import JointState

    from artforms_ros.ros.recorder_node import BagRecorder
    from artforms_ros.ros.ros_contract import publisher_qos, qos_profile

    pub = Node("test_publisher", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    rec = None
    try:
        target = pub.create_publisher(Point, "target", qos_profile("latched"))
        js = pub.create_publisher(JointState, "joint_states", publisher_qos("joint_states"))
        hand = pub.create_publisher(Point, "hand_position", qos_profile("sensor_data"))
        target.publish(Point(x=3.0, y=4.0, z=0.0))  # before the recorder exists: latched
        out = tmp_path / "rec"
        rec = BagRecorder(str(out), ["target", "joint_states", "hand_position"], context=ctx)
        executor.add_node(pub)
        executor.add_node(rec)
        assert _spin_until(executor, lambda: js.get_subscription_count() > 0 and hand.get_subscription_count() > 0
                           and rec.counts["/target"] == 1, timeout=10.0), "recorder did not connect"
        n = 40
        for i in range(n):
            js.publish(JointState(name=["a", "b", "c"], position=[0.01 * i, 2.5, 2.8]))
            hand.publish(Point(x=float(i), y=-1.0, z=0.0))
            executor.spin_once(timeout_sec=0.0)
        assert _spin_until(executor, lambda: rec.counts["/joint_states"] == n and rec.counts["/hand_position"] == n,
                           timeout=5.0), f"only got {rec.counts}"
    finally:
        if rec is not None:
            rec.destroy_node()  # closes the bag
        pub.destroy_node()
        executor.shutdown(timeout_sec=1.0)

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        msgs = list(bags.read_messages(out))
    by_topic: dict[str, list] = {}
    for m in msgs:
        by_topic.setdefault(m.topic, []).append(m)
    assert [(m.message.x, m.message.y) for m in by_topic["/target"]] == [(3.0, 4.0)]
    np.testing.assert_allclose([m.message.position[0] for m in by_topic["/joint_states"]], 0.01 * np.arange(n))
    assert [m.message.x for m in by_topic["/hand_position"]] == [float(i) for i in range(n)]
    ts = [m.timestamp_ns for m in by_topic["/joint_states"]]
    assert ts == sorted(ts) and abs(ts[0] - time.time_ns()) < 60e9  # receive times, ROS (wall) time
    info = bags.bag_info(out)
    assert info.topics["/target"].qos[0]["durability"] == "transient_local"
    assert info.topics["/joint_states"].count == n
    stretches = extract_motion(out)
    assert len(stretches) == 1 and len(stretches[0]) == n and stretches[0].hand is not None


def _start_recorder(out: Path, topics: str, flush_period: float) -> subprocess.Popen:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        [sys.executable, "-m", "artforms_ros.ros.recorder_node", "--ros-args", "-p", f"output:={out}",
         "-p", f"topics:={topics}", "-p", f"flush_period:={flush_period}"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _wait_file(path: Path, proc: subprocess.Popen, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not path.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"recorder did not start: {proc.communicate()[0]}")
        time.sleep(0.05)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_recorder_process_closes_bag_on_signal(tmp_path: Path, sig):
    out = tmp_path / "sig"
    proc = _start_recorder(out, "['joint_states','target']", 1.0)
    try:
        _wait_file(out / "sig_0.mcap", proc, 20.0)
        time.sleep(0.3)
        proc.send_signal(sig)
        output, _ = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, output
    assert (out / "metadata.yaml").is_file(), output
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a properly closed bag: no truncation warning
        assert list(bags.read_messages(out)) == []
    assert set(bags.bag_info(out).topics) == {"/joint_states", "/target"}


def test_recorder_process_sigkill_leaves_recoverable_bag(ctx, tmp_path: Path):
    from sensor_msgs.msg import JointState

    from artforms_ros.ros.ros_contract import qos_profile

    out = tmp_path / "killed"
    proc = _start_recorder(out, "['joint_states']", 0.1)
    pub = Node("test_kill_publisher", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(pub)
    try:
        mcap_file = out / "killed_0.mcap"
        _wait_file(mcap_file, proc, 20.0)
        js = pub.create_publisher(JointState, "joint_states", qos_profile("reliable"))
        assert _spin_until(executor, lambda: js.get_subscription_count() > 0, timeout=15.0), "no discovery"
        sent = 0

        def on_disk() -> int:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", bags.BagTruncatedWarning)
                return sum(1 for _ in bags.read_raw(mcap_file))

        deadline = time.monotonic() + 15.0
        while time.monotonic() < deadline and on_disk() < 20:
            for _ in range(5):
                js.publish(JointState(name=["a", "b"], position=[float(sent), 1.0]))
                sent += 1
            executor.spin_once(timeout_sec=0.02)
        assert on_disk() >= 20, "recorder did not flush messages to disk"
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        pub.destroy_node()
        executor.shutdown(timeout_sec=1.0)

    # metadata.yaml was written at start and at every flush: the directory opens as it is
    assert (out / "metadata.yaml").is_file()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = list(bags.read_messages(out))
    # a kill during the (microseconds of a) chunk write could leave the file without its tail
    assert all(issubclass(w.category, bags.BagTruncatedWarning) for w in caught)
    assert len(got) >= 20
    xs = [m.message.position[0] for m in got]
    assert xs == sorted(xs) and len(set(xs)) == len(xs) and max(xs) < sent
    if not caught:
        from rosbags.rosbag2 import Reader
        with Reader(out) as reader:  # rosbag2 tools open it without any repair
            assert sum(1 for _ in reader.messages()) == len(got)
    info = bags.recover_bag(out, tmp_path / "fixed")
    assert not info.truncated and info.message_count == len(got)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert [m.message.position[0] for m in bags.read_messages(tmp_path / "fixed")] == xs


def test_recorder_records_clock_only_when_published_and_refuses_parameter_changes(ctx, tmp_path: Path):
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    from artforms_ros.core.contract import DIAGNOSTICS_TOPIC
    from artforms_ros.ros.recorder_node import BagRecorder
    from artforms_ros.ros.ros_contract import publisher_qos

    executor = SingleThreadedExecutor(context=ctx)
    pub = Node("test_clock_publisher", namespace="/arm", context=ctx)
    recs = []
    try:
        quiet = BagRecorder(str(tmp_path / "quiet"), context=ctx, node_name="rec_quiet", namespace="/arm")
        recs.append(quiet)
        assert quiet.set_parameters([Parameter("flush_period", value=0.5)])[0].successful is False
        clock_pub = pub.create_publisher(Clock, "/clock", publisher_qos("/clock"))
        rec = BagRecorder(str(tmp_path / "clocked"), context=ctx, node_name="rec_clock", namespace="/arm")
        recs.append(rec)
        executor.add_node(pub)
        for r in recs:
            executor.add_node(r)
        assert _spin_until(executor, lambda: clock_pub.get_subscription_count() >= 2, timeout=10.0)
        for i in range(5):
            clock_pub.publish(Clock())
            executor.spin_once(timeout_sec=0.05)
        assert _spin_until(executor, lambda: rec.counts["/clock"] >= 1, timeout=5.0)
    finally:
        for r in recs:
            r.destroy_node()
        pub.destroy_node()
        executor.shutdown(timeout_sec=1.0)
    info = bags.bag_info(tmp_path / "clocked")
    assert info.topics["/clock"].count >= 1
    # relative contract names resolve in the namespace, the absolute ones do not
    assert {"/arm/joint_states", "/arm/hand_position", DIAGNOSTICS_TOPIC, "/clock"} <= set(info.topics)


def test_recorder_without_clock_publisher_has_no_clock_topic(ctx, tmp_path: Path):
    from artforms_ros.ros.recorder_node import BagRecorder

    rec = BagRecorder(str(tmp_path / "b"), context=ctx)
    rec.destroy_node()
    info = bags.bag_info(tmp_path / "b")
    assert "/clock" not in info.topics and "/joint_states" in info.topics and "/diagnostics" in info.topics


def test_diagnostics_carry_the_node_as_hardware_id(ctx):
    from artforms_ros.core.contract import DIAGNOSTICS_TOPIC, topic
    from artforms_ros.ros.ros_contract import hardware_id, publisher_qos, subscription_qos
    from artforms_ros.ros.diagnostics import diag_array, diag_status

    node = Node("artforms_prim", namespace="/arm_left", context=ctx)
    try:
        a = diag_array(node, [diag_status("artforms_prim: health", {"x": 1}),
                              diag_status("other", {}, hardware_id="given")])
        assert [s.hardware_id for s in a.status] == ["/arm_left/artforms_prim", "given"]
        assert hardware_id(node) == "/arm_left/artforms_prim"
    finally:
        node.destroy_node()
    assert DIAGNOSTICS_TOPIC == "/diagnostics" and topic("diagnostics").name == "/diagnostics"
    # joint_states: offered reliable (as joint_state_broadcaster), requested best effort
    from rclpy.qos import ReliabilityPolicy
    assert publisher_qos("joint_states").reliability == ReliabilityPolicy.RELIABLE
    assert subscription_qos("joint_states").reliability == ReliabilityPolicy.BEST_EFFORT


def test_recorder_process_refuses_an_existing_bag_in_one_line(tmp_path: Path):
    out = tmp_path / "taken"
    out.mkdir()
    (out / "something").write_text("x")
    proc = _start_recorder(out, "['joint_states']", 1.0)
    output, _ = proc.communicate(timeout=30)
    assert proc.returncode == 1, output
    assert "FATAL" in output and "exists already" in output and "Traceback" not in output
    assert sorted(p.name for p in out.iterdir()) == ["something"]


def test_bag_records_the_qos_the_publishers_offer_not_the_contracts(ctx, tmp_path: Path):
    """Publishers whose QoS differs from the contract: joint_states best effort (the contract
    offers reliable), contact reliable + transient_local with depth 3 (contract: volatile), two
    publishers of hand_position with different reliability; markers has no publisher (the
    contract's profile is the fallback). The MCAP channels, metadata.yaml and rosbags all say
    what was offered."""
    import yaml
    from geometry_msgs.msg import Point
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosbags.interfaces import QosDurability, QosReliability
    from rosbags.rosbag2 import Reader
    from sensor_msgs.msg import JointState

    from artforms_ros.ros.recorder_node import BagRecorder

    pub = Node("qos_publisher", context=ctx)
    pub2 = Node("qos_publisher2", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    rec = None
    out = tmp_path / "qos"
    try:
        js = pub.create_publisher(JointState, "joint_states",
                                  QoSProfile(depth=7, reliability=ReliabilityPolicy.BEST_EFFORT))
        contact = pub.create_publisher(Point, "contact", QoSProfile(depth=3, reliability=ReliabilityPolicy.RELIABLE,
                                                                    durability=DurabilityPolicy.TRANSIENT_LOCAL))
        hand_be = pub.create_publisher(Point, "hand_position", QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT))
        hand_rel = pub2.create_publisher(Point, "hand_position", QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE))
        rec = BagRecorder(str(out), ["joint_states", "contact", "hand_position", "markers"], context=ctx)
        for n in (pub, pub2, rec):
            executor.add_node(n)
        assert _spin_until(executor, lambda: js.get_subscription_count() and contact.get_subscription_count()
                           and hand_be.get_subscription_count() and hand_rel.get_subscription_count(), timeout=10.0)
        for i in range(3):
            js.publish(JointState(name=["a", "b", "c"], position=[0.1 * i, 2.5, 2.8]))
            contact.publish(Point(x=float(i)))
            hand_be.publish(Point(x=float(i)))
            executor.spin_once(timeout_sec=0.0)
        assert _spin_until(executor, lambda: rec.counts["/joint_states"] >= 1 and rec.counts["/contact"] >= 1
                           and rec.counts["/hand_position"] >= 1, timeout=5.0), rec.counts
        assert rec.qos_source == {"/joint_states": "publishers", "/contact": "publishers",
                                  "/hand_position": "publishers"}
    finally:
        if rec is not None:
            rec.destroy_node()
        pub.destroy_node()
        pub2.destroy_node()
        executor.shutdown(timeout_sec=1.0)

    assert rec.qos_source["/markers"] == "contract"
    chans = bags.bag_info(out).topics                       # from the MCAP channel metadata
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    listed = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
              for t in meta["topics_with_message_count"]}
    for qos in (chans, listed):
        get = (lambda name: qos[name].qos) if qos is chans else (lambda name: qos[name])
        assert [q["reliability"] for q in get("/joint_states")] == ["best_effort"]   # the contract: reliable
        assert [(q["reliability"], q["durability"]) for q in get("/contact")] == [("reliable", "transient_local")]
        assert sorted(q["reliability"] for q in get("/hand_position")) == ["best_effort", "reliable"]
        # no publisher: the contract's offered profile, with its depth
        assert [(q["reliability"], q["depth"]) for q in get("/markers")] == [("reliable", 10)]
        # discovery does not carry the writer's history: recorded as rosbag2 records it
        assert get("/contact")[0]["history"] == "unknown" and get("/contact")[0]["depth"] == 0
    with Reader(out) as r:                                   # and another reader parses it
        by = {c.topic: c.ext.offered_qos_profiles for c in r.connections}
    assert [q.reliability for q in by["/joint_states"]] == [QosReliability.BEST_EFFORT]
    assert [q.durability for q in by["/contact"]] == [QosDurability.TRANSIENT_LOCAL]
    assert len(by["/hand_position"]) == 2


def test_the_ready_status_says_matched_once_the_ready_topics_have_publishers(ctx, tmp_path: Path):
    """ready_topics: 'recording' while a named topic has no publisher, then 'matched' (the status
    artforms run waits for before it starts TASK); a topic that is not recorded is refused."""
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from artforms_ros.ros.ros_contract import publisher_qos
    from ros_testing import watch_ready

    from artforms_ros.core.errors import BagError
    from artforms_ros.ros.recorder_node import BagRecorder

    with pytest.raises(BagError, match="ready_topics"):
        BagRecorder(str(tmp_path / "bad"), ["joint_states"], context=ctx, node_name="rec_bad",
                    parameter_overrides=[Parameter("ready_topics", value=["markers"])])
    rec = BagRecorder(str(tmp_path / "ok"), ["joint_states", "markers"], context=ctx, node_name="rec_ready",
                      parameter_overrides=[Parameter("ready_topics", value=["joint_states"])])
    probe, states = watch_ready(ctx, "rec_ready")
    executor = SingleThreadedExecutor(context=ctx)
    for n in (rec, probe):
        executor.add_node(n)
    try:
        assert _spin_until(executor, lambda: "recording" in states, timeout=10.0), states
        assert "matched" not in states
        probe.create_publisher(JointState, "joint_states", publisher_qos("joint_states"))
        assert _spin_until(executor, lambda: "matched" in states, timeout=10.0), states
    finally:
        executor.shutdown(timeout_sec=1.0)
        rec.destroy_node()
        probe.destroy_node()
