"""Variants of a configuration compared on the shipped tasks: the one home of the studies that run
each shipped configuration from an empty memory as shipped and with some keys changed, and show
the runs side by side (the adaptive critic against the analytic one, studies/adaptive_critic.py;
endpoint control and the retraining rules, studies/training_modes.py).

``run_variants`` runs every task with every variant (the same seed and targets), each run's
metrics.csv and summary in ``out/<config stem>_<variant>``; ``table`` is the Markdown table
(completion, postural error and heuristic density early and late, memory used, hand effort, wall
time), ``plot`` the curves (completion, postural error, heuristic density, memory used against
the segment, one row per task). ROS-free.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from artforms_ros.core.config import load_config
from artforms_ros.core.metrics import SegmentMetrics
from artforms_ros.core.paths import config_file
from artforms_ros.studies.experiment import ExperimentResult, run_experiment


@dataclass
class VariantRun:
    task: str                 # the task's label (a row group of the table)
    variant: str              # the variant's label
    result: ExperimentResult


def run_variants(out: Path, tasks: Mapping[str, str], variants: Mapping[str, Mapping], segments: int) -> list[VariantRun]:
    """Every task of ``tasks`` (label -> shipped configuration file) with every variant of
    ``variants`` (label -> keys over the configuration) for ``segments`` segments from an empty
    memory."""
    runs = []
    for task, name in tasks.items():
        for variant, over in variants.items():
            cfg = load_config(config_file(name), dict(over, max_passes=segments))
            res = run_experiment(cfg, segments=segments, out_dir=out / f"{Path(name).stem}_{variant}", plots=False,
                                 progress=False)
            runs.append(VariantRun(task, variant, res))
    return runs


def _mean(rows: list[SegmentMetrics], attr: str) -> float:
    v = np.array([float(getattr(m, attr)) for m in rows], dtype=np.float64)
    return float(np.nanmean(v)) if v.size else float("nan")


def table(runs: list[VariantRun], label: str = "variant",
          extra: tuple[str, Callable[[ExperimentResult], str]] | None = None) -> list[str]:
    """The Markdown table: completion, postural error and heuristic density over the first tenth
    and the last fifth of each run, the LTM vectors used at the end, the hand effort of the last
    fifth, wall time; ``label`` names the variant column, ``extra`` (heading, value of a run) adds
    one."""
    head = (f"| task | {label} | segments | completed (all / last 20%) | postural error deg (first 10% / last 20%) "
            "| heuristic density (first 10% / last 20%) | LTM vectors | hand effort (last 20%) |"
            + (f" {extra[0]} |" if extra else "") + " wall s |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in runs:
        rows = r.result.rows
        n = len(rows)
        first, last = rows[: max(n // 10, 1)], rows[-max(n // 5, 1):]
        wall = sum(m.wall_time_s for m in rows)
        lines.append(
            f"| {r.task} | {r.variant} | {n} | {_mean(rows, 'completed'):.3f} / {_mean(last, 'completed'):.3f} | "
            f"{_mean(first, 'postural_error'):.2f} / {_mean(last, 'postural_error'):.2f} | "
            f"{_mean(first, 'heuristic_density'):.4f} / {_mean(last, 'heuristic_density'):.4f} | "
            f"{rows[-1].memory_vectors} | {_mean(last, 'hand_effort'):.3f} |"
            + (f" {extra[1](r.result)} |" if extra else "") + f" {wall:.1f} |")
    return lines


def _trailing(v: list[float], k: int = 20) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    c = np.cumsum(np.insert(np.nan_to_num(a), 0, 0.0))
    idx = np.arange(1, a.size + 1)
    lo = np.maximum(idx - k, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def plot(runs: list[VariantRun], path: Path) -> Path:
    """Completion, postural error, heuristic density (trailing means of 20 segments) and memory
    used against the segment, one row per task, every variant in each panel."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(dict.fromkeys(r.task for r in runs))
    cols = [("completed", "completed (trailing 20)", True), ("postural_error", "postural error (deg)", True),
            ("heuristic_density", "heuristic density", True), ("memory_vectors", "LTM vectors used", False)]
    fig, axes = plt.subplots(len(tasks), len(cols), figsize=(16, 3.0 * len(tasks)), squeeze=False)
    for i, task in enumerate(tasks):
        for j, (attr, label, smooth) in enumerate(cols):
            ax = axes[i, j]
            for r in (r for r in runs if r.task == task):
                v = [float(getattr(m, attr)) for m in r.result.rows]
                ax.plot([m.segment for m in r.result.rows], _trailing(v) if smooth else v, lw=0.9, label=r.variant)
            ax.set_title(f"{task}: {label}", fontsize=9)
            if attr in ("postural_error", "heuristic_density"):
                ax.set_yscale("symlog", linthresh=0.01 if attr == "heuristic_density" else 1.0)
            ax.tick_params(labelsize=7)
            if i == 0 and j == 0:
                ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def section(runs: list[VariantRun], out: Path, name: str, heading: str, intro: str, label: str = "variant",
            extra: tuple[str, Callable[[ExperimentResult], str]] | None = None) -> list[str]:
    """A report's section of ``runs``: ``heading``, ``intro``, the table (``label``, ``extra`` as
    :func:`table`) and the curves, drawn to ``out/<name>.png``."""
    plot(runs, out / f"{name}.png")
    return ([f"## {heading}", "", intro, ""] + table(runs, label, extra)
            + ["", f"Curves: `{name}.png`; each run's metrics in `{out.name}/<config>_<{label}>/`.", ""])
