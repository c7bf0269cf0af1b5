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
