import math

import numpy as np
import pytest

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.critics import AGC_OK, _agc
from artforms_ros.core.heuristics import _suggest
from artforms_ros.core.rng import make_state


def setup(n):
    links = np.full(n, 37.0 / n)
    return PlanarArm(links, np.full(n, -10.0), np.full(n, 10.0)), np.zeros((n + 1, 2)), np.zeros((2, n))


@pytest.mark.parametrize("n", [3, 6, 9])
def test_berkinblitt_reduces_the_hand_target_distance(n):
    arm, pts, jac = setup(n)
    rng = np.random.default_rng(n)
    st = make_state(1)
    improved = 0
    for _ in range(200):
        th = np.r_[rng.uniform(0, 2 * math.pi), rng.uniform(math.radians(100), math.radians(170), n - 1)]
        h = arm.hand(th)
        tgt = h + rng.normal(size=2) * 5
        d = (tgt - h) / np.linalg.norm(tgt - h)
        out = np.zeros(n)
        assert _suggest(6, th, arm.links, d[0], d[1], math.radians(2), st, pts, jac, out) == 0
        assert np.max(np.abs(out)) == pytest.approx(math.radians(2))
        # first order: a small move along the suggestion always closes the distance
        eps = 1e-4
        assert np.linalg.norm(tgt - arm.hand(th + eps * out)) < np.linalg.norm(tgt - h)
        # the AGC-scaled unit step closes it in the vast majority of cases
        dth = out.copy()
        trial = np.zeros(n)
        status, sx, sy = _agc(th, h[0], h[1], dth, arm.links, arm.min_joints, arm.max_joints, 1.0, 0.8, 1.2, 5, 1e9, trial)
        if status == AGC_OK and np.linalg.norm(tgt - arm.hand(trial)) < np.linalg.norm(tgt - h):
            improved += 1
    assert improved >= 190


@pytest.mark.parametrize("mode", [0, 1, 2, 3, 4, 5])
def test_random_modes_stay_within_max_step(mode):
    arm, pts, jac = setup(5)
    st = make_state(mode)
    th = np.radians([80, 120, 130, 140, 150])
    for _ in range(50):
        out = np.zeros(5)
        code = _suggest(mode, th, arm.links, 0.6, 0.8, 0.03, st, pts, jac, out)
        assert code in (0, 5)
        assert np.all(np.abs(out) <= 0.03 + 1e-15)
        if mode == 1:
            np.testing.assert_allclose(np.abs(out), np.abs(out[0]))
        if mode == 2:
            assert np.all(np.sign(out) == np.sign(out[0]))
        if mode == 3:
            assert np.all(np.diff(np.abs(out)) >= 0)
        if mode in (4, 5):
            assert np.abs(out[0]) >= np.max(np.abs(out[1:]))
            assert np.all(np.diff(np.abs(out[1:])) >= 0)
