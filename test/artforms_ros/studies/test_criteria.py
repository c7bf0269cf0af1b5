"""studies.criteria: converged and stable (the windows, the bounds, the floors of the user family)
and the windowed table, on scripted per-segment rows."""

import pytest

from artforms_ros.studies.criteria import CONVERGE_WINDOW, judge, postural_bound, windowed_markdown, windowed_table

def rows(m, **cols):
    base = {"completed": 1.0, "heuristic_steps": 0.0, "heuristic_density": 0.0, "postural_error": 1.0,
            "slew_rate": 15.0, "hand_effort": 0.02, "path_deviation": 0.02, "memory_vectors": 1000.0}
    out = [dict(base, segment=float(i)) for i in range(m)]
    for k, spans in cols.items():
        for (a, b, v) in spans:
            for i in range(a, b):
                out[i][k] = v
    return out


def test_a_clean_run_converges_after_one_window_and_is_stable():
    v = judge(rows(600), 3)
    assert (v.converged, v.stable, v.segments_to_converge) == (True, True, CONVERGE_WINDOW)


def test_convergence_waits_for_a_window_free_of_heuristic_steps_and_bounds():
    assert judge(rows(800, heuristic_steps=[(0, 300, 1.0)]), 3).segments_to_converge == 500
    assert judge(rows(800, postural_error=[(0, 800, postural_bound(3) + 0.1)]), 3).converged is False
    assert judge(rows(800, postural_error=[(0, 800, postural_bound(3) + 0.1)]), 9).converged is True
    v = judge(rows(800, slew_rate=[(0, 800, 31.0)]), 3)
    assert not v.converged and "slew 31.0% > 30%" in v.reason
    v = judge(rows(800, path_deviation=[(0, 800, 0.06)], completed=[(700, 701, 0.0)]), 3)
    assert not v.converged and "path deviation" in v.reason and "1 failed" in v.reason
    assert judge(rows(800, hand_effort=[(0, 800, 0.2)]), 3).converged      # a zig-zag along the line is not judged
    assert not judge(rows(150), 3).converged


def test_stability_breaks_on_a_late_heuristic_or_slew_window_only():
    late = rows(1500, heuristic_density=[(1000, 1100, 0.02)], heuristic_steps=[(1000, 1100, 1.0)])
    v = judge(late, 4)
    assert v.converged and not v.stable and 901 <= v.first_unstable_segment <= 1000
    assert judge(rows(1500, slew_rate=[(1000, 1060, 80.0)]), 4).stable is False   # window mean 0.6*80+0.4*15 = 54
    assert judge(rows(1500, slew_rate=[(1000, 1040, 80.0)]), 4).stable is True    # window mean 0.4*80+0.6*15 = 41
    assert postural_bound(3) == pytest.approx(3.0) and postural_bound(11) == pytest.approx(9.0)


def test_windowed_table_sums_and_means():
    t = windowed_table(rows(1200, heuristic_steps=[(0, 10, 2.0)], memory_vectors=[(1000, 1200, 1500.0)]), 500)
    assert [(w["first"], w["last"]) for w in t] == [(0, 499), (500, 999), (1000, 1199)]
    assert t[0]["heuristic_steps"] == 20 and t[1]["heuristic_steps"] == 0 and t[2]["memory_vectors"] == 1500
    assert len(windowed_markdown(t)) == 2 + 3


def test_floors_judge_the_posture_against_what_the_line_allows():
    """A run whose postural error on one target sits at that line's attainable floor (far above
    the fixed bound) converges when judged with the floors, not without them; above the floor by
    more than the bound it does not."""
    rr = rows(900)
    for i, r in enumerate(rr):
        r["target_index"] = float(i % 3)
        if i % 3 == 1:
            r["postural_error"] = 25.0
    assert judge(rr, 4).converged is False
    v = judge(rr, 4, floors={0: 0.0, 1: 24.0, 2: 0.0})
    assert v.converged and v.stable
    worse = judge(rr, 4, floors={0: 0.0, 1: 5.0, 2: 0.0})
    assert not worse.converged and "above the attainable" in worse.reason
