"""Endpoint control and the retraining rules against the seed's default training (Appendix F's
``dontnormalize`` / ``teacher: 3``, ``dontretrain`` and ``nodot``; docs/learning.md, "Endpoint
control and the retraining rules").

Each shipped chained configuration (3, 4, 6 joints) runs from an empty memory with the same seed
and targets four ways: as shipped (unit directions, every step learned); ``endpoint`` (the LTM's
context holds the hand displacement, its recall executed as recalled); ``dontretrain`` (a context
is learned only while the LTM has no data there); ``dot`` (``nodot: false``: where the LTM has
data, a step pointing against it in joint space is not learned). ``training_modes_section`` returns
the report's section (table and curves, ``training_modes.png``); ``artforms reproduce --only
training_modes`` runs it alone. ROS-free.
"""

from __future__ import annotations

from pathlib import Path

from artforms_ros.core.metrics import CODE_JOINT_DOT, CODE_NO_RETRAIN
from artforms_ros.studies.experiment import ExperimentResult
from artforms_ros.studies.variants import VariantRun, run_variants, section

__all__ = ["TASKS", "MODES", "run_study", "training_modes_section"]

#: the shipped configurations compared
TASKS: dict[str, str] = {
    "3 joints": "seed_3joint_chained.yaml",
    "4 joints": "seed_4joint_chained.yaml",
    "6 joints": "seed_6joint_chained.yaml",
}
#: the training modes compared (over the task's configuration)
MODES: dict[str, dict] = {
    "shipped": {},
    "endpoint": {"dontnormalize": True, "teacher": 3},
    "dontretrain": {"dontretrain": True},
    "dot": {"nodot": False},
}


def run_study(out: Path, segments: int = 600, tasks: dict[str, str] | None = None) -> list[VariantRun]:
    """Every task of ``tasks`` (default TASKS) in every mode for ``segments`` segments."""
    return run_variants(out, tasks or TASKS, MODES, segments)


def _refused(res: ExperimentResult) -> str:
    """The steps not learned by the retraining rules over the run (codes 18 and 3)."""
    n18 = n3 = 0
    for m in res.rows:
        for kv in m.failure_codes.split():
            code, count = kv.split(":")
            n18 += int(count) if int(code) == CODE_NO_RETRAIN else 0
            n3 += int(count) if int(code) == CODE_JOINT_DOT else 0
    return f"{n18} / {n3}"


def training_modes_section(out: Path, segments: int = 600) -> list[str]:
    """Run the study into ``out`` and return the report's section."""
    return section(run_study(out, segments), out, "training_modes",
                   "Endpoint control and the retraining rules (Appendix F: dontnormalize, dontretrain, nodot)",
                   f"Each shipped chained configuration from an empty memory, {segments} segments, seed and targets "
                   "as shipped. `endpoint` = `dontnormalize: true, teacher: 3` (the LTM's context holds the hand "
                   "displacement, its recall is not scaled to a hand step); `dontretrain` = a context is learned "
                   "only while the LTM has no data there; `dot` = `nodot: false` (where the LTM has data a step "
                   "pointing against it in joint space is not learned). Not learned: the steps the retraining "
                   "rules refused over the run (code 18, dontretrain / code 3, the dot product).",
                   "mode", ("not learned (18 / 3)", _refused))
