"""``artforms view BAG``: an animation (GIF or MP4) of the arm from any bag of the contract: the postures of
its ``joint_states`` (mapped to the planner's convention by the configuration), the hand's path
against the straight line to each target, the targets, the obstacles (from the time each is
presented) and, with a run's ``metrics.csv``, the learning curves beside it with the segment being
shown marked. ``artforms view RUN_DIR`` takes an ``artforms run`` output directory instead: its
``run.json`` names the bag, the configuration, the namespace and the joint names, and its
``metrics.csv`` gives the curves.

What is drawn comes from the bag alone (plus the configuration's links, for the arm's shape):
the arm of a real robot's bag is drawn as well as the simulator's. Frames are spread evenly over
the recorded motion (idle time left out, as playback training leaves it out)."""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from artforms_ros.core.errors import BagError, ConfigError

__all__ = ["ViewData", "ViewSource", "view_source", "view_data", "write_view"]


@dataclass(frozen=True)
class ViewSource:
    """What ``artforms view PATH`` draws from: the bag and how to read it."""

    bag: Path
    config: str                      # a configuration path or shipped name
    namespace: str | None
    joint_names: list[str] | None
    joint_states_topic: str
    metrics: Path | None
    run_dir: Path | None             # when PATH was a run's output directory


def view_source(path: str | os.PathLike, *, config: str | None = None, namespace: str | None = None,
                joint_names: Sequence[str] | None = None, joint_states_topic: str | None = None,
                metrics: str | os.PathLike | None = None) -> ViewSource:
    """``path`` as a bag, or as an ``artforms run`` output directory (it holds ``run.json``): its
    last recorded bag, its configuration, namespace, joint names and joint-states topic, and its
    ``metrics.csv``; what the caller gives wins over the directory's. OutputDirError for a
    directory that holds a run's files but no manifest (``artforms experiment`` records no bag) or
    whose runs recorded none."""
    from artforms_ros.core.errors import OutputDirError
    from artforms_ros.core.paths import DEFAULT_CONFIG
    from artforms_ros.core.run_dir import RUN_FILES, RUN_MANIFEST, read_run_manifest

    p = Path(path)
    run = p.is_dir() and ((p / RUN_MANIFEST).is_file() or any((p / f).is_file() for f in RUN_FILES))
    if not run:
        return ViewSource(p, config or DEFAULT_CONFIG, namespace, list(joint_names) if joint_names else None,
                          joint_states_topic or "joint_states", Path(metrics) if metrics else None, None)
    m = read_run_manifest(p)
    bags = [b for b in m["bags"] if b]
    if not bags:
        raise OutputDirError(f"the run in {p} recorded no bag (it ran with --no-record); nothing to draw")
    own = p / "metrics.csv"
    return ViewSource(Path(bags[-1]), config or str(m.get("config") or DEFAULT_CONFIG),
                      namespace if namespace is not None else (m.get("namespace") or None),
                      list(joint_names) if joint_names else (m.get("joint_names") or None),
                      joint_states_topic or m.get("joint_states_topic") or "joint_states",
                      Path(metrics) if metrics else (own if own.is_file() else None), p)


@dataclass
class ViewData:
    """What one animation shows, in the planner's convention and units."""

    t_s: np.ndarray          # [N] seconds from the first sample
    theta: np.ndarray        # [N, n] postures (rad)
    joints: np.ndarray       # [N, n + 1, 2] base, elbows and hand (lu)
    targets_t_s: np.ndarray  # [K] when each target was published (s, same clock)
    targets: np.ndarray      # [K, 2]
    reach: float
    segments: np.ndarray     # [K] the segment each target starts (TASK's sequence number - 1)
    obstacles_t_s: np.ndarray = field(default_factory=lambda: np.zeros(0))   # [M] when each was presented (s)
    obstacles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # [M, 3] x, y, radius (lu)


def view_data(bag: str | os.PathLike, cfg, *, joint_names: Sequence[str] | None = None, namespace: str | None = None,
              joint_states_topic: str = "joint_states", target_topic: str = "target",
              obstacle_topic: str = "obstacle") -> ViewData:
    """The postures, elbows, targets and obstacles of a bag (BagError when it holds no motion of
    this arm). An obstacle's radius is its Point's z when positive, else the configuration's
    ``obstacle_radius`` (as PRIM and SERVO read it); a non-finite one is left out."""
    from artforms_ros.bags import bag_info, find_topic, read_messages
    from artforms_ros.core.arm import PlanarArm
    from artforms_ros.core.joint_map import default_joint_names, joint_map_from_config
    from artforms_ros.studies.playback import extract_motion

    names = list(joint_names or default_joint_names(cfg.n))
    stretches = extract_motion(bag, joint_states_topic, None, names, namespace=namespace,
                               joint_map=joint_map_from_config(cfg, names), command_topic=None, max_gap_s=1e9)
    if not stretches:
        raise BagError(f"bag {bag} holds no motion of the configured {cfg.n}-joint arm on {joint_states_topic!r}")
    t_ns = np.concatenate([s.t_ns for s in stretches])
    theta = np.concatenate([s.theta for s in stretches])
    arm = PlanarArm.from_config(cfg)
    joints = np.array([arm.positions(th) for th in theta])
    ttopic = find_topic(bag_info(bag).topics, target_topic, namespace)
    tt, tp, seq = [], [], []
    if ttopic is not None:
        for m in read_messages(bag, topics=[ttopic]):
            p = m.message
            if not (math.isfinite(p.x) and math.isfinite(p.y)):
                continue
            # TASK numbers its targets 1, 2, ... in z and re-issues one PRIM has not acknowledged:
            # a re-issue is the same target, not a new segment
            z = int(p.z) if math.isfinite(p.z) and p.z >= 1 else 0
            if tp and (z == seq[-1] if z else (p.x, p.y) == tp[-1]):
                continue
            tt.append(m.timestamp_ns)
            tp.append((p.x, p.y))
            seq.append(z)
    ot, ob = [], []
    otopic = find_topic(bag_info(bag).topics, obstacle_topic, namespace)
    if otopic is not None:
        for m in read_messages(bag, topics=[otopic]):
            p = m.message
            if not all(math.isfinite(v) for v in (p.x, p.y, p.z)):
                continue
            o = (p.x, p.y, p.z if p.z > 0 else float(cfg["obstacle_radius"]))
            if o not in ob:     # TASK latches its set: a late joiner hears it again
                ot.append(m.timestamp_ns)
                ob.append(o)
    t0 = int(t_ns[0])
    return ViewData((t_ns - t0) * 1e-9, theta, joints, (np.array(tt, dtype=np.int64) - t0) * 1e-9 if tt else np.zeros(0),
                    np.array(tp, dtype=np.float64).reshape(-1, 2), float(arm.reach),
                    np.array([z - 1 if z else k for k, z in enumerate(seq)], dtype=np.int64),
                    np.maximum((np.array(ot, dtype=np.int64) - t0) * 1e-9, 0.0) if ot else np.zeros(0),
                    np.array(ob, dtype=np.float64).reshape(-1, 3))


def _mp4_writer(fps: int):
    """matplotlib's ffmpeg writer for an H.264 MP4 that browsers and players open (yuv420p)."""
    import shutil

    import matplotlib
    from matplotlib.animation import FFMpegWriter

    exe = shutil.which("ffmpeg")
    if exe is None:
        try:
            import imageio_ffmpeg
        except ImportError:
            raise ConfigError("an MP4 needs ffmpeg: none on the PATH and imageio-ffmpeg is not installed "
                              "(pip install imageio-ffmpeg, or write a .gif)") from None
        exe = imageio_ffmpeg.get_ffmpeg_exe()
    matplotlib.rcParams["animation.ffmpeg_path"] = exe
    return FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])


def write_view(data: ViewData, out: str | os.PathLike, *, metrics: str | os.PathLike | None = None, frames: int = 200,
               fps: int = 20, trail: int = 2, segments: tuple[int, int] | None = None, title: str = "") -> Path:
    """The animation as a GIF (matplotlib's Pillow writer) or, for a name ending in .mp4, an H.264
    MP4 (matplotlib's ffmpeg writer: the ``ffmpeg`` on the PATH, else imageio-ffmpeg's own
    binary); returns its path. The hand path shows
    the current segment and the ``trail - 1`` before it; ``segments`` (first, last) limits the
    animation to those segments (TASK's numbering from 0)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    out = Path(out)
    kind = out.suffix.lower()
    if kind not in (".gif", ".mp4"):
        raise ConfigError(f"--out {out}: the animation is written as a GIF or an MP4 (give a name ending in .gif "
                          "or .mp4)")
    writer = PillowWriter(fps=fps) if kind == ".gif" else _mp4_writer(fps)
    if frames < 2:
        raise ConfigError(f"frames must be >= 2, got {frames}")
    n_samples = len(data.t_s)
    lo_i, hi_i = 0, n_samples - 1
    if segments is not None:
        first, last = segments
        inside = np.nonzero((data.segments >= first) & (data.segments <= last))[0]
        if not len(inside):
            raise ConfigError(f"segments {first}:{last}: the bag's targets are segments "
                              f"{int(data.segments.min()) if len(data.segments) else 0}..."
                              f"{int(data.segments.max()) if len(data.segments) else 0}")
        lo_i = int(np.searchsorted(data.t_s, data.targets_t_s[inside[0]]))
        after = inside[-1] + 1
        hi_i = int(np.searchsorted(data.t_s, data.targets_t_s[after])) - 1 if after < len(data.targets_t_s) else hi_i
        hi_i = max(lo_i + 1, min(hi_i, n_samples - 1))
    idx = np.unique(np.linspace(lo_i, hi_i, min(frames, hi_i - lo_i + 1)).round().astype(int))
    rows = None
    if metrics is not None:
        from artforms_ros.core.metrics import read_metric_rows

        rows = read_metric_rows(metrics)
    fig = plt.figure(figsize=(9.0 if rows else 5.0, 4.6))
    ax = fig.add_subplot(1, 2, 1) if rows else fig.add_subplot(1, 1, 1)
    r = data.reach * 1.05
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_aspect("equal")
    ax.set_xlabel("x (lu)")
    ax.set_ylabel("y (lu)")
    ax.set_title(title or "the arm, its hand path and the straight line to the target", fontsize=9)
    if len(data.targets):
        ax.scatter(data.targets[:, 0], data.targets[:, 1], s=14, c="0.6", marker="x", label="targets")
    (arm_line,) = ax.plot([], [], "-o", color="tab:blue", lw=2.5, ms=4)
    (path_line,) = ax.plot([], [], "-", color="tab:orange", lw=1.2, label="hand path")
    (goal_line,) = ax.plot([], [], "--", color="tab:green", lw=1.0, label="straight line")
    (target_dot,) = ax.plot([], [], "*", color="tab:red", ms=12)
    from matplotlib.patches import Circle

    discs = []
    for k, (ox, oy, orad) in enumerate(data.obstacles):
        d = Circle((ox, oy), orad, facecolor="0.45", edgecolor="0.2", alpha=0.6, visible=False,
                   label="obstacles" if k == 0 else None)
        ax.add_patch(d)
        discs.append(d)
    ax.legend(loc="lower left", fontsize=7)
    hand = data.joints[:, -1, :]
    marker = None
    if rows:
        ax2 = fig.add_subplot(1, 2, 2)
        seg = np.array([m.segment for m in rows])
        ax2.plot(seg, [m.postural_error for m in rows], lw=0.8, label="postural error (deg)")
        ax2.plot(seg, [m.heuristic_steps for m in rows], lw=0.8, label="heuristic steps")
        ax2.set_yscale("symlog")
        ax2.set_xlabel("segment")
        ax2.set_title("learning curves (metrics.csv)", fontsize=9)
        ax2.legend(fontsize=7)
        marker = ax2.axvline(0, color="tab:red", lw=1.0)
    n_targets = len(data.targets_t_s)

    def target_at(t: float) -> int:
        return int(np.searchsorted(data.targets_t_s, t, side="right")) - 1 if n_targets else -1

    def draw(k: int):
        i = idx[k]
        t = data.t_s[i]
        arm_line.set_data(data.joints[i, :, 0], data.joints[i, :, 1])
        j = target_at(t)
        since = data.targets_t_s[max(j - trail + 1, 0)] if j >= 0 else 0.0
        lo = int(np.searchsorted(data.t_s, since))
        path_line.set_data(hand[lo:i + 1, 0], hand[lo:i + 1, 1])
        if j >= 0:
            start = int(np.searchsorted(data.t_s, data.targets_t_s[j]))
            s = hand[min(start, n_samples - 1)]
            goal = data.targets[j]
            goal_line.set_data([s[0], goal[0]], [s[1], goal[1]])
            target_dot.set_data([goal[0]], [goal[1]])
            if marker is not None:
                marker.set_xdata([data.segments[j], data.segments[j]])
        for d, t_on in zip(discs, data.obstacles_t_s):
            d.set_visible(bool(t >= t_on))
        return arm_line, path_line, goal_line, target_dot

    fig.tight_layout()
    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp{kind}")

    tty = bool(getattr(sys.stderr, "isatty", lambda: False)())
    steps = 10 if tty else 4     # a terminal's line is rewritten; a log gets a line a quarter
    shown = [-1 if tty else 0]

    def progress(i: int, n: int) -> None:   # about 0.2 s a frame: say how far it is
        if (i + 1) * steps // n > shown[0]:
            shown[0] = (i + 1) * steps // n
            text = f"artforms view: frame {i + 1}/{n}"
            sys.stderr.write((f"\r{text}" + ("\n" if i + 1 == n else "")) if tty else text + "\n")
            sys.stderr.flush()

    import logging

    logging.getLogger("matplotlib.animation").setLevel(logging.WARNING)   # not its "using PillowWriter" line
    anim.save(tmp, writer=writer, progress_callback=progress)
    plt.close(fig)
    tmp.replace(out)
    return out
