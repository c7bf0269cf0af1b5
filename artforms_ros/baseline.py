"""The analytic comparator: damped-least-squares (DLS) resolved-rate control of the same arm.

Unlike the planner it needs the kinematic model (the Jacobian). Each step moves the hand one
step length toward the target: dtheta = J^T (J J^T + mu^2 I)^-1 dx, optionally plus a
null-space term pulling toward the curvate posture (the same objective as eq. 4.7), so the
two can be compared on the same targets and metrics.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .arm import clamp_joints, fk, jacobian
from .constraints import postural_step


@njit(cache=True)
def dls_step(theta, links, dx, dy, mu, pts, jac, out):
    """out = J^T (J J^T + mu^2 I)^-1 (dx, dy) for the 2 x n hand Jacobian."""
    jacobian(theta, links, pts, jac)
    n = theta.shape[0]
    a = mu * mu
    b = 0.0
    d = mu * mu
    for j in range(n):
        a += jac[0, j] * jac[0, j]
        b += jac[0, j] * jac[1, j]
        d += jac[1, j] * jac[1, j]
    det = a * d - b * b
    u = (d * dx - b * dy) / det
    v = (-b * dx + a * dy) / det
    for j in range(n):
        out[j] = jac[0, j] * u + jac[1, j] * v


@njit(cache=True)
def dls_segment(theta, tx, ty, links, lo, hi, step, acura, mu, kv, null_gain, max_steps, pts, jac, dth, ddj):
    """Run a straight-line segment with DLS; returns (completed, steps). theta updated in place."""
    n = theta.shape[0]
    trial = np.empty(n)
    steps = 0
    while steps < max_steps:
        hx, hy = fk(theta, links)
        rx = tx - hx
        ry = ty - hy
        dist = np.sqrt(rx * rx + ry * ry)
        if dist <= acura:
            return True, steps
        s = min(step, dist)
        dls_step(theta, links, s * rx / dist, s * ry / dist, mu, pts, jac, dth)
        if null_gain > 0.0:
            # project the postural step into the Jacobian's null space: (I - J^+ J) ddj
            postural_step(theta, kv, null_gain, ddj)
            jx = 0.0
            jy = 0.0
            for j in range(n):
                jx += jac[0, j] * ddj[j]
                jy += jac[1, j] * ddj[j]
            dls_step(theta, links, jx, jy, 0.0, pts, jac, trial)
            for j in range(n):
                dth[j] += ddj[j] - trial[j]
        for j in range(n):
            trial[j] = theta[j] + dth[j]
        clamp_joints(trial, lo, hi, theta)
        steps += 1
    hx, hy = fk(theta, links)
    return np.sqrt((tx - hx) ** 2 + (ty - hy) ** 2) <= acura, steps


class DLSController:
    def __init__(self, links: np.ndarray, lo: np.ndarray, hi: np.ndarray, *, mu: float = 0.5, step: float = 1.0,
                 acura: float = 1.0, kv: np.ndarray | None = None, null_gain: float = 0.0):
        self.links, self.lo, self.hi = np.asarray(links, float), np.asarray(lo, float), np.asarray(hi, float)
        n = len(self.links)
        self.mu, self.step, self.acura, self.null_gain = float(mu), float(step), float(acura), float(null_gain)
        self.kv = np.ones(n - 1) if kv is None else np.asarray(kv, float)
        self._pts = np.zeros((n + 1, 2))
        self._jac = np.zeros((2, n))
        self._dth = np.zeros(n)
        self._ddj = np.zeros(n)

    def step_once(self, theta: np.ndarray, direction: np.ndarray) -> np.ndarray:
        dls_step(theta, self.links, float(direction[0]), float(direction[1]), self.mu, self._pts, self._jac, self._dth)
        return self._dth.copy()

    def segment(self, theta: np.ndarray, target: np.ndarray, max_steps: int = 1000) -> tuple[bool, int]:
        done, steps = dls_segment(theta, float(target[0]), float(target[1]), self.links, self.lo, self.hi, self.step,
                                  self.acura, self.mu, self.kv, self.null_gain, max_steps, self._pts, self._jac,
                                  self._dth, self._ddj)
        return bool(done), int(steps)
