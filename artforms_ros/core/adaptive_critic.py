"""The adaptive critic (seed §6.3.1, Fig. 6.1; §4.8.12): a learned forward model and a confidence
measure that replace the analytic forward model (the link lengths) in the heuristic and training
critics and in the AGC when ``adaptive_critic`` is on (docs/adaptive_critic.md).

* Forward model CMAC: "every time the robot is activated, the input to the robot is also applied
  to the forward model CMAC, and the robot's response to the input is used as the forward model's
  training exemplar". Its input is the posture theta; its output is the hand Jacobian at theta
  (2 x n, lu/rad, row-major in the weights), so the predicted hand step of a move dth is
  J(theta) dth. The seed names the input (the robot's input) and the output (its response) but not
  the CMAC's wiring; a CMAC over (theta, dth) would have to quantize the move, and the AGC scales
  moves by large factors, so most scaled moves would fall in untrained cells. The local linearity
  the AGC already assumes (Appendix C) puts the move into the output layer instead: one CMAC over
  the posture, linear in the move. After each executed step (posture before theta0, joint change
  dth, measured hand change s) its output at theta0 is trained toward J + e dth^T / |dth|^2,
  e = s - J dth (the smallest change of J that predicts this step exactly; a Broyden update), at
  the rate ``critic_eta``.
* Confidence CMAC ("a distributed confidence measure for the adaptive forward model"): the same
  input, structure and hash tables, one output sigma in [0, 1], trained at the rate
  ``confidence_eta`` toward max(0, 1 - |e| / |s|), how well the forward model predicted the step
  before it learned from it (the seed leaves the measure open: this is the prediction error
  relative to the step taken, bounded to [0, 1]).
* The cone: phi_90adj = 180 - sigma * 180 + sigma * phi_90 (deg): a naive critic (sigma = 0) lets
  any move pass, a perfect one (sigma = 1) holds the configured cone.
* No data: where the forward model has never been trained (its Jacobian there is zero) the AGC has
  nothing to scale with; the move is executed as suggested (the critic there is naive, sigma = 0,
  and lets it pass): the seed's "be very gullible at first".
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from artforms_ros.core.cmac import CMAC, CMACArrays, CMACConfig, _cmac_addresses, _cmac_learn_addr, _cmac_lookup


class AdaptiveCritic(NamedTuple):
    """The forward model and confidence CMACs as the kernels take them (``n`` joints; ``C`` their
    generalization). With ``adaptive_critic`` off the planner passes None instead."""

    fm: CMACArrays          # the forward model: weights float64[M, 2n], the hand Jacobian (lu / rad)
    conf: CMACArrays        # the confidence: weights float64[M, 1]
    addr: np.ndarray        # int64[C]: scratch (both CMACs share their hash tables: the same addresses)
    act: np.ndarray         # float64[C]: scratch
    out: np.ndarray         # float64[2n]: scratch (the forward model's output)
    work: np.ndarray        # float64[2n]: scratch
    target: np.ndarray      # float64[2n]: scratch (the forward model's exemplar)
    c_out: np.ndarray       # float64[1]: scratch (the confidence's output)
    c_work: np.ndarray      # float64[1]: scratch
    c_target: np.ndarray    # float64[1]: scratch (the confidence's exemplar)
    jac: np.ndarray         # float64[2, n]: the forward model's Jacobian at the posture last read (fm_read)
    sigma: np.ndarray       # float64[1]: the confidence at that posture, in [0, 1] (fm_read)


def forward_model_config(cfg) -> CMACConfig:
    """The forward model's structure: input the posture (the LTM's joint quantization, field,
    hashing and memory size), output the 2 x n hand Jacobian, ``critic_general`` layers; hash seed
    cmac_seed + 3."""
    n = cfg.n
    qj = math.radians(cfg["quantization_joint_deg"])
    return CMACConfig(input_dims=n, output_dims=2 * n, quantization=(qj,) * n, generalization=cfg["critic_general"],
                      memory_size=cfg["memsize"], field=cfg["tapered"], hashing=cfg["hashing"], seed=cfg["cmac_seed"] + 3)


def confidence_config(cfg) -> CMACConfig:
    """The confidence's structure: the forward model's (the same cells for the same posture) with
    one output."""
    f = forward_model_config(cfg)
    return CMACConfig(input_dims=f.input_dims, output_dims=1, quantization=f.quantization,
                      generalization=f.generalization, memory_size=f.memory_size, field=f.field, hashing=f.hashing,
                      seed=f.seed)


def critic_record(cfg, forward: CMAC | None, confidence: CMAC | None) -> AdaptiveCritic | None:
    """The kernels' record, or None with the critic off (``forward`` or ``confidence`` None): the
    planning kernels prune their ``ac is None`` branches at compile time, so an off critic costs
    no per-call typing of a record (docs/architecture.md)."""
    n = cfg.n
    if forward is None or confidence is None:
        return None
    C = forward.config.generalization
    return AdaptiveCritic(fm=forward.arrays, conf=confidence.arrays, addr=np.zeros(C, dtype=np.int64), act=np.zeros(C),
                          out=np.zeros(2 * n), work=np.zeros(2 * n), target=np.zeros(2 * n), c_out=np.zeros(1),
                          c_work=np.zeros(1), c_target=np.zeros(1), jac=np.zeros((2, n)), sigma=np.zeros(1))


def widened_phi90_deg(phi_90_deg: float, sigma: float) -> float:
    """The seed's phi_90adj = 180 - sigma * 180 + sigma * phi_90 (deg), sigma clipped to [0, 1]."""
    s = min(max(float(sigma), 0.0), 1.0)
    return 180.0 - s * 180.0 + s * float(phi_90_deg)


@njit(cache=True)
def _widened_cos90(cos_phi90, sigma):
    """cos(phi_90adj) of the cone whose outer angle has the cosine ``cos_phi90``, widened by the
    confidence ``sigma`` (phi_90adj = 180 - sigma * 180 + sigma * phi_90, :func:`widened_phi90_deg`).

    cos_phi90       float          cos of the configured outer angle phi_90
    sigma           float          the confidence, in [0, 1]
    """
    s = min(max(sigma, 0.0), 1.0)
    phi = np.arccos(min(max(cos_phi90, -1.0), 1.0))
    return np.cos(np.pi - s * np.pi + s * phi)


@njit(cache=True)
def _fm_read(ac, theta):
    """Read the forward model's Jacobian at ``theta`` into ``ac.jac`` and the confidence there into
    ``ac.sigma[0]`` (clipped to [0, 1]); both CMACs' cells are marked used. Returns sigma.

    ac              AdaptiveCritic  the forward model and confidence
    theta           float64[n]     posture (rad)
    """
    n = theta.shape[0]
    fm, conf = ac.fm, ac.conf
    _cmac_lookup(fm.weights, fm.bitmap, fm.tables, theta, ac.addr, ac.act, ac.out)
    for i in range(n):
        ac.jac[0, i] = ac.out[i]
        ac.jac[1, i] = ac.out[n + i]
    _cmac_lookup(conf.weights, conf.bitmap, conf.tables, theta, ac.addr, ac.act, ac.c_out)
    s = min(max(ac.c_out[0], 0.0), 1.0)
    ac.sigma[0] = s
    return s


@njit(cache=True)
def _fm_learn(ac, theta0, dth, sx, sy, eta, eta_conf):
    """Learn one executed step: the confidence at ``theta0`` toward max(0, 1 - |e| / |s|) (at
    ``eta_conf``; not when the hand did not move), then the forward model toward the Jacobian that
    predicts the step exactly, J + e dth^T / |dth|^2 (at ``eta``), e = s - J dth the prediction
    error before learning. Returns |e| / |s| (inf when the hand did not move); nothing is learned
    when no joint moved.

    ac              AdaptiveCritic  the forward model and confidence, trained
    theta0          float64[n]     the posture before the step (rad)
    dth             float64[n]     the joint change the arm made (rad)
    sx, sy          float          the hand change measured (lu)
    eta             float          critic_eta, the forward model's rate
    eta_conf        float          confidence_eta, the confidence's rate
    """
    n = theta0.shape[0]
    fm, conf = ac.fm, ac.conf
    dd = 0.0
    for i in range(n):
        dd += dth[i] * dth[i]
    if dd <= 0.0:
        return np.inf
    ss = _cmac_addresses(theta0, fm.tables, ac.addr, ac.act)
    for k in range(ac.addr.shape[0]):
        fm.bitmap[ac.addr[k]] = 1
        conf.bitmap[ac.addr[k]] = 1
    # the prediction J dth before learning
    px = 0.0
    py = 0.0
    for k in range(ac.addr.shape[0]):
        a = ac.act[k]
        row = ac.addr[k]
        for i in range(n):
            px += a * fm.weights[row, i] * dth[i]
            py += a * fm.weights[row, n + i] * dth[i]
    ex = sx - px
    ey = sy - py
    L = np.sqrt(sx * sx + sy * sy)
    rel = np.sqrt(ex * ex + ey * ey) / L if L > 0.0 else np.inf
    if L > 0.0:
        ac.c_target[0] = max(0.0, 1.0 - rel)
        _cmac_learn_addr(conf.weights, conf.counts, ac.addr, ac.act, ss, ac.c_target, eta_conf, ac.c_work)
    # the exemplar: J (the current output) plus the rank-one correction
    for j in range(2 * n):
        ac.out[j] = 0.0
    for k in range(ac.addr.shape[0]):
        a = ac.act[k]
        row = ac.addr[k]
        for j in range(2 * n):
            ac.out[j] += a * fm.weights[row, j]
    for i in range(n):
        ac.target[i] = ac.out[i] + ex * dth[i] / dd
        ac.target[n + i] = ac.out[n + i] + ey * dth[i] / dd
    _cmac_learn_addr(fm.weights, fm.counts, ac.addr, ac.act, ss, ac.target, eta, ac.work)
    return rel


def fm_predict(ac: AdaptiveCritic, theta: np.ndarray, dth: np.ndarray) -> np.ndarray:
    """The forward model's predicted hand step (lu) of the move ``dth`` at ``theta`` (tests, studies)."""
    _fm_read(ac, np.asarray(theta, dtype=np.float64))
    return ac.jac @ np.asarray(dth, dtype=np.float64)
