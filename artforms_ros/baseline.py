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


def run_dls_experiment(cfg, segments: int, *, mu: float = 0.5, null_gain: float | None = None):
    """The DLS comparator on the same targets, sequencing and metrics as the planner's in-process
    experiment (``artforms compare``). ``null_gain`` defaults to the planner's postural gain
    (lambda / joint_scale), applied in the Jacobian's null space. Returns SegmentMetrics rows."""
    import time

    from task_sim.sequencer import RESTART_HOME, RESTART_SEGMENT

    from .experiment import make_sequencer
    from .metrics import SegmentMetrics, accumulate_step, new_accumulator
    from .planner import ArtformsPlanner

    planner = ArtformsPlanner(cfg)   # for the arm model, home posture and sequencing only
    arm = planner.arm
    gain = cfg["lambda"] / cfg["joint_scale"] if null_gain is None else null_gain
    ctl = DLSController(arm.links, arm.min_joints, arm.max_joints, mu=mu, step=cfg["step_length"], acura=cfg["acura"],
                        kv=np.asarray(cfg["kv"]), null_gain=gain)
    inv_q = 1.0 / np.asarray(planner.ltm.config.quantization)
    theta = arm.clamp(planner.home)
    start = theta.copy()
    rows = []
    for plan in make_sequencer(cfg, planner, segments):
        if plan.restart == RESTART_HOME:
            theta = arm.clamp(planner.home)
        elif plan.restart == RESTART_SEGMENT:
            theta = start.copy()
        start = theta.copy()
        tgt = np.asarray(plan.target)
        acc = new_accumulator()
        prev = np.zeros(len(theta) + 2)
        h0 = arm.hand(theta)
        t0 = time.perf_counter()
        done = False
        for _ in range(cfg["max_steps_per_segment"]):
            h = arm.hand(theta)
            r = tgt - h
            dist = float(np.hypot(*r))
            if dist <= cfg["acura"]:
                done = True
                break
            before = theta.copy()
            ctl.segment(theta, tgt, max_steps=1)
            h1 = arm.hand(theta)
            d = r / dist
            accumulate_step(acc, theta, theta - before, h1[0] - h[0], h1[1] - h[1], d[0], d[1], False,
                            np.asarray(cfg["kv"], dtype=np.float64), np.concatenate([d, before]), prev, inv_q,
                            cfg["general"])
        rows.append(SegmentMetrics.from_accumulator(
            acc, segment=plan.segment, target_index=plan.target_index, target=tgt, completed=done,
            pathlength=float(np.hypot(*(tgt - h0))), memory_vectors=0, memory_fraction=0.0,
            wall_time_s=time.perf_counter() - t0))
    return rows
