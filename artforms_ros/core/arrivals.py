"""Arrival goals: the posture the hand should arrive in at a point from which a line leaves.

Nothing the LTM recalls looks one segment ahead: where the posture eq. 4.7 leads the arm into at
a target leaves the next line no way on within the stops (or only a much worse one), every pass
of that line stalls, detours and reconfigures again, or holds the posture far off what the line
allows. At a segment's start, on the first ``CHECKS`` visits of the point it starts from that
find no goal on trial (a goal is found in the first passes or not at all: one looked for after
the arrivals settled was not reached), the planner follows the line on the arm's model from the
posture at hand and from other postures on its start (``planner._arrival_search``); when another
start posture does clearly better, the nearest such one becomes the point's **arrival goal**, and the postural training of the segments that end
there heads for it (``planner._train_at``): the LTM's own moves come to arrive in it. A goal is
kept only if it works, judged on what the arm did, not on the model, one goal at a time (a
new one is looked for only when no other is on trial): the arrivals at its point must come within
``REACHED_DEG`` (RMS per joint) of it within ``TRIES`` segments; then every segment is costed
(:func:`segment_cost`) over ``WINDOW`` segments with the goal, the goal is suspended for
``SUSPEND`` passes from its point (the arrivals drift back) and the segments costed over
``WINDOW`` more without it: it is kept if they cost less with it, else refused and the point gets
none. Every segment counts, not only those to and from the point: a changed arrival changes the
postures the rest of a chained task starts from. docs/learning.md, change 15.

With ``arrival_settle`` a segment from a point whose goal is on trial and not reached yet first
moves into it by self-motion, the hand held on the point (``planner._settle_move``), on the first
``SETTLES`` segments from the point (:meth:`ArrivalGoals.settle_goal`): where the arrivals come
from across the point's self-motion, the training that heads for the goal does not bring them
there, and one settling takes the chained task into the goal's branch. docs/learning.md, change 16.

Plain Python and numpy: the table is consulted once per segment.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from artforms_ros.core.errors import MemoryFileError

GOALS_MAX = 256      # points kept (the oldest go first)
REACHED_DEG = 10.0   # an arrival within this RMS per joint of its goal (deg) reached it
TRIES = 120          # segments a new goal has to be reached in (20 passes of 6 targets), else it is refused
CHECKS = 7           # visits of a point on which its line is checked (those with no goal on trial)
WINDOW = 60          # segments whose costs are compared, with the goal and without it
SUSPEND = 30         # passes a goal on trial is suspended before the costs without it are gathered
RADIUS = 2.0         # a point's entry holds the points within this many acura of it
SETTLES = 2          # segments that settle into a goal not reached yet, at most (settle_goal)
SETTLE_VISITS = CHECKS   # a point's goal is settled into on the point's first this many visits only
METADATA_KEY = "arrival_goals"   # where a memory file's metadata keeps the table

# phases of an entry
OBSERVE = 0    # no goal yet: each segment from the point checks its line
PENDING = 2    # a goal, not yet reached
CHECKED = 1    # checked CHECKS times, no goal found
TRIAL = 3      # reached: the costs with it are gathered
SUSPENDED = 4  # the goal off for SUSPEND passes, then the costs without it gathered
KEPT = 6       # it lowered the costs: kept
REFUSED = 7    # not reached in TRIES passes, or no lower cost: no goal at this point
PHASES = (OBSERVE, CHECKED, PENDING, TRIAL, SUSPENDED, KEPT, REFUSED)
HEADING = (PENDING, TRIAL, KEPT)   # the phases in which the training heads for the goal


def segment_cost(postural_error: float, heuristic_steps: int, completed: bool) -> float:
    """What a segment cost, for judging a goal: its postural error density (deg) plus one per
    heuristic step, plus 100 when it was not completed."""
    return float(postural_error) + float(heuristic_steps) + (0.0 if completed else 100.0)


class _Entry:
    __slots__ = ("point", "x", "y", "posture", "phase", "count", "baseline", "settles", "visits")

    def __init__(self, point: np.ndarray, n: int):
        self.point = np.array(point[:2], dtype=np.float64)
        self.x, self.y = float(self.point[0]), float(self.point[1])   # for the lookup
        self.posture = np.zeros(n)
        self.phase = OBSERVE
        self.count = 0            # checks (OBSERVE), segments tried (PENDING), passes suspended (SUSPENDED)
        self.baseline = math.inf  # the mean segment cost with the goal (TRIAL's)
        self.settles = 0          # segments that settled into the goal (settle_goal)
        self.visits = 0           # segments begun at the point (begin)


class ArrivalGoals:
    """The table of an ``n``-joint planner whose targets are reached within ``acura``."""

    def __init__(self, n: int, acura: float):
        self.n = n
        self.radius = RADIUS * acura
        self.entries: list[_Entry] = []
        self.trial: _Entry | None = None   # the goal on trial (PENDING, TRIAL or SUSPENDED)
        self.costs: deque[float] = deque(maxlen=WINDOW)   # the latest segments' costs

    def __len__(self) -> int:
        """The goals held (PENDING and after)."""
        return sum(e.phase >= PENDING for e in self.entries)

    @property
    def phases(self) -> list[int]:
        return [e.phase for e in self.entries]

    def _at(self, point: np.ndarray) -> _Entry | None:
        """The entry of the point nearest ``point`` within the radius (once per segment start and
        target: a plain loop, the table is small and numpy's call overhead is not)."""
        px, py = float(point[0]), float(point[1])
        best, found = self.radius * self.radius, None
        for e in self.entries:
            d = (e.x - px) ** 2 + (e.y - py) ** 2
            if d < best or (found is None and d == best):
                best, found = d, e
        return found

    def goal(self, point: np.ndarray) -> np.ndarray | None:
        """The goal posture for segments ending at ``point``, None when it has none."""
        e = self._at(point)
        return e.posture if e is not None and e.phase in HEADING else None

    def settle_goal(self, point: np.ndarray) -> np.ndarray | None:
        """The goal a segment starting at ``point`` settles into first (``arrival_settle``): the
        point's goal while it is on trial and the arrivals have not reached it (PENDING), on the
        first SETTLES segments from the point that ask, and within the point's first SETTLE_VISITS
        visits; else None. One settling either takes the chained task into the branch the goal
        lies in, and the arrivals come to the goal from then on, or it does not, and settling on
        every pass would only add model steps to each; a goal found later (the point's checks
        wait while other goals are on trial) is left to the training alone: a settling then moves
        an arm whose moves have settled, and its model steps come after the run converged
        (docs/learning.md, change 16)."""
        e = self._at(point)
        if e is None or e.phase != PENDING or e.settles >= SETTLES or e.visits > SETTLE_VISITS:
            return None
        e.settles += 1
        return e.posture

    def begin(self, point: np.ndarray, theta: np.ndarray) -> bool:
        """A segment starts at ``point`` in posture ``theta``: judge the goal on trial (reached at
        its point; refused TRIES segments after it was made; a suspension counted). Returns True
        when the point's line is to be checked: no goal is on trial and the point has had fewer
        than CHECKS checks."""
        e = self._at(point)
        if e is None:
            if len(self.entries) >= GOALS_MAX:
                if self.entries[0] is self.trial:
                    self.trial = None
                del self.entries[0]
            e = _Entry(point, self.n)
            self.entries.append(e)
        e.visits += 1
        t = self.trial
        if t is not None and t.phase == PENDING:
            if t is e and math.degrees(float(np.sqrt(np.mean((np.asarray(theta) - e.posture) ** 2)))) <= REACHED_DEG:
                t.phase, t.count = TRIAL, 0
                self.costs.clear()
            else:
                t.count += 1
                if t.count >= TRIES:
                    self._decide(t, REFUSED)
        elif t is e and e.phase == SUSPENDED:
            e.count += 1
            if e.count == SUSPEND:
                self.costs.clear()
        if e.phase != OBSERVE or self.trial is not None:
            return False
        e.count += 1
        return True

    def _decide(self, e: _Entry, phase: int) -> None:
        e.phase = phase
        if self.trial is e:
            self.trial = None

    def checked(self, point: np.ndarray, posture: np.ndarray | None) -> None:
        """The outcome of the check :meth:`begin` asked for: a goal (``posture``, on trial from
        now) or none yet."""
        e = self._at(point)
        if e is None or e.phase != OBSERVE or self.trial is not None:
            return
        if posture is None:
            if e.count >= CHECKS:
                e.phase = CHECKED
            return
        e.posture = np.array(posture, dtype=np.float64)
        e.phase, e.count = PENDING, 0
        self.trial = e

    def end(self, cost: float) -> None:
        """A segment ended at ``cost`` (:func:`segment_cost`): the goal on trial is suspended once
        WINDOW segments with it are in, and kept or refused once WINDOW segments after its
        suspension are."""
        self.costs.append(cost)
        e = self.trial
        if e is None or len(self.costs) < WINDOW:
            return
        if e.phase == TRIAL:
            e.baseline = float(np.mean(self.costs))
            e.phase, e.count = SUSPENDED, 0
            self.costs.clear()
        elif e.phase == SUSPENDED and e.count >= SUSPEND:
            self._decide(e, KEPT if e.baseline < float(np.mean(self.costs)) else REFUSED)

    def to_metadata(self) -> dict:
        """The goals (PENDING and after) as JSON-able lists; the costs are not kept."""
        held = [e for e in self.entries if e.phase >= PENDING]
        return {"points": [[float(v) for v in e.point] for e in held],
                "postures": [[float(v) for v in e.posture] for e in held],
                "phases": [e.phase for e in held], "baselines": [float(min(e.baseline, 1e300)) for e in held]}

    def restore(self, saved: object, lo: np.ndarray, hi: np.ndarray, path: object) -> None:
        """The goals kept in a memory file's metadata (:meth:`to_metadata`); MemoryFileError
        naming ``path`` when they are not points, postures of this arm within its stops ``lo`` ..
        ``hi`` (rad), phases and baselines. A goal on trial (or suspended) starts its trial again."""
        n = self.n
        try:
            pts = np.asarray(saved["points"], dtype=np.float64).reshape(-1, 2)   # type: ignore[index]
            th = np.asarray(saved["postures"], dtype=np.float64).reshape(-1, n)   # type: ignore[index]
            ph = [int(p) for p in saved["phases"]]   # type: ignore[index]
            base = np.asarray(saved["baselines"], dtype=np.float64).reshape(-1)   # type: ignore[index]
        except (TypeError, KeyError, ValueError) as e:
            raise MemoryFileError(f"memory file {path}: its arrival goals are not points (x, y), {n}-joint "
                                  f"postures, phases and baselines ({e}); delete the file or save it again") from e
        if (not (len(pts) == len(th) == len(ph) == len(base)) or not np.all(np.isfinite(pts))
                or not np.all(np.isfinite(th)) or np.any(th < lo - 1e-9) or np.any(th > hi + 1e-9)
                or any(p not in PHASES or p < PENDING for p in ph)):
            raise MemoryFileError(f"memory file {path}: its arrival goals ({len(pts)} points, {len(th)} postures, "
                                  f"{len(ph)} phases, {len(base)} baselines) do not fit this arm (finite, within "
                                  f"its stops, phases {PHASES[2:]}); delete the file or save it again")
        self.entries, self.trial = [], None
        self.costs.clear()
        for p, t, f, b in list(zip(pts, th, ph, base))[-GOALS_MAX:]:
            e = _Entry(p, n)
            e.posture, e.phase, e.baseline = t.copy(), (PENDING if f in (TRIAL, SUSPENDED) else f), float(b)
            if e.phase == PENDING:
                if self.trial is None:
                    self.trial = e
                else:
                    e.phase = REFUSED   # one trial at a time (a file from another build may hold more)
            self.entries.append(e)
