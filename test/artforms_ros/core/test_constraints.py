import numpy as np
import pytest

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.constraints import constraint_matrix, line_floor, postural_step_np, _residual_sq_sum


@pytest.mark.parametrize("n", [3, 4, 6, 9])
def test_eq_4_7_is_the_negative_gradient(n):
    rng = np.random.default_rng(n)
    th = rng.uniform(1.0, 3.0, n)
    kv = rng.uniform(0.5, 1.5, n - 1)
    gain = 0.37

    def G(t):
        return 0.5 * _residual_sq_sum(t, kv)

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
    before = _residual_sq_sum(th, kv)
    after = _residual_sq_sum(th + postural_step_np(th, kv, 0.05), kv)
    assert after < before


def _curvate(n, base_deg, bend_deg):
    return np.radians([base_deg] + [bend_deg] * (n - 1))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_line_floor_is_zero_where_a_curvate_posture_can_follow_the_line(seed):
    # equal links, wide stops, bends of 150-170 deg: a curvate hand's distance from the base
    # grows with the bend there, so every point of the line between two such hands has a curvate
    # posture (its distance picks the bend, its angle the base)
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 8))
    arm = PlanarArm(np.full(n, rng.uniform(1, 3)), np.radians([-360] + [5] * (n - 1)),
                    np.radians([360] + [355] * (n - 1)))
    t0 = _curvate(n, rng.uniform(80, 100), rng.uniform(150, 158))
    t1 = _curvate(n, rng.uniform(80, 100), rng.uniform(162, 170))
    floor, end = line_floor(arm, t0, arm.hand(t0), arm.hand(t1), np.ones(n - 1))
    assert floor < 1e-3
    assert np.allclose(arm.hand(end), arm.hand(t1), atol=1e-3 * arm.reach)


def test_line_floor_measures_what_a_base_stop_forces_and_inf_out_of_reach():
    n = 4
    wide = PlanarArm(np.ones(n), np.radians([-360] + [5] * 3), np.radians([360] + [355] * 3))
    stopped = PlanarArm(np.ones(n), np.radians([-360] + [5] * 3), np.radians([100] + [355] * 3))
    t0, t1 = _curvate(n, 90, 120), _curvate(n, 130, 120)     # the line needs the base at up to 130
    a, b = wide.hand(t0), wide.hand(t1)
    assert line_floor(wide, t0, a, b, np.ones(3))[0] < 1e-3
    floor, end = line_floor(stopped, t0, a, b, np.ones(3))
    assert 1.0 < floor < np.inf
    lo, hi = stopped.reach_limits()
    assert np.all(end >= lo - 1e-12) and np.all(end <= hi + 1e-12) and end[0] == pytest.approx(np.radians(100))
    assert np.allclose(stopped.hand(end), b, atol=1e-3 * n)
    assert line_floor(stopped, t0, a, np.array([0.0, 5.0]), np.ones(3))[0] == np.inf


def test_constraint_matrix_rows_are_eq_4_7():
    rng = np.random.default_rng(3)
    kv = rng.uniform(0.5, 1.5, 5)
    th = rng.uniform(0, 3, 6)
    assert (constraint_matrix(kv) @ th) @ (constraint_matrix(kv) @ th) == pytest.approx(_residual_sq_sum(th, kv))


def test_attainable_floor_matches_a_brute_force_search_on_a_three_joint_arm():
    """Along a line where the stops forbid the curvate posture (a 3-joint arm has one row of eq.
    4.7, theta_1 = theta_2), attainable_floor agrees with the least |theta_1 - theta_2| over a
    dense grid of postures within the stops that put the hand near each point of the line; on a
    line the equal-angle arm can follow it is ~0."""
    from artforms_ros.core.arm import PlanarArm
    from artforms_ros.core.constraints import attainable_floor, line_points

    links = np.array([11.6716, 10.0708, 8.0572])
    lo, hi = np.array([17.132, 44.008, 55.407]), np.array([131.478, 195.416, 250.878])
    arm = PlanarArm(links, np.radians(lo), np.radians(hi), ratchet=False)
    a, b = np.array([13.4528, -2.4961]), np.array([-6.9229, 26.3303])
    grid = [np.radians(np.linspace(lo[i], hi[i], 110)) for i in range(3)]
    A, B, C = np.meshgrid(*grid, indexing="ij")
    x = links[0] * np.cos(A) - links[1] * np.cos(A + B) + links[2] * np.cos(A + B + C)
    y = links[0] * np.sin(A) - links[1] * np.sin(A + B) + links[2] * np.sin(A + B + C)
    best = []
    for p in line_points(a, b, 1.0)[1:]:
        near = (x - p[0]) ** 2 + (y - p[1]) ** 2 < 0.4 ** 2
        best.append(float(np.degrees(np.abs(B - C)[near]).min()))
    brute = float(np.sqrt(np.mean(np.square(best))))
    floor = attainable_floor(arm, a, b, np.ones(2))
    assert brute > 20.0                       # the line asks for a bent posture here
    assert abs(floor.density - brute) < 0.1 * brute + 2.0
    curv = PlanarArm(links, np.radians([0.0, 20.0, 20.0]), np.radians([180.0, 200.0, 200.0]))
    p0, p1 = curv.hand(np.radians([60, 120, 120])), curv.hand(np.radians([100, 130, 130]))
    f = attainable_floor(curv, p0, p1, np.ones(2))
    assert f.density < 0.5 and f.continuous


def test_attainable_floor_tells_a_line_one_route_follows_from_one_no_route_follows():
    """A 4-joint arm of the user family (seed 7, u04_a4): the line from target 2 to target 3 is
    followed by none of the routes (each loses it part-way: ``held`` < 1, no single route's
    density), the line from target 3 to target 4 by one, whose own density is the floor's; a
    route's density is never below the floor (each point's best route)."""
    from artforms_ros.core.arm import PlanarArm
    from artforms_ros.core.constraints import attainable_floor

    arm = PlanarArm(np.array([4.6415, 8.0304, 7.5927, 7.1188]), np.radians([-11.856, 22.904, 76.5, 61.143]),
                    np.radians([204.934, 233.995, 265.75, 268.854]), ratchet=False)
    t2, t3, t4 = np.array([-8.0369, -13.8531]), np.array([-3.4033, 17.7814]), np.array([24.0715, 1.0141])
    lost = attainable_floor(arm, t2, t3, np.ones(3))
    assert not lost.continuous and lost.route == np.inf and 0.5 < lost.held < 1.0
    assert np.isfinite(lost.density)         # every point is held by some posture
    kept = attainable_floor(arm, t3, t4, np.ones(3))
    assert kept.continuous and kept.held == 1.0 and kept.route >= kept.density - 1e-12
    bent = attainable_floor(arm, np.array([7.4889, -16.7087]), np.array([-9.2767, 8.4042]), np.ones(3))
    assert bent.continuous and bent.route >= bent.density > 20.0


def test_a_floor_in_the_units_of_a_runs_postural_error_follows_the_hand_step():
    """eq. 4.8 (metrics) sums the squared residual over a segment's steps and divides by its
    length: a hand that steps s lu at a time along a 12-lu line with the same residual at every
    step has the density floor_density(residual, s), 1.28x the residual at s = 0.608 (a 36th of
    a 22-lu reach), the residual itself at the seed's 1 lu."""
    from artforms_ros.core.constraints import floor_density
    from artforms_ros.core.metrics import SegmentMetrics, _accumulate_step, new_accumulator, set_segment_line

    theta = np.radians([90.0, 140.0, 160.0])          # one row of eq. 4.7: theta_1 - theta_2 = -20 deg
    for s in (0.608, 1.0, 1.3785):
        acc = new_accumulator()
        L = 12.0
        set_segment_line(acc, (0.0, 0.0), (L, 0.0))
        prev = np.zeros(5)
        for _ in range(int(round(L / s))):
            _accumulate_step(acc, theta, np.zeros(3), s, 0.0, 1.0, 0.0, False, np.ones(2), np.zeros(5), prev,
                            np.ones(5), 64)
        m = SegmentMetrics.from_accumulator(acc, segment=0, target_index=0, target=(L, 0.0), completed=True,
                                            pathlength=L, memory_vectors=0, memory_fraction=0.0, wall_time_s=0.0)
        steps = int(round(L / s))
        assert m.postural_error == pytest.approx(floor_density(20.0, s) * np.sqrt(steps * s / L), rel=1e-9)
        assert m.postural_error == pytest.approx(floor_density(20.0, s), rel=0.06)
    assert floor_density(20.0, 1.0) == 20.0 and floor_density(20.0, 0.608) == pytest.approx(25.65, abs=0.01)
    with pytest.raises(ValueError, match="hand step"):
        floor_density(1.0, 0.0)


def _optimal_step(n, theta, links, lo, hi, e, mu):
    from artforms_ros.core.constraints import _posture_optimal_step

    jac = PlanarArm(links, [-600.0] * n, [600.0] * n).jacobian(theta)   # the stops are the kernel's
    d = np.zeros(n)
    ok = _posture_optimal_step(theta, np.ascontiguousarray(jac), lo, hi, float(e[0]), float(e[1]),
                              np.ones(n - 1), mu, np.zeros((n + 2, n + 2)), np.zeros(n + 2),
                              np.zeros(n, dtype=np.bool_), d)
    return ok, d, jac


@pytest.mark.parametrize("n", [3, 5, 9])
def test_the_posture_optimal_step_makes_the_hand_step_and_is_the_constrained_optimum(n):
    """posture_optimal_step (the line guard's move) with no stop in the way: J d = e exactly, and d
    is the minimiser of sum f_i(theta + d)^2 + mu |d|^2 under that constraint (the KKT system
    solved by numpy), so no other step of the same hand motion leaves a smaller posture error."""
    rng = np.random.default_rng(n)
    links = rng.uniform(3.0, 9.0, n)
    theta = np.radians(rng.uniform(60.0, 160.0, n))
    lo, hi = np.full(n, -10.0), np.full(n, 10.0)
    e = np.array([0.3, -0.5])
    mu = 0.1
    ok, d, J = _optimal_step(n, theta, links, lo, hi, e, mu)
    assert ok
    assert np.allclose(J @ d, e, atol=1e-9)
    F = constraint_matrix(np.ones(n - 1))
    H = F.T @ F + mu * np.eye(n)
    K = np.block([[H, J.T], [J, np.zeros((2, 2))]])
    ref = np.linalg.solve(K, np.concatenate([-(F.T @ (F @ theta)), e]))[:n]
    assert np.allclose(d, ref, atol=1e-9)
    cost = lambda x: float(np.sum((F @ (theta + x)) ** 2) + mu * x @ x)  # noqa: E731
    for _ in range(20):   # any other step of the same hand motion costs more
        z = rng.normal(size=n)
        z -= np.linalg.pinv(J) @ (J @ z)
        assert cost(d + 0.05 * z) > cost(d)


def test_the_posture_optimal_step_holds_the_stops_and_says_when_it_cannot_move():
    """A joint the step would push past its stop goes onto the stop and is held there, the others
    make the hand step; with every joint pinned there is no step (False, d = 0)."""
    n = 5
    links = np.array([6.0, 5.0, 4.0, 3.0, 2.0])
    theta = np.radians([40.0, 150.0, 150.0, 150.0, 150.0])
    free = _optimal_step(n, theta, links, np.full(n, -10.0), np.full(n, 10.0), np.array([0.4, 0.2]), 0.1)[1]
    j = int(np.argmax(np.abs(free)))
    lo, hi = np.full(n, -10.0), np.full(n, 10.0)
    if free[j] > 0:
        hi[j] = theta[j] + 0.25 * free[j]
    else:
        lo[j] = theta[j] + 0.25 * free[j]
    ok, d, J = _optimal_step(n, theta, links, lo, hi, np.array([0.4, 0.2]), 0.1)
    assert ok
    assert np.all(theta + d <= hi + 1e-12) and np.all(theta + d >= lo - 1e-12)
    assert abs(d[j] - 0.25 * free[j]) < 1e-12          # onto the stop
    assert np.allclose(J @ d, [0.4, 0.2], atol=1e-9)  # the others make up the hand step
    ok, d, _ = _optimal_step(n, theta, links, theta.copy(), theta.copy(), np.array([0.4, 0.2]), 0.1)
    assert not ok and not d.any()
