"""`artforms check-driver`: passes against real servo_sim processes (kinematic and dynamic plant,
in a namespace), fails with the right rule and reason against deliberately broken stand-in
drivers (in-process, private rclpy Context). Each on a leased domain."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from geometry_msgs.msg import Point, PointStamped  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from artforms_ros.core.arm import _fk  # noqa: E402
from artforms_ros.ros.check_driver import RULES, CheckOptions, check_driver  # noqa: E402
from artforms_ros.run.processes import node_env  # noqa: E402
from artforms_ros.ros.inputs import JointStateFilter  # noqa: E402
from artforms_ros.ros.ros_contract import qos  # noqa: E402
from ros_testing import stop_process  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
NAMES = ["joint_1", "joint_2", "joint_3"]
LINKS = np.array([10.0, 12.0, 15.0])
LO, HI = math.radians(10.0), math.radians(210.0)


def test_check_driver_passes_against_servo_sim_processes(tmp_path, ros_domains):
    """Both plants, each in its own namespace and domain, checked through the CLI (--json)."""
    doms = [ros_domains(), ros_domains()]
    procs = []
    try:
        for k, plant in enumerate(("kinematic", "dynamic")):
            env = node_env(doms[k])
            log = open(tmp_path / f"servo_{plant}.log", "wb")
            procs.append((plant, subprocess.Popen(
                [sys.executable, "-m", "servo_sim.servo_node", "--ros-args", "-r", "__ns:=/arm1", "-p",
                 f"plant:={plant}"], env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True), log))
        # a servo is up once it says what it is (after its kernels are loaded: on a fresh install
        # the dynamic arm's compile alone takes longer than the check's timeout)
        deadline = time.monotonic() + 120.0
        while not all(f"{plant} arm of 3 joints" in (tmp_path / f"servo_{plant}.log").read_text() for plant, _, _ in procs):
            assert time.monotonic() < deadline and all(p.poll() is None for _, p, _ in procs), \
                [(tmp_path / f"servo_{plant}.log").read_text() for plant, _, _ in procs]
            time.sleep(0.2)
        checks = [subprocess.Popen([sys.executable, "-m", "artforms_ros.cli.main", "check-driver", "--namespace", "/arm1",
                                    "--json", "--timeout", "15"], env=node_env(doms[k]), stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True, start_new_session=True)
                  for k in range(2)]
        for (plant, _, _), c in zip(procs, checks):
            out, err = c.communicate(timeout=90)
            assert c.returncode == 0, f"{plant}: rc {c.returncode}\n{out}\n{err}"
            rep = json.loads(out)
            assert rep["passed"] and [r["rule"] for r in rep["results"]] == list(RULES)
            assert all(r["passed"] for r in rep["results"]), rep
            assert rep["namespace"] == "/arm1"
            limit = next(r for r in rep["results"] if r["rule"] == "honours_limits")
            assert "clamped" in limit["reason"] and limit["details"]["worst_beyond_deg"] <= 0.0
    finally:
        for _, p, log in procs:
            if p.poll() is None:
                stop_process(p)
            log.close()


# ---------------------------------------------------------------------------------------------
# broken stand-ins

class StandIn(Node):
    """A minimal driver honouring the contract, with switches to break one rule each."""

    def __init__(self, ctx, *, clamp=True, hand=True, idle_stop_s=None, hand_offset=0.0, drop_first=0,
                 hand_from=0, hand_until=None, hand_lag=0, first_call_s=0.0):
        super().__init__("standin", namespace="/arm", context=ctx)
        self.clamp, self.with_hand, self.idle_stop_s, self.hand_offset = clamp, hand, idle_stop_s, hand_offset
        self.drop_first = drop_first   # commands lost (as before the subscription matched)
        # the hand is published once hand_from commands came (a hand publisher discovered late)
        # and no more after hand_until commands (broken: the hand stops)
        self.hand_from, self.hand_until, self.commands = hand_from, hand_until, 0
        # hand_lag > 0: the hand is a PointStamped computed from the joint sample hand_lag samples
        # back and stamped with its stamp (as hand_fk with a backlog on a loaded machine)
        self.hand_lag, self.history = hand_lag, []
        self.first_call_s = first_call_s   # the first timer callback takes this long (a first-call compile)
        self.q = np.radians([90.0, 120.0, 120.0])
        self.filter = JointStateFilter(NAMES)
        self.t_cmd = None
        self.pub_js = self.create_publisher(JointState, "joint_states", qos("joint_states"))
        self.pub_hand = self.create_publisher(PointStamped if hand_lag else Point, "hand_position",
                                              qos("hand_position"))
        self.create_subscription(JointState, "joint_command", self.on_cmd, qos("joint_command"))
        self.create_timer(0.02, self.on_timer)

    def on_cmd(self, msg):
        if self.drop_first > 0:
            self.drop_first -= 1
            return
        try:
            q = self.filter.position(msg)
        except ValueError:
            return
        self.q = np.clip(q, LO, HI) if self.clamp else q
        self.commands += 1
        self.t_cmd = time.monotonic()
        self.publish()

    def on_timer(self):
        if self.first_call_s:
            time.sleep(self.first_call_s)     # blocks the shared executor, as a slow callback does
            self.first_call_s = 0.0
        if self.idle_stop_s is not None and self.t_cmd is not None and time.monotonic() - self.t_cmd > self.idle_stop_s:
            return            # broken: goes silent when the commands stop
        self.publish()

    def publish(self):
        m = JointState()
        m.header.stamp = self.get_clock().now().to_msg()
        m.name = list(NAMES)
        m.position = self.q.tolist()
        self.history = (self.history + [(m.header.stamp, self.q.copy())])[-(self.hand_lag + 1):]
        if self.with_hand and self.commands >= self.hand_from and (self.hand_until is None
                                                                  or self.commands < self.hand_until):
            if self.hand_lag:
                stamp, q = self.history[0]
                x, y = _fk(q, LINKS)
                h = PointStamped()
                h.header.stamp = stamp
                h.point = Point(x=float(x) + self.hand_offset, y=float(y))
                self.pub_hand.publish(h)
            else:
                x, y = _fk(self.q, LINKS)
                self.pub_hand.publish(Point(x=float(x) + self.hand_offset, y=float(y)))
        self.pub_js.publish(m)


@pytest.fixture()
def ctx(ros_context):
    return ros_context


def run_against(ctx, standin, timeout_s=3.0, **opts):
    try:
        return check_driver("/arm", "seed_3joint_chained.yaml", context=ctx, extra_nodes=[standin],
                            options=CheckOptions(timeout=timeout_s, **opts))
    finally:
        standin.destroy_node()


def assert_only(rep, failing: str, reason_part: str):
    bad = [r.rule for r in rep.results if not r.passed]
    assert bad == [failing], rep.text()
    assert reason_part in rep.result(failing).reason, rep.result(failing).reason
    assert not rep.passed


def test_correct_stand_in_passes(ctx):
    rep = run_against(ctx, StandIn(ctx))
    assert rep.passed, rep.text()


def test_lost_first_commands_are_re_sent_not_failed(ctx):
    """The first two commands are lost (a subscription not yet matched, a dropped sample): the
    check re-sends each command until it is reached, and passes."""
    rep = run_against(ctx, StandIn(ctx, drop_first=2))
    assert rep.passed, rep.text()
    assert rep.result("reaches_commands").details["commands"][0]["sends"] >= 3


def test_a_hand_published_late_is_waited_for_and_checked_after_every_move_from_then_on(ctx):
    """The hand appears only with the first command (as a hand publisher of another node
    discovered late): the check passes and the hand was compared at every later posture."""
    rep = run_against(ctx, StandIn(ctx, hand_from=1))
    assert rep.passed, rep.text()
    moves = len(rep.result("reaches_commands").details["commands"])
    assert len(rep.result("hand_position").details["postures"]) >= moves


def test_a_stamped_hand_lagging_the_joints_is_paired_by_its_stamp(ctx):
    """The hand (PointStamped) comes 10 joint samples late, stamped with the joint sample it was
    computed from: paired by stamp, it matches the forward kinematics exactly at every posture
    (paired with the latest joint sample it would be the previous posture's hand)."""
    rep = run_against(ctx, StandIn(ctx, hand_lag=10), hand_type="point_stamped")
    assert rep.passed, rep.text()
    hand = rep.result("hand_position").details
    assert hand["worst_distance"] < 1e-9 and len(hand["postures"]) >= 5


def test_a_sample_queued_behind_a_callback_that_outlasts_the_wait_counts(ctx):
    """The driver's first callback (in this process, on the same executor) takes longer than the
    whole wait and publishes its first joint_states at its end: what arrived by the deadline is
    taken before deciding (under load an in-process driver's first numba call did this)."""
    rep = run_against(ctx, StandIn(ctx, first_call_s=2.0), timeout_s=1.5)
    assert rep.result("responds").passed, rep.text()


def test_a_hand_that_stops_after_moves_fails_the_hand_rule(ctx):
    rep = run_against(ctx, StandIn(ctx, hand_until=2), timeout_s=1.5)
    assert_only(rep, "hand_position", "hand_position on /arm/hand_position stopped")
    assert rep.result("hand_position").details["postures_without_hand"] >= 1


def test_posture_outside_the_stops_fails_inside_stops_and_commands_nothing(ctx):
    s = StandIn(ctx)
    s.q = np.radians([90.0, -60.0, -60.0])       # a URDF arm's home read without the joint mapping
    rep = run_against(ctx, s)
    r = rep.result("inside_stops")
    assert not r.passed and "joint_2 -60.0 deg not in [10, 210]" in r.reason and "joint_offsets_deg" in r.reason
    assert all(x.reason.startswith("not checked") for x in rep.results[2:])
    assert np.allclose(s.q, np.radians([90.0, -60.0, -60.0]))


@pytest.mark.parametrize("broken, rule, reason", [
    (dict(clamp=False), "honours_limits", "beyond its stop"),
    (dict(hand=False), "hand_position", "no hand_position"),
    (dict(hand_offset=2.0), "hand_position", "from the forward kinematics"),
    (dict(idle_stop_s=0.3), "survives_stale_command", "joint_states stopped while no command came"),
])
def test_broken_stand_ins_fail_the_right_rule_with_the_reason(ctx, broken, rule, reason):
    assert_only(run_against(ctx, StandIn(ctx, **broken)), rule, reason)


def test_nothing_there_fails_responds_and_skips_the_rest(ctx):
    rep = check_driver("/nobody", "seed_3joint_chained.yaml", context=ctx, options=CheckOptions(timeout=0.5))
    assert not rep.passed
    assert "no joint_states on /nobody/joint_states" in rep.result("responds").reason
    assert all(r.reason.startswith("not checked") for r in rep.results[1:])


def test_wrong_joint_names_fail_responds(ctx):
    s = StandIn(ctx)
    try:
        rep = check_driver("/arm", "seed_3joint_chained.yaml", joint_names=["a", "b", "c"], context=ctx,
                           extra_nodes=[s], options=CheckOptions(timeout=1.0))
    finally:
        s.destroy_node()
    assert not rep.result("responds").passed
    assert "do not fit the configured joints" in rep.result("responds").reason


def test_every_rule_is_checked_by_the_method_of_its_name_and_reports_read_by_rule():
    import json

    from artforms_ros.ros.check_driver import DriverReport, Rule, RuleResult, _Sequence

    assert [r.value for r in RULES] == ["responds", "inside_stops", "reaches_commands", "honours_limits",
                                        "hand_position", "survives_stale_command"]
    for rule in RULES:
        assert callable(getattr(_Sequence, rule.value)), rule
    rep = DriverReport("/arm", ["a"], [RuleResult(Rule.RESPONDS, True, "ok")], 1.0)
    assert rep.result("responds") is rep.result(Rule.RESPONDS) and not rep.passed
    with pytest.raises(KeyError, match="hand_position"):
        rep.result(Rule.HAND_POSITION)
    assert json.loads(json.dumps(rep.as_dict()))["results"][0]["rule"] == "responds"
    assert "PASS  responds: ok" in rep.text()
