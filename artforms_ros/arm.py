"""Planar kinematic chain in the seed's angle convention (§2.4.2, Appendix C, §4.4.1.1).

    x = sum_i l_i cos(phi_i) (-1)^(i-1),   y = sum_i l_i sin(phi_i) (-1)^(i-1),
    phi_i = sum_{j<=i} theta_j                                    (i = 1..n, seed numbering)

so each joint after the base turns the chain by (theta_i - pi): 180 deg is straight and equal
joints below 180 deg give the "curvate" arm. Angles are radians here. The base sits at the
origin. Raising theta_j rotates the distal chain counter-clockwise about joint j, so the hand
Jacobian column j is z x (hand - p_j) with p_j the position of joint j.

The numba functions are the single home of the kinematics; ``PlanarArm`` wraps them with joint
stops and the ratchet for Python callers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from numba import njit

from .errors import ConfigError

RATCHET_LO = np.pi / 2.0
RATCHET_HI = np.pi


@njit(cache=True)
def fk(theta, links):
    """Hand position (x, y) of the chain."""
    x = 0.0
    y = 0.0
    phi = 0.0
    for i in range(theta.shape[0]):
        phi += theta[i]
        s = 1.0 if i % 2 == 0 else -1.0
        x += s * links[i] * np.cos(phi)
        y += s * links[i] * np.sin(phi)
    return x, y


@njit(cache=True)
def joint_positions(theta, links, out):
    """Fill out[(n+1), 2] with the base, each joint (elbow) and the hand."""
    out[0, 0] = 0.0
    out[0, 1] = 0.0
    phi = 0.0
    for i in range(theta.shape[0]):
        phi += theta[i]
        s = 1.0 if i % 2 == 0 else -1.0
        out[i + 1, 0] = out[i, 0] + s * links[i] * np.cos(phi)
        out[i + 1, 1] = out[i, 1] + s * links[i] * np.sin(phi)


@njit(cache=True)
def closest_on_segment(ax, ay, bx, by, cx, cy):
    """Closest point (px, py) on segment a-b to point c, and its distance to c."""
    dx = bx - ax
    dy = by - ay
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 <= 0.0 else ((cx - ax) * dx + (cy - ay) * dy) / L2
    t = min(max(t, 0.0), 1.0)
    px = ax + t * dx
    py = ay + t * dy
    return px, py, np.sqrt((px - cx) ** 2 + (py - cy) ** 2)


@njit(cache=True)
def jacobian(theta, links, pts, jac):
    """Hand Jacobian d(x, y)/d(theta) into jac[2, n]; pts is (n+1, 2) scratch."""
    joint_positions(theta, links, pts)
    n = theta.shape[0]
    hx = pts[n, 0]
    hy = pts[n, 1]
    for j in range(n):
        jac[0, j] = -(hy - pts[j, 1])
        jac[1, j] = hx - pts[j, 0]


@njit(cache=True)
def project_null(jac, v):
    """v -= J^T (J J^T)^-1 J v in place: the part of joint change v that leaves the hand still (to
    first order). Near a singularity (det(J J^T) ~ 0) v is zeroed."""
    n = v.shape[0]
    a = 0.0
    b = 0.0
    c = 0.0
    r0 = 0.0
    r1 = 0.0
    for j in range(n):
        a += jac[0, j] * jac[0, j]
        b += jac[0, j] * jac[1, j]
        c += jac[1, j] * jac[1, j]
        r0 += jac[0, j] * v[j]
        r1 += jac[1, j] * v[j]
    det = a * c - b * b
    if det <= 1e-12 * (a * c + 1e-300):
        for j in range(n):
            v[j] = 0.0
        return
    u0 = (c * r0 - b * r1) / det
    u1 = (a * r1 - b * r0) / det
    for j in range(n):
        v[j] -= jac[0, j] * u0 + jac[1, j] * u1


@njit(cache=True)
def clamp_joints(theta, lo, hi, out):
    """out = clip(theta, lo, hi); returns True when any joint hit a stop."""
    hit = False
    for i in range(theta.shape[0]):
        v = theta[i]
        if v < lo[i]:
            v = lo[i]
            hit = True
        elif v > hi[i]:
            v = hi[i]
            hit = True
        out[i] = v
    return hit


@njit(cache=True)
def ratchet_update(theta, lo, hi, engaged):
    """Engage the ratchet once every non-base joint lies in [90, 180] deg (§4.4.1.1):
    from then on 90 and 180 deg are hard stops (tightening, never loosening, the limits)."""
    if engaged:
        return True
    for i in range(1, theta.shape[0]):
        if theta[i] < RATCHET_LO or theta[i] > RATCHET_HI:
            return False
    for i in range(1, theta.shape[0]):
        if lo[i] < RATCHET_LO:
            lo[i] = RATCHET_LO
        if hi[i] > RATCHET_HI:
            hi[i] = RATCHET_HI
    return True


@dataclass
class PlanarArm:
    """A planar chain with joint stops and optional ratcheting. Angles in radians."""

    links: np.ndarray
    min_joints: np.ndarray
    max_joints: np.ndarray
    ratchet: bool = False
    ratchet_engaged: bool = field(default=False)

    def __post_init__(self) -> None:
        self.links = np.asarray(self.links, dtype=np.float64).copy()
        n = self.links.shape[0]
        if n < 2:
            raise ConfigError(f"an arm needs at least 2 joints, got {n} links")
        if not np.all(np.isfinite(self.links)) or np.any(self.links <= 0):
            raise ConfigError(f"link lengths must be finite and > 0, got {self.links}")
        self.min_joints = _vec(self.min_joints, n, "min_joints")
        self.max_joints = _vec(self.max_joints, n, "max_joints")
        if np.any(self.min_joints >= self.max_joints):
            raise ConfigError(f"every min_joints must be below max_joints; got min {np.degrees(self.min_joints)} "
                              f"max {np.degrees(self.max_joints)} (deg)")
        self._base_lo = self.min_joints.copy()
        self._base_hi = self.max_joints.copy()
        self._pts = np.zeros((n + 1, 2))
        self._jac = np.zeros((2, n))

    @property
    def num_joints(self) -> int:
        return int(self.links.shape[0])

    @property
    def reach(self) -> float:
        return float(self.links.sum())

    def hand(self, theta: Sequence[float]) -> np.ndarray:
        return np.array(fk(np.asarray(theta, dtype=np.float64), self.links))

    def positions(self, theta: Sequence[float]) -> np.ndarray:
        out = np.zeros((self.num_joints + 1, 2))
        joint_positions(np.asarray(theta, dtype=np.float64), self.links, out)
        return out

    def jacobian(self, theta: Sequence[float]) -> np.ndarray:
        jac = np.zeros((2, self.num_joints))
        jacobian(np.asarray(theta, dtype=np.float64), self.links, self._pts, jac)
        return jac

    def clamp(self, theta: Sequence[float]) -> np.ndarray:
        out = np.zeros(self.num_joints)
        clamp_joints(np.asarray(theta, dtype=np.float64), self.min_joints, self.max_joints, out)
        return out

    def update_ratchet(self, theta: Sequence[float]) -> bool:
        if self.ratchet:
            self.ratchet_engaged = bool(ratchet_update(np.asarray(theta, dtype=np.float64), self.min_joints,
                                                       self.max_joints, self.ratchet_engaged))
        return self.ratchet_engaged

    def reset_limits(self) -> None:
        self.min_joints[:] = self._base_lo
        self.max_joints[:] = self._base_hi
        self.ratchet_engaged = False

    def reachable(self, point: Sequence[float], margin: float = 0.0) -> bool:
        """Whether ``point`` lies within the annulus the links can span (joint stops aside)."""
        r = float(np.hypot(*np.asarray(point, dtype=np.float64)))
        longest = float(self.links.max())
        inner = max(0.0, 2.0 * longest - self.reach)
        return inner + margin <= r <= self.reach - margin


def _vec(value: Sequence[float], n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).reshape(-1).copy()
    if arr.shape[0] != n:
        raise ConfigError(f"{name} has {arr.shape[0]} entries but the arm has {n} joints")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr}")
    return arr
