"""core.resolved_rate: the DLS kernels with joint stops (the comparator's step and segment, the
planner's detour move), called as the planner and the comparator call them."""

import numpy as np
import pytest

from artforms_ros.core.arm import ArmArrays, PlanarArm, _fk
from artforms_ros.core.resolved_rate import DLSScratch, _dls_move, _dls_segment, _dls_step

WIDE = np.radians([-720.0] * 3), np.radians([720.0] * 3)


def _step(th, links, d, mu):
    sc = DLSScratch.allocate(len(links))
    _dls_step(th, links, float(d[0]), float(d[1]), mu, sc.pts, sc.jac, sc.dth)
    return sc.dth.copy()


def _segment(th, links, lo, hi, target, *, mu=0.5, step=1.0, acura=1.0, null_gain=0.0, limit_gain=0.0,
             ratchet=False, max_steps=100):
    """dls_segment on copies of the stops; returns (completed, steps, the stops afterwards, engaged)."""
    arm = ArmArrays(np.asarray(links, float), np.array(lo, float), np.array(hi, float))
    engaged = np.zeros(1, dtype=np.bool_)
    kv = np.ones(len(links) - 1)
    done, steps = _dls_segment(th, float(target[0]), float(target[1]), arm, step, acura, mu, kv, null_gain, limit_gain,
                              ratchet, engaged, max_steps, DLSScratch.allocate(len(links)))
    return bool(done), int(steps), arm, bool(engaged[0])


def test_dls_step_moves_the_hand_along_the_requested_direction():
    links = np.array([10.0, 12.0, 15.0])
    arm = PlanarArm(links, *WIDE)
    th = np.radians([60.0, 130.0, 120.0])
    d = np.array([0.6, 0.8])
    dth = _step(th, links, 0.1 * d, 0.01)
    np.testing.assert_allclose(arm.hand(th + dth) - arm.hand(th), 0.1 * d, atol=2e-3)


def test_dls_step_at_a_stop_moves_the_hand_with_the_free_joints():
    """A joint held at its stop is taken out of the step (active set) instead of being clipped
    afterwards, so the hand still goes the requested way."""
    links = np.array([10.0, 12.0, 15.0])
    lo, hi = np.radians([60.0, 10.0, 10.0]), np.radians([300.0, 210.0, 210.0])
    arm = PlanarArm(links, lo, hi)
    th0 = np.radians([60.0, 130.0, 120.0])            # base at its lower stop
    d = np.array([0.5, 0.0])
    assert _step(th0, links, d, 0.01)[0] < 0         # the unconstrained step would turn the base past its stop
    th = th0.copy()
    _segment(th, links, lo, hi, arm.hand(th0) + 2 * d / np.hypot(*d), mu=0.01, max_steps=1)
    assert th[0] == pytest.approx(lo[0])
    moved = arm.hand(th) - arm.hand(th0)
    unit = d / np.hypot(*d)
    clipped = arm.hand(arm.clamp(th0 + _step(th0, links, unit, 0.01))) - arm.hand(th0)
    err_free, err_clipped = np.hypot(*(moved - unit)), np.hypot(*(clipped - unit))
    assert err_free < 0.1 and err_free < 0.5 * err_clipped     # one unit step along d, unlike the clipped step


def test_dls_joint_limit_term_moves_joints_off_their_stops_in_the_null_space():
    n = 5
    links = np.full(n, 4.0)
    lo, hi = np.radians([10.0] * n), np.radians([210.0] * n)
    arm = PlanarArm(links, lo, hi)
    th0 = np.radians([90.0, 200.0, 150.0, 150.0, 150.0])
    target = arm.hand(th0) + np.array([0.0, 1.5])
    out = {}
    for lg in (0.0, 0.05):
        th = th0.copy()
        _segment(th, links, lo, hi, target, mu=0.1, limit_gain=lg, acura=0.5, max_steps=1)
        out[lg] = th
    # the same hand step, but joint 2 (near its 210 deg stop) backs off with the limit term
    np.testing.assert_allclose(arm.hand(out[0.05]), arm.hand(out[0.0]), atol=0.02)
    assert out[0.05][1] < out[0.0][1] - np.radians(0.5)


def test_dls_ratchet_engages_like_the_planners():
    links = np.full(4, 4.0)
    th = np.radians([90.0, 150.0, 150.0, 150.0])
    _, _, arm, engaged = _segment(th, links, np.radians([10.0] * 4), np.radians([210.0] * 4),
                                  np.array(_fk(th, links)) + 3.0, ratchet=True, max_steps=2)
    assert engaged and np.degrees(arm.lo[1]) == pytest.approx(90) and np.degrees(arm.hi[1]) == pytest.approx(180)


def test_dls_segment_reaches_a_target_and_reports_the_steps_it_took():
    links = np.array([10.0, 12.0, 15.0])
    th = np.radians([60.0, 130.0, 120.0])
    target = np.array(_fk(np.radians([80.0, 150.0, 140.0]), links))
    done, steps, _, _ = _segment(th, links, *WIDE, target, step=1.0, acura=0.5)
    assert done and 1 <= steps < 100
    assert np.hypot(*(np.array(_fk(th, links)) - target)) <= 0.5
    th2 = np.radians([60.0, 130.0, 120.0])
    done2, steps2, _, _ = _segment(th2, links, *WIDE, target, step=1.0, acura=0.5, max_steps=2)
    assert not done2 and steps2 == 2


def test_dls_move_pulls_toward_the_posture_without_moving_the_hand_more():
    """null_gain adds eq. 4.7's postural step in the free joints' null space: the hand step is
    the same (first order), the posture comes nearer the constraint."""
    from artforms_ros.core.constraints import _residual_sq_sum

    links = np.full(4, 5.0)
    lo, hi = np.radians([-720.0] * 4), np.radians([720.0] * 4)
    arm = ArmArrays(links, lo, hi)
    th = np.radians([70.0, 120.0, 160.0, 140.0])
    kv = np.ones(3)
    out = {}
    for g in (0.0, 0.2):
        dth = np.zeros(4)
        _dls_move(th, arm, 0.05, 0.05, 0.01, kv, g, 0.0, DLSScratch.allocate(4), dth)
        out[g] = dth
    J = np.zeros((2, 4))
    from artforms_ros.core.arm import _jacobian
    _jacobian(th, links, np.zeros((5, 2)), J)
    np.testing.assert_allclose(J @ out[0.2], J @ out[0.0], atol=1e-9)
    assert _residual_sq_sum(th + out[0.2], kv) < _residual_sq_sum(th + out[0.0], kv)
