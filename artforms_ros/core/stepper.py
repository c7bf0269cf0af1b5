"""The PRIM stepper: event-driven planning steps around an external plant, with no ROS in it.

:class:`Stepper` owns the per-step state of PRIM that needs no ROS: the command in flight,
when it counts as executed (settle / timeout), which motion is trained on, and the bookkeeping
of path segments. The node (``prim_node``) turns messages into calls and a :class:`StepperSink`
turns the stepper's decisions back into messages; tests drive it with plain numbers.

1. A command is *in flight* (:class:`Pending`) after :meth:`Stepper.step` sent it. It completes
   when a posture sample shows the arm *settled* -- every joint within ``settle_tolerance`` of
   the command, or moved and at rest (all |velocity| <= ``settle_velocity``; a rate-limited or
   blocked arm stops short of the command) -- and a hand position newer than the command has
   arrived; or when ``step_timeout`` passes.
2. Then the planner trains on what the arm ACTUALLY did (``planner.observe``), but only on
   motion that follows the command (:func:`follows_command`): every joint ends between where it
   was and where it was sent, by at most ``follow_margin`` outside (plus ``overshoot`` of the
   step, for a dynamic arm). A move that does not (a forged joint_states sample, another
   program's joint_command, an arm pushed by hand) is counted as ``untrained_moves`` and not
   learned. The measured hand is used unless it is stale for ``hand_timeout``; then forward
   kinematics of the measured posture (counted, reported once per throttle period).
3. When the hand is within ``acura`` of the target the segment is REACHED and PRIM holds; after
   ``max_steps_per_segment`` steps it is ABANDONED (the sink is told) and PRIM holds.

A new target ends the current segment (its metrics go to ``sink.segment_ended``) and begins the
next one from the measured hand; if a command is in flight it is finished (and learned) first.
``move_to`` (restarts: go home, go to the segment start) ends the segment and commands a
posture without training; ``done(ok)`` is called when the arm settled or ``timeout`` passed.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from artforms_ros.core.config import kv_for_segment
from artforms_ros.core.metrics import SegmentMetrics
from artforms_ros.core.planner import ArtformsPlanner, Proposal

__all__ = ["Mode", "PendingKind", "Pending", "StepperSink", "StepperSettings", "Stepper", "follows_command"]


class Mode(str, enum.Enum):
    """What PRIM is doing (the ``mode`` key of its health status)."""

    IDLE = "idle"              # no segment (before the first target, after a move)
    STEPPING = "stepping"      # working on a segment
    REACHED = "reached"        # the hand is within acura of the target: holding
    ABANDONED = "abandoned"    # max_steps_per_segment used up: holding
    MOVING = "moving"          # a restart move (go_home / go_segment_start) is in flight


class PendingKind(str, enum.Enum):
    STEP = "step"   # a planning step: trained on when it completes
    MOVE = "move"   # a restart move: never trained on


@dataclass
class Pending:
    """The command in flight."""

    kind: PendingKind
    cmd: np.ndarray
    theta0: np.ndarray
    hand0: np.ndarray
    proposal: Proposal | None
    t_sent: float
    hand_seq: int
    js_seq: int
    timeout: float = 0.0
    done: Callable[[bool], None] | None = None


class StepperSink(Protocol):
    """Where the stepper's decisions go (the PRIM node implements it)."""

    def send(self, cmd: np.ndarray) -> None:
        """Publish a joint command."""

    def segment_ended(self, m: SegmentMetrics, completed: bool) -> None:
        """A segment ended (a new target, a restart, shutdown): record its metrics."""

    def segment_reached(self, segment: int) -> None:
        """The hand reached the target: PRIM holds."""

    def segment_abandoned(self, segment: int, steps: int) -> None:
        """No success after max_steps_per_segment steps: PRIM holds."""

    def hand_stale(self, count: int) -> None:
        """The hand position is stale or missing: forward kinematics used (``count`` times so far)."""

    def move_timed_out(self, timeout: float) -> None:
        """A restart move did not settle within ``timeout`` s."""


@dataclass
class StepperSettings:
    """The run-time settings of the stepper (PRIM's node parameters; angles in rad)."""

    step_timeout: float = 2.0
    settle_tolerance: float = math.radians(0.05)
    settle_velocity: float = 1e-3
    hand_timeout: float = 0.5
    follow_margin: float = math.radians(0.5)
    overshoot: float = 0.5


def follows_command(theta0: np.ndarray, cmd: np.ndarray, theta1: np.ndarray, margin: float,
                    overshoot: float = 0.5) -> bool:
    """Whether the move theta0 -> theta1 is one the command theta0 -> cmd explains: each joint
    ends in [min(theta0, cmd), max(theta0, cmd)], widened by ``margin`` + ``overshoot`` times
    that joint's commanded step (a dynamic arm overshoots a little; a blocked or rate-limited
    arm stops short, which is inside)."""
    lo = np.minimum(theta0, cmd)
    hi = np.maximum(theta0, cmd)
    slack = margin + overshoot * np.abs(cmd - theta0)
    return bool(np.all(theta1 >= lo - slack) and np.all(theta1 <= hi + slack))


class Stepper:
    """See the module docstring. ``now`` is a monotonic time in seconds, given by the caller."""

    def __init__(self, planner: ArtformsPlanner, sink: StepperSink, settings: StepperSettings | None = None,
                 first_segment: int = 0, counts: dict[str, int] | None = None):
        self.planner = planner
        self.sink = sink
        self.s = settings or StepperSettings()
        #: counters (``counts`` given: the stepper's keys are added to that dict, shared with the node)
        self.counts = counts if counts is not None else {}
        for k in ("step_timeouts", "no_move", "abandoned_segments", "hand_fallbacks", "untrained_moves", "steps"):
            self.counts.setdefault(k, 0)
        self.theta: np.ndarray | None = None
        self.vel: np.ndarray | None = None
        self.prev_theta: np.ndarray | None = None
        self.js_seq = 0
        self.hand: np.ndarray | None = None
        self.hand_t = -math.inf
        self.hand_seq = 0
        self.pending: Pending | None = None
        self.mode = Mode.IDLE
        self.target: np.ndarray | None = None
        self.target_index = -1
        self.target_tag = 0.0        # the caller's label of the segment's target (PRIM: TASK's sequence number)
        self.waiting_target: tuple[np.ndarray, int, float] | None = None
        self.next_target: tuple[np.ndarray, int, float] | None = None
        self.seg_active = False
        self.seg_index = int(first_segment)
        self.seg_t0 = 0.0
        self.seg_active_time = 0.0
        self.seg_steps = 0
        self.seg_reached = False     # the open segment signalled segment_reached
        self.seg_closest = math.inf  # the nearest any hand sample of the open segment came to its target
        self.seg_start_theta: np.ndarray | None = None
        self.active_time = 0.0       # time segments were being worked on (steps/s basis)

    # -- measurements ---------------------------------------------------------------------------
    def on_hand(self, hand: np.ndarray, now: float) -> None:
        self.hand = np.asarray(hand, dtype=np.float64)
        self.hand_t = now
        self.hand_seq += 1
        if self.seg_active and self.target is not None:
            d = math.hypot(float(self.hand[0] - self.target[0]), float(self.hand[1] - self.target[1]))
            if d < self.seg_closest:
                self.seg_closest = d
        if self.pending is not None:
            self._try_step(now)

    def on_joint_states(self, theta: np.ndarray, vel: np.ndarray | None, now: float) -> None:
        self.prev_theta = self.theta
        self.theta = np.asarray(theta, dtype=np.float64)
        self.vel = vel
        self.js_seq += 1
        if self.waiting_target is not None:
            (t, i, tag), self.waiting_target = self.waiting_target, None
            self._begin_segment(t, i, tag, now)
        self._try_step(now)

    def on_target(self, target: np.ndarray, index: int, now: float, tag: float = 0.0) -> None:
        """A checked target (``index``: its place in the configured list, -1 if not there;
        ``tag``: the caller's label, kept as :attr:`target_tag` while its segment runs)."""
        if self.pending is not None:
            # finish (and learn) the move in flight first: its hand may be the one that reached
            self.next_target = (target, index, tag)
            self._try_step(now)
            return
        self._switch_target(target, index, tag, now)

    def latest_target(self) -> tuple[np.ndarray, float] | None:
        """(target, tag) of the segment in progress or about to begin; None without one."""
        for t in (self.next_target, self.waiting_target):
            if t is not None:
                return t[0], t[2]
        if self.seg_active and self.target is not None:
            return self.target, self.target_tag
        return None

    def tick(self, now: float) -> None:
        """Called periodically: move timeouts, step timeouts, retries after a failed proposal."""
        pend = self.pending
        if pend is not None and pend.kind is PendingKind.MOVE and now - pend.t_sent > pend.timeout:
            self.pending = None
            self.mode = Mode.IDLE
            self.sink.move_timed_out(pend.timeout)
            if pend.done is not None:
                pend.done(False)
        elif pend is not None or self.mode is Mode.STEPPING:
            self._try_step(now)

    # -- restarts ---------------------------------------------------------------------------------
    def move_to(self, posture: np.ndarray, now: float, timeout: float, done: Callable[[bool], None]) -> np.ndarray:
        """End the segment and command ``posture`` (clamped to the stops); returns the command."""
        assert self.theta is not None
        self.end_segment(now)
        cmd = self.planner.arm.clamp(posture)
        self.mode = Mode.MOVING
        self.sink.send(cmd)
        self.pending = Pending(PendingKind.MOVE, cmd, self.theta.copy(), np.zeros(2), None, now, self.hand_seq,
                               self.js_seq, timeout=timeout, done=done)
        return cmd

    # -- stepping -------------------------------------------------------------------------------
    def hand_live(self, now: float) -> bool:
        return self.hand is not None and now - self.hand_t <= self.s.hand_timeout

    def current_hand(self, now: float) -> np.ndarray:
        assert self.theta is not None
        if self.hand_live(now):
            assert self.hand is not None
            return self.hand
        self.counts["hand_fallbacks"] += 1
        self.sink.hand_stale(self.counts["hand_fallbacks"])
        return self.planner.arm.hand(self.theta)

    def settled(self, pend: Pending) -> bool:
        theta = self.theta
        assert theta is not None
        tol = self.s.settle_tolerance
        if float(np.max(np.abs(theta - pend.cmd))) <= tol:
            return True
        if self.js_seq <= pend.js_seq or float(np.max(np.abs(theta - pend.theta0))) <= tol:
            return False   # no new sample yet, or the arm has not moved (a sample from before the command)
        if self.vel is not None:
            return bool(np.all(np.abs(self.vel) <= self.s.settle_velocity))
        return (self.prev_theta is not None and self.js_seq >= pend.js_seq + 2
                and float(np.max(np.abs(theta - self.prev_theta))) <= tol)

    def _try_step(self, now: float) -> None:
        if self.theta is None:
            return
        pend = self.pending
        hand1: np.ndarray | None
        if pend is not None:
            if pend.kind is PendingKind.MOVE:
                if self.settled(pend):
                    self.pending = None
                    self.mode = Mode.IDLE
                    if pend.done is not None:
                        pend.done(True)
                    if self.next_target is not None:
                        self._switch_target(*self.next_target, now)
                return
            timed_out = now - pend.t_sent >= self.s.step_timeout
            if not timed_out and not self.settled(pend):
                return
            live = self.hand_live(now)
            if live and self.hand_seq <= pend.hand_seq and not timed_out:
                return   # wait for the hand that belongs to this posture
            if timed_out:
                self.counts["step_timeouts"] += 1
            hand1 = self.hand if live else self.current_hand(now)
            assert hand1 is not None
            self.pending = None
            if pend.proposal is not None:
                if follows_command(pend.theta0, pend.cmd, self.theta, self.s.follow_margin, self.s.overshoot):
                    self.planner.observe(pend.theta0, pend.hand0, self.theta, hand1, pend.proposal)
                    self.counts["steps"] += 1
                else:
                    self.counts["untrained_moves"] += 1
            if self.next_target is not None:
                self._switch_target(*self.next_target, now)
                return
        else:
            hand1 = self.current_hand(now) if self.mode is Mode.STEPPING else None
        if self.mode is not Mode.STEPPING:
            return
        assert hand1 is not None
        if self.planner.reached(hand1):
            self._stop_segment_clock(now, Mode.REACHED)
            self.seg_reached = True
            self.sink.segment_reached(self.seg_index)
            return
        if self.seg_steps >= self.planner.cfg["max_steps_per_segment"]:
            self._stop_segment_clock(now, Mode.ABANDONED)
            self.counts["abandoned_segments"] += 1
            self.sink.segment_abandoned(self.seg_index, self.seg_steps)
            return
        prop = None
        for _ in range(3):
            prop = self.planner.propose(self.theta, hand1)
            if not prop.settle:   # settling into the start's arrival goal: not one of max_steps_per_segment
                self.seg_steps += 1
            if prop.ok:
                break
        if prop is None or not prop.ok:
            self.counts["no_move"] += 1
            return   # retried from tick()
        self.sink.send(prop.command)
        self.pending = Pending(PendingKind.STEP, prop.command, self.theta.copy(), np.array(hand1, dtype=np.float64),
                               prop, now, self.hand_seq, self.js_seq)

    # -- segments ---------------------------------------------------------------------------------
    def _switch_target(self, target: np.ndarray, index: int, tag: float, now: float) -> None:
        self.next_target = None
        self.end_segment(now)
        if self.theta is None:
            self.waiting_target = (target, index, tag)
            return
        self._begin_segment(target, index, tag, now)
        self._try_step(now)

    def _begin_segment(self, target: np.ndarray, index: int, tag: float, now: float) -> None:
        assert self.theta is not None
        hand = self.current_hand(now)
        cfg = self.planner.cfg
        if cfg["kv_schedule"]:   # the K-field schedule of the configuration, by segment number
            self.planner.kv[:] = np.asarray(kv_for_segment(cfg, self.seg_index), dtype=np.float64)
        self.planner.begin_segment(hand, target, self.theta)
        self.target = target
        self.target_index = index
        self.target_tag = tag
        self.seg_active = True
        self.seg_t0 = now
        self.seg_active_time = 0.0
        self.seg_steps = 0
        self.seg_reached = False
        self.seg_closest = math.inf
        self.seg_start_theta = self.theta.copy()
        self.mode = Mode.STEPPING

    def _stop_segment_clock(self, now: float, mode: Mode) -> None:
        if self.mode is Mode.STEPPING:
            dt = now - self.seg_t0
            self.seg_active_time = dt
            self.active_time += dt
        self.mode = mode

    def end_segment(self, now: float) -> SegmentMetrics | None:
        """End the open segment (if any): metrics to the sink; returns them."""
        if not self.seg_active:
            return None
        self._stop_segment_clock(now, self.mode if self.mode is not Mode.STEPPING else Mode.IDLE)
        assert self.theta is not None
        # a segment whose reaching was signalled (TASK was told) is completed, whatever the hand
        # does afterwards; so is one whose hand came within acura at any sample, as TASK judges
        # it (the hand may pass the target mid-step: TASK then sends the next target while this
        # step is in flight); otherwise the hand now decides, by kinematics when it is stale
        hand = self.hand if self.hand_live(now) else self.planner.arm.hand(self.theta)
        completed = (self.seg_reached or self.seg_closest <= float(self.planner.cfg["acura"])
                     or bool(self.planner.reached(hand)))
        m = self.planner.end_segment(completed, segment=self.seg_index, target_index=self.target_index,
                                     wall_time_s=self.seg_active_time)
        self.seg_active = False
        self.seg_index += 1
        self.sink.segment_ended(m, completed)
        return m
