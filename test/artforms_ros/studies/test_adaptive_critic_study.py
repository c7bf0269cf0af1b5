"""studies/adaptive_critic.py: both critics run on a task, and the table and the curves come out."""

from artforms_ros.studies.adaptive_critic import plot, run_study, table


def test_the_study_runs_both_critics_and_writes_its_table_and_curves(tmp_path):
    runs = run_study(tmp_path, segments=16, tasks={"3 joints": "seed_3joint_chained.yaml"})
    assert [(r.task, r.variant) for r in runs] == [("3 joints", "analytic"), ("3 joints", "adaptive")]
    assert runs[0].result.planner.forward_model is None and runs[1].result.planner.forward_model is not None
    assert runs[1].result.planner.forward_model.memory_vectors() > 0
    lines = table(runs)
    assert lines[0].startswith("| task | critic |") and len(lines) == 4
    assert "| 3 joints | adaptive | 16 |" in lines[3]
    assert plot(runs, tmp_path / "c.png").stat().st_size > 0
    assert (tmp_path / "seed_3joint_chained_adaptive" / "metrics.csv").is_file()
