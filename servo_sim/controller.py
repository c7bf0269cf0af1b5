"""SERVO controller: quintic command interpolation, fixed-gain PD, CMAC inverse-dynamics feedforward.

A crude fixed-gain linear controller works in parallel with a CMAC that learns the arm's inverse
dynamics (§2.5.2, Fig. 2.5, Miller/Glanz/Kraft); the CMAC is always *queried* at the desired state:

    query:  tau_ff = CMAC(q_des, qd_des, qdd_des)
    apply:  tau = sat(tau_ff + Kp (q_des - q) + Kd (qd_des - qd)).

Two ways of training it (``ControllerConfig.training``):

* ``'desired'`` (default; feedback-error learning, Kawato): at the desired state, delta rule
  toward the torque that was applied, ``CMAC(x_des) <- tau``. Because the response there is
  tau_ff, the error (tau - tau_ff) is the feedback torque: ``w += eta tau_fb a / sum a^2``. The
  training addresses are the lookup addresses, so what is learnt is exactly what is used; at the
  fixed point tau_fb = 0, the arm follows the desired state and the CMAC returns the applied
  torque there, i.e. the inverse dynamics at the desired states. On a repeated motion this is an
  iterative learning controller whose learning filter is the CMAC's generalization; with the
  coupled PD (all modes zeta = 1) Re T(jw) > 0 at every frequency, so small eta converges
  monotonically (measured over 30 repetitions, servo_sim/README.md).
* ``'observed'`` (the Miller/Glanz/Kraft scheme as in the seed): at the observed state and its
  change over the tick, ``CMAC(q_k, qd_k, (qd_{k+1} - qd_k)/dt) <- tau_k``. It needs the observed
  states to come near the desired ones for what is learnt to be used, so it converges more slowly
  and fills about four times more memory (measured; both variants meet the benchmark target).

CMAC layout: one CMAC (``artforms_ros.core.cmac.CMAC``) with 3n inputs ``(q_0..q_{n-1}, qd_0.., qdd_0..)``
and n outputs (the joint torques), so the coupling torques of a joint's neighbours are learnt as
well. Quantization is per input *kind* (rad, rad/s, rad/s^2 per codon), the same for every joint.
By default it follows the step time T of the interpolation (a planner step of a few degrees over
T has its peak velocity ~ 1/T and peak acceleration ~ 1/T^2); with C = 64 one receptive field
(generalization C x quantization) spans

    2 rad,   0.48/T rad/s,   0.32/T^2 rad/s^2        (T = 0.4 s: 2 rad, 1.2 rad/s, 2 rad/s^2)

Position is coarse because M(q) varies slowly (cosines of the relative angles) and a coarse
position field is what carries the learning over to other postures; acceleration is the finest
because the torque depends on it most steeply (tau ~ M qdd) and a field must still tell
accelerating from braking within one step (about 1/3 of the peak acceleration of a 6-degree
step). C = 64 layers keep the resolution inside a field (width / 64). Measured alternatives
(servo_sim/README.md): narrower position/velocity fields (0.2 rad, 0.3 rad/s) learn the
benchmark motion as well but carry less over to other motions; wider acceleration fields
(4-8 rad/s^2) leave a larger residual; the old C = 32, 0.2 rad / 0.3 rad/s fields with
'observed' training reach only 52 % of the PD error on the 6-joint PRIM trajectory.

Gains: ``gain_mode='coupled'`` (default) uses constant gain matrices Kp = w^2 M(q0),
Kd = 2 zeta w M(q0) from the inertia at the start posture - still a fixed-gain linear controller,
blind to posture and to the dynamics of the motion, but every mode of the chain gets the same
bandwidth and damping. ``'decoupled'`` gives each joint its own gains from its effective inertia
1/(M^-1)_jj; on long chains this leaves slow, lightly damped coupled modes (zeta_mode =
zeta sqrt(mu), mu the eigenvalues of M^-1 diag(1/(M^-1)_jj)), and the learning loop then
destabilises them (measured with 'observed' training: 6 joints diverge). Gains scaled by M_jj are
not offered: they put eigenvalues of M^-1 Kd near 1e4 /s on a 6-link chain, beyond what a 1 kHz
loop can sample.

Interpolation: each command starts a quintic from the current desired (position, velocity,
acceleration) to the new command at rest, over ``step_time``: position, velocity and
acceleration are continuous at every join, also when a command arrives before the previous
segment ended (commands at the segment end give minimum-jerk stop-and-go steps).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numba import njit

from artforms_ros.core.cmac import CMACConfig, _cmac_lookup
from artforms_ros.core.errors import ConfigError

FIELD_WIDTH_Q = 2.0         # rad, per receptive field
FIELD_WIDTH_QD = 0.48       # rad/s x step_time
FIELD_WIDTH_QDD = 0.32      # rad/s^2 x step_time^2
GAIN_MODES = ("decoupled", "coupled")
TRAINING_MODES = ("observed", "desired")


@dataclass
class ControllerConfig:
    """Parameters of the PD + CMAC feedforward servo.

    kp, kd: per-joint gains (scalar broadcast) in torque/rad and torque/(rad/s). When None they are
    chosen once at start-up from ``bandwidth_hz`` and ``damping`` (w = 2 pi bandwidth_hz) and the
    inertia at the start posture: gain_mode 'coupled' Kp = w^2 M(q0), Kd = 2 zeta w M(q0) (gain
    matrices); 'decoupled' kp_j = I_j w^2, kd_j = 2 zeta w I_j with I_j = 1/(M^-1)_jj. Fixed after.
    feedforward: add the CMAC torque; learning: train the CMAC.
    eta: delta-rule rate per training sample (eq. 4.8 scaling: eta = 1 learns a sample in one shot);
    training: 'desired' (feedback-error learning at the desired state: CMAC(x_des) <- applied
    torque, i.e. w += eta tau_fb) or 'observed' (Miller/Glanz/Kraft: CMAC(observed q, qd, qdd)
    <- applied torque); see the module docstring.
    train_every: train every k-th control tick.
    cmac_quantization: (q, qd, qdd) units per codon for every joint, or 3n values; None derives
    them from step_time (module docstring).
    step_time: interpolation time (s) from the current desired state to a new command.
    """

    kp: Sequence[float] | float | None = None
    kd: Sequence[float] | float | None = None
    bandwidth_hz: float = 4.0
    damping: float = 1.0
    gain_mode: str = "coupled"
    feedforward: bool = True
    learning: bool = True
    eta: float = 0.2
    training: str = "desired"
    train_every: int = 1
    cmac_generalization: int = 64
    cmac_memory_size: int = 1 << 18
    cmac_quantization: Sequence[float] | None = None
    cmac_field: str = "rectangular"
    cmac_hashing: str = "mixed"
    cmac_seed: int = 0
    step_time: float = 0.4

    def __post_init__(self) -> None:
        for name in ("bandwidth_hz", "damping", "eta", "step_time"):
            v = getattr(self, name)
            if not isinstance(v, (int, float, np.floating, np.integer)) or isinstance(v, bool) or not np.isfinite(v) or v <= 0:
                raise ConfigError(f"{name} must be a finite number > 0, got {v!r}")
            setattr(self, name, float(v))
        if self.eta > 1.0:
            raise ConfigError(f"eta must be in (0, 1], got {self.eta}")
        for name in ("feedforward", "learning"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ConfigError(f"{name} must be true or false, got {getattr(self, name)!r}")
        if not isinstance(self.train_every, (int, np.integer)) or isinstance(self.train_every, bool) or self.train_every < 1:
            raise ConfigError(f"train_every must be an integer >= 1, got {self.train_every!r}")
        if self.training not in TRAINING_MODES:
            raise ConfigError(f"training must be one of {TRAINING_MODES}, got {self.training!r}")
        if self.gain_mode not in GAIN_MODES:
            raise ConfigError(f"gain_mode must be one of {GAIN_MODES}, got {self.gain_mode!r}")
        if (self.kp is None) != (self.kd is None):
            raise ConfigError("kp and kd must be given together (or both left out to use bandwidth_hz)")
        if self.cmac_quantization is not None:
            try:
                q = np.asarray(self.cmac_quantization, dtype=np.float64).reshape(-1)
            except (TypeError, ValueError):
                q = np.zeros(0)
            if q.shape[0] < 3 or q.shape[0] % 3 or not np.all(np.isfinite(q)) or np.any(q <= 0):
                raise ConfigError(f"cmac_quantization must be 3 positive numbers (q, qd, qdd units per codon) "
                                  f"or 3 per joint, got {self.cmac_quantization!r}")
            self.cmac_quantization = tuple(float(v) for v in q)
        # the CMAC's own checks, with this field's name
        try:
            CMACConfig(3, 1, (1.0, 1.0, 1.0), self.cmac_generalization, self.cmac_memory_size,
                       self.cmac_field, self.cmac_hashing, self.cmac_seed)
        except ConfigError as e:
            raise ConfigError(f"cmac_*: {e}") from None

    def quantization(self) -> tuple[float, ...]:
        """cmac_quantization, or the (q, qd, qdd) units per codon derived from step_time."""
        if self.cmac_quantization is not None:
            return tuple(self.cmac_quantization)
        C, T = self.cmac_generalization, self.step_time
        return (FIELD_WIDTH_Q / C, FIELD_WIDTH_QD / T / C, FIELD_WIDTH_QDD / T ** 2 / C)

    def cmac_config(self, num_joints: int) -> CMACConfig:
        """The CMACConfig of the feedforward memory for an n-joint arm (see module docstring)."""
        q = self.quantization()
        if len(q) == 3:
            quant = tuple([q[0]] * num_joints + [q[1]] * num_joints + [q[2]] * num_joints)
        elif len(q) == 3 * num_joints:
            quant = tuple(q)
        else:
            raise ConfigError(f"cmac_quantization has {len(q)} entries; a {num_joints}-joint arm needs 3 "
                              f"or {3 * num_joints}")
        return CMACConfig(input_dims=3 * num_joints, output_dims=num_joints, quantization=quant,
                          generalization=self.cmac_generalization, memory_size=self.cmac_memory_size,
                          field=self.cmac_field, hashing=self.cmac_hashing, seed=self.cmac_seed)

    def gains(self, mass_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fixed PD gain matrices (n, n) for an arm whose mass matrix at the start posture is
        ``mass_matrix``: diagonal for explicit kp/kd and for gain_mode 'decoupled'."""
        n = mass_matrix.shape[0]
        if self.kp is not None:
            return np.diag(_gain(self.kp, n, "kp")), np.diag(_gain(self.kd, n, "kd"))
        w = 2.0 * np.pi * self.bandwidth_hz
        if self.gain_mode == "coupled":
            M = 0.5 * (mass_matrix + mass_matrix.T)
            return M * w * w, 2.0 * self.damping * w * M
        inert = effective_inertia(mass_matrix)
        return np.diag(inert * w * w), np.diag(2.0 * self.damping * w * inert)


def effective_inertia(mass_matrix: np.ndarray) -> np.ndarray:
    """1 / (M^-1)_jj: the inertia joint j feels when the other joints are free. Gains scaled with
    it keep every eigenvalue of M^-1 Kd below n * 2 zeta w (D^1/2 M^-1 D^1/2 has a unit diagonal),
    whereas gains scaled with M_jj put them near 1e4 /s for a 6-link chain, beyond what a 1 kHz
    loop can sample stably."""
    return 1.0 / np.diag(np.linalg.inv(mass_matrix))


def _gain(v, n: int, name: str) -> np.ndarray:
    arr = np.asarray(v, dtype=np.float64).reshape(-1)
    if arr.shape[0] == 1:
        arr = np.full(n, arr[0])
    if arr.shape[0] != n or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ConfigError(f"{name} must be one number or {n} numbers >= 0, got {v!r}")
    return arr


# ---------------------------------------------------------------------------------------------
# quintic interpolation
# ---------------------------------------------------------------------------------------------


def quintic_coefficients(p0, v0, a0, p1, T: float, v1=0.0, a1=0.0) -> np.ndarray:
    """Coefficients c (6, n) of p(s) = sum_k c_k s^k, s in [0, T], meeting (p0, v0, a0) at 0 and
    (p1, v1, a1) at T (per joint)."""
    p0, v0, a0, p1 = (np.asarray(x, dtype=np.float64) for x in (p0, v0, a0, p1))
    v1 = np.broadcast_to(np.asarray(v1, dtype=np.float64), p0.shape)
    a1 = np.broadcast_to(np.asarray(a1, dtype=np.float64), p0.shape)
    d = p1 - p0
    c = np.zeros((6,) + p0.shape)
    c[0] = p0
    c[1] = v0
    c[2] = 0.5 * a0
    c[3] = (20.0 * d - (8.0 * v1 + 12.0 * v0) * T - (3.0 * a0 - a1) * T ** 2) / (2.0 * T ** 3)
    c[4] = (-30.0 * d + (14.0 * v1 + 16.0 * v0) * T + (3.0 * a0 - 2.0 * a1) * T ** 2) / (2.0 * T ** 4)
    c[5] = (12.0 * d - 6.0 * (v1 + v0) * T - (a0 - a1) * T ** 2) / (2.0 * T ** 5)
    return c


@njit(cache=True)
def _quintic_eval(coef, s, T, p, v, a):
    """Evaluate the segment at time s (clamped to [0, T]) into p, v, a.

    coef            float64[6, n]  the segment's quintic coefficients
    s               float          time into the segment (s)
    T               float          the segment's duration (s)
    p, v, a         float64[n]     out: position, velocity, acceleration
    """
    if s > T:
        s = T
    if s < 0.0:
        s = 0.0
    s2 = s * s
    s3 = s2 * s
    s4 = s3 * s
    for i in range(coef.shape[1]):
        p[i] = coef[0, i] + coef[1, i] * s + coef[2, i] * s2 + coef[3, i] * s3 + coef[4, i] * s4 + coef[5, i] * s4 * s
        v[i] = coef[1, i] + 2.0 * coef[2, i] * s + 3.0 * coef[3, i] * s2 + 4.0 * coef[4, i] * s3 + 5.0 * coef[5, i] * s4
        a[i] = 2.0 * coef[2, i] + 6.0 * coef[3, i] * s + 12.0 * coef[4, i] * s2 + 20.0 * coef[5, i] * s3


def quintic_sample(coef: np.ndarray, T: float, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Python-side evaluation (for tests/plots)."""
    n = coef.shape[1]
    p, v, a = np.zeros(n), np.zeros(n), np.zeros(n)
    _quintic_eval(np.ascontiguousarray(coef), float(s), float(T), p, v, a)
    return p, v, a


# ---------------------------------------------------------------------------------------------
# control law
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def _control_torque(qdes, vdes, ades, q, qd, kp, kd, tau_max, ff_on, weights, bitmap, tables,
                   xin, addr, act, ff, fb, tau):
    """tau = sat(ff + fb); ff = CMAC(qdes, vdes, ades) when ff_on else 0; fb = PD.

    Saturation scales the whole torque vector (by the largest |tau_i| / tau_max_i) instead of
    clipping each joint: the coupled PD (Kp = w^2 M) then still accelerates the chain toward the
    desired state, only more slowly. Clipping joint by joint turns the torque vector, and through
    the strongly coupled M^-1 of a long light chain the resulting acceleration can point away from
    it: measured on the 9-joint configuration, a 46-deg command saturated the torques and the arm
    flailed between its stops (150-190 deg errors, 2 of 12 segments reached; scaled: 12/12).

    qdes, vdes, ades  float64[n]   the desired position, velocity and acceleration
    q, qd           float64[n]     joint angles (rad) and rates (rad/s)
    kp, kd          float64[n, n]  the PD gain matrices
    tau_max         float64[n]     torque limits
    ff_on           bool           the feedforward is applied
    weights, bitmap, tables   the feedforward CMAC (as cmac_lookup)
    xin             float64[3n]    scratch: the CMAC's input
    addr, act       scratch: the CMAC's addresses and activations
    ff, fb          float64[n]     out: the feedforward and the feedback torques
    tau             float64[n]     out: the torque applied
    """
    n = q.shape[0]
    if ff_on:
        for i in range(n):
            xin[i] = qdes[i]
            xin[n + i] = vdes[i]
            xin[2 * n + i] = ades[i]
        _cmac_lookup(weights, bitmap, tables, xin, addr, act, ff)
    else:
        for i in range(n):
            ff[i] = 0.0
    ratio = 1.0
    for i in range(n):
        f = 0.0
        for j in range(n):
            f += kp[i, j] * (qdes[j] - q[j]) + kd[i, j] * (vdes[j] - qd[j])
        fb[i] = f
        t = ff[i] + fb[i]
        tau[i] = t
        r = abs(t) / tau_max[i]
        if r > ratio:
            ratio = r
    if ratio > 1.0:
        for i in range(n):
            tau[i] = tau[i] / ratio


__all__ = ["ControllerConfig", "quintic_coefficients", "_quintic_eval",
           "quintic_sample", "_control_torque", "effective_inertia"]
