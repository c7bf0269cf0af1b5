"""Critics and step-size control (§2.4.3, §3.2.3-3.2.4, §4.8.12; Appendix F part III).

The analytic forward model of the arm stands in for the plant ("world as model"), as in the
seed's experiments. A move passes the allowed-cone critic when the cosine between the desired
hand direction and the predicted hand step lies in [cos(phi_90), cos(phi_0)], after optional
zero-mean uniform noise is added to that dot product (section 4.8.12: variance sigma^2 = noise *
(cos(phi_0) - cos(phi_90)), ARM.INI's "heating value"), the noisy reading clipped to [-1, 1].
The AGC scales a joint move until the
predicted hand step is within [agc_low, agc_high] step lengths, assuming local linearity
(Appendix C). With the adaptive critic (core/adaptive_critic.py) the hand step is predicted by
its learned forward model instead (:func:`_model_step`, ``use_jac``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from artforms_ros.core.adaptive_critic import _widened_cos90
from artforms_ros.core.arm import _fk
from artforms_ros.core.rng import _uniform

AGC_OK = 0
AGC_ZERO = 1      # the move produces no hand motion
AGC_NO_FIT = 2    # could not land in the window within the allowed iterations


@njit(cache=True)
def _cone_critic(dx, dy, sx, sy, cos_phi0, cos_phi90, noise_amp, rng):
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
        c += noise_amp * (2.0 * _uniform(rng) - 1.0)
        c = min(max(c, -1.0), 1.0)
    return cos_phi90 - 1e-12 <= c <= cos_phi0 + 1e-12


@njit(cache=True)
def _critic_accepts(dx, dy, sx, sy, cos_phi0, cos_phi90, noise_amp, rng, adaptive, sigma):
    """The critic's verdict on the predicted hand step (sx, sy): :func:`_cone_critic`, or with
    ``adaptive`` (the adaptive critic, core/adaptive_critic.py) the cone widened by the confidence
    ``sigma``, phi_90adj = 180 - sigma * 180 + sigma * phi_90; a naive critic (sigma = 0) lets any
    move pass, also one whose step its forward model cannot predict (seed §6.3.1).

    dx, dy, sx, sy, cos_phi0, cos_phi90, noise_amp, rng   as :func:`_cone_critic`
    adaptive        bool           the adaptive critic judges
    sigma           float          its confidence at the posture, in [0, 1] (read with ``adaptive``)
    """
    if adaptive:
        if sigma <= 0.0:
            return True
        cos_phi90 = _widened_cos90(cos_phi90, sigma)
    return _cone_critic(dx, dy, sx, sy, cos_phi0, cos_phi90, noise_amp, rng)


@njit(cache=True)
def _predict_posture(theta, dth, lo, hi, out):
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
def _agc(theta, hx, hy, dth, links, lo, hi, step, agc_low, agc_high, iterations, max_gain, trial):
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
    return _agc_part(theta, hx, hy, dth[:0], dth, links, lo, hi, step, agc_low, agc_high, iterations, max_gain, trial)


@njit(cache=True)
def _agc_part(theta, hx, hy, keep, dth, links, lo, hi, step, agc_low, agc_high, iterations, max_gain, trial):
    """:func:`_agc` of the move ``keep + dth`` that scales ``dth`` alone (``keep`` executed as it is;
    a zero-length ``keep``: none, the AGC of ``dth``). The planner scales the hand-moving part of
    a trusted recall this way, where the part that leaves the hand still must not be amplified.

    keep        float64[n] or float64[0]  the part of the move that is not scaled (rad)
    (the other arguments as :func:`_agc`; ``trial`` = theta + keep + dth within the stops)

    theta, hx, hy, links, lo, hi, step, agc_low, agc_high, iterations, max_gain   as :func:`_agc`
    dth             float64[n]     the part that is scaled (rad), in place
    trial           float64[n]     out: theta + keep + dth within the stops (rad)
    """
    return _agc_model(theta, hx, hy, keep, dth, links, np.zeros((2, 0)), False, lo, hi, step, agc_low, agc_high,
                     iterations, max_gain, np.inf, trial)


@njit(cache=True)
def _model_step(theta, trial, hx, hy, links, jac, use_jac):
    """The hand step (sx, sy) lu the model predicts for moving from ``theta`` (hand at (hx, hy)) to
    ``trial``: the analytic forward model fk(trial) - hand, or with ``use_jac`` the adaptive
    critic's forward model, jac (trial - theta) (core/adaptive_critic.py).

    theta, trial    float64[n]     the posture and the predicted posture after the move (rad)
    hx, hy          float          the hand at theta (lu)
    links           float64[n]     link lengths (lu; not read with ``use_jac``)
    jac             float64[2, n]  the forward model's Jacobian at theta (lu / rad; read with ``use_jac``)
    use_jac         bool           predict with ``jac`` instead of the links
    """
    if use_jac:
        sx = 0.0
        sy = 0.0
        for i in range(theta.shape[0]):
            d = trial[i] - theta[i]
            sx += jac[0, i] * d
            sy += jac[1, i] * d
        return sx, sy
    x, y = _fk(trial, links)
    return x - hx, y - hy


@njit(cache=True)
def _model_empty(jac):
    """True when the forward model's Jacobian ``jac`` (float64[2, n]) is zero: it has no data there."""
    for j in range(jac.shape[1]):
        if jac[0, j] != 0.0 or jac[1, j] != 0.0:
            return False
    return True


@njit(cache=True)
def _predict_move(theta, keep, dth, part, lo, hi, trial):
    """The posture the move ``dth`` (on top of ``keep`` when ``part``) leads to from ``theta``, the
    stops applied (:func:`_predict_posture`), into ``trial``.

    theta           float64[n]     posture (rad)
    keep            float64[n] or float64[0]  the part of the move kept as it is (read with ``part``)
    dth             float64[n]     the part scaled (rad)
    part            bool           ``keep`` is given
    lo, hi          float64[n]     joint stops (rad)
    trial           float64[n]     out: the predicted posture (rad)
    """
    if part:
        for i in range(theta.shape[0]):
            trial[i] = keep[i] + dth[i]
        _predict_posture(theta, trial, lo, hi, trial)
    else:
        _predict_posture(theta, dth, lo, hi, trial)


@njit(cache=True)
def _agc_model(theta, hx, hy, keep, dth, links, jac, use_jac, lo, hi, step, agc_low, agc_high, iterations, max_gain,
              cap, trial):
    """:func:`_agc_part` with the hand step predicted by :func:`_model_step`: the analytic forward
    model, or with ``use_jac`` the adaptive critic's. A forward model with no data at ``theta``
    (:func:`_model_empty`) cannot scale: the move is taken as it is (AGC_OK, predicted step (0, 0);
    the adaptive critic's naive cone lets it pass, docs/adaptive_critic.md). A move that needs a
    total gain above ``cap`` (but within ``max_gain``) is taken at the gain ``cap`` (AGC_OK, its
    predicted step returned): a young forward model that underestimates the hand step would
    otherwise refuse every move, and the arm, executing none, would teach it nothing.

    theta, hx, hy, keep, dth, links, lo, hi, step, agc_low, agc_high, iterations, max_gain, trial
                    as :func:`_agc_part` (``links`` not read with ``use_jac``)
    jac             float64[2, n] or float64[2, 0]  the forward model's Jacobian at theta (lu / rad)
    use_jac         bool           predict with ``jac``
    cap             float          critic_max_gain with the adaptive critic; inf: no cap (the analytic AGC)
    """
    n = theta.shape[0]
    sx = 0.0
    sy = 0.0
    gain = 1.0
    part = keep.shape[0] > 0
    for it in range(iterations):
        _predict_move(theta, keep, dth, part, lo, hi, trial)
        if use_jac and it == 0 and _model_empty(jac):
            return AGC_OK, 0.0, 0.0
        sx, sy = _model_step(theta, trial, hx, hy, links, jac, use_jac)
        L = np.sqrt(sx * sx + sy * sy)
        if L < 1e-9 * step:
            return AGC_ZERO, sx, sy
        if agc_low * step <= L <= agc_high * step:
            return AGC_OK, sx, sy
        f = step / L
        if gain * f > max_gain:
            return AGC_NO_FIT, sx, sy
        if gain * f > cap:
            f = cap / gain
            for i in range(n):
                dth[i] *= f
            _predict_move(theta, keep, dth, part, lo, hi, trial)
            sx, sy = _model_step(theta, trial, hx, hy, links, jac, use_jac)
            return AGC_OK, sx, sy
        gain *= f
        for i in range(n):
            dth[i] *= f
    return AGC_NO_FIT, sx, sy


@njit(cache=True)
def _stop_share(theta, hx, hy, dth, links, lo, hi, tmp):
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
    return _stop_share_model(theta, hx, hy, dth, links, np.zeros((2, 0)), False, lo, hi, tmp)


@njit(cache=True)
def _stop_share_model(theta, hx, hy, dth, links, jac, use_jac, lo, hi, tmp):
    """:func:`_stop_share` with the hand steps predicted by :func:`_model_step` (the analytic forward
    model, or with ``use_jac`` the adaptive critic's).

    theta, hx, hy, dth, links, lo, hi, tmp   as :func:`_stop_share` (``links`` not read with ``use_jac``)
    jac             float64[2, n] or float64[2, 0]  the forward model's Jacobian at theta (lu / rad)
    use_jac         bool           predict with ``jac``
    """
    if not _predict_posture(theta, dth, lo, hi, tmp):
        return 1.0
    x, y = _model_step(theta, tmp, hx, hy, links, jac, use_jac)
    stopped = np.sqrt(x * x + y * y)
    for i in range(theta.shape[0]):
        tmp[i] = theta[i] + dth[i]
    x, y = _model_step(theta, tmp, hx, hy, links, jac, use_jac)
    free = np.sqrt(x * x + y * y)
    if stopped <= 1e-12 * max(free, 1e-300):
        return np.inf
    return max(free / stopped, 1.0)
