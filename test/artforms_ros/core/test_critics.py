"""critics: the cone critic, the AGC (whole move and part of it), the posture the stops let the
plant take, and the share of a hand step a stop cuts off."""

import math

import numpy as np
import pytest

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.critics import (AGC_NO_FIT, AGC_OK, AGC_ZERO, _agc, _agc_part, _cone_critic, _predict_posture,
                                       _stop_share)
from artforms_ros.core.rng import make_state


def _arm(n=3):
    return PlanarArm(np.full(n, 37.0 / n), np.full(n, -10.0), np.full(n, 10.0))


def test_cone_critic_and_agc_window():
    st = make_state(0)
    c0, c90 = 1.0, 0.0
    assert _cone_critic(1.0, 0.0, 1.0, 0.2, c0, c90, 0.0, st)
    assert not _cone_critic(1.0, 0.0, -1.0, 0.2, c0, c90, 0.0, st)
    assert not _cone_critic(1.0, 0.0, 0.0, 0.0, c0, c90, 0.0, st)          # no motion
    c45 = math.cos(math.radians(45))
    assert not _cone_critic(1.0, 0.0, 1.0, 1.5, c0, c45, 0.0, st)         # 56 deg off a 45 deg cone
    assert not _cone_critic(1.0, 0.0, 1.0, 0.0, math.cos(math.radians(10)), 0.0, 0.0, st)  # phi_0 > 0 forces a detour
    arm = _arm()
    th = np.radians([60.0, 120.0, 130.0])
    h = arm.hand(th)
    dth = np.radians([0.01, 0.0, 0.0])
    status, sx, sy = _agc(th, h[0], h[1], dth, arm.links, arm.min_joints, arm.max_joints, 1.0, 0.8, 1.2, 5, 1e9, np.zeros(3))
    assert status == AGC_OK and 0.8 <= math.hypot(sx, sy) <= 1.2


def test_agc_refuses_a_move_that_needs_more_than_the_gain_bound_and_a_move_that_does_not_move_the_hand():
    arm = _arm()
    th = np.radians([60.0, 120.0, 130.0])
    h = arm.hand(th)
    J = arm.jacobian(th)
    small = np.linalg.pinv(J) @ np.array([0.25, 0.0])          # a quarter of a unit step
    st, *_ = _agc(th, h[0], h[1], small.copy(), arm.links, arm.min_joints, arm.max_joints, 1.0, 0.8, 1.2, 5, 2.0,
                 np.zeros(3))
    assert st == AGC_NO_FIT                                     # needs a gain of ~4
    null = np.linalg.svd(J)[2][-1] * 1e-13                      # no hand motion at all
    st, *_ = _agc(th, h[0], h[1], null, arm.links, arm.min_joints, arm.max_joints, 1.0, 0.8, 1.2, 5, 1e9, np.zeros(3))
    assert st == AGC_ZERO


@pytest.mark.parametrize("n", [3, 6])
def test_agc_part_scales_only_its_part_and_equals_agc_without_one(n):
    rng = np.random.default_rng(n)
    arm = PlanarArm(rng.uniform(2.0, 8.0, n), np.full(n, -10.0), np.full(n, 10.0))
    th = rng.uniform(-1.0, 1.0, n)
    h = arm.hand(th)
    J = arm.jacobian(th)
    Jp = np.linalg.pinv(J)
    rng_part = Jp @ np.array([0.3, 0.4]) * 0.6                  # 0.3 of a unit step
    keep = (np.eye(n) - Jp @ J) @ rng.normal(size=n) * 0.05
    d1, t1 = rng_part.copy(), np.zeros(n)
    st, *_ = _agc_part(th, h[0], h[1], keep, d1, arm.links, arm.min_joints, arm.max_joints, 1.0, 0.8, 1.2, 8, 1e9, t1)
    assert st == AGC_OK
    np.testing.assert_allclose(t1, th + keep + d1)              # the kept part as it was, the rest scaled
    g = np.linalg.norm(d1) / np.linalg.norm(rng_part)
    np.testing.assert_allclose(d1, g * rng_part)
    assert g > 2.0
    a, b = rng_part.copy(), rng_part.copy()
    ta, tb = np.zeros(n), np.zeros(n)
    ra = _agc(th, h[0], h[1], a, arm.links, arm.min_joints, arm.max_joints, 1.0, 0.8, 1.2, 8, 1e9, ta)
    rb = _agc_part(th, h[0], h[1], b[:0], b, arm.links, arm.min_joints, arm.max_joints, 1.0, 0.8, 1.2, 8, 1e9, tb)
    assert ra == rb and np.array_equal(ta, tb) and np.array_equal(a, b)


def test_predict_posture_stops_a_move_at_the_stop_but_does_not_snap_back_a_joint_past_it():
    lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    out = np.zeros(2)
    assert _predict_posture(np.array([0.9, 0.0]), np.array([0.5, 0.2]), lo, hi, out)
    np.testing.assert_allclose(out, [1.0, 0.2])
    assert _predict_posture(np.array([1.3, 0.0]), np.array([0.5, 0.0]), lo, hi, out)     # past the stop: held there
    np.testing.assert_allclose(out, [1.3, 0.0])
    assert not _predict_posture(np.array([1.3, 0.0]), np.array([-0.1, 0.0]), lo, hi, out)  # back toward the box: free
    np.testing.assert_allclose(out, [1.2, 0.0])


def test_stop_share_is_one_without_a_stop_and_the_lost_share_with_one():
    arm = PlanarArm(np.array([10.0, 10.0, 10.0]), np.radians([-170.0, -170.0, -170.0]), np.radians([170.0, 20.0, 170.0]))
    th = np.radians([30.0, 19.0, 40.0])
    h = arm.hand(th)
    tmp = np.zeros(3)
    free = np.radians([0.5, -0.5, 0.5])
    assert _stop_share(th, h[0], h[1], free, arm.links, arm.min_joints, arm.max_joints, tmp) == 1.0
    cut = np.radians([0.0, 3.0, 0.0])                           # joint 2 runs 2 deg past its stop at 20 deg
    share = _stop_share(th, h[0], h[1], cut, arm.links, arm.min_joints, arm.max_joints, tmp)
    free_step = np.hypot(*(arm.hand(th + cut) - h))
    held_step = np.hypot(*(arm.hand(th + np.radians([0.0, 1.0, 0.0])) - h))
    assert share == pytest.approx(free_step / held_step, rel=1e-9)
