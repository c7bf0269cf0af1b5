"""The joint mapping at the robot boundary: the robot's joint angles <-> the planner's convention.

The planner (and everything inside the hierarchy: the CMAC, the joint stops, the home posture)
uses the seed's convention: the base angle is measured from +x and each further joint turns the
chain by (theta - 180 deg), so **180 deg is straight**. A robot usually does not: a URDF joint
is zero where the links are aligned (straight) and counter-clockwise positive. Per joint ``i``

    planner_i = offset_i + direction_i * robot_i          (radians; direction_i is +1 or -1)
    robot_i   = direction_i * (planner_i - offset_i)
    planner velocity / effort = direction_i * robot velocity / effort

with the configuration parameters ``joint_directions`` (+1 / -1 per joint) and
``joint_offsets_deg``. The worked example, a URDF arm whose zero is straight and whose joints
turn counter-clockwise: ``joint_offsets_deg: [0, 180, 180, ...]``, ``joint_directions: [1, 1, 1,
...]`` (the base's zero is +x in both conventions; a base whose zero points along +y has offset
90). A joint that turns clockwise for positive angles has direction -1.

Everything on the wire is in the robot's convention (``joint_command``, ``joint_states``, bags):
so a URDF-based tool (robot_state_publisher, RViz) shows the right arm and a driver that takes
JointState commands needs no adapter. Every node that meets the wire maps exactly once, at its
boundary: PRIM (joint_states in, joint_command out), servo_sim (it plays the robot), the
``joint_command_bridge`` (clamps to the configured stops), ``hand_fk``, ``artforms check-driver``
and playback of a bag. The identity mapping (the defaults) is servo_sim's own convention.

Joints are matched by name, never by position: :meth:`JointMap.index` gives the permutation
from a message's name list to the arm's order, or a :class:`~artforms_ros.core.errors.JointStateError`
that names the missing and the extra joints. Everything is vectorised: an array of shape
``(n,)`` or ``(samples, n)`` is mapped in one call. ROS-free (numpy only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from artforms_ros.core.errors import ConfigError, JointStateError

__all__ = ["JointMap", "default_joint_names", "joint_map_from_config", "limit_command", "degrees_text"]


@dataclass(frozen=True)
class JointMap:
    """Per-joint name, direction (+1/-1) and offset (rad), in the arm's order (base to hand)."""

    names: tuple[str, ...]
    direction: np.ndarray = field(repr=False)
    offset: np.ndarray = field(repr=False)
    _orders: dict = field(default_factory=dict, repr=False, compare=False)

    def __init__(self, names: Sequence[str], direction: Sequence[float] | None = None,
                 offset_rad: Sequence[float] | None = None):
        names_t = tuple(str(s) for s in names)
        n = len(names_t)
        if n == 0 or len(set(names_t)) != n or not all(names_t):
            raise ConfigError(f"joint names must be distinct and non-empty, got {list(names_t)}")
        d = np.ones(n) if direction is None else np.asarray(direction, dtype=np.float64).reshape(-1)
        o = np.zeros(n) if offset_rad is None else np.asarray(offset_rad, dtype=np.float64).reshape(-1)
        if d.shape[0] != n or o.shape[0] != n:
            raise ConfigError(f"joint mapping: {n} joints {list(names_t)} but {d.shape[0]} directions and "
                              f"{o.shape[0]} offsets")
        if not np.all((d == 1.0) | (d == -1.0)):
            raise ConfigError(f"joint_directions must be +1 or -1 per joint, got {d.tolist()}")
        if not np.all(np.isfinite(o)):
            raise ConfigError(f"joint_offsets_deg must be finite, got {np.degrees(o).tolist()}")
        d.setflags(write=False)
        o.setflags(write=False)
        object.__setattr__(self, "names", names_t)
        object.__setattr__(self, "direction", d)
        object.__setattr__(self, "offset", o)
        object.__setattr__(self, "_orders", {names_t: np.arange(n)})

    # -- properties ------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.names)

    @property
    def identity(self) -> bool:
        return bool(np.all(self.direction == 1.0) and np.all(self.offset == 0.0))

    def describe(self) -> str:
        if self.identity:
            return "identity (the robot uses the planner's convention, 180 deg = straight)"
        parts = [f"{nm}: {'-' if d < 0 else '+'}robot{' + ' if o >= 0 else ' - '}{abs(math.degrees(o)):g} deg"
                 for nm, d, o in zip(self.names, self.direction, self.offset)]
        return "planner = " + ", ".join(parts)

    # -- names -------------------------------------------------------------------------------
    def index(self, names: Sequence[str]) -> np.ndarray:
        """Indices into a message whose joints are ``names`` (any order) that give the arm's
        order: ``values[index(names)]``. Raises JointStateError naming the missing and extra
        joints (or the duplicated ones); an empty list is refused (no matching by position)."""
        key = tuple(names)
        try:
            return self._orders[key]
        except KeyError:
            pass
        if not key:
            raise JointStateError(f"the message has no joint names; joints are matched by name, expected "
                                  f"{list(self.names)}")
        dup = sorted({s for s in key if key.count(s) > 1})
        missing = [s for s in self.names if s not in key]
        extra = [s for s in key if s not in self.names]
        if dup or missing or extra:
            what = [f"missing {missing}" if missing else "", f"extra {extra}" if extra else "",
                    f"duplicated {dup}" if dup else ""]
            raise JointStateError(f"joint names {list(key)} do not match the arm's {list(self.names)}: "
                                  + ", ".join(w for w in what if w))
        pos = {s: i for i, s in enumerate(key)}
        order = np.array([pos[s] for s in self.names], dtype=np.intp)
        order.setflags(write=False)
        if len(self._orders) < 64:
            self._orders[key] = order
        return order

    def reorder(self, names: Sequence[str], values: Any) -> np.ndarray:
        """``values`` (last axis in the order of ``names``) in the arm's order, as float64."""
        v = np.asarray(values, dtype=np.float64)
        order = self.index(names)
        if v.shape[-1] != len(names):
            raise JointStateError(f"{len(names)} joint names but {v.shape[-1]} values")
        return v[..., order]

    def robot_order(self, robot_names: Sequence[str]) -> np.ndarray:
        """Indices into arm-order values that give the order ``robot_names`` (e.g. a
        controller's ``joints`` list for a Float64MultiArray): ``q[robot_order(names)]``."""
        order = self.index(robot_names)
        inv = np.empty_like(order)
        inv[order] = np.arange(order.shape[0])
        return inv

    # -- angles --------------------------------------------------------------------------------
    def _check(self, q: np.ndarray, what: str) -> np.ndarray:
        if q.shape[-1] != self.n:
            raise JointStateError(f"{what} has {q.shape[-1]} joints, the arm has {self.n} {list(self.names)}")
        return q

    def to_planner(self, robot: Any) -> np.ndarray:
        """Robot joint angles (rad, arm order; shape (n,) or (samples, n)) -> planner angles."""
        q = self._check(np.asarray(robot, dtype=np.float64), "robot posture")
        return self.offset + self.direction * q

    def to_robot(self, planner: Any) -> np.ndarray:
        """Planner joint angles (rad, arm order) -> the robot's angles."""
        q = self._check(np.asarray(planner, dtype=np.float64), "planner posture")
        return self.direction * (q - self.offset)

    def rate_to_planner(self, robot_rate: Any) -> np.ndarray:
        """Velocities / efforts (arm order): only the direction applies."""
        return self.direction * self._check(np.asarray(robot_rate, dtype=np.float64), "joint rates")

    rate_to_robot = rate_to_planner   # the direction is its own inverse

    def limits_to_robot(self, lo: Any, hi: Any) -> tuple[np.ndarray, np.ndarray]:
        """Planner-convention joint stops -> the robot's (lower, upper) stops (a direction of -1
        swaps them)."""
        a, b = self.to_robot(lo), self.to_robot(hi)
        return np.minimum(a, b), np.maximum(a, b)

    # -- messages ------------------------------------------------------------------------------
    def from_messages(self, messages: Sequence[Any], field: str = "position") -> np.ndarray:
        """Planner angles (samples, n) of JointState-like messages (``.name`` and ``field``; rclpy
        or rosbags objects), each matched by name (the order may differ between messages); a
        mismatch raises JointStateError naming the message's index and the missing/extra joints."""
        out = np.empty((len(messages), self.n))
        for k, m in enumerate(messages):
            try:
                out[k] = self.reorder(tuple(m.name), getattr(m, field))
            except JointStateError as e:
                raise JointStateError(f"message {k}: {e}") from None
        return self.to_planner(out) if field == "position" else self.rate_to_planner(out)

    def to_message(self, planner: Any) -> tuple[list[str], list[float]]:
        """Planner angles (arm order) -> (names, robot positions) for a JointState."""
        return list(self.names), self.to_robot(planner).tolist()


def default_joint_names(n: int) -> list[str]:
    """``joint_1 .. joint_n``: the joint names of a node given none (parameter ``joint_names``)."""
    return [f"joint_{i + 1}" for i in range(n)]


def joint_map_from_config(cfg: Mapping[str, Any], names: Sequence[str] | None = None) -> JointMap:
    """The mapping of a validated configuration (``joint_directions``, ``joint_offsets_deg``)
    for the joint ``names`` (default ``joint_1 .. joint_n``)."""
    n = int(cfg["num_joints"])
    names = list(names) if names else default_joint_names(n)
    if len(names) != n:
        raise ConfigError(f"joint names {names} do not fit the configuration's {n} joints")
    return JointMap(names, cfg.get("joint_directions") or None,
                    np.radians(cfg["joint_offsets_deg"]) if cfg.get("joint_offsets_deg") else None)


def limit_command(q: Any, lo: Any, hi: Any, margin: float) -> tuple[np.ndarray, str]:
    """A joint command (planner convention, arm order) against the joint stops: returns
    ``(command to execute, verdict)`` with verdict ``"ok"``, ``"clamped"`` (outside the stops by
    at most ``margin`` rad: clamped onto them) or ``"refused"`` (non-finite, or beyond a stop by
    more than ``margin``, e.g. a forged 1e308: not clamped into a real move; the returned
    command is then the clamped one, for the log only)."""
    q = np.asarray(q, dtype=np.float64)
    if not np.all(np.isfinite(q)):
        return np.clip(np.nan_to_num(q), lo, hi), "refused"
    qc = np.clip(q, lo, hi)
    over = float(np.max(np.abs(q - qc))) if q.size else 0.0
    if over > margin:
        return qc, "refused"
    return qc, ("clamped" if over > 0.0 else "ok")


def degrees_text(q: Any) -> str:
    """Radians as a short degree list for a log line (a forged 1e308 shows as inf, no warning)."""
    with np.errstate(over="ignore", invalid="ignore"):
        return str(np.degrees(np.asarray(q, dtype=np.float64)).round(3).tolist())
