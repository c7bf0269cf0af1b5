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

from pathlib import Path

from artforms_ros.studies.experiment import ExperimentResult
from artforms_ros.studies.variants import VariantRun, plot, run_variants, section
from artforms_ros.studies.variants import table as variants_table

__all__ = ["TASKS", "CRITICS", "run_study", "table", "plot", "adaptive_critic_section", "run_adaptive_critic_study"]

#: the shipped configurations compared
TASKS: dict[str, str] = {
    "3 joints": "seed_3joint_chained.yaml",
    "4 joints": "seed_4joint_chained.yaml",
    "6 joints": "seed_6joint_chained.yaml",
    "9 joints (uncurl)": "seed_9joint_uncurl.yaml",
}
#: the critics compared (over the task's configuration)
CRITICS: dict[str, dict] = {"analytic": {}, "adaptive": {"adaptive_critic": True}}


def run_study(out: Path, segments: int = 1000, tasks: dict[str, str] | None = None) -> list[VariantRun]:
    """Every task of ``tasks`` (default TASKS) with each critic for ``segments`` segments; each
    run's metrics.csv and summary in ``out/<config stem>_<critic>``."""
    return run_variants(out, tasks or TASKS, CRITICS, segments)


def _forward_vectors(res: ExperimentResult) -> str:
    fm = res.planner.forward_model
    return str(fm.memory_vectors()) if fm is not None else "-"


def table(runs: list[VariantRun]) -> list[str]:
    """The variants' table with the critic column and the forward model's memory used."""
    return variants_table(runs, "critic", ("forward model vectors", _forward_vectors))


def adaptive_critic_section(out: Path, segments: int = 1000) -> list[str]:
    """Run the study into ``out`` and return the report's section (table and curves)."""
    return section(run_study(out, segments), out, "adaptive_critic",
                   "The adaptive critic against the analytic critic (seed 6.3.1)",
                   f"Each shipped configuration from an empty memory, {segments} segments, seed and targets as "
                   "shipped; `adaptive` = `adaptive_critic: true` (no link lengths in the planner). Completed: share "
                   "of segments that reached their target; postural error: the seed's per-segment metric (deg); "
                   "heuristic density: heuristic steps per unit path length.",
                   "critic", ("forward model vectors", _forward_vectors))


def run_adaptive_critic_study(out: Path, segments: int = 1000) -> Path:
    """Write ``out/adaptive_critic.md`` and ``out/adaptive_critic.png``; returns the markdown's path."""
    out.mkdir(parents=True, exist_ok=True)
    md = out / "adaptive_critic.md"
    md.write_text("\n".join(adaptive_critic_section(out, segments)))
    return md
