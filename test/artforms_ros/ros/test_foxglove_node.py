"""The Foxglove relay (``artforms run --foxglove``): the contract's topics on a Foxglove
WebSocket server, each message relayed unchanged (CDR, with its ros2msg schema), received here
by a WebSocket client as Foxglove would."""

from __future__ import annotations

import json
import re
import struct
import threading
import time

import pytest

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from ros_testing import spin_until, watch_ready

websockets_sync = pytest.importorskip("websockets.sync.client")

SUBPROTOCOL = "foxglove.sdk.v1"


def receive(port: int, topics: list[str], want: int, seconds: float = 15.0) -> tuple[dict, dict[str, list[bytes]]]:
    """Connect as Foxglove does, subscribe to ``topics`` once advertised, and collect up to ``want``
    message payloads per topic: (the advertised channels by topic, the payloads by topic)."""
    channels: dict[str, dict] = {}
    got: dict[str, list[bytes]] = {t: [] for t in topics}
    by_sub: dict[int, str] = {}
    with websockets_sync.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=5) as ws:
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end and not all(len(v) >= want for v in got.values()):
            try:
                m = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            if isinstance(m, str):
                d = json.loads(m)
                if d.get("op") == "advertise":
                    subs = []
                    for c in d["channels"]:
                        channels[c["topic"]] = c
                        if c["topic"] in got and c["topic"] not in by_sub.values():
                            sid = len(by_sub) + 1
                            by_sub[sid] = c["topic"]
                            subs.append({"id": sid, "channelId": c["id"]})
                    if subs:
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif m[0] == 1:   # message data: opcode, subscription id, log time, payload
                sid = struct.unpack_from("<I", m, 1)[0]
                if sid in by_sub:
                    got[by_sub[sid]].append(bytes(m[13:]))
    return channels, got


def test_the_relay_advertises_the_contract_and_relays_each_message_unchanged(ros_context):
    from geometry_msgs.msg import Point
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from artforms_ros.ros.foxglove_node import FoxgloveRelay
    from artforms_ros.ros.ros_contract import publisher_qos, qos

    relay = FoxgloveRelay(context=ros_context, parameter_overrides=[Parameter("port", value=0)])
    probe = Node("probe", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(relay)
    ex.add_node(probe)
    try:
        pub_js = probe.create_publisher(JointState, "joint_states", publisher_qos("joint_states"))
        pub_hand = probe.create_publisher(Point, "hand_position", qos("hand_position"))
        assert spin_until(ex, lambda: pub_js.get_subscription_count() and pub_hand.get_subscription_count(), 10.0)
        js = JointState(name=["joint_1", "joint_2"], position=[1.25, -0.5])
        hand = Point(x=3.0, y=-4.0, z=0.0)
        result: dict = {}
        client = threading.Thread(target=lambda: result.update(
            zip(("channels", "got"), receive(relay.port, ["/joint_states", "/hand_position"], 3))))
        client.start()
        t_end = time.monotonic() + 20
        while client.is_alive() and time.monotonic() < t_end:
            pub_js.publish(js)
            pub_hand.publish(hand)
            ex.spin_once(timeout_sec=0.02)
        client.join(timeout=5)
        channels, got = result["channels"], result["got"]
        assert {"/joint_states", "/hand_position", "/target", "/markers", "/diagnostics"} <= set(channels), channels
        c = channels["/joint_states"]
        assert c["encoding"] == "cdr" and c["schemaName"] == "sensor_msgs/msg/JointState"
        assert c["schemaEncoding"] == "ros2msg" and "float64[] position" in c["schema"]
        # the CDR as published (its padding bytes are not defined: compared decoded)
        assert got["/joint_states"] and all(deserialize_message(p, JointState) == js for p in got["/joint_states"])
        assert got["/hand_position"] and all(deserialize_message(p, Point) == hand for p in got["/hand_position"])
        assert relay.counts["/joint_states"] >= len(got["/joint_states"])
    finally:
        relay.on_shutdown()
        ex.shutdown(timeout_sec=1.0)
        relay.destroy_node()
        probe.destroy_node()


def test_the_relays_ready_status_says_matched_once_its_ready_topics_have_publishers(ros_context):
    """ready_topics (what artforms run waits for before TASK starts, as for the recorder):
    'relaying' while a named topic has no publisher, then 'matched'; a topic it does not relay is
    refused with the relayed ones named."""
    from sensor_msgs.msg import JointState

    from artforms_ros.core.errors import ArtformsError
    from artforms_ros.ros.foxglove_node import FoxgloveRelay
    from artforms_ros.ros.ros_contract import publisher_qos

    with pytest.raises(ArtformsError, match=r"foxglove_relay parameter 'ready_topics': \['/markers'\] are not "
                                            r"subscribed \(topics: \['/joint_states'\]\)"):
        FoxgloveRelay(context=ros_context, node_name="relay_bad", parameter_overrides=[
            Parameter("port", value=0), Parameter("topics", value=["joint_states"]),
            Parameter("ready_topics", value=["markers"])])
    relay = FoxgloveRelay(context=ros_context, node_name="relay_ready", parameter_overrides=[
        Parameter("port", value=0), Parameter("ready_topics", value=["joint_states"])])
    probe, states = watch_ready(ros_context, "relay_ready")
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(relay)
    ex.add_node(probe)
    try:
        assert spin_until(ex, lambda: "relaying" in states, 10.0), states
        assert "matched" not in states
        probe.create_publisher(JointState, "joint_states", publisher_qos("joint_states"))
        assert spin_until(ex, lambda: "matched" in states, 10.0), states
    finally:
        relay.on_shutdown()
        ex.shutdown(timeout_sec=1.0)
        relay.destroy_node()
        probe.destroy_node()


def test_a_run_with_foxglove_streams_the_arm_and_refuses_a_taken_port(tmp_path, ros_domain):
    """`artforms run --foxglove PORT`: the relay is matched before TASK starts, so every target of
    the run reaches it; while the hierarchy runs, a client on ws://localhost:PORT receives the
    arm's joint_states and the markers; the relay's log says what it relayed per topic; a second run asking for the same port is
    refused at once, naming the port."""
    import socket

    from artforms_ros.core.errors import HierarchyError
    from artforms_ros.run.launcher import run_hierarchy

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    seen: dict = {}

    def watch(procs) -> None:
        seen.update(zip(("channels", "got"), receive(port, ["/joint_states", "/markers"], 2, seconds=20.0)))
        with pytest.raises(HierarchyError, match=f"port {port} is taken"):
            run_hierarchy("seed_3joint_chained", segments=2, record=False, out_dir=tmp_path / "second",
                          progress=False, foxglove=port)

    res = run_hierarchy("seed_3joint_chained", segments=12, record=False, out_dir=tmp_path / "run", progress=False,
                        domain_id=ros_domain, foxglove=port, on_started=watch, timeout_s=120)
    assert res.summary["completed_segments"] >= 1
    assert res.returncodes.get("foxglove") == 0, res.returncodes
    log = (tmp_path / "run" / "logs" / "foxglove.log").read_text()
    # the relay's own account: which topics reached it (a topic whose publisher never matched stays 0)
    stopped = re.search(r"server stopped; relayed \d+ messages \((.*)\)", log)
    assert stopped, log
    relayed = dict((t, int(n)) for t, n in (item.rsplit(" ", 1) for item in stopped.group(1).split(", ")))
    assert relayed["/joint_states"] > 0 and relayed["/markers"] > 0, log
    # TASK waited for the relay: every target of the run reached it (before, the first ones did not)
    assert relayed["/target"] >= res.summary["completed_segments"], log
    assert "relaying /joint_states: its first message" in log
    got = {k: len(v) for k, v in seen["got"].items()}
    assert seen["got"]["/joint_states"] and seen["got"]["/markers"], (got, log)
    assert "/hand_position" in seen["channels"]


@pytest.mark.parametrize("port", [0, -1, 70000])
def test_a_foxglove_port_outside_1_65535_is_refused_before_anything_starts(tmp_path, port):
    from artforms_ros.core.errors import HierarchyError
    from artforms_ros.run.launcher import run_hierarchy

    with pytest.raises(HierarchyError, match="Foxglove port must be 1..65535"):
        run_hierarchy("seed_3joint_chained", segments=2, record=False, out_dir=tmp_path / "run", progress=False,
                      foxglove=port)
    assert not (tmp_path / "run").exists()
