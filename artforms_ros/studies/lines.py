"""`artforms lines`: what an arm's stops allow along each straight line of its task, before
anything is learned.

For every line the task asks the hand to follow (a chained task: home to the first target, then
each target to the next and the last back to the first; a reaching task: home to each target),
at points a hand step apart (``step_length``): the share of the points some posture within the
stops reaches (``PlanarArm.reachable_many``), whether one route of postures follows the whole
line without leaving it (``constraints.attainable_floor``: start postures spread over the stop
box, each brought onto the line's start and carried along it), the largest share of the line a
route held from the start, the least postural error density (eq. 4.8, at the configuration's hand
step: the units of a run's `postural_error`, ``constraints.floor_density``) with which the hand
can be held on the line (each point's best route: the floor the robustness suites judge the
posture against) and that of the best single route. A line that no route follows is one a planner that
keeps its hand on the line may be unable to follow: the planner completes it by a detour or a
reconfiguration (heuristic steps, the hand off the line) on every pass (docs/robustness.md,
"What the hard-segment failures are"); a line whose floor is above the postural bound of
"converged" (``criteria.postural_bound``) is one along which the constraint cannot be held.
A local search, not a proof: a better route may exist. ROS-free.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.config import Config
from artforms_ros.core.constraints import attainable_floor, floor_density, line_points
from artforms_ros.core.errors import TargetError
from artforms_ros.core.paths import write_text_atomic
from artforms_ros.studies.criteria import postural_bound

__all__ = ["LineReport", "task_lines", "line_reports", "write_line_reports", "report_table", "START_POSTURES"]

#: start postures tried per line (as the robustness suites' floors)
START_POSTURES = 16


@dataclass(frozen=True)
class LineReport:
    """What the stops allow along one line of the task."""

    line: str                   # "home -> 0", "0 -> 1", ... (target indices of the configuration)
    start: tuple[float, float]  # lu
    target: tuple[float, float]
    length: float               # lu
    reachable: float            # share of its points some posture within the stops reaches
    followed: bool              # one route of the ones tried follows the whole line
    held: float                 # the largest share of the line one route held from its start
    floor_deg: float            # least postural error density holding the hand on it (each point's best route;
                                # eq. 4.8's density at the configuration's hand step, as a run's postural error)
    route_deg: float            # that of the best route that follows it all (inf: none does)


def task_lines(cfg: Config, arm: PlanarArm) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The lines the configured task asks the hand to follow, in the order a first pass takes
    them: (label, start, target). Chained (``restart_mode`` 1): home to target 0, i - 1 to i,
    the last back to 0 (every later pass); otherwise home to each target."""
    targets = [np.asarray(t, dtype=np.float64) for t in cfg["targets"]]
    if not targets:
        raise TargetError("the configuration has no targets: give `targets` or `target_file_name`")
    home = arm.hand(np.radians(np.asarray(cfg["home_posture_deg"], dtype=np.float64)))
    if cfg["restart_mode"] != 1:
        return [(f"home -> {i}", home, t) for i, t in enumerate(targets)]
    out = [("home -> 0", home, targets[0])]
    out += [(f"{i - 1} -> {i}", targets[i - 1], targets[i]) for i in range(1, len(targets))]
    if len(targets) > 1:
        out.append((f"{len(targets) - 1} -> 0", targets[-1], targets[0]))
    return out


def line_reports(cfg: Config, starts: int = START_POSTURES) -> list[LineReport]:
    """One :class:`LineReport` per line of the task (:func:`task_lines`), points a hand step apart."""
    arm = PlanarArm.from_config(cfg)
    kv = np.asarray(cfg["kv"], dtype=np.float64)
    spacing = float(cfg["step_length"])
    out = []
    for label, a, b in task_lines(cfg, arm):
        pts = line_points(a, b, spacing)
        reach = float(np.mean(arm.reachable_many(pts)))
        if reach < 1.0:       # a point no posture reaches: nothing to follow there
            fl = None
        else:
            fl = attainable_floor(arm, a, b, kv, spacing=spacing, branches=starts)
        out.append(LineReport(line=label, start=(float(a[0]), float(a[1])), target=(float(b[0]), float(b[1])),
                              length=float(np.hypot(*(b - a))), reachable=reach,
                              followed=bool(fl is not None and math.isfinite(fl.route)),
                              held=float(fl.held) if fl is not None else 0.0,
                              floor_deg=floor_density(fl.density, spacing) if fl is not None else math.inf,
                              route_deg=floor_density(fl.route, spacing) if fl is not None else math.inf))
    return out


def report_table(reports: Sequence[LineReport], n: int, starts: int = START_POSTURES) -> list[str]:
    """The reports as aligned text lines, with a closing summary."""
    bound = postural_bound(n)
    lines = [f"{'line':<10}{'length':>8}{'reachable':>11}{'followed':>10}{'held':>7}{'floor (deg)':>13}"
             f"{'one route (deg)':>17}"]
    for r in reports:
        lines.append(f"{r.line:<10}{r.length:>8.2f}{r.reachable:>11.2f}{'yes' if r.followed else 'no':>10}"
                     f"{r.held:>7.2f}{_deg(r.floor_deg):>13}{_deg(r.route_deg):>17}")
    k = len(reports)
    unreach = [r.line for r in reports if r.reachable < 1.0]
    lost = [r.line for r in reports if r.reachable >= 1.0 and not r.followed]
    above = [r.line for r in reports if r.followed and r.route_deg > bound]
    lines.append("")
    lines.append(f"{k - len(unreach) - len(lost)} of {k} lines are followed by one route of the {starts} start "
                 f"postures tried")
    if unreach:
        lines.append(f"  not every point reachable within the stops: {', '.join(unreach)} (no planner reaches them)")
    if lost:
        lines.append(f"  no route found follows: {', '.join(lost)} (a planner that keeps the hand on the line may not "
                     "follow them: expect detours or reconfigurations there, heuristic steps and the hand off the line)")
    if above:
        lines.append(f"  followed, but above the postural bound of converged ({bound:.2f} deg): {', '.join(above)} "
                     "(the curvate constraint cannot be held there; the suites judge the posture against the floor)")
    return lines


def _deg(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{v:.2f}"


def write_line_reports(reports: Sequence[LineReport], out_dir: str | os.PathLike, cfg: Config) -> list[Path]:
    """``lines.csv``, ``lines.json`` and ``lines.png`` (the task's lines over the arm at home, each
    coloured by what the stops allow) in ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = [asdict(r) for r in reports]
    csv_path, json_path, png_path = out / "lines.csv", out / "lines.json", out / "lines.png"
    text = io.StringIO()
    w = csv.DictWriter(text, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: (" ".join(f"{x:g}" for x in v) if isinstance(v, tuple) else v) for k, v in row.items()})
    write_text_atomic(csv_path, text.getvalue())
    write_text_atomic(json_path, json.dumps([{k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                                              for k, v in row.items()} for row in rows], indent=2) + "\n")
    _plot(reports, cfg, png_path)
    return [csv_path, json_path, png_path]


def _plot(reports: Sequence[LineReport], cfg: Config, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    arm = PlanarArm.from_config(cfg)
    bound = postural_bound(cfg.n)
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    pts = arm.positions(np.radians(np.asarray(cfg["home_posture_deg"], dtype=np.float64)))
    ax.plot(pts[:, 0], pts[:, 1], "-o", color="0.55", lw=2, ms=3, label="arm at home")
    ax.add_patch(plt.Circle((0.0, 0.0), arm.reach, fill=False, ls=":", color="0.7"))
    kinds = {"followed": ("tab:green", "-"), "followed, above the postural bound": ("tab:orange", "-"),
             "no route found": ("tab:red", "--"), "not reachable": ("k", ":")}
    seen = set()
    for r in reports:
        kind = ("not reachable" if r.reachable < 1.0 else "no route found" if not r.followed
                else "followed, above the postural bound" if r.route_deg > bound else "followed")
        color, ls = kinds[kind]
        ax.plot([r.start[0], r.target[0]], [r.start[1], r.target[1]], ls, color=color, lw=2,
                label=None if kind in seen else kind)
        seen.add(kind)
    for i, t in enumerate(cfg["targets"]):
        ax.plot(t[0], t[1], "s", color="tab:blue", ms=5)
        ax.annotate(str(i), (t[0], t[1]), textcoords="offset points", xytext=(4, 4), fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlabel("x (lu)")
    ax.set_ylabel("y (lu)")
    ax.set_title(f"{cfg.n}-joint arm: what the stops allow along each line")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
