"""Postural constraints of ARTFORMS-2 (§4.6.4, eq. 4.7; SatisfyPosturalConstraints in Appendix F).

For the non-base joints (0-based indices 1..n-1) and the K vector ``kv`` (length n-1, kv[i-1]
belongs to joint i) the objective functions are

    f_i = kv[i-1] * theta_i - kv[i] * theta_{i+1},        i = 1 .. n-2

and the constraint step is delta_theta = -gain * grad(1/2 sum_i f_i^2), i.e. eq. 4.7:

    ddj[1]   = -gain * kv[0]   * f_1
    ddj[i]   =  gain * kv[i-1] * (f_{i-1} - f_i)
    ddj[n-1] =  gain * kv[n-2] * f_{n-2}

with gain = lambda / joint_scale (the seed computes ddj in 1/100 deg from angles in 1/10 deg).
The base joint is free (ddj[0] = 0). A 2-joint arm has no constraint.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from artforms_ros.core.arm import PlanarArm, _closest_on_segment, _joint_positions
from artforms_ros.core.cmac import CMACTables, _cmac_addresses, _cmac_learn_addr, _cmac_lookup, _cmac_lookup_addr


@njit(cache=True)
def _residual(theta, kv, i):
    """f_i for 1 <= i <= n-2.

    theta           float64[n]     posture (rad)
    kv              float64[n-1]   the K vector of eq. 4.7
    i               int            the row
    """
    return kv[i - 1] * theta[i] - kv[i] * theta[i + 1]


@njit(cache=True)
def _residual_sq_sum(theta, kv):
    """sum_i f_i^2 (in the squared unit of theta).

    theta           float64[n]     posture (rad)
    kv              float64[n-1]   the K vector of eq. 4.7
    """
    n = theta.shape[0]
    s = 0.0
    for i in range(1, n - 1):
        f = _residual(theta, kv, i)
        s += f * f
    return s


@njit(cache=True)
def _postural_step(theta, kv, gain, out):
    """Fill ``out`` with eq. 4.7's delta_theta (same unit as theta).

    theta  float64[n]    posture (rad)
    kv     float64[n-1]  the K vector (kv[i-1] belongs to joint i)
    gain   float         lambda / joint_scale
    out    float64[n]    delta_theta (rad); out[0] = 0 (the base is free)
    """
    n = theta.shape[0]
    for i in range(n):
        out[i] = 0.0
    if n < 3:
        return
    for i in range(1, n):
        if i == 1:
            out[i] = -gain * kv[0] * _residual(theta, kv, 1)
        elif i == n - 1:
            out[i] = gain * kv[i - 1] * _residual(theta, kv, i - 1)
        else:
            out[i] = gain * kv[i - 1] * (_residual(theta, kv, i - 1) - _residual(theta, kv, i))


@njit(cache=True)
def _solve_in_place(A, b, m):
    """Solve A[:m, :m] x = b[:m] by Gaussian elimination with partial pivoting, x into b; A is
    destroyed. Returns False when A is singular (a pivot below 1e-14)."""
    for k in range(m):
        p = k
        big = abs(A[k, k])
        for r in range(k + 1, m):
            if abs(A[r, k]) > big:
                big = abs(A[r, k])
                p = r
        if big < 1e-14:
            return False
        if p != k:
            for c in range(m):
                t = A[k, c]
                A[k, c] = A[p, c]
                A[p, c] = t
            t = b[k]
            b[k] = b[p]
            b[p] = t
        for r in range(k + 1, m):
            f = A[r, k] / A[k, k]
            if f != 0.0:
                for c in range(k, m):
                    A[r, c] -= f * A[k, c]
                b[r] -= f * b[k]
    for k in range(m - 1, -1, -1):
        s = b[k]
        for c in range(k + 1, m):
            s -= A[k, c] * b[c]
        b[k] = s / A[k, k]
    return True


@njit(cache=True)
def _posture_optimal_step(theta, jac, lo, hi, ex, ey, kv, mu, kkt, rhs, fixed, dth):
    """The hand step (ex, ey) lu at ``theta`` with the posture held as well as the stops allow, as
    a null-space controller with a converged secondary task does: dth minimises
    sum_i f_i(theta + dth)^2 + mu |dth|^2 subject to J dth = (ex, ey) (first order), with an active
    set for the stops (a joint the step would push past its stop goes onto it and is held there,
    the others re-solved). Returns False (dth zero) when no free joints can make the step.

    theta   float64[n]   posture (rad)
    jac     float64[2, n]  hand Jacobian at theta (lu / rad)
    lo, hi  float64[n]   joint stops (rad)
    ex, ey  float        the hand step (lu)
    kv      float64[n-1] the K vector of eq. 4.7
    mu      float        damping (rad^-2 against the squared residuals): the larger, the smaller the
                         posture correction per step
    kkt     float64[n+2, n+2], rhs float64[n+2], fixed bool[n]: scratch
    dth     float64[n]   out (rad)
    """
    n = theta.shape[0]
    for j in range(n):
        fixed[j] = False
        dth[j] = 0.0
    for _round in range(n + 1):
        # free joints' indices in order; fixed joints keep their dth (onto a stop or 0)
        m = 0
        for j in range(n):
            if not fixed[j]:
                m += 1
        if m == 0:
            for j in range(n):
                dth[j] = 0.0
            return False
        # residual gradient of the fixed part: g = F^T F (theta + dth_fixed)
        rx = ex
        ry = ey
        for j in range(n):
            if fixed[j]:
                rx -= jac[0, j] * dth[j]
                ry -= jac[1, j] * dth[j]
        for r in range(m + 2):
            rhs[r] = 0.0
            for c in range(m + 2):
                kkt[r, c] = 0.0
        # H = F^T F + mu I over the free joints; F has rows i = 1..n-2: kv[i-1] e_i - kv[i] e_{i+1}
        a = 0
        for j in range(n):
            if fixed[j]:
                continue
            b = 0
            for k in range(n):
                if fixed[k]:
                    continue
                h = 0.0
                for i in range(1, n - 1):
                    fj = kv[i - 1] if j == i else (-kv[i] if j == i + 1 else 0.0)
                    fk = kv[i - 1] if k == i else (-kv[i] if k == i + 1 else 0.0)
                    h += fj * fk
                if j == k:
                    h += mu
                kkt[a, b] = h
                b += 1
            g = 0.0
            for i in range(1, n - 1):
                fj = kv[i - 1] if j == i else (-kv[i] if j == i + 1 else 0.0)
                if fj != 0.0:
                    fi = kv[i - 1] * theta[i] - kv[i] * theta[i + 1]
                    if fixed[i]:
                        fi += kv[i - 1] * dth[i]
                    if fixed[i + 1]:
                        fi -= kv[i] * dth[i + 1]
                    g += fj * fi
            rhs[a] = -g
            kkt[a, m] = jac[0, j]
            kkt[a, m + 1] = jac[1, j]
            kkt[m, a] = jac[0, j]
            kkt[m + 1, a] = jac[1, j]
            a += 1
        rhs[m] = rx
        rhs[m + 1] = ry
        if not _solve_in_place(kkt, rhs, m + 2):
            for j in range(n):
                dth[j] = 0.0
            return False
        more = False
        a = 0
        for j in range(n):
            if fixed[j]:
                continue
            d = rhs[a]
            a += 1
            if theta[j] + d > hi[j] or theta[j] + d < lo[j]:
                dth[j] = min(max(theta[j] + d, lo[j]), hi[j]) - theta[j]
                fixed[j] = True
                more = True
            else:
                dth[j] = d
        if not more:
            return True
    return True


def postural_step_np(theta: np.ndarray, kv: np.ndarray, gain: float) -> np.ndarray:
    out = np.zeros(len(theta))
    _postural_step(np.asarray(theta, dtype=np.float64), np.asarray(kv, dtype=np.float64), float(gain), out)
    return out


def constraint_matrix(kv: np.ndarray) -> np.ndarray:
    """The rows of eq. 4.7 as a matrix F (n-2 x n): F @ theta = (f_1, ..., f_{n-2})."""
    kv = np.asarray(kv, dtype=np.float64)
    n = kv.shape[0] + 1
    F = np.zeros((max(n - 2, 0), n))
    for i in range(1, n - 1):
        F[i - 1, i] = kv[i - 1]
        F[i - 1, i + 1] = -kv[i]
    return F


def _hold(arm: PlanarArm, th: np.ndarray, p: np.ndarray, F: np.ndarray, H: np.ndarray, lo: np.ndarray,
          hi: np.ndarray, newton: int) -> tuple[np.ndarray, bool]:
    """Newton steps of min |F (th + d)|^2 + damping |d|^2 subject to J d = hand error toward ``p``,
    with an active set for the stops (a joint the step would push past a stop goes to it and is held
    there), from ``th``. Returns the posture and whether it puts the hand on ``p`` (1e-3 of the reach)."""
    n = arm.num_joints
    th = th.copy()
    for _ in range(newton):
        d = np.zeros(n)
        fixed = np.zeros(n, dtype=bool)
        for _round in range(n + 1):
            e = p - arm.hand(th)
            J = arm.jacobian(th)
            free = ~fixed
            m = int(free.sum())
            K = np.zeros((m + 2, m + 2))
            K[:m, :m] = H[np.ix_(free, free)]
            K[:m, m:] = J[:, free].T
            K[m:, :m] = J[:, free]
            try:
                sol = np.linalg.solve(K, np.concatenate([-(F.T @ (F @ th))[free], e]))
            except np.linalg.LinAlgError:
                return th, False
            d = np.zeros(n)
            d[free] = sol[:m]
            out = free & ((th + d > hi) | (th + d < lo))
            if not out.any():
                break
            th[out] = np.clip(th[out] + d[out], lo[out], hi[out])   # onto the stop, held there
            fixed |= out
        big = float(np.abs(d).max())
        th = np.clip(th + (d if big <= 0.1 else d * (0.1 / big)), lo, hi)
        if big < 1e-7:
            break
    return th, float(np.hypot(*(p - arm.hand(th)))) <= 1e-3 * arm.reach


def line_points(a: np.ndarray, b: np.ndarray, spacing: float = 1.0) -> np.ndarray:
    """a, b and the points between them, at most ``spacing`` lu apart (evenly spaced): the points
    at which a line is checked (reachability, the constraint floors)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    steps = max(1, int(math.ceil(float(np.hypot(*(b - a))) / spacing)))
    return a + (b - a) * (np.arange(steps + 1)[:, None] / steps)


def line_floor(arm: PlanarArm, theta: np.ndarray, a: np.ndarray, b: np.ndarray, kv: np.ndarray,
               spacing: float = 1.0, newton: int = 30, damping: float = 1e-3) -> tuple[float, np.ndarray]:
    """How well the constraint of eq. 4.7 can be met with the hand on the straight line from
    ``a`` to ``b``: at points ``spacing`` lu apart the posture within the arm's reach limits
    (``PlanarArm.reach_limits``) that puts the hand on the point with the smallest residual
    sum f_i^2, continued from ``theta`` (the posture at ``a``) along the line (``_hold``: Newton
    steps with an active set for the stops). Returns (RMS of sqrt(sum f_i^2) over the points in
    degrees, the posture at ``b``), the first being the postural error density (eq. 4.8) of a
    planner that followed the line at that posture with unit steps, and ``inf`` when the hand
    cannot be held on the line within the stops. A local answer: another route could do better
    (:func:`attainable_floor` tries several)."""
    lo, hi = arm.reach_limits()
    kv = np.asarray(kv, dtype=np.float64)
    F = constraint_matrix(kv)
    H = F.T @ F + damping * np.eye(arm.num_joints)
    th = np.clip(np.asarray(theta, dtype=np.float64), lo, hi)
    pts = line_points(a, b, spacing)[1:]
    acc = 0.0
    for p in pts:
        th, ok = _hold(arm, th, p, F, H, lo, hi, newton)
        if not ok:
            return math.inf, th
        acc += _residual_sq_sum(th, kv)
    return math.degrees(math.sqrt(acc / len(pts))), th


def _reseed(arm: PlanarArm, p: np.ndarray, F: np.ndarray, H: np.ndarray, lo: np.ndarray, hi: np.ndarray,
            newton: int) -> list[np.ndarray]:
    """A route from the posture the reach search finds on ``p`` ([] when it finds none)."""
    found, dist = arm.solve(p)
    if dist > arm.reach_tolerance:
        return []
    th, ok = _hold(arm, found, p, F, H, lo, hi, newton)
    return [th if ok else found]


def floor_density(rms_deg: float, step: float) -> float:
    """A floor of :func:`attainable_floor` or :func:`line_floor` (the RMS over the line's points of
    sqrt(sum f_i^2), deg) as eq. 4.8's postural error density of a planner that takes hand steps
    of ``step`` lu along the line: the density sums the squared residuals over the steps and
    divides by the path length, so L / step steps at that residual give RMS^2 / step. At the
    seed's unit step (1 lu) the two are the same; a run whose hand step is a 36th of a 22-lu
    reach (0.61 lu) has densities 1.28 times the RMS, and its posture is judged against the floor
    in its own units (robustness.run_cell, `artforms lines`)."""
    if not step > 0.0:
        raise ValueError(f"the hand step must be > 0 lu, got {step}")
    return rms_deg / math.sqrt(step)


class Floor(NamedTuple):
    """What :func:`attainable_floor` found along a line."""

    density: float      # the least postural error density of the routes (deg; inf: a point no posture found holds)
    continuous: bool    # some route held the hand on every point from the start without a restart
    route: float = math.inf   # the least density of one route that did (deg; inf: none did): a posture
                              # path a planner could follow, where ``density`` takes each point's best route
    held: float = 0.0   # the largest share of the line's points one route held from the start on


def attainable_floor(arm: PlanarArm, a: np.ndarray, b: np.ndarray, kv: np.ndarray, spacing: float = 1.0,
                     branches: int = 16, newton: int = 30, damping: float = 1e-3) -> Floor:
    """The least postural error density (deg, as :func:`line_floor`) with which any of several
    routes holds the hand on the straight line from ``a`` to ``b`` within the stops: ``branches``
    start postures spread over the stop box (``arm.reach_starts``), each brought onto ``a`` and
    carried along the line as :func:`line_floor` does; at every point the smallest residual of
    the routes that hold the hand there (a route that loses the line is restarted from the others'
    best posture, and when all do, from the posture ``arm.solve`` finds on the point). The best
    of the routes tried, so an estimate from above of the least a planner on the line could reach
    (local searches; a better route may exist): the judge of the posture of the user family, where
    the constraint often cannot be held (docs/robustness.md). ``inf`` only when no posture found
    holds the hand on some point. ``continuous`` is False when every route lost the line somewhere
    (a restart was needed): no route found follows the line without leaving it, a line that a
    planner moving the hand straight may be unable to follow (a local search: not a proof).
    ``route`` is the density of the best route that held the whole line on its own (each point's
    best may belong to different routes, so ``density`` <= ``route``), ``held`` the largest share
    of the points a route held from the start before it first lost the line (1.0: a route followed
    it all)."""
    from artforms_ros.core.arm import reach_starts

    lo, hi = arm.reach_limits()
    kv = np.asarray(kv, dtype=np.float64)
    F = constraint_matrix(kv)
    H = F.T @ F + damping * np.eye(arm.num_joints)
    a = np.asarray(a, dtype=np.float64)
    routes = []
    for th in reach_starts(lo, hi, branches):
        th, ok = _hold(arm, th, a, F, H, lo, hi, 3 * newton)
        if ok:
            routes.append(th)
    continuous = True
    if not routes:
        continuous = False
        routes = _reseed(arm, a, F, H, lo, hi, 3 * newton)
        if not routes:
            return Floor(math.inf, False)
    # per route: whether its path runs from ``a`` without a restart (a copy of another route
    # taken where that one was is such a path), and the residuals summed along it
    own = [continuous] * len(routes)
    own_acc = [0.0] * len(routes)
    acc = 0.0
    pts = line_points(a, b, spacing)[1:]
    reached = 0     # points held by a route of its own from the start
    for p in pts:
        held, res, held_own, held_acc = [], [], [], []
        for th, o, oa in zip(routes, own, own_acc):
            th, ok = _hold(arm, th, p, F, H, lo, hi, newton)
            if ok:
                r = _residual_sq_sum(th, kv)
                held.append(th)
                res.append(r)
                held_own.append(o)
                held_acc.append(oa + r if o else 0.0)
        if not held:
            # every route lost the line (a fold of the workspace, tiny links): start afresh
            continuous = False
            held = _reseed(arm, p, F, H, lo, hi, 3 * newton)
            if not held:
                return Floor(math.inf, False, math.inf, reached / len(pts))
            res = [_residual_sq_sum(th, kv) for th in held]
            held_own, held_acc = [False] * len(held), [0.0] * len(held)
        if any(held_own):
            reached += 1
        k = int(np.argmin(res))
        acc += res[k]
        extra = len(routes) - len(held)
        # a lost route goes on from the best one's posture: a copy of it, its history included
        routes = held + [held[k]] * extra
        own = held_own + [held_own[k]] * extra
        own_acc = held_acc + [held_acc[k]] * extra
    own_best = min((x for x, o in zip(own_acc, own) if o), default=math.inf)
    route = math.degrees(math.sqrt(own_best / len(pts))) if math.isfinite(own_best) else math.inf
    return Floor(math.degrees(math.sqrt(acc / len(pts))), continuous, route, reached / len(pts))


# ---------------------------------------------------------------------------------------------
# Obstacles (§5.3): a 2-D retina CMAC (R-CMAC, a short-term memory trained to 1.0 with eta = 1
# at an obstacle) is queried at every elbow; a super-threshold response g adjusts the K vector
# read from the K-CMAC at the current context by g * k_gain * (+1, -1, +1) around that joint
# (so that joint opens relative to its neighbours) and trains the K-CMAC there. The postural
# step then uses the local K. The K-CMAC stores K - kv (kv = the configured K), so an empty
# K-CMAC means the configured constant K (the seed's "null CMAC represents (1, 1, ..., 1)").
# ---------------------------------------------------------------------------------------------
MAX_OBSTACLES = 64
# ObstacleLayer.state (int64[N_OBS_STATE])
OBS_ACTIVE = 0       # 1 once the retina holds an obstacle or a contact
OBS_COUNT = 1        # obstacles registered in ObstacleLayer.centers
N_OBS_STATE = 2
# ObstacleLayer.ofp (float64[N_OBS_FP])
OFP_THRESHOLD = 0    # retina response above which an elbow is near an obstacle (retina_threshold)
OFP_K_GAIN = 1       # K adjustment per unit of retina response (k_gain)
N_OBS_FP = 2


class ObstacleLayer(NamedTuple):
    """The obstacle layer as the kernels take it (``n`` joints; ``Cr``, ``C`` the retina's and the
    K-CMAC's generalization)."""

    state: np.ndarray           # int64[N_OBS_STATE]: OBS_* above
    retina_w: np.ndarray        # float64[Mr, 1]: R-CMAC weights
    retina_bitmap: np.ndarray   # uint8[Mr]
    retina_tables: CMACTables
    k_w: np.ndarray             # float64[M, n-1]: K-CMAC weights (K - kv)
    k_bitmap: np.ndarray        # uint8[M]
    k_counts: np.ndarray        # uint32[M]
    k_tables: CMACTables
    ofp: np.ndarray             # float64[N_OBS_FP]: OFP_* above
    centers: np.ndarray         # float64[MAX_OBSTACLES, 3]: registered obstacles (x, y, radius), lu
    r_addr: np.ndarray          # int64[Cr]: scratch
    r_act: np.ndarray           # float64[Cr]: scratch
    r_out: np.ndarray           # float64[1]: scratch (retina response)
    k_addr: np.ndarray          # int64[C]: scratch
    k_act: np.ndarray           # float64[C]: scratch
    k_vec: np.ndarray           # float64[n-1]: scratch (K-CMAC response)
    k_work: np.ndarray          # float64[n-1]: scratch


@njit(cache=True)
def _local_k(obs, x, kv, out):
    """out (float64[n-1]) = K at context x (float64[n+2]: direction, posture): the configured
    kv (float64[n-1]) plus the K-CMAC's learned deviation; ``obs`` an ObstacleLayer."""
    _cmac_addresses(x, obs.k_tables, obs.k_addr, obs.k_act)
    _cmac_lookup_addr(obs.k_w, obs.k_addr, obs.k_act, obs.k_vec)
    for i in range(out.shape[0]):
        out[i] = kv[i] + obs.k_vec[i]


@njit(cache=True)
def _obstacle_step(theta, links, pts, x, obs, eta):
    """Sense every elbow on the retina and adjust/train the K-CMAC at x. Returns how many
    elbows were near an obstacle.

    theta  float64[n]       posture whose elbows are sensed (rad)
    links  float64[n]       link lengths (lu)
    pts    float64[n+1, 2]  scratch: joint positions (lu)
    x      float64[n+2]     the context (direction, posture) at which the K-CMAC learns
    obs    ObstacleLayer    its K-CMAC is trained, its retina's bitmap marked
    eta    float            the K-CMAC's learning rate
    """
    if obs.state[OBS_ACTIVE] == 0:
        return 0
    kaddr = obs.k_addr
    kact = obs.k_act
    kvec = obs.k_vec
    rout = obs.r_out
    ofp = obs.ofp
    _joint_positions(theta, links, pts)
    n = theta.shape[0]
    p = np.empty(2)
    count = 0
    for j in range(1, n):
        p[0] = pts[j, 0]
        p[1] = pts[j, 1]
        _cmac_lookup(obs.retina_w, obs.retina_bitmap, obs.retina_tables, p, obs.r_addr, obs.r_act, rout)
        g = min(rout[0], 1.0)
        if g > ofp[OFP_THRESHOLD]:
            ss = _cmac_addresses(x, obs.k_tables, kaddr, kact)
            _cmac_lookup_addr(obs.k_w, kaddr, kact, kvec)
            c = j - 1
            d = ofp[OFP_K_GAIN] * g
            kvec[c] -= d
            if c - 1 >= 0:
                kvec[c - 1] += d
            if c + 1 < n - 1:
                kvec[c + 1] += d
            _cmac_learn_addr(obs.k_w, obs.k_counts, kaddr, kact, ss, kvec, eta, obs.k_work)
            count += 1
    return count


@njit(cache=True)
def _clearance(theta, links, pts, obs):
    """Smallest distance (lu) from any link to any registered obstacle's surface (inf if none);
    theta float64[n] (rad), links float64[n] (lu), pts float64[n+1, 2] scratch, obs an ObstacleLayer."""
    centers = obs.centers
    count = obs.state[OBS_COUNT]
    best = np.inf
    if count == 0:
        return best
    _joint_positions(theta, links, pts)
    n = theta.shape[0]
    for o in range(count):
        cx = centers[o, 0]
        cy = centers[o, 1]
        r = centers[o, 2]
        for i in range(n):
            _, _, d = _closest_on_segment(pts[i, 0], pts[i, 1], pts[i + 1, 0], pts[i + 1, 1], cx, cy)
            if d - r < best:
                best = d - r
    return best
