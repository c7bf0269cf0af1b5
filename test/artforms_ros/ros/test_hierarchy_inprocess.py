"""TASK / PRIM / SERVO nodes in one process with a private rclpy Context (bounded spinning).

Bad input and faults: bad JointStates (wrong length, unknown names, NaN) rejected and counted,
NaN/inf targets rejected with a log line while every node keeps running, unreachable targets
reported and skipped by TASK, radial + practices restarts (go_home / go_segment_start), the
memory services, markers.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from ros_testing import NodeHarness

from geometry_msgs.msg import Point  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from artforms_ros.core.cmac import CMAC  # noqa: E402
from artforms_ros.ros.prim_node import LEVEL_COLOURS, PrimNode  # noqa: E402
from artforms_ros.ros.inputs import JointStateFilter  # noqa: E402
from artforms_ros.ros.ros_contract import qos  # noqa: E402
from servo_sim.servo_node import ServoNode  # noqa: E402
from task_sim.task_node import TaskNode  # noqa: E402
from artforms_ros.core.contract import DEFAULT_COMMAND_SOURCES, DEFAULT_CONTROL_SOURCES, TOOL_NODE_NAME  # noqa: E402

#: the probe publishes targets and calls services as the test's own tool: a control source here
PROBE_CONTROL = [*DEFAULT_CONTROL_SOURCES, "/probe"]

@pytest.fixture()
def ros(ros_context, tmp_path):
    with Harness(ros_context, tmp_path) as h:
        yield h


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


def test_joint_state_filter_reorders_and_rejects():
    f = JointStateFilter(["joint_1", "joint_2", "joint_3"])
    assert f.position(js(["joint_3", "joint_1", "joint_2"], [3, 1, 2])).tolist() == [1, 2, 3]
    assert f.position(js([], [1, 2, 3])).tolist() == [1, 2, 3]   # no names: arm order
    for bad, reason in ((js(["joint_1", "joint_2"], [1, 2]), "wrong_length"),
                        (js(["a", "b", "c"], [1, 2, 3]), "unknown_names"),
                        (js(["joint_1", "joint_1", "joint_2"], [1, 2, 3]), "unknown_names"),
                        (js(["joint_1", "joint_2", "joint_3"], [1, math.nan, 3]), "non_finite"),
                        (js(["joint_1", "joint_2", "joint_3"], [1, math.inf, 3]), "non_finite")):
        with pytest.raises(ValueError):
            f.position(bad)
    assert f.rejected == {"wrong_length": 1, "unknown_names": 2, "non_finite": 2}
    # with the stops: a posture beyond them (by more than the margin) is refused
    g = JointStateFilter(["joint_1", "joint_2"], [0.0, 0.0], [1.0, 1.0], margin=0.1)
    assert g.position(js([], [1.05, -0.05])).tolist() == [1.05, -0.05]
    for bad in ([1.2, 0.5], [0.5, -0.2], [1e308, 0.5]):
        with pytest.raises(ValueError, match="beyond the joint stops"):
            g.position(js([], bad))
    assert g.rejected["out_of_range"] == 3


def test_bad_joint_states_rejected_nodes_keep_running(ros, capfd):
    prim = ros.prim()
    servo = ros.servo(command_sources=[*DEFAULT_COMMAND_SOURCES, "/probe"])   # the probe sends bad commands
    assert ros.spin_until(lambda: prim.theta is not None), "PRIM never got joint_states"
    bad = [js(["joint_1", "joint_2"], [1.0, 2.0]), js(["a", "b", "c"], [1.0, 2.0, 3.0]),
           js(["joint_1", "joint_2", "joint_3"], [math.nan, 2.0, 2.0])]
    assert ros.spin_until(lambda: ros.pub_js.get_subscription_count() > 0 and ros.pub_cmd.get_subscription_count() > 0)
    for m in bad:
        ros.pub_js.publish(m)
        ros.pub_cmd.publish(m)
    ros.pub_js.publish(js(["joint_1", "joint_2", "joint_3"], [1e308, 2.0, 2.0]))   # beyond the stops
    assert ros.spin_until(lambda: all(v >= 1 for v in prim.filter.rejected.values())
                          and all(v >= 1 for v in servo.filter.rejected.values()), 5.0), \
        (prim.filter.rejected, servo.filter.rejected)
    # a command with names in another order is accepted and executed
    q = np.radians([95.0, 125.0, 118.0])
    ros.pub_cmd.publish(js(["joint_3", "joint_1", "joint_2"], [q[2], q[0], q[1]]))
    assert ros.spin_until(lambda: np.allclose(servo.plant.q, q))
    # ... and both nodes still work: PRIM reaches a target through SERVO
    ros.pub_target.publish(Point(x=9.0, y=22.0))
    assert ros.spin_until(lambda: prim.mode == "reached", 15.0), prim.mode
    assert prim.planner.total_steps > 0
    err = capfd.readouterr().err
    assert "joint_states rejected" in err and "joint_command rejected" in err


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


def test_unreachable_target_reported_and_skipped(ros, capfd):
    prim = ros.prim()
    ros.servo()
    task = ros.task(segments=4, targets=[9.0, 22.0, 100.0, 0.0, -9.0, 22.0])
    assert [s.target_index for s in task.sequencer.skipped] == [1]
    assert ros.spin_until(lambda: task.done, 30.0), task.results
    assert [r["target_index"] for r in task.results] == [0, 2, 0, 2]
    assert all(r["reached"] for r in task.results)
    # an unreachable target sent straight to PRIM is refused, PRIM keeps its segment
    ros.pub_target.publish(Point(x=100.0, y=0.0))
    assert ros.spin_until(lambda: prim.counts["rejected_targets"] == 1, 5.0)
    err = capfd.readouterr().err
    assert "target 1 at (100.000, 0.000) skipped: out of reach" in err
    assert "out of reach" in err and "target rejected and ignored" in err
    import json
    doc = json.loads((ros.tmp / "task" / "task.json").read_text())
    assert doc["skipped"][0]["target_index"] == 1 and doc["reached"] == 4


@pytest.mark.parametrize("restart_mode, practices, restarts, targets", [
    (0, 1, ["home", "home", "home", "home"], [0, 1, 2, 3]),                           # radial
    (1, 2, ["none", "segment_start", "none", "segment_start"], [0, 0, 1, 1]),         # practices
])
def test_restarts_through_prim_services(ros, restart_mode, practices, restarts, targets):
    prim = ros.prim()
    servo = ros.servo()
    task = ros.task(segments=4, restart_mode=restart_mode, practices=practices, restart_timeout=5.0)
    starts = []
    orig = prim.stepper._begin_segment

    def spy(*args):
        starts.append(servo.plant.q.copy())
        orig(*args)

    prim.stepper._begin_segment = spy
    assert ros.spin_until(lambda: task.done, 60.0), (task.state, task.results)
    assert all(r["reached"] for r in task.results), task.results
    assert [r["restart"] for r in task.results] == restarts
    assert [r["target_index"] for r in task.results] == targets
    if restart_mode == 0:   # every segment starts from home
        assert all(np.allclose(q, prim.planner.home) for q in starts)
    else:                   # a practice starts where the segment it repeats started
        assert np.allclose(starts[1], starts[0]) and np.allclose(starts[3], starts[2])
        assert not np.allclose(starts[2], starts[0])


def test_settle_delay_pauses_between_segments_and_the_run_goes_on(ros):
    """settle_delay: after each segment TASK pauses on a one-shot timer of that period before the
    next target (no elapsed time is asserted: the timer's period and where each target is issued
    from are); every segment is still reached and issued once."""
    ros.prim()
    ros.servo()
    task = ros.task(segments=3, settle_delay=0.4)
    periods, issued_from_pause, in_pause = [], [], [False]
    make_timer, pause_over, publish = task.create_timer, task._pause_over, task._publish_target

    def timer(period, cb, *a, **kw):
        if cb == task._pause_over:
            periods.append(period)
        return make_timer(period, cb, *a, **kw)

    def over():
        in_pause[0] = True
        try:
            pause_over()
        finally:
            in_pause[0] = False

    task.create_timer = timer
    task._pause_over = over
    task._publish_target = lambda now: (issued_from_pause.append(in_pause[0]), publish(now))
    assert ros.spin_until(lambda: task.done, 60.0), (task.state, task.results)
    assert [r["reached"] for r in task.results] == [True, True, True], task.results
    assert task.counts["reissued_targets"] == 0
    assert issued_from_pause == [False, True, True]          # the first at the start, the others after a pause
    assert periods == [0.4, 0.4, 0.4]                          # after each segment, the last one too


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


def test_rate_limited_servo_prim_still_reaches(ros):
    """SERVO executes at most rate_limit_deg per command: the arm stops short of the command,
    PRIM sees it moved and at rest, trains on what it actually did and steps on."""
    prim = ros.prim(step_timeout=5.0)
    servo = ros.servo(rate_limit_deg=0.3)
    ros.pub_target.publish(Point(x=9.0, y=22.0))
    assert ros.spin_until(lambda: prim.mode == "reached", 30.0), (prim.mode, prim.seg_steps)
    assert servo.counts["rate_limited"] > 0
    assert prim.counts["step_timeouts"] == 0      # settled by "moved and at rest", not by the timeout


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


def test_target_flood_loses_no_real_target_and_records_agree(ros, capfd):
    """Bursts of invalid targets (more than PRIM's target queue holds) while TASK runs: every real
    target still reaches PRIM (TASK re-issues what PRIM has not acknowledged), PRIM's metrics and
    TASK's results count the same segments, and the rejections are logged throttled."""
    prim = ros.prim()
    ros.servo()
    task = ros.task(segments=8, ack_timeout=0.2, segment_timeout=20.0)
    import time

    sent = 0
    next_burst = 0.0
    deadline = time.monotonic() + 60.0
    while not task.done and time.monotonic() < deadline:
        if time.monotonic() >= next_burst and task.state == "reaching":
            for _ in range(25):                      # PRIM's queue holds 10
                ros.pub_target.publish(Point(x=math.nan, y=1.0))
                sent += 1
            next_burst = time.monotonic() + 0.03
        ros.executor.spin_once(timeout_sec=0.002)
    assert task.done, (task.state, task.results)
    assert [r["reached"] for r in task.results] == [True] * 8, task.results
    ros.remove(prim)                                 # ends PRIM's last segment, closes metrics.csv
    from artforms_ros.core.metrics import read_metric_rows

    rows = read_metric_rows(ros.tmp / "prim" / "metrics.csv")
    assert len(rows) == len(task.results) == 8
    assert [r.target_index for r in rows] == [r["target_index"] for r in task.results]
    assert prim.counts["rejected_targets"] > 0 and sent > 100
    err = capfd.readouterr().err
    # throttled: at most one line per 2 s period (plus one) however many were refused
    assert err.count("target rejected and ignored") <= 2 + 60 // 2 and err.count("target rejected") < sent / 10


def test_second_publisher_on_joint_states_is_reported(ros, capfd):
    prim = ros.prim()
    ros.servo()                                      # the one legitimate publisher ...
    assert ros.spin_until(lambda: prim.theta is not None)
    # ... and the probe's pub_js: another program on the domain
    assert ros.spin_until(lambda: prim.counts["extra_publishers"] > 0, 5.0), prim.counts
    err = capfd.readouterr().err
    assert "publishers on joint_states, expected one" in err and "/probe" in err and "/servo_sim" in err


def test_task_hears_prim_acknowledge_and_abandon(ros):
    """TASK matches PRIM's statuses by name, fully qualified hardware_id and sequence number: every
    target acknowledged (no re-issue in a calm run), an abandoned segment failed at once."""
    prim = ros.prim(max_steps_per_segment=3)          # gives up after 3 steps: most segments abandoned
    ros.servo()
    task = ros.task(segments=3, ack_timeout=5.0, segment_timeout=20.0)
    homes = []
    call = task.cli_home.call_async
    task.cli_home.call_async = lambda req: (homes.append(len(task.results)), call(req))[1]
    assert ros.spin_until(lambda: task.done, 30.0), (task.state, task.results)
    assert task.counts["reissued_targets"] == 0
    abandoned = [r for r in task.results if not r["reached"]]
    assert abandoned and all(r["reason"] == "abandoned by PRIM" for r in abandoned), \
        task.results
    assert prim.counts["abandoned_segments"] >= len(abandoned)
    # a chained run goes home only after a failed segment (home_after_failure), before the next one
    assert homes == [k + 1 for k, r in enumerate(task.results[:-1]) if not r["reached"]], (homes, task.results)


def test_obstacles_bounded_by_the_arm_in_prim_and_servo(ros):
    """A radius beyond the reach (one would put the whole workspace in contact), obstacles too far
    to touch the arm and non-finite ones are refused and counted by PRIM and SERVO alike."""
    from artforms_ros.ros.ros_contract import qos_profile

    pub_obs = ros.probe.create_publisher(Point, "obstacle", qos_profile("latched", 10))
    prim = ros.prim()
    servo = ros.servo()
    assert ros.spin_until(lambda: pub_obs.get_subscription_count() >= 2)
    bad = [Point(x=0.0, y=20.0, z=1e308), Point(x=1000.0, y=0.0, z=1.0), Point(x=math.nan, y=0.0, z=1.0)]
    for m in bad + [Point(x=-4.7, y=1.7, z=1.0)]:
        pub_obs.publish(m)
        ros.spin_for(0.05)
    assert ros.spin_until(lambda: prim.counts["rejected_obstacles"] == 3
                          and servo.counts.get("rejected_obstacles") == 3, 5.0), (prim.counts, servo.counts)
    assert prim.obstacles == [(-4.7, 1.7, 1.0)] and servo._obstacles == [(-4.7, 1.7, 1.0)]


def _run_with_forger(ros, prim, servo, task, forgeries=5):
    """Spin until TASK is done, sending ``forgeries`` in-range joint_commands from the test's own
    node (not a command source) while a planning step of PRIM's is in flight, 0.1 s apart.

    Each forgery is delivered deterministically: SERVO alone is spun (on an executor of its own)
    until it has handled the forged message, so the arm ends where the forger sent it before PRIM
    sees the outcome of its step. Left to one shared executor, the forged command may land
    between two steps instead (then PRIM's next step simply starts from there), and whether any
    lands inside a step would depend on the machine's speed."""
    import time

    from rclpy.executors import SingleThreadedExecutor

    from artforms_ros.core.stepper import PendingKind

    handled: list = []      # what SERVO did with each joint_command: ("taken", positions) or ("refused", None)
    take, refuse = servo.commands.take, servo.commands.refuse
    servo.commands.take = lambda m: (handled.append(("taken", list(m.position))), take(m))
    servo.commands.refuse = lambda v: (handled.append(("refused", None)), refuse(v))
    forged = 0
    deadline = time.monotonic() + 60
    next_forge = time.monotonic() + 0.1
    while not task.done and time.monotonic() < deadline:
        pend = prim.stepper.pending
        if (time.monotonic() >= next_forge and forged < forgeries and task.state == "reaching"
                and pend is not None and pend.kind is PendingKind.STEP):
            msg = js(["joint_1", "joint_2", "joint_3"], np.radians([60.0, 150.0, 100.0 + 10 * forged]))
            ros.executor.remove_node(servo)
            alone = SingleThreadedExecutor(context=ros.ctx)
            alone.add_node(servo)
            try:
                n0 = len(handled)
                ros.pub_cmd.publish(msg)
                until = time.monotonic() + 5.0
                while time.monotonic() < until and not any(h == ("taken", list(msg.position)) or h[0] == "refused"
                                                           for h in handled[n0:]):
                    alone.spin_once(timeout_sec=0.01)
            finally:
                alone.remove_node(servo)
                alone.shutdown(timeout_sec=1.0)
                ros.executor.add_node(servo)
            forged += 1
            next_forge = time.monotonic() + 0.1
        ros.executor.spin_once(timeout_sec=0.002)
    return forged


def test_forged_joint_commands_are_not_trained_on(ros):
    """Another program commands the arm while PRIM steps. With SERVO accepting any publisher
    (command_sources '*') the moves it caused do not follow PRIM's commands, so PRIM does not
    learn them (untrained_moves), and it still reaches its targets; with the default
    command_sources they are refused (refused_source) and cost nothing (test below)."""
    prim = ros.prim()
    servo = ros.servo(command_sources=["*"])
    task = ros.task(segments=20)
    forged = _run_with_forger(ros, prim, servo, task)
    assert task.done and forged == 5, (task.state, task.results)
    assert prim.counts["untrained_moves"] >= 1, prim.counts
    assert prim.counts["steps"] == prim.planner.total_steps         # every trained step was PRIM's own
    assert sum(r["reached"] for r in task.results) >= 19          # a forged jump may cost a segment
    assert servo.counts["commands"] >= prim.planner.total_steps + 1


def test_forged_joint_commands_are_refused_by_default(ros):
    """The same forger with SERVO's default command_sources: each forged command is refused
    (refused_source), nothing moves that PRIM did not command (no untrained moves), every segment
    is reached, every step is trained on."""
    prim = ros.prim()
    servo = ros.servo()
    task = ros.task(segments=20)
    forged = _run_with_forger(ros, prim, servo, task)
    assert task.done and forged == 5, (task.state, task.results)
    assert ros.spin_until(lambda: servo.counts["refused_source"] == 5, 2.0), servo.counts
    assert prim.counts["untrained_moves"] == 0, prim.counts
    assert sum(r["reached"] for r in task.results) == 20, task.results
    assert prim.counts["steps"] == prim.planner.total_steps         # every step was trained on


def test_control_inputs_are_taken_only_from_control_sources(ros, capfd):
    """A foreign node on the domain ('forger') sends a reachable target and an obstacle, calls
    clear_memory and sets a parameter: all refused, counted, logged once per source, the run's
    learning untouched and TASK's segments run as TASK counts them. The run's own TASK drives the
    run and 'artforms_tool' (the artforms tools' node) may clear and set once the forger's
    clients are gone."""
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from std_srvs.srv import Trigger

    from artforms_ros.ros.ros_contract import qos_profile

    own = list(DEFAULT_CONTROL_SOURCES)
    prim = ros.prim(control_sources=own)
    servo = ros.servo(control_sources=own)
    task = ros.task(segments=4, segment_timeout=20.0)
    forger = ros.add(Node("forger", context=ros.ctx))
    tool = ros.add(Node(TOOL_NODE_NAME, context=ros.ctx))
    assert ros.spin_until(lambda: prim.stepper.seg_index >= 1, 20.0), task.state
    pub_t = forger.create_publisher(Point, "target", qos("target"))
    pub_o = forger.create_publisher(Point, "obstacle", qos_profile("latched", 10))
    assert ros.spin_until(lambda: pub_t.get_subscription_count() >= 1 and pub_o.get_subscription_count() >= 2)
    for _ in range(3):                                   # a flood: counted each time, logged once
        pub_t.publish(Point(x=5.0, y=20.0, z=999.0))
    pub_o.publish(Point(x=-4.7, y=1.7, z=1.0))
    assert ros.spin_until(lambda: prim.control.book.by_input.get("target message", 0) >= 3
                          and prim.control.book.by_input.get("obstacle message", 0) >= 1
                          and servo.control.book.by_input.get("obstacle message", 0) >= 1, 5.0), \
        (prim.control.book.by_input, servo.control.book.by_input, prim.control.held)
    assert prim.obstacles == [] and servo._obstacles == []

    def call(node, name):
        cli = node.create_client(Trigger, f"artforms_prim/{name}")
        assert ros.spin_until(cli.service_is_ready, 5.0)
        fut = cli.call_async(Trigger.Request())
        assert ros.spin_until(fut.done, 15.0)
        return fut.result(), cli

    vectors = prim.planner.ltm.memory_vectors()
    assert vectors > 0
    r, cli = call(forger, "clear_memory")
    assert not r.success and "/forger" in r.message and "control_sources" in r.message, r.message
    assert prim.planner.ltm.memory_vectors() >= vectors                    # not cleared
    pc = AsyncParameterClient(forger, "artforms_prim")
    assert ros.spin_until(pc.services_are_ready, 5.0)
    fut = pc.set_parameters([Parameter("step_timeout", value=0.3)])
    assert ros.spin_until(fut.done, 5.0)
    res = fut.result().results[0]
    assert not res.successful and "/forger" in res.reason and prim.p["step_timeout"] == 0.25, res.reason
    fut = pc.get_parameters(["step_timeout"])                              # reading stays open
    assert ros.spin_until(fut.done, 5.0) and fut.result().values[0].double_value == 0.25
    # while the forger's client is on clear_memory, nobody's request is executed (it cannot be told apart)
    r, tool_cli = call(tool, "clear_memory")
    assert not r.success and "/forger" in r.message
    ros.remove(forger)                                                     # the forger leaves
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        fut = tool_cli.call_async(Trigger.Request())
        assert ros.spin_until(fut.done, 5.0)
        if fut.result().success:
            break
        ros.spin_for(0.2)
    assert fut.result().success and prim.planner.ltm.memory_vectors() == 0, fut.result().message
    tpc = AsyncParameterClient(tool, "artforms_prim")
    assert ros.spin_until(tpc.services_are_ready, 5.0)
    fut = tpc.set_parameters([Parameter("step_timeout", value=0.3)])
    assert ros.spin_until(fut.done, 5.0) and fut.result().results[0].successful, fut.result().results[0].reason
    assert prim.p["step_timeout"] == 0.3
    assert ros.spin_until(lambda: task.done, 60.0), (task.state, task.results)
    assert prim.counts["refused_control"] >= 6 and servo.counts["refused_control"] >= 1
    ros.remove(prim)                                                       # ends its open segment
    assert len(task.results) == 4 and len(prim.metrics.rows) == 4, (task.results, len(prim.metrics.rows))
    err = capfd.readouterr().err
    assert err.count("target message refused: it comes from /forger") == 1, err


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


def test_artforms_call_and_param_act_as_a_control_source(ros, ros_domain):
    """`artforms call` / `artforms param` (node artforms_tool, another rclpy Context in a thread)
    save PRIM's memory, set and read its parameter under the default control_sources; a refused
    call reports the reason (here: a foreign client on the service)."""
    import threading

    from rclpy.node import Node
    from std_srvs.srv import Trigger

    from artforms_ros.cli.ros_tools import call_service, get_parameter, set_parameter

    prim = ros.prim(control_sources=list(DEFAULT_CONTROL_SOURCES))
    got: dict = {}

    def tools():
        try:
            got["save"] = call_service("save_memory", domain_id=ros_domain)
            got["set"] = set_parameter("artforms_prim", "step_timeout", 0.4, domain_id=ros_domain)
            got["get"] = get_parameter("artforms_prim", "step_timeout", domain_id=ros_domain)
            got["bad"] = set_parameter("artforms_prim", "step_timeout", -1.0, domain_id=ros_domain)
        except Exception as e:          # shown by the assertion below
            got["error"] = repr(e)

    th = threading.Thread(target=tools)
    th.start()
    assert ros.spin_until(lambda: not th.is_alive(), 90.0)
    th.join()
    assert "error" not in got, got
    assert got["save"][0] and prim.memory_path.is_file(), got["save"]
    assert got["set"] == (True, "") and prim.p["step_timeout"] == 0.4 and got["get"] == 0.4, got
    assert not got["bad"][0] and "step_timeout" in got["bad"][1], got["bad"]       # the node's own check
    forger = ros.add(Node("forger", context=ros.ctx))
    forger.create_client(Trigger, "artforms_prim/clear_memory")
    assert ros.spin_until(lambda: any(n == "forger" for n, _ in
                                      [(i.node_name, 0) for i in prim.get_publishers_info_by_topic(
                                          "rq/artforms_prim/clear_memoryRequest", no_mangle=True)]), 5.0)
    th = threading.Thread(target=lambda: got.update(clear=call_service("clear_memory", domain_id=ros_domain)))
    th.start()
    assert ros.spin_until(lambda: not th.is_alive(), 60.0)
    th.join()
    assert not got["clear"][0] and "/forger" in got["clear"][1], got["clear"]
