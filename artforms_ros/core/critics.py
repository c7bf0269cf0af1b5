"""Critics and step-size control (§2.4.3, §3.2.3-3.2.4, §4.8.12; Appendix F part III).

The analytic forward model of the arm stands in for the plant ("world as model"), as in the
seed's experiments. A move passes the allowed-cone critic when the cosine between the desired
hand direction and the predicted hand step lies in [cos(phi_90), cos(phi_0)], after optional
zero-mean uniform noise is added to that dot product (section 4.8.12: variance sigma^2 = noise *
(cos(phi_0) - cos(phi_90)), ARM.INI's "heating value"), the noisy reading clipped to [-1, 1].
The AGC scales a joint move until the
predicted hand step is within [agc_low, agc_high] step lengths, assuming local linearity
(Appendix C).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from artforms_ros.core.arm import fk
from artforms_ros.core.rng import uniform

AGC_OK = 0
AGC_ZERO = 1      # the move produces no hand motion
AGC_NO_FIT = 2    # could not land in the window within the allowed iterations


@njit(cache=True)
def cone_critic(dx, dy, sx, sy, cos_phi0, cos_phi90, noise_amp, rng):
    """True when the hand step (sx, sy) lies inside the allowed cone around direction (dx, dy).

    dx, dy     float  desired unit hand direction
    sx, sy     float  predicted hand step (lu)
    cos_phi0   float  cos of the cone's inner angle phi_0 (the upper bound of the cosine)
    cos_phi90  float  cos of the cone's outer angle phi_90 (the lower bound)
    noise_amp  float  half-width of the uniform noise added to the cosine (0: none)
    rng        uint64[1]  generator state (rng.make_state), advanced only when noise_amp > 0
    """
    L = np.sqrt(sx * sx + sy * sy)
    if L <= 0.0:
        return False
    c = (dx * sx + dy * sy) / L
    if noise_amp > 0.0:
        # the noisy reading is still a cosine: clipped to [-1, 1]. Unclipped, phi_0 = 0 (cos = 1)
        # would reject every other perfect move, at any noise level.
        c += noise_amp * (2.0 * uniform(rng) - 1.0)
        c = min(max(c, -1.0), 1.0)
    return cos_phi90 - 1e-12 <= c <= cos_phi0 + 1e-12


@njit(cache=True)
def predict_posture(theta, dth, lo, hi, out):
    """``out`` = the posture ``theta + dth`` as the stops let the plant take it. A joint already
    past a stop (a real arm overshoots a tightened ratchet stop) is not snapped back: the stop
    only blocks moving further out. Returns True when a stop cut the move.

    theta, dth  float64[n]  posture and joint move (rad)
    lo, hi      float64[n]  joint stops (rad)
    out         float64[n]  the predicted posture (rad)
    """
    cut = False
    for i in range(theta.shape[0]):
        v = theta[i] + dth[i]
        lo_i = min(lo[i], theta[i])
        hi_i = max(hi[i], theta[i])
        if v < lo_i:
            v = lo_i
            cut = True
        elif v > hi_i:
            v = hi_i
            cut = True
        out[i] = v
    return cut


@njit(cache=True)
def agc(theta, hx, hy, dth, links, lo, hi, step, agc_low, agc_high, iterations, max_gain, trial):
    """Scale ``dth`` in place toward a unit hand step. ``trial`` receives the clamped posture.
    The total scale factor may not exceed ``max_gain`` (a move that barely moves the hand is
    mostly null-space motion; amplifying it would amplify that too). Returns (status, sx, sy):
    an AGC_* status and the last predicted hand step (lu).

    theta       float64[n]  posture (rad)
    hx, hy      float       hand position at theta (lu)
    dth         float64[n]  the joint move (rad), scaled in place
    links       float64[n]  link lengths (lu)
    lo, hi      float64[n]  joint stops (rad)
    step        float       the unit hand step, step_length (lu)
    agc_low, agc_high  float  the accepted window, in step lengths
    iterations  int         scalings at most
    max_gain    float       largest total scale factor
    trial       float64[n]  out: the predicted posture theta + dth within the stops (rad)
    """
    return agc_part(theta, hx, hy, dth[:0], dth, links, lo, hi, step, agc_low, agc_high, iterations, max_gain, trial)


@njit(cache=True)
def agc_part(theta, hx, hy, keep, dth, links, lo, hi, step, agc_low, agc_high, iterations, max_gain, trial):
    """:func:`agc` of the move ``keep + dth`` that scales ``dth`` alone (``keep`` executed as it is;
    a zero-length ``keep``: none, the AGC of ``dth``). The planner scales the hand-moving part of
    a trusted recall this way, where the part that leaves the hand still must not be amplified.

    keep        float64[n] or float64[0]  the part of the move that is not scaled (rad)
    (the other arguments as :func:`agc`; ``trial`` = theta + keep + dth within the stops)

    theta, hx, hy, links, lo, hi, step, agc_low, agc_high, iterations, max_gain   as :func:`agc`
    dth             float64[n]     the part that is scaled (rad), in place
    trial           float64[n]     out: theta + keep + dth within the stops (rad)
    """
    n = theta.shape[0]
    sx = 0.0
    sy = 0.0
    gain = 1.0
    part = keep.shape[0] > 0
    for _ in range(iterations):
        if part:
            for i in range(n):
                trial[i] = keep[i] + dth[i]
            predict_posture(theta, trial, lo, hi, trial)
        else:
            predict_posture(theta, dth, lo, hi, trial)
        x, y = fk(trial, links)
        sx = x - hx
        sy = y - hy
        L = np.sqrt(sx * sx + sy * sy)
        if L < 1e-9 * step:
            return AGC_ZERO, sx, sy
        if agc_low * step <= L <= agc_high * step:
            return AGC_OK, sx, sy
        f = step / L
        gain *= f
        if gain > max_gain:
            return AGC_NO_FIT, sx, sy
        for i in range(n):
            dth[i] *= f
    return AGC_NO_FIT, sx, sy


@njit(cache=True)
def stop_share(theta, hx, hy, dth, links, lo, hi, tmp):
    """How much a joint stop shortens the hand step of the joint move ``dth``: the hand step
    without the stops over the hand step with them (1.0 when no joint runs past a stop; inf when
    the stops leave no hand motion). The LTM bound applies to a recall's own shortfall; the part
    a stop takes away may be made up by the other joints (docs/learning.md, change 2).

    theta       float64[n]  posture (rad)
    hx, hy      float       hand position at theta (lu)
    dth         float64[n]  the joint move (rad)
    links       float64[n]  link lengths (lu)
    lo, hi      float64[n]  joint stops (rad); a joint already past one may stay there
    tmp         float64[n]  scratch
    """
    if not predict_posture(theta, dth, lo, hi, tmp):
        return 1.0
    x, y = fk(tmp, links)
    stopped = np.sqrt((x - hx) ** 2 + (y - hy) ** 2)
    for i in range(theta.shape[0]):
        tmp[i] = theta[i] + dth[i]
    x, y = fk(tmp, links)
    free = np.sqrt((x - hx) ** 2 + (y - hy) ** 2)
    if stopped <= 1e-12 * max(free, 1e-300):
        return np.inf
    return max(free / stopped, 1.0)
