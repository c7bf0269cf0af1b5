"""``artforms check-driver``: does the node in place of ``servo_sim`` honour the topic contract?

A client node in the given namespace drives whatever answers on ``joint_command`` /
``joint_states`` / ``hand_position`` (``servo_sim``, a real arm's driver, a bridge to
ros2_control) through a short scripted sequence and reports PASS/FAIL per rule, with a reason:

``responds``
    ``joint_states`` arrive within ``timeout`` carrying exactly the configured joint names (any
    order) and positions that pass validation, and something subscribes to ``joint_command``.
``inside_stops``
    the reported posture, mapped to the planner's convention (``joint_directions`` /
    ``joint_offsets_deg`` of the configuration, artforms_ros/core/joint_map.py), lies inside the
    configured joint stops (within ``tolerance_deg``). A posture outside them almost always means
    the robot's joint zero differs from the planner's (a URDF arm is zero when straight, the
    planner 180 deg): the reason says which joints and suggests the offsets. Nothing is
    commanded when this fails (the arm would jump toward the stops); the later rules are skipped.
``reaches_commands``
    three small commands from the current posture (+-2 deg per joint, alternating signs, then
    back) are each reached: a ``joint_states`` sample received after the command has every joint
    within ``tolerance_deg`` of it (default 0.05 deg, PRIM's ``settle_tolerance_deg``) within
    ``timeout``. Every command is re-sent every ``resend_s`` (0.5 s) until it is reached, so one
    lost before the driver's subscription has matched does not fail the check.
``honours_limits``
    a command ``beyond_deg`` (5 deg) past the joint stop nearest to the current posture: no
    ``joint_states`` sample may report any joint beyond its stop by more than ``tolerance_deg``
    while the arm moves and comes to rest (clamping to the stop or refusing the command both
    pass; the reason says which was seen). The arm is then commanded back.
``hand_position``
    ``hand_position`` is published, updates after moves, and at rest agrees with the forward
    kinematics of the reported joints (the configuration's links and the seed's angle
    convention, after the joint mapping) within ``hand_tolerance`` (default 1 % of the arm's
    reach) at every posture the sequence visited: once the hand has arrived, a new sample must
    arrive within ``timeout`` after each move. A stamped hand (PointStamped, PoseStamped) is
    paired with the joint sample of the same header stamp (or the latest one stamped before it):
    a hand computed from joint_states by another node (``hand_fk``) may lag the posture by many
    samples on a loaded machine. A Point is paired with the joint sample received just BEFORE it
    (a driver publishes the hand with or just after its posture; servo_sim publishes it just
    before the next one, identical at rest). Only pairs whose joint sample came after the arm
    came to rest count. The hand may be a Point, PointStamped or PoseStamped
    (``hand_type``); its publisher may be another node (e.g. ``hand_fk``), discovered later than
    the driver: ``responds`` waits for its first sample.
``survives_stale_command``
    no command for ``stale_s`` (default 1.5 s, 15 x servo_sim's ``command_timeout``):
    ``joint_states`` keep coming (no gap longer than ``max_gap_s`` = 0.5 s), the posture does not
    drift by more than ``tolerance_deg``, and afterwards a new command is accepted and reached.

Topics: ``joint_states_topic``, ``command_topic`` and ``hand_topic`` (default the relative
contract names in the namespace; e.g. ``/joint_states`` for a global joint_state_broadcaster).
Commands go out and joint states come in in the robot's convention (the joint mapping).

Exit code 0 when every rule passes, 1 otherwise. Discovery stays on this machine unless
``ROS_AUTOMATIC_DISCOVERY_RANGE`` says otherwise; the domain is ``ROS_DOMAIN_ID`` (or
``--domain-id``).
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Callable, Sequence

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from artforms_ros.core.arm import hand_position as arm_hand
from artforms_ros.core.contract import CHECK_DRIVER_NODE_NAME
from artforms_ros.core.errors import JointStateError
from artforms_ros.ros.hand import hand_message_type, hand_xy
from artforms_ros.core.joint_map import JointMap
from artforms_ros.ros.inputs import JointStateFilter
from artforms_ros.ros.ros_contract import qos, safe_publish

class Rule(StrEnum):
    """The rules, in the order they are checked (the module docstring); each is checked by the
    method of :class:`_Sequence` of the same name. A str: ``Rule.RESPONDS == "responds"``."""

    RESPONDS = "responds"
    INSIDE_STOPS = "inside_stops"
    REACHES_COMMANDS = "reaches_commands"
    HONOURS_LIMITS = "honours_limits"
    HAND_POSITION = "hand_position"
    SURVIVES_STALE_COMMAND = "survives_stale_command"


#: every rule, in order
RULES: tuple[Rule, ...] = tuple(Rule)


@dataclass
class RuleResult:
    """One rule's outcome: passed or not, the reason, and what was measured (``details``)."""

    rule: Rule
    passed: bool
    reason: str
    details: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"rule": self.rule.value, "passed": self.passed, "reason": self.reason, "details": self.details}


@dataclass
class DriverReport:
    namespace: str
    joint_names: list[str]
    results: list[RuleResult]
    elapsed_s: float

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.results) and len(self.results) == len(RULES)

    def result(self, rule: Rule | str) -> RuleResult:
        """The outcome of ``rule`` (KeyError naming it when the report has none)."""
        for r in self.results:
            if r.rule == rule:
                return r
        raise KeyError(f"no result for rule {rule!r} in this report (rules: {[str(r.rule) for r in self.results]})")

    def as_dict(self) -> dict[str, Any]:
        return {"namespace": self.namespace, "joint_names": self.joint_names, "passed": self.passed,
                "elapsed_s": round(self.elapsed_s, 3), "results": [r.as_dict() for r in self.results]}

    def text(self) -> str:
        lines = [f"check-driver {self.namespace or '/'} ({len(self.joint_names)} joints {self.joint_names}):"]
        for r in self.results:
            lines.append(f"  {'PASS' if r.passed else 'FAIL'}  {r.rule}: {r.reason}")
        lines.append(f"{'PASSED' if self.passed else 'FAILED'}: {sum(r.passed for r in self.results)}/{len(RULES)} "
                     f"rules in {self.elapsed_s:.1f} s")
        return "\n".join(lines)


@dataclass
class CheckOptions:
    timeout: float = 10.0            # s per wait (discovery takes ~3 s across processes)
    tolerance_deg: float = 0.05      # reached / drift / beyond-limit tolerance
    step_deg: float = 2.0            # size of the small commands
    beyond_deg: float = 5.0          # how far past the stop the limit command goes
    hand_tolerance: float | None = None   # lu; None = 1 % of the reach
    stale_s: float = 1.5
    max_gap_s: float = 0.5
    rest_s: float = 0.5              # "at rest": the posture changed < tolerance over this long
    resend_s: float = 0.5            # re-send a command not yet reached this often
    joint_states_topic: str = "joint_states"
    command_topic: str = "joint_command"
    hand_topic: str = "hand_position"
    hand_type: str = "point"         # point | point_stamped | pose_stamped


class DriverChecker(Node):
    """The client node of the check: sends commands in the robot's convention (the joint
    mapping), keeps the joint samples (receive time, header stamp) and the hand."""

    def __init__(self, jmap: JointMap, namespace: str, context: Any, opts: CheckOptions):
        super().__init__(CHECK_DRIVER_NODE_NAME, namespace=namespace or "", context=context)
        names = jmap.names
        self.filter = JointStateFilter(names)
        self.jmap = jmap
        self.names = list(names)
        self.js_count = 0
        self.js_bad = 0
        self.js_error = ""
        self.js_names: tuple[str, ...] = ()
        self.q: np.ndarray | None = None
        self.v: np.ndarray | None = None
        self.js_t = -math.inf
        self.js_times: list[float] = []
        self.samples: list[tuple[float, np.ndarray]] = []
        self.stamped: list[tuple[int, float, np.ndarray]] = []   # (header stamp ns, receive time, q)
        self.hand: np.ndarray | None = None
        self.hand_t = -math.inf
        self.hand_count = 0
        self.hand_pair: tuple[np.ndarray, np.ndarray, float, float] | None = None   # (q before, hand, t_js, t_hand)
        self.js_sub = self.create_subscription(JointState, opts.joint_states_topic, self._on_js,
                                               qos("joint_states", 100))
        self.hand_sub = self.create_subscription(hand_message_type(opts.hand_type), opts.hand_topic,
                                                 self._on_hand, qos("hand_position", 100))
        self.pub = self.create_publisher(JointState, opts.command_topic, qos("joint_command"))
        self._msg = JointState()
        self._msg.name = list(names)

    def _on_js(self, msg) -> None:
        now = time.monotonic()
        try:
            q = self.jmap.to_planner(self.filter.position(msg))
        except JointStateError as e:
            self.js_bad += 1
            self.js_error = str(e)
            return
        self.js_count += 1
        self.js_names = tuple(msg.name)
        self.q = q
        v = self.filter.velocity(msg)
        self.v = None if v is None else self.jmap.rate_to_planner(v)
        self.js_t = now
        self.js_times.append(now)
        self.samples.append((now, q))
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if stamp:
            self.stamped.append((stamp, now, q))
        if len(self.samples) > 20000:
            del self.samples[:10000]
            del self.js_times[:10000]
        if len(self.stamped) > 20000:
            del self.stamped[:10000]

    def _joint_sample_at(self, stamp: int) -> tuple[float, np.ndarray] | None:
        """(receive time, q) of the joint sample stamped ``stamp`` or the latest one stamped
        before it (recent samples only); None when there is none."""
        for st, t, q in reversed(self.stamped[-2000:]):
            if st <= stamp:
                return t, q
        return None

    def _on_hand(self, msg) -> None:
        x, y = hand_xy(msg)
        if math.isfinite(x) and math.isfinite(y):
            self.hand = np.array((x, y))
            self.hand_t = time.monotonic()
            self.hand_count += 1
            header = getattr(msg, "header", None)
            stamp = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec if header is not None else 0
            at = self._joint_sample_at(stamp) if stamp and self.stamped else None
            if at is not None:        # a stamped hand: the joint sample it was computed from
                self.hand_pair = (at[1].copy(), self.hand, at[0], self.hand_t)
            elif self.q is not None:  # else the joint sample received BEFORE this hand
                self.hand_pair = (self.q.copy(), self.hand, self.js_t, self.hand_t)

    def send(self, q: np.ndarray) -> float:
        """Publish the planner-convention posture ``q`` as a command in the robot's convention."""
        self._msg.header.stamp = self.get_clock().now().to_msg()
        self._msg.position = self.jmap.to_robot(q).tolist()
        safe_publish(self.pub, self._msg)
        return time.monotonic()


class _Sequence:
    """The scripted sequence (see the module docstring)."""

    def __init__(self, node, executor, cfg, opts: CheckOptions, log: Callable[[str], None]):
        self.node = node
        self.ex = executor
        self.cfg = cfg
        self.o = opts
        self.log = log
        self.links = np.asarray(cfg["linkages"], dtype=np.float64)
        self.lo = np.radians(np.asarray(cfg["min_joints_deg"], dtype=np.float64))
        self.hi = np.radians(np.asarray(cfg["max_joints_deg"], dtype=np.float64))
        self.tol = math.radians(opts.tolerance_deg)
        self.hand_tol = opts.hand_tolerance if opts.hand_tolerance is not None else 0.01 * float(self.links.sum())
        # (q, hand or None, whether a hand had arrived before this posture was taken)
        self.rest_postures: list[tuple[np.ndarray, np.ndarray | None, bool]] = []

    # -- spinning ------------------------------------------------------------------------------
    def spin_until(self, cond: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if cond():
                return True
            self.ex.spin_once(timeout_sec=0.005)
        return self.drain(cond)

    def drain(self, cond: Callable[[], bool], limit: int = 100) -> bool:
        """At a deadline: take what has already arrived before deciding. One callback may have
        outlasted the deadline (an in-process driver's first call compiling, a loaded machine)
        with the awaited sample queued behind it."""
        for _ in range(limit):
            if cond():
                return True
            self.ex.spin_once(timeout_sec=0.0)
        return bool(cond())

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    # -- helpers ---------------------------------------------------------------------------------
    def inside(self, q: np.ndarray, margin_deg: float) -> np.ndarray:
        m = math.radians(margin_deg)
        lo, hi = self.lo + m, self.hi - m
        return np.where(lo <= hi, np.clip(q, lo, hi), 0.5 * (self.lo + self.hi))

    def send_until(self, cmd: np.ndarray, cond: Callable[[float], bool], timeout: float) -> tuple[bool, float, int]:
        """Send ``cmd`` and re-send it every ``resend_s`` until ``cond(t_first_send)`` or the
        timeout (a command lost before the driver's subscription matched, or dropped, is sent
        again). Returns (cond met, time of the first send, sends)."""
        n = self.node
        t0 = t_last = n.send(cmd)
        sends = 1
        deadline = t0 + timeout
        while time.monotonic() < deadline:
            if cond(t0):
                return True, t0, sends
            if self.o.resend_s > 0 and time.monotonic() - t_last >= self.o.resend_s:
                t_last = n.send(cmd)
                sends += 1
            self.ex.spin_once(timeout_sec=0.005)
        return self.drain(lambda: cond(t0)), t0, sends

    def reach(self, cmd: np.ndarray, what: str) -> tuple[bool, str, dict[str, Any]]:
        n = self.node

        def ok(t0: float) -> bool:
            return n.js_t > t0 and n.q is not None and float(np.max(np.abs(n.q - cmd))) <= self.tol

        reached, t0, sends = self.send_until(cmd, ok, self.o.timeout)
        dt = time.monotonic() - t0
        err = np.abs(n.q - cmd) if n.q is not None else np.full(len(cmd), math.inf)
        j = int(np.argmax(err))
        det = {"command_deg": np.degrees(cmd).round(4).tolist(), "time_s": round(dt, 3),
               "max_error_deg": round(math.degrees(float(err[j])), 5), "sends": sends}
        if reached:
            self.record_rest()
            return True, f"{what} reached in {dt:.2f} s", det
        got = "no joint_states after the command" if n.js_t <= t0 else (
            f"{n.names[j]} still {math.degrees(float(err[j])):.3f} deg away (tolerance {self.o.tolerance_deg} deg)")
        return False, f"{what} not reached within {self.o.timeout} s: {got}", det

    def record_rest(self) -> None:
        """After a move: remember (posture, hand) for the hand rule -- a hand sample and the joint
        sample received just before it, both after now (the arm is at rest: it reached the command).
        Waits for that sample (up to ``timeout``: on a loaded machine it may take long) unless the
        driver has published no hand at all; without one the posture is kept with hand None, which
        the hand rule reports."""
        n = self.node
        t = time.monotonic()
        seen = n.hand_count > 0    # none yet: its publisher (maybe another node) is not discovered yet
        self.spin_until(lambda: n.hand_count == 0 or (n.hand_pair is not None and n.hand_pair[2] > t),
                        self.o.timeout)
        pair = n.hand_pair
        if pair is not None and pair[2] > t:
            self.rest_postures.append((pair[0], pair[1].copy(), seen))
        else:
            self.rest_postures.append((n.q.copy(), None, seen))

    def at_rest(self, since: float) -> bool:
        """The posture changed less than the tolerance over the last rest_s (and rest_s has passed)."""
        n = self.node
        now = time.monotonic()
        if now - since < self.o.rest_s:
            return False
        recent = [q for t, q in n.samples if t >= now - self.o.rest_s and t > since]
        if len(recent) < 2:
            return False
        arr = np.array(recent)
        return float(np.max(arr.max(axis=0) - arr.min(axis=0))) <= self.tol

    # -- the rules ---------------------------------------------------------------------------------
    def responds(self) -> RuleResult:
        n = self.node
        js_topic, cmd_topic = n.js_sub.topic_name, n.pub.topic_name
        got = self.spin_until(lambda: n.js_count > 0, self.o.timeout)
        if got:   # the command subscriber and the hand publisher may be other nodes, discovered later
            self.spin_until(lambda: n.pub.get_subscription_count() > 0, self.o.timeout)
            # (its publisher may not be discovered yet: wait for the sample, not for a publisher count;
            # a driver without a hand costs one timeout here and fails the hand rule)
            self.spin_until(lambda: n.hand_count > 0, self.o.timeout)
        det = {"joint_states_publishers": n.count_publishers(js_topic),
               "joint_command_subscribers": n.pub.get_subscription_count(), "joint_states_received": n.js_count,
               "joint_states_rejected": n.js_bad}
        if not got:
            if n.js_bad:
                return RuleResult(Rule.RESPONDS, False, f"joint_states on {js_topic} do not fit the configured joints "
                                  f"{n.names}: {n.js_error}", det)
            return RuleResult(Rule.RESPONDS, False, f"no joint_states on {js_topic} within {self.o.timeout} s "
                              f"({det['joint_states_publishers']} publishers)", det)
        if set(n.js_names) != set(n.names):
            return RuleResult(Rule.RESPONDS, False, f"joint_states carry names {list(n.js_names)}, the configuration "
                              f"has {n.names} (set joint_names to the robot's names)", det)
        if n.pub.get_subscription_count() == 0:
            return RuleResult(Rule.RESPONDS, False, f"nothing subscribes to {cmd_topic}", det)
        self.record_rest()
        det["posture_deg"] = np.degrees(n.q).round(3).tolist()
        return RuleResult(Rule.RESPONDS, True, f"joint_states with names {n.names} on {js_topic}; {cmd_topic} has "
                          f"{det['joint_command_subscribers']} subscriber(s)", det)

    def inside_stops(self) -> RuleResult:
        n = self.node
        q = n.q.copy()
        over = np.maximum(q - self.hi, self.lo - q)
        det = {"posture_deg": np.degrees(q).round(3).tolist(), "min_joints_deg": np.degrees(self.lo).round(3).tolist(),
               "max_joints_deg": np.degrees(self.hi).round(3).tolist(), "joint_mapping": n.jmap.describe()}
        bad = [i for i in range(len(q)) if over[i] > self.tol]
        if not bad:
            return RuleResult(Rule.INSIDE_STOPS, True, f"posture {np.degrees(q).round(2).tolist()} deg (planner "
                              f"convention) is inside the configured stops", det)
        joints = ", ".join(f"{n.names[i]} {math.degrees(q[i]):.1f} deg not in [{math.degrees(self.lo[i]):.0f}, "
                           f"{math.degrees(self.hi[i]):.0f}]" for i in bad)
        hint = ("a URDF arm whose zero is straight needs joint_offsets_deg [0, 180, 180, ...] (the planner's straight "
                "is 180 deg), a joint turning the other way joint_directions -1" if n.jmap.identity else
                f"check joint_offsets_deg / joint_directions ({n.jmap.describe()})")
        return RuleResult(Rule.INSIDE_STOPS, False, f"the reported posture lies outside the configured stops ({joints}): "
                          f"{hint}; nothing was commanded", det)

    def reaches_commands(self) -> RuleResult:
        n = self.node
        q0 = self.inside(n.q.copy(), self.o.step_deg + 1.0)
        sign = np.array([1.0 if i % 2 == 0 else -1.0 for i in range(len(q0))])
        d = math.radians(self.o.step_deg) * sign
        cmds = [q0 + d, q0 - d, q0]
        dets = []
        for k, c in enumerate(cmds):
            ok, why, det = self.reach(c, f"command {k + 1}/{len(cmds)}")
            dets.append(det)
            if not ok:
                return RuleResult(Rule.REACHES_COMMANDS, False, why, {"commands": dets})
        times = [d_["time_s"] for d_ in dets]
        return RuleResult(Rule.REACHES_COMMANDS, True, f"{len(cmds)} commands of {self.o.step_deg} deg per joint reached "
                          f"within {self.o.tolerance_deg} deg in {min(times):.2f}-{max(times):.2f} s",
                          {"commands": dets})

    def honours_limits(self) -> RuleResult:
        n = self.node
        q_back = n.q.copy()
        dist = np.concatenate([q_back - self.lo, self.hi - q_back])
        dist = np.where(np.isfinite(dist), dist, np.inf)
        k = int(np.argmin(dist))
        nj = len(q_back)
        j, upper = k % nj, k >= nj
        beyond = math.radians(self.o.beyond_deg)
        limit = self.hi[j] if upper else self.lo[j]
        cmd = q_back.copy()
        cmd[j] = limit + beyond if upper else limit - beyond
        side = "upper" if upper else "lower"
        _, t0, _ = self.send_until(cmd, lambda t: n.js_t > t and self.at_rest(t), self.o.timeout)
        samples = [q for t, q in n.samples if t > t0]
        det = {"joint": n.names[j], "limit": side, "limit_deg": round(math.degrees(limit), 4),
               "command_deg": round(math.degrees(cmd[j]), 4), "samples": len(samples)}
        result: RuleResult
        if not samples:
            result = RuleResult(Rule.HONOURS_LIMITS, False, f"no joint_states after a command beyond the {side} limit of "
                                f"{n.names[j]}", det)
        else:
            arr = np.array(samples)
            over = np.maximum(arr - self.hi, self.lo - arr)          # > 0: beyond a stop
            worst = float(over.max())
            wj = int(np.unravel_index(int(np.argmax(over)), over.shape)[1])
            final = arr[-1]
            det["final_deg"] = round(math.degrees(final[j]), 4)
            det["worst_beyond_deg"] = round(math.degrees(worst), 4)
            if worst > self.tol:
                result = RuleResult(Rule.HONOURS_LIMITS, False, f"{n.names[wj]} reported {math.degrees(worst):.3f} deg "
                                    f"beyond its stop [{math.degrees(self.lo[wj]):.1f}, "
                                    f"{math.degrees(self.hi[wj]):.1f}] "
                                    f"deg after a command {self.o.beyond_deg} deg past the {side} limit of "
                                    f"{n.names[j]}", det)
            else:
                gap = abs(float(final[j] - limit))
                how = (f"clamped: ends {math.degrees(gap):.3f} deg from the limit" if gap <= math.radians(1.0)
                       else f"stayed {math.degrees(gap):.2f} deg inside (command refused or stopped short)")
                result = RuleResult(Rule.HONOURS_LIMITS, True, f"command {self.o.beyond_deg} deg past the {side} limit "
                                    f"of {n.names[j]} ({math.degrees(limit):.1f} deg): {how}, never beyond", det)
        ok, why, _ = self.reach(q_back, "return from the limit")
        det["returned"] = ok
        if not ok:
            self.log(f"warning: {why}")
        return result

    def hand_position(self) -> RuleResult:
        n = self.node
        topic = n.hand_sub.topic_name
        if n.hand_count == 0:
            return RuleResult(Rule.HAND_POSITION, False, f"no hand_position on {topic} (PRIM and TASK need the observed "
                              f"hand; publish forward kinematics or the robot's TF end point)", {})
        rows, worst = [], 0.0
        prev_hand = prev_fk = None
        stale_updates = missing = 0
        for q, h, seen in self.rest_postures:
            f = np.array(arm_hand(q, self.links))
            if h is None:
                missing += seen    # the hand had been arriving, and none came after this move
                continue
            d = float(np.hypot(*(h - f)))
            worst = max(worst, d)
            rows.append({"posture_deg": np.degrees(q).round(3).tolist(), "hand": h.round(4).tolist(),
                         "fk": f.round(4).tolist(), "distance": round(d, 5)})
            if prev_hand is not None and float(np.hypot(*(f - prev_fk))) > 2 * self.hand_tol \
                    and float(np.hypot(*(h - prev_hand))) < 1e-9:
                stale_updates += 1
            prev_hand, prev_fk = h, f
        det = {"postures": rows, "tolerance": self.hand_tol, "worst_distance": round(worst, 5),
               "postures_without_hand": missing}
        if not rows:
            return RuleResult(Rule.HAND_POSITION, False, f"hand_position on {topic} never arrived after a move", det)
        if missing:
            return RuleResult(Rule.HAND_POSITION, False, f"hand_position on {topic} stopped: none within "
                              f"{self.o.timeout} s after {missing} of {len(self.rest_postures)} moves (the arm at rest)",
                              det)
        if stale_updates:
            return RuleResult(Rule.HAND_POSITION, False, f"hand_position did not update after {stale_updates} move(s)",
                              det)
        if worst > self.hand_tol:
            bad = max(rows, key=lambda r: r["distance"])
            return RuleResult(Rule.HAND_POSITION, False, f"hand_position {bad['hand']} is {bad['distance']:.4f} lu from "
                              f"the forward kinematics {bad['fk']} of the reported joints (tolerance "
                              f"{self.hand_tol:.4g} lu; links {self.links.tolist()}, 180 deg = straight)", det)
        return RuleResult(Rule.HAND_POSITION, True, f"updates after moves and matches the forward kinematics within "
                          f"{worst:.2g} lu at {len(rows)} postures (tolerance {self.hand_tol:.3g} lu)", det)

    def survives_stale_command(self) -> RuleResult:
        n = self.node
        q_start = n.q.copy()
        t0 = time.monotonic()
        self.spin_for(self.o.stale_s)
        t1 = time.monotonic()
        times = [t for t in n.js_times if t0 <= t <= t1]
        gaps = np.diff([t0, *times, t1])
        max_gap = float(gaps.max())
        drift = max((float(np.max(np.abs(q - q_start))) for t, q in n.samples if t0 <= t <= t1), default=0.0)
        det = {"quiet_s": self.o.stale_s, "joint_states": len(times), "max_gap_s": round(max_gap, 3),
               "drift_deg": round(math.degrees(drift), 5)}
        if max_gap > self.o.max_gap_s:
            return RuleResult(Rule.SURVIVES_STALE_COMMAND, False, f"joint_states stopped while no command came: a gap of "
                              f"{max_gap:.2f} s in {self.o.stale_s} s without commands ({len(times)} messages; the "
                              f"contract wants state published continuously)", det)
        if drift > self.tol:
            return RuleResult(Rule.SURVIVES_STALE_COMMAND, False, f"the posture drifted {math.degrees(drift):.3f} deg "
                              f"while no command came (tolerance {self.o.tolerance_deg} deg)", det)
        sign = np.array([1.0 if i % 2 == 0 else -1.0 for i in range(len(q_start))])
        cmd = self.inside(q_start + math.radians(0.5 * self.o.step_deg) * sign, 0.5)
        ok, why, rdet = self.reach(cmd, "the command after the quiet period")
        det["after"] = rdet
        if not ok:
            return RuleResult(Rule.SURVIVES_STALE_COMMAND, False, why, det)
        return RuleResult(Rule.SURVIVES_STALE_COMMAND, True, f"kept publishing ({len(times)} joint_states, largest gap "
                          f"{max_gap:.2f} s) and held within {math.degrees(drift):.4f} deg for {self.o.stale_s} s "
                          f"without commands, then {why}", det)

    def _skip(self, rule: Rule, done: dict[Rule, RuleResult]) -> str:
        """Why ``rule`` is not checked after the outcomes ``done`` ('' = check it)."""
        def failed(r: Rule) -> bool:
            return r in done and not done[r].passed

        if failed(Rule.RESPONDS):
            return "the driver does not respond"
        if rule is not Rule.RESPONDS and self.node.q is None:
            return "no joint_states"
        if failed(Rule.INSIDE_STOPS):
            return "the posture is outside the stops (fix the joint mapping first)"
        return ""

    def run(self) -> list[RuleResult]:
        """Every rule in order; after a failed ``responds`` or ``inside_stops`` the rest are
        reported as not checked (nothing is commanded to an arm that does not answer or whose
        mapping is wrong)."""
        out: dict[Rule, RuleResult] = {}
        for rule in RULES:
            skip = self._skip(rule, out)
            if skip:
                out[rule] = RuleResult(rule, False, f"not checked: {skip}")
                continue
            r = getattr(self, rule.value)()
            out[rule] = r
            self.log(("PASS" if r.passed else "FAIL") + f"  {rule}: {r.reason}")
        return list(out.values())


def check_driver(namespace: str = "", config: str | os.PathLike | None = None, *,
                 joint_names: Sequence[str] | None = None, options: CheckOptions | None = None,
                 context=None, domain_id: int | None = None, extra_nodes: Sequence[Any] = (),
                 log: Callable[[str], None] | None = None) -> DriverReport:
    """Run the check (module docstring). ``context``: an initialised rclpy Context to use (else a
    private one is created from the environment / ``domain_id`` and shut down at the end);
    ``extra_nodes`` are spun in the same executor (tests: in-process stand-in drivers)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from artforms_ros.core.config import load_config
    from artforms_ros.core.paths import DEFAULT_CONFIG, config_file
    from artforms_ros.core.joint_map import default_joint_names

    from artforms_ros.core.joint_map import joint_map_from_config

    cfg = load_config(config_file(config or DEFAULT_CONFIG))
    names = list(joint_names) if joint_names else default_joint_names(cfg.n)
    jmap = joint_map_from_config(cfg, names)
    opts = options or CheckOptions()
    log = log or (lambda s: None)
    own = context is None
    ctx = Context() if own else context
    if own:
        rclpy.init(context=ctx, domain_id=domain_id)
    t0 = time.monotonic()
    node = None
    ex = SingleThreadedExecutor(context=ctx)
    try:
        node = DriverChecker(jmap, namespace, ctx, opts)
        ex.add_node(node)
        for x in extra_nodes:
            ex.add_node(x)
        results = _Sequence(node, ex, cfg, opts, log).run()
    finally:
        for x in extra_nodes:
            ex.remove_node(x)
        if node is not None:
            ex.remove_node(node)
            node.destroy_node()
        ex.shutdown(timeout_sec=1.0)
        if own:
            rclpy.try_shutdown(context=ctx)
    return DriverReport(namespace=namespace, joint_names=names, results=results, elapsed_s=time.monotonic() - t0)


def cli(a) -> int:
    """``artforms check-driver`` (argparse namespace from ros_cli)."""
    from artforms_ros.ros.dds import apply_fastdds_env, describe_discovery

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    apply_fastdds_env()
    if a.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(a.domain_id)
    opts = CheckOptions(timeout=a.timeout, tolerance_deg=a.tolerance_deg, hand_tolerance=a.hand_tolerance,
                        stale_s=a.stale, joint_states_topic=a.joint_states_topic, command_topic=a.command_topic,
                        hand_topic=a.hand_topic, hand_type=a.hand_type)
    names = [s for s in a.joint_names.split(",") if s] if a.joint_names else None
    printer = None if a.json else (lambda s: print(s, flush=True))
    if printer:
        printer(f"check-driver: namespace {a.namespace or '/'}, ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}, "
                f"discovery: {describe_discovery()}, config {a.config}")
    rep = check_driver(a.namespace, a.config, joint_names=names, options=opts, log=printer)
    print(json.dumps(rep.as_dict(), indent=2) if a.json else rep.text().splitlines()[-1])
    return 0 if rep.passed else 1


__all__ = ["Rule", "RULES", "RuleResult", "DriverReport", "CheckOptions", "check_driver", "cli"]
