"""SERVO controller: quintic interpolation continuity, gains, configuration checks."""

import numpy as np
import pytest

from artforms_ros.core.errors import ConfigError
from servo_sim.controller import ControllerConfig, quintic_coefficients, quintic_sample
from servo_sim.dynamics import ArmDynamics, ArmDynamicsConfig
from servo_sim.sim import ServoConfig, ServoSimulator


def test_quintic_meets_boundary_conditions():
    p0, v0, a0, p1 = np.array([0.1, -0.3]), np.array([0.5, 0.0]), np.array([-2.0, 1.0]), np.array([0.4, 0.2])
    T = 0.3
    c = quintic_coefficients(p0, v0, a0, p1, T)
    p, v, a = quintic_sample(c, T, 0.0)
    np.testing.assert_allclose([p, v, a], [p0, v0, a0], atol=1e-12)
    p, v, a = quintic_sample(c, T, T)
    np.testing.assert_allclose([p, v, a], [p1, 0 * p1, 0 * p1], atol=1e-9)
    p2, v2, a2 = quintic_sample(c, T, 5 * T)  # holds after the end
    np.testing.assert_allclose([p2, v2, a2], [p1, 0 * p1, 0 * p1], atol=1e-9)


def _sim(n=3, **ctrl):
    dyn = ArmDynamicsConfig.uniform(n, friction=0.2)
    return ServoSimulator(ServoConfig(dynamics=dyn, controller=ControllerConfig(feedforward=False, learning=False, **ctrl),
                                      initial_joints=np.radians([30.0] + [150.0] * (n - 1))))


def test_interpolation_continuous_at_joins():
    """A new command mid-segment and one at a segment end: desired position, velocity and
    acceleration are continuous across the join; the logged desired path has no jumps."""
    sim = _sim(step_time=0.2)
    q0 = sim.state().position
    sim.command(q0 + np.radians([2.0, -1.5, 1.0]))
    sim.advance(0.137)                       # mid-segment
    before = sim.desired()
    sim.command(q0 + np.radians([-1.0, 1.0, 2.0]))
    after = sim.desired()
    for b, a in zip(before, after):
        np.testing.assert_allclose(a, b, atol=1e-12)
    log1 = sim.advance(0.2, log=True)      # reaches the end exactly
    sim.command(q0)
    log2 = sim.advance(0.2, log=True)
    qdes = np.vstack([log1["q_des"], log2["q_des"]])
    v = np.diff(qdes, axis=0) / 1e-3
    acc = np.diff(v, axis=0) / 1e-3
    jerk = np.diff(acc, axis=0) / 1e-3
    # bounded jerk (no step in acceleration) at the 1 ms sampling: a jump in velocity or
    # acceleration would show up as a jerk of order 1e3-1e6
    assert np.max(np.abs(jerk)) < 60.0 * np.radians(3.0) / 0.2 ** 3 * 3


def test_coupled_gains_are_scaled_inertia():
    dyn = ArmDynamicsConfig.uniform(4)
    ctrl = ControllerConfig(bandwidth_hz=3.0, damping=0.8)
    q0 = np.radians([10.0, 140.0, 150.0, 160.0])
    sim = ServoSimulator(ServoConfig(dynamics=dyn, controller=ctrl, initial_joints=q0))
    M = ArmDynamics(dyn).mass_matrix(q0)
    w = 2 * np.pi * 3.0
    np.testing.assert_allclose(sim.kp, w * w * M, rtol=1e-12)
    np.testing.assert_allclose(sim.kd, 2 * 0.8 * w * M, rtol=1e-12)
    dec = ControllerConfig(gain_mode="decoupled").gains(M)
    assert np.count_nonzero(dec[0] - np.diag(np.diag(dec[0]))) == 0
    kp, kd = ControllerConfig(kp=[1, 2, 3, 4], kd=0.5).gains(M)
    np.testing.assert_allclose(np.diag(kp), [1, 2, 3, 4])
    np.testing.assert_allclose(np.diag(kd), [0.5] * 4)


def test_quantization_follows_step_time():
    a = ControllerConfig(step_time=0.4).quantization()
    b = ControllerConfig(step_time=0.2).quantization()
    assert a[0] == b[0] and b[1] == pytest.approx(2 * a[1]) and b[2] == pytest.approx(4 * a[2])
    cfg = ControllerConfig(cmac_quantization=(0.01, 0.02, 0.03)).cmac_config(3)
    assert cfg.input_dims == 9 and cfg.output_dims == 3
    assert cfg.quantization == (0.01,) * 3 + (0.02,) * 3 + (0.03,) * 3


@pytest.mark.parametrize("kw,field", [
    ({"eta": 0.0}, "eta"), ({"eta": 1.5}, "eta"), ({"step_time": -1}, "step_time"),
    ({"bandwidth_hz": float("nan")}, "bandwidth_hz"), ({"gain_mode": "auto"}, "gain_mode"),
    ({"kp": 1.0}, "kp"), ({"train_every": 0}, "train_every"), ({"feedforward": "yes"}, "feedforward"),
    ({"cmac_quantization": (0.1, 0.2)}, "cmac_quantization"), ({"cmac_generalization": 0}, "cmac_"),
    ({"cmac_field": "round"}, "cmac_"), ({"training": "applied"}, "training"),
])
def test_controller_config_validation(kw, field):
    with pytest.raises(ConfigError, match=field):
        ControllerConfig(**kw)
