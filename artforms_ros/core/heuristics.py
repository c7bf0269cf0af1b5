"""A-priori move generators (§3.2.2; Appendix F part I, heuristic modes 0-6).

mode 0  random flailing: each joint uniform in [-max_step, max_step]
mode 1  one random magnitude for all joints, random sign per joint
mode 2  a random magnitude per joint, one random sign for all joints
mode 3  like mode 1 for signs, magnitudes ascending from base to hand
mode 4  random magnitudes and signs, most change at the base, the rest with weight increasing
        toward the hand; the base turns the goal-directed way (the sign Berkinblitt gives it)
mode 5  like mode 4 with a random sign at the base
mode 6  Berkinblitt synergy: each joint turns by the component of the desired hand direction
        along the hand velocity that joint alone would cause (z x (hand - joint)) . d, i.e.
        J^T d, scaled so the largest joint change is max_step. It is the best one-joint-only
        move for every joint and, for several joints at once, always reduces the distance to
        first order (d . J J^T d >= 0), though not optimally (Fig. 3.3).
Returns a failure code (metrics.CODE_*): CODE_OK, CODE_NOT_ASCENDING (mode 4/5 magnitudes not
ascending) or CODE_ZERO_SUGGESTION.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from artforms_ros.core.arm import _jacobian
from artforms_ros.core.metrics import CODE_NOT_ASCENDING, CODE_OK, CODE_ZERO_SUGGESTION
from artforms_ros.core.rng import _sign, _uniform

BERKINBLITT = 6


@njit(cache=True)
def _berkinblitt(theta, links, jac_known, dx, dy, pts, jac, out):
    """The Berkinblitt synergy's suggestion for the hand direction (dx, dy) at ``theta`` into ``out``.

    theta           float64[n]     posture (rad)
    links           float64[n]     link lengths (lu; not read when ``jac_known``)
    jac_known       bool           ``jac`` already holds the hand Jacobian at theta (the adaptive
                                   critic's forward model); else it is computed from the links
    dx, dy          float          the desired unit hand direction
    pts, jac        float64[n+1, 2], float64[2, n]  scratch (``jac`` read only when ``jac_known``)
    out             float64[n]     out: the suggested joint move (rad)
    """
    if not jac_known:
        _jacobian(theta, links, pts, jac)
    for j in range(theta.shape[0]):
        out[j] = jac[0, j] * dx + jac[1, j] * dy


@njit(cache=True)
def _suggest(mode, theta, links, dx, dy, max_step, rng, pts, jac, out):
    """Write the heuristic joint move of ``mode`` to ``out``; returns a failure code
    (:func:`_suggest_model` with the Jacobian computed from the links).

    mode, theta, links, dx, dy, max_step, rng, pts, jac, out   as :func:`_suggest_model`
    """
    return _suggest_model(mode, theta, links, False, dx, dy, max_step, rng, pts, jac, out)


@njit(cache=True)
def _suggest_model(mode, theta, links, jac_known, dx, dy, max_step, rng, pts, jac, out):
    """Write the heuristic joint move of ``mode`` to ``out``; returns a failure code. Modes 4 and 6
    use the hand Jacobian: from the links, or with ``jac_known`` the one ``jac`` holds (the
    adaptive critic's forward model, core/adaptive_critic.py); the others use no model.

    mode     int          heuristic mode 0..6 (module docstring; BERKINBLITT = 6)
    theta    float64[n]   posture (rad)
    links    float64[n]   link lengths (lu; not read when ``jac_known``)
    jac_known bool        ``jac`` holds the hand Jacobian at theta (modes 4, 6 read it)
    dx, dy   float        desired unit hand direction
    max_step float        largest joint change (rad)
    rng      uint64[1]  generator state (rng.make_state), advanced
    pts      float64[n+1, 2]  scratch: joint positions (lu)
    jac      float64[2, n]    scratch: hand Jacobian (lu / rad); given when ``jac_known``
    out      float64[n]   the suggested move (rad)
    """
    n = theta.shape[0]
    if mode == BERKINBLITT:
        _berkinblitt(theta, links, jac_known, dx, dy, pts, jac, out)
        m = 0.0
        for j in range(n):
            m = max(m, abs(out[j]))
        if m <= 1e-300:
            return CODE_ZERO_SUGGESTION
        for j in range(n):
            out[j] *= max_step / m
        return CODE_OK
    if mode == 0:
        for j in range(n):
            out[j] = max_step * (2.0 * _uniform(rng) - 1.0)
    elif mode == 1:
        mag = max_step * _uniform(rng)
        for j in range(n):
            out[j] = mag * _sign(rng)
    elif mode == 2:
        s = _sign(rng)
        for j in range(n):
            out[j] = s * max_step * _uniform(rng)
    elif mode == 3:
        mags = np.empty(n)
        for j in range(n):
            mags[j] = max_step * _uniform(rng)
        mags.sort()
        for j in range(n):
            out[j] = mags[j] * _sign(rng)
    else:  # modes 4 and 5
        base = max_step * (0.5 + 0.5 * _uniform(rng))
        rest = np.empty(n - 1)
        for j in range(n - 1):
            rest[j] = base * _uniform(rng)
        rest.sort()
        if mode == 4:
            _berkinblitt(theta, links, jac_known, dx, dy, pts, jac, out)  # only its base sign is used
            bs = 1.0 if out[0] >= 0.0 else -1.0
        else:
            bs = _sign(rng)
        for j in range(n - 1):
            out[j + 1] = rest[j] * _sign(rng)
        out[0] = bs * base
        for j in range(2, n):
            if abs(out[j]) < abs(out[j - 1]):
                return CODE_NOT_ASCENDING
    nz = False
    for j in range(n):
        if out[j] != 0.0:
            nz = True
    return CODE_OK if nz else CODE_ZERO_SUGGESTION
