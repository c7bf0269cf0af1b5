"""Damped-least-squares (DLS) resolved-rate control with joint stops, as kernels: the comparator's
step and segment (``studies.baseline`` runs them as ``artforms compare``) and the move the
planner's stall detour borrows (``planner._detour_move``). Model-based: they need the Jacobian.

Each step moves the hand one step length toward the target: dtheta = J^T (J J^T + mu^2 I)^-1 dx
over the joints not held at a stop, plus a null-space term pulling toward the curvate posture (the
same objective as eq. 4.7) and away from the joint stops, clamped to the stops, with the ratchet."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from artforms_ros.core.arm import _clamp_joints, _fk, _jacobian, _ratchet_update, _stop_aware_dls, _to_target
from artforms_ros.core.constraints import _postural_step

__all__ = ["DLSScratch", "_dls_step", "_dls_move", "_dls_segment"]


class DLSScratch(NamedTuple):
    """Scratch arrays of the DLS kernels for an ``n``-joint arm (:meth:`allocate`)."""

    pts: np.ndarray      # float64[n+1, 2]: joint positions (lu)
    jac: np.ndarray      # float64[2, n]: hand Jacobian (lu / rad)
    frozen: np.ndarray   # bool[n]: joints held at a stop by the active set
    ddj: np.ndarray      # float64[n]: the null-space pull (rad)
    proj: np.ndarray     # float64[n]: its part that would move the hand (rad)
    dth: np.ndarray      # float64[n]: dls_segment's move (rad)

    @classmethod
    def allocate(cls, n: int) -> "DLSScratch":
        return cls(pts=np.zeros((n + 1, 2)), jac=np.zeros((2, n)), frozen=np.zeros(n, dtype=np.bool_),
                   ddj=np.zeros(n), proj=np.zeros(n), dth=np.zeros(n))


@njit(cache=True)
def _dls_step(theta, links, dx, dy, mu, pts, jac, out):
    """out = J^T (J J^T + mu^2 I)^-1 (dx, dy) for the 2 x n hand Jacobian.

    theta           float64[n]     posture (rad)
    links           float64[n]     link lengths (lu)
    dx, dy          float          the hand step (lu)
    mu              float          damping (lu)
    pts, jac        float64[n+1, 2], float64[2, n]  scratch
    out             float64[n]     out: the joint step (rad)
    """
    _jacobian(theta, links, pts, jac)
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
def _dls_move(theta, arm, ex, ey, mu2, kv, null_gain, limit_gain, sc, dth):
    """The comparator's joint move for the hand step (ex, ey) lu at ``theta``, into ``dth``: the
    active-set DLS step over the joints the stops leave free (``_stop_aware_dls``, damping
    ``mu2`` lu^2), plus, projected into the null space of the free joints' Jacobian, null_gain
    times the postural step of eq. 4.7 and limit_gain times the pull toward the middle of each
    joint's range, (mid - theta) / half-range (rad).

    theta           float64[n]     posture (rad)
    arm             ArmArrays      links and stops
    ex, ey          float          the hand step (lu)
    mu2             float          damping (lu^2)
    kv              float64[n-1]   the K vector of eq. 4.7
    null_gain       float          weight of the postural step in the null space
    limit_gain      float          weight of the pull toward the middle of the joint ranges
    sc              DLSScratch     scratch (its ``dth`` unused here)
    dth             float64[n]     out: the joint move (rad)
    """
    links, lo, hi = arm.links, arm.lo, arm.hi
    pts, jac, frozen, ddj, proj = sc.pts, sc.jac, sc.frozen, sc.ddj, sc.proj
    n = theta.shape[0]
    _jacobian(theta, links, pts, jac)
    _stop_aware_dls(theta, lo, hi, jac, ex, ey, mu2, frozen, dth)
    if null_gain > 0.0 or limit_gain > 0.0:
        if null_gain > 0.0:
            _postural_step(theta, kv, null_gain, ddj)
        else:
            for j in range(n):
                ddj[j] = 0.0
        if limit_gain > 0.0:
            for j in range(n):
                half = 0.5 * (hi[j] - lo[j])
                ddj[j] += limit_gain * (0.5 * (hi[j] + lo[j]) - theta[j]) / half
        # (I - J_f^+ J_f) ddj over the free joints
        jx = 0.0
        jy = 0.0
        for j in range(n):
            if frozen[j]:
                ddj[j] = 0.0
            jx += jac[0, j] * ddj[j]
            jy += jac[1, j] * ddj[j]
        _stop_aware_dls(theta, lo, hi, jac, jx, jy, 1e-12, frozen, proj)
        for j in range(n):
            if not frozen[j]:
                dth[j] += ddj[j] - proj[j]


@njit(cache=True)
def _dls_segment(theta, tx, ty, arm, step, acura, mu, kv, null_gain, limit_gain, ratchet, engaged, max_steps, sc):
    """Run a straight-line segment with DLS; returns (completed, steps). theta updated in place;
    the stops ``arm.lo``/``arm.hi`` are tightened in place when the ratchet engages (engaged[0]).

    Stop handling, as the planner's arm has it and more: the task step is the active-set DLS step
    (stop_aware_dls: joints at a stop that would be pushed further out are frozen and the step is
    re-solved on the others), the result is clamped to the stops, and the ratchet (section
    4.4.1.1) engages as in the planner. The null-space term is null_gain times the postural step
    of eq. 4.7 plus limit_gain times a joint-limit-avoidance pull toward the middle of each joint's
    range, (mid - theta) / half-range (radians per step at a stop), both projected into the null
    space of the free joints' Jacobian.

    theta           float64[n]     posture (rad), updated
    tx, ty          float          target (lu)
    arm             ArmArrays      links and stops (tightened by the ratchet)
    step, acura     float          hand step and target radius (lu)
    mu              float          damping (lu)
    kv, null_gain, limit_gain      as :func:`_dls_move`
    ratchet         bool           the seed's ratchet is on
    engaged         bool[1]        the ratchet's state, updated
    max_steps       int            steps at most
    sc              DLSScratch     scratch (``sc.dth``: the last move)
    """
    links, lo, hi = arm.links, arm.lo, arm.hi
    dth = sc.dth
    n = theta.shape[0]
    trial = np.empty(n)
    steps = 0
    while steps < max_steps:
        hx, hy, rx, ry, dist = _to_target(theta, links, tx, ty)
        if dist <= acura:
            return True, steps
        s = min(step, dist)
        _dls_move(theta, arm, s * rx / dist, s * ry / dist, mu * mu, kv, null_gain, limit_gain, sc, dth)
        for j in range(n):
            trial[j] = theta[j] + dth[j]
        _clamp_joints(trial, lo, hi, theta)
        if ratchet:
            engaged[0] = _ratchet_update(theta, lo, hi, engaged[0])
        steps += 1
    hx, hy = _fk(theta, links)
    return np.sqrt((tx - hx) ** 2 + (ty - hy) ** 2) <= acura, steps
