import math

import numpy as np
import pytest

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.errors import ConfigError

D = np.radians


def arm(links, lo=-720, hi=720, ratchet=False):
    n = len(links)
    return PlanarArm(np.array(links, float), D([lo] * n), D([hi] * n), ratchet=ratchet)


@pytest.mark.parametrize("links,theta_deg,expect", [
    ([1, 1], [0, 180], (2, 0)),                 # straight
    ([1, 1], [90, 90], (1, 1)),                 # elbow turned back 90 deg
    ([2, 1], [0, 90], (2, -1)),
    ([10, 12, 15], [90, 90, 90], (12, -5)),     # the seed's ARM.INI home (joints = 900 900 900)
    ([10, 12, 15], [0, 180, 180], (37, 0)),
    ([1] * 9, [0] + [180] * 8, (9, 0)),
    ([1] * 9, [90] * 9, (0, 1)),                # worked by hand: x = 1-1+1-1, y = 1-1+1-1+1
])
def test_forward_kinematics_hand_worked(links, theta_deg, expect):
    np.testing.assert_allclose(arm(links).hand(D(theta_deg)), expect, atol=1e-12)


def test_seed_three_joint_formula():
    T, H, F = 10.0, 12.0, 15.0
    a, b, g = D([37.0, 121.0, 133.0])
    x = T * math.cos(a) - H * math.cos(a + b) + F * math.cos(a + b + g)
    y = T * math.sin(a) - H * math.sin(a + b) + F * math.sin(a + b + g)
    np.testing.assert_allclose(arm([T, H, F]).hand([a, b, g]), (x, y), atol=1e-12)


@pytest.mark.parametrize("n", [2, 3, 9])
def test_jacobian_matches_finite_differences(n):
    rng = np.random.default_rng(n)
    a = arm(list(rng.uniform(1, 5, n)))
    th = rng.uniform(0, 2 * math.pi, n)
    J = a.jacobian(th)
    e = 1e-7
    num = np.column_stack([(a.hand(th + e * np.eye(n)[j]) - a.hand(th - e * np.eye(n)[j])) / (2 * e) for j in range(n)])
    np.testing.assert_allclose(J, num, atol=1e-6)


def test_positions_end_at_hand():
    a = arm([10, 12, 15])
    th = D([60, 130, 120])
    p = a.positions(th)
    assert p.shape == (4, 2)
    np.testing.assert_allclose(p[0], 0)
    np.testing.assert_allclose(p[-1], a.hand(th))
    np.testing.assert_allclose(np.linalg.norm(np.diff(p, axis=0), axis=1), [10, 12, 15])


def test_joint_stops_and_ratchet():
    a = arm([1, 1, 1], lo=10, hi=210, ratchet=True)
    np.testing.assert_allclose(np.degrees(a.clamp(D([0, 250, 100]))), [10, 210, 100])
    assert not a.update_ratchet(D([90, 60, 120]))          # joint 1 below 90: not yet
    np.testing.assert_allclose(np.degrees(a.min_joints), [10, 10, 10])
    assert a.update_ratchet(D([90, 100, 170]))             # all non-base in [90, 180]
    np.testing.assert_allclose(np.degrees(a.min_joints), [10, 90, 90])
    np.testing.assert_allclose(np.degrees(a.max_joints), [210, 180, 180])
    assert a.update_ratchet(D([90, 60, 120]))              # stays engaged
    a.reset_limits()
    assert not a.ratchet_engaged and np.degrees(a.min_joints[1]) == pytest.approx(10)


def test_reach_and_validation():
    a = arm([10, 12, 15])
    assert a.reachable((0, 36.9)) and not a.reachable((0, 37.5))
    assert not arm([10, 1, 1]).reachable((0, 1))          # inside the hole of the annulus
    with pytest.raises(ConfigError, match="at least 2"):
        arm([1])
    with pytest.raises(ConfigError, match="min_joints"):
        PlanarArm(np.ones(3), np.zeros(2), np.ones(3))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_null_space_projection_leaves_the_hand_still_and_holds_the_stops(seed):
    """project_null_stops: the projected change does not move the hand (to first order), a joint
    on a stop is never pushed further out, and with no stop in the way it is project_null."""
    from artforms_ros.core.arm import _project_null, _project_null_stops

    rng = np.random.default_rng(seed)
    n = 6
    arm = PlanarArm(rng.uniform(1, 3, n), np.radians([0, 20, 20, 20, 20, 20]), np.radians([180, 200, 200, 200, 200, 200]))
    theta = rng.uniform(arm.min_joints + 0.1, arm.max_joints - 0.1)
    J = arm.jacobian(theta)
    v = rng.normal(size=n)
    free = v.copy()
    _project_null_stops(theta, arm.min_joints, arm.max_joints, J, free, np.zeros(n), np.zeros(n, dtype=np.bool_))
    plain = v.copy()
    _project_null(J, plain)
    np.testing.assert_allclose(free, plain, atol=1e-12)
    theta[2], theta[4] = arm.max_joints[2], arm.min_joints[4]     # two joints on their stops
    v[2], v[4] = 1.0, -1.0                                        # ... and pushed outward
    frozen = np.zeros(n, dtype=np.bool_)
    out = v.copy()
    _project_null_stops(theta, arm.min_joints, arm.max_joints, arm.jacobian(theta), out, np.zeros(n), frozen)
    assert frozen[2] and frozen[4] and out[2] == 0.0 and out[4] == 0.0
    np.testing.assert_allclose(arm.jacobian(theta) @ out, 0.0, atol=1e-9)
    assert not np.allclose(out, 0.0)
    for j in range(n):
        assert not (theta[j] >= arm.max_joints[j] and out[j] > 0) and not (theta[j] <= arm.min_joints[j] and out[j] < 0)


def test_the_kernel_record_holds_the_arms_own_arrays_so_the_ratchet_tightens_both():
    from artforms_ros.core.arm import PlanarArm

    arm = PlanarArm(np.full(4, 4.0), np.radians([10.0] * 4), np.radians([210.0] * 4), ratchet=True)
    rec = arm.arrays
    assert rec.links is arm.links and rec.lo is arm.min_joints and rec.hi is arm.max_joints and arm.arrays is rec
    arm.update_ratchet(np.radians([90.0, 150.0, 150.0, 150.0]))
    assert np.degrees(rec.lo[1]) == pytest.approx(90.0) and np.degrees(rec.hi[1]) == pytest.approx(180.0)
    arm.max_joints = np.radians([200.0] * 4)
    assert arm.arrays.hi is arm.max_joints


def test_hand_position_is_the_arms_forward_kinematics_and_refuses_what_it_cannot_compute():
    from artforms_ros.core.arm import hand_position
    from artforms_ros.core.errors import JointStateError

    arm = PlanarArm([10.0, 8.0, 6.0], np.radians([0.0] * 3), np.radians([360.0] * 3))
    th = np.radians([80.0, 120.0, 140.0])
    assert hand_position(th, arm.links) == pytest.approx(tuple(arm.hand(th)), abs=1e-12)
    assert hand_position(list(th), [10, 8, 6]) == pytest.approx(tuple(arm.hand(th)), abs=1e-12)   # any sequence
    with pytest.raises(JointStateError, match="2 joint angles for an arm of 3 links"):
        hand_position(th[:2], arm.links)
    with pytest.raises(JointStateError, match="non-finite"):
        hand_position([0.1, float("nan"), 0.2], arm.links)
    with pytest.raises(ValueError, match="finite and positive"):
        hand_position(th, [10.0, 0.0, 6.0])
