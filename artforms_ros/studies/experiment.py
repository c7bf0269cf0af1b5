"""In-process experiments: planner + kinematic plant + target sequence, no ROS (seed §4.4, §4.8).

``run_experiment`` writes ``metrics.csv`` (one row per path segment, flushed as it goes),
``summary.json``, the LTM (``memory.npz``) and PNG plots to the output directory.
"""

from __future__ import annotations

import logging
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from artforms_ros.core.sequencer import RESTART_HOME, RESTART_SEGMENT, Sequencer

from artforms_ros.core.cmac import CMAC
from artforms_ros.core.config import Config, kv_for_segment, require_targets
from artforms_ros.core.errors import ConfigError
from artforms_ros.core.metrics import MetricsWriter, SegmentMetrics, summarize, write_summary
from artforms_ros.core.planner import ArtformsPlanner

log = logging.getLogger("artforms.experiment")


@dataclass
class ExperimentResult:
    summary: dict
    rows: list[SegmentMetrics]
    planner: ArtformsPlanner
    first_pass: list[tuple[int, np.ndarray]] = field(default_factory=list)   # (target index, posture)
    last_pass: list[tuple[int, np.ndarray]] = field(default_factory=list)
    hand_paths_first: list[np.ndarray] = field(default_factory=list)
    end_postures: list[np.ndarray] = field(default_factory=list)   # posture at the end of every segment
    out_dir: Path | None = None
    earlier_rows: list[SegmentMetrics] = field(default_factory=list)   # a resumed run's rows before this one


def make_sequencer(cfg: Config, planner: ArtformsPlanner, segments: int) -> Sequencer:
    return Sequencer(cfg["targets"], segments=segments, chained=cfg["restart_mode"] == 1,
                     practices=cfg["practices"], target_mode=cfg["target_mode"], wander=cfg["wander"],
                     seed=cfg["seed"], reachable=lambda p: planner.arm.reachable(p))


class Progress:
    """A one-line progress bar on a TTY, a periodic log line otherwise."""

    def __init__(self, total: int, label: str, every_s: float = 5.0, stream=None):
        self.total, self.label, self.every_s = total, label, every_s
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.perf_counter()
        self.last = 0.0

    def update(self, done: int, extra: str = "") -> None:
        now = time.perf_counter()
        if done < self.total and now - self.last < (0.2 if self.tty else self.every_s):
            return
        self.last = now
        frac = done / max(self.total, 1)
        msg = f"{self.label}: {done}/{self.total} ({100 * frac:.0f}%) {now - self.t0:.1f}s {extra}"
        if self.tty:
            bar = "#" * int(30 * frac)
            self.stream.write(f"\r[{bar:<30}] {msg}")
            if done >= self.total:
                self.stream.write("\n")
        else:
            self.stream.write(msg + "\n")
        self.stream.flush()


def run_experiment(cfg: Config, *, segments: int | None = None, out_dir: str | Path | None = None,
                   ltm: CMAC | None = None, plots: bool = True, progress: bool = True, resume: bool = False,
                   on_segment: Callable[[SegmentMetrics], None] | None = None) -> ExperimentResult:
    """Run ``segments`` path segments (default ``max_passes``) in this process. With ``out_dir``
    the metrics go to its metrics.csv as they happen and the summary, the memory and the plots at
    the end. ``resume`` continues the run in ``out_dir`` (as ``artforms run --resume``): its
    memory.npz is loaded (unless ``ltm`` is given), its metrics.csv is appended to, the new
    segments are numbered on from its rows, and the summary covers all of them; the targets start
    again from the first and the arm from home."""
    segments = int(cfg["max_passes"] if segments is None else segments)
    if segments < 1:
        raise ConfigError(f"segments must be >= 1, got {segments}")
    require_targets(cfg, "experiment")
    out = Path(out_dir) if out_dir else None
    if resume and out is None:
        raise ConfigError("resume needs the output directory of the run to continue (out_dir)")
    if resume and ltm is None and (out / "memory.npz").is_file():
        planner = ArtformsPlanner.from_memory(cfg, out / "memory.npz")   # its K field and arrival goals too
    else:
        planner = ArtformsPlanner(cfg, ltm=ltm)
    seq = make_sequencer(cfg, planner, segments)
    for s in seq.skipped:
        log.warning("target %d at (%.2f, %.2f) skipped: %s", s.target_index, *s.target, s.reason)
    writer = MetricsWriter(out / "metrics.csv", append=resume) if out else None
    earlier = list(writer.rows) if writer else []
    first = earlier[-1].segment + 1 if earlier else 0
    prog = Progress(segments, "experiment") if progress else None
    theta = planner.home.copy()
    seg_start_theta = theta.copy()
    rows: list[SegmentMetrics] = []
    result = ExperimentResult(summary={}, rows=rows, planner=planner, out_dir=out)
    n_active = len(cfg["targets"]) - len(seq.skipped)
    t_run = time.perf_counter()
    failed = False
    try:
        for plan in seq:
            if cfg["kv_schedule"]:
                planner.kv[:] = kv_for_segment(cfg, plan.segment)
            if plan.segment == cfg["obstacle_onset"]:
                for ob in cfg["obstacles"]:
                    planner.add_obstacle(ob)
            if plan.restart == RESTART_HOME or (failed and cfg["home_after_failure"]):
                theta = planner.arm.clamp(planner.home)
            elif plan.restart == RESTART_SEGMENT:
                theta = seg_start_theta.copy()
            seg_start_theta = theta.copy()
            hand0 = planner.arm.hand(theta)
            planner.begin_segment(hand0, plan.target, theta)
            t0 = time.perf_counter()
            trace_first = plan.pass_index == 0 and plan.practice == 0
            if trace_first:
                path = [hand0]
                done, steps = _traced_segment(planner, theta, plan.target, path)
                result.hand_paths_first.append(np.array(path))
            else:
                done, steps = planner.run_kinematic_segment(theta, plan.target)
            m = planner.end_segment(done, segment=first + plan.segment, target_index=plan.target_index,
                                    wall_time_s=time.perf_counter() - t0)
            rows.append(m)
            failed = not done
            result.end_postures.append(theta.copy())
            if writer:
                writer.write(m)
            if on_segment:
                on_segment(m)
            if plan.practice == 0:
                if plan.pass_index == 0:
                    result.first_pass.append((plan.target_index, theta.copy()))
                if plan.segment >= segments - n_active * cfg["practices"]:
                    result.last_pass.append((plan.target_index, theta.copy()))
            if prog:
                prog.update(plan.segment + 1, f"U={m.memory_vectors} heur={m.heuristic_steps}")
    finally:
        if writer:
            writer.close()
    wall = time.perf_counter() - t_run
    result.earlier_rows = earlier
    result.summary = summarize(earlier + rows, memory_vectors=planner.ltm.memory_vectors(),
                               memory_fraction=planner.ltm.memory_fraction(), wall_time_s=wall,
                               total_steps=planner.total_steps)
    if out:
        write_summary(out / "summary.json", result.summary)
        planner.save_memory(out / "memory.npz", metadata={"source": "artforms experiment",
                                                          "segments": len(earlier) + len(rows)})
        if plots:
            from artforms_ros.studies.plots import plot_metrics, plot_postures
            plot_metrics(earlier + rows, out / "metrics.png", title=f"{cfg.n}-joint ARTFORMS run")
            if cfg["draw_at_target"]:
                plot_postures(planner.arm, cfg["targets"], result, out / "postures.png",
                              home=planner.home)
    return result


def _traced_segment(planner: ArtformsPlanner, theta: np.ndarray, target, path: list) -> tuple[bool, int]:
    """Run a segment one step at a time so the hand path can be drawn (first pass only)."""
    done = False
    steps = 0
    # settling steps (arrival_settle) come first and are not the segment's max_steps_per_segment
    max_steps = planner.cfg["max_steps_per_segment"] + (planner.cfg["arrival_settle"] if planner.settling else 0)
    while steps < max_steps:
        steps_before = planner.total_steps
        d, s = planner.run_kinematic_segment(theta, target, max_steps=1)
        path.append(planner.arm.hand(theta))
        steps += max(s, 1)
        if d or planner.reached(planner.arm.hand(theta)):
            done = True
            break
        if planner.total_steps == steps_before and s == 0:
            break
    return done, steps


def record_passes(planner: ArtformsPlanner, theta: np.ndarray, targets, bag_path: str | Path, *, passes: int = 1,
                  start_index: int = 0, dt: float = 0.02, joint_names=None, train: bool = True) -> dict:
    """Run ``passes`` chained passes round ``targets`` from ``theta`` and record the arm's motion
    to a rosbag2/MCAP bag (``joint_states`` + ``hand_position``, one sample per step, ``dt``
    seconds apart), as the seed recorded "a set of chained trajectory moves" for playback
    (§4.8.10.1). ``theta`` is updated in place. With ``train=False`` the LTM is not changed
    (the moves still come from it)."""
    from artforms_ros.bags import BagWriter, joint_state, point

    names = list(joint_names or [f"joint_{i + 1}" for i in range(planner.num_joints)])
    saved = None if train else (planner.ltm.weights.copy(), planner.ltm.counts.copy())
    t_ns = 0
    samples = 0
    with BagWriter(bag_path, {"joint_states": ("sensor_msgs/msg/JointState", "sensor_data"),
                              "hand_position": ("geometry_msgs/msg/Point", "sensor_data")}) as bag:
        def write(th: np.ndarray) -> None:
            nonlocal t_ns, samples
            h = planner.arm.hand(th)
            bag.write_msg("joint_states", t_ns, joint_state(names, th, stamp_ns=t_ns))
            bag.write_msg("hand_position", t_ns, point(float(h[0]), float(h[1]), 0.0))
            t_ns += int(dt * 1e9)
            samples += 1

        write(theta)
        for p in range(passes):
            for k in range(len(targets)):
                tgt = targets[(start_index + k) % len(targets)]
                planner.begin_segment(planner.arm.hand(theta), tgt)
                for _ in range(planner.cfg["max_steps_per_segment"]):
                    done, steps = planner.run_kinematic_segment(theta, tgt, max_steps=1)
                    if steps:
                        write(theta)
                    if done or steps == 0:
                        break
    if saved is not None:
        planner.ltm.weights[:], planner.ltm.counts[:] = saved
    return {"samples": samples, "bag": str(bag_path)}
