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

import numpy as np
from numba import njit


@njit(cache=True)
def residual(theta, kv, i):
    """f_i for 1 <= i <= n-2."""
    return kv[i - 1] * theta[i] - kv[i] * theta[i + 1]


@njit(cache=True)
def residual_sq_sum(theta, kv):
    """sum_i f_i^2 (in the squared unit of theta)."""
    n = theta.shape[0]
    s = 0.0
    for i in range(1, n - 1):
        f = residual(theta, kv, i)
        s += f * f
    return s


@njit(cache=True)
def postural_step(theta, kv, gain, out):
    """Fill ``out`` with eq. 4.7's delta_theta (same unit as theta)."""
    n = theta.shape[0]
    for i in range(n):
        out[i] = 0.0
    if n < 3:
        return
    for i in range(1, n):
        if i == 1:
            out[i] = -gain * kv[0] * residual(theta, kv, 1)
        elif i == n - 1:
            out[i] = gain * kv[i - 1] * residual(theta, kv, i - 1)
        else:
            out[i] = gain * kv[i - 1] * (residual(theta, kv, i - 1) - residual(theta, kv, i))


def postural_step_np(theta: np.ndarray, kv: np.ndarray, gain: float) -> np.ndarray:
    out = np.zeros(len(theta))
    postural_step(np.asarray(theta, dtype=np.float64), np.asarray(kv, dtype=np.float64), float(gain), out)
    return out


# ---------------------------------------------------------------------------------------------
# Obstacles (§5.3): a 2-D retina CMAC (R-CMAC, a short-term memory trained to 1.0 with eta = 1
# at an obstacle) is queried at every elbow; a super-threshold response g adjusts the K vector
# read from the K-CMAC at the current context by g * k_gain * (+1, -1, +1) around that joint
# (so that joint opens relative to its neighbours) and trains the K-CMAC there. The postural
# step then uses the local K. The K-CMAC stores K - kv (kv = the configured K), so an empty
# K-CMAC means the configured constant K (the seed's "null CMAC represents (1, 1, ..., 1)").
#
# `obs` tuple: (state i8[2] = (active, count), Rw, Rbm, Rtab, Kw, Kbm, Kcnt, Ktab,
#               ofp f8[2] = (threshold, k_gain), centers f8[MAX, 3] (x, y, r),
#               raddr, ract, rout, kaddr, kact, kvec, kwork)
# ---------------------------------------------------------------------------------------------
from .arm import closest_on_segment, joint_positions  # noqa: E402
from .cmac import cmac_addresses, cmac_learn_addr, cmac_lookup, cmac_lookup_addr  # noqa: E402

MAX_OBSTACLES = 64


@njit(cache=True)
def local_k(obs, x, kv, out):
    """out = K at context x (the configured kv plus the K-CMAC's learned deviation)."""
    state, Rw, Rbm, Rtab, Kw, Kbm, Kcnt, Ktab, ofp, centers, raddr, ract, rout, kaddr, kact, kvec, kwork = obs
    cmac_addresses(x, Ktab, kaddr, kact)
    cmac_lookup_addr(Kw, kaddr, kact, kvec)
    for i in range(out.shape[0]):
        out[i] = kv[i] + kvec[i]


@njit(cache=True)
def obstacle_step(theta, links, pts, x, obs, eta):
    """Sense every elbow on the retina and adjust/train the K-CMAC at x. Returns how many
    elbows were near an obstacle."""
    state, Rw, Rbm, Rtab, Kw, Kbm, Kcnt, Ktab, ofp, centers, raddr, ract, rout, kaddr, kact, kvec, kwork = obs
    if state[0] == 0:
        return 0
    joint_positions(theta, links, pts)
    n = theta.shape[0]
    p = np.empty(2)
    count = 0
    for j in range(1, n):
        p[0] = pts[j, 0]
        p[1] = pts[j, 1]
        cmac_lookup(Rw, Rbm, Rtab, p, raddr, ract, rout)
        g = min(rout[0], 1.0)
        if g > ofp[0]:
            ss = cmac_addresses(x, Ktab, kaddr, kact)
            cmac_lookup_addr(Kw, kaddr, kact, kvec)
            c = j - 1
            d = ofp[1] * g
            kvec[c] -= d
            if c - 1 >= 0:
                kvec[c - 1] += d
            if c + 1 < n - 1:
                kvec[c + 1] += d
            cmac_learn_addr(Kw, Kcnt, kaddr, kact, ss, kvec, eta, kwork)
            count += 1
    return count


@njit(cache=True)
def clearance(theta, links, pts, obs):
    """Smallest distance from any link to any presented obstacle's surface (inf if none)."""
    state = obs[0]
    centers = obs[9]
    best = np.inf
    if state[1] == 0:
        return best
    joint_positions(theta, links, pts)
    n = theta.shape[0]
    for o in range(state[1]):
        cx = centers[o, 0]
        cy = centers[o, 1]
        r = centers[o, 2]
        for i in range(n):
            _, _, d = closest_on_segment(pts[i, 0], pts[i, 1], pts[i + 1, 0], pts[i + 1, 1], cx, cy)
            if d - r < best:
                best = d - r
    return best
