"""SERVO dynamics: closed-form 2-link check, general n-link mass matrix, energy, joint stops, contact."""

import numpy as np
import pytest

from artforms_ros.core.arm import _joint_positions
from artforms_ros.core.errors import ConfigError
from servo_sim.dynamics import ArmDynamics, ArmDynamicsConfig, link_contacts

G = 9.81


def textbook_2link(q, qd, m1, m2, l1, l2, lc1, lc2, I1, I2, g):
    """Spong's planar 2R arm (theta2 relative, 0 = straight). Our convention maps by
    theta1 = q1, theta2 = q2 - pi (link 2 direction is -(cos, sin) of q1 + q2)."""
    t1, t2 = q[0], q[1] - np.pi
    d1, d2 = qd
    M11 = m1 * lc1 ** 2 + m2 * (l1 ** 2 + lc2 ** 2 + 2 * l1 * lc2 * np.cos(t2)) + I1 + I2
    M12 = m2 * (lc2 ** 2 + l1 * lc2 * np.cos(t2)) + I2
    M22 = m2 * lc2 ** 2 + I2
    hh = -m2 * l1 * lc2 * np.sin(t2)
    c = np.array([hh * (2 * d1 * d2 + d2 ** 2), -hh * d1 ** 2])
    gv = np.array([(m1 * lc1 + m2 * l1) * g * np.cos(t1) + m2 * lc2 * g * np.cos(t1 + t2),
                   m2 * lc2 * g * np.cos(t1 + t2)])
    return np.array([[M11, M12], [M12, M22]]), c + gv


@pytest.mark.parametrize("model", ["rod", "point"])
def test_two_link_matches_closed_form(model):
    m1, m2, l1, l2 = 2.0, 1.5, 1.0, 0.8
    dyn = ArmDynamics(ArmDynamicsConfig(links=[l1, l2], masses=[m1, m2], link_model=model, gravity=G))
    if model == "rod":
        lc1, lc2, I1, I2 = l1 / 2, l2 / 2, m1 * l1 ** 2 / 12, m2 * l2 ** 2 / 12
    else:
        lc1, lc2, I1, I2 = l1, l2, 0.0, 0.0
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-np.pi, 2 * np.pi, 2)
        qd = rng.normal(0, 2, 2)
        tau = rng.normal(0, 5, 2)
        M_ref, h_ref = textbook_2link(q, qd, m1, m2, l1, l2, lc1, lc2, I1, I2, G)
        np.testing.assert_allclose(dyn.mass_matrix(q), M_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(dyn.bias(q, qd), h_ref, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(dyn.forward(q, qd, tau), np.linalg.solve(M_ref, tau - h_ref), rtol=1e-10, atol=1e-10)


def _com_positions(q, cfg):
    pts = np.zeros((len(q) + 1, 2))
    _joint_positions(np.asarray(q, dtype=np.float64), cfg.links, pts)
    frac = 0.5 if cfg.link_model == "rod" else 1.0
    return pts[:-1] + frac * (pts[1:] - pts[:-1])


def test_n_link_mass_matrix_matches_jacobian_form():
    """M = sum_i m_i Jv_i^T Jv_i + I_i Jw_i^T Jw_i with Jv from finite differences of the arm core's
    joint positions - an independent route to the same matrix for n = 6."""
    cfg = ArmDynamicsConfig(links=[1.0, 0.7, 0.9, 0.5, 0.8, 0.6], masses=[3, 2, 2.5, 1, 1.5, 0.5], gravity=0.0)
    dyn = ArmDynamics(cfg)
    q = np.random.default_rng(0).uniform(0, 2 * np.pi, 6)
    eps = 1e-6
    J = np.zeros((6, 2, 6))
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = eps
        J[:, :, j] = (_com_positions(q + dq, cfg) - _com_positions(q - dq, cfg)) / (2 * eps)
    M_ref = sum(cfg.masses[i] * J[i].T @ J[i] for i in range(6))
    for i in range(6):
        jw = np.zeros(6)
        jw[: i + 1] = 1.0
        M_ref += cfg.inertias[i] * np.outer(jw, jw)
    np.testing.assert_allclose(dyn.mass_matrix(q), M_ref, rtol=1e-7, atol=1e-8)


@pytest.mark.parametrize("n,gravity", [(4, G), (7, 0.0)])
def test_energy_conserved_10s_without_torque_or_friction(n, gravity):
    """RK4 at 1 kHz over 10 s of a chaotic free chain: |E(t) - E(0)| <= 1e-6 of the energy scale
    (total mass * g * reach + initial kinetic energy). Measured drift is about 1e-7 of it."""
    cfg = ArmDynamicsConfig.uniform(n, link=1.0, mass=1.0, gravity=gravity)
    dyn = ArmDynamics(cfg)
    rng = np.random.default_rng(n)
    q0 = rng.uniform(0, 2 * np.pi, n)
    qd0 = rng.normal(0, 1.5, n)
    lq, lqd = dyn.simulate(q0, qd0, np.zeros(n), duration=10.0, dt=1e-3)
    assert lq.shape[0] == 10000
    e0 = sum(dyn.energy(q0, qd0))
    energies = np.array([sum(dyn.energy(a, b)) for a, b in zip(lq[::20], lqd[::20])])
    scale = cfg.masses.sum() * max(gravity, 1.0) * cfg.links.sum() + dyn.energy(q0, qd0)[0]
    assert np.max(np.abs(energies - e0)) <= 1e-6 * scale
    assert np.max(np.abs(lqd)) > 0.5  # it really moved


def test_friction_only_dissipates():
    cfg = ArmDynamicsConfig.uniform(3, friction=0.3, gravity=G)
    dyn = ArmDynamics(cfg)
    q0, qd0 = np.array([0.2, 2.0, 2.5]), np.array([1.0, -1.0, 2.0])
    lq, lqd = dyn.simulate(q0, qd0, np.zeros(3), duration=3.0)
    e = np.array([sum(dyn.energy(a, b)) for a, b in zip(lq, lqd)])
    assert np.all(np.diff(e) <= 1e-9)
    assert e[-1] < e[0] - 1.0


def test_joint_never_passes_its_stop():
    lo = np.radians([-30.0, 100.0, 120.0])
    hi = np.radians([30.0, 200.0, 220.0])
    cfg = ArmDynamicsConfig.uniform(3, torque_limits=[40, 40, 40], min_joints=lo, max_joints=hi, gravity=G)
    dyn = ArmDynamics(cfg)
    q0 = np.radians([0.0, 150.0, 170.0])
    for tau in ([40.0, -40.0, 40.0], [-40.0, 40.0, -40.0], [0.0, 0.0, 0.0]):
        lq, lqd = dyn.simulate(q0, np.array([3.0, -4.0, 5.0]), np.array(tau), duration=2.0)
        assert np.all(lq >= lo) and np.all(lq <= hi)
    # pushed into the stops (horizontal plane) it ends resting on them
    cfg = ArmDynamicsConfig.uniform(3, torque_limits=40.0, min_joints=lo, max_joints=hi, gravity=0.0)
    lq, lqd = ArmDynamics(cfg).simulate(q0, np.zeros(3), np.array([40.0, -40.0, 40.0]), duration=2.0)
    assert np.all(lq >= lo) and np.all(lq <= hi)
    np.testing.assert_allclose(lq[-1], [hi[0], lo[1], hi[2]], atol=1e-5)
    assert np.all(np.abs(lqd[-1]) < 1e-3)


def test_stop_impact_never_adds_energy():
    lo, hi = np.array([-0.5, 2.0]), np.array([0.5, 4.0])
    cfg = ArmDynamicsConfig.uniform(2, min_joints=lo, max_joints=hi)
    dyn = ArmDynamics(cfg)
    q0, qd0 = np.array([0.0, 3.0]), np.array([4.0, -3.0])
    lq, lqd = dyn.simulate(q0, qd0, np.zeros(2), duration=3.0)
    e = np.array([dyn.energy(a, b)[0] for a, b in zip(lq, lqd)])
    assert np.all(np.diff(e) <= 1e-9 * e[0])
    assert e[-1] < e[0]


def test_contact_geometry():
    links = np.array([1.0, 1.0])
    q = np.array([0.0, np.pi])   # straight along +x: joints (0,0), (1,0), hand (2,0)
    obstacles = [(1.5, 0.3, 0.35), (0.5, -0.2, 0.1), (2.2, 0.0, 0.25)]
    cs = link_contacts(q, links, obstacles)
    got = {(c.link, c.obstacle): c for c in cs}
    assert set(got) == {(1, 0), (1, 2)}
    np.testing.assert_allclose(got[(1, 0)].point, [1.5, 0.0], atol=1e-12)
    assert got[(1, 0)].depth == pytest.approx(0.05)
    np.testing.assert_allclose(got[(1, 2)].point, [2.0, 0.0], atol=1e-12)  # beyond the hand: the end point
    # a thick link touches the near miss
    cs = link_contacts(q, links, obstacles, link_radius=0.15)
    assert (0, 1) in {(c.link, c.obstacle) for c in cs}
    assert link_contacts(q, links, []) == []


@pytest.mark.parametrize("kw,field", [
    ({"links": [1.0]}, "links"),
    ({"links": [1.0, -1.0]}, "links"),
    ({"links": [1.0, 1.0], "masses": [1.0, 0.0]}, "masses"),
    ({"links": [1.0, 1.0], "masses": [1.0, 1.0, 1.0]}, "masses"),
    ({"links": [1.0, 1.0], "link_model": "beam"}, "link_model"),
    ({"links": [1.0, 1.0], "friction": -1.0}, "friction"),
    ({"links": [1.0, 1.0], "torque_limits": 0.0}, "torque_limits"),
    ({"links": [1.0, 1.0], "gravity": "down"}, "gravity"),
    ({"links": [1.0, 1.0], "inertias": [-1.0, 0.0]}, "inertias"),
    ({"links": [1.0, 1.0], "min_joints": [0.0, 3.0], "max_joints": [1.0, 2.0]}, "min_joints"),
])
def test_config_validation_names_field(kw, field):
    with pytest.raises(ConfigError, match=field):
        ArmDynamicsConfig(**kw)
