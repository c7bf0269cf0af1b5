"""Per-path-segment error metrics (§4.8.2), accumulated step by step inside the planner's
compiled loop and turned into densities at the end of each segment.

``pathlength`` is the straight-line distance from the hand at the start of the segment to its
target (lu), so every metric is a density over the trajectory as in the seed:

* postural error density  e_p = sqrt(sum_steps sum_i f_i(theta)^2 / pathlength)   (eq. 4.8;
  f_i the constraint residuals of eq. 4.7 in degrees, evaluated at each step's new posture)
* joint effort density    e_j = sqrt(sum_steps sum_i dtheta_i^2 / pathlength)       (eq. 4.9, deg)
* hand effort density     e_h = sum_steps h / pathlength                             (eq. 4.10;
  h = |s| sin(angle between the hand step s and the desired direction), Fig. 4.12)
* path deviation          largest distance of the hand from the straight start-target line
  / pathlength (ours: "the hand path stays within x % of the straight line")
* step size density       e_stp = steps / pathlength                                 (eq. 4.11)
* heuristic step density  heuristic steps / pathlength                               (4.8.2.5)
* generalization slew rate e_s = max over steps of sum_i |v_i^j - v_i^{j-1}| / q_i / C * 100
  (eq. 4.12, v the CMAC input vector (direction, posture), q its quantization)
* memory vectors U and saturation u = U / M (§4.8.2.7), read after the segment.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np
from numba import njit

# Failure codes: the one home of the numbers the kernels report and count (module-level ints, so
# numba compiles them as constants). 1-12 are the return codes of the seed's Appendix F part VII
# ("heuristic errors"); 13 to 18 are ours.
CODE_OK = 0                  # trained / accepted
CODE_NO_JOINT_MOTION = 1     # sum of delta joint angles = 0
CODE_NO_HAND_MOTION = 2      # sum of delta hand moves = 0 (also: the hand already on the target)
CODE_JOINT_DOT = 3           # joint-space dot product heuristic failed (the seed's TryToLearn()): with nodot false,
                             # a step pointing against the stored move was not learned
CODE_NOT_ASCENDING = 4       # heuristic mode 4 or 5 failed to have ascending magnitudes
CODE_ZERO_SUGGESTION = 5     # a zero-length heuristic step was proposed
CODE_OUTSIDE_CONE = 6        # the heuristic critic rejected the move (outside the allowed cone)
CODE_HEURISTICS_FAILED = 7   # every one of the heuristic_tries suggestions failed
CODE_NO_UNIT_STEP = 8        # the AGC could not scale a heuristic suggestion to a unit step
CODE_NO_DATA = 9             # no data in the CMAC at this context ("virgin terrain")
CODE_LTM_AGC_FAILED = 10     # the AGC could not scale the LTM's recall to a unit step
CODE_LTM_CRITIC = 11         # the training (adaptive) critic rejected the LTM's move
CODE_NUMERIC = 12            # numerical problem normalising a vector (unused)
CODE_ESCAPE = 13             # a move taken with the cone widened to escape_phi_90_deg (not in the seed)
CODE_DETOUR = 14             # a stop-aware resolved-rate step toward the target after stall_steps steps without
                             # progress (not in the seed)
CODE_RECONFIGURE = 15        # a joint-space step toward a posture on the target after the detour stalled too
                             # (not in the seed)
CODE_SETTLE = 16             # a step of self-motion toward the start's arrival goal, the hand held on the start
                             # (arrival_settle; not in the seed)
CODE_SLAP = 17               # SLAP: a trained step that put a link inside a presented obstacle, with ARTFORMS-1's
                             # inhibitor or repeller on (dontinhibit / dontrepel false; the seed's signal, not a code)
CODE_NO_RETRAIN = 18         # a step not learned because the LTM already had data at its context (dontretrain)
N_CODES = CODE_NO_RETRAIN + 1

# accumulator slots (float64 array)
A_STEPS = 0
A_HEUR = 1
A_POST = 2
A_JOINT = 3
A_HAND = 4
A_SLEW = 5
A_STEPLEN = 6
A_NOMOVE = 7
A_HAS_PREV = 8
A_CODES = 9           # N_CODES counters, one per failure code below
A_CLEAR = A_CODES + N_CODES   # smallest link-obstacle clearance seen (lu; inf without obstacles)
A_CONTACT = A_CLEAR + 1       # steps with a link inside an obstacle
A_KADJ = A_CLEAR + 2          # K-vector adjustments made by the retina
A_LX = A_CLEAR + 3            # unit direction of the segment's straight line (start -> target)
A_LY = A_CLEAR + 4
A_PX = A_CLEAR + 5            # hand displacement since the segment's start
A_PY = A_CLEAR + 6
A_DEV = A_CLEAR + 7           # largest distance of the hand from the straight line so far
ACC_SIZE = A_CLEAR + 8
RAD2DEG = 180.0 / math.pi


def new_accumulator() -> np.ndarray:
    acc = np.zeros(ACC_SIZE)
    acc[A_CLEAR] = np.inf
    return acc


@njit(cache=True)
def _reset_accumulator(acc):
    """A new segment: every accumulated figure back to zero.

    acc             float64[ACC_SIZE]  the segment's accumulator
    """
    for i in range(acc.shape[0]):
        acc[i] = 0.0
    acc[A_CLEAR] = np.inf


def set_segment_line(acc: np.ndarray, start: Sequence[float], target: Sequence[float]) -> None:
    """Tell the accumulator the segment's straight line (for ``path_deviation``)."""
    dx, dy = float(target[0]) - float(start[0]), float(target[1]) - float(start[1])
    L = math.hypot(dx, dy)
    acc[A_LX], acc[A_LY] = (dx / L, dy / L) if L > 0.0 else (0.0, 0.0)


@njit(cache=True)
def _accumulate_obstacles(acc, clear, adjustments):
    """A step's obstacle figures: the least clearance so far and the elbows the retina moved.

    acc             float64[ACC_SIZE]  the segment's accumulator
    clear           float          this step's clearance (lu)
    adjustments     int            K adjustments of this step
    """
    if clear < acc[A_CLEAR]:
        acc[A_CLEAR] = clear
    if clear < 0.0:
        acc[A_CONTACT] += 1.0
    acc[A_KADJ] += adjustments


@njit(cache=True)
def _count_code(acc, code):
    """Count one failure ``code`` (a CODE_* above) in ``acc``; CODE_OK and unknown codes are not counted."""
    if 0 < code < N_CODES:
        acc[A_CODES + code] += 1.0


@njit(cache=True)
def _accumulate_step(acc, theta_new, dtheta, sx, sy, dx, dy, heuristic, kv, x, prev_x, inv_q, C):
    """Add one executed step to the accumulator.

    acc        float64[ACC_SIZE]  the segment's accumulator (new_accumulator), updated in place
    theta_new  float64[n]  posture after the step (rad)
    dtheta     float64[n]  joint change of the step (rad)
    sx, sy     float       hand step (lu)
    dx, dy     float       desired unit hand direction of the step
    heuristic  bool        the move came from a heuristic
    kv         float64[n-1]  the K vector of eq. 4.7
    x          float64[n+2]  the step's (desired-context) CMAC input (direction, posture)
    prev_x     float64[n+2]  the previous step's x (for the slew rate); overwritten with x
    inv_q      float64[n+2]  1 / the LTM's quantization per input (codons per unit)
    C          int         the LTM's generalization (layers)
    """
    n = theta_new.shape[0]
    acc[A_STEPS] += 1.0
    if heuristic:
        acc[A_HEUR] += 1.0
    post = 0.0
    for i in range(1, n - 1):
        f = (kv[i - 1] * theta_new[i] - kv[i] * theta_new[i + 1]) * RAD2DEG
        post += f * f
    acc[A_POST] += post
    je = 0.0
    for i in range(n):
        dd = dtheta[i] * RAD2DEG
        je += dd * dd
    acc[A_JOINT] += je
    acc[A_HAND] += abs(sx * dy - sy * dx)
    acc[A_PX] += sx
    acc[A_PY] += sy
    dev = abs(acc[A_PX] * acc[A_LY] - acc[A_PY] * acc[A_LX])
    if dev > acc[A_DEV]:
        acc[A_DEV] = dev
    acc[A_STEPLEN] += np.sqrt(sx * sx + sy * sy)
    if acc[A_HAS_PREV] > 0.0:
        s = 0.0
        for i in range(x.shape[0]):
            s += abs(x[i] - prev_x[i]) * inv_q[i]
        s = s / C * 100.0
        if s > acc[A_SLEW]:
            acc[A_SLEW] = s
    for i in range(x.shape[0]):
        prev_x[i] = x[i]
    acc[A_HAS_PREV] = 1.0


@dataclass
class SegmentMetrics:
    """One CSV row: the metrics of one path segment."""

    segment: int
    target_index: int
    target_x: float
    target_y: float
    completed: bool
    steps: int
    pathlength: float
    postural_error: float
    joint_effort: float
    hand_effort: float
    step_size: float
    heuristic_density: float
    heuristic_steps: int
    slew_rate: float
    memory_vectors: int
    memory_fraction: float
    no_move_steps: int
    clearance: float
    contact_steps: int
    k_adjustments: int
    failure_codes: str
    wall_time_s: float
    path_deviation: float = 0.0   # largest distance of the hand from the straight start-target line / its length

    @classmethod
    def from_accumulator(cls, acc: np.ndarray, *, segment: int, target_index: int, target: Sequence[float],
                         completed: bool, pathlength: float, memory_vectors: int, memory_fraction: float,
                         wall_time_s: float) -> "SegmentMetrics":
        L = max(float(pathlength), 1e-9)
        codes = {c: int(acc[A_CODES + c]) for c in range(1, N_CODES) if acc[A_CODES + c] > 0}
        return cls(
            segment=segment, target_index=target_index, target_x=float(target[0]), target_y=float(target[1]),
            completed=bool(completed), steps=int(acc[A_STEPS]), pathlength=float(pathlength),
            postural_error=math.sqrt(acc[A_POST] / L), joint_effort=math.sqrt(acc[A_JOINT] / L),
            hand_effort=acc[A_HAND] / L, step_size=acc[A_STEPS] / L, heuristic_density=acc[A_HEUR] / L,
            heuristic_steps=int(acc[A_HEUR]), slew_rate=float(acc[A_SLEW]), memory_vectors=int(memory_vectors),
            memory_fraction=float(memory_fraction), no_move_steps=int(acc[A_NOMOVE]),
            clearance=float(acc[A_CLEAR]) if np.isfinite(acc[A_CLEAR]) else float("nan"),
            contact_steps=int(acc[A_CONTACT]), k_adjustments=int(acc[A_KADJ]),
            failure_codes=" ".join(f"{c}:{k}" for c, k in codes.items()), wall_time_s=float(wall_time_s),
            path_deviation=float(acc[A_DEV]) / L)

    def as_diagnostics(self) -> dict[str, str]:
        return {k: (f"{v:.6g}" if isinstance(v, float) else str(v)) for k, v in asdict(self).items()}


CSV_FIELDS = [f.name for f in fields(SegmentMetrics)]


class MetricsWriter:
    """metrics.csv: one flushed row per SegmentMetrics (nothing lost on a crash but the row being
    written). ``append=True`` continues an existing file (a restarted PRIM resumes its run): its
    rows are read back into :attr:`rows`, and a last line cut short by a kill is dropped first."""

    def __init__(self, path: str | Path, append: bool = False):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rows: list[SegmentMetrics] = []
        if append and self.path.is_file() and self.path.stat().st_size > 0:
            _drop_partial_last_line(self.path)
            self.rows = read_metric_rows(self.path)
            self._f = open(self.path, "a", newline="")
            self._w = csv.DictWriter(self._f, fieldnames=CSV_FIELDS)
        else:
            self._f = open(self.path, "w", newline="")
            self._w = csv.DictWriter(self._f, fieldnames=CSV_FIELDS)
            self._w.writeheader()
            self._f.flush()

    def write(self, m: SegmentMetrics) -> None:
        self.rows.append(m)
        self._w.writerow(asdict(m))
        self._f.flush()

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()

    def __enter__(self) -> "MetricsWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _drop_partial_last_line(path: Path) -> None:
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with open(path, "r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)


def _field_parsers() -> dict[str, Callable[[str], object]]:
    out: dict[str, Callable[[str], object]] = {}
    for f in fields(SegmentMetrics):
        t = str(f.type)
        out[f.name] = (int if t == "int" else float if t == "float" else (lambda v: v == "True") if t == "bool"
                       else str)
    return out


def read_metric_rows(path: str | Path) -> list[SegmentMetrics]:
    """The SegmentMetrics rows of a metrics.csv; rows that do not parse (an incomplete last line
    after SIGKILL) are dropped."""
    conv = _field_parsers()
    rows = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            try:
                rows.append(SegmentMetrics(**{k: conv[k](r[k]) for k in CSV_FIELDS}))  # type: ignore[arg-type]
            except (KeyError, TypeError, ValueError):
                continue
    return rows


def read_metrics(path: str | Path) -> list[dict[str, float]]:
    """The rows of a metrics.csv as {column: float} (booleans 0/1; ``failure_codes`` left out)."""
    return [{k: float(v) for k, v in asdict(r).items() if k != "failure_codes"} for r in read_metric_rows(path)]


def summarize(rows: Iterable[SegmentMetrics], *, memory_vectors: int, memory_fraction: float, wall_time_s: float,
              total_steps: int, window: int = 100) -> dict[str, float | int]:
    """The learning summary (``summary.json``; also printed by ``artforms run``)."""
    rows = list(rows)
    last = rows[-window:]

    def mean(attr: str) -> float:
        return float(np.mean([getattr(r, attr) for r in last])) if last else float("nan")

    return {
        "segments": len(rows),
        "completed_segments": sum(1 for r in rows if r.completed),
        "memory_vectors": int(memory_vectors),
        "memory_fraction": float(memory_fraction),
        "heuristic_steps_last_100": int(sum(r.heuristic_steps for r in last)),
        "heuristic_density_last_100": mean("heuristic_density"),
        "postural_error_last_100": mean("postural_error"),
        "hand_effort_last_100": mean("hand_effort"),
        "joint_effort_last_100": mean("joint_effort"),
        "step_size_last_100": mean("step_size"),
        "slew_rate_last_100": mean("slew_rate"),
        "total_steps": int(total_steps),
        "steps_per_second": float(total_steps / wall_time_s) if wall_time_s > 0 else float("nan"),
        "wall_time_s": float(wall_time_s),
    }


def summary_lines(summary: dict) -> list[str]:
    """The learning summary (:func:`summarize`) as a short table for a terminal; the whole of it
    is summary.json (``--json`` prints that)."""
    def f(key: str, fmt: str) -> str:
        v = summary.get(key)
        return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)

    rows = [("segments completed", f"{f('completed_segments', 'd')} of {f('segments', 'd')}"),
            ("memory vectors", f"{f('memory_vectors', 'd')} ({f('memory_fraction', '.1%')} of the memory)"),
            ("heuristic steps, last 100 segments", f("heuristic_steps_last_100", "d")),
            ("postural error, last 100 (deg)", f("postural_error_last_100", ".2f")),
            ("slew rate, last 100 (%)", f("slew_rate_last_100", ".1f")),
            ("hand effort, last 100", f("hand_effort_last_100", ".3f")),
            ("planning steps", f"{f('total_steps', 'd')} at {f('steps_per_second', ',.0f')} steps/s")]
    w = max(len(k) for k, _ in rows)
    return [f"{k:<{w}}  {v}" for k, v in rows]


def write_summary(path: str | Path, summary: dict) -> None:
    """summary.json, atomically (temp file + rename)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    tmp.replace(path)
