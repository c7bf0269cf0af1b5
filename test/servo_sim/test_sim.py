"""ServoSimulator: feedforward learning over repetitions, persistence, hold/settle, state/contacts."""

import numpy as np
import pytest

from artforms_ros.core.arm import _fk
from artforms_ros.core.errors import ConfigError, MemoryFileError
from servo_sim.controller import ControllerConfig
from servo_sim.dynamics import ArmDynamicsConfig
from servo_sim.sim import T_SEG, ServoConfig, ServoSimulator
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


@pytest.mark.parametrize("training", ["desired", "observed"])
def test_both_training_modes_learn(training):
    pd, traj = _sim(ff=False)
    rms_pd = run_repetitions(pd, traj, 1, pd.step_time)[0]
    ff, _ = _sim(ff=True, training=training)
    rms_ff = run_repetitions(ff, traj, 4, ff.step_time)
    assert rms_ff[-1] < 0.5 * rms_pd and rms_ff[-1] < rms_ff[0]


def test_feedback_error_learning_step_is_the_delta_rule_at_the_desired_state():
    """One tick of 'desired' training: the CMAC at the desired state moves by eta (tau - ff)
    (rectangular fields: the eq. 4.8 delta rule toward the applied torque, whose error is the
    PD torque)."""
    sim, traj = _sim(ff=True, eta=0.3)
    sim.command(traj[1])
    sim.advance(0.05)
    before = sim.cmac.weights.copy()
    sim.advance(0.001)
    st = sim.state()
    sim.sc[T_SEG] -= 0.001                   # the desired state of the tick just run
    x = np.concatenate(sim.desired())
    sim.sc[T_SEG] += 0.001
    after = sim.cmac.lookup(x)
    sim.cmac.weights[:] = before
    y0 = sim.cmac.lookup(x)
    np.testing.assert_allclose(y0, st.feedforward, atol=1e-12)
    np.testing.assert_allclose(after - y0, 0.3 * (st.effort - st.feedforward), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(st.effort - st.feedforward, st.feedback, rtol=1e-12)   # unsaturated


def test_learning_without_feedforward_trains_but_applies_nothing():
    sim, traj = _sim(ff=True)
    sim.feedforward_enabled = False
    run_repetitions(sim, traj, 1, sim.step_time)
    assert sim.cmac.memory_vectors() > 0
    assert np.all(sim.state().feedforward == 0.0)


def test_trained_feedforward_carries_over_to_the_reversed_path():
    """Trained on a loop, frozen, the feedforward also helps on the same loop run backwards
    (same postures, opposite velocities): it is a function of the desired state, not of time."""
    ff, traj = _sim(ff=True)
    run_repetitions(ff, traj, 3, ff.step_time)
    back = traj[::-1].copy()
    pd, _ = _sim(ff=False)
    pd.reset(back[0])
    rms_pd = run_repetitions(pd, back, 1, pd.step_time)[0]
    ff.reset(back[0])
    ff.learning_enabled = False
    assert run_repetitions(ff, back, 1, ff.step_time)[0] < 0.85 * rms_pd   # measured 0.67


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
    np.testing.assert_allclose(st.hand, _fk(st.position, links))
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
