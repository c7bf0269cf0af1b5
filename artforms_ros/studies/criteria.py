"""When has a run learned, and does it hold? The "converged" and "stable" criteria and the
windowed stability table (docs/robustness.md defines them; ``artforms robustness`` and
``artforms stability`` use them).

Every function takes the per-segment metrics of one run, either ``SegmentMetrics`` rows (an
in-process run) or the dicts of :func:`metrics.read_metrics` (a ``metrics.csv``), in segment order.

* **converged at segment s**: over the ``CONVERGE_WINDOW`` (200) segments ending at s every
  segment completed, not one heuristic step was taken, and the means of the postural error
  density, the generalization slew rate and the path deviation are at most
  :func:`postural_bound` (n), ``CONVERGE_SLEW`` (30 %) and ``CONVERGE_PATH`` (0.05: the hand
  path stays within 5 % of the straight line: the largest distance of the hand from the straight
  start-target line, divided by that line's length, the metric ``path_deviation``) respectively.
  (The seed's hand effort density, the summed sideways component of every step, also counts a
  zig-zag that never leaves the line; it is reported, not judged.)
  ``segments_to_converge`` is the first such s + 1 (a count of segments).
* **stable**: converged, and from the convergence segment to the end no ``STABLE_WINDOW``
  (100) consecutive segments have a mean heuristic step density above ``STABLE_HEURISTIC``
  (0.01) or a mean slew rate above ``STABLE_SLEW`` (50 %), and every segment completed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

CONVERGE_WINDOW = 200
CONVERGE_SLEW = 30.0
CONVERGE_PATH = 0.05
POSTURAL_PER_JOINT = 3.0
STABLE_WINDOW = 100
STABLE_HEURISTIC = 0.01
STABLE_SLEW = 50.0
TABLE_FIELDS = ("completed", "heuristic_steps", "heuristic_density", "postural_error", "slew_rate", "hand_effort",
                "path_deviation", "memory_vectors")


def postural_bound(n: int) -> float:
    """Largest mean postural error density (deg / sqrt(lu)) of a converged n-joint run:
    POSTURAL_PER_JOINT per constrained joint pair in quadrature, 3 * sqrt(max(n - 2, 1)). The
    density sums the squared residuals of the n - 2 constraint rows of eq. 4.7, so an arm
    holding each row to the same accuracy scales with sqrt(n - 2)."""
    return POSTURAL_PER_JOINT * math.sqrt(max(n - 2, 1))


def columns(rows: Iterable[Any]) -> dict[str, np.ndarray]:
    """The metrics as column arrays (float), from SegmentMetrics rows or metrics.csv dicts."""
    rows = list(rows)
    out: dict[str, np.ndarray] = {}
    for k in TABLE_FIELDS + ("segment", "target_index"):
        # a metrics.csv of an older version has no path_deviation: nan, so no window converges
        vals = [(r.get(k, math.nan) if isinstance(r, Mapping) else getattr(r, k, math.nan)) for r in rows]
        out[k] = np.asarray(vals, dtype=np.float64)
    return out


def _window_means(x: np.ndarray, w: int) -> np.ndarray:
    """Means of every run of ``w`` consecutive values (len(x) - w + 1 of them)."""
    if len(x) < w:
        return np.zeros(0)
    c = np.concatenate([[0.0], np.cumsum(x)])
    return (c[w:] - c[:-w]) / w


@dataclass(frozen=True)
class Verdict:
    converged: bool
    stable: bool
    segments_to_converge: int | None   # first segment count at which the converged window holds
    first_unstable_segment: int | None  # start of the first window after convergence breaking stability
    reason: str                         # why not converged / not stable ("" when both hold)


def postural_excess(cols: Mapping[str, np.ndarray], floors: Mapping[int, float] | None = None) -> np.ndarray:
    """Each segment's postural error density above what can be attained along its line: minus
    ``floors[target_index]`` (deg, in the units of the run's postural error: e.g.
    ``constraints.attainable_floor`` of the line to that target as ``constraints.floor_density``
    at the run's hand step), never below 0; the postural error itself without floors. A floor that is not
    finite leaves that segment's posture unjudged (excess 0)."""
    pe = cols["postural_error"]
    if not floors:
        return pe
    ti = cols["target_index"]
    fl = np.array([floors.get(int(t), 0.0) if np.isfinite(t) else 0.0 for t in ti], dtype=np.float64)
    return np.where(np.isfinite(fl), np.maximum(pe - fl, 0.0), 0.0)


def converged_mask(cols: Mapping[str, np.ndarray], n: int, window: int = CONVERGE_WINDOW,
                   floors: Mapping[int, float] | None = None) -> np.ndarray:
    """mask[i] is True when the ``window`` segments ending at index i + window - 1 meet the
    converged criterion (the posture judged by :func:`postural_excess` over ``floors``)."""
    m = len(cols["completed"])
    if m < window:
        return np.zeros(0, dtype=bool)
    return ((_window_means(cols["completed"], window) >= 1.0 - 1e-12)
            & (_window_means(cols["heuristic_steps"], window) <= 0.0)
            & (_window_means(postural_excess(cols, floors), window) <= postural_bound(n))
            & (_window_means(cols["slew_rate"], window) <= CONVERGE_SLEW)
            & (_window_means(cols["path_deviation"], window) <= CONVERGE_PATH))


def judge(rows: Iterable[Any], n: int, floors: Mapping[int, float] | None = None) -> Verdict:
    """Converged and stable (module docstring) for one run of an n-joint arm. With ``floors``
    (target index -> the postural error density attainable along the line to that target) the
    posture is judged by its excess over them (:func:`postural_excess`): where the stops or the
    arm's proportions forbid the constraint, what is asked is the posture the line allows."""
    cols = columns(rows)
    m = len(cols["completed"])
    if m < CONVERGE_WINDOW:
        return Verdict(False, False, None, None, f"only {m} segments, the criterion needs {CONVERGE_WINDOW}")
    mask = converged_mask(cols, n, floors=floors)
    if not mask.any():
        w = slice(m - CONVERGE_WINDOW, m)
        last = {k: float(np.mean(cols[k][w])) for k in ("completed", "heuristic_steps", "slew_rate",
                                                        "path_deviation")}
        last["postural_error"] = float(np.mean(postural_excess(cols, floors)[w]))
        why = []
        if last["completed"] < 1:
            why.append(f"{(1 - last['completed']) * CONVERGE_WINDOW:.0f} failed segments")
        if last["heuristic_steps"] > 0:
            why.append(f"{last['heuristic_steps'] * CONVERGE_WINDOW:.0f} heuristic steps")
        if last["postural_error"] > postural_bound(n):
            why.append(f"postural error{' above the attainable' if floors else ''} {last['postural_error']:.2f} > "
                       f"{postural_bound(n):.2f}")
        if last["slew_rate"] > CONVERGE_SLEW:
            why.append(f"slew {last['slew_rate']:.1f}% > {CONVERGE_SLEW:.0f}%")
        if not last["path_deviation"] <= CONVERGE_PATH:
            why.append(f"path deviation {last['path_deviation']:.3f} > {CONVERGE_PATH}"
                       + (" (no path_deviation column: a metrics.csv of an older version)"
                          if math.isnan(last["path_deviation"]) else ""))
        return Verdict(False, False, None, None, "not converged; last 200 segments: " + ", ".join(why))
    i = int(np.argmax(mask))
    conv_end = i + CONVERGE_WINDOW          # segments needed (count)
    start = i                               # the converged window's first segment
    tail = {k: v[start:] for k, v in cols.items()}
    bad = ((_window_means(tail["heuristic_density"], STABLE_WINDOW) > STABLE_HEURISTIC)
           | (_window_means(tail["slew_rate"], STABLE_WINDOW) > STABLE_SLEW)
           | (_window_means(tail["completed"], STABLE_WINDOW) < 1.0 - 1e-12))
    if bad.any():
        j = int(np.argmax(bad))
        seg = start + j
        w = slice(seg, seg + STABLE_WINDOW)
        return Verdict(True, False, conv_end, seg,
                       f"unstable from segment {seg}: window mean heuristic density "
                       f"{np.mean(cols['heuristic_density'][w]):.3f}, slew {np.mean(cols['slew_rate'][w]):.1f}%, "
                       f"completed {np.mean(cols['completed'][w]):.2f}")
    return Verdict(True, True, conv_end, None, "")


def windowed_table(rows: Iterable[Any], window: int = 500) -> list[dict[str, float]]:
    """Per ``window`` segments: first/last segment, completed fraction, heuristic steps (sum),
    heuristic density, postural error, slew rate and hand effort (means), memory vectors at the
    window's end."""
    cols = columns(rows)
    m = len(cols["completed"])
    out = []
    for a in range(0, m, window):
        b = min(m, a + window)
        s = slice(a, b)
        out.append({"first": a, "last": b - 1, "completed": float(np.mean(cols["completed"][s])),
                    "heuristic_steps": float(np.sum(cols["heuristic_steps"][s])),
                    "heuristic_density": float(np.mean(cols["heuristic_density"][s])),
                    "postural_error": float(np.mean(cols["postural_error"][s])),
                    "slew_rate": float(np.mean(cols["slew_rate"][s])),
                    "hand_effort": float(np.mean(cols["hand_effort"][s])),
                    "path_deviation": float(np.mean(cols["path_deviation"][s])),
                    "memory_vectors": float(cols["memory_vectors"][b - 1])})
    return out


def windowed_markdown(table: Sequence[Mapping[str, float]]) -> list[str]:
    """The windowed table as Markdown lines."""
    lines = ["| segments | completed | heuristic steps | heuristic density | postural error | slew rate % | "
             "hand effort | path deviation | memory vectors |", "|---|---|---|---|---|---|---|---|---|"]
    for w in table:
        lines.append(f"| {w['first']}-{w['last']} | {w['completed']:.3f} | {w['heuristic_steps']:.0f} | "
                     f"{w['heuristic_density']:.4f} | {w['postural_error']:.2f} | {w['slew_rate']:.1f} | "
                     f"{w['hand_effort']:.4f} | {w['path_deviation']:.4f} | {w['memory_vectors']:.0f} |")
    return lines
