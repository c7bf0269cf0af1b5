"""What the nodes check in what they receive, ROS-free (the messages are read by duck typing):

* :class:`JointStateFilter` -- a ``sensor_msgs/JointState`` against the arm's joint names: wrong
  length, unknown or missing names and NaN/inf positions are rejected (counted per reason); names
  may come in any order (reordered by name, cached); a message without names is taken in arm
  order when its length fits. Given the joint stops, a posture beyond them by more than
  ``margin`` is rejected too (``out_of_range``): a measurement of the configured arm cannot be
  there.
* :func:`planner_posture` -- a JointState through the filter and the joint mapping into the
  planner's convention, or None after a throttled warning.
* :func:`finite_hand` -- a hand message (Point, PointStamped, PoseStamped) that is finite and
  within the arm's reach, or None (counted, throttled warning).
* :func:`check_obstacle` -- an ``obstacle`` Point against the arm (PRIM and SERVO hold the same).
* :class:`Throttle` -- at most one log line per key and period (a flood of bad messages must not
  flood the log).
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, MutableMapping, Sequence

import numpy as np

from artforms_ros.core.errors import JointStateError, TargetError
from artforms_ros.core.joint_map import JointMap

__all__ = ["Throttle", "JointStateFilter", "planner_posture", "finite_hand", "check_obstacle"]


class Throttle:
    """Rate-limit log lines per key: ``if throttle.ok('bad_js'): log(...)``."""

    def __init__(self, period_s: float = 2.0):
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self.suppressed: dict[str, int] = {}

    def ok(self, key: str) -> bool:
        now = time.monotonic()
        if now - self._last.get(key, -math.inf) >= self.period_s:
            self._last[key] = now
            return True
        self.suppressed[key] = self.suppressed.get(key, 0) + 1
        return False


class JointStateFilter:
    """Turn JointState messages into posture arrays in arm joint order, rejecting bad ones.

    Joints are matched by name (:meth:`artforms_ros.core.joint_map.JointMap.index`, the one
    matching rule). A message without names is taken in arm order only when ``by_position``;
    the default (None) allows that only for an arm whose joints have the default names
    ``joint_1 .. joint_n`` (servo_sim's own arm): an arm with configured names gets its
    joints by name or not at all (reason ``unnamed``). ``min_joints`` / ``max_joints`` (in the
    message's convention) with ``margin``: a posture beyond them is refused (``out_of_range``)."""

    REASONS = ("wrong_length", "unknown_names", "non_finite")

    def __init__(self, names: Sequence[str], min_joints: Sequence[float] | None = None,
                 max_joints: Sequence[float] | None = None, margin: float = 0.0, *, by_position: bool | None = None):
        from artforms_ros.core.joint_map import default_joint_names

        self._map = JointMap(names)
        self.names = self._map.names
        self.n = len(self.names)
        self.by_position = (list(self.names) == default_joint_names(self.n)) if by_position is None \
            else bool(by_position)
        self.rejected = {r: 0 for r in self.REASONS}
        if not self.by_position:
            self.rejected["unnamed"] = 0
        self._lo = self._hi = None
        if min_joints is not None and max_joints is not None:
            self._lo = np.asarray(min_joints, dtype=np.float64) - margin
            self._hi = np.asarray(max_joints, dtype=np.float64) + margin
            self.rejected["out_of_range"] = 0
        self.accepted = 0
        self.last_order: np.ndarray | None = None

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def _reject(self, reason: str, text: str) -> JointStateError:
        self.rejected[reason] += 1
        return JointStateError(text)

    def position(self, msg: Any, field: str = "position") -> np.ndarray:
        """The message's ``field`` in arm order (float64 array) or JointStateError (counted)."""
        pos = np.asarray(getattr(msg, field), dtype=np.float64)
        names = tuple(msg.name)
        if pos.ndim != 1 or pos.shape[0] != self.n or (names and len(names) != self.n):
            raise self._reject("wrong_length", f"JointState has {len(names)} names and {pos.size} positions, "
                                               f"the arm has {self.n} joints {list(self.names)}")
        order: np.ndarray | None = None
        if names:
            if names != self.names:
                try:
                    order = self._map.index(names)
                except JointStateError as e:
                    raise self._reject("unknown_names", str(e)) from None
                pos = pos[order]
        elif not self.by_position:
            raise self._reject("unnamed", f"JointState has no joint names; this arm's joints {list(self.names)} are "
                                          "matched by name (fill JointState.name)")
        self.last_order = order
        if not np.all(np.isfinite(pos)):
            raise self._reject("non_finite", f"JointState positions are not finite: {pos.tolist()}")
        if self._lo is not None and (np.any(pos < self._lo) or np.any(pos > self._hi)):
            def fmt(a: np.ndarray) -> str:
                return "[" + ", ".join(f"{v:.4g}" for v in a) + "]"

            raise self._reject("out_of_range", f"JointState positions {fmt(pos)} rad are beyond the joint stops "
                                               f"{fmt(self._lo)} .. {fmt(self._hi)} (margin included)")
        self.accepted += 1
        return pos

    def velocity(self, msg: Any) -> np.ndarray | None:
        """The velocities of the message last accepted by :meth:`position`, in arm order, or
        None when the message has none (a driver may leave them empty) or they are not finite."""
        if len(msg.velocity) != self.n:
            return None
        v = np.asarray(msg.velocity, dtype=np.float64)
        if self.last_order is not None:
            v = v[self.last_order]
        return v if np.all(np.isfinite(v)) else None

    def stats(self) -> dict[str, int]:
        return {"accepted": self.accepted, **{f"rejected_{k}": v for k, v in self.rejected.items()}}

def planner_posture(msg: Any, filt: JointStateFilter, jmap: JointMap, topic: str, *, note: str = "",
                    warn: Callable[[str], None] | None = None, throttle: Throttle | None = None) -> np.ndarray | None:
    """The joint positions of ``msg`` (a JointState in the robot's convention, read by ``filt``,
    which counts the rejected ones) in the planner's convention (``jmap``), or None after
    ``warn`` (throttled by ``throttle`` per ``topic``) named the topic and the reason."""
    try:
        return jmap.to_planner(filt.position(msg))
    except JointStateError as e:
        if warn is not None and (throttle is None or throttle.ok(f"rejected {topic}")):
            warn(f"{topic} rejected{note}: {e} [{filt.rejected_total} rejected so far]")
        return None


def finite_hand(msg: Any, reach: float, counts: MutableMapping[str, int], *,
                warn: Callable[[str], None] | None = None, throttle: Throttle | None = None) -> np.ndarray | None:
    """The (x, y) of a hand message (Point, PointStamped or PoseStamped: :func:`artforms_ros.ros.hand.hand_xy`),
    or None after counting (``counts['rejected_hand']``) and ``warn`` (throttled) one that is not
    finite or farther from the base than ``reach`` (the arm's reach plus a margin: no measurement
    of this arm is there)."""
    from artforms_ros.ros.hand import hand_xy

    x, y = hand_xy(msg)
    if math.isfinite(x) and math.isfinite(y) and math.hypot(x, y) <= reach:
        return np.array((x, y))
    counts["rejected_hand"] = counts.get("rejected_hand", 0) + 1
    if warn is not None and (throttle is None or throttle.ok("bad_hand")):
        why = "not finite" if not (math.isfinite(x) and math.isfinite(y)) else f"beyond the reach {reach:.4g}"
        warn(f"hand_position rejected: {why} ({x}, {y}) [{counts['rejected_hand']} so far]")
    return None


def check_obstacle(msg: Any, default_radius: float, reach: float, known: Sequence[tuple[float, float, float]],
                   capacity: int) -> tuple[float, float, float] | None:
    """An ``obstacle`` Point (z > 0: its radius, else ``default_radius``) checked against the arm:
    (x, y, radius), None for one already ``known`` at that place, TargetError with the reason
    for one that is not finite, has a radius outside (0, reach], lies farther than reach +
    radius from the base (it can never touch the arm), or would exceed ``capacity``. PRIM and
    SERVO use this one check, so they hold the same obstacles."""
    if not all(math.isfinite(v) for v in (msg.x, msg.y, msg.z)):
        raise TargetError(f"obstacle ({msg.x}, {msg.y}, {msg.z}) is not finite")
    radius = float(msg.z) if msg.z > 0 else float(default_radius)
    if not 0.0 < radius <= reach:
        raise TargetError(f"obstacle radius {radius:.6g} lu is not in (0, {reach:.3f}] (the arm's reach)")
    if math.hypot(msg.x, msg.y) > reach + radius:
        raise TargetError(f"obstacle at ({msg.x:.6g}, {msg.y:.6g}) is farther than reach + radius from the base; "
                          "the arm cannot touch it")
    if any(abs(o[0] - msg.x) < 1e-9 and abs(o[1] - msg.y) < 1e-9 for o in known):
        return None
    if len(known) >= capacity:
        raise TargetError(f"{capacity} obstacles are held already (the capacity)")
    return float(msg.x), float(msg.y), radius
