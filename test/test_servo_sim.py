"""ServoSimulator: feedforward learning over repetitions, persistence, hold/settle, state/contacts."""

import numpy as np
import pytest

from artforms_ros.arm import fk
from artforms_ros.errors import ConfigError, MemoryFileError
from servo_sim.controller import ControllerConfig
from servo_sim.dynamics import ArmDynamicsConfig
from servo_sim.sim import ServoConfig, ServoSimulator
from servo_sim.tracking_bench import benchmark_arm, planner_like_loop, run_repetitions


def _sim(n=3, ff=True, obstacles=(), **ctrl):
    traj = planner_like_loop(n, steps=12)
    cfg = ServoConfig(dynamics=benchmark_arm(n), controller=ControllerConfig(feedforward=ff, learning=ff, **ctrl),
                      initial_joints=traj[0], obstacles=obstacles)
    return ServoSimulator(cfg), traj


def test_cmac_feedforward_reduces_tracking_error_over_repetitions():
    pd, traj = _sim(ff=False)
    rms_pd = run_repetitions(pd, traj, 3, pd.step_time)
    ff, _ = _sim(ff=True)
    rms_ff = run_repetitions(ff, traj, 4, ff.step_time)
    assert rms_ff[-1] < 0.5 * rms_pd[-1]
    assert rms_ff[-1] < rms_ff[0]
    assert ff.cmac.memory_vectors() > 0


def test_feedforward_save_load_round_trip(tmp_path):
    sim, traj = _sim()
    run_repetitions(sim, traj, 1, sim.step_time)
    path = sim.save_feedforward(tmp_path / "servo_ff.npz")
    assert not list(tmp_path.glob(".*.tmp"))          # atomic write left no temp file
    other, _ = _sim()
    other.load_feedforward(path)
    np.testing.assert_array_equal(other.cmac.weights, sim.cmac.weights)
    # the loaded memory drives the same motion
    a = run_repetitions(sim, traj, 1, sim.step_time)
    sim2, _ = _sim()
    sim2.load_feedforward(path)
    sim.load_feedforward(path)
    sim.reset(traj[0])
    sim.learning_enabled = sim2.learning_enabled = False
    assert run_repetitions(sim, traj, 1, sim.step_time) == run_repetitions(sim2, traj, 1, sim2.step_time)
    assert a[0] > 0
    mismatched, _ = _sim(cmac_generalization=16)
    with pytest.raises(MemoryFileError):
        mismatched.load_feedforward(path)
    (tmp_path / "bad.npz").write_bytes(path.read_bytes()[:200])
    with pytest.raises(MemoryFileError):
        other.load_feedforward(tmp_path / "bad.npz")


def test_command_settle_and_hold():
    sim, traj = _sim(ff=False)
    q0 = sim.state().position
    target = sim.command(q0 + np.radians([3.0, -2.0, 2.0]))
    assert not sim.settled()
    for _ in range(20):
        sim.advance(0.1)
        if sim.settled():
            break
    assert sim.settled()
    np.testing.assert_allclose(sim.state().position, target, atol=np.radians(0.5))
    # hold mid-motion: it stops near where it is and stays there
    sim.command(q0)
    sim.advance(0.1)
    here = sim.state().position
    sim.hold()
    sim.advance(1.5)
    assert sim.settled()
    np.testing.assert_allclose(sim.state().position, here, atol=np.radians(0.5))


def test_command_clamped_to_stops_and_never_passes():
    dyn = ArmDynamicsConfig.uniform(2, min_joints=[-0.5, 2.0], max_joints=[0.5, 4.0], torque_limits=100.0)
    sim = ServoSimulator(ServoConfig(dynamics=dyn, controller=ControllerConfig(step_time=0.1), initial_joints=[0.0, 3.0]))
    np.testing.assert_allclose(sim.command([2.0, 1.0]), [0.5, 2.0])
    log = sim.advance(1.0, log=True)
    assert np.all(log["q"] >= [-0.5, 2.0]) and np.all(log["q"] <= [0.5, 4.0])


def test_state_hand_and_contacts():
    links = np.array([1.0, 1.0, 1.0])
    sim, _ = _sim(obstacles=[(10.0, 10.0, 0.5)])
    st = sim.state()
    np.testing.assert_allclose(st.hand, fk(st.position, links))
    assert st.contacts == [] and st.position.shape == st.velocity.shape == st.effort.shape == (3,)
    elbow = sim.joint_positions()[1]
    sim.set_obstacles([(elbow[0], elbow[1], 0.1)])
    links_touching = {c.link for c in sim.state().contacts}
    assert links_touching == {0, 1}


def test_servo_config_validation():
    dyn = ArmDynamicsConfig.uniform(2, min_joints=[-1, -1], max_joints=[1, 1])
    with pytest.raises(ConfigError, match="initial_joints"):
        ServoConfig(dynamics=dyn, initial_joints=[2.0, 0.0])
    with pytest.raises(ConfigError, match="obstacles"):
        ServoConfig(dynamics=dyn, obstacles=[(0, 0)])
    with pytest.raises(ConfigError, match="dt"):
        ServoConfig(dynamics=dyn, dt=0.5)
    np.testing.assert_allclose(ServoConfig(dynamics=dyn).initial_joints, [0.0, 0.0])
