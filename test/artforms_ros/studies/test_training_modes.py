"""studies/training_modes.py: the four training modes run on a task, and the section reports the
steps the retraining rules refused."""

from artforms_ros.core.metrics import CODE_NO_RETRAIN
from artforms_ros.studies.training_modes import MODES, run_study, training_modes_section


def test_the_four_modes_run_and_the_refusals_are_counted(tmp_path):
    runs = run_study(tmp_path, segments=30, tasks={"3 joints": "seed_3joint_chained.yaml"})
    assert [r.variant for r in runs] == list(MODES)
    by = {r.variant: r.result for r in runs}
    assert by["endpoint"].planner.cfg["dontnormalize"] and by["endpoint"].planner.cfg["teacher"] == 3
    assert any(f"{CODE_NO_RETRAIN}:" in m.failure_codes for m in by["dontretrain"].rows)
    assert not any(f"{CODE_NO_RETRAIN}:" in m.failure_codes for m in by["shipped"].rows)


def test_the_section_has_its_table_and_curves(tmp_path):
    lines = training_modes_section(tmp_path, segments=8)
    head = next(i for i, s in enumerate(lines) if s.startswith("| task | mode |"))
    assert len([s for s in lines[head + 2:] if s.startswith("| ")]) == 12     # 3 tasks x 4 modes
    assert "not learned (18 / 3)" in lines[head]
    assert (tmp_path / "training_modes.png").stat().st_size > 0
