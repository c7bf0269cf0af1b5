"""Target sequencing, the TASK level's one home, shared by TASK (task_sim) and the in-process
experiment (seed §2.4, §4.4, §4.8.3, §4.8.11).

A :class:`Sequencer` turns a target set into the ordered path segments of an experiment:
chained (each segment starts where the last ended) or radial/sequential reaching (every
segment starts from home), ``practices`` repetitions of each segment (restarting from the
segment's start posture), gradual introduction of targets (``target_mode``), random wandering
of a target each time it becomes active (``wander``, non-repetitive trajectories), and reach
checks: a target no posture within the joint stops can put the hand on (``PlanarArm.reachable``)
is reported and skipped, never chased (Appendix E); a wandered target is re-drawn until it is
reachable.
ROS-free; used by ``artforms experiment`` and the ``task_sim`` node.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterator, Sequence

import numpy as np

from artforms_ros.core.errors import ConfigError, TargetError

RESTART_NONE = "none"
RESTART_HOME = "home"
RESTART_SEGMENT = "segment_start"


@dataclass(frozen=True)
class SegmentPlan:
    segment: int          # 0-based segment counter
    target_index: int     # index into the configured target list
    target: tuple[float, float]
    restart: str          # RESTART_NONE | RESTART_HOME | RESTART_SEGMENT
    practice: int         # 0 .. practices-1
    pass_index: int       # how many times the whole (active) target list has been gone round


@dataclass(frozen=True)
class SkippedTarget:
    target_index: int
    target: tuple[float, float]
    reason: str


class Sequencer:
    def __init__(self, targets: Sequence[Sequence[float]], *, segments: int, chained: bool = True,
                 practices: int = 1, target_mode: int = 0, wander: float = 0.0, seed: int = 0,
                 reachable: Callable[[tuple[float, float]], bool] | None = None):
        if not targets:
            raise TargetError("the target set is empty: give at least one [x, y] target")
        if int(segments) < 1:
            raise ConfigError(f"segments must be >= 1, got {segments}")
        self.targets = [(float(t[0]), float(t[1])) for t in targets]
        self.segments = int(segments)
        self.chained = bool(chained)
        self.practices = max(1, int(practices))
        self.target_mode = int(target_mode)
        self.wander = float(wander)
        self.reachable = reachable or (lambda p: True)
        self._rng = np.random.default_rng(seed)
        self.skipped: list[SkippedTarget] = []
        for i, t in enumerate(self.targets):
            if not all(math.isfinite(c) for c in t):
                self.skipped.append(SkippedTarget(i, t, "not finite"))
            elif not self.reachable(t):
                self.skipped.append(SkippedTarget(i, t, "out of reach: no posture within the joint stops puts the "
                                                     "hand there"))
        self._bad = {s.target_index for s in self.skipped}
        if len(self._bad) == len(self.targets):
            listed = "; ".join(f"({s.target[0]:.3f}, {s.target[1]:.3f}) {s.reason}" for s in self.skipped[:5])
            raise TargetError(f"none of the {len(self.targets)} targets is usable ({listed}"
                              f"{'; ...' if len(self.skipped) > 5 else ''}); give targets the arm can reach within "
                              "its joint stops (linkages, min_joints_deg, max_joints_deg)")

    def _wandered(self, t: tuple[float, float]) -> tuple[float, float]:
        if self.wander <= 0:
            return t
        for _ in range(100):
            r = self.wander * math.sqrt(self._rng.uniform())
            a = self._rng.uniform(0, 2 * math.pi)
            p = (t[0] + r * math.cos(a), t[1] + r * math.sin(a))
            if self.reachable(p):
                return p
        return t

    def __iter__(self) -> Iterator[SegmentPlan]:
        usable = [i for i in range(len(self.targets)) if i not in self._bad]
        seg = 0
        k = 0  # position in the cyclic order of active targets
        while seg < self.segments:
            active = usable if self.target_mode <= 0 else usable[:min(len(usable), 1 + seg // self.target_mode)]
            idx = active[k % len(active)]
            pass_index = k // len(active)
            target = self._wandered(self.targets[idx])
            for p in range(self.practices):
                if seg >= self.segments:
                    return
                if not self.chained:
                    restart = RESTART_HOME
                elif p > 0:
                    restart = RESTART_SEGMENT
                else:
                    restart = RESTART_NONE
                yield SegmentPlan(seg, idx, target, restart, p, pass_index)
                seg += 1
            k += 1
