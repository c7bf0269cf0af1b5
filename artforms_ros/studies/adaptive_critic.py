"""The adaptive critic against the analytic critic on the shipped chained tasks (seed §6.3.1, Fig.
6.1, §4.8.12; docs/adaptive_critic.md): the seed predicts that "ARTFORMS-2 with an adaptive forward
model critic will perform as well as the ideal ARTFORMS-2 with an analytical forward model critic".

Each shipped configuration (3, 4, 6 joints chained, 9 joints uncurling) runs twice from an empty
memory with the same seed and targets: as shipped (the analytic critic, the link lengths) and with
``adaptive_critic: true`` (the learned forward model and confidence; the planner reads no link
lengths). ``run_adaptive_critic_study`` writes ``adaptive_critic.md`` (the table) and
``adaptive_critic.png`` (completion, postural error, heuristic density and memory used against the
segment); ``artforms reproduce --only adaptive_critic`` runs it as a section.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from artforms_ros.core.config import load_config
from artforms_ros.core.metrics import SegmentMetrics
from artforms_ros.core.paths import config_file
from artforms_ros.studies.experiment import ExperimentResult, run_experiment

#: the shipped configurations compared
TASKS: dict[str, str] = {
    "3 joints": "seed_3joint_chained.yaml",
    "4 joints": "seed_4joint_chained.yaml",
    "6 joints": "seed_6joint_chained.yaml",
    "9 joints (uncurl)": "seed_9joint_uncurl.yaml",
}
#: the critics compared (over the task's configuration)
CRITICS: dict[str, dict] = {"analytic": {}, "adaptive": {"adaptive_critic": True}}


@dataclass
class CriticRun:
    task: str
    critic: str
    result: ExperimentResult


def run_study(out: Path, segments: int = 1000, tasks: dict[str, str] | None = None) -> list[CriticRun]:
    """Every task of ``tasks`` (default TASKS) with each critic for ``segments`` segments; each
    run's metrics.csv and summary in ``out/<config stem>_<critic>``."""
    runs = []
    for task, name in (tasks or TASKS).items():
        for critic, over in CRITICS.items():
            cfg = load_config(config_file(name), dict(over, max_passes=segments))
            res = run_experiment(cfg, segments=segments, out_dir=out / f"{Path(name).stem}_{critic}", plots=False,
                                 progress=False)
            runs.append(CriticRun(task, critic, res))
    return runs


def _mean(rows: list[SegmentMetrics], attr: str) -> float:
    v = np.array([float(getattr(m, attr)) for m in rows], dtype=np.float64)
    return float(np.nanmean(v)) if v.size else float("nan")


def table(runs: list[CriticRun]) -> list[str]:
    """The markdown table: completion, postural error and heuristic density over the first tenth and
    the last fifth of the run, the memory used at the end (LTM vectors; the forward model's too)."""
    lines = ["| task | critic | segments | completed (all / last 20%) | postural error deg (first 10% / last 20%) "
             "| heuristic density (first 10% / last 20%) | LTM vectors | forward model vectors | wall s |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        rows = r.result.rows
        n = len(rows)
        first, last = rows[: max(n // 10, 1)], rows[-max(n // 5, 1):]
        fm = r.result.planner.forward_model
        wall = sum(m.wall_time_s for m in rows)
        lines.append(
            f"| {r.task} | {r.critic} | {n} | {_mean(rows, 'completed'):.3f} / {_mean(last, 'completed'):.3f} | "
            f"{_mean(first, 'postural_error'):.2f} / {_mean(last, 'postural_error'):.2f} | "
            f"{_mean(first, 'heuristic_density'):.4f} / {_mean(last, 'heuristic_density'):.4f} | "
            f"{rows[-1].memory_vectors} | {fm.memory_vectors() if fm is not None else '-'} | {wall:.1f} |")
    return lines


def _trailing(v: list[float], k: int = 20) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    c = np.cumsum(np.insert(np.nan_to_num(a), 0, 0.0))
    idx = np.arange(1, a.size + 1)
    lo = np.maximum(idx - k, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def plot(runs: list[CriticRun], path: Path) -> Path:
    """Completion, postural error, heuristic density (trailing means of 20 segments) and memory
    used against the segment, one row per task, both critics in each panel."""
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
                ax.plot([m.segment for m in r.result.rows], _trailing(v) if smooth else v, lw=0.9, label=r.critic)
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


def adaptive_critic_section(out: Path, segments: int = 1000) -> list[str]:
    """Run the study into ``out`` and return the report's section (table and curves)."""
    runs = run_study(out, segments)
    plot(runs, out / "adaptive_critic.png")
    return (["## The adaptive critic against the analytic critic (seed 6.3.1)", "",
             f"Each shipped configuration from an empty memory, {segments} segments, seed and targets as shipped; "
             "`adaptive` = `adaptive_critic: true` (no link lengths in the planner). Completed: share of segments "
             "that reached their target; postural error: the seed's per-segment metric (deg); heuristic density: "
             "heuristic steps per unit path length.", ""]
            + table(runs)
            + ["", f"Curves: `adaptive_critic.png`; each run's metrics in `{out.name}/<config>_<critic>/`.", ""])


def run_adaptive_critic_study(out: Path, segments: int = 1000) -> Path:
    """Write ``out/adaptive_critic.md`` and ``out/adaptive_critic.png``; returns the markdown's path."""
    out.mkdir(parents=True, exist_ok=True)
    md = out / "adaptive_critic.md"
    md.write_text("\n".join(adaptive_critic_section(out, segments)))
    return md
