"""Playback training (seed §4.8.10.1): bag -> stretches of motion -> unit hand steps -> memory.

This module reads a bag directly (no player, no rclpy) through :mod:`artforms_ros.bags`: the
own MCAP reader, or rosbags for sqlite3 bags (and MCAP on request, ``reader="rosbags"``).

Motion extraction
-----------------
:func:`extract_motion` takes the measured postures (a ``sensor_msgs/JointState`` topic) and,
if the bag has them, the observed hand positions (``geometry_msgs/Point``, ``PointStamped`` or
``PoseStamped``; x and y are used) and returns the *stretches* of recorded motion: runs of
samples with no time gap longer than ``max_gap_s`` and no joint jump larger than
``max_joint_jump`` between neighbours (a jump is a reset / teleport, not motion).

Topics: relative names match ``/name`` or ``/<ns>/name``; ``namespace`` picks one arm of a bag
that holds several (without it such a bag is refused with the candidates listed). The hand
and command topics are looked up in the namespace of the joint_states topic found.

Joints are matched by NAME, never by position: ``joint_names`` is the arm's order (base to
hand); a message may list them in any order and may carry further joints (a
joint_state_broadcaster publishes every joint of the robot; the extra ones are ignored and
noted). Messages without names, of the wrong length, missing one of the arm's joints or with
non-finite positions are skipped and counted in ``stretches.stats``; if no message has the
arm's joints, :class:`~artforms_ros.bags.JointMismatchError` names the missing and extra joints.
``joint_map`` (an object with ``to_planner(q[samples, n])``, e.g. the robot-to-planner joint
mapping of the configuration) converts the robot's angles; the default is the identity.

Idle time is skipped: samples before the first ``joint_command`` (when the bag has one)
except the last, and the inside of every run of samples in which no joint moves by more than
``idle_tolerance`` (the first and last sample of a still run are kept, so a step may span a
pause); a stretch without any motion is dropped. Times are the bag's log (receive) times.
Each joint sample is paired with the nearest hand sample within ``match_tolerance_s``; a
sample without one is dropped (and counted) when the bag has hand positions at all, else the
stretch's ``hand`` is None and :func:`cut_unit_steps` computes it from ``links`` by forward
kinematics (:func:`train_from_bag` says so in its notes).

:func:`cut_unit_steps` then walks along each stretch and cuts a step every time the hand has
moved ``step_length`` (straight-line distance) from the last cut, interpolating linearly
between the two samples that bracket the crossing so that every step has the unit length.
"""

from __future__ import annotations

import math
import os
from collections import Counter
from dataclasses import dataclass, field
from typing import Protocol, Sequence

import numpy as np

from artforms_ros.bags import (AmbiguousTopicError, BagError, BagFormatError, JointMismatchError, NoSuchTopicError, bag_info,
                   find_topic, read_messages, read_raw, topic_candidates)
from artforms_ros.ros.hand import HAND_TYPES
from artforms_ros.ros.hand import hand_xy as hand_position
from artforms_ros.core.joint_map import default_joint_names
from artforms_ros.core.metrics import CODE_OK

__all__ = ["MotionStretch", "MotionStats", "MotionStretches", "PlaybackTraining", "extract_motion", "cut_unit_steps",
           "train_from_bag", "cut_all_unit_steps", "JointMapping"]

class JointMapping(Protocol):
    """The robot -> planner joint convention playback applies (e.g. the configuration's joint
    mapping): joint ``names`` in arm order and a vectorised ``to_planner(q[samples, n])``."""

    names: tuple[str, ...]

    def to_planner(self, robot: np.ndarray) -> np.ndarray: ...


# =============================================================================================
# Motion extraction
# =============================================================================================

@dataclass
class MotionStretch:
    """A run of recorded motion: times [N] (ns, bag log time), postures [N, n] (rad, in
    ``joint_names`` order, planner convention) and hand positions [N, 2] (or None when the bag
    has none)."""

    t_ns: np.ndarray
    theta: np.ndarray
    hand: np.ndarray | None
    joint_names: tuple[str, ...]

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_ns[-1] - self.t_ns[0]) * 1e-9 if len(self) else 0.0


@dataclass
class MotionStats:
    """What extract_motion kept and what it skipped (counts of joint_states messages / samples)."""

    joint_states: int = 0           # joint_states messages read
    hand_positions: int = 0         # hand messages read
    accepted: int = 0               # samples that ended up in a stretch
    wrong_length: int = 0           # name/position lengths differ, or fewer joints than the arm's
    unknown_names: int = 0          # one of the arm's joints is missing (others in its place)
    unnamed: int = 0                # no names at all (never matched by position)
    non_finite: int = 0             # NaN/inf positions
    unmatched: int = 0              # no hand sample within the tolerance
    duplicate_time: int = 0         # same log time as the previous sample (kept the first)
    before_command: int = 0         # samples before the first joint_command (idle), dropped
    idle: int = 0                   # samples inside still runs, dropped
    idle_stretches: int = 0         # stretches without any motion, dropped
    gaps: int = 0                   # splits for a time gap
    jumps: int = 0                  # splits for a joint jump
    short_stretches: int = 0        # stretches dropped for having < min_samples samples
    topics: dict[str, str] = field(default_factory=dict)   # role -> topic used
    notes: list[str] = field(default_factory=list)

    @property
    def rejected(self) -> int:
        return self.wrong_length + self.unknown_names + self.unnamed + self.non_finite


class MotionStretches(list):
    """list[MotionStretch] with the extraction statistics in ``.stats``."""

    def __init__(self, items=(), stats: MotionStats | None = None):
        super().__init__(items)
        self.stats = stats if stats is not None else MotionStats()


def _namespace_of(topic: str) -> str:
    return topic.rsplit("/", 1)[0] if topic.count("/") > 1 else ""


def _joint_states_topic(info, name: str, namespace: str | None, path) -> str:
    try:
        found = find_topic(info.topics, name, namespace)
    except AmbiguousTopicError as exc:
        spaces = sorted({_namespace_of(t) or "/" for t in exc.candidates})
        raise AmbiguousTopicError(f"bag {path} holds several {name!r} topics {exc.candidates}: choose the arm with "
                                  f"--namespace (one of {spaces}) or give the full topic name", exc.candidates) from None
    if found is None:
        others = topic_candidates(info.topics, name.rsplit("/", 1)[-1])
        js = sorted(t for t, ti in info.topics.items() if ti.msgtype.endswith("/JointState"))
        hint = (f"; {name.rsplit('/', 1)[-1]!r} exists as {others} (check --namespace)" if others else
                f"; its JointState topics are {js}: name one with --joint-states-topic" if js else
                "; it holds no sensor_msgs/msg/JointState topic at all, so nothing of an arm's motion was "
                "recorded in it")
        where = f" in namespace {namespace!r}" if namespace else ""
        raise NoSuchTopicError(f"bag {path} has no {name!r} topic{where}; it has {sorted(info.topics)}{hint}")
    msgtype = info.topics[found].msgtype
    if not msgtype.endswith("/JointState"):
        raise BagFormatError(f"topic {found} is {msgtype}, not sensor_msgs/msg/JointState")
    return found


def _companion(info, name: str | None, ns: str) -> str | None:
    """A topic next to the joint_states one: in its namespace (or global), else None."""
    if not name:
        return None
    if ns and not name.startswith("/"):
        full = f"{ns}/{name}"
        if full in info.topics:
            return full
    try:
        return find_topic(info.topics, name)
    except AmbiguousTopicError:
        return None


@dataclass
class _BagTopics:
    """The topics of one arm in a bag: its joint states, and the hand and command next to them
    (None: absent or empty)."""

    joint_states: str
    hand: str | None
    command: str | None


def _arm_topics(path: str | os.PathLike, info, joint_states_topic: str, hand_topic: str | None,
                command_topic: str | None, namespace: str | None, stats: MotionStats) -> _BagTopics:
    """Stage 1: which topics of the bag are the arm's (notes in ``stats`` for a hand left out)."""
    if not info.topics:
        raise NoSuchTopicError(f"bag {path} declares no topics at all ({info.message_count} messages): nothing "
                               "was recorded")
    js_topic = _joint_states_topic(info, joint_states_topic, namespace, path)
    ns = _namespace_of(js_topic)
    stats.topics["joint_states"] = js_topic
    h_topic = _companion(info, hand_topic, ns)
    if hand_topic and h_topic is None:
        stats.notes.append(f"no {hand_topic!r} topic next to {js_topic}: the hand is computed from the joint "
                           "states (forward kinematics of the configured arm)")
    elif h_topic is not None and info.topics[h_topic].count == 0:
        stats.notes.append(f"{h_topic} holds no messages: the hand is computed from the joint states (forward "
                           "kinematics of the configured arm)")
        h_topic = None
    if h_topic is not None:
        if info.topics[h_topic].msgtype not in HAND_TYPES.values():
            raise BagFormatError(f"hand topic {h_topic} is {info.topics[h_topic].msgtype}; accepted: "
                                 f"{sorted(HAND_TYPES.values())}")
        stats.topics["hand"] = h_topic
    cmd_topic = _companion(info, command_topic, ns)
    if cmd_topic is not None and info.topics[cmd_topic].count == 0:
        cmd_topic = None
    return _BagTopics(js_topic, h_topic, cmd_topic)


@dataclass
class _Samples:
    """What stage 2 read: joint samples in the arm's order (receive time, posture) and hands."""

    names: tuple[str, ...] | None
    js_t: list[int] = field(default_factory=list)
    js_q: list[np.ndarray] = field(default_factory=list)
    h_t: list[int] = field(default_factory=list)
    h_xy: list[tuple[float, float]] = field(default_factory=list)
    foreign: Counter = field(default_factory=Counter)


def _read_samples(path: str | os.PathLike, topics: _BagTopics, names: tuple[str, ...] | None, reader: str,
                  stats: MotionStats) -> _Samples:
    """Stage 2: one pass over the joint states and hands; joints matched by name (never by
    position), every message that does not fit counted in ``stats``."""
    out = _Samples(names)
    order_cache: dict[tuple[str, ...], np.ndarray | None] = {}
    extras: set[str] = set()
    wanted = [topics.joint_states] + ([topics.hand] if topics.hand else [])
    for topic, t, msg in read_messages(path, wanted, reader=reader):
        if topic == topics.hand:
            stats.hand_positions += 1
            x, y = hand_position(msg)
            if math.isfinite(x) and math.isfinite(y):
                out.h_t.append(t)
                out.h_xy.append((x, y))
            continue
        stats.joint_states += 1
        pos = np.asarray(msg.position, dtype=np.float64)
        msg_names = tuple(msg.name)
        if not msg_names:
            stats.unnamed += 1
            continue
        if len(msg_names) != pos.shape[0] or len(set(msg_names)) != len(msg_names):
            stats.wrong_length += 1
            continue
        if out.names is None:
            out.names = msg_names
            stats.notes.append(f"joint order taken from the first message: {list(out.names)}")
        idx = order_cache.get(msg_names, False)
        if idx is False:
            where = {n: i for i, n in enumerate(msg_names)}
            if all(n in where for n in out.names):
                idx = np.array([where[n] for n in out.names])
                extras.update(set(msg_names) - set(out.names))
            else:
                idx = None
            if len(order_cache) < 256:
                order_cache[msg_names] = idx
        if idx is None:
            if len(msg_names) < len(out.names):
                stats.wrong_length += 1   # too few joints for the arm
            else:
                stats.unknown_names += 1
            out.foreign[msg_names] += 1
            continue
        pos = pos[idx]
        if not np.all(np.isfinite(pos)):
            stats.non_finite += 1
            continue
        out.js_t.append(t)
        out.js_q.append(pos)
    if extras:
        stats.notes.append(f"{topics.joint_states} also carries joints {sorted(extras)}, not the arm's: ignored")
    return out


def _no_joint_samples(js_topic: str, samples: _Samples, stats: MotionStats) -> None:
    """Why no joint sample fits the arm, as the error that says what to pass (or nothing)."""
    names = samples.names or ()
    if samples.foreign:
        seen = samples.foreign.most_common(1)[0][0]
        missing = [n for n in names if n not in seen]
        extra = [n for n in seen if n not in names]
        raise JointMismatchError(
            f"the bag's {js_topic} names {len(seen)} joints {list(seen)}; the arm has {len(names)} "
            f"{list(names)}: missing {missing}, extra {extra}. Joints are matched by name: pass the bag's names "
            "in arm order (base to hand) with --joint-names")
    if stats.unnamed:
        raise JointMismatchError(f"the bag's {js_topic} messages carry no joint names ({stats.unnamed} of them); "
                                 "joints are matched by name, never by position")


def _time_ordered(samples: _Samples, joint_map: JointMapping | None, stats: MotionStats) -> tuple[np.ndarray, np.ndarray]:
    """Stage 3: the joint samples in the planner's convention, in time order, one per stamp."""
    t = np.asarray(samples.js_t, dtype=np.int64)
    q = np.vstack(samples.js_q)
    if joint_map is not None:
        q = np.asarray(joint_map.to_planner(q), dtype=np.float64).reshape(q.shape)
    order = np.argsort(t, kind="stable")
    t, q = t[order], q[order]
    keep = np.ones(t.shape[0], dtype=bool)
    keep[1:] = t[1:] != t[:-1]
    stats.duplicate_time = int((~keep).sum())
    return t[keep], q[keep]


def _from_first_command(path: str | os.PathLike, cmd_topic: str | None, t: np.ndarray, q: np.ndarray, reader: str,
                        stats: MotionStats) -> tuple[np.ndarray, np.ndarray]:
    """Stage 4: drop what came before the first command, keeping the posture it started from."""
    if cmd_topic is None:
        return t, q
    first_cmd = min(m.timestamp_ns for m in read_raw(path, [cmd_topic], reader=reader))
    stats.topics["command"] = cmd_topic
    before = int(np.searchsorted(t, first_cmd, side="left"))
    drop = max(0, before - 1)   # keep the last posture before the first command: motion starts there
    stats.before_command = drop
    return t[drop:], q[drop:]


def _paired_with_hands(samples: _Samples, t: np.ndarray, q: np.ndarray, match_tolerance_s: float,
                       stats: MotionStats) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Stage 5: each joint sample with the hand nearest in time (within ``match_tolerance_s``);
    the unmatched ones dropped and counted. None when the hand topic held no finite sample."""
    ht = np.asarray(samples.h_t, dtype=np.int64)
    hxy = np.asarray(samples.h_xy, dtype=np.float64).reshape(-1, 2)
    o = np.argsort(ht, kind="stable")
    ht, hxy = ht[o], hxy[o]
    if ht.shape[0] == 0:
        stats.unmatched = int(t.shape[0])
        return None
    j = np.searchsorted(ht, t)
    lo = np.clip(j - 1, 0, ht.shape[0] - 1)
    hi = np.clip(j, 0, ht.shape[0] - 1)
    pick = np.where(np.abs(ht[hi] - t) < np.abs(t - ht[lo]), hi, lo)
    ok = np.abs(ht[pick] - t) <= int(round(match_tolerance_s * 1e9))
    stats.unmatched = int((~ok).sum())
    return t[ok], q[ok], hxy[pick[ok]]


def _stretches(t: np.ndarray, q: np.ndarray, hand: np.ndarray | None, names: tuple[str, ...], max_gap_s: float,
               max_joint_jump: float | None, idle_tolerance: float, min_samples: int,
               stats: MotionStats) -> MotionStretches:
    """Stage 6: split at pauses and jumps, drop the still runs and the too-short pieces."""
    out = MotionStretches([], stats)
    if t.shape[0] == 0:
        return out
    split = np.zeros(t.shape[0], dtype=bool)
    gap = np.diff(t) > int(round(max_gap_s * 1e9))
    split[1:] |= gap
    stats.gaps = int(gap.sum())
    if max_joint_jump is not None:
        jump = np.any(np.abs(np.diff(q, axis=0)) > max_joint_jump, axis=1) & ~gap
        split[1:] |= jump
        stats.jumps = int(jump.sum())
    bounds = np.flatnonzero(split).tolist() + [t.shape[0]]
    start = 0
    for end in bounds:
        piece = _drop_idle(t[start:end], q[start:end], None if hand is None else hand[start:end], idle_tolerance,
                           stats)
        if piece is None:
            pass
        elif len(piece[0]) >= max(1, min_samples):
            out.append(MotionStretch(piece[0], piece[1], piece[2], tuple(names)))
            stats.accepted += len(piece[0])
        else:
            stats.short_stretches += 1
        start = end
    return out


def extract_motion(path: str | os.PathLike, joint_states_topic: str = "joint_states",
                   hand_topic: str | None = "hand_position", joint_names: Sequence[str] | None = None, *,
                   namespace: str | None = None, command_topic: str | None = "joint_command",
                   joint_map: JointMapping | None = None, match_tolerance_s: float = 0.05, max_gap_s: float = 0.5,
                   max_joint_jump: float | None = 0.5, idle_tolerance: float = 1e-6, min_samples: int = 2,
                   reader: str = "auto") -> MotionStretches:
    """Stretches of recorded motion from a bag (directory or .mcap; MCAP or sqlite3), in time order.

    ``joint_names``: the arm's joints in order (None: the names of the first named message, in
    its order -- only right when that order is the arm's; :func:`train_from_bag` always passes
    names). ``hand_topic`` None or absent -> ``hand`` is None in every stretch.
    ``match_tolerance_s``: largest |t_joint - t_hand| for pairing. ``max_gap_s``: a longer
    pause between accepted samples starts a new stretch; ``max_joint_jump`` (rad, None = off):
    a larger change of any joint between neighbours starts a new stretch. ``idle_tolerance``
    (rad): a joint change at most this large is no motion. See the module docstring for
    topics, names, ``joint_map`` and idle time. Raises a BagError subclass when the bag cannot
    be read, has no such topic, is ambiguous, or no message has the arm's joints.

    Six stages: the arm's topics, one pass reading its samples, time order, from the first
    command, pairing with the hand, stretches.
    """
    names: tuple[str, ...] | None = tuple(str(n) for n in joint_names) if joint_names is not None else None
    stats = MotionStats()
    topics = _arm_topics(path, bag_info(path, reader=reader), joint_states_topic, hand_topic, command_topic,
                         namespace, stats)
    if names is not None and (len(set(names)) != len(names) or not names):
        raise BagError(f"joint_names must be distinct and not empty: {list(names)}")
    samples = _read_samples(path, topics, names, reader, stats)
    if not samples.js_t:
        _no_joint_samples(topics.joint_states, samples, stats)
        return MotionStretches([], stats)
    t, q = _time_ordered(samples, joint_map, stats)
    t, q = _from_first_command(path, topics.command, t, q, reader, stats)
    hand = None
    if topics.hand is not None:
        paired = _paired_with_hands(samples, t, q, match_tolerance_s, stats)
        if paired is None:
            return MotionStretches([], stats)
        t, q, hand = paired
    return _stretches(t, q, hand, samples.names, max_gap_s, max_joint_jump, idle_tolerance, min_samples, stats)


def _drop_idle(t: np.ndarray, q: np.ndarray, hand: np.ndarray | None, tol: float, stats: MotionStats):
    """The samples of one stretch without the inside of its still runs; None if nothing moves."""
    if t.shape[0] == 0:
        return None
    moved = np.any(np.abs(np.diff(q, axis=0)) > tol, axis=1)   # between i and i+1
    if t.shape[0] > 1 and not moved.any():
        stats.idle_stretches += 1
        stats.idle += int(t.shape[0])
        return None
    keep = np.ones(t.shape[0], dtype=bool)
    keep[1:-1] = moved[:-1] | moved[1:]   # an inner sample stays if it moved from or to a neighbour
    stats.idle += int((~keep).sum())
    return t[keep].copy(), q[keep].copy(), None if hand is None else hand[keep].copy()


def cut_unit_steps(stretch: MotionStretch, step_length: float = 1.0, links: Sequence[float] | None = None,
                   interpolate: bool = True):
    """Cut a stretch into consecutive hand steps of length ``step_length`` (linear units).

    Returns ``(theta_before[N, n], hand_before[N, 2], theta_after[N, n], hand_after[N, 2])``,
    step k going from cut k to cut k+1 (so ``theta_after[k] == theta_before[k + 1]``); the first
    cut is the first sample. The motion between samples is taken as linear in both joint and hand
    space: a step ends where the hand's straight-line distance from the last cut first reaches
    ``step_length`` on the segment between two samples, and posture and hand there are
    interpolated with the same fraction. With samples much closer together than
    ``step_length`` the interpolated hand differs from fk(interpolated posture) only to second
    order in the sample spacing. A motion that goes out and comes back within ``step_length``
    gives no step. ``interpolate=False`` cuts at the first recorded sample at or beyond the
    distance instead (steps then lie in [step_length, step_length + spacing)).
    ``links`` is needed (hand from :func:`artforms_ros.core.arm.hand_position`) when ``stretch.hand`` is None.
    """
    if not (step_length > 0 and math.isfinite(step_length)):
        raise ValueError(f"step_length must be finite and > 0, got {step_length}")
    theta = np.asarray(stretch.theta, dtype=np.float64)
    n = theta.shape[1] if theta.ndim == 2 else 0
    hand = stretch.hand
    if hand is None:
        if links is None:
            raise BagError("this stretch has no recorded hand positions: pass links= to compute them by fk")
        from artforms_ros.core.arm import hand_position as arm_hand
        lk = np.asarray(links, dtype=np.float64)
        if lk.shape[0] != n:
            raise BagError(f"links has {lk.shape[0]} entries but the stretch has {n} joints")
        hand = np.array([arm_hand(th, lk) for th in theta]).reshape(-1, 2)
    hand = np.asarray(hand, dtype=np.float64)
    cuts_th = [theta[0]] if theta.shape[0] else []
    cuts_h = [hand[0]] if theta.shape[0] else []
    L2 = step_length * step_length
    for i in range(1, theta.shape[0]):
        hs, ths = hand[i - 1], theta[i - 1]
        he, the = hand[i], theta[i]
        while True:
            hc = cuts_h[-1]
            if not interpolate:
                if np.dot(he - hc, he - hc) >= L2:
                    cuts_th.append(the)
                    cuts_h.append(he)
                break
            a = hs - hc
            b = he - hs
            bb = float(np.dot(b, b))
            if bb == 0.0:
                break
            ab = float(np.dot(a, b))
            c = float(np.dot(a, a)) - L2  # < 0 (inside the circle) except for round-off
            disc = ab * ab - bb * c
            if disc < 0.0:
                break
            s = (-ab + math.sqrt(disc)) / bb
            if s > 1.0:
                break
            s = max(s, 0.0)
            th_cut = ths + s * (the - ths)
            h_cut = hs + s * b
            cuts_th.append(th_cut)
            cuts_h.append(h_cut)
            hs, ths = h_cut, th_cut
    if len(cuts_th) < 2:
        empty_t = np.zeros((0, n))
        empty_h = np.zeros((0, 2))
        return empty_t, empty_h, empty_t.copy(), empty_h.copy()
    ct = np.vstack(cuts_th)
    ch = np.vstack(cuts_h)
    return ct[:-1].copy(), ch[:-1].copy(), ct[1:].copy(), ch[1:].copy()


def cut_all_unit_steps(stretches: Sequence[MotionStretch], step_length: float = 1.0,
                       links: Sequence[float] | None = None, interpolate: bool = True):
    """cut_unit_steps over several stretches, concatenated (steps never span two stretches)."""
    parts = [cut_unit_steps(s, step_length, links, interpolate) for s in stretches]
    n = stretches[0].theta.shape[1] if stretches else 0
    if not parts:
        return np.zeros((0, n)), np.zeros((0, 2)), np.zeros((0, n)), np.zeros((0, 2))
    return tuple(np.concatenate([p[k] for p in parts], axis=0) for k in range(4))


# =============================================================================================
# Playback training
# =============================================================================================

# Training: exemplars -> memory (seed §4.8.10.1, Table 4.1). Each unit hand step cut from the
# recorded motion is one exemplar: ArtformsPlanner.train_exemplar learns the observed joint change
# at the observed context (direct inverse, teacher mode 0) and then the postural step (eq. 4.7)
# at the same context, exactly what the online planner learns after an executed step. The arm
# (links, joint count, joint names) comes from the configuration; the bag needs only joint_states
# (and, if it has them, hand positions; without them the hand comes from the configuration's
# kinematics, and the notes say so).


@dataclass
class PlaybackTraining:
    """What :func:`train_from_bag` did."""

    memory_vectors_before: int
    memory_vectors_after: int
    steps_cut: int                   # unit hand steps cut from the motion
    steps_trained: int               # of those, trained (CODE_OK)
    codes: dict[int, int]            # train_step codes (metrics.CODE_*): OK, NO_JOINT_MOTION, NO_HAND_MOTION
    stretches: int
    stats: MotionStats
    out: str | None = None
    warnings: list[str] = field(default_factory=list)
    planner: object | None = None    # the ArtformsPlanner holding the trained memory
    notes: list[str] = field(default_factory=list)   # what the user should know (hand from fk, ...)
    hand_from_fk: bool = False

    def as_dict(self) -> dict:
        return {"memory_vectors_before": self.memory_vectors_before, "memory_vectors_after": self.memory_vectors_after,
                "steps_cut": self.steps_cut, "steps_trained": self.steps_trained,
                "codes": {str(k): v for k, v in self.codes.items()}, "stretches": self.stretches,
                "joint_states_read": self.stats.joint_states, "hand_positions_read": self.stats.hand_positions,
                "samples_used": self.stats.accepted, "messages_rejected": self.stats.rejected,
                "unmatched_samples": self.stats.unmatched, "idle_samples_skipped": self.stats.idle
                + self.stats.before_command, "topics": dict(self.stats.topics), "hand_from_fk": self.hand_from_fk,
                "out": self.out, "warnings": list(self.warnings), "notes": list(self.notes)}


def train_from_bag(bag: str | os.PathLike, cfg, *, memory=None, out: str | os.PathLike | None = None,
                   joint_names: Sequence[str] | None = None, joint_states_topic: str = "joint_states",
                   hand_topic: str | None = "hand_position", namespace: str | None = None,
                   joint_map: JointMapping | None = None,
                   overwrite: bool = False, **extract_kwargs) -> PlaybackTraining:
    """Train an LTM from the motion recorded in ``bag`` (a rosbag2 directory or .mcap file).

    ``cfg``: the Config whose arm and CMAC the memory is for. ``memory``: a CMAC, a memory file
    path (refused with MemoryFileError if it does not match ``cfg``) or None for an empty memory.
    ``joint_names``: the bag's names of the arm's joints, base to hand (default: those of
    ``joint_map``, else ``joint_1 .. joint_n``); matched by name, never by position.
    ``joint_map``: robot -> planner joint convention (``to_planner``); default the
    configuration's (``joint_directions``, ``joint_offsets_deg``; the identity when unset).
    ``out``: save the trained memory there atomically (CMAC.save); an existing file is refused
    (MemoryFileError) unless ``overwrite``. A truncated bag gives every complete message; its
    warning is re-issued and listed in ``warnings``. Raises a BagError subclass when the bag
    cannot be read or its joints do not match the configuration."""
    import warnings as _warnings

    from artforms_ros.core.cmac import CMAC
    from artforms_ros.core.errors import MemoryFileError
    from artforms_ros.core.planner import ArtformsPlanner, ltm_config

    if out is not None and os.path.exists(out) and not overwrite:
        raise MemoryFileError(f"{out} exists already; pass --force to replace it (or --memory {out} to continue "
                              "training it into a new file)")
    if joint_names is None:
        joint_names = list(getattr(joint_map, "names", None) or default_joint_names(cfg.n))
    if len(joint_names) != cfg.n:
        raise JointMismatchError(f"{len(joint_names)} joint names {list(joint_names)} given, the configuration's "
                                 f"arm has {cfg.n} joints")
    if joint_map is None:
        from artforms_ros.core.joint_map import joint_map_from_config

        joint_map = joint_map_from_config(cfg, joint_names)
    ltm = None
    if memory is not None:
        ltm = memory if isinstance(memory, CMAC) else CMAC.load(memory, expect=ltm_config(cfg))
    planner = ArtformsPlanner(cfg, ltm=ltm)
    before = planner.ltm.memory_vectors()
    with _warnings.catch_warnings(record=True) as caught:
        _warnings.simplefilter("always")
        stretches = extract_motion(bag, joint_states_topic, hand_topic, joint_names, namespace=namespace,
                                   joint_map=joint_map, **extract_kwargs)
    texts = [str(w.message) for w in caught]
    for w in caught:
        _warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    notes = list(stretches.stats.notes)
    hand_from_fk = bool(stretches) and stretches[0].hand is None
    if hand_from_fk:
        notes.append(f"the hand positions come from forward kinematics of the configuration's links "
                     f"{list(cfg['linkages'])} (the bag has no hand topic): the memory learns this model's hand, "
                     "not a measured one")
    codes: dict[int, int] = {}
    cut = 0
    if stretches:
        th0, h0, th1, h1 = cut_all_unit_steps(stretches, float(cfg["step_length"]), links=cfg["linkages"])
        cut = int(th0.shape[0])
        for k in range(cut):
            c = planner.train_exemplar(th0[k], h0[k], th1[k], h1[k])
            codes[c] = codes.get(c, 0) + 1
    if out is not None:
        planner.ltm.save(out, metadata={"source": "artforms playback", "bag": str(bag), "steps": cut,
                                        "trained": codes.get(CODE_OK, 0)})
    return PlaybackTraining(memory_vectors_before=before, memory_vectors_after=planner.ltm.memory_vectors(),
                            steps_cut=cut, steps_trained=codes.get(CODE_OK, 0), codes=codes, stretches=len(stretches),
                            stats=stretches.stats, out=None if out is None else str(out), warnings=texts,
                            planner=planner, notes=notes, hand_from_fk=hand_from_fk)
