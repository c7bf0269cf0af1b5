"""PNG plots: learning curves per segment (Appendix E style) and arm postures at the targets
(Figs. 4.2-4.5 style). matplotlib with the Agg backend, no display needed."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from artforms_ros.core.metrics import SegmentMetrics  # noqa: E402

if TYPE_CHECKING:
    from artforms_ros.core.arm import PlanarArm
    from artforms_ros.studies.experiment import ExperimentResult

PANELS = [
    ("postural_error", "postural error density"),
    ("hand_effort", "hand effort density"),
    ("joint_effort", "joint effort density"),
    ("heuristic_density", "heuristic step density"),
    ("slew_rate", "generalization slew rate (%)"),
    ("step_size", "step size density"),
    ("memory_vectors", "memory vectors U"),
]


def plot_metrics(rows: Sequence[SegmentMetrics], path: str | Path, title: str = "") -> Path:
    seg = np.array([r.segment for r in rows])
    fig, axes = plt.subplots(len(PANELS), 1, figsize=(8, 1.7 * len(PANELS)), sharex=True)
    for ax, (attr, label) in zip(axes, PANELS):
        ax.plot(seg, [getattr(r, attr) for r in rows], lw=0.7)
        ax.set_ylabel(label, fontsize=7)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("path segment (epoch)")
    if title:
        axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def _draw_arm(ax, arm: "PlanarArm", theta: np.ndarray, **kw) -> None:
    pts = arm.positions(theta)
    ax.plot(pts[:, 0], pts[:, 1], "-o", ms=2, **kw)


def plot_postures(arm: "PlanarArm", targets: Sequence[Sequence[float]], result: "ExperimentResult",
                  path: str | Path, home: np.ndarray | None = None) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    tg = np.asarray(targets)
    for ax, label, postures in ((axes[0], "first pass", result.first_pass), (axes[1], "last pass", result.last_pass)):
        ax.set_title(f"arm at the targets, {label}", fontsize=9)
        if home is not None:
            _draw_arm(ax, arm, home, color="0.6", lw=2.5)
        for _, th in postures:
            _draw_arm(ax, arm, th, color="tab:blue", lw=1)
        if label == "first pass":
            for p in result.hand_paths_first:
                ax.plot(p[:, 0], p[:, 1], color="tab:orange", lw=0.8)
        ax.scatter(tg[:, 0], tg[:, 1], color="red", s=25, zorder=5)
        for ox, oy, orad in result.planner.obstacles:
            ax.add_patch(plt.Circle((ox, oy), orad, color="k", alpha=0.35))
        for i, t in enumerate(tg):
            ax.annotate(str(i + 1), t, fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.plot(0, 0, "ks")
        ax.set_aspect("equal")
        r = arm.reach * 1.05
        ax.set_xlim(-r, r)
        ax.set_ylim(-r, r)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_curves(x: Sequence[float], series: dict[str, Sequence[float]], path: str | Path, xlabel: str,
                ylabel: str, title: str = "", logy: bool = False) -> Path:
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, ys in series.items():
        ax.plot(x, ys, "-o", ms=3, label=name)
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
