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
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np
from numba import njit

from artforms_ros.core.errors import ConfigError, JointStateError

RATCHET_LO = np.pi / 2.0
RATCHET_HI = np.pi


def check_joints(q: object, n: int, what: str = "posture") -> np.ndarray:
    """``q`` as a float64 vector of ``n`` finite joint values; JointStateError (a ValueError)
    naming ``what`` otherwise."""
    arr = np.asarray(q, dtype=np.float64).reshape(-1)
    if arr.shape[0] != n:
        raise JointStateError(f"{what} has {arr.shape[0]} joints, the arm has {n}")
    if not np.isfinite(arr).all():
        raise JointStateError(f"{what} is not finite: {arr}")
    return arr


@njit(cache=True)
def _fk(theta, links):
    """Hand position (x, y) of the chain.

    theta           float64[n]     posture (rad)
    links           float64[n]     link lengths (lu)
    """
    x = 0.0
    y = 0.0
    phi = 0.0
    for i in range(theta.shape[0]):
        phi += theta[i]
        s = 1.0 if i % 2 == 0 else -1.0
        x += s * links[i] * np.cos(phi)
        y += s * links[i] * np.sin(phi)
    return x, y


def hand_position(theta, links) -> tuple[float, float]:
    """The hand (x, y) in lu of the planar chain with link lengths ``links`` (lu) at posture
    ``theta`` (rad, relative joint angles as the seed's): the validating entry of the forward
    kinematics for callers outside the core (the hand_fk node, check-driver, playback).
    Raises JointStateError when the posture does not have one finite angle per link, ValueError
    when a link length is not finite and positive."""
    th = np.asarray(theta, dtype=np.float64).ravel()
    lk = np.asarray(links, dtype=np.float64).ravel()
    if not (np.all(np.isfinite(lk)) and np.all(lk > 0.0)):
        raise ValueError(f"link lengths must be finite and positive, got {lk.tolist()}")
    if th.shape != lk.shape:
        raise JointStateError(f"a posture of {th.size} joint angles for an arm of {lk.size} links; give one angle "
                              f"per joint, in the order of the links")
    if not np.all(np.isfinite(th)):
        raise JointStateError(f"the posture holds a non-finite joint angle: {th.tolist()}")
    x, y = _fk(th, lk)
    return float(x), float(y)


@njit(cache=True)
def _to_target(theta, links, tx, ty):
    """The hand (hx, hy) at posture ``theta``, the vector to target (tx, ty) from it and its
    length: (hx, hy, rx, ry, dist), all in lu.

    theta           float64[n]     posture (rad)
    links           float64[n]     link lengths (lu)
    tx, ty          float          target (lu)
    """
    hx, hy = _fk(theta, links)
    rx = tx - hx
    ry = ty - hy
    return hx, hy, rx, ry, np.sqrt(rx * rx + ry * ry)


@njit(cache=True)
def _joint_positions(theta, links, out):
    """Fill out[(n+1), 2] with the base, each joint (elbow) and the hand.

    theta           float64[n]     posture (rad)
    links           float64[n]     link lengths (lu)
    out             float64[n+1, 2]  out: the points (lu)
    """
    out[0, 0] = 0.0
    out[0, 1] = 0.0
    phi = 0.0
    for i in range(theta.shape[0]):
        phi += theta[i]
        s = 1.0 if i % 2 == 0 else -1.0
        out[i + 1, 0] = out[i, 0] + s * links[i] * np.cos(phi)
        out[i + 1, 1] = out[i, 1] + s * links[i] * np.sin(phi)


@njit(cache=True)
def _closest_on_segment(ax, ay, bx, by, cx, cy):
    """Closest point (px, py) on segment a-b to point c, and its distance to c.

    ax, ay, bx, by  float          the segment's ends (lu)
    cx, cy          float          the point (lu)
    """
    dx = bx - ax
    dy = by - ay
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 <= 0.0 else ((cx - ax) * dx + (cy - ay) * dy) / L2
    t = min(max(t, 0.0), 1.0)
    px = ax + t * dx
    py = ay + t * dy
    return px, py, np.sqrt((px - cx) ** 2 + (py - cy) ** 2)


@njit(cache=True)
def _jacobian(theta, links, pts, jac):
    """Hand Jacobian d(x, y)/d(theta) into jac[2, n]; pts is (n+1, 2) scratch.

    theta           float64[n]     posture (rad)
    links           float64[n]     link lengths (lu)
    pts             float64[n+1, 2]  scratch: the joint positions
    jac             float64[2, n]  out: the Jacobian (lu / rad)
    """
    _joint_positions(theta, links, pts)
    n = theta.shape[0]
    hx = pts[n, 0]
    hy = pts[n, 1]
    for j in range(n):
        jac[0, j] = -(hy - pts[j, 1])
        jac[1, j] = hx - pts[j, 0]


@njit(cache=True)
def _project_null(jac, v):
    """v -= J^T (J J^T)^-1 J v in place: the part of joint change v that leaves the hand still (to
    first order). Near a singularity (det(J J^T) ~ 0) v is zeroed.

    jac             float64[2, n]  the hand Jacobian at the posture
    v               float64[n]     the joint change (rad), projected in place
    """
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
def _project_null_stops(theta, lo, hi, jac, v, orig, frozen):
    """v := the part of joint change v that leaves the hand still (to first order) and that the
    stops let happen: a joint of ``theta`` at a stop that v would push further out is frozen (v 0
    there, its column of ``jac`` zeroed) and v is projected into the null space of the hand
    Jacobian of the free joints (:func:`_project_null`), the active set grown until no free joint
    pushes past its stop. ``orig`` (float64[n]) is scratch, ``frozen`` (bool[n]) is filled. The
    secondary task of a null-space method ranked under the hand's primary one: where the stops
    leave no null space, v is 0.

    theta           float64[n]     posture (rad) the change starts from
    lo, hi          float64[n]     joint stops (rad)
    jac             float64[2, n]  the hand Jacobian at theta (free joints' columns kept)
    v               float64[n]     the joint change (rad), projected in place
    orig            float64[n]     scratch
    frozen          bool[n]        out: the joints held at a stop
    """
    n = v.shape[0]
    for j in range(n):
        orig[j] = v[j]
        frozen[j] = (theta[j] <= lo[j] and v[j] < 0.0) or (theta[j] >= hi[j] and v[j] > 0.0)
    for _round in range(n + 1):
        for j in range(n):
            if frozen[j]:
                v[j] = 0.0
                jac[0, j] = 0.0
                jac[1, j] = 0.0
            else:
                v[j] = orig[j]
        _project_null(jac, v)
        more = False
        for j in range(n):
            if not frozen[j] and ((theta[j] <= lo[j] and v[j] < 0.0) or (theta[j] >= hi[j] and v[j] > 0.0)):
                frozen[j] = True
                more = True
        if not more:
            return
    for j in range(n):
        v[j] = 0.0


@njit(cache=True)
def _clamp_joints(theta, lo, hi, out):
    """out = clip(theta, lo, hi); returns True when any joint hit a stop.

    theta           float64[n]     posture (rad)
    lo, hi          float64[n]     joint stops (rad)
    out             float64[n]     out: the clipped posture
    """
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
def _ratchet_update(theta, lo, hi, engaged):
    """Engage the ratchet once every non-base joint lies in [90, 180] deg (§4.4.1.1):
    from then on 90 and 180 deg are hard stops (tightening, never loosening, the limits).

    theta           float64[n]     posture (rad)
    lo, hi          float64[n]     joint stops (rad), tightened in place when it engages
    engaged         bool           the ratchet's state before; returned after
    """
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


class ArmArrays(NamedTuple):
    """The arm as the kernels take it (:attr:`PlanarArm.arrays`: the same arrays, not copies)."""

    links: np.ndarray    # float64[n]: link lengths (lu)
    lo: np.ndarray       # float64[n]: lower joint stops (rad); the ratchet tightens them in place
    hi: np.ndarray       # float64[n]: upper joint stops (rad)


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
        self._reach_cache: dict[tuple[float, float], bool] = {}

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], *, ratchet: bool | None = None) -> "PlanarArm":
        """The arm of a configuration (``linkages``, the stops in degrees); ``ratchet`` defaults
        to the configuration's."""
        return cls(np.asarray(cfg["linkages"], dtype=np.float64), np.radians(cfg["min_joints_deg"]),
                   np.radians(cfg["max_joints_deg"]), ratchet=bool(cfg["ratchet"]) if ratchet is None else ratchet)

    @property
    def num_joints(self) -> int:
        return int(self.links.shape[0])

    @property
    def reach(self) -> float:
        return float(self.links.sum())

    def hand(self, theta: Sequence[float]) -> np.ndarray:
        return np.array(_fk(np.asarray(theta, dtype=np.float64), self.links))

    def positions(self, theta: Sequence[float]) -> np.ndarray:
        out = np.zeros((self.num_joints + 1, 2))
        _joint_positions(np.asarray(theta, dtype=np.float64), self.links, out)
        return out

    def jacobian(self, theta: Sequence[float]) -> np.ndarray:
        jac = np.zeros((2, self.num_joints))
        _jacobian(np.asarray(theta, dtype=np.float64), self.links, self._pts, jac)
        return jac

    def clamp(self, theta: Sequence[float]) -> np.ndarray:
        out = np.zeros(self.num_joints)
        _clamp_joints(np.asarray(theta, dtype=np.float64), self.min_joints, self.max_joints, out)
        return out

    @property
    def arrays(self) -> ArmArrays:
        """Links and stops as one record for the kernels (kept while the three arrays are the
        arm's: built once, as the planner passes it at every step)."""
        rec = self.__dict__.get("_arrays")
        if rec is None or rec.links is not self.links or rec.lo is not self.min_joints or rec.hi is not self.max_joints:
            rec = self.__dict__["_arrays"] = ArmArrays(self.links, self.min_joints, self.max_joints)
        return rec

    def update_ratchet(self, theta: Sequence[float]) -> bool:
        if self.ratchet:
            self.ratchet_engaged = bool(_ratchet_update(np.asarray(theta, dtype=np.float64), self.min_joints,
                                                       self.max_joints, self.ratchet_engaged))
        return self.ratchet_engaged

    def reset_limits(self) -> None:
        self.min_joints[:] = self._base_lo
        self.max_joints[:] = self._base_hi
        self.ratchet_engaged = False

    def reach_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The stops a target must be reachable within: the configured stops, tightened to the
        ratchet's [90, 180] deg on the non-base joints when the ratchet is on (it may engage at any
        time and then never loosens, so a target outside that range would become unreachable
        mid-run). A joint whose stops do not overlap [90, 180] keeps its own (the ratchet can then
        never engage)."""
        lo, hi = self._base_lo.copy(), self._base_hi.copy()
        if self.ratchet:
            rlo, rhi = np.maximum(lo[1:], RATCHET_LO), np.minimum(hi[1:], RATCHET_HI)
            if np.all(rlo <= rhi):
                lo[1:], hi[1:] = rlo, rhi
        return lo, hi

    def solve(self, point: Sequence[float]) -> tuple[np.ndarray, float]:
        """The posture within :meth:`reach_limits` that puts the hand closest to ``point`` (found
        by :func:`_reach_search`) and that distance (lu)."""
        lo, hi = self.reach_limits()
        p = np.asarray(point, dtype=np.float64).reshape(1, 2)
        best = np.zeros((1, self.num_joints))
        dist = _reach_search(p, self.links, lo, hi, reach_starts(lo, hi), REACH_ITERATIONS, self.reach_tolerance, best)
        return best[0], float(dist[0])

    @property
    def reach_tolerance(self) -> float:
        """Distance (lu) within which a posture counts as putting the hand on a point:
        REACH_REL_TOL times the arm's reach."""
        return REACH_REL_TOL * self.reach

    def reach_distances(self, points: np.ndarray) -> np.ndarray:
        """For each row (x, y) of ``points``: how far the hand stays from it at best within the stops
        (lu; <= :attr:`reach_tolerance` means reachable). Vectorised over points."""
        pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2))
        lo, hi = self.reach_limits()
        scratch = np.zeros((pts.shape[0], self.num_joints))
        return _reach_search(pts, self.links, lo, hi, reach_starts(lo, hi), REACH_ITERATIONS, self.reach_tolerance,
                            scratch)

    def reachable_many(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask: which rows (x, y) of ``points`` are :meth:`reachable`."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        ok = np.all(np.isfinite(pts), axis=1) & self.in_annulus(pts)
        if np.any(ok):
            ok[ok] = self.reach_distances(pts[ok]) <= self.reach_tolerance
        return ok

    def in_annulus(self, points: np.ndarray) -> np.ndarray:
        """Whether each point lies within the annulus the links span (stops aside): a necessary
        condition for :meth:`reachable`, and a cheap first filter."""
        r = np.hypot(*np.asarray(points, dtype=np.float64).reshape(-1, 2).T)
        inner = max(0.0, 2.0 * float(self.links.max()) - self.reach)
        tol = self.reach_tolerance
        return (inner - tol <= r) & (r <= self.reach + tol)

    def reachable(self, point: Sequence[float]) -> bool:
        """Whether some posture within the joint stops (:meth:`reach_limits`) puts the hand on
        ``point`` to within :attr:`reach_tolerance`. Deterministic; answers are cached per point."""
        p = np.asarray(point, dtype=np.float64).reshape(-1)[:2]
        key = (float(p[0]), float(p[1]))
        hit = self._reach_cache.get(key)
        if hit is None:
            if len(self._reach_cache) >= 4096:
                self._reach_cache.clear()
            hit = self._reach_cache[key] = bool(self.reachable_many(p.reshape(1, 2))[0])
        return hit


# Stop-aware reachability (PlanarArm.reachable). A point is reachable when a posture inside the
# stops puts the hand within REACH_REL_TOL * reach of it. The search is a multi-start projected
# damped-least-squares (Levenberg-Marquardt) descent on |fk(theta) - p|^2 with the stops as
# box constraints (stop_aware_dls: joints at a stop that the step would push outward are frozen
# and the step is re-solved on the others). The starts are N_ARC_STARTS arcs aimed at the point
# (_arc_start), the centre of the stop box and a fixed Halton set inside it (REACH_STARTS), so the
# answer is deterministic. A posture is returned
# with every "yes", so a yes is never wrong; a "no" means none of the starts descended to the
# point (tested against postures sampled inside the stops).
REACH_REL_TOL = 1e-4
REACH_STARTS = 48
N_ARC_STARTS = 6
REACH_ITERATIONS = 150


def reach_starts(lo: np.ndarray, hi: np.ndarray, count: int = REACH_STARTS) -> np.ndarray:
    """Deterministic start postures: the centre of the stop box, then a Halton sequence in it."""
    n = lo.shape[0]
    primes = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71, 73, 79, 83, 89, 97]
    u = np.zeros((count, n))
    u[0] = 0.5
    for i in range(1, count):
        for j in range(n):
            b = primes[j % len(primes)]
            f, r, k = 1.0, 0.0, i + j // len(primes) * 7919
            while k > 0:
                f /= b
                r += f * (k % b)
                k //= b
            u[i, j] = r
    return lo + u * (hi - lo)


@njit(cache=True)
def _stop_aware_dls(theta, lo, hi, jac, ex, ey, mu2, frozen, step):
    """step = J_f^T (J_f J_f^T + mu2 I)^-1 (ex, ey) over the free joints, where a joint is frozen
    (``frozen``, filled here) when it sits at a stop and the step would push it further out:
    the active-set damped-least-squares step that respects the stops instead of being clipped
    by them. The one home of this step (reachability search, DLS comparator).

    theta           float64[n]     posture (rad)
    lo, hi          float64[n]     joint stops (rad)
    jac             float64[2, n]  the hand Jacobian at theta
    ex, ey          float          the hand step (lu)
    mu2             float          damping (lu^2)
    frozen          bool[n]        out: the joints held at a stop
    step            float64[n]     out: the joint step (rad)
    """
    n = theta.shape[0]
    for j in range(n):
        frozen[j] = False
    for _round in range(n + 1):
        a = mu2
        b = 0.0
        d = mu2
        for j in range(n):
            if not frozen[j]:
                a += jac[0, j] * jac[0, j]
                b += jac[0, j] * jac[1, j]
                d += jac[1, j] * jac[1, j]
        det = a * d - b * b
        if det <= 0.0:
            for j in range(n):
                step[j] = 0.0
            return
        u = (d * ex - b * ey) / det
        v = (-b * ex + a * ey) / det
        more = False
        for j in range(n):
            step[j] = 0.0 if frozen[j] else jac[0, j] * u + jac[1, j] * v
            if not frozen[j] and ((theta[j] <= lo[j] and step[j] < 0.0) or (theta[j] >= hi[j] and step[j] > 0.0)):
                frozen[j] = True
                more = True
        if not more:
            return


@njit(cache=True)
def _descend(theta, px, py, links, lo, hi, iters, tol, pts, jac, frozen):
    """Projected LM descent from theta (in place) toward (px, py); returns the final distance.

    theta           float64[n]     start posture (rad), updated to the end posture
    px, py          float          the point (lu)
    links           float64[n]     link lengths (lu)
    lo, hi          float64[n]     joint stops (rad)
    iters           int            iterations at most
    tol             float          stop when the hand is this near (lu)
    pts, jac        float64[n+1, 2], float64[2, n]  scratch
    frozen          bool[n]        scratch (the active set)
    """
    n = theta.shape[0]
    mu2 = 1e-2 * (links.sum() ** 2)
    hx, hy = _fk(theta, links)
    ex, ey = px - hx, py - hy
    err = np.sqrt(ex * ex + ey * ey)
    trial = np.empty(n)
    step = np.empty(n)
    for _ in range(iters):
        if err <= tol:
            return err
        _jacobian(theta, links, pts, jac)
        _stop_aware_dls(theta, lo, hi, jac, ex, ey, mu2, frozen, step)
        big = 0.0
        for j in range(n):
            big = max(big, abs(step[j]))
        scale = 1.0 if big <= 0.5 else 0.5 / big
        for j in range(n):
            trial[j] = min(max(theta[j] + scale * step[j], lo[j]), hi[j])
        tx, ty = _fk(trial, links)
        e2 = np.sqrt((px - tx) ** 2 + (py - ty) ** 2)
        if e2 < err:
            for j in range(n):
                theta[j] = trial[j]
            ex, ey, err = px - tx, py - ty, e2
            mu2 = max(mu2 * 0.3, 1e-12)
        else:
            mu2 *= 10.0
            if mu2 > 1e12:
                break
    return err


@njit(cache=True)
def _arc_start(theta, px, py, links, lo, hi, sign, part):
    """A start posture for the reach search: the non-base joints of ``part`` (0 all, 1 the distal
    half, 2 the proximal half; the others straight) bent by the same angle (``sign`` says which
    way; pi is straight in the seed's convention), the bend found by bisection so that the hand's
    distance from the base matches the point's, then turned toward the point; every joint within
    the stops.

    theta           float64[n]     out: the start posture (rad)
    px, py          float          the point (lu)
    links           float64[n]     link lengths (lu)
    lo, hi          float64[n]     joint stops (rad)
    sign            float          +1 or -1: the way the joints bend
    part            int            0 all, 1 the distal half, 2 the proximal half
    """
    n = theta.shape[0]
    r = np.sqrt(px * px + py * py)
    j0 = 1 if part != 1 else max(1, n // 2)
    j1 = n if part != 2 else max(2, n // 2 + 1)
    a = 0.0
    b = np.pi
    for _ in range(40):
        mid = 0.5 * (a + b)
        theta[0] = 0.0
        for j in range(1, n):
            bend = mid if j0 <= j < j1 else 0.0
            theta[j] = min(max(np.pi + sign * bend, lo[j]), hi[j])
        hx, hy = _fk(theta, links)
        if np.sqrt(hx * hx + hy * hy) > r:
            a = mid
        else:
            b = mid
    theta[0] = 0.0
    for j in range(1, n):
        bend = 0.5 * (a + b) if j0 <= j < j1 else 0.0
        theta[j] = min(max(np.pi + sign * bend, lo[j]), hi[j])
    hx, hy = _fk(theta, links)
    rot = np.arctan2(py, px) - np.arctan2(hy, hx)
    while rot < lo[0]:
        rot += 2.0 * np.pi
    while rot > hi[0] and rot - 2.0 * np.pi >= lo[0]:
        rot -= 2.0 * np.pi
    theta[0] = min(max(rot, lo[0]), hi[0])


@njit(cache=True)
def _reach_search(points, links, lo, hi, starts, iters, tol, best):
    """Smallest hand-to-point distance found within the stops for every row of ``points``; the
    posture achieving it goes to ``best`` (rows). See the comment above REACH_REL_TOL.

    points          float64[k, 2]  the points (lu)
    links           float64[n]     link lengths (lu)
    lo, hi          float64[n]     joint stops (rad)
    starts          float64[s, n]  start postures (rad)
    iters           int            descent iterations per start
    tol             float          a point is reached this near (lu)
    best            float64[k, n]  out: the best posture per point (rad)
    """
    n = links.shape[0]
    m = points.shape[0]
    out = np.empty(m)
    pts = np.zeros((n + 1, 2))
    jac = np.zeros((2, n))
    frozen = np.zeros(n, dtype=np.bool_)
    theta = np.empty(n)
    for k in range(m):
        out[k] = np.inf
        for s in range(starts.shape[0] + N_ARC_STARTS):
            if s < N_ARC_STARTS:
                # first arcs aimed at the point (bent one way and the other, along the whole chain,
                # its distal or its proximal half): good starts for long chains, where the
                # box-sampled starts are tight curls
                _arc_start(theta, points[k, 0], points[k, 1], links, lo, hi, 1.0 if s % 2 == 0 else -1.0, s // 2)
            else:
                for j in range(n):
                    theta[j] = starts[s - N_ARC_STARTS, j]
            e = _descend(theta, points[k, 0], points[k, 1], links, lo, hi, iters, tol, pts, jac, frozen)
            if e < out[k]:
                out[k] = e
                for j in range(n):
                    best[k, j] = theta[j]
            if out[k] <= tol:
                break
    return out


def _vec(value: Sequence[float], n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).reshape(-1).copy()
    if arr.shape[0] != n:
        raise ConfigError(f"{name} has {arr.shape[0]} entries but the arm has {n} joints")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr}")
    return arr
