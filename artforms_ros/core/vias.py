"""Line vias: a point off the straight line through which a line the arm cannot follow is taken.

Along some lines no posture within the stops keeps the hand on the line all the way: the postures
that reach its first points and those that reach its last lie in different branches, and no
branch reaches across (docs/robustness.md, "What the hard-segment failures are"). Every pass of
such a line stalls, detours and reconfigures, and the heuristic steps never go away, because the
LTM is asked for the line on every pass and the line leads it into the stops again. With
``line_vias`` the planner notices a line whose segments stall (``STALL_MIN`` of its latest
``STALL_WINDOW`` took a stall detour or a reconfiguration, or failed: :meth:`LineVias.end`) and,
at the next segment along it, follows the line on
the arm's model from the posture at hand (``planner._via_search``): when the straight line fails
there and a polyline through a point beside it (at a few fractions along it and offsets across
it, the nearest first) succeeds, that point becomes the line's **via**, and the segments along
the line go to it first and then on to the target, each leg a straight line the LTM learns like
any other. The hand leaves the line by the via's offset, and nowhere else: the primary task
stays the line, kept as closely as the stops allow.

A via is kept only if it works, judged on what the arm did: over its first ``TRIAL`` segments the
line's segments must cost less (:func:`via_cost`: the segment's cost with the hand's distance off
the line added) than the ``BASELINE`` segments along it before it; else it is refused, and the
line may look again, from another start posture, up to ``SEARCHES`` times in a row. A line looks
only after its first ``WARMUP`` segments (before, the LTM is still learning it). A kept via is
looked for again ``TIGHTEN`` segments after it was kept, nearer the line only (the search from
the posture the LTM now starts the line in may find one that the first, from the posture that
stalled, did not), and again whenever its line stalls ``RESTALL`` passes in a row (the arrivals
the line starts from moved); a new via replaces the kept one only if it costs less, and where
such a search finds the straight line followed on the model from there, the straight line goes
on trial against the via, which is dropped if the line costs less without it.
docs/learning.md, change 17.

Plain Python and numpy: the table is consulted once per segment.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from artforms_ros.core.errors import MemoryFileError

VIAS_MAX = 256       # lines kept (the oldest go first)
RADIUS = 2.0         # a line's entry holds the lines whose start and target are within this many acura of its own
BASELINE = 10        # the costs of up to this many of a line's latest segments without a via: what a via must beat
STALL_WINDOW = 5     # a line looks for a via when STALL_MIN of its latest STALL_WINDOW segments stalled
STALL_MIN = 3
WARMUP = 20          # segments along a line before it may look for a via (the LTM still learns the line)
TRIAL = 10           # segments along the line a new via is judged on
SEARCHES = 3         # searches in a row a line gets without a via kept (one where the straight line is followed
                     # on the model does not count), and as many for one nearer the line
RESTALL = 3          # passes in a row a kept via's line must stall before a new one is looked for
TIGHTEN = 10         # segments along the line after a via is kept before one nearer the line is looked for
LINE_WEIGHT = 100.0  # via_cost: the cost of the hand's greatest distance off the line, per line length
METADATA_KEY = "line_vias"   # where a memory file's metadata keeps the table

# phases of an entry
NONE = 0      # no via; the line has not stalled since its last search
SEARCH = 1    # the line stalled: the next segment along it searches
TRIAL_ = 2    # a via, on trial
KEPT = 3      # it lowered the line's cost: kept
PHASES = (NONE, SEARCH, TRIAL_, KEPT)
USED = (TRIAL_, KEPT)   # the phases in which segments go through the via


def via_cost(segment_cost: float, path_deviation: float) -> float:
    """What a segment along a line cost, for judging its via: its cost (arrivals.segment_cost)
    plus LINE_WEIGHT per line length the hand went off the line (metric ``path_deviation``): a
    via 0.1 of the line off it costs what 10 heuristic steps do."""
    return float(segment_cost) + LINE_WEIGHT * float(path_deviation)


class _Entry:
    __slots__ = ("start", "target", "via", "phase", "costs", "baseline", "searches", "stalls", "old", "offset",
                 "old_offset", "since", "limit", "tightens", "stalled", "straight", "segments")

    def __init__(self, start: np.ndarray, target: np.ndarray):
        self.start = np.array(start[:2], dtype=np.float64)
        self.target = np.array(target[:2], dtype=np.float64)
        self.via = np.zeros(2)
        self.phase = NONE
        self.costs: deque[float] = deque(maxlen=max(BASELINE, TRIAL))   # the line's latest segment costs
        self.baseline = math.inf   # the mean cost before the via on trial
        self.searches = 0
        self.stalls = 0            # passes in a row a kept via's line stalled
        self.old: np.ndarray | None = None   # the kept via a new one on trial would replace
        self.offset = math.inf     # the via's distance off the line, in line lengths
        self.old_offset = math.inf
        self.since = 0             # segments along the line since its via was kept
        self.limit = math.inf      # a search looks for vias nearer the line than this (line lengths)
        self.tightens = 0          # searches for a via nearer the line since one was last kept
        self.stalled: deque[bool] = deque(maxlen=STALL_WINDOW)   # whether the latest segments stalled
        self.straight = False      # on trial: the straight line again, against the kept via
        self.segments = 0          # segments along the line


class LineVias:
    """The table of a planner whose targets are reached within ``acura``."""

    def __init__(self, acura: float):
        self.radius = RADIUS * acura
        self.entries: list[_Entry] = []

    def __len__(self) -> int:
        """The vias held (on trial or kept)."""
        return sum(e.phase in USED for e in self.entries)

    def _at(self, start: np.ndarray, target: np.ndarray, make: bool = False) -> _Entry | None:
        """The entry of the line from ``start`` to ``target`` (both ends within the radius), made
        when ``make`` and there is none."""
        r2 = self.radius * self.radius
        sx, sy, tx, ty = float(start[0]), float(start[1]), float(target[0]), float(target[1])
        for e in self.entries:
            if ((e.start[0] - sx) ** 2 + (e.start[1] - sy) ** 2 <= r2
                    and (e.target[0] - tx) ** 2 + (e.target[1] - ty) ** 2 <= r2):
                return e
        if not make:
            return None
        if len(self.entries) >= VIAS_MAX:
            del self.entries[0]
        e = _Entry(np.asarray(start, dtype=np.float64), np.asarray(target, dtype=np.float64))
        self.entries.append(e)
        return e

    def via(self, start: np.ndarray, target: np.ndarray) -> np.ndarray | None:
        """The via of the line from ``start`` to ``target`` (x, y), None when it has none."""
        e = self._at(start, target)
        return e.via.copy() if e is not None and e.phase in USED and not e.straight else None

    def search_limit(self, start: np.ndarray, target: np.ndarray) -> float | None:
        """Whether the segment now starting along the line is to look for a via: None when not,
        else the distance off the line (line lengths) the via must be nearer than (inf: any)."""
        e = self._at(start, target)
        return e.limit if e is not None and e.phase == SEARCH else None

    def _back(self, e: _Entry) -> None:
        """The line goes back to its kept via (or to none) and the costs start afresh."""
        if e.old is not None:
            e.phase, e.via, e.offset = KEPT, e.old, e.old_offset
        else:
            e.phase, e.offset = NONE, math.inf
        e.old, e.straight = None, False
        e.costs.clear()

    def found(self, start: np.ndarray, target: np.ndarray, via: np.ndarray | None, offset: float = math.inf,
              needed: bool = True) -> None:
        """The outcome of the search :meth:`search_limit` asked for: a via ``offset`` line lengths off
        the line (on trial from now) or none (the line keeps what it had: a kept via, or nothing);
        ``needed`` False: none, the straight line being followed on the model from the posture at
        hand: where the line has no via the stall was the LTM's, still learning (the search does
        not count); where it has one, the straight line goes on trial against it (the arrivals
        the line starts from may have come to allow it)."""
        e = self._at(start, target)
        if e is None or e.phase != SEARCH:
            return
        if math.isfinite(e.limit):
            e.tightens += 1
        elif needed:
            e.searches += 1
        e.baseline = float(np.mean(list(e.costs)[-BASELINE:])) if e.costs else math.inf
        if via is None and not needed and e.old is not None:
            e.via, e.offset, e.phase, e.straight = e.old, e.old_offset, TRIAL_, True
            e.costs.clear()
            return
        if via is None:
            self._back(e)
            return
        e.via, e.offset = np.array(via[:2], dtype=np.float64), float(offset)
        e.phase = TRIAL_
        e.costs.clear()

    def end(self, start: np.ndarray, target: np.ndarray, cost: float, stalled: bool) -> None:
        """A segment along the line ended at ``cost`` (:func:`via_cost`); ``stalled``: it took a
        stall detour or a reconfiguration, or failed."""
        e = self._at(start, target, make=True)
        assert e is not None
        e.costs.append(cost)
        e.stalled.append(bool(stalled))
        e.segments += 1
        if e.phase == TRIAL_:
            if len(e.costs) >= TRIAL:
                if float(np.mean(list(e.costs)[-TRIAL:])) >= e.baseline:
                    self._back(e)
                elif e.straight:   # the straight line costs less than the kept via: no via
                    e.phase, e.old, e.straight, e.offset, e.searches = NONE, None, False, math.inf, 0
                    e.costs.clear()
                    e.stalled.clear()
                else:
                    e.phase, e.old, e.stalls, e.searches, e.since, e.tightens = KEPT, None, 0, 0, 0, 0
                    e.costs.clear()
            return
        if e.phase == KEPT:
            e.since += 1
            e.stalls = e.stalls + 1 if stalled else 0
            if e.stalls >= RESTALL and e.searches < SEARCHES:
                e.old, e.old_offset, e.phase, e.stalls, e.limit = e.via.copy(), e.offset, SEARCH, 0, math.inf
            elif e.since >= TIGHTEN * (e.tightens + 1) and e.tightens < SEARCHES:
                e.old, e.old_offset, e.phase, e.limit = e.via.copy(), e.offset, SEARCH, e.offset
        elif e.phase == NONE and e.segments >= WARMUP and sum(e.stalled) >= STALL_MIN and e.searches < SEARCHES:
            e.phase, e.limit = SEARCH, math.inf
            e.stalled.clear()

    def to_metadata(self) -> dict:
        """The vias (on trial or kept) as JSON-able lists; the costs are not kept."""
        held = [e for e in self.entries if e.phase in USED]
        return {"starts": [[float(v) for v in e.start] for e in held],
                "targets": [[float(v) for v in e.target] for e in held],
                "vias": [[float(v) for v in e.via] for e in held],
                "offsets": [float(min(e.offset, 1e300)) for e in held]}

    def restore(self, saved: object, path: object) -> None:
        """The vias kept in a memory file's metadata (:meth:`to_metadata`), all kept;
        MemoryFileError naming ``path`` when they are not finite points."""
        try:
            s = np.asarray(saved["starts"], dtype=np.float64).reshape(-1, 2)   # type: ignore[index]
            t = np.asarray(saved["targets"], dtype=np.float64).reshape(-1, 2)   # type: ignore[index]
            v = np.asarray(saved["vias"], dtype=np.float64).reshape(-1, 2)   # type: ignore[index]
            o = np.asarray(saved["offsets"], dtype=np.float64).reshape(-1)   # type: ignore[index]
        except (TypeError, KeyError, ValueError) as err:
            raise MemoryFileError(f"memory file {path}: its line vias are not (x, y) starts, targets, vias and offsets "
                                  f"({err}); delete the file or save it again") from err
        if not (len(s) == len(t) == len(v) == len(o)) or not all(np.all(np.isfinite(a)) for a in (s, t, v, o)):
            raise MemoryFileError(f"memory file {path}: its line vias ({len(s)} starts, {len(t)} targets, {len(v)} "
                                  f"vias, {len(o)} offsets) are not finite points and offsets of equal number; delete "
                                  f"the file or save it again")
        self.entries = []
        for a, b, c, d in list(zip(s, t, v, o))[-VIAS_MAX:]:
            e = _Entry(a, b)
            e.via, e.offset, e.phase = c.copy(), float(d), KEPT
            self.entries.append(e)
