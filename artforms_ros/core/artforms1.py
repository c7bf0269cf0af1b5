"""ARTFORMS-1's two extra layers (seed §3.3-3.4, Fig. 3.2; Appendix F: ``dontinhibit``,
``dontrepel``): the inhibitor, a distributed plasticity CMAC, and the repeller, a short-term
memory (STM) trained by the reinforcement signal SLAP. Both are CMACs over the LTM's input
(direction, posture) with the LTM's quantization, field and hashing ("structurally equivalent
CMACs", §3.3.1.2), each with its own generalization.

* Inhibitor (``dontinhibit: false``, §3.3.1.1): a scalar CMAC trained at every trained step's
  input toward 1.0 at the small rate ``inhibitor_eta``, and toward 0.0 at rate 1.0 when SLAP is
  active (Fig. 3.2's MUX). Its output r in [0, 1] sets the LTM's learning rate of that training
  step, eta = 1 - r: the more a context was visited, the less the LTM changes there
  (habituation); a collision makes it plastic again.
* Repeller (``dontrepel: false``, §3.4): a CMAC with the LTM's output size. On SLAP the step's
  move, negated, is trained into it at its input at rate 1.0; at every other trained step it is
  trained toward the zero vector at the small rate ``repeller_decay`` (the STM's decay). Its
  output is summed into the LTM's recall (the move sent to the arm) and into the LTM's training
  exemplar (§2.5.4, §3.4, §3.4.5: "the LTM and STM are summed to form exemplars").
* SLAP: the step just executed put a link inside a presented obstacle (clearance < 0; the
  planner's ``_learn_step``).

The kernels take an :class:`Artforms1Layers` record; with one layer off it holds a one-vector
placeholder for it and the kernels are not called for it (the flags are ``ip[I_INHIBIT]``,
``ip[I_REPEL]`` in the planner's parameter vector); with both off the planner passes None, and
the kernels' ``a1 is None`` branches are pruned when they are compiled.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from artforms_ros.core.cmac import CMAC, CMACArrays, CMACConfig, _cmac_learn, _cmac_lookup, _cmac_lookup_addr

#: the learning rate of both layers on SLAP (the seed: "exemplar data of 0.0 with a learning rate of
#: 1.0" for the inhibitor, "a large learning rate, of eta = 1.0" for the repeller, §3.3, §3.4)
SLAP_ETA = 1.0


class Artforms1Layers(NamedTuple):
    """ARTFORMS-1's inhibitor and repeller as the kernels take them (``n`` joints; ``Ci``, ``Cr``
    their generalizations; placeholders of one vector and one layer for a layer that is off)."""

    inh: CMACArrays        # the inhibitor: weights float64[Mi, 1]
    rep: CMACArrays        # the repeller: weights float64[Mr, n] (rad)
    inh_addr: np.ndarray   # int64[Ci]: scratch
    inh_act: np.ndarray    # float64[Ci]: scratch
    inh_out: np.ndarray    # float64[1]: the inhibitor's output after its last training (inhibit)
    inh_work: np.ndarray   # float64[1]: scratch
    inh_target: np.ndarray  # float64[1]: scratch (the exemplar, 1.0 or 0.0)
    rep_addr: np.ndarray   # int64[Cr]: scratch
    rep_act: np.ndarray    # float64[Cr]: scratch
    rep_out: np.ndarray    # float64[n]: the repeller's output after its last training (repel, rad)
    rep_work: np.ndarray   # float64[n]: scratch
    rep_target: np.ndarray  # float64[n]: scratch (the exemplar: the negated move or zero)


def _ltm_structure(cfg) -> tuple[int, tuple[float, ...]]:
    n = cfg.n
    qj = math.radians(cfg["quantization_joint_deg"])
    return n, (cfg["quantization_hand"],) * 2 + (qj,) * n


def inhibitor_config(cfg) -> CMACConfig:
    """The inhibitor's structure: the LTM's input, quantization, field, hashing, memory size and hash
    seed (§3.3.1.2's same wiring), one output, ``inhibitor_general`` layers."""
    n, q = _ltm_structure(cfg)
    return CMACConfig(input_dims=n + 2, output_dims=1, quantization=q, generalization=cfg["inhibitor_general"],
                      memory_size=cfg["memsize"], field=cfg["tapered"], hashing=cfg["hashing"], seed=cfg["cmac_seed"])


def repeller_config(cfg) -> CMACConfig:
    """The repeller's structure: as the inhibitor's with the LTM's output size (n joint changes)
    and ``repeller_general`` layers."""
    n, q = _ltm_structure(cfg)
    return CMACConfig(input_dims=n + 2, output_dims=n, quantization=q, generalization=cfg["repeller_general"],
                      memory_size=cfg["memsize"], field=cfg["tapered"], hashing=cfg["hashing"], seed=cfg["cmac_seed"])


def _placeholder(like: CMACConfig) -> CMAC:
    """A CMAC of one vector and one layer with ``like``'s inputs and outputs: the kernels' record
    for a layer that is off (never trained, never read)."""
    return CMAC(CMACConfig(input_dims=like.input_dims, output_dims=like.output_dims, quantization=like.quantization,
                           generalization=1, memory_size=1))


def layers_record(cfg, inhibitor: CMAC | None, repeller: CMAC | None) -> Artforms1Layers | None:
    """The kernels' record of the two layers (a placeholder for a layer that is None), or None when
    both are: the planning kernels prune their ``a1 is None`` branches at compile time, so the
    layers off cost no per-call typing of a record (docs/architecture.md)."""
    if inhibitor is None and repeller is None:
        return None
    inh = inhibitor if inhibitor is not None else _placeholder(inhibitor_config(cfg))
    rep = repeller if repeller is not None else _placeholder(repeller_config(cfg))
    Ci, Cr, n = inh.config.generalization, rep.config.generalization, rep.config.output_dims
    return Artforms1Layers(inh=inh.arrays, rep=rep.arrays, inh_addr=np.zeros(Ci, dtype=np.int64), inh_act=np.zeros(Ci),
                           inh_out=np.zeros(1), inh_work=np.zeros(1), inh_target=np.zeros(1),
                           rep_addr=np.zeros(Cr, dtype=np.int64), rep_act=np.zeros(Cr), rep_out=np.zeros(n),
                           rep_work=np.zeros(n), rep_target=np.zeros(n))


@njit(cache=True)
def _inhibit(layers, x, slap, eta_inh):
    """Train the inhibitor at ``x``: toward 1.0 at ``eta_inh``, or toward 0.0 at SLAP_ETA when
    ``slap``; return the LTM's learning rate for this training step, 1 - r with r the
    inhibitor's output at ``x`` after it (clipped to [0, 1]; left in ``layers.inh_out``).

    layers          Artforms1Layers  its inhibitor is trained
    x               float64[n+2]   the training context (direction, posture)
    slap            bool           the step collided with an obstacle (SLAP)
    eta_inh         float          inhibitor_eta, the inhibitor's rate outside SLAP
    """
    inh = layers.inh
    layers.inh_target[0] = 0.0 if slap else 1.0
    _cmac_learn(inh.weights, inh.bitmap, inh.counts, inh.tables, x, layers.inh_target, SLAP_ETA if slap else eta_inh,
               layers.inh_addr, layers.inh_act, layers.inh_work)
    _cmac_lookup_addr(inh.weights, layers.inh_addr, layers.inh_act, layers.inh_out)
    r = min(max(layers.inh_out[0], 0.0), 1.0)
    return 1.0 - r


@njit(cache=True)
def _repel(layers, x, dth, slap, decay):
    """Train the repeller at ``x``: toward -``dth`` at SLAP_ETA when ``slap``, else toward the zero
    vector at ``decay``; its output at ``x`` after it goes to ``layers.rep_out``.

    layers          Artforms1Layers  its repeller is trained
    x               float64[n+2]   the training context (direction, posture)
    dth             float64[n]     the step's move (rad)
    slap            bool           the step collided with an obstacle (SLAP)
    decay           float          repeller_decay, the STM's rate outside SLAP
    """
    rep = layers.rep
    t = layers.rep_target
    for i in range(t.shape[0]):
        t[i] = -dth[i] if slap else 0.0
    _cmac_learn(rep.weights, rep.bitmap, rep.counts, rep.tables, x, t, SLAP_ETA if slap else decay,
               layers.rep_addr, layers.rep_act, layers.rep_work)
    _cmac_lookup_addr(rep.weights, layers.rep_addr, layers.rep_act, layers.rep_out)


@njit(cache=True)
def _repel_recall(layers, x, out):
    """The repeller's output at ``x`` into ``out``.

    layers          Artforms1Layers  its repeller is read (its bitmap marked)
    x               float64[n+2]   the context (direction, posture)
    out             float64[n]     out: the repeller's output (rad)
    """
    rep = layers.rep
    _cmac_lookup(rep.weights, rep.bitmap, rep.tables, x, layers.rep_addr, layers.rep_act, out)
