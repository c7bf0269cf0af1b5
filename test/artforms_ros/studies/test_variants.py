"""studies/variants.py: every task runs in every variant from an empty memory, and the table and
the curves show them side by side."""

from artforms_ros.studies.variants import plot, run_variants, table


def test_every_task_runs_in_every_variant_and_the_table_and_curves_come_out(tmp_path):
    runs = run_variants(tmp_path, {"3 joints": "seed_3joint_chained.yaml"},
                        {"as shipped": {}, "no constraints": {"constraints": 0}}, segments=12)
    assert [(r.task, r.variant) for r in runs] == [("3 joints", "as shipped"), ("3 joints", "no constraints")]
    assert runs[0].result.planner.cfg["constraints"] != 0 and runs[1].result.planner.cfg["constraints"] == 0
    lines = table(runs, "mode", ("segments again", lambda res: str(len(res.rows))))
    assert lines[0].startswith("| task | mode | segments |") and lines[0].endswith("| segments again | wall s |")
    assert len(lines) == 4 and lines[1].count("---") == lines[0].count("|") - 1
    assert "| 3 joints | no constraints | 12 |" in lines[3] and "| 12 |" in lines[3]
    assert plot(runs, tmp_path / "v.png").stat().st_size > 0
    assert (tmp_path / "seed_3joint_chained_no constraints" / "metrics.csv").is_file()


def test_a_section_has_its_heading_table_and_curves(tmp_path):
    from artforms_ros.studies.variants import section

    runs = run_variants(tmp_path, {"3 joints": "seed_3joint_chained.yaml"}, {"a": {}}, segments=4)
    lines = section(runs, tmp_path, "cmp", "A against B", "What was run.", "mode")
    assert lines[:3] == ["## A against B", "", "What was run."]
    assert any(s.startswith("| task | mode |") for s in lines) and "`cmp.png`" in lines[-2]
    assert (tmp_path / "cmp.png").stat().st_size > 0
