"""The ARTFORMS-1 vs ARTFORMS-2 study (studies/artforms1.py) on a few segments: every task under
every planner, its table and its curves."""

from artforms_ros.studies.artforms1 import TASKS, VARIANTS, artforms1_section


def test_the_study_writes_a_row_per_task_and_planner_and_its_curves(tmp_path):
    lines = artforms1_section(tmp_path, segments=24)
    rows = [line for line in lines if line.startswith("| ") and not line.startswith("| task")]
    assert len(rows) == len(TASKS) * len(VARIANTS)
    assert (tmp_path / "artforms1.png").stat().st_size > 10000
    cells = {(r.split(" | ")[0][2:], r.split(" | ")[1]): r.split(" | ") for r in rows}
    a1 = cells[("4 joints, obstacle on its path", "ARTFORMS-1")]
    a2 = cells[("4 joints, obstacle on its path", "ARTFORMS-2")]
    assert int(a1[-2]) > 0 and a2[-2] == "-"          # SLAP events: counted where the layers are on
    assert float(a1[9]) > 0.0 and a2[9] == "-"           # the inhibitor's output
    assert cells[("3 joints, chained", "ARTFORMS-1")][-3:] == ["-", "-", "- |"]
