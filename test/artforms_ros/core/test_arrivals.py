"""The arrival-goal table (core/arrivals.py): which point a goal belongs to, when it is reached,
tried, kept or refused on what every segment costs, one trial at a time, what a memory file
keeps of it."""

import math

import numpy as np
import pytest

from artforms_ros.core.arrivals import (CHECKED, CHECKS, GOALS_MAX, KEPT, OBSERVE, PENDING, REACHED_DEG, REFUSED, SUSPEND, SUSPENDED,
                                        TRIAL, TRIES, WINDOW, ArrivalGoals, segment_cost)
from artforms_ros.core.errors import MemoryFileError

P = np.array([3.0, 4.0])      # the point a goal is learned for
Q = np.array([-3.0, 4.0])     # the target of the segment leaving P
O = np.array([0.0, -5.0])     # the start of the segment arriving at P
GOAL = np.radians([90.0, 150.0, 150.0, 150.0])


def _table() -> ArrivalGoals:
    t = ArrivalGoals(4, acura=0.5)
    for point in (O, P, Q):
        t.begin(point, np.zeros(4))
    assert t.phases == [OBSERVE] * 3
    t.checked(P, GOAL)
    return t


def _passes(t: ArrivalGoals, k: int, theta: np.ndarray, cost: float) -> None:
    """k passes of the chain O -> P -> Q -> O, each segment at ``cost``, arriving at P in ``theta``."""
    for _ in range(k):
        for point, th in ((O, np.zeros(4)), (P, theta), (Q, np.zeros(4))):
            t.begin(point, th)
            t.end(cost)


def test_a_goal_belongs_to_the_points_within_two_acura_of_it():
    t = _table()
    assert t.goal(P) is not None and t.goal(P + [0.0, 0.99]) is not None
    assert t.goal(P + [0.0, 1.01]) is None
    assert t.goal(Q) is None and t.goal(np.array([10.0, 0.0])) is None


def test_a_point_is_checked_on_its_first_visits_and_only_while_no_other_goal_is_on_trial():
    t = ArrivalGoals(4, acura=0.5)
    for _ in range(CHECKS):
        assert t.begin(Q, np.zeros(4))       # no goal at Q: checked
        t.checked(Q, None)
    assert t.phases == [CHECKED]
    assert not t.begin(Q, np.zeros(4))       # ... CHECKS times at most
    t = _table()
    assert not t.begin(P, GOAL + 1.0)       # a goal at P: not checked
    assert not t.begin(Q, np.zeros(4))      # P's goal is on trial: Q waits, its checks not counted
    t.checked(Q, GOAL)
    assert t.goal(Q) is None and t.entries[2].count == 1     # its one check in _table()


def test_a_goal_not_reached_in_its_tries_is_refused_and_its_point_is_checked_no_more():
    t = _table()
    far = GOAL + math.radians(5 * REACHED_DEG)
    _passes(t, TRIES // 3 - 1, far, 10.0)     # three segments a pass; every segment counts
    assert t.phases[1] == PENDING
    _passes(t, 1, far, 10.0)
    assert t.phases[1] == REFUSED and t.goal(P) is None
    assert not t.begin(P, GOAL)
    assert t.begin(O, np.zeros(4))            # decided: other points are checked again


def test_a_goal_whose_point_no_segment_starts_from_again_is_refused_in_time():
    t = _table()                              # P's goal; the task goes on elsewhere (O <-> Q)
    for _ in range(TRIES // 2):
        t.begin(O, np.zeros(4))
        t.end(1.0)
        t.begin(Q, np.zeros(4))
        t.end(1.0)
    assert t.phases[1] == REFUSED and t.trial is None


@pytest.mark.parametrize("with_goal, without, kept", [(5.0, 20.0, True), (20.0, 5.0, False), (10.0, 10.0, False)])
def test_a_reached_goal_is_kept_only_if_the_segments_cost_less_with_it_than_without(with_goal, without, kept):
    t = _table()
    near = GOAL + math.radians(0.5 * REACHED_DEG)
    _passes(t, 1, near, with_goal)
    assert t.phases[1] == TRIAL
    _passes(t, WINDOW // 3, near, with_goal)                    # WINDOW segments, three a pass
    assert t.phases[1] == SUSPENDED and t.goal(P) is None      # the pull is off while suspended
    _passes(t, SUSPEND, near, without)                          # drifting back: not counted
    assert t.phases[1] == SUSPENDED
    _passes(t, WINDOW // 3, near, without)
    assert t.phases[1] == (KEPT if kept else REFUSED)
    assert (t.goal(P) is not None) == kept
    assert t.begin(Q, np.zeros(4))                              # decided: other points are checked again


def test_the_cost_of_a_segment_counts_heuristic_steps_and_a_failure():
    assert segment_cost(3.5, 0, True) == 3.5
    assert segment_cost(3.5, 7, True) == 10.5
    assert segment_cost(3.5, 0, False) == 103.5


def test_the_table_keeps_the_newest_points_up_to_its_size():
    t = ArrivalGoals(3, acura=0.1)
    t.begin(np.array([0.0, 0.0]), np.zeros(3))
    t.checked(np.array([0.0, 0.0]), np.full(3, 0.5))
    for k in range(1, GOALS_MAX + 5):
        t.begin(np.array([float(k), 0.0]), np.zeros(3))
    assert len(t.entries) == GOALS_MAX
    assert t.goal(np.array([0.0, 0.0])) is None          # the oldest went (or its goal timed out)
    assert t.trial is None
    assert t.begin(np.array([float(GOALS_MAX + 4), 0.0]), np.zeros(3))


def test_the_metadata_round_trip_keeps_the_goals_and_restarts_a_trial():
    t = _table()
    _passes(t, 1, GOAL, 5.0)
    assert t.phases[1] == TRIAL
    u = ArrivalGoals(4, acura=0.5)
    u.restore(t.to_metadata(), np.zeros(4), np.full(4, math.pi * 1.5), "m.npz")
    assert u.phases == [PENDING] and u.trial is u.entries[0]   # only P has a goal; its trial starts again
    np.testing.assert_array_equal(u.goal(P), GOAL)
    two = {"points": [[0.0, 0.0], [5.0, 5.0]], "postures": [[1.0] * 4] * 2, "phases": [PENDING, TRIAL],
           "baselines": [1.0, 1.0]}
    u.restore(two, np.zeros(4), np.full(4, math.pi * 1.5), "m.npz")
    assert u.phases == [PENDING, REFUSED]                        # one trial at a time


@pytest.mark.parametrize("saved, what", [
    ({"points": [[0.0, 0.0]], "postures": [[1.0, 1.0, 1.0]], "phases": [PENDING], "baselines": [1.0]}, "not points"),
    ({"points": [[0.0, 0.0]], "postures": [[1.0, 1.0, 1.0, 1.0]], "phases": [PENDING]}, "not points"),
    ({"points": [[0.0, float("nan")]], "postures": [[1.0] * 4], "phases": [PENDING], "baselines": [1.0]}, "do not fit"),
    ({"points": [[0.0, 0.0]], "postures": [[1.0, 1.0, 1.0, 9.0]], "phases": [PENDING], "baselines": [1.0]}, "do not fit"),
    ({"points": [[0.0, 0.0]], "postures": [[1.0] * 4], "phases": [OBSERVE], "baselines": [1.0]}, "do not fit"),
    ({"points": [[0.0, 0.0]], "postures": [[1.0] * 4], "phases": [99], "baselines": [1.0]}, "do not fit"),
    ({"points": [[0.0, 0.0], [1.0, 1.0]], "postures": [[1.0] * 4], "phases": [PENDING], "baselines": [1.0]},
     "do not fit"),
    ("goals", "not points"),
])
def test_a_malformed_table_in_a_memory_file_is_refused_with_the_file_named(saved, what):
    u = ArrivalGoals(4, acura=0.5)
    with pytest.raises(MemoryFileError, match=f"m.npz.*{what}"):
        u.restore(saved, np.zeros(4), np.full(4, math.pi * 1.5), "m.npz")
    assert len(u) == 0
