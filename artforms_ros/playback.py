"""Playback training (DESIGN §7, seed §4.8.10.1): bag -> stretches of motion -> unit hand steps.

This module reads a bag directly (no player, no rclpy) through :mod:`artforms_ros.bags`.

Motion extraction
-----------------
:func:`extract_motion` takes the measured postures (``joint_states``) and, if the bag has them,
the observed hand positions (``hand_position``) and returns the *stretches* of recorded motion:
runs of joint_states samples with no time gap longer than ``max_gap_s`` and no joint jump
larger than ``max_joint_jump`` between neighbours (a jump is a reset / teleport, not motion).
Times are the bag's log (receive) times, since geometry_msgs/Point carries no stamp. Each
joint_states sample is paired with the nearest hand_position sample within ``match_tolerance_s``;
a sample without one is dropped (and counted) when the bag has hand positions at all, else the
stretch's ``hand`` is None and :func:`cut_unit_steps` computes it from ``links`` by forward
kinematics. Joints are put into ``joint_names`` order by name; messages of the wrong length,
with unknown or missing names, or with non-finite positions are skipped and counted in
``stretches.stats``. Only the joints' positions are used.

:func:`cut_unit_steps` then walks along each stretch and cuts a step every time the hand has
moved ``step_length`` (straight-line distance) from the last cut, interpolating linearly
between the two samples that bracket the crossing so that every step has the unit length.

The training part (exemplars -> memory) lives below the marked section and is maintained
separately.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .bags import bag_info, find_topic, read_messages
from .errors import BagError

__all__ = ["MotionStretch", "MotionStats", "MotionStretches", "PlaybackTraining", "extract_motion", "cut_unit_steps", "train_from_bag",
           "cut_all_unit_steps"]


# =============================================================================================
# Motion extraction
# =============================================================================================

@dataclass
class MotionStretch:
    """A run of recorded motion: times [N] (ns, bag log time), postures [N, n] (rad, in
    ``joint_names`` order) and hand positions [N, 2] (or None when the bag has none)."""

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
    """What extract_motion kept and what it skipped (counts of joint_states messages)."""

    joint_states: int = 0           # joint_states messages read
    hand_positions: int = 0         # hand_position messages read
    accepted: int = 0               # samples that ended up in a stretch
    wrong_length: int = 0           # name/position length differs from the joint set
    unknown_names: int = 0          # names differ from joint_names (unknown or missing)
    non_finite: int = 0             # NaN/inf positions
    unmatched: int = 0              # no hand_position within the tolerance
    duplicate_time: int = 0         # same log time as the previous sample (kept the first)
    gaps: int = 0                   # splits for a time gap
    jumps: int = 0                  # splits for a joint jump
    short_stretches: int = 0        # stretches dropped for having < min_samples samples
    notes: list[str] = field(default_factory=list)

    @property
    def rejected(self) -> int:
        return self.wrong_length + self.unknown_names + self.non_finite


class MotionStretches(list):
    """list[MotionStretch] with the extraction statistics in ``.stats``."""

    def __init__(self, items=(), stats: MotionStats | None = None):
        super().__init__(items)
        self.stats = stats if stats is not None else MotionStats()


def extract_motion(path: str | os.PathLike, joint_states_topic: str = "joint_states",
                   hand_topic: str | None = "hand_position", joint_names: Sequence[str] | None = None, *,
                   match_tolerance_s: float = 0.05, max_gap_s: float = 0.5,
                   max_joint_jump: float | None = 0.5, min_samples: int = 2) -> MotionStretches:
    """Stretches of recorded motion from a bag (directory or .mcap), in time order.

    ``joint_names``: the joint order wanted (None: the names of the first valid message).
    Messages with no names at all are taken in position order when their length fits.
    ``hand_topic`` None or absent from the bag -> ``hand`` is None in every stretch.
    ``match_tolerance_s``: largest |t_joint - t_hand| for pairing. ``max_gap_s``: a longer
    pause between accepted samples starts a new stretch; ``max_joint_jump`` (rad, None = off):
    a larger change of any joint between neighbours starts a new stretch. Raises BagError when
    the bag cannot be read or has no joint_states topic.
    """
    info = bag_info(path)
    js_topic = find_topic(info.topics, joint_states_topic)
    if js_topic is None:
        raise BagError(f"bag {path} has no {joint_states_topic!r} topic; it has {sorted(info.topics)}")
    if not info.topics[js_topic].msgtype.endswith("/JointState"):
        raise BagError(f"topic {js_topic} is {info.topics[js_topic].msgtype}, not sensor_msgs/msg/JointState")
    h_topic = find_topic(info.topics, hand_topic) if hand_topic else None
    stats = MotionStats()
    if hand_topic and h_topic is None:
        stats.notes.append(f"no {hand_topic!r} topic: hand left None (compute it from kinematics)")
    elif h_topic is not None and info.topics[h_topic].count == 0:
        stats.notes.append(f"{h_topic} holds no messages: hand left None")
        h_topic = None

    names: tuple[str, ...] | None = tuple(joint_names) if joint_names is not None else None
    if names is not None and len(set(names)) != len(names):
        raise BagError(f"joint_names has duplicates: {names}")
    js_t: list[int] = []
    js_q: list[np.ndarray] = []
    h_t: list[int] = []
    h_xy: list[tuple[float, float]] = []
    order_cache: dict[tuple[str, ...], np.ndarray] = {}
    wanted = [js_topic] + ([h_topic] if h_topic else [])
    for topic, t, msg in read_messages(path, wanted):
        if topic == h_topic:
            stats.hand_positions += 1
            if math.isfinite(msg.x) and math.isfinite(msg.y):
                h_t.append(t)
                h_xy.append((msg.x, msg.y))
            continue
        stats.joint_states += 1
        pos = np.asarray(msg.position, dtype=np.float64)
        msg_names = tuple(msg.name)
        if msg_names and len(msg_names) != pos.shape[0]:
            stats.wrong_length += 1
            continue
        if names is None:
            if not msg_names:
                msg_names = tuple(f"joint{i + 1}" for i in range(pos.shape[0]))
            if pos.shape[0] == 0 or len(set(msg_names)) != len(msg_names):
                stats.wrong_length += 1
                continue
            names = msg_names
        if pos.shape[0] != len(names):
            stats.wrong_length += 1
            continue
        if msg_names and msg_names != names:
            idx = order_cache.get(msg_names)
            if idx is None:
                if set(msg_names) != set(names) or len(set(msg_names)) != len(msg_names):
                    stats.unknown_names += 1
                    continue
                where = {n: i for i, n in enumerate(msg_names)}
                idx = np.array([where[n] for n in names])
                order_cache[msg_names] = idx
            pos = pos[idx]
        if not np.all(np.isfinite(pos)):
            stats.non_finite += 1
            continue
        js_t.append(t)
        js_q.append(pos)

    if not js_t:
        return MotionStretches([], stats)
    t = np.asarray(js_t, dtype=np.int64)
    q = np.vstack(js_q)
    order = np.argsort(t, kind="stable")
    t, q = t[order], q[order]
    keep = np.ones(t.shape[0], dtype=bool)
    keep[1:] = t[1:] != t[:-1]
    stats.duplicate_time = int((~keep).sum())
    t, q = t[keep], q[keep]

    hand = None
    if h_topic is not None:
        ht = np.asarray(h_t, dtype=np.int64)
        hxy = np.asarray(h_xy, dtype=np.float64).reshape(-1, 2)
        o = np.argsort(ht, kind="stable")
        ht, hxy = ht[o], hxy[o]
        if ht.shape[0] == 0:
            stats.unmatched = int(t.shape[0])
            return MotionStretches([], stats)
        j = np.searchsorted(ht, t)
        lo = np.clip(j - 1, 0, ht.shape[0] - 1)
        hi = np.clip(j, 0, ht.shape[0] - 1)
        pick = np.where(np.abs(ht[hi] - t) < np.abs(t - ht[lo]), hi, lo)
        ok = np.abs(ht[pick] - t) <= int(round(match_tolerance_s * 1e9))
        stats.unmatched = int((~ok).sum())
        t, q, hand = t[ok], q[ok], hxy[pick[ok]]

    # split into stretches
    if t.shape[0] == 0:
        return MotionStretches([], stats)
    split = np.zeros(t.shape[0], dtype=bool)
    gap = np.diff(t) > int(round(max_gap_s * 1e9))
    split[1:] |= gap
    stats.gaps = int(gap.sum())
    if max_joint_jump is not None:
        jump = np.any(np.abs(np.diff(q, axis=0)) > max_joint_jump, axis=1) & ~gap
        split[1:] |= jump
        stats.jumps = int(jump.sum())
    bounds = np.flatnonzero(split).tolist() + [t.shape[0]]
    out = MotionStretches([], stats)
    start = 0
    for end in bounds:
        if end - start >= max(1, min_samples):
            out.append(MotionStretch(t[start:end].copy(), q[start:end].copy(),
                                     None if hand is None else hand[start:end].copy(), tuple(names)))
            stats.accepted += end - start
        elif end > start:
            stats.short_stretches += 1
        start = end
    return out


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
    ``links`` is needed (hand from :func:`artforms_ros.arm.fk`) when ``stretch.hand`` is None.
    """
    if not (step_length > 0 and math.isfinite(step_length)):
        raise ValueError(f"step_length must be finite and > 0, got {step_length}")
    theta = np.asarray(stretch.theta, dtype=np.float64)
    n = theta.shape[1] if theta.ndim == 2 else 0
    hand = stretch.hand
    if hand is None:
        if links is None:
            raise BagError("this stretch has no recorded hand positions: pass links= to compute them by fk")
        from .arm import fk
        lk = np.asarray(links, dtype=np.float64)
        if lk.shape[0] != n:
            raise BagError(f"links has {lk.shape[0]} entries but the stretch has {n} joints")
        hand = np.array([fk(th, lk) for th in theta]).reshape(-1, 2)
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
# Playback training (added by the lead)
# =============================================================================================

# Training: exemplars -> memory (seed §4.8.10.1, Table 4.1). Each unit hand step cut from the
# recorded motion is one exemplar: ArtformsPlanner.train_exemplar learns the observed joint change
# at the observed context (direct inverse, teacher mode 0) and then the postural step (eq. 4.7)
# at the same context, exactly what the online planner learns after an executed step. The arm
# (links, joint count) comes from the configuration; the bag needs only joint_states (and, if it
# has them, hand_position; without them the hand comes from the configuration's kinematics).


@dataclass
class PlaybackTraining:
    """What :func:`train_from_bag` did."""

    memory_vectors_before: int
    memory_vectors_after: int
    steps_cut: int                   # unit hand steps cut from the motion
    steps_trained: int               # of those, trained (code 0)
    codes: dict[int, int]            # train_step codes: 0 trained, 1 no joint motion, 2 no hand motion
    stretches: int
    stats: MotionStats
    out: str | None = None
    warnings: list[str] = field(default_factory=list)
    planner: object | None = None    # the ArtformsPlanner holding the trained memory

    def as_dict(self) -> dict:
        return {"memory_vectors_before": self.memory_vectors_before, "memory_vectors_after": self.memory_vectors_after,
                "steps_cut": self.steps_cut, "steps_trained": self.steps_trained,
                "codes": {str(k): v for k, v in self.codes.items()}, "stretches": self.stretches,
                "joint_states_read": self.stats.joint_states, "hand_positions_read": self.stats.hand_positions,
                "samples_used": self.stats.accepted, "messages_rejected": self.stats.rejected,
                "unmatched_samples": self.stats.unmatched, "out": self.out, "warnings": list(self.warnings)}


def train_from_bag(bag: str | os.PathLike, cfg, *, memory=None, out: str | os.PathLike | None = None,
                   joint_names: Sequence[str] | None = None, joint_states_topic: str = "joint_states",
                   hand_topic: str | None = "hand_position", **extract_kwargs) -> PlaybackTraining:
    """Train an LTM from the motion recorded in ``bag`` (a rosbag2 directory or .mcap file).

    ``cfg``: the Config whose arm and CMAC the memory is for. ``memory``: a CMAC, a memory file
    path (refused with MemoryFileError if it does not match ``cfg``) or None for an empty memory.
    ``out``: save the trained memory there atomically (CMAC.save). A truncated bag (writer
    killed) gives every complete message; its BagTruncatedWarning is re-issued and listed in
    ``warnings``. Raises BagError when the bag's joint count does not match the configuration."""
    import warnings as _warnings

    from .cmac import CMAC
    from .planner import ArtformsPlanner, ltm_config

    ltm = None
    if memory is not None:
        ltm = memory if isinstance(memory, CMAC) else CMAC.load(memory, expect=ltm_config(cfg))
    planner = ArtformsPlanner(cfg, ltm=ltm)
    before = planner.ltm.memory_vectors()
    with _warnings.catch_warnings(record=True) as caught:
        _warnings.simplefilter("always")
        stretches = extract_motion(bag, joint_states_topic, hand_topic, joint_names, **extract_kwargs)
    texts = [str(w.message) for w in caught]
    for w in caught:
        _warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    codes: dict[int, int] = {}
    cut = 0
    if stretches:
        n = stretches[0].theta.shape[1]
        if n != cfg.n:
            raise BagError(f"the bag's {joint_states_topic} have {n} joints {list(stretches[0].joint_names)}, the "
                           f"configuration's arm has {cfg.n}; use a matching --config")
        th0, h0, th1, h1 = cut_all_unit_steps(stretches, float(cfg["step_length"]), links=cfg["linkages"])
        cut = int(th0.shape[0])
        for k in range(cut):
            c = planner.train_exemplar(th0[k], h0[k], th1[k], h1[k])
            codes[c] = codes.get(c, 0) + 1
    if out is not None:
        planner.ltm.save(out, metadata={"source": "artforms playback", "bag": str(bag), "steps": cut,
                                        "trained": codes.get(0, 0)})
    return PlaybackTraining(memory_vectors_before=before, memory_vectors_after=planner.ltm.memory_vectors(),
                            steps_cut=cut, steps_trained=codes.get(0, 0), codes=codes, stretches=len(stretches),
                            stats=stretches.stats, out=None if out is None else str(out), warnings=texts,
                            planner=planner)
