"""`artforms robustness`: does learning hold on arms nobody tuned? (docs/robustness.md)

A suite of arms and tasks is generated from one seed: for every n in ``JOINTS`` some arms with
random link lengths (longest / shortest <= 3, total reach ``REACH``) and random joint stops,
each with two tasks, 8 chained targets and 40 chained targets with wander, drawn inside the
stop-aware reachable region on straight lines along which the postural constraint can be held,
each run with several seeds (the seed drives the CMAC hash tables and every other random
source). Every arm's configuration follows from n alone by
:func:`derived_config` (the general rule below); nothing is tuned per arm. Each run is judged
by :mod:`artforms_ros.criteria` (converged, stable).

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
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .arm import PlanarArm
from .config import make_config
from .constraints import line_floor
from .criteria import postural_bound

JOINTS = (3, 4, 5, 6, 7, 9, 12, 20)
REACH = 36.0               # lu, the shipped arms' reach
LINK_RATIO = 3.0           # longest / shortest link at most this
TASKS = ("chained8", "wander40")
WANDER = 0.05              # wander radius as a fraction of the reach
MIN_RADIUS = 0.25         # targets at least this fraction of the reach from the base
MIN_HOP = 0.2              # consecutive targets at least this fraction of the reach apart
TARGET_STOP_MARGIN_DEG = 5.0
MAX_TURN_DEG = 300.0       # a curvate target posture turns the chain by at most this in total
FLOOR_FRACTION = 0.25      # along every line the constraint can be held to this fraction of the postural bound


def derived_config(n: int) -> dict[str, Any]:
    """The general rule: the planner parameters of an n-joint arm, from n only (the shipped
    configurations are close to it): C = 64 up to 4 joints, 128 beyond; memory
    M = max(20000, 5000 n); the critics' outer cone 90 deg up to 4 joints, 135 beyond; the
    ratchet from 6 joints; 300 steps per segment up to 6 joints, 600 beyond; the hand-direction
    codon q_h 0.04 up to 4 joints and 0.03 beyond (with C 128 and q_h 0.04 one receptive field
    spans 5.12 units of direction cosine, so moves for opposite hand directions share ~60 % of
    their cells; 0.03 brings that to ~48 %, docs/robustness.md); everything else the schema
    defaults (q_j 0.8 deg, eta 0.5, lambda 0.5, K = 1, Berkinblitt synergy, unit hand step,
    target radius 1 lu)."""
    return {"num_joints": n, "general": 64 if n <= 4 else 128, "memsize": max(20000, 5000 * n),
            "phi_90_deg": 90.0 if n <= 4 else 135.0, "ratchet": n >= 6,
            "max_steps_per_segment": 300 if n <= 6 else 600, "quantization_hand": 0.04 if n <= 4 else 0.03,
            "quantization_joint_deg": 0.8, "kv": [1.0] * (n - 1), "constraints": 5, "restart_mode": 1}


@dataclass(frozen=True)
class GeneratedArm:
    arm_id: str
    n: int
    links: list[float]
    min_deg: list[float]
    max_deg: list[float]
    home_deg: list[float]
    targets: dict[str, list[list[float]]]   # task -> targets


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


def generate_suite(seed: int, joints: Sequence[int] = JOINTS, arms_per_n: int = 3) -> list[GeneratedArm]:
    rng = np.random.default_rng(seed)
    return [generate_arm(rng, n, f"n{n:02d}_a{k}", {"chained8": 8, "wander40": 40})
            for n in joints for k in range(arms_per_n)]


def cell_config(arm: GeneratedArm, task: str, seed: int, segments: int) -> dict[str, Any]:
    values = derived_config(arm.n)
    values.update({"linkages": arm.links, "min_joints_deg": arm.min_deg, "max_joints_deg": arm.max_deg,
                   "home_posture_deg": arm.home_deg, "targets": arm.targets[task], "seed": seed,
                   "max_passes": segments, "draw_at_target": False,
                   "wander": WANDER * REACH if task == "wander40" else 0.0})
    return values


def run_cell(cell_id: str, values: dict[str, Any], out_dir: str, meta: dict[str, Any]) -> dict[str, Any]:
    """Run one cell in this process, judge it, write cells/<id>/result.json; returns the row."""
    from .criteria import judge, postural_bound
    from .experiment import run_experiment
    from .metrics import MetricsWriter

    d = Path(out_dir) / "cells" / cell_id
    d.mkdir(parents=True, exist_ok=True)
    cfg = make_config(values, source=f"robustness cell {cell_id}")
    write_text_atomic(d / "config.json", json.dumps({"artforms": values}, indent=1))
    t0 = time.perf_counter()
    res = run_experiment(cfg, segments=values["max_passes"], plots=False, progress=False)  # no memory.npz
    with MetricsWriter(d / "metrics.csv") as w:
        for m in res.rows:
            w.write(m)
    v = judge(res.rows, cfg.n)
    s = res.summary
    row = dict(meta, cell=cell_id, converged=v.converged, stable=v.stable,
               segments_to_converge=v.segments_to_converge, first_unstable_segment=v.first_unstable_segment,
               reason=v.reason, memory_vectors=s["memory_vectors"], memory_fraction=round(s["memory_fraction"], 4),
               completed=s["completed_segments"], segments=s["segments"],
               heuristic_density_last_100=s["heuristic_density_last_100"],
               postural_error_last_100=s["postural_error_last_100"], postural_bound=postural_bound(cfg.n),
               slew_rate_last_100=s["slew_rate_last_100"], hand_effort_last_100=s["hand_effort_last_100"],
               wall_time_s=round(time.perf_counter() - t0, 2))
    write_text_atomic(d / "result.json", json.dumps(row, indent=1))
    return row


def write_text_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


RESULT_FIELDS = ("cell", "arm", "n", "task", "seed", "links", "min_joints_deg", "max_joints_deg", "converged",
                 "stable", "segments_to_converge", "first_unstable_segment", "memory_vectors", "memory_fraction",
                 "completed", "segments", "heuristic_density_last_100", "postural_error_last_100", "postural_bound",
                 "slew_rate_last_100", "hand_effort_last_100", "wall_time_s", "reason")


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


def run_suite(out: Path, *, seed: int = 0, segments: int = 3000, joints: Sequence[int] = JOINTS,
              arms_per_n: int = 3, seeds_per_arm: int = 2, tasks: Sequence[str] = TASKS, workers: int | None = None,
              stream=None) -> dict[str, Any]:
    """Generate the suite from ``seed``, run every cell not already finished in ``out`` and
    write the results, plot and report. Returns the summary."""
    stream = stream or sys.stderr
    out.mkdir(parents=True, exist_ok=True)
    stream.write(f"[robustness] drawing {len(joints) * arms_per_n} arms and their targets from seed {seed} "
                 "(every line is checked: constraints.line_floor)\n")
    stream.flush()
    arms = generate_suite(seed, joints, arms_per_n)
    write_text_atomic(out / "suite.json", json.dumps({"seed": seed, "arms": [asdict(a) for a in arms]}, indent=1))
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
                cells.append((cid, cell_config(a, task, s, segments), meta))
    rows: dict[str, dict] = {}
    todo = []
    for cid, values, meta in cells:
        done = _finished(out / "cells" / cid, values, segments)
        if done is not None:
            rows[cid] = done
        else:
            todo.append((cid, values, meta))
    total = len(cells)
    stream.write(f"[robustness] {total} runs ({len(arms)} arms x {len(tasks)} tasks x {seeds_per_arm} seeds), "
                 f"{segments} segments each; {len(rows)} already done in {out}, {len(todo)} to run\n")
    stream.flush()
    t0 = time.perf_counter()
    workers = max(1, workers or os.cpu_count() or 1)
    if todo:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futs = {pool.submit(run_cell, cid, values, str(out), meta): cid for cid, values, meta in todo}
            for k, fut in enumerate(as_completed(futs), 1):
                r = fut.result()
                rows[r["cell"]] = r
                state = ("stable" if r["stable"] else "converged, unstable" if r["converged"] else "not converged")
                stream.write(f"[robustness] {len(rows)}/{total} ({time.perf_counter() - t0:.0f}s) {r['cell']}: "
                             f"{state}" + (f" at {r['segments_to_converge']}" if r["converged"] else "") + "\n")
                stream.flush()
    ordered = [rows[cid] for cid, _, _ in cells]
    return write_outputs(out, ordered, seed=seed, segments=segments)


def summarize_rows(rows: Sequence[dict]) -> dict[str, Any]:
    conv = [r for r in rows if r["converged"]]
    stab = [r for r in rows if r["stable"]]
    per_n: dict[int, dict[str, float]] = {}
    for n in sorted({int(r["n"]) for r in rows}):
        rn = [r for r in rows if int(r["n"]) == n]
        per_n[n] = {"runs": len(rn), "converged": sum(r["converged"] for r in rn) / len(rn),
                    "stable": sum(r["stable"] for r in rn) / len(rn)}
    return {"runs": len(rows), "arms": len({r["arm"] for r in rows}),
            "fraction_converged": len(conv) / len(rows) if rows else float("nan"),
            "fraction_stable": len(stab) / len(rows) if rows else float("nan"),
            "median_segments_to_converge": float(np.median([r["segments_to_converge"] for r in conv])) if conv else None,
            "median_memory_vectors": float(np.median([r["memory_vectors"] for r in rows])) if rows else None,
            "per_n": per_n}


def write_outputs(out: Path, rows: Sequence[dict], *, seed: int, segments: int) -> dict[str, Any]:
    with open(out / "results.csv.tmp", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=RESULT_FIELDS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)
    os.replace(out / "results.csv.tmp", out / "results.csv")
    summary = summarize_rows(rows)
    summary.update(seed=seed, segments=segments)
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=1, default=str))
    _plot_fraction(summary, out / "fraction_vs_n.png")
    write_text_atomic(out / "report.md", "\n".join(report_lines(summary, rows, out)) + "\n")
    return summary


def _plot_fraction(summary: dict, path: Path) -> None:
    from .plots import plot_curves

    ns = sorted(summary["per_n"])
    plot_curves(ns, {"converged": [summary["per_n"][n]["converged"] for n in ns],
                     "converged and stable": [summary["per_n"][n]["stable"] for n in ns]},
                path, "joints n", "fraction of runs", f"robustness suite: {summary['runs']} runs, "
                f"{summary['segments']} segments each")


def report_lines(summary: dict, rows: Sequence[dict], out: Path, heading: str = "#") -> list[str]:
    med = summary["median_segments_to_converge"]
    lines = [f"{heading} Robustness suite: generated arms nobody tuned", "",
             f"`artforms robustness --seed {summary['seed']} --segments {summary['segments']}`: {summary['runs']} runs "
             f"on {summary['arms']} generated arms (criteria: docs/robustness.md).", "",
             f"- converged: **{summary['fraction_converged']:.1%}**; converged and stable: "
             f"**{summary['fraction_stable']:.1%}**",
             f"- median segments to converge (converged runs): {med if med is not None else 'n/a'}",
             f"- median memory vectors at the end: {summary['median_memory_vectors']}", "",
             "| n | runs | converged | converged and stable |", "|---|---|---|---|"]
    for n, v in summary["per_n"].items():
        lines.append(f"| {n} | {v['runs']} | {v['converged']:.2f} | {v['stable']:.2f} |")
    lines += ["", "| run | converged | stable | segments to converge | memory | postural error (last 100) | "
              "slew % (last 100) | heuristic density (last 100) | why not |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['cell']} | {int(bool(r['converged']))} | {int(bool(r['stable']))} | "
                     f"{r['segments_to_converge'] or ''} | {r['memory_vectors']} | {r['postural_error_last_100']:.2f} | "
                     f"{r['slew_rate_last_100']:.1f} | {r['heuristic_density_last_100']:.4f} | {r['reason']} |")
    lines += ["", f"Per-run metrics, configuration and memory: `{out.name}/cells/<run>/`; table: `results.csv`; "
              "plot: `fraction_vs_n.png`.", ""]
    return lines
