"""The line-via table (core/vias.py): which line a via belongs to, when a line looks for one, how a
via on trial is kept or refused on what the line's segments cost, the searches nearer the line
and after renewed stalls, and what a memory file keeps of it."""

import math

import numpy as np
import pytest

from artforms_ros.core.errors import MemoryFileError
from artforms_ros.core.vias import (BASELINE, KEPT, LINE_WEIGHT, NONE, RESTALL, SEARCH, SEARCHES, STALL_MIN,
                                    STALL_WINDOW, TIGHTEN, TRIAL, TRIAL_, WARMUP, LineVias, via_cost)

S = np.array([10.0, 0.0])    # the line's start
T = np.array([-10.0, 0.0])   # its target
V = np.array([0.0, 3.0])     # a via 0.15 of the line off it


def _entry(t: LineVias):
    e = t._at(S, T)
    assert e is not None
    return e


def _stalled_line(cost: float = 50.0) -> LineVias:
    t = LineVias(acura=0.5)
    for _ in range(WARMUP - STALL_MIN):
        t.end(S, T, cost, stalled=False)
    for _ in range(STALL_MIN - 1):
        t.end(S, T, cost, stalled=True)
    assert t.search_limit(S, T) is None
    t.end(S, T, cost, stalled=True)
    assert t.search_limit(S, T) == math.inf
    return t


def test_a_line_looks_for_a_via_only_after_its_first_segments():
    t = LineVias(acura=0.5)
    for _ in range(WARMUP - 1):
        t.end(S, T, 50.0, stalled=True)
        assert t.search_limit(S, T) is None   # the LTM is still learning the line
    t.end(S, T, 50.0, stalled=True)
    assert t.search_limit(S, T) == math.inf


def test_a_line_that_stalls_now_and_then_does_not_look_for_a_via():
    t = LineVias(acura=0.5)
    for k in range(10 * STALL_WINDOW):
        t.end(S, T, 3.0, stalled=k % STALL_WINDOW < STALL_MIN - 1)
        assert t.search_limit(S, T) is None
    assert t.via(S, T) is None and len(t) == 0


def test_the_baseline_a_via_must_beat_is_the_lines_latest_costs_stalled_or_not():
    t = LineVias(acura=0.5)
    k0 = max(WARMUP, BASELINE)
    for k in range(k0):
        t.end(S, T, 10.0 if k < k0 - STALL_MIN else 100.0, stalled=k >= k0 - STALL_MIN)
    t.found(S, T, V, 0.15)
    assert _entry(t).baseline == pytest.approx(((BASELINE - STALL_MIN) * 10.0 + STALL_MIN * 100.0) / BASELINE)


def test_a_via_belongs_to_the_lines_whose_both_ends_are_within_two_acura():
    t = _stalled_line()
    t.found(S, T, V, 0.15)
    assert t.via(S, T) is not None and t.via(S + [0.0, 0.99], T - [0.99, 0.0]) is not None
    assert t.via(S + [0.0, 1.01], T) is None and t.via(S, T + [0.0, 1.01]) is None
    assert t.via(T, S) is None   # the way back is another line


def test_a_via_that_lowers_the_lines_cost_is_kept_and_one_that_does_not_is_refused():
    t = _stalled_line(cost=50.0)
    t.found(S, T, V, 0.15)
    assert _entry(t).phase == TRIAL_ and np.array_equal(t.via(S, T), V)
    for _ in range(TRIAL):
        t.end(S, T, 20.0, stalled=False)
    assert _entry(t).phase == KEPT and len(t) == 1

    t = _stalled_line(cost=50.0)
    t.found(S, T, V, 0.15)
    for _ in range(TRIAL):
        t.end(S, T, 60.0, stalled=True)
    assert _entry(t).phase in (NONE, SEARCH) and t.via(S, T) is None


def test_a_search_where_the_model_follows_the_straight_line_does_not_count():
    t = _stalled_line()
    for _ in range(2 * SEARCHES):
        t.found(S, T, None, needed=False)
        assert _entry(t).phase == NONE
        for _ in range(STALL_MIN):
            t.end(S, T, 50.0, stalled=True)
        assert t.search_limit(S, T) == math.inf
    for _ in range(SEARCHES):
        t.found(S, T, None, needed=True)
        for _ in range(STALL_MIN):
            t.end(S, T, 50.0, stalled=True)
    assert t.search_limit(S, T) is None   # SEARCHES in a row found nothing: the line stops looking


def test_a_kept_via_is_looked_for_nearer_the_line_and_replaced_only_by_a_cheaper_one():
    t = _stalled_line(cost=50.0)
    t.found(S, T, V, 0.15)
    for _ in range(TRIAL):
        t.end(S, T, 20.0, stalled=False)
    for _ in range(TIGHTEN):
        assert t.search_limit(S, T) is None
        t.end(S, T, 20.0, stalled=False)
    assert t.search_limit(S, T) == pytest.approx(0.15)
    near = np.array([0.0, 1.0])
    t.found(S, T, near, 0.05)
    assert _entry(t).phase == TRIAL_ and np.array_equal(t.via(S, T), near)
    for _ in range(TRIAL):
        t.end(S, T, 30.0, stalled=False)   # dearer than the kept via's 20: back to it
    assert _entry(t).phase == KEPT and np.array_equal(t.via(S, T), V) and _entry(t).offset == pytest.approx(0.15)
    for _ in range(2 * TIGHTEN):
        if t.search_limit(S, T) is not None:
            t.found(S, T, near, 0.05)
            for _ in range(TRIAL):
                t.end(S, T, 10.0, stalled=False)   # cheaper: kept
            break
        t.end(S, T, 20.0, stalled=False)
    assert _entry(t).phase == KEPT and np.array_equal(t.via(S, T), near)


def test_a_kept_via_whose_line_stalls_again_is_looked_for_again():
    t = _stalled_line(cost=50.0)
    t.found(S, T, V, 0.15)
    for _ in range(TRIAL):
        t.end(S, T, 20.0, stalled=False)
    for _ in range(RESTALL - 1):
        t.end(S, T, 40.0, stalled=True)
    t.end(S, T, 20.0, stalled=False)   # not in a row
    assert t.search_limit(S, T) is None
    for _ in range(RESTALL):
        t.end(S, T, 40.0, stalled=True)
    assert t.search_limit(S, T) == math.inf
    t.found(S, T, None, needed=True)   # nothing better: the kept via stays
    assert _entry(t).phase == KEPT and np.array_equal(t.via(S, T), V)


def test_the_via_cost_weighs_the_hands_distance_off_the_line():
    assert via_cost(10.0, 0.0) == 10.0
    assert via_cost(10.0, 0.1) == pytest.approx(10.0 + 0.1 * LINE_WEIGHT)


def test_a_memory_file_keeps_the_vias_and_refuses_ones_that_are_not_points():
    t = _stalled_line()
    t.found(S, T, V, 0.15)
    saved = t.to_metadata()
    u = LineVias(acura=0.5)
    u.restore(saved, "m.npz")
    assert np.array_equal(u.via(S, T), V) and _entry(u).phase == KEPT and _entry(u).offset == pytest.approx(0.15)
    for bad in ({"starts": [[0.0, 0.0]]}, {**saved, "vias": [[float("nan"), 0.0]]}, {**saved, "offsets": []}, "x"):
        with pytest.raises(MemoryFileError, match="m.npz.*line vias.*delete the file or save it again"):
            u.restore(bad, "m.npz")


def test_a_kept_via_is_dropped_when_the_straight_line_is_followed_again_and_costs_less():
    t = _stalled_line(cost=50.0)
    t.found(S, T, V, 0.15)
    for _ in range(TRIAL):
        t.end(S, T, 20.0, stalled=False)
    for _ in range(TIGHTEN):
        t.end(S, T, 20.0, stalled=False)
    assert t.search_limit(S, T) is not None
    t.found(S, T, None, needed=False)   # the model follows the straight line from the posture at hand
    assert _entry(t).phase == TRIAL_ and t.via(S, T) is None   # the straight line on trial
    for _ in range(TRIAL):
        t.end(S, T, 25.0, stalled=False)   # dearer than the via: the via comes back
    assert _entry(t).phase == KEPT and np.array_equal(t.via(S, T), V)
    for _ in range(3 * TIGHTEN):
        if t.search_limit(S, T) is not None:
            break
        t.end(S, T, 20.0, stalled=False)
    t.found(S, T, None, needed=False)
    for _ in range(TRIAL):
        t.end(S, T, 5.0, stalled=False)   # cheaper: the via is dropped
    assert _entry(t).phase == NONE and t.via(S, T) is None and len(t) == 0
