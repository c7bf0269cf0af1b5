"""metrics: the per-segment accumulator, the failure codes, metrics.csv and the learning summary."""

import math
from dataclasses import asdict

import numpy as np
import pytest

from artforms_ros.core.metrics import (A_CODES, A_HEUR, A_POST, A_STEPS, CODE_DETOUR, CODE_OK, CSV_FIELDS, N_CODES,
                                       MetricsWriter, SegmentMetrics, _count_code, new_accumulator, read_metric_rows,
                                       read_metrics, summarize, summary_lines)


def _row(i, **kw):
    acc = new_accumulator()
    acc[A_STEPS] = 10 + i
    acc[A_HEUR] = i % 3
    acc[A_POST] = 4.0 * (i + 1)
    _count_code(acc, CODE_DETOUR)
    values = dict(segment=i, target_index=i % 4, target=(1.0 * i, -2.0), completed=i % 5 != 0, pathlength=4.0,
                  memory_vectors=100 + i, memory_fraction=0.01, wall_time_s=0.5)
    values.update(kw)
    return SegmentMetrics.from_accumulator(acc, **values)


def _comparable(m):
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in asdict(m).items()}


def test_count_code_counts_failures_and_ignores_ok_and_unknown_codes():
    acc = new_accumulator()
    for c in (CODE_OK, CODE_DETOUR, CODE_DETOUR, N_CODES, -1):
        _count_code(acc, c)
    assert acc[A_CODES + CODE_DETOUR] == 2.0
    assert acc[A_CODES + CODE_OK] == 0.0 and acc[A_CODES:A_CODES + N_CODES].sum() == 2.0


def test_a_segment_row_is_the_seed_metrics_over_its_path_length():
    m = _row(2)
    assert m.steps == 12 and m.heuristic_steps == 2 and m.failure_codes == f"{CODE_DETOUR}:1"
    assert m.postural_error == pytest.approx(math.sqrt(12.0 / 4.0))      # sqrt(sum f^2 / path length)
    assert m.step_size == pytest.approx(3.0) and m.heuristic_density == pytest.approx(0.5)


def test_metrics_csv_round_trips_and_append_drops_a_line_cut_by_a_kill(tmp_path):
    p = tmp_path / "m" / "metrics.csv"
    rows = [_row(i) for i in range(6)]
    with MetricsWriter(p) as w:
        for r in rows[:4]:
            w.write(r)
    assert p.read_text().splitlines()[0].split(",") == CSV_FIELDS
    with open(p, "a") as f:
        f.write("4,1,2.0")                                 # a row cut short
    with MetricsWriter(p, append=True) as w:
        assert len(w.rows) == 4
        for r in rows[4:]:
            w.write(r)
    back = read_metric_rows(p)
    assert [_comparable(r) for r in back] == [_comparable(r) for r in rows]   # clearance: nan without obstacles
    assert read_metrics(p)[1]["completed"] == 1.0 and "failure_codes" not in read_metrics(p)[1]


def test_summary_takes_the_last_window():
    rows = [_row(i) for i in range(150)]
    s = summarize(rows, memory_vectors=7, memory_fraction=0.5, wall_time_s=2.0, total_steps=400)
    assert s["segments"] == 150 and s["completed_segments"] == sum(r.completed for r in rows)
    assert s["heuristic_steps_last_100"] == sum(r.heuristic_steps for r in rows[50:])
    assert s["postural_error_last_100"] == pytest.approx(np.mean([r.postural_error for r in rows[50:]]))
    assert s["steps_per_second"] == 200.0
    assert math.isnan(summarize([], memory_vectors=0, memory_fraction=0.0, wall_time_s=0.0, total_steps=0)["steps_per_second"])


def test_summary_lines_are_a_short_table_of_the_summary():
    rows = [_row(i) for i in range(10)]
    s = summarize(rows, memory_vectors=7, memory_fraction=0.5, wall_time_s=2.0, total_steps=400)
    lines = summary_lines(s)
    assert lines[0].split()[-3:] == [str(s["completed_segments"]), "of", "10"]
    assert any("7 (50.0% of the memory)" in l for l in lines) and lines[-1].endswith("400 at 200 steps/s")
    assert len({l.index(l.split("  ")[-1].strip()) for l in lines}) == 1      # one column of values
    empty = summary_lines(summarize([], memory_vectors=0, memory_fraction=0.0, wall_time_s=0.0, total_steps=0))
    assert empty[-1].endswith("0 at - steps/s")


def test_metrics_writer_resume_drops_a_row_cut_short(tmp_path):
    from artforms_ros.core.metrics import MetricsWriter, SegmentMetrics, read_metric_rows

    p = tmp_path / "metrics.csv"
    row = _uniform_row(SegmentMetrics, 2)
    with MetricsWriter(p) as w:
        w.write(row)
    with open(p, "a") as f:
        f.write("1,1,1.0,1.0,Tr")                 # SIGKILL mid-row
    with MetricsWriter(p, append=True) as w:
        assert len(w.rows) == 1
        w.write(row)
    assert len(read_metric_rows(p)) == 2 and p.read_text().count("\n") == 3


def _uniform_row(cls, v=0):
    """A row of ``cls`` with every numeric field ``v`` (completed, no failure codes)."""
    from dataclasses import fields

    return cls(**{f.name: True if f.name == "completed" else "" if f.name == "failure_codes" else v
                  for f in fields(cls)})
