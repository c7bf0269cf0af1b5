"""servo_sim node: watchdog, command validation and clamping, event-driven stepping and /clock,
real-time factors, feedforward persistence, parameters. In-process with a private rclpy Context
(a leased domain), bounded spinning."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from artforms_ros.core.contract import DEFAULT_COMMAND_SOURCES, DEFAULT_CONTROL_SOURCES, DIAGNOSTICS_TOPIC
from ros_testing import NodeHarness

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Point  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from artforms_ros.core.errors import ConfigError, MemoryFileError  # noqa: E402
from artforms_ros.ros.ros_contract import qos  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from servo_sim.servo_node import ServoNode  # noqa: E402

NAMES = ["joint_1", "joint_2", "joint_3"]
HOME = np.radians([90.0, 120.0, 120.0])
LO, HI = math.radians(10.0), math.radians(210.0)
PROBE = "/probe"   # the harness's probe node, which sends the commands
SOURCES = [*DEFAULT_COMMAND_SOURCES, PROBE]   # PRIM (where a test runs one) and the probe
CONTROL = [*DEFAULT_CONTROL_SOURCES, PROBE]   # the probe also sends targets and obstacles


class Harness(NodeHarness):
    DEFAULT_TIMEOUT = 5.0

    def __init__(self, ctx, tmp: Path):
        super().__init__(ctx, tmp)
        self.pub_cmd = self.probe.create_publisher(JointState, "joint_command", qos("joint_command"))
        self.events: list[tuple[str, float, object]] = []   # (topic, arrival time, msg) in arrival order
        # hand first: callbacks of one executor wait run in creation order (PRIM does the same)
        self.probe.create_subscription(Point, "hand_position", lambda m: self._got("hand", m),
                                       qos("hand_position", 100))
        self.probe.create_subscription(JointState, "joint_states", lambda m: self._got("js", m),
                                       qos("joint_states", 100))
        self.probe.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, lambda m: self._got("diag", m),
                                       qos("diagnostics", 100))
        self.probe.create_subscription(Clock, "/clock", lambda m: self._got("clock", m), qos("/clock"))

    def _got(self, topic, msg):
        self.events.append((topic, time.monotonic(), msg))

    def of(self, topic, after=-math.inf):
        return [m for t, ts, m in self.events if t == topic and ts > after]

    def servo(self, **kw):
        kw.setdefault("command_sources", SOURCES)
        kw.setdefault("control_sources", CONTROL)
        return self.add(ServoNode(context=self.ctx, parameter_overrides=self.params(**kw)))

    def connected(self, servo) -> bool:
        return self.spin_until(lambda: self.pub_cmd.get_subscription_count() > 0 and len(self.of("js")) > 0)

    def send(self, pos, names=NAMES) -> float:
        m = JointState()
        m.name = list(names)
        m.position = [float(p) for p in pos]
        t = time.monotonic()
        self.pub_cmd.publish(m)
        return t


@pytest.fixture()
def ros(ros_context, tmp_path):
    with Harness(ros_context, tmp_path) as h:
        yield h


def last_health(h, after=-math.inf):
    for m in reversed(h.of("diag", after)):
        for s in m.status:
            if s.name == "servo_sim: health":
                return {kv.key: kv.value for kv in s.values}, s
    return None, None


# -- watchdog ---------------------------------------------------------------------------------

@pytest.mark.parametrize("plant", ["dynamic", "kinematic"])
def test_watchdog_holds_posture_reports_once_and_resumes(ros, plant):
    servo = ros.servo(plant=plant, command_timeout=0.1)
    assert ros.connected(servo)
    assert servo.state == "idle" and servo.counts["stale_holds"] == 0   # not armed before the first command
    ros.spin_for(0.2)
    assert servo.counts["stale_holds"] == 0
    q = HOME + np.radians([2.0, -2.0, 1.0])
    ros.send(q)
    assert ros.spin_until(lambda: servo.counts["commands"] == 1 and servo.state in ("settled", "at_rest"))
    t_exec = time.monotonic()
    assert ros.spin_until(lambda: servo.holding, 1.0), "no hold after command_timeout"
    assert time.monotonic() - t_exec >= 0.08
    assert servo.counts["stale_holds"] == 1 and servo.state == "holding"
    q_hold = servo.plant.q.copy()
    ros.spin_for(0.4)                                  # reported once, posture held
    assert servo.counts["stale_holds"] == 1
    assert np.max(np.abs(servo.plant.q - q_hold)) < math.radians(0.001)
    assert np.max(np.abs(servo.plant.q - q)) < math.radians(0.01)
    vals, status = last_health(ros)
    assert vals["state"] == "holding" and vals["stale_holds"] == "1" and status.level == b"\x01"
    # the next valid command resumes; a new stale period is a new report
    ros.send(HOME)
    assert ros.spin_until(lambda: not servo.holding and servo.counts["commands"] == 2)
    assert np.max(np.abs(servo.plant.q - HOME)) < math.radians(0.01)
    assert ros.spin_until(lambda: servo.counts["stale_holds"] == 2, 1.0)


def test_watchdog_clock_starts_when_the_command_is_executed_realtime(ros):
    """Against the clock (rtf 1) a command takes ~step_time to execute: no hold while moving."""
    servo = ros.servo(real_time_factor=1.0, command_timeout=0.05, step_time=0.3)
    assert ros.connected(servo)
    ros.send(HOME + np.radians([3.0, 3.0, -3.0]))
    assert ros.spin_until(lambda: servo.counts["commands"] == 1)
    t_cmd_sim = servo.plant.time
    assert ros.spin_until(lambda: servo.holding, 3.0)
    # the hold came only after the 0.3 s interpolation ended, the arm settled, + command_timeout
    assert servo.plant.time - t_cmd_sim >= 0.3 + 0.05
    assert servo.counts["settled"] + servo.counts["at_rest"] == 1 and servo.counts["stale_holds"] == 1


# -- validation ---------------------------------------------------------------------------------

def test_bad_commands_rejected_counted_logged_throttled(ros, capfd):
    servo = ros.servo()
    assert ros.connected(servo)
    q0 = servo.plant.q.copy()
    bad = [([math.nan, 2.0, 2.0], NAMES, "non_finite"), ([math.inf, 2.0, 2.0], NAMES, "non_finite"),
           ([1.0, -math.inf, 2.0], NAMES, "non_finite"),
           ([1.0, 2.0], NAMES[:2], "wrong_length"), ([1.0, 2.0, 2.0, 2.0], NAMES + ["joint_4"], "wrong_length"),
           ([1.0, 2.0, 2.0], ["joint_1", "joint_2", "elbow"], "unknown_names"),      # unknown + missing
           ([1.0, 2.0, 2.0], ["joint_1", "joint_1", "joint_2"], "unknown_names")]    # duplicate, missing
    t0 = time.monotonic()
    for pos, names, _ in bad:
        ros.send(pos, names)
    want = {"non_finite": 3, "wrong_length": 2, "unknown_names": 2}
    assert ros.spin_until(lambda: servo.filter.rejected == want), servo.filter.rejected
    assert servo.counts["commands"] == 0
    assert np.array_equal(servo.plant.q, q0)                  # the arm held its posture
    # counted in diagnostics, published on change (well before the 1 Hz period)
    assert ros.spin_until(lambda: (last_health(ros, t0)[0] or {}).get("rejected") == "7", 0.5)
    vals, _ = last_health(ros, t0)
    assert (vals["rejected_non_finite"], vals["rejected_wrong_length"],
            vals["rejected_unknown_names"]) == ("3", "2", "2")
    err = capfd.readouterr().err
    assert err.count("joint_command rejected") == 1            # throttled: one line for the burst
    # still running: a valid command is executed
    ros.send(HOME + np.radians([1.0, 1.0, 1.0]))
    assert ros.spin_until(lambda: servo.counts["commands"] == 1 and servo.state in ("settled", "at_rest"))


def test_command_outside_limits_clamped_and_reported(ros, capfd):
    servo = ros.servo()
    assert ros.connected(servo)
    t0 = time.monotonic()
    ros.send([HOME[0], HI + math.radians(5.0), LO - math.radians(3.0)])   # within command_margin_deg (10)
    assert ros.spin_until(lambda: servo.counts["clamped"] == 1 and servo.state in ("settled", "at_rest"), 5.0)
    q = servo.plant.q
    assert LO <= q.min() and q.max() <= HI
    assert abs(q[1] - HI) < math.radians(0.01) and abs(q[2] - LO) < math.radians(0.01)
    assert ros.spin_until(lambda: (last_health(ros, t0)[0] or {}).get("clamped") == "1", 0.5)
    # every joint_states sample stayed inside the stops; at rest on the stops the velocity is ~0
    # (PRIM's "moved and at rest" test must fire when a clamped command is not reached)
    assert all(LO - 1e-12 <= min(m.position) and max(m.position) <= HI + 1e-12 for m in ros.of("js", t0))
    assert ros.spin_until(lambda: len(ros.of("js", t0)) > 0)
    assert np.max(np.abs(ros.of("js", t0)[-1].velocity)) <= 1e-3
    assert "clamped to the joint stops" in capfd.readouterr().err


def test_forged_commands_refused_not_clamped_counted_and_throttled(ros, capfd):
    """1e308 or 20 deg past a stop: refused (posture held, counted in diagnostics, one log line per
    throttle period), never clamped into a real move; the next valid command is executed."""
    servo = ros.servo(plant="kinematic")
    assert ros.connected(servo)
    t0 = time.monotonic()
    for bad in ([HOME[0], 1e308, HOME[2]], [-1e308, HOME[1], HOME[2]], [HOME[0], HI + math.radians(20.0), HOME[2]]):
        for _ in range(5):
            ros.send(bad)
    assert ros.spin_until(lambda: servo.counts["refused_out_of_range"] == 15)
    assert servo.counts["commands"] == 0 and np.allclose(servo.plant.q, HOME)
    assert ros.spin_until(lambda: (last_health(ros, t0)[0] or {}).get("refused_out_of_range") == "15", 1.5)
    assert capfd.readouterr().err.count("joint_command refused") == 1          # throttled
    q = HOME + np.radians([1.0, 1.0, -1.0])
    ros.send(q)
    assert ros.spin_until(lambda: servo.counts["commands"] == 1)
    assert np.allclose(servo.plant.q, q)


def _sources_setup(ros):
    """SERVO with the default command_sources, a stand-in PRIM (a node named artforms_prim in
    SERVO's namespace), a forger and a node named like check-driver in another namespace, each
    with a joint_command publisher on SERVO's topic, all matched and named in SERVO's graph."""
    from rclpy.node import Node

    from artforms_ros.core.contract import CHECK_DRIVER_NODE_NAME, PRIM_NODE_NAME

    servo = ros.add(ServoNode(context=ros.ctx, parameter_overrides=ros.params(plant="kinematic")))
    nodes = {"prim": ros.add(Node(PRIM_NODE_NAME, context=ros.ctx)),
             "forger": ros.add(Node("forger", context=ros.ctx)),
             "other": ros.add(Node(CHECK_DRIVER_NODE_NAME, namespace="/other", context=ros.ctx))}
    pubs = {k: n.create_publisher(JointState, "/joint_command", qos("joint_command")) for k, n in nodes.items()}
    assert ros.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()) and ros.of("js"))
    names = {"/artforms_prim", "/forger", "/other/artforms_check_driver"}
    assert ros.spin_until(lambda: names <= set(publishers(servo)))
    return servo, nodes, pubs


def publishers(node) -> dict[str, bytes]:
    """/ns/node -> endpoint gid of the joint_command publishers in ``node``'s graph."""
    return {f"{i.node_namespace.rstrip('/')}/{i.node_name}": bytes(i.endpoint_gid)
            for i in node.get_publishers_info_by_topic("/joint_command")}


def _cmd(q):
    m = JointState()
    m.name = list(NAMES)
    m.position = [float(v) for v in q]
    return m


def test_only_command_sources_move_the_arm(ros, capfd):
    """An in-range joint_command from a node that is not a command source (a forger; a node named
    like check-driver in another namespace) is refused: the arm does not move, refused_source is
    counted in diagnostics, a throttled WARN names the node and its gid. PRIM's command is
    executed, the forger's next one refused again."""
    from artforms_ros.ros.command_sources import gid_text

    servo, nodes, pubs = _sources_setup(ros)
    t0 = time.monotonic()
    forged = HOME + np.radians([20.0, -30.0, 25.0])        # well inside the stops
    pubs["forger"].publish(_cmd(forged))
    pubs["other"].publish(_cmd(forged))
    ros.spin_until(lambda: servo.counts["commands"] > 0 or servo.counts.get("refused_source") == 2, 2.0)
    ros.spin_for(0.2)
    assert np.allclose(servo.plant.q, HOME), "a forged command moved the arm"
    assert servo.counts["commands"] == 0 and servo.counts["refused_source"] == 2, servo.counts
    assert ros.spin_until(lambda: (last_health(ros, t0)[0] or {}).get("refused_source") == "2", 1.5)
    q = HOME + np.radians([1.0, 1.0, -1.0])
    pubs["prim"].publish(_cmd(q))
    assert ros.spin_until(lambda: servo.counts["commands"] == 1)
    assert np.allclose(servo.plant.q, q)
    pubs["forger"].publish(_cmd(forged))
    assert ros.spin_until(lambda: servo.counts["refused_source"] == 3)
    ros.spin_for(0.1)
    assert np.allclose(servo.plant.q, q) and servo.counts["commands"] == 1
    err = capfd.readouterr().err
    assert err.count("joint_command refused") == 1                       # throttled
    assert "/forger" in err and gid_text(publishers(servo)["/forger"]) in err
    # the known publishers are cached: three refusals and a command took at most one graph query each
    assert servo.sources.graph_queries <= 3


def test_a_command_before_its_publisher_is_named_waits_for_the_name_at_servo_too(ros, capfd):
    """SERVO, like the bridge: a joint_command whose publisher the graph does not name yet is held
    (held_for_discovery), silently, and executed once the name comes; one still unnamed after
    DISCOVERY_HOLD_S is refused with a WARN that says it waited, not that it is an attack."""
    from artforms_ros.ros.command_sources import DISCOVERY_HOLD_S

    servo, nodes, pubs = _sources_setup(ros)
    capfd.readouterr()
    graph = servo.sources.lookup
    servo.sources.lookup = lambda: []                    # discovery has not named PRIM yet
    q = HOME + np.radians([1.0, -1.0, 1.0])
    pubs["prim"].publish(_cmd(q))
    assert ros.spin_until(lambda: servo.counts["held_for_discovery"] == 1)
    ros.spin_for(0.1)
    assert servo.counts["commands"] == 0 and np.allclose(servo.plant.q, HOME)
    servo.sources.lookup = graph                         # now it does
    assert ros.spin_until(lambda: servo.counts["commands"] == 1, DISCOVERY_HOLD_S)
    assert np.allclose(servo.plant.q, q) and servo.counts.get("refused_source", 0) == 0
    assert "joint_command refused" not in capfd.readouterr().err
    from rclpy.node import Node

    ghost = ros.add(Node("ghost", context=ros.ctx)).create_publisher(JointState, "/joint_command", qos("joint_command"))
    assert ros.spin_until(lambda: ghost.get_subscription_count() > 0)
    servo.sources.lookup = lambda: []                    # a publisher the graph never names
    ghost.publish(_cmd(HOME))
    assert ros.spin_until(lambda: servo.counts.get("refused_source", 0) == 1, DISCOVERY_HOLD_S + 2.0)
    assert np.allclose(servo.plant.q, q) and servo.counts["held_for_discovery"] == 2
    err = capfd.readouterr().err
    assert f"still did not name after {DISCOVERY_HOLD_S:g} s" in err and "(yet)" not in err, err


def test_without_publisher_gids_commands_run_only_while_every_publisher_is_a_source(ros, monkeypatch):
    """An rclpy without MessageInfo.publisher_gid (Jazzy): a command cannot be attributed, so it
    is executed only while no foreign publisher is on joint_command; with a forger present even
    PRIM's command is refused (the arm holds), once it is gone PRIM's is executed."""
    import artforms_ros.ros.ros_sources as rs

    monkeypatch.setattr(rs, "message_gid", lambda info: None)
    servo, nodes, pubs = _sources_setup(ros)
    q = HOME + np.radians([2.0, -2.0, 2.0])
    pubs["prim"].publish(_cmd(q))
    assert ros.spin_until(lambda: servo.counts["refused_source"] == 1)
    assert np.allclose(servo.plant.q, HOME) and servo.counts["commands"] == 0
    for k in ("forger", "other"):
        ros.remove(nodes[k])
    ros.probe.destroy_publisher(ros.pub_cmd)                              # the harness's own publisher
    assert ros.spin_until(lambda: set(publishers(servo)) == {"/artforms_prim"})
    pubs["prim"].publish(_cmd(q))
    assert ros.spin_until(lambda: servo.counts["commands"] == 1)
    assert np.allclose(servo.plant.q, q) and servo.counts["refused_source"] == 1


def test_command_sources_any_warns_and_bad_names_refused(ros, capfd):
    from rclpy.exceptions import ParameterImmutableException  # noqa: F401  (read-only: see below)

    servo = ros.servo(plant="kinematic", command_sources=["*"])
    assert servo.sources.accepts_any
    assert "from ANY publisher" in capfd.readouterr().err
    assert ros.connected(servo)
    q = HOME + np.radians([1.0, 1.0, 1.0])
    ros.send(q)                                                           # the probe: accepted
    assert ros.spin_until(lambda: servo.counts["commands"] == 1)
    # not settable at run time: a parameter client cannot open the arm to everyone
    res = servo.set_parameters([Parameter("command_sources", value=["*", "forger"])])
    assert not res[0].successful
    with pytest.raises(ConfigError, match="command_sources"):
        ServoNode(context=ros.ctx, parameter_overrides=ros.params(command_sources=["prim/"]))


def test_zero_is_straight_mapping_reliable_joint_states_no_clock_and_hardware_id(ros, tmp_path):
    """With joint_offsets_deg [0, 180, 180] the servo plays a URDF-convention robot: joint_states
    and joint_command in the robot's angles, the arm (and its hand) the planner's. joint_states is
    reliable (a reliable subscriber matches), no /clock by default, diagnostics carry hardware_id."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from artforms_ros.core.arm import _fk

    cfg = tmp_path / "urdf.yaml"
    cfg.write_text("artforms:\n  joint_offsets_deg: [0.0, 180.0, 180.0]\n  home_posture_deg: [90.0, 120.0, 120.0]\n")
    rel = []
    ros.probe.create_subscription(JointState, "joint_states", rel.append,
                                  QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    servo = ros.servo(config_file=str(cfg), plant="kinematic")
    assert ros.connected(servo)
    assert ros.spin_until(lambda: len(rel) > 0)
    assert np.allclose(rel[-1].position, np.radians([90.0, -60.0, -60.0]))    # the robot's convention
    robot_cmd = np.radians([92.0, -58.0, -61.0])
    t0 = ros.send(robot_cmd)
    assert ros.spin_until(lambda: any(np.allclose(m.position, robot_cmd) for m in ros.of("js", t0)))
    assert np.allclose(servo.plant.q, np.radians([92.0, 122.0, 119.0]))      # the planner's
    hand = ros.of("hand", t0)[-1]
    assert np.allclose((hand.x, hand.y), _fk(servo.plant.q, np.array([10.0, 12.0, 15.0])))
    assert ros.spin_until(lambda: last_health(ros, t0)[1] is not None, 2.0)
    assert last_health(ros, t0)[1].hardware_id == "/servo_sim"
    assert not servo.clocked and ros.of("clock") == []
    # a command that is fine in robot angles but 40 deg past a stop in the planner's (elbow +70 = 250)
    ros.send(np.radians([92.0, 70.0, -61.0]))
    assert ros.spin_until(lambda: servo.counts["refused_out_of_range"] == 1)


# -- event-driven stepping and /clock -----------------------------------------------------------

def test_event_driven_step_publishes_settled_hand_then_joint_states_and_clock(ros):
    servo = ros.servo(publish_clock=True)          # dynamic, real_time_factor 0
    assert servo.event_driven and servo.clocked
    assert ros.connected(servo)
    assert ros.spin_until(lambda: len(ros.of("clock")) > 0)
    c0 = ros.of("clock")[-1].clock
    t_before = c0.sec + c0.nanosec * 1e-9
    ros.spin_for(0.3)                                     # the simulated world stands still between commands
    c = ros.of("clock")[-1].clock
    assert c.sec + c.nanosec * 1e-9 == pytest.approx(t_before)
    q = HOME + np.radians([1.5, -1.0, 2.0])
    t0 = ros.send(q)
    assert ros.spin_until(lambda: any(np.max(np.abs(np.array(m.position) - q)) <= math.radians(0.0005)
                                      for m in ros.of("js", t0)), 3.0)
    from artforms_ros.core.arm import _fk

    # event-driven: no intermediate states, only the posture before the command and the settled one
    err = [np.max(np.abs(np.array(m.position) - q)) for m in ros.of("js", t0)]
    assert all(e <= math.radians(0.0005) or np.allclose(m.position, HOME, atol=1e-9)
               for e, m in zip(err, ros.of("js", t0)))
    after = [(t, m) for t, ts, m in ros.events if ts > t0 and t in ("js", "hand")]
    first = next(i for i, (t, m) in enumerate(after)
                 if t == "js" and np.max(np.abs(np.array(m.position) - q)) <= math.radians(0.0005))
    js = after[first][1]
    assert np.max(np.abs(js.velocity)) <= 1e-3
    assert after[first - 1][0] == "hand", "hand_position must come just before the joint_states"
    hand = after[first - 1][1]
    assert np.allclose((hand.x, hand.y), _fk(np.array(js.position), np.array([10.0, 12.0, 15.0])), atol=1e-9)
    # simulated time advanced by at least the interpolation; joint_states are stamped with it
    assert ros.spin_until(lambda: len(ros.of("clock", t0)) > 0)
    c1 = ros.of("clock", t0)[-1].clock
    t_after = c1.sec + c1.nanosec * 1e-9
    assert t_after - t_before >= 0.15
    assert js.header.stamp.sec + js.header.stamp.nanosec * 1e-9 == pytest.approx(t_after, abs=1e-6)


def test_prim_steps_on_the_dynamic_arm_with_wall_clock_timeouts(ros):
    """rtf 0: PRIM (wall-clock step_timeout) reaches a target through the dynamic servo, never
    timing out a step; simulated time moved only while the servo executed commands."""
    from artforms_ros.ros.prim_node import PrimNode

    prim = ros.add(PrimNode(context=ros.ctx, parameter_overrides=[
        Parameter("output_dir", value=str(ros.tmp / "prim")), Parameter("autosave_period", value=0.0),
        Parameter("control_sources", value=CONTROL)]))
    servo = ros.servo()
    assert ros.spin_until(lambda: prim.theta is not None)
    pub = ros.probe.create_publisher(Point, "target", qos("target"))
    t0 = time.monotonic()
    pub.publish(Point(x=9.0, y=22.0))
    assert ros.spin_until(lambda: prim.mode == "reached", 15.0), prim.mode
    wall = time.monotonic() - t0
    assert prim.planner.total_steps > 5 and prim.counts["step_timeouts"] == 0
    assert servo.counts["commands"] == prim.planner.total_steps
    # each step simulated >= step_time: simulated time ran far ahead of the wall clock
    assert servo.plant.time >= 0.15 * servo.counts["commands"] > wall


@pytest.mark.parametrize("rtf, clocked", [(1.0, False), (4.0, True)])
def test_real_time_factor_paces_the_simulation(ros, rtf, clocked):
    servo = ros.servo(real_time_factor=rtf, publish_clock=True)
    assert not servo.event_driven and servo.clocked == clocked
    assert ros.connected(servo)
    ros.spin_for(0.2)
    s0, w0 = servo.plant.time, time.monotonic()
    ros.send(HOME + np.radians([2.0, 2.0, 2.0]))
    ros.spin_for(0.8)
    ratio = (servo.plant.time - s0) / (time.monotonic() - w0)
    assert 0.75 * rtf <= ratio <= 1.1 * rtf, ratio
    assert servo.state in ("settled", "at_rest", "holding")
    assert (len(ros.of("clock", w0)) > 0) == clocked
    # joint_states at ~publish_rate (50 Hz) while running against the clock
    n = len([m for m in ros.of("js", w0)])
    assert 25 <= n <= 80, n


# -- feedforward persistence ----------------------------------------------------------------------

def test_feedforward_saved_on_shutdown_autosaved_and_loaded(ros, capfd):
    from artforms_ros.core.cmac import CMAC

    path = ros.tmp / "ff.npz"
    servo = ros.servo(feedforward_file=str(path), autosave_period=0.3)
    assert ros.connected(servo)
    for k in range(3):
        ros.send(HOME + np.radians([2.0 * (k + 1), -1.0, 1.0]))
        assert ros.spin_until(lambda: servo.counts["commands"] == k + 1)
    assert ros.spin_until(lambda: servo.counts["autosaves"] >= 1, 2.0)
    assert path.is_file() and not list(ros.tmp.glob(".ff.npz*"))
    ros.send(HOME)
    assert ros.spin_until(lambda: servo.counts["commands"] == 4)
    vectors = servo.plant.sim.cmac.memory_vectors()
    assert vectors > 0
    ros.remove(servo)                                          # on_shutdown saves
    assert CMAC.load(path).memory_vectors() == vectors
    assert "saved feedforward" in capfd.readouterr().err
    again = ros.servo(feedforward_file=str(path))
    assert again.plant.sim.cmac.memory_vectors() == vectors
    assert np.array_equal(again.plant.sim.cmac.weights, CMAC.load(path).weights)
    assert "feedforward loaded from" in capfd.readouterr().err
    ros.remove(again)


def test_corrupt_or_mismatched_feedforward_file_refused_clearly(ros):
    bad = ros.tmp / "bad.npz"
    bad.write_bytes(b"not a memory file at all")
    with pytest.raises(MemoryFileError, match=r"cannot be used.*feedforward_file:=''"):
        ros.servo(feedforward_file=str(bad))
    ok = ros.tmp / "ok.npz"
    s = ros.servo(feedforward_file=str(ok))
    ros.remove(s)
    assert ok.is_file()
    with pytest.raises(MemoryFileError, match="cannot be used"):     # made for another CMAC
        ros.servo(feedforward_file=str(ok), feedforward_generalization=32)
    bad.write_bytes(ok.read_bytes()[:1000])                          # truncated
    with pytest.raises(MemoryFileError):
        ros.servo(feedforward_file=str(bad))


# -- parameters ---------------------------------------------------------------------------------

def test_parameters_descriptors_runtime_changes_and_refusals(ros):
    servo = ros.servo(bandwidth_hz=8, feedforward=False)     # int for a double: accepted
    d = servo.describe_parameter("plant")
    assert d.read_only and "one of ['dynamic', 'kinematic']" in d.additional_constraints
    d = servo.describe_parameter("real_time_factor")
    assert d.read_only and d.floating_point_range[0].to_value == pytest.approx(1000.0)
    assert servo.describe_parameter("command_timeout").floating_point_range[0].from_value == pytest.approx(0.001)
    assert not servo.plant.sim.feedforward_enabled
    assert servo.set_parameters([Parameter("feedforward", value=True)])[0].successful
    assert servo.set_parameters([Parameter("command_timeout", value=0.5)])[0].successful
    ros.send(HOME)
    assert ros.spin_until(lambda: servo.counts["commands"] == 1)
    assert servo.plant.sim.feedforward_enabled and servo.p["command_timeout"] == 0.5
    assert not servo.set_parameters([Parameter("plant", value="kinematic")])[0].successful
    assert not servo.set_parameters([Parameter("real_time_factor", value=2.0)])[0].successful
    with pytest.raises(ConfigError, match="use_sim_time"):
        ros.servo(use_sim_time=True)
    with pytest.raises(ConfigError, match="plant"):
        ros.servo(plant="hydraulic")
    with pytest.raises(ConfigError, match="link_masses"):
        ros.servo(link_masses=[1.0, 2.0])
    with pytest.raises(ConfigError, match="kp"):
        ros.servo(kp=[100.0])
    with pytest.raises(ConfigError, match="real_time_factor"):
        ros.servo(real_time_factor=-1.0)


def test_dynamics_defaults_scale_with_the_arm():
    from artforms_ros.core.config import load_config
    from artforms_ros.core.paths import config_file
    from artforms_ros.ros.ros_params import NODE_PARAMS
    from servo_sim.plant_config import dynamics_config

    p = {x.name: x.default for x in NODE_PARAMS["servo_sim"]}
    d = dynamics_config(load_config(config_file("seed_3joint_chained.yaml")), p)
    assert d.masses.tolist() == pytest.approx([1.0, 1.2, 1.5])
    assert np.all(d.friction > 0) and np.all(np.isfinite(d.torque_limits)) and d.gravity == 0.0
    assert d.torque_limits[0] > d.torque_limits[1] > d.torque_limits[2]       # the base carries the chain
    g = dynamics_config(load_config(config_file("seed_3joint_chained.yaml")), {**p, "gravity": 9.81})
    # torque limits leave room for holding the stretched arm against gravity
    assert np.all(g.torque_limits - d.torque_limits >= 9.81 * 1.5 * 7.5 - 1e-9)
    explicit = dynamics_config(load_config(config_file("seed_3joint_chained.yaml")),
                               {**p, "link_masses": [2.0], "friction": [0.0, 1.0, 2.0], "torque_limits": [5.0]})
    assert explicit.masses.tolist() == [2.0] * 3 and explicit.friction.tolist() == [0.0, 1.0, 2.0]
    assert explicit.torque_limits.tolist() == [5.0] * 3


def test_two_arms_in_two_namespaces_one_domain_no_clock_distinct_hardware_ids(ros):
    """Two servos in /arm1 and /arm2 of one domain: neither publishes /clock (one clock per
    domain at most, none unless asked), each names itself in hardware_id, each moves only on its
    own joint_command."""
    arms = {}
    diag = {"/arm1": [], "/arm2": []}
    cmd = {}

    def on_diag(m):   # one /diagnostics for the whole domain, told apart by hardware_id
        for st in m.status:
            diag.get(st.hardware_id.rsplit("/", 1)[0], []).append(m)

    ros.probe.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, on_diag, qos("diagnostics", 100))
    for ns in diag:
        arms[ns] = ros.add(ServoNode(context=ros.ctx, namespace=ns,
                                     parameter_overrides=ros.params(plant="kinematic", command_sources=[PROBE])))
        cmd[ns] = ros.probe.create_publisher(JointState, f"{ns}/joint_command", qos("joint_command"))
    assert ros.spin_until(lambda: all(p.get_subscription_count() > 0 for p in cmd.values()))
    q = HOME + np.radians([1.0, -1.0, 1.0])
    cmd["/arm1"].publish(JointState(name=NAMES, position=q.tolist()))
    assert ros.spin_until(lambda: arms["/arm1"].counts["commands"] == 1)
    assert ros.spin_until(lambda: all(diag.values()), 2.5)
    ids = {ns: {s.hardware_id for m in diag[ns] for s in m.status} for ns in diag}
    assert ids == {"/arm1": {"/arm1/servo_sim"}, "/arm2": {"/arm2/servo_sim"}}
    assert np.allclose(arms["/arm1"].plant.q, q) and np.allclose(arms["/arm2"].plant.q, HOME)
    assert arms["/arm2"].counts["commands"] == 0
    assert ros.of("clock") == [] and not any(a.clocked for a in arms.values())
