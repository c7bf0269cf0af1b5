"""Scenarios of TASK / PRIM / SERVO in one process (hierarchy_testing: a private rclpy Context,
bounded spinning): unreachable targets reported and skipped by TASK, radial + practices restarts
(go_home / go_segment_start), the settle delay, a rate-limited servo, a target flood, TASK hearing
PRIM's acknowledgements, obstacles bounded by the arm in PRIM and SERVO. Each node's own tests:
test_prim_node.py, test_inputs.py, test_ros_sources.py, test/servo_sim, test/task_sim."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hierarchy_testing import Harness  # noqa: F401  (the ``ros`` fixture's harness: rclpy is needed)

from geometry_msgs.msg import Point  # noqa: E402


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


def test_rate_limited_servo_prim_still_reaches(ros):
    """SERVO executes at most rate_limit_deg per command: the arm stops short of the command,
    PRIM sees it moved and at rest, trains on what it actually did and steps on."""
    prim = ros.prim(step_timeout=5.0)
    servo = ros.servo(rate_limit_deg=0.3)
    ros.pub_target.publish(Point(x=9.0, y=22.0))
    assert ros.spin_until(lambda: prim.mode == "reached", 30.0), (prim.mode, prim.seg_steps)
    assert servo.counts["rate_limited"] > 0
    assert prim.counts["step_timeouts"] == 0      # settled by "moved and at rest", not by the timeout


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


