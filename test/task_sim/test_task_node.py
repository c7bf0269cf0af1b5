"""task_sim.task_node: the TASK node alone, in-process (private rclpy Context, bounded spinning),
against a stand-in PRIM (its go_home / go_segment_start services and its target / segment
statuses on diagnostics) and a hand the test publishes: start-up, the latched target and its
sequence number, reaching, re-publishing an unacknowledged target, failing on PRIM's word or a
timeout, the restart from home after a failure, task.json and its resume, bad hands."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from ros_testing import NodeHarness

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Point  # noqa: E402
from rclpy.node import Node  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from artforms_ros.core.contract import (DIAGNOSTICS_TOPIC, KEY_SEQ, KEY_STATE, PRIM_NODE_NAME, SegmentState,  # noqa: E402
                                        StatusKind, status_name)
from artforms_ros.core.errors import ConfigError  # noqa: E402
from artforms_ros.ros.diagnostics import diag_array, diag_status, read_statuses  # noqa: E402
from artforms_ros.ros.ros_contract import qos  # noqa: E402
from task_sim.task_node import TaskNode, TaskState  # noqa: E402

TARGETS = [[5.0, 25.0], [-8.0, 22.0], [12.0, 18.0]]


class StandInPrim(Node):
    """PRIM as TASK sees it: the restart services (answered at once, counted) and the statuses
    it publishes about targets and segments."""

    def __init__(self, ctx):
        super().__init__(PRIM_NODE_NAME, context=ctx)
        self.calls = {"go_home": 0, "go_segment_start": 0}
        for name in self.calls:
            self.create_service(Trigger, f"{PRIM_NODE_NAME}/{name}", self._answer(name))
        self.pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos(DIAGNOSTICS_TOPIC))

    def _answer(self, name):
        def cb(_req, res):
            self.calls[name] += 1
            res.success = True
            return res
        return cb

    def status(self, kind: StatusKind, state: SegmentState, seq: int) -> None:
        self.pub.publish(diag_array(self, [diag_status(status_name(PRIM_NODE_NAME, kind),
                                                       {KEY_STATE: state.value, KEY_SEQ: seq})]))


class Harness(NodeHarness):
    def __init__(self, ctx, tmp):
        super().__init__(ctx, tmp)
        self.prim = self.add(StandInPrim(ctx))
        self.targets: list[tuple[float, float, int]] = []
        self.progress: list[dict] = []
        self.probe.create_subscription(Point, "target", lambda m: self.targets.append((m.x, m.y, int(m.z))),
                                       qos("target", 100))
        self.probe.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diag, qos(DIAGNOSTICS_TOPIC, 100))
        self.pub_hand = self.probe.create_publisher(Point, "hand_position", qos("hand_position"))

    def _on_diag(self, msg) -> None:
        for s in read_statuses(msg):
            if s.kind == StatusKind.PROGRESS.value:
                self.progress.append(dict(s.values))

    def task(self, **kw):
        kw.setdefault("output_dir", str(self.tmp / "task"))
        kw.setdefault("exit_when_done", True)
        kw.setdefault("targets", [c for t in TARGETS for c in t])
        return self.add(TaskNode(context=self.ctx, parameter_overrides=self.params(**kw)))

    def hand(self, x: float, y: float) -> None:
        self.pub_hand.publish(Point(x=float(x), y=float(y)))

    def issued(self, k: int, timeout: float = 10.0) -> tuple[float, float, int]:
        """The k-th target published (1-based), once it is."""
        assert self.spin_until(lambda: len(self.targets) >= k, timeout), (k, self.targets)
        return self.targets[k - 1]

    def reach_current(self, task: TaskNode) -> None:
        seq = task.seq
        x, y = task.plan.target
        self.prim.status(StatusKind.TARGET, SegmentState.ACCEPTED, seq)
        self.hand(x, y)
        assert self.spin_until(lambda: task.seq != seq or task.done), f"segment {seq} not reached"


@pytest.fixture()
def ros(ros_context, tmp_path):
    with Harness(ros_context, tmp_path) as h:
        yield h


def test_no_target_before_servo_and_prim_are_up_then_the_first_one_with_seq_1(ros):
    task = ros.task(segments=3)
    ros.spin_for(0.5)
    assert task.state is TaskState.WAITING and not ros.targets       # no hand yet: SERVO is not up
    ros.hand(0.0, 30.0)
    x, y, seq = ros.issued(1)
    assert (x, y) == pytest.approx(tuple(TARGETS[0])) and seq == 1 and task.state is TaskState.REACHING


def test_each_reached_target_is_followed_by_the_next_and_the_run_ends_with_task_json(ros):
    task = ros.task(segments=3)
    ros.hand(0.0, 30.0)
    ros.issued(1)
    for k in range(3):
        ros.reach_current(task)
    assert ros.spin_until(lambda: task.done and len(ros.targets) >= 3)
    assert task.exit_code == 0 and [t[2] for t in ros.targets[:3]] == [1, 2, 3]
    doc = json.loads((ros.tmp / "task" / "task.json").read_text())
    assert [r["reached"] for r in doc["results"]] == [True, True, True]
    assert ros.spin_until(lambda: any(p.get("segments") == "3" for p in ros.progress))
    last = next(p for p in reversed(ros.progress) if p.get("segments") == "3")
    assert last["reached"] == "3" and last["failed"] == "0"


def test_a_target_prim_has_not_acknowledged_is_published_again_with_its_seq_and_not_once_acknowledged(ros):
    task = ros.task(segments=2, ack_timeout=0.2)
    ros.hand(0.0, 30.0)
    ros.issued(1)
    assert ros.spin_until(lambda: task.counts["reissued_targets"] >= 2 and len(ros.targets) >= 3, 5.0)
    assert {t[2] for t in ros.targets} == {1}                              # the same target, the same seq
    ros.prim.status(StatusKind.TARGET, SegmentState.ACCEPTED, 1)
    ros.spin_for(0.3)
    n = task.counts["reissued_targets"]
    ros.spin_for(0.6)
    assert task.counts["reissued_targets"] == n and task.state is TaskState.REACHING


def test_an_acknowledgement_about_another_target_does_not_count(ros):
    task = ros.task(segments=2, ack_timeout=0.2)
    ros.hand(0.0, 30.0)
    ros.issued(1)
    ros.prim.status(StatusKind.TARGET, SegmentState.ACCEPTED, 7)   # another seq: another TASK's, or an old one
    assert ros.spin_until(lambda: task.counts["reissued_targets"] >= 1, 5.0)


def test_prim_abandoning_the_segment_fails_it_and_the_next_starts_from_home(ros):
    task = ros.task(segments=2, home_after_failure=True)
    ros.hand(0.0, 30.0)
    ros.issued(1)
    ros.prim.status(StatusKind.SEGMENT, SegmentState.ABANDONED, 1)
    x, y, seq = ros.issued(2)
    assert seq == 2 and ros.prim.calls["go_home"] == 1
    assert task.results[0]["reached"] is False and "abandoned" in task.results[0]["reason"]


def test_a_segment_not_reached_within_segment_timeout_fails(ros):
    task = ros.task(segments=2, segment_timeout=0.3)
    ros.hand(0.0, 30.0)
    ros.issued(1)
    ros.prim.status(StatusKind.TARGET, SegmentState.ACCEPTED, 1)
    ros.issued(2, timeout=5.0)
    assert task.results[0]["reached"] is False and "timeout" in task.results[0]["reason"]


def test_a_non_finite_hand_is_rejected_counted_and_the_task_goes_on(ros):
    task = ros.task(segments=1)
    ros.hand(0.0, 30.0)
    ros.issued(1)
    ros.prim.status(StatusKind.TARGET, SegmentState.ACCEPTED, 1)
    for k, bad in enumerate(((math.nan, 1.0), (math.inf, 0.0), (1e9, 0.0)), 1):   # TASK keeps the latest hand only
        ros.hand(*bad)
        assert ros.spin_until(lambda: task.counts["rejected_hand"] >= k), bad
    assert task.state is TaskState.REACHING
    ros.reach_current(task)
    assert ros.spin_until(lambda: task.done) and task.exit_code == 0


def test_resume_keeps_the_earlier_results_and_numbers_on(ros):
    out = ros.tmp / "task"
    out.mkdir()
    earlier = [{"segment": k, "target_index": k, "reached": True, "reason": "reached"} for k in range(2)]
    (out / "task.json").write_text(json.dumps({"results": earlier}))
    task = ros.task(segments=1)
    ros.hand(0.0, 30.0)
    assert ros.issued(1)[2] == 3          # two segments of the earlier run: this target is the third
    ros.reach_current(task)
    assert ros.spin_until(lambda: task.done)
    doc = json.loads((out / "task.json").read_text())
    assert len(doc["results"]) == 3 and doc["results"][:2] == earlier


def test_a_task_json_that_cannot_be_continued_is_refused_naming_the_file(ros):
    out = ros.tmp / "task"
    out.mkdir()
    (out / "task.json").write_text("{not json")
    with pytest.raises(ConfigError, match=r"task\.json cannot be continued.*move it away"):
        ros.task(segments=1)
