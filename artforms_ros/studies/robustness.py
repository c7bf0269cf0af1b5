"""`artforms robustness`: does learning hold on arms nobody tuned? (docs/robustness.md)

Two families: ``curvate`` (below), whose tasks let the curvate posture be held along every line,
and ``user`` (:func:`generate_user_suite`), arms and tasks as a user brings them, judged against
the posture each line allows (``constraints.attainable_floor``).

A suite of arms and tasks is generated from one seed: for every n in ``JOINTS`` some arms with
random link lengths (longest / shortest <= 3, total reach ``REACH``) and random joint stops,
each with two tasks, 8 chained targets and 40 chained targets with wander, drawn inside the
stop-aware reachable region on straight lines along which the postural constraint can be held,
each run with several seeds (the seed drives the CMAC hash tables and every other random
source). Every arm's configuration follows from n alone by
:func:`derived_config` (the general rule below); nothing is tuned per arm. Each run is judged
by :mod:`artforms_ros.studies.criteria` (converged, stable).

Cells run in parallel processes; each finished cell leaves ``cells/<id>/result.json``, so a
run resumed into the same ``--out`` skips it. Outputs: ``results.csv`` (one row per run),
``suite.json`` (the generated arms and targets), ``fraction_vs_n.png``, ``report.md``.
"""

from __future__ import annotations

import csv
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.arm_config import MIN_HOP, derived_config, draw_targets
from artforms_ros.core.config import make_config
from artforms_ros.core.constraints import attainable_floor, floor_density, line_floor
from artforms_ros.studies.criteria import postural_bound
from artforms_ros.core.paths import write_text_atomic

JOINTS = (3, 4, 5, 6, 7, 9, 12, 20)
REACH = 36.0               # lu, the shipped arms' reach
LINK_RATIO = 3.0           # longest / shortest link at most this
TASKS = ("chained8", "wander40")
WANDER = 0.05              # wander radius as a fraction of the reach
MIN_RADIUS = 0.25         # targets at least this fraction of the reach from the base
TARGET_STOP_MARGIN_DEG = 5.0
MAX_TURN_DEG = 300.0       # a curvate target posture turns the chain by at most this in total
FLOOR_FRACTION = 0.25      # along every line the constraint can be held to this fraction of the postural bound


@dataclass(frozen=True)
class GeneratedArm:
    arm_id: str
    n: int
    links: list[float]
    min_deg: list[float]
    max_deg: list[float]
    home_deg: list[float]
    targets: dict[str, list[list[float]]]   # task -> targets
    # task -> per target, the postural error density attainable along the line to it
    # (constraints.attainable_floor; the user family's posture is judged against it)
    floors: dict[str, list[float]] = field(default_factory=dict)
    # task -> per target, whether some route followed the line to it without leaving it
    continuous: dict[str, list[bool]] = field(default_factory=dict)


def _curvate_band(arm: PlanarArm) -> tuple[float, float, float, float]:
    """(base lo, base hi, bend lo, bend hi) in rad: the base angles and the common non-base
    angle of curvate (equal-angle) postures the targets are drawn from: inside the stops the
    reachability check uses (ratchet stops included) by TARGET_STOP_MARGIN_DEG, turning the
    chain by at most MAX_TURN_DEG in total and never straight (<= 175 deg)."""
    lo, hi = arm.reach_limits()
    m = math.radians(TARGET_STOP_MARGIN_DEG)
    n = arm.num_joints
    b_lo = max(float(lo[1:].max()) + m, math.radians(180.0 - MAX_TURN_DEG / (n - 1)))
    b_hi = min(float(hi[1:].min()) - m, math.radians(175.0))
    return float(lo[0]) + m, float(hi[0]) - m, b_lo, b_hi


def curvate_posture(n: int, base: float, bend: float) -> np.ndarray:
    return np.array([base] + [bend] * (n - 1))


def _straight_path_inside(arm: PlanarArm, a: np.ndarray, b: np.ndarray) -> bool:
    """The planner moves the hand along the straight line from a to b: that line must keep
    MIN_RADIUS * REACH from the base and its midpoint be reachable within the stops (a segment
    whose line passes the base or leaves the workspace cannot be done by any straight-line
    planner; the seed's octagon keeps well inside). With both ends reachable and the line clear
    of the base, the midpoint stands for the rest of it."""
    d = b - a
    t = float(np.clip(-(a @ d) / max(float(d @ d), 1e-12), 0.0, 1.0))
    if np.hypot(*(a + t * d)) < MIN_RADIUS * REACH:
        return False
    return arm.reachable(a + 0.5 * d)


def _line_ok(arm: PlanarArm, theta: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """The posture at b if the curvate constraint can be held along the line a -> b from
    posture theta to within FLOOR_FRACTION of the postural bound of "converged"
    (``constraints.line_floor``), else None: the criteria ask for the posture and the straight
    line at once, and a line along which the stops forbid the posture asks for what no planner
    can give (docs/robustness.md)."""
    n = arm.num_joints
    floor, end = line_floor(arm, theta, a, b, np.asarray(derived_config(n)["kv"], dtype=np.float64))
    return end if floor <= FLOOR_FRACTION * postural_bound(n) else None


def _draw_targets(rng: np.random.Generator, arm: PlanarArm, home: np.ndarray, k: int,
                  band: tuple[float, float, float, float], tries: int = 3000,
                  restarts: int = 200) -> list[np.ndarray] | None:
    """k chained targets (module rules); a sequence that gets stuck (no admissible next target
    in ``tries`` draws) is started afresh, ``restarts`` times at most. The posture is carried
    along the sequence from home, line by line, for ``_line_ok``."""
    b0, b1, c0, c1 = band
    n = arm.num_joints
    for _ in range(restarts):
        pts: list[np.ndarray] = []
        prev = arm.hand(home)
        theta = np.asarray(home, dtype=np.float64)
        for _ in range(tries * k):
            if len(pts) == k:
                return pts
            p = arm.hand(curvate_posture(n, rng.uniform(b0, b1), rng.uniform(c0, c1)))
            if not MIN_RADIUS * REACH <= np.hypot(*p) <= 0.95 * REACH or np.hypot(*(p - prev)) < MIN_HOP * REACH:
                continue
            closing = len(pts) == k - 1
            if closing and (np.hypot(*(p - pts[0])) < MIN_HOP * REACH or not _straight_path_inside(arm, p, pts[0])):
                continue          # the chained loop closes back to the first target
            if not _straight_path_inside(arm, prev, p) or not arm.reachable(p):
                continue
            at_p = _line_ok(arm, theta, prev, p)
            if at_p is None or (closing and _line_ok(arm, at_p, p, pts[0]) is None):
                continue
            pts.append(p)
            prev, theta = p, at_p
        if len(pts) == k:
            return pts
    return None


def generate_arm(rng: np.random.Generator, n: int, arm_id: str, n_targets: dict[str, int]) -> GeneratedArm:
    """One random arm: links U(1, LINK_RATIO) scaled to REACH; base stops [U(0, 60), U(120, 200)]
    deg, non-base stops [U(5, 60), U(190, 250)] deg (the curvate band always exists); home the
    curvate posture with base 90 deg and bends of max(150, 180 - 120 / (n - 1)) deg clipped into
    the band; targets the hand positions of random curvate postures in the band that are
    reachable within the stops, between MIN_RADIUS and 0.95 of the reach from the base and at
    least MIN_HOP * REACH from the previous target, the straight line from the previous target
    (home for the first) staying inside the workspace (``_straight_path_inside``) and letting
    the constraint be held along it (``_line_ok``)."""
    while True:
        links = rng.uniform(1.0, LINK_RATIO, n)
        links *= REACH / links.sum()
        lo = np.concatenate([[rng.uniform(0, 60)], rng.uniform(5, 60, n - 1)])
        hi = np.concatenate([[rng.uniform(120, 200)], rng.uniform(190, 250, n - 1)])
        arm = PlanarArm(links, np.radians(lo), np.radians(hi), ratchet=n >= 6)
        b0, b1, c0, c1 = _curvate_band(arm)
        if b1 > b0 and c1 > c0:
            break
    # home: a curvate posture turning the chain by 120 deg at most in total (150 deg bends up to 5
    # joints), so that the hand starts well away from the base on long arms too
    bend = math.radians(max(150.0, 180.0 - 120.0 / (n - 1)))
    home = curvate_posture(n, min(max(math.radians(90.0), b0), b1), min(max(bend, c0), c1))
    targets: dict[str, list[list[float]]] = {}
    for task, k in n_targets.items():
        pts = _draw_targets(rng, arm, home, k, (b0, b1, c0, c1))
        if pts is None:
            raise RuntimeError(f"arm {arm_id}: could not place {k} targets")   # pragma: no cover
        targets[task] = [[round(float(x), 4), round(float(y), 4)] for x, y in pts]
    return GeneratedArm(arm_id, n, [round(float(v), 4) for v in links], [round(float(v), 3) for v in lo],
                        [round(float(v), 3) for v in hi], [round(math.degrees(v), 3) for v in home], targets)


# The user family (docs/robustness.md, "The user family"): arms and tasks as a user brings them,
# nothing drawn to suit the constraint. Only what no planner could do is filtered: a target or a
# point of a line that no posture within the stops reaches.
USER_JOINTS = (3, 4, 5, 6, 8, 10, 14)
USER_TASK = "chained6"
USER_TARGETS = 6
USER_REACH = (20.0, 50.0)            # lu
USER_LINK_DECAY = (0.6, 0.95)        # human-like links: each this fraction of the one before
USER_LINK_SPREAD = 36.0              # uniform links: longest / shortest up to this
USER_BASE_STOPS = ((-20.0, 60.0), (120.0, 220.0))   # deg: [U(lo), U(hi)]
USER_JOINT_STOPS = ((20.0, 90.0), (185.0, 270.0))   # deg, every non-base joint


def _user_links(rng: np.random.Generator, n: int) -> np.ndarray:
    """Half the arms human-like (each link a fraction USER_LINK_DECAY of the one before, so a
    long chain ends in tiny links), half uniform (a short link may sit at the base)."""
    if rng.random() < 0.5:
        f = rng.uniform(*USER_LINK_DECAY, n - 1)
        links = np.concatenate([[1.0], np.cumprod(f)])
    else:
        links = rng.uniform(1.0, USER_LINK_SPREAD, n)
    return links * (rng.uniform(*USER_REACH) / links.sum())


def generate_user_arm(rng: np.random.Generator, n: int, arm_id: str, k: int = USER_TARGETS) -> GeneratedArm:
    """One arm as a user brings it (module constants USER_*): links human-like or uniform, reach
    U(USER_REACH), asymmetric stops, home a random posture inside the stops, and ``k`` chained
    targets as ``arm_config.draw_targets`` draws them for a user (random postures within the
    stops, every point of every line reachable). Nothing else is filtered. ``floors`` holds, per target,
    the postural error density attainable along the chained line to it (from the one before,
    the first from the last)."""
    cfg_ratchet = bool(derived_config(n)["ratchet"])
    while True:
        links = _user_links(rng, n)
        lo = np.concatenate([[rng.uniform(*USER_BASE_STOPS[0])], rng.uniform(*USER_JOINT_STOPS[0], n - 1)])
        hi = np.concatenate([[rng.uniform(*USER_BASE_STOPS[1])], rng.uniform(*USER_JOINT_STOPS[1], n - 1)])
        arm = PlanarArm(links, np.radians(lo), np.radians(hi), ratchet=cfg_ratchet)
        home = np.radians(rng.uniform(lo, hi))
        pts = draw_targets(arm, home, k, rng)
        if pts is not None:
            break
    targets = [[round(float(x), 4), round(float(y), 4)] for x, y in pts]
    kv = np.ones(n - 1)
    tp = [np.asarray(t) for t in targets]
    found = [attainable_floor(arm, tp[i - 1], tp[i], kv) for i in range(k)]
    return GeneratedArm(arm_id, n, [round(float(v), 4) for v in links], [round(float(v), 3) for v in lo],
                        [round(float(v), 3) for v in hi], [round(math.degrees(v), 3) for v in home],
                        {USER_TASK: targets}, {USER_TASK: [round(f.density, 3) for f in found]},
                        {USER_TASK: [bool(f.continuous) for f in found]})


def generate_user_suite(seed: int, joints: Sequence[int] = USER_JOINTS, arms_per_n: int = 7) -> list[GeneratedArm]:
    rng = np.random.default_rng([seed, 2])
    return [generate_user_arm(rng, n, f"u{n:02d}_a{k}") for n in joints for k in range(arms_per_n)]


def generate_suite(seed: int, joints: Sequence[int] = JOINTS, arms_per_n: int = 3) -> list[GeneratedArm]:
    rng = np.random.default_rng(seed)
    return [generate_arm(rng, n, f"n{n:02d}_a{k}", {"chained8": 8, "wander40": 40})
            for n in joints for k in range(arms_per_n)]


def cell_config(arm: GeneratedArm, task: str, seed: int, segments: int) -> dict[str, Any]:
    values = derived_config(arm.n, sum(arm.links))
    values.update({"linkages": arm.links, "min_joints_deg": arm.min_deg, "max_joints_deg": arm.max_deg,
                   "home_posture_deg": arm.home_deg, "targets": arm.targets[task], "seed": seed,
                   "max_passes": segments, "draw_at_target": False,
                   "wander": WANDER * REACH if task == "wander40" else 0.0})
    return values


COMPARATOR_SEGMENTS = 600   # the DLS comparator's run on a user cell; its last half is judged
LAST = 500                  # segments at the end whose completion and path deviation are reported


def run_cell(cell_id: str, values: dict[str, Any], out_dir: str, meta: dict[str, Any],
             floors: Sequence[float] | None = None) -> dict[str, Any]:
    """Run one cell in this process, judge it, write cells/<id>/result.json; returns the row.
    With ``floors`` (the user family) the posture is judged against what the lines allow, the
    fixed-bound verdict is kept beside it, and the DLS comparator runs the same task."""
    from artforms_ros.studies.baseline import run_dls_experiment
    from artforms_ros.studies.criteria import judge, postural_bound
    from artforms_ros.studies.experiment import run_experiment
    from artforms_ros.core.metrics import MetricsWriter

    d = Path(out_dir) / "cells" / cell_id
    d.mkdir(parents=True, exist_ok=True)
    cfg = make_config(values, source=f"robustness cell {cell_id}")
    write_text_atomic(d / "config.json", json.dumps({"artforms": values}, indent=1))
    t0 = time.perf_counter()
    res = run_experiment(cfg, segments=values["max_passes"], plots=False, progress=False)  # no memory.npz
    with MetricsWriter(d / "metrics.csv") as w:
        for m in res.rows:
            w.write(m)
    # the floors (RMS residuals along each line) in the units of the run's postural error: eq.
    # 4.8's density at the run's hand step (constraints.floor_density)
    fl = {i: floor_density(float(f), cfg["step_length"]) for i, f in enumerate(floors)} if floors else None
    v = judge(res.rows, cfg.n, floors=fl)
    s = res.summary
    last = res.rows[-LAST:]
    extra: dict[str, Any] = {"completed_last_500": sum(bool(r.completed) for r in last),
                             "path_deviation_last_500": round(float(np.mean([r.path_deviation for r in last])), 4)}
    if fl is not None:
        fixed = judge(res.rows, cfg.n)
        dls = run_dls_experiment(cfg, COMPARATOR_SEGMENTS)[COMPARATOR_SEGMENTS // 2:]
        # the posture against the better-founded of the two attainable figures per line: the floor
        # (what the line forces, a lower bound) or what the comparator holds there
        dls_pe = {t: float(np.mean([r.postural_error for r in dls if r.target_index == t])) for t in fl}
        vs = judge(res.rows, cfg.n, floors={t: max(fl[t], dls_pe[t]) if np.isfinite(dls_pe[t]) else fl[t]
                                            for t in fl})
        extra.update(converged_fixed_bound=fixed.converged, stable_fixed_bound=fixed.stable,
                     converged_vs_comparator=vs.converged, stable_vs_comparator=vs.stable,
                     dls_postural_by_target=" ".join(f"{dls_pe[t]:.3g}" for t in sorted(dls_pe)),
                     floors=" ".join(f"{fl[t]:.4g}" for t in sorted(fl)),
                     dls_completed=round(sum(bool(r.completed) for r in dls) / len(dls), 4),
                     dls_postural_error=round(float(np.mean([r.postural_error for r in dls])), 3))
    row = dict(meta, cell=cell_id, converged=v.converged, stable=v.stable,
               segments_to_converge=v.segments_to_converge, first_unstable_segment=v.first_unstable_segment,
               reason=v.reason, memory_vectors=s["memory_vectors"], memory_fraction=round(s["memory_fraction"], 4),
               completed=s["completed_segments"], segments=s["segments"],
               heuristic_density_last_100=s["heuristic_density_last_100"],
               postural_error_last_100=s["postural_error_last_100"], postural_bound=postural_bound(cfg.n),
               slew_rate_last_100=s["slew_rate_last_100"], hand_effort_last_100=s["hand_effort_last_100"],
               wall_time_s=round(time.perf_counter() - t0, 2), **extra)
    write_text_atomic(d / "result.json", json.dumps(row, indent=1))
    return row


RESULT_FIELDS = ("cell", "arm", "n", "task", "seed", "links", "min_joints_deg", "max_joints_deg", "converged",
                 "stable", "segments_to_converge", "first_unstable_segment", "memory_vectors", "memory_fraction",
                 "completed", "segments", "heuristic_density_last_100", "postural_error_last_100", "postural_bound",
                 "slew_rate_last_100", "hand_effort_last_100", "completed_last_500", "path_deviation_last_500",
                 "floors", "lines_followable", "converged_fixed_bound", "stable_fixed_bound", "dls_completed", "dls_postural_error",
                 "dls_postural_by_target", "converged_vs_comparator", "stable_vs_comparator",
                 "wall_time_s", "reason")


def _finished(cell: Path, values: dict[str, Any], segments: int) -> dict | None:
    """The row of a cell an earlier run into the same directory finished, if it ran ``segments``
    segments with exactly this configuration, else None: a suite generated differently (another
    seed, another generator) reuses none of it."""
    try:
        r = json.loads((cell / "result.json").read_text())
        stored = json.loads((cell / "config.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None
    same = stored == json.loads(json.dumps({"artforms": values}))
    return r if same and r.get("segments") == segments else None


FAMILIES = ("curvate", "user")
#: per family: joint counts, arms per n, tasks (docs/robustness.md)
FAMILY_DEFAULTS: dict[str, tuple[tuple[int, ...], int, tuple[str, ...]]] = {
    "curvate": (JOINTS, 3, TASKS), "user": (USER_JOINTS, 7, (USER_TASK,))}


def run_suite(out: Path, *, seed: int = 0, segments: int = 3000, joints: Sequence[int] | None = None,
              arms_per_n: int | None = None, seeds_per_arm: int = 2, tasks: Sequence[str] | None = None,
              workers: int | None = None, family: str = "curvate", overrides: dict[str, Any] | None = None,
              stream=None, scheduler: str | None = None) -> dict[str, Any]:
    """Generate the suite of ``family`` from ``seed``, run every cell not already finished in
    ``out`` and write the results, plot and report. Returns the summary. The cells run on a Dask
    cluster (``studies.cluster``): an embedded one of ``workers`` processes, or the scheduler at
    ``scheduler`` (its workers write into ``out``, so they must see that directory). ``overrides``
    (configuration keys) are applied over every cell's configuration: a planner variant measured
    on the same arms and tasks."""
    if family not in FAMILIES:
        raise ValueError(f"family must be one of {FAMILIES}, got {family!r}")
    dj, da, dt = FAMILY_DEFAULTS[family]
    joints, arms_per_n, tasks = joints or dj, arms_per_n or da, tasks or dt
    stream = stream or sys.stderr
    out.mkdir(parents=True, exist_ok=True)
    how = ("every line is checked: constraints.line_floor" if family == "curvate"
           else "every line point reachable; the attainable posture along each line: constraints.attainable_floor")
    stream.write(f"[robustness] drawing {len(joints) * arms_per_n} {family} arms and their targets from seed {seed} "
                 f"({how})\n")
    stream.flush()
    arms = (generate_suite(seed, joints, arms_per_n) if family == "curvate"
            else generate_user_suite(seed, joints, arms_per_n))
    write_text_atomic(out / "suite.json", json.dumps({"seed": seed, "family": family,
                                                      "arms": [asdict(a) for a in arms]}, indent=1))
    seed_rng = np.random.default_rng([seed, 1])
    cells = []
    for a in arms:
        run_seeds = [int(s) for s in seed_rng.integers(0, 2**31 - 1, seeds_per_arm)]
        for task in tasks:
            for s in run_seeds:
                cid = f"{a.arm_id}_{task}_s{s}"
                meta = {"arm": a.arm_id, "n": a.n, "task": task, "seed": s, "links": " ".join(map(str, a.links)),
                        "min_joints_deg": " ".join(map(str, a.min_deg)),
                        "max_joints_deg": " ".join(map(str, a.max_deg))}
                if task in a.continuous:
                    meta["lines_followable"] = all(a.continuous[task])
                values = cell_config(a, task, s, segments)
                values.update(overrides or {})
                cells.append((cid, values, meta, a.floors.get(task)))
    if cells:
        make_config(cells[0][1], source="robustness: the generated configuration with --set")  # fails here, not in a worker
    rows: dict[str, dict] = {}
    todo = []
    for cid, values, meta, floors in cells:
        done = _finished(out / "cells" / cid, values, segments)
        if done is not None:
            rows[cid] = done
        else:
            todo.append((cid, values, meta, floors))
    total = len(cells)
    stream.write(f"[robustness] {total} runs ({len(arms)} arms x {len(tasks)} tasks x {seeds_per_arm} seeds), "
                 f"{segments} segments each; {len(rows)} already done in {out}, {len(todo)} to run\n")
    stream.flush()
    t0 = time.perf_counter()
    workers = max(1, workers or os.cpu_count() or 1)
    if todo:
        from artforms_ros.studies.cluster import run_on_dask

        jobs = [(cid, (cid, values, str(out.resolve()), meta, floors)) for cid, values, meta, floors in todo]
        for _, r in run_on_dask(jobs, run_cell, workers=workers, scheduler=scheduler, key_prefix="artforms-robustness"):
            rows[r["cell"]] = r
            state = ("stable" if r["stable"] else "converged, unstable" if r["converged"] else "not converged")
            stream.write(f"[robustness] {len(rows)}/{total} ({time.perf_counter() - t0:.0f}s) {r['cell']}: "
                         f"{state}" + (f" at {r['segments_to_converge']}" if r["converged"] else "") + "\n")
            stream.flush()
    ordered = [rows[cid] for cid, _, _, _ in cells]
    return write_outputs(out, ordered, seed=seed, segments=segments, family=family)


def summarize_rows(rows: Sequence[dict]) -> dict[str, Any]:
    conv = [r for r in rows if r["converged"]]
    stab = [r for r in rows if r["stable"]]
    per_n: dict[int, dict[str, float]] = {}
    for n in sorted({int(r["n"]) for r in rows}):
        rn = [r for r in rows if int(r["n"]) == n]
        per_n[n] = {"runs": len(rn), "converged": sum(r["converged"] for r in rn) / len(rn),
                    "stable": sum(r["stable"] for r in rn) / len(rn)}
        if "stable_fixed_bound" in rn[0]:
            per_n[n]["stable_fixed_bound"] = sum(r["stable_fixed_bound"] for r in rn) / len(rn)
            per_n[n]["stable_vs_comparator"] = sum(bool(r.get("stable_vs_comparator")) for r in rn) / len(rn)
            per_n[n]["comparator_completes"] = sum(r["dls_completed"] >= 1.0 for r in rn)
            per_n[n]["all_completed_where_comparator_does"] = sum(
                r["completed_last_500"] == min(LAST, r["segments"]) for r in rn if r["dls_completed"] >= 1.0)
    extra: dict[str, Any] = {}
    if rows and "stable_fixed_bound" in rows[0]:
        comp = [r for r in rows if r["dls_completed"] >= 1.0]
        fol = [r for r in rows if r.get("lines_followable", True)]
        extra = {"fraction_stable_fixed_bound": sum(r["stable_fixed_bound"] for r in rows) / len(rows),
                 "fraction_stable_vs_comparator": sum(bool(r.get("stable_vs_comparator")) for r in rows) / len(rows),
                 "followable_runs": len(fol),
                 "fraction_stable_followable": sum(r["stable"] for r in fol) / len(fol) if fol else float("nan"),
                 "comparator_completes": len(comp),
                 "all_completed_where_comparator_does": sum(r["completed_last_500"] == min(LAST, r["segments"])
                                                            for r in comp)}
    return {"runs": len(rows), "arms": len({r["arm"] for r in rows}), **extra,
            "fraction_converged": len(conv) / len(rows) if rows else float("nan"),
            "fraction_stable": len(stab) / len(rows) if rows else float("nan"),
            "median_segments_to_converge": float(np.median([r["segments_to_converge"] for r in conv])) if conv else None,
            "median_memory_vectors": float(np.median([r["memory_vectors"] for r in rows])) if rows else None,
            "per_n": per_n}


def write_outputs(out: Path, rows: Sequence[dict], *, seed: int, segments: int, family: str = "curvate") -> dict[str, Any]:
    with open(out / "results.csv.tmp", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=RESULT_FIELDS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)
    os.replace(out / "results.csv.tmp", out / "results.csv")
    summary = summarize_rows(rows)
    summary.update(seed=seed, segments=segments, family=family)
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=1, default=str))
    _plot_fraction(summary, out / "fraction_vs_n.png")
    write_text_atomic(out / "report.md", "\n".join(report_lines(summary, rows, out)) + "\n")
    return summary


def _plot_fraction(summary: dict, path: Path) -> None:
    from artforms_ros.studies.plots import plot_curves

    ns = sorted(summary["per_n"])
    plot_curves(ns, {"converged": [summary["per_n"][n]["converged"] for n in ns],
                     "converged and stable": [summary["per_n"][n]["stable"] for n in ns]},
                path, "joints n", "fraction of runs", f"robustness suite: {summary['runs']} runs, "
                f"{summary['segments']} segments each")


def report_lines(summary: dict, rows: Sequence[dict], out: Path, heading: str = "#") -> list[str]:
    med = summary["median_segments_to_converge"]
    family = summary.get("family", "curvate")
    user = family == "user"
    what = ("arms and tasks as a user brings them (no line rule; the posture judged against what each line "
            "allows)" if user else "generated arms nobody tuned")
    lines = [f"{heading} Robustness suite ({family} family): {what}", "",
             f"`artforms robustness --family {family} --seed {summary['seed']} --segments {summary['segments']}`: "
             f"{summary['runs']} runs on {summary['arms']} generated arms (criteria: docs/robustness.md).", "",
             f"- converged: **{summary['fraction_converged']:.1%}**; converged and stable: "
             f"**{summary['fraction_stable']:.1%}**",
             f"- median segments to converge (converged runs): {med if med is not None else 'n/a'}",
             f"- median memory vectors at the end: {summary['median_memory_vectors']}"]
    if user:
        lines += [f"- converged and stable with the fixed postural bound instead of the attainable one: "
                  f"{summary['fraction_stable_fixed_bound']:.1%}",
                  f"- converged and stable with the posture judged against the larger of the floor and the DLS "
                  f"comparator's own postural error on each line (what a model-based planner holds there): "
                  f"{summary['fraction_stable_vs_comparator']:.1%}",
                  f"- the DLS comparator completes every segment of its last {COMPARATOR_SEGMENTS // 2} in "
                  f"{summary['comparator_completes']} runs; of those the planner completes every segment of its "
                  f"last {LAST} in {summary['all_completed_where_comparator_does']}",
                  f"- runs whose every line some route of `attainable_floor` follows without leaving it: "
                  f"{summary['followable_runs']}; converged and stable among them: "
                  f"{summary['fraction_stable_followable']:.1%}"]
    lines += ["", "| n | runs | converged | converged and stable |" + (" stable (fixed bound) | stable (posture "
              "vs the comparator) | comparator completes | planner completes there |" if user else ""),
              "|---|---|---|---|" + ("---|---|---|---|" if user else "")]
    for n, v in summary["per_n"].items():
        row = f"| {n} | {v['runs']} | {v['converged']:.2f} | {v['stable']:.2f} |"
        if user:
            row += (f" {v['stable_fixed_bound']:.2f} | {v.get('stable_vs_comparator', float('nan')):.2f} | "
                    f"{v['comparator_completes']} | "
                    f"{v['all_completed_where_comparator_does']} |")
        lines.append(row)
    lines += ["", "| run | converged | stable | segments to converge | memory | postural error (last 100) | "
              "slew % (last 100) | heuristic density (last 100) |" + (" completed (last 500) | path deviation "
              "(last 500) | floors | DLS completed |" if user else "") + " why not |",
              "|---|---|---|---|---|---|---|---|" + ("---|---|---|---|" if user else "") + "---|"]
    for r in rows:
        line = (f"| {r['cell']} | {int(bool(r['converged']))} | {int(bool(r['stable']))} | "
                f"{r['segments_to_converge'] or ''} | {r['memory_vectors']} | {r['postural_error_last_100']:.2f} | "
                f"{r['slew_rate_last_100']:.1f} | {r['heuristic_density_last_100']:.4f} |")
        if user:
            line += (f" {r['completed_last_500']} | {r['path_deviation_last_500']:.3f} | {r['floors']} | "
                     f"{r['dls_completed']:.2f} |")
        lines.append(line + f" {r['reason']} |")
    lines += ["", f"Per-run metrics and configuration: `{out.name}/cells/<run>/`; table: `results.csv`; "
              "plot: `fraction_vs_n.png`.", ""]
    return lines
