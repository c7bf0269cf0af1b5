"""Planar n-link rigid-body dynamics in the arm convention of ``artforms_ros.core.arm`` (§2.4.2).

Convention
----------
Joint angles ``q`` (radians), absolute link angles ``phi_i = q_0 + ... + q_i`` and, with the seed's
alternating sign, the direction of link ``i`` (0-based) is ``u_i = s_i (cos phi_i, sin phi_i)`` with
``s_i = (-1)^i``. Joint ``i`` sits at ``p_i = sum_{k<i} l_k u_k``; the centre of mass of link ``i`` at
``c_i = p_i + r_i u_i`` with ``r_i = l_i / 2`` (uniform rod, ``I_i = m_i l_i^2 / 12`` about the centre)
or ``r_i = l_i`` (point mass at the link's distal end, ``I_i = 0``). The base is fixed at the origin.

Equations of motion (derived for any n >= 2)
-------------------------------------------
In absolute angles ``phi`` the kinetic energy is ``T = 1/2 phid^T D(phi) phid`` with

    D_ab = K_ab cos(phi_a - phi_b) + delta_ab I_a,   K_ab = s_a s_b sum_i m_i L_ia L_ib,

where ``L_ia = l_a`` (a < i), ``r_i`` (a = i), 0 (a > i) is the lever of link a in the position of
centre ``i`` (``dc_i/dphi_a = L_ia u_a'``, ``u_a' . u_b' = s_a s_b cos(phi_a - phi_b)``). Lagrange gives

    D(phi) phidd + c(phi, phid) + G(phi) = Q,   c_a = sum_b K_ab sin(phi_a - phi_b) phid_b^2,
    G_a = g s_a cos(phi_a) sum_i m_i L_ia                     (gravity along -y, a vertical plane).

With ``phi = T q`` (T lower-triangular ones) and ``tau = T^T Q`` (virtual work), the joint-space
model is ``M(q) qdd + h(q, qd) = tau`` with ``M = T^T D T`` and ``h = T^T (c + G) + B qd`` (B the
viscous friction). ``T^T X T`` is two suffix sums, so M and h cost O(n^2) and ``qdd`` one O(n^3)
Cholesky solve. K, I and the gravity levers are constants of the arm, computed once.

Integration
-----------
Classical RK4 at dt = 1 ms with the torque held over the step (zero-order hold, as a digital
servo applies it). Why not semi-implicit Euler: it is symplectic only for separable Hamiltonians;
here M depends on q and the Coriolis term on qd, so it is merely first order and its energy error
is O(dt) (about 1e-3 of the energy scale for these arms), while RK4's is O(dt^4) (below 1e-8 over
10 s, see test_servo_dynamics). Four model evaluations per step cost a few microseconds even for
n = 9, far inside the real-time budget.

Joint stops are hard: after each step a joint beyond a stop is put on it, and the joints on stops
get plastic impulses along ``M^-1 e_j`` (solved together as the impulse LCP by projected
Gauss-Seidel) that remove exactly the velocity into the stops: the physically consistent inelastic
impact, kinetic energy never increases and the rest of the chain reacts as the coupled chain would.
A final clamp guarantees that no joint ever passes its stop.

Contact
-------
Detection only (the obstacles exert no force): each link is a segment ``p_i -> p_{i+1}`` optionally
thickened by ``link_radius``; it touches a circle (centre, radius) when the closest segment point
is within ``radius + link_radius`` of the centre. The contact point reported is that closest point
on the link (where the "touch sheath" of §5.3.2.1 would feel it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np
from numba import njit

from artforms_ros.core.arm import _closest_on_segment, _joint_positions
from artforms_ros.core.errors import ConfigError

LINK_MODELS = ("rod", "point")


# ---------------------------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------------------------


@dataclass
class ArmDynamicsConfig:
    """Physical parameters of the planar arm. SI-like units: lu (length), kg, s, N lu.

    Scalars given for per-link/per-joint fields are broadcast to every link. ``inertias`` (about
    each link's centre of mass) default to the link model's (rod m l^2/12, point 0).
    ``gravity`` is the acceleration along -y; 0 means the arm moves in a horizontal plane.
    """

    links: Sequence[float]
    masses: Sequence[float] | float = 1.0
    link_model: str = "rod"
    inertias: Sequence[float] | float | None = None
    friction: Sequence[float] | float = 0.0
    torque_limits: Sequence[float] | float = np.inf
    gravity: float = 0.0
    min_joints: Sequence[float] | float = -np.inf
    max_joints: Sequence[float] | float = np.inf

    def __post_init__(self) -> None:
        links = np.asarray(self.links, dtype=np.float64).reshape(-1)
        n = links.shape[0]
        if n < 2:
            raise ConfigError(f"links: an arm needs at least 2 links, got {n}")
        if not np.all(np.isfinite(links)) or np.any(links <= 0):
            raise ConfigError(f"links: lengths must be finite and > 0, got {links}")
        self.links = links.copy()
        if self.link_model not in LINK_MODELS:
            raise ConfigError(f"link_model must be one of {LINK_MODELS}, got {self.link_model!r}")
        self.masses = _per_link(self.masses, n, "masses", positive=True)
        if self.inertias is None:
            self.inertias = (self.masses * self.links ** 2 / 12.0 if self.link_model == "rod"
                             else np.zeros(n))
        else:
            self.inertias = _per_link(self.inertias, n, "inertias", nonneg=True)
        self.friction = _per_link(self.friction, n, "friction", nonneg=True)
        self.torque_limits = _per_link(self.torque_limits, n, "torque_limits", positive=True, allow_inf=True)
        try:
            g = float(self.gravity)
        except (TypeError, ValueError):
            raise ConfigError(f"gravity must be a number (0 = horizontal plane), got {self.gravity!r}") from None
        if not np.isfinite(g):
            raise ConfigError(f"gravity must be finite, got {self.gravity!r}")
        self.gravity = g
        self.min_joints = _per_link(self.min_joints, n, "min_joints", allow_inf=True)
        self.max_joints = _per_link(self.max_joints, n, "max_joints", allow_inf=True)
        if np.any(np.isnan(self.min_joints)) or np.any(np.isnan(self.max_joints)):
            raise ConfigError("min_joints/max_joints must not be NaN")
        bad = np.nonzero(self.min_joints >= self.max_joints)[0]
        if bad.size:
            raise ConfigError(f"min_joints must be below max_joints at every joint; joint(s) {bad.tolist()} "
                              f"have min {self.min_joints[bad]} >= max {self.max_joints[bad]} (rad)")

    @property
    def num_joints(self) -> int:
        return int(self.links.shape[0])

    @classmethod
    def uniform(cls, num_joints: int, link: float = 1.0, mass: float = 1.0, **kw) -> "ArmDynamicsConfig":
        """``num_joints`` equal links of length ``link`` and mass ``mass``; other fields by keyword."""
        if int(num_joints) < 2:
            raise ConfigError(f"links: an arm needs at least 2 links, got {num_joints}")
        return cls(links=[link] * int(num_joints), masses=mass, **kw)


def _per_link(value, n: int, name: str, positive: bool = False, nonneg: bool = False,
              allow_inf: bool = False) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number or a list of {n} numbers, got {value!r}") from None
    if arr.shape[0] == 1:
        arr = np.full(n, arr[0])
    if arr.shape[0] != n:
        raise ConfigError(f"{name} has {arr.shape[0]} entries but the arm has {n} links/joints")
    if np.any(np.isnan(arr)) or (not allow_inf and not np.all(np.isfinite(arr))):
        raise ConfigError(f"{name} must be finite, got {arr}")
    if positive and np.any(arr <= 0):
        raise ConfigError(f"{name} must be > 0, got {arr}")
    if nonneg and np.any(arr < 0):
        raise ConfigError(f"{name} must be >= 0, got {arr}")
    return arr.copy()


class DynParams(NamedTuple):
    """Constant arrays the kernels take (see the module docstring)."""

    K: np.ndarray        # (n, n) s_a s_b sum_i m_i L_ia L_ib
    inertia: np.ndarray  # (n,) I_a about each centre of mass
    grav: np.ndarray     # (n,) g s_a sum_i m_i L_ia
    mlev: np.ndarray     # (n,) s_a sum_i m_i L_ia (gravity lever without g, for the potential)
    friction: np.ndarray
    torque_limits: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    gravity: float


def dyn_params(cfg: ArmDynamicsConfig) -> DynParams:
    n = cfg.num_joints
    r = cfg.links / 2.0 if cfg.link_model == "rod" else cfg.links.copy()
    L = np.zeros((n, n))  # L[i, a]
    for i in range(n):
        L[i, :i] = cfg.links[:i]
        L[i, i] = r[i]
    s = np.array([1.0 if i % 2 == 0 else -1.0 for i in range(n)])
    g_ab = (L * cfg.masses[:, None]).T @ L
    K = g_ab * s[:, None] * s[None, :]
    mlev = s * (cfg.masses @ L)
    return DynParams(np.ascontiguousarray(K), cfg.inertias.astype(np.float64), mlev * cfg.gravity, mlev,
                     cfg.friction.copy(), cfg.torque_limits.copy(), cfg.min_joints.copy(),
                     cfg.max_joints.copy(), float(cfg.gravity))


# ---------------------------------------------------------------------------------------------
# kernels
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def _mass_bias(q, qd, K, inertia, grav, fric, M, h, cs):
    """Fill M (n, n) with M(q) and h (n,) with Coriolis/centrifugal + gravity + friction.
    ``cs`` is (4, n) scratch.

    q, qd           float64[n]     joint angles (rad) and rates (rad/s)
    K               float64[n, n]  the mass-matrix coefficients s_a s_b sum_i m_i L_ia L_ib (DynParams.K)
    inertia         float64[n]     each link's inertia about its centre of mass
    grav            float64[n]     the gravity torque coefficients g s_a sum_i m_i L_ia
    fric            float64[n]     viscous friction per joint
    M               float64[n, n]  out: M(q)
    h               float64[n]     out: the bias torques
    cs              float64[4, n]  scratch
    """
    n = q.shape[0]
    phi = 0.0
    phid = 0.0
    for a in range(n):
        phi += q[a]
        phid += qd[a]
        cs[0, a] = np.cos(phi)
        cs[1, a] = np.sin(phi)
        cs[2, a] = phid * phid
    for a in range(n):
        ca = cs[0, a]
        sa = cs[1, a]
        c = 0.0
        for b in range(n):
            cb = cs[0, b]
            sb = cs[1, b]
            kab = K[a, b]
            M[a, b] = kab * (ca * cb + sa * sb)
            c += kab * (sa * cb - ca * sb) * cs[2, b]
        M[a, a] += inertia[a]
        cs[3, a] = c + grav[a] * ca
    # M = T^T D T: suffix sums along columns, then along rows
    for a in range(n):
        for k in range(n - 2, -1, -1):
            M[a, k] += M[a, k + 1]
    for a in range(n - 2, -1, -1):
        for k in range(n):
            M[a, k] += M[a + 1, k]
    acc = 0.0
    for a in range(n - 1, -1, -1):
        acc += cs[3, a]
        h[a] = acc + fric[a] * qd[a]


@njit(cache=True)
def _cholesky_inplace(M):
    """Lower Cholesky factor of the SPD matrix M, written into M's lower triangle."""
    n = M.shape[0]
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= M[j, k] * M[j, k]
        d = np.sqrt(s)
        M[j, j] = d
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= M[i, k] * M[j, k]
            M[i, j] = s / d


@njit(cache=True)
def _cholesky_solve(Lf, b, x):
    """Solve (L L^T) x = b with the factor from cholesky_inplace (x may alias b).

    Lf              float64[n, n]  the factor (its lower triangle)
    b               float64[n]     the right-hand side
    x               float64[n]     out: the solution
    """
    n = Lf.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= Lf[i, k] * x[k]
        x[i] = s / Lf[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= Lf[k, i] * x[k]
        x[i] = s / Lf[i, i]


@njit(cache=True)
def _forward_dynamics(q, qd, tau, K, inertia, grav, fric, qdd, M, h, cs):
    """qdd = M(q)^-1 (tau - h(q, qd)); M is left holding the Cholesky factor.

    q, qd           float64[n]     joint angles (rad) and rates (rad/s)
    tau             float64[n]     joint torques
    K, inertia, grav, fric         the arm's dynamics, as :func:`_mass_bias`
    qdd             float64[n]     out: the accelerations
    M, h            float64[n, n], float64[n]  scratch: the mass matrix and the bias torques
    cs              float64[4, n]  scratch
    """
    _mass_bias(q, qd, K, inertia, grav, fric, M, h, cs)
    for i in range(q.shape[0]):
        h[i] = tau[i] - h[i]
    _cholesky_inplace(M)
    _cholesky_solve(M, h, qdd)


@njit(cache=True)
def _rk4_step(q, qd, tau, dt, K, inertia, grav, fric, M, h, cs, wk):
    """One RK4 step of (q, qd) in place under constant tau. ``wk`` is (10, n) scratch.

    q, qd           float64[n]     joint angles (rad) and rates (rad/s), updated
    tau             float64[n]     joint torques (constant over the step)
    dt              float          the step (s)
    K, inertia, grav, fric         the arm's dynamics, as :func:`_mass_bias`
    M, h            float64[n, n], float64[n]  scratch: the mass matrix and the bias torques
    cs              float64[4, n]  scratch
    wk              float64[10, n] scratch
    """
    n = q.shape[0]
    q1 = wk[0]
    v1 = wk[1]
    kq = wk[2]   # sum of weighted q slopes
    kv = wk[3]   # sum of weighted v slopes
    a = wk[4]
    # stage 1
    _forward_dynamics(q, qd, tau, K, inertia, grav, fric, a, M, h, cs)
    for i in range(n):
        kq[i] = qd[i]
        kv[i] = a[i]
        q1[i] = q[i] + 0.5 * dt * qd[i]
        v1[i] = qd[i] + 0.5 * dt * a[i]
    # stages 2 and 3: slopes weighted 2, each giving the next stage's point (at dt/2, then dt)
    for step in (0.5 * dt, dt):
        _forward_dynamics(q1, v1, tau, K, inertia, grav, fric, a, M, h, cs)
        for i in range(n):
            kq[i] += 2.0 * v1[i]
            kv[i] += 2.0 * a[i]
            q1[i] = q[i] + step * v1[i]
            v1[i] = qd[i] + step * a[i]
    # stage 4
    _forward_dynamics(q1, v1, tau, K, inertia, grav, fric, a, M, h, cs)
    for i in range(n):
        kq[i] += v1[i]
        kv[i] += a[i]
        q[i] += dt / 6.0 * kq[i]
        qd[i] += dt / 6.0 * kv[i]


@njit(cache=True)
def _apply_joint_stops(q, qd, lo, hi, K, inertia, grav, fric, M, h, cs, wk):
    """Hard stops: clamp q to [lo, hi]; then resolve the joints on a stop as unilateral
    constraints with plastic impulses (projected Gauss-Seidel on the impulse LCP: impulse
    lambda_j >= 0 pushes joint j away from its stop along M^-1 e_j, until no joint on a stop
    moves into it). Any residue into a stop is zeroed. Returns True if a joint is on a stop.

    q, qd           float64[n]     joint angles (rad) and rates (rad/s), updated
    lo, hi          float64[n]     joint stops (rad)
    K, inertia, grav, fric         the arm's dynamics, as :func:`_mass_bias`
    M, h            float64[n, n], float64[n]  scratch: the mass matrix and the bias torques
    cs              float64[4, n]  scratch
    wk              float64[10, n] scratch
    """
    n = q.shape[0]
    hit = False
    for i in range(n):
        if q[i] <= lo[i]:
            q[i] = lo[i]
            hit = True
        elif q[i] >= hi[i]:
            q[i] = hi[i]
            hit = True
    if not hit:
        return False
    into = False
    for i in range(n):
        if (q[i] <= lo[i] and qd[i] < 0.0) or (q[i] >= hi[i] and qd[i] > 0.0):
            into = True
    if not into:
        return True
    _mass_bias(q, qd, K, inertia, grav, fric, M, h, cs)
    _cholesky_inplace(M)
    e = wk[5]
    lam = wk[6]
    sgn = wk[7]
    cols = np.zeros((n, n))       # cols[j] = M^-1 e_j for joints on a stop
    for j in range(n):
        lam[j] = 0.0
        sgn[j] = 0.0
        if q[j] <= lo[j]:
            sgn[j] = 1.0
        elif q[j] >= hi[j]:
            sgn[j] = -1.0
        if sgn[j] != 0.0:
            for i in range(n):
                e[i] = 0.0
            e[j] = 1.0
            _cholesky_solve(M, e, cols[j])
    for _ in range(50):
        worst = 0.0
        for j in range(n):
            if sgn[j] == 0.0:
                continue
            vn = sgn[j] * qd[j]                  # >= 0 means leaving the stop
            new = lam[j] - vn / cols[j, j]
            if new < 0.0:
                new = 0.0
            d = new - lam[j]
            if d != 0.0:
                for i in range(n):
                    qd[i] += d * sgn[j] * cols[j, i]
                lam[j] = new
            if -vn > worst:
                worst = -vn
        if worst < 1e-12:
            break
    for j in range(n):
        if sgn[j] * qd[j] < 0.0:
            qd[j] = 0.0
    return True


@njit(cache=True)
def _energy_kernel(q, qd, K, inertia, mlev, gravity, M, h, cs):
    """(kinetic, potential) energy; potential = sum_i m_i g y_ci.

    q, qd           float64[n]     joint angles (rad) and rates (rad/s)
    K, inertia      as mass_bias
    mlev            float64[n]     the gravity levers without g (DynParams.mlev)
    gravity         float          the gravitational acceleration
    M, h            float64[n, n], float64[n]  scratch: the mass matrix and the bias torques
    cs              float64[4, n]  scratch
    """
    n = q.shape[0]
    zero = np.zeros(n)
    _mass_bias(q, qd, K, inertia, zero, zero, M, h, cs)
    ke = 0.0
    for i in range(n):
        for j in range(n):
            ke += 0.5 * qd[i] * M[i, j] * qd[j]
    pe = 0.0
    phi = 0.0
    for a in range(n):
        phi += q[a]
        pe += gravity * mlev[a] * np.sin(phi)
    return ke, pe


@njit(cache=True)
def _simulate_kernel(q, qd, tau, dt, steps, K, inertia, grav, fric, lo, hi, M, h, cs, wk, log_q, log_qd):
    """Open-loop simulation under constant torque; logs every step into log_q/log_qd (steps, n).

    q, qd           float64[n]     joint angles (rad) and rates (rad/s), updated
    tau             float64[n]     joint torques
    dt              float          the step (s)
    steps           int            steps to run
    K, inertia, grav, fric         the arm's dynamics, as :func:`_mass_bias`
    lo, hi          float64[n]     joint stops (rad)
    M, h            float64[n, n], float64[n]  scratch: the mass matrix and the bias torques
    cs              float64[4, n]  scratch
    wk              float64[10, n] scratch
    log_q, log_qd   float64[steps, n]  out: every step's state
    """
    for k in range(steps):
        _rk4_step(q, qd, tau, dt, K, inertia, grav, fric, M, h, cs, wk)
        _apply_joint_stops(q, qd, lo, hi, K, inertia, grav, fric, M, h, cs, wk)
        for i in range(q.shape[0]):
            log_q[k, i] = q[i]
            log_qd[k, i] = qd[i]


@njit(cache=True)
def _contacts_kernel(pts, centres, radii, link_radius, out):
    """Segments pts[i]->pts[i+1] against circles; fill out[k] = (link, obstacle, x, y, depth)
    with the closest point on the link; return the number of contacts (at most out.shape[0]).

    pts             float64[n+1, 2]  the base, the joints and the hand (lu)
    centres         float64[k, 2]  the obstacles' centres (lu)
    radii           float64[k]     their radii (lu)
    link_radius     float          the links' thickness (lu)
    out             float64[c, 5]  out: the contacts
    """
    nlinks = pts.shape[0] - 1
    cnt = 0
    for i in range(nlinks):
        for o in range(centres.shape[0]):
            px, py, d = _closest_on_segment(pts[i, 0], pts[i, 1], pts[i + 1, 0], pts[i + 1, 1],
                                           centres[o, 0], centres[o, 1])
            depth = radii[o] + link_radius - d
            if depth >= 0.0 and cnt < out.shape[0]:
                out[cnt, 0] = i
                out[cnt, 1] = o
                out[cnt, 2] = px
                out[cnt, 3] = py
                out[cnt, 4] = depth
                cnt += 1
    return cnt


# ---------------------------------------------------------------------------------------------
# Python wrapper
# ---------------------------------------------------------------------------------------------


class Contact(NamedTuple):
    link: int           # 0-based link index (link i joins joint i to joint i+1 / the hand)
    obstacle: int       # index into the obstacle list
    point: np.ndarray   # (x, y) closest point on the link
    depth: float        # radius + link_radius - distance (>= 0)


class ArmDynamics:
    """Convenience wrapper over the kernels (allocates its scratch once)."""

    def __init__(self, cfg: ArmDynamicsConfig):
        self.config = cfg
        self.params = dyn_params(cfg)
        n = cfg.num_joints
        self.n = n
        self._M = np.zeros((n, n))
        self._h = np.zeros(n)
        self._cs = np.zeros((4, n))
        self._wk = np.zeros((10, n))

    def _v(self, x) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=np.float64).reshape(-1)
        if x.shape[0] != self.n:
            raise ValueError(f"expected {self.n} joint values, got {x.shape[0]}")
        return x

    def mass_matrix(self, q) -> np.ndarray:
        p = self.params
        _mass_bias(self._v(q), np.zeros(self.n), p.K, p.inertia, p.grav, p.friction, self._M, self._h, self._cs)
        return self._M.copy()

    def bias(self, q, qd) -> np.ndarray:
        """h(q, qd) = Coriolis/centrifugal + gravity + viscous friction."""
        p = self.params
        _mass_bias(self._v(q), self._v(qd), p.K, p.inertia, p.grav, p.friction, self._M, self._h, self._cs)
        return self._h.copy()

    def inverse(self, q, qd, qdd) -> np.ndarray:
        """tau = M(q) qdd + h(q, qd) (ignores torque limits)."""
        p = self.params
        _mass_bias(self._v(q), self._v(qd), p.K, p.inertia, p.grav, p.friction, self._M, self._h, self._cs)
        return self._M @ self._v(qdd) + self._h

    def forward(self, q, qd, tau) -> np.ndarray:
        p = self.params
        qdd = np.zeros(self.n)
        tau = np.clip(self._v(tau), -p.torque_limits, p.torque_limits)
        _forward_dynamics(self._v(q), self._v(qd), tau, p.K, p.inertia, p.grav, p.friction, qdd,
                         self._M, self._h, self._cs)
        return qdd

    def energy(self, q, qd) -> tuple[float, float]:
        """(kinetic, potential) energy."""
        p = self.params
        return _energy_kernel(self._v(q), self._v(qd), p.K, p.inertia, p.mlev, p.gravity, self._M, self._h, self._cs)

    def simulate(self, q0, qd0, tau, duration: float, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
        """Constant-torque simulation with joint stops; returns logs (steps, n) of q and qd."""
        p = self.params
        q = self._v(q0).copy()
        qd = self._v(qd0).copy()
        tau = np.clip(self._v(tau), -p.torque_limits, p.torque_limits)
        steps = int(round(duration / dt))
        lq = np.zeros((steps, self.n))
        lqd = np.zeros((steps, self.n))
        _simulate_kernel(q, qd, tau, float(dt), steps, p.K, p.inertia, p.grav, p.friction, p.lo, p.hi,
                        self._M, self._h, self._cs, self._wk, lq, lqd)
        return lq, lqd


def link_contacts(q, links, obstacles, link_radius: float = 0.0, max_contacts: int = 64) -> list[Contact]:
    """Contacts of the links at posture ``q`` with circular obstacles [(cx, cy, r), ...]."""
    q = np.ascontiguousarray(q, dtype=np.float64)
    links = np.ascontiguousarray(links, dtype=np.float64)
    obs = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
    if obs.shape[0] == 0:
        return []
    pts = np.zeros((q.shape[0] + 1, 2))
    _joint_positions(q, links, pts)
    out = np.zeros((max_contacts, 5))
    k = _contacts_kernel(pts, np.ascontiguousarray(obs[:, :2]), np.ascontiguousarray(obs[:, 2]),
                        float(link_radius), out)
    return [Contact(int(r[0]), int(r[1]), r[2:4].copy(), float(r[4])) for r in out[:k]]


__all__ = ["ArmDynamicsConfig", "ArmDynamics", "DynParams", "dyn_params", "Contact", "link_contacts",
           "_mass_bias", "_forward_dynamics", "_rk4_step", "_apply_joint_stops", "_energy_kernel",
           "_contacts_kernel", "_cholesky_inplace", "_cholesky_solve"]
