import numpy as np
import pytest

from artforms_ros.constraints import postural_step_np, residual_sq_sum


@pytest.mark.parametrize("n", [3, 4, 6, 9])
def test_eq_4_7_is_the_negative_gradient(n):
    rng = np.random.default_rng(n)
    th = rng.uniform(1.0, 3.0, n)
    kv = rng.uniform(0.5, 1.5, n - 1)
    gain = 0.37

    def G(t):
        return 0.5 * residual_sq_sum(t, kv)

    e = 1e-6
    grad = np.array([(G(th + e * np.eye(n)[j]) - G(th - e * np.eye(n)[j])) / (2 * e) for j in range(n)])
    step = postural_step_np(th, kv, gain)
    np.testing.assert_allclose(step, -gain * grad, atol=1e-8)
    assert step[0] == 0.0  # the base joint is free


def test_three_joint_case_matches_the_seed_source():
    # SatisfyPosturalConstraints for num_joints = 3: ddj[1] = -lambda kv0 f1, ddj[2] = lambda kv1 f1
    th = np.array([1.0, 2.0, 2.5])
    kv = np.array([1.0, 0.8])
    f1 = kv[0] * th[1] - kv[1] * th[2]
    np.testing.assert_allclose(postural_step_np(th, kv, 0.05), [0, -0.05 * kv[0] * f1, 0.05 * kv[1] * f1])


def test_equal_angles_satisfy_the_curvate_constraint_and_two_joints_have_none():
    np.testing.assert_allclose(postural_step_np(np.array([0.3, 2.0, 2.0, 2.0]), np.ones(3), 1.0), 0.0)
    np.testing.assert_allclose(postural_step_np(np.array([0.3, 2.0]), np.ones(1), 1.0), 0.0)


def test_constraint_step_reduces_the_residual():
    th = np.array([0.5, 1.6, 2.9, 2.2])
    kv = np.ones(3)
    before = residual_sq_sum(th, kv)
    after = residual_sq_sum(th + postural_step_np(th, kv, 0.05), kv)
    assert after < before
