"""``task_sim``: the TASK level as a ROS 2 node.

Sequences the configured targets with :class:`artforms_ros.core.sequencer.Sequencer` (chained or radial
``restart_mode``, ``practices``, ``segments`` (0: ``max_passes``), gradual introduction
``target_mode``, random ``wander``) after checking reach: a target outside the arm's annulus is
reported (log + ``diagnostics``) and skipped, never chased.

Per segment: the target is published on ``target`` (latched: transient local, depth 1, so a
late or restarted PRIM gets the current one; ``z`` = the target's sequence number 1, 2, ...,
which PRIM echoes when it acknowledges the target on ``diagnostics``) and, from segment
``obstacle_onset`` on, the
configuration's ``obstacles`` on ``obstacle`` (Point: centre, z = ``obstacle_radius``; latched
at depth = their number, and re-published with every target so a recorder that joined late
still records them). The segment is *reached* when ``hand_position`` (a Point, PointStamped or
PoseStamped: ``hand_type``) comes within ``acura`` of the target; it *fails* after
``segment_timeout`` s or when PRIM reports it abandoned (``diagnostics`` status
``<prim_node>: segment`` with ``state = abandoned`` and this target's ``seq``). A target PRIM
has not acknowledged (``<prim_node>: target``, ``state = accepted``, its ``seq``) within
``ack_timeout`` s is published again (a flood of other messages may have pushed it out of
PRIM's queue; PRIM takes a repeat of its current target as such, not as a new segment), so no
real target is lost and PRIM's metrics.csv and task.json count the same segments. Restarts:
before a radial segment, and after a failed one (``home_after_failure``), TASK
calls PRIM's ``go_home`` service, before a repeated practice ``go_segment_start``
(std_srvs/Trigger; PRIM answers when the arm has settled), then issues the target.

Start-up: TASK waits until ``hand_position`` has been seen (SERVO up), PRIM's ``go_home``
service is available (PRIM up) and the nodes in ``wait_for_nodes`` (``artforms run`` passes the
recorder) subscribe to ``target``, every subscriber of ``target``/``obstacle`` in the graph is
matched, then ``start_delay`` s more; at
most ``startup_timeout`` s (then exit code 1). Progress: a ``task_sim: progress`` status on
``diagnostics`` after every segment (keys ``segments``, ``of``, ``reached``, ``failed``,
``elapsed_s``: what ``artforms run`` shows) and a log line ``progress: k/N segments, r
reached, f failed`` every ``progress_every`` segments; at the end a summary line
``task finished: ...``, ``<output_dir>/task.json`` (per-segment results, skipped targets) if
``output_dir`` is set, and exit code 0 (``exit_when_done``) -- that is how ``artforms run``
knows the run is over. With ``resume`` an existing task.json is continued (its results kept,
segment numbers and sequence numbers going on), as PRIM continues its metrics.csv. A
non-finite ``hand_position`` is rejected and counted.

Run: ``task_sim --ros-args -p config_file:=seed_3joint_chained.yaml -p segments:=20``
(``ros2 run artforms_ros task_sim ...`` on a distribution).
"""

from __future__ import annotations

import enum
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.node import Node

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.config import require_targets
from artforms_ros.core.contract import DIAGNOSTICS_TOPIC, SegmentState, StatusKind, status_name
from artforms_ros.ros.inputs import finite_hand

from artforms_ros.core.sequencer import RESTART_HOME, RESTART_SEGMENT, Sequencer
from .task_params import NODE_NAME, PARAMS


#: TASK's timer (s): timeouts, start-up, diagnostics
TICK_PERIOD = 0.05


class TaskState(str, enum.Enum):
    WAITING = "waiting"          # for SERVO, PRIM (and the recorder)
    RESTARTING = "restarting"    # go_home / go_segment_start in progress
    REACHING = "reaching"        # a target is out
    PAUSE = "pause"              # settle_delay between segments
    DONE = "done"


class TaskNode(Node):
    """The TASK node. PRIM's node name is the parameter ``prim_node`` (its services
    ``<prim_node>/go_home`` are looked up relative to this node's namespace); ``**kwargs`` go
    to rclpy's Node."""

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs: Any):
        super().__init__(node_name, **kwargs)
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Point
        from std_srvs.srv import Trigger

        from artforms_ros.core.errors import ConfigError
        from artforms_ros.ros.hand import hand_message_type
        from artforms_ros.ros.ros_contract import qos, qos_profile
        from artforms_ros.ros.ros_params import load_node_config
        from artforms_ros.ros.inputs import Throttle

        from rclpy.task import Future

        self.done = False
        self.finished = Future()   # run_node spins until it completes
        self.exit_code = 0
        setup = load_node_config(self, PARAMS)
        self.cfg = cfg = setup.cfg
        self.p = setup.params
        prim = str(self.p["prim_node"])
        self.arm = PlanarArm.from_config(cfg)
        self.obstacles = [(float(x), float(y), float(cfg["obstacle_radius"])) for x, y in cfg["obstacles"]]
        segments = int(self.p["segments"]) or int(cfg["max_passes"])
        self.segments = segments
        require_targets(cfg, "task_sim")
        try:
            self.sequencer = Sequencer(cfg["targets"], segments=segments, chained=cfg["restart_mode"] == 1,
                                 practices=cfg["practices"], target_mode=cfg["target_mode"], wander=cfg["wander"],
                                 seed=cfg["seed"], reachable=lambda pt: self.arm.reachable(pt))
        except ValueError as e:
            raise ConfigError(f"parameter 'targets': {e}") from None
        for s in self.sequencer.skipped:
            self.get_logger().warning(f"target {s.target_index} at ({s.target[0]:.3f}, {s.target[1]:.3f}) skipped: "
                                      f"{s.reason}")
        self._plans = iter(self.sequencer)
        self.throttle = Throttle(2.0)
        self.counts = {"rejected_hand": 0, "publish_errors": 0, "reissued_targets": 0}
        from artforms_ros.ros.ros_sources import ControlGuard

        ControlGuard(self, self.p["control_sources"], self.counts).guard_parameter_writes()
        self.results: list[dict[str, Any]] = []
        self._seq0 = 0                # segments of earlier runs (resume)
        if self.p["resume"] and self.p["output_dir"] and (Path(self.p["output_dir"]) / "task.json").is_file():
            self._resume(Path(self.p["output_dir"]) / "task.json")
        self.pub_target = self.create_publisher(Point, "target", qos("target"))
        self.pub_obstacle = self.create_publisher(Point, "obstacle",
                                                  qos_profile("latched", max(1, len(self.obstacles))))
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos(DIAGNOSTICS_TOPIC))
        self.create_subscription(hand_message_type(str(self.p["hand_type"])), "hand_position", self._on_hand,
                                 qos("hand_position", 1))
        self.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diag, qos(DIAGNOSTICS_TOPIC, 200))
        self.cli_home = self.create_client(Trigger, f"{prim}/go_home")
        self.cli_start = self.create_client(Trigger, f"{prim}/go_segment_start")
        self._prim_name = prim.rsplit("/", 1)[-1]
        # PRIM's statuses carry its fully qualified name (contract): only that PRIM's count
        self._prim_fqn = self.resolve_service_name(f"{prim}/go_home").rsplit("/", 1)[0]
        self._Trigger = Trigger
        self._Point = Point
        self.hand: np.ndarray | None = None
        self.state = TaskState.WAITING
        self.t0 = time.monotonic()
        self.t_state = self.t0
        self.plan = None
        self._restart_future = None
        self._t_up = None
        self._abandoned = False
        self._acked = False
        self._t_issue = 0.0
        self._t_diag = 0.0
        # timeouts, start-up and diagnostics; what ends a segment, a restart or a pause is an
        # event of its own (hand_position, the service's answer, a one-shot timer), not a poll: a
        # 100 Hz tick cost a wake of this process's executor every ~3 planning steps
        self.create_timer(TICK_PERIOD, self._on_tick)
        self._pause_timer = None
        self.get_logger().info(
            f"{segments} segments over {len(cfg['targets']) - len(self.sequencer.skipped)} targets "
            f"({'chained' if cfg['restart_mode'] == 1 else 'radial'}, practices {cfg['practices']}, "
            f"target_mode {cfg['target_mode']}, wander {cfg['wander']} lu), {len(self.obstacles)} obstacles; "
            f"waiting for SERVO (hand_position) and PRIM ({self.cli_home.srv_name})")

    def _resume(self, path: Path) -> None:
        try:
            doc = json.loads(path.read_text())
            self.results = list(doc["results"])
        except (OSError, ValueError, KeyError, TypeError) as e:
            from artforms_ros.core.errors import ConfigError

            raise ConfigError(f"resume: {path} cannot be continued ({e}); move it away or start a new output_dir") \
                from None
        self._seq0 = len(self.results)
        self.get_logger().info(f"resuming {path}: {self._seq0} segments of earlier runs kept")

    @property
    def seq(self) -> int:
        """The sequence number of the current target (1, 2, ... over resumed runs too)."""
        return self._seq0 + (self.plan.segment if self.plan is not None else -1) + 1

    # -- callbacks ----------------------------------------------------------------------------
    def _on_hand(self, msg) -> None:
        hand = finite_hand(msg, 1.1 * float(self.arm.reach), self.counts, warn=self.get_logger().warning,
                           throttle=self.throttle)
        if hand is None:
            return
        self.hand = hand
        if self.state is TaskState.REACHING:
            self._check_reached(time.monotonic())

    def _on_diag(self, msg) -> None:
        if self.state is not TaskState.REACHING:
            return
        from artforms_ros.ros.diagnostics import read_statuses

        for s in read_statuses(msg):
            if s.node != self._prim_name or (s.hardware_id and s.hardware_id != self._prim_fqn):
                continue
            if s.seq != self.seq:
                continue   # about another target (an earlier one, or another TASK's)
            if s.kind == StatusKind.TARGET.value and s.state == SegmentState.ACCEPTED.value:
                self._acked = True
            elif s.kind == StatusKind.SEGMENT.value and s.state == SegmentState.ABANDONED.value:
                self._abandoned = True

    def _on_tick(self) -> None:
        now = time.monotonic()
        if self.state is not TaskState.WAITING and self.state is not TaskState.DONE \
                and now - self._t_diag >= self.p["diagnostics_period"]:
            self._progress(now, log=False)     # periodic too, as diagnostic aggregators expect
        if self.state is TaskState.WAITING:
            if self.hand is not None and self.cli_home.service_is_ready() and self._others_up():
                if self._t_up is None:
                    self._t_up = now
                    self.get_logger().info(f"SERVO and PRIM{' and ' + str(self.p['wait_for_nodes']) if self.p['wait_for_nodes'] else ''} "
                                           f"are up after {now - self.t0:.1f} s; starting")
                if now - self._t_up >= self.p["start_delay"]:
                    self.t_run = now
                    self._next(now)
            elif now - self.t0 > self.p["startup_timeout"]:
                missing = [w for w, ok in (("SERVO (no hand_position)", self.hand is not None),
                                           (f"PRIM (no {self.cli_home.srv_name})", self.cli_home.service_is_ready()))
                           if not ok]
                self.get_logger().error(f"giving up after {self.p['startup_timeout']} s: {missing} not up")
                self._finish(now, exit_code=1)
        elif self.state is TaskState.REACHING:
            if self._abandoned:
                self._segment_done(now, False, "abandoned by PRIM")
            elif now - self.t_state > self.p["segment_timeout"]:
                self._segment_done(now, False, f"timeout after {self.p['segment_timeout']} s")
            elif not self._acked and now - self._t_issue > self.p["ack_timeout"]:
                self._reissue(now)
        elif self.state is TaskState.RESTARTING:
            if now - self.t_state > self.p["restart_timeout"]:   # the answer ends it (_restart_done)
                self.get_logger().warning(f"restart before segment {self.plan.segment}: no answer within "
                                          f"{self.p['restart_timeout']} s; issuing the target anyway")
                self._issue(now)

    def _restart_done(self, fut) -> None:
        """PRIM answered the restart ``fut`` (the future's done callback): the target is issued,
        also after a failure."""
        if self.state is not TaskState.RESTARTING or fut is not self._restart_future:
            return   # late: the restart timed out and the segment went on already
        res = fut.result()
        if res is None or not res.success:
            self.get_logger().warning(f"restart before segment {self.plan.segment} failed: "
                                      f"{getattr(res, 'message', 'no answer')}; issuing the target anyway")
        self._issue(time.monotonic())

    def _pause_over(self) -> None:
        if self._pause_timer is not None:
            self._pause_timer.cancel()
            self.destroy_timer(self._pause_timer)
            self._pause_timer = None
        if self.state is TaskState.PAUSE:
            self._next(time.monotonic())

    def _others_up(self) -> bool:
        """The nodes of ``wait_for_nodes`` subscribe to target, and every subscriber of target and
        obstacle that the graph shows is matched to TASK's publishers (so none misses the start)."""
        want = set(self.p["wait_for_nodes"])
        if want:
            have = {i.node_name for i in self.get_subscriptions_info_by_topic(self.pub_target.topic_name)}
            if not want <= have:
                return False
        for pub in (self.pub_target, self.pub_obstacle):
            if pub.get_subscription_count() < self.count_subscribers(pub.topic_name):
                return False
        return True

    # -- sequencing ---------------------------------------------------------------------------
    def _next(self, now: float) -> None:
        self.plan = next(self._plans, None)
        if self.plan is None:
            self._finish(now)
            return
        # a segment that failed left the arm where it got stuck: start the next one from home
        # (home_after_failure, the recovery the in-process experiment uses too)
        home = self.plan.restart == RESTART_HOME or (bool(self.cfg["home_after_failure"]) and bool(self.results)
                                                     and not self.results[-1]["reached"])
        if (home or self.plan.restart == RESTART_SEGMENT) and self.plan.segment > 0:
            cli = self.cli_home if home else self.cli_start
            self._restart_future = cli.call_async(self._Trigger.Request())
            self._set_state(TaskState.RESTARTING, now)
            self._restart_future.add_done_callback(self._restart_done)
            return
        self._issue(now)

    def _publish_target(self, now: float) -> None:
        from artforms_ros.ros.ros_contract import safe_publish

        tx, ty = self.plan.target
        for ob in (self.obstacles if self.plan.segment >= self.cfg["obstacle_onset"] else ()):
            safe_publish(self.pub_obstacle, self._Point(x=float(ob[0]), y=float(ob[1]), z=float(ob[2])), self.counts)
        safe_publish(self.pub_target, self._Point(x=float(tx), y=float(ty), z=float(self.seq)), self.counts)
        self._t_issue = now

    def _reissue(self, now: float) -> None:
        self.counts["reissued_targets"] += 1
        if self.throttle.ok("reissue"):
            self.get_logger().warning(f"PRIM has not acknowledged target {self.seq} of segment {self.plan.segment} "
                                      f"after {self.p['ack_timeout']} s: publishing it again "
                                      f"[{self.counts['reissued_targets']} re-issues so far]")
        self._publish_target(now)

    def _issue(self, now: float) -> None:
        self._abandoned = False
        self._acked = False
        self._publish_target(now)
        self._set_state(TaskState.REACHING, now)
        self.hand_at_issue = None if self.hand is None else self.hand.copy()
        self._check_reached(now)

    def _check_reached(self, now: float) -> None:
        if self.hand is None or self.plan is None:
            return
        if float(np.hypot(self.hand[0] - self.plan.target[0], self.hand[1] - self.plan.target[1])) <= self.cfg["acura"]:
            self._segment_done(now, True, "")

    def _segment_done(self, now: float, reached: bool, why: str) -> None:
        plan = self.plan
        dt = now - self.t_state
        self.results.append({"segment": self._seq0 + plan.segment, "target_index": plan.target_index,
                             "target": list(plan.target), "reached": bool(reached), "time_s": dt,
                             "restart": plan.restart, "practice": plan.practice, "reason": why})
        if not reached:
            self.get_logger().warning(f"segment {plan.segment} (target {plan.target_index}) failed: {why}")
        k = len(self.results) - self._seq0
        self._progress(now, log=k % int(self.p["progress_every"]) == 0 or k == self.segments)
        if self.p["settle_delay"] > 0:
            self._set_state(TaskState.PAUSE, now)
            if self._pause_timer is None:
                self._pause_timer = self.create_timer(float(self.p["settle_delay"]), self._pause_over)
        else:
            self._next(now)

    def _set_state(self, state: TaskState, now: float) -> None:
        self.state = state
        self.t_state = now

    def _tally(self) -> dict[str, Any]:
        reached = sum(1 for r in self.results if r["reached"])
        return {"segments": len(self.results), "of": self._seq0 + self.segments, "reached": reached,
                "failed": len(self.results) - reached, "skipped_targets": len(self.sequencer.skipped),
                "elapsed_s": time.monotonic() - getattr(self, "t_run", self.t0),
                "reissued_targets": self.counts["reissued_targets"], "resumed_segments": self._seq0}

    def _progress(self, now: float, log: bool = True) -> None:
        from artforms_ros.ros.ros_contract import hardware_id, safe_publish
        from artforms_ros.ros.diagnostics import diag_array, diag_status

        self._t_diag = now
        t = self._tally()
        if log:
            self.get_logger().info(f"progress: {t['segments']}/{t['of']} segments, {t['reached']} reached, "
                                   f"{t['failed']} failed, {t['elapsed_s']:.1f} s")
        vals = {**t, "last_reason": self.results[-1]["reason"] if self.results else ""}
        safe_publish(self.pub_diag, diag_array(self, [diag_status(status_name(self.get_name(), StatusKind.PROGRESS),
                                                                  vals, hardware_id=hardware_id(self))]), self.counts)

    def _finish(self, now: float, exit_code: int = 0) -> None:
        if self.state is TaskState.DONE:
            return
        self.state = TaskState.DONE
        t = self._tally()
        self.get_logger().info(f"task finished: {t['segments']}/{t['of']} segments, {t['reached']} reached, "
                               f"{t['failed']} failed, {t['skipped_targets']} targets skipped, "
                               f"{t['elapsed_s']:.1f} s")
        if self.p["output_dir"]:
            out = Path(self.p["output_dir"])
            out.mkdir(parents=True, exist_ok=True)
            doc = {**t, "exit_code": exit_code, "results": self.results,
                   "skipped": [{"target_index": s.target_index, "target": list(s.target), "reason": s.reason}
                               for s in self.sequencer.skipped]}
            tmp = out / ".task.json.tmp"
            tmp.write_text(json.dumps(doc, indent=2) + "\n")
            tmp.replace(out / "task.json")
        self.exit_code = exit_code
        if self.p["exit_when_done"] or exit_code:
            self.done = True
            self.finished.set_result(exit_code)


def main(args: list[str] | None = None) -> int:
    from artforms_ros.ros.node_main import run_node

    return run_node(lambda: TaskNode(), args, NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
