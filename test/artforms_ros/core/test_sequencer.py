"""artforms_ros.core.sequencer: the order, restarts and reach checks of the TASK level (no ROS; shared by TASK and the in-process experiment)."""

from __future__ import annotations

import math

import pytest

from artforms_ros.core.sequencer import RESTART_HOME, RESTART_NONE, RESTART_SEGMENT, Sequencer

TARGETS = [(9.0, 22.0), (-9.0, 22.0), (0.0, 30.0)]


def plans(**kw):
    return list(Sequencer(TARGETS, **kw))


def test_chained_cycles_the_targets_without_restarts():
    ps = plans(segments=7)
    assert [p.segment for p in ps] == list(range(7))
    assert [p.target_index for p in ps] == [0, 1, 2, 0, 1, 2, 0]
    assert {p.restart for p in ps} == {RESTART_NONE}
    assert [p.pass_index for p in ps] == [0, 0, 0, 1, 1, 1, 2]


def test_radial_restarts_from_home_and_practices_repeat_from_the_segment_start():
    assert {p.restart for p in plans(segments=4, chained=False)} == {RESTART_HOME}
    ps = plans(segments=5, practices=2)
    assert [(p.target_index, p.practice, p.restart) for p in ps] == [
        (0, 0, RESTART_NONE), (0, 1, RESTART_SEGMENT), (1, 0, RESTART_NONE), (1, 1, RESTART_SEGMENT),
        (2, 0, RESTART_NONE)]


def test_gradual_introduction_adds_a_target_every_target_mode_segments():
    ps = plans(segments=12, target_mode=2)
    assert all(p.target_index < 1 + p.segment // 2 for p in ps)      # only introduced targets
    first = {i: min(p.segment for p in ps if p.target_index == i) for i in range(3)}
    assert first[0] == 0 and 2 <= first[1] < 4 <= first[2] < 6       # each soon after it is introduced


def test_unreachable_and_non_finite_targets_are_skipped_not_chased():
    seq = Sequencer([(9.0, 22.0), (100.0, 0.0), (math.nan, 1.0)], segments=3,
                    reachable=lambda t: math.hypot(*t) <= 37.0)
    assert [(s.target_index, s.reason.split(":")[0]) for s in seq.skipped] == [(1, "out of reach"), (2, "not finite")]
    assert [p.target_index for p in seq] == [0, 0, 0]
    with pytest.raises(ValueError, match="none of the 1 targets is usable"):
        Sequencer([(100.0, 0.0)], segments=1, reachable=lambda t: False)
    with pytest.raises(ValueError, match="empty"):
        Sequencer([], segments=1)


def test_wander_moves_targets_within_the_radius_and_stays_reachable_and_reproducible():
    reach = lambda t: math.hypot(*t) <= 31.0   # noqa: E731
    a = list(Sequencer(TARGETS, segments=30, wander=2.0, seed=4, reachable=reach))
    b = list(Sequencer(TARGETS, segments=30, wander=2.0, seed=4, reachable=reach))
    assert [p.target for p in a] == [p.target for p in b]
    for p in a:
        base = TARGETS[p.target_index]
        assert math.hypot(p.target[0] - base[0], p.target[1] - base[1]) <= 2.0 + 1e-12 and reach(p.target)
    assert len({p.target for p in a}) > 20        # not the same point again and again
