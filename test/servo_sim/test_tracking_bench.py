"""servo_sim.tracking_bench: the planner-like loop is closed and bounded per step as asked, the
tracking benchmark learns (PD + CMAC below PD alone), and the speed figure is measured, not made up."""

import numpy as np
import pytest

from servo_sim.tracking_bench import home_posture, measure_speed, planner_like_loop, run_tracking_benchmark


@pytest.mark.parametrize("n", [3, 6])
def test_the_planner_like_loop_is_closed_and_steps_at_most_the_given_angle(n):
    traj = planner_like_loop(n, steps=30, max_step_deg=1.5, seed=4)
    steps = np.diff(np.vstack([traj, traj[:1]]), axis=0)
    assert traj.shape == (30, n) and np.degrees(np.abs(steps)).max() == pytest.approx(1.5)
    np.testing.assert_allclose(traj[0], home_posture(n))
    assert np.array_equal(traj, planner_like_loop(n, steps=30, max_step_deg=1.5, seed=4))


def test_the_feedforward_brings_the_tracking_error_below_pd_alone():
    res = run_tracking_benchmark(3, repetitions=6, trajectory=planner_like_loop(3, steps=16))
    pd, ff = np.asarray(res["pd"]), np.asarray(res["pd_cmac"])
    assert len(pd) == len(ff) == 6 and ff[-1] < 0.5 * pd[-1] and ff[-1] < ff[0]
    np.testing.assert_allclose(res["ratio"], ff / pd)


def test_the_speed_figure_is_simulated_time_over_measured_wall_time():
    sp = measure_speed(3, sim_seconds=2.0)
    assert 1.5 <= sp["sim_seconds"] <= 2.5 and sp["wall_seconds"] > 0        # whole command steps of the loop
    assert sp["speed_factor"] == pytest.approx(sp["sim_seconds"] / sp["wall_seconds"])
