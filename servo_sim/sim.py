"""``ServoSimulator``: the ROS-free SERVO level (dynamics + PD/CMAC servo) for the servo node.

Typical use by a node::

    sim = ServoSimulator(ServoConfig(dynamics=ArmDynamicsConfig(links=[...], ...),
                                     controller=ControllerConfig(step_time=0.2),
                                     initial_joints=q0, obstacles=[(x, y, r)]))
    sim.command(q_cmd)          # on joint_command
    sim.advance(0.01)           # on a timer: runs 10 ticks at 1 kHz of simulated time
    st = sim.state()            # -> joint_states (position, velocity, effort), hand_position, contact
    sim.hold()                  # watchdog: stale commands -> hold posture
    sim.save_feedforward(path)  # atomically, like the planner's memory

The whole 1 kHz loop of one ``advance`` call (interpolation, PD + CMAC lookup, CMAC training, RK4,
joint stops) is a single compiled numba kernel. ``ControllerConfig.training`` selects how the
CMAC is trained (see servo_sim/controller.py): 'desired' (default, feedback-error learning at the
desired state) or 'observed' (Miller/Glanz/Kraft, at the observed state).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple, Sequence

import numpy as np
from numba import njit

from artforms_ros.core.arm import check_joints, _fk, _joint_positions
from artforms_ros.core.cmac import CMAC, CMACArrays, _cmac_addresses, _cmac_learn, _cmac_learn_addr
from artforms_ros.core.errors import ConfigError

from .controller import TRAINING_MODES, ControllerConfig, _control_torque, quintic_coefficients, _quintic_eval
from .dynamics import (ArmDynamicsConfig, Contact, _apply_joint_stops, dyn_params, _energy_kernel,
                       link_contacts, _mass_bias, _rk4_step)

# rows of the state matrix S (rows, n)
Q, QD, TAU, QP, QDP, TAUP, QDES, VDES, ADES, FF, FB, TARGET = range(12)
S_ROWS = 12
# entries of the scalar vector sc
T_SEG, T_LEN, TIME, HAVE_PREV, TICK, STOPPED, SSE, SSE_N, STOP_HITS = range(9)
SC_LEN = 9


@dataclass
class ServoConfig:
    """Everything the SERVO level needs. ``initial_joints`` defaults to the middle of the joint
    range (or 0 where unbounded). ``obstacles`` are circles (cx, cy, radius) for contact detection;
    ``link_radius`` thickens the links for it. ``dt`` is the control/integration period (s)."""

    dynamics: ArmDynamicsConfig
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    dt: float = 1e-3
    initial_joints: Sequence[float] | None = None
    obstacles: Sequence[Sequence[float]] = ()
    link_radius: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.dynamics, ArmDynamicsConfig):
            raise ConfigError("dynamics must be an ArmDynamicsConfig")
        if not isinstance(self.controller, ControllerConfig):
            raise ConfigError("controller must be a ControllerConfig")
        if not (isinstance(self.dt, (int, float)) and np.isfinite(self.dt) and 0 < self.dt <= 0.01):
            raise ConfigError(f"dt must be in (0, 0.01] s, got {self.dt!r}")
        self.dt = float(self.dt)
        if self.controller.step_time < self.dt:
            raise ConfigError(f"controller.step_time ({self.controller.step_time}) must be >= dt ({self.dt})")
        n = self.dynamics.num_joints
        lo, hi = self.dynamics.min_joints, self.dynamics.max_joints
        if self.initial_joints is None:
            mid = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
            mid = np.where(np.isfinite(lo) & ~np.isfinite(hi), lo, mid)
            mid = np.where(~np.isfinite(lo) & np.isfinite(hi), hi, mid)
            self.initial_joints = mid
        q0 = np.asarray(self.initial_joints, dtype=np.float64).reshape(-1)
        if q0.shape[0] != n or not np.all(np.isfinite(q0)):
            raise ConfigError(f"initial_joints must be {n} finite angles (rad), got {self.initial_joints!r}")
        if np.any(q0 < lo) or np.any(q0 > hi):
            raise ConfigError(f"initial_joints {q0} lie outside the joint stops [{lo}, {hi}]")
        self.initial_joints = q0.copy()
        obs = np.asarray(self.obstacles if len(self.obstacles) else np.zeros((0, 3)), dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] != 3 or not np.all(np.isfinite(obs)) or np.any(obs[:, 2] < 0):
            raise ConfigError(f"obstacles must be a list of (cx, cy, radius >= 0), got {self.obstacles!r}")
        self.obstacles = obs
        if not (np.isfinite(self.link_radius) and self.link_radius >= 0):
            raise ConfigError(f"link_radius must be >= 0, got {self.link_radius!r}")
        self.link_radius = float(self.link_radius)


@dataclass
class ServoState:
    """Snapshot for joint_states / hand_position / contact (angles rad, efforts = applied torque)."""

    time: float
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    desired_position: np.ndarray
    desired_velocity: np.ndarray
    target: np.ndarray
    feedforward: np.ndarray
    feedback: np.ndarray
    hand: np.ndarray
    contacts: list[Contact]


class ServoGains(NamedTuple):
    """The controller's settings as servo_loop takes them."""

    kp: np.ndarray       # float64[n]: proportional gains (N m / rad)
    kd: np.ndarray       # float64[n]: derivative gains (N m s / rad)
    ff_on: bool          # the CMAC feedforward is added to the PD torque
    learn_on: bool       # the CMAC is trained
    eta: float           # its learning rate
    train_every: int     # train on every k-th tick
    train_mode: int      # 0 'observed', 1 'desired' (controller.TRAINING_MODES)


class ServoScratch(NamedTuple):
    """servo_loop's scratch arrays (allocated once per simulator)."""

    addr: np.ndarray     # int64[C]: CMAC addresses of a lookup
    act: np.ndarray      # float64[C]: their activations
    work: np.ndarray     # float64[n]: CMAC learning scratch
    xin: np.ndarray      # float64[3n]: the desired state (q, qd, qdd), the lookup's input
    xl: np.ndarray       # float64[3n]: the observed state, the 'observed' training input
    M: np.ndarray        # float64[n, n]: mass matrix
    h: np.ndarray        # float64[n]: Coriolis, gravity, friction
    cs: np.ndarray       # float64[4, n]: dynamics scratch
    wk: np.ndarray       # float64[10, n]: RK4 scratch


class TickLog(NamedTuple):
    """Per-tick rows servo_loop writes (arrays of zero rows: nothing logged)."""

    q: np.ndarray        # float64[ticks, n]: posture at the start of each tick (rad)
    qd: np.ndarray       # float64[ticks, n]: joint velocities (rad/s)
    q_des: np.ndarray    # float64[ticks, n]: the desired posture (rad)
    tau: np.ndarray      # float64[ticks, n]: the torque applied during the tick (N m)


@njit(cache=True)
def _servo_loop(ticks, dt, S, sc, coef, dyn, gains, mem, ws, log):
    """Run ``ticks`` control ticks of dt: desired state, PD + FF, CMAC training, RK4, joint stops.
    train_mode 0 ('observed'): delta rule at the observed state of the previous tick toward the
    torque applied during it; 1 ('desired'): delta rule at the desired state (the lookup's
    addresses) toward the torque applied now, i.e. w += eta tau_fb a / sum a^2. 'observed' does
    not train on a tick the arm spent on a joint stop (its observed acceleration is then the stop's
    impulse, not the arm's dynamics); 'desired' trains on every (k-th) tick. Logs row k of the
    log when k < log.q.shape[0]; accumulates the squared tracking error.

    ticks   int                control ticks to run
    dt      float              tick (s)
    S       float64[S_ROWS, n] the servo state rows (Q, QD, QDES, ...: module constants), updated
    sc      float64[SC_LEN]    the servo scalars (T_SEG, T_LEN, TIME, ...), updated
    coef    float64[6, n]      the current segment's quintic coefficients
    dyn     DynParams          the arm's dynamics (dynamics.dyn_params): mass matrix terms, friction,
                               torque limits, joint stops
    gains   ServoGains         the controller: PD gains, feedforward / learning on, eta, training
    mem     CMACArrays         the feedforward CMAC (trained in place)
    ws      ServoScratch       scratch arrays
    log     TickLog            per-tick rows written (zero rows: no log)
    """
    K, inertia, grav, fric, tau_max, lo, hi = dyn.K, dyn.inertia, dyn.grav, dyn.friction, dyn.torque_limits, dyn.lo, dyn.hi
    kp, kd, ff_on, learn_on, eta = gains.kp, gains.kd, gains.ff_on, gains.learn_on, gains.eta
    train_every, train_mode = gains.train_every, gains.train_mode
    weights, bitmap, counts, tables = mem.weights, mem.bitmap, mem.counts, mem.tables
    addr, act, work, xin, xl, M, h, cs, wk = ws.addr, ws.act, ws.work, ws.xin, ws.xl, ws.M, ws.h, ws.cs, ws.wk
    log_q, log_qd, log_qdes, log_tau = log.q, log.qd, log.q_des, log.tau
    n = S.shape[1]
    q = S[Q]
    qd = S[QD]
    for k in range(ticks):
        # 1. train on what the arm did over the previous tick: (q, qd, observed qdd) -> applied tau
        tick = np.int64(sc[TICK])
        if train_mode == 0 and learn_on and sc[HAVE_PREV] > 0.0 and sc[STOPPED] == 0.0 and tick % train_every == 0:
            for i in range(n):
                xl[i] = S[QP, i]
                xl[n + i] = S[QDP, i]
                xl[2 * n + i] = (qd[i] - S[QDP, i]) / dt
            _cmac_learn(weights, bitmap, counts, tables, xl, S[TAUP], eta, addr, act, work)
        # 2. desired state on the current segment
        _quintic_eval(coef, sc[T_SEG], sc[T_LEN], S[QDES], S[VDES], S[ADES])
        # 3. control torque
        _control_torque(S[QDES], S[VDES], S[ADES], q, qd, kp, kd, tau_max, ff_on, weights, bitmap,
                       tables, xin, addr, act, S[FF], S[FB], S[TAU])
        # 3b. feedback-error learning at the desired state (the addresses of the lookup):
        #     target the applied torque, so the error is tau - ff = the PD torque (unsaturated)
        #     It trains also while the arm is on a joint stop: the PD torque then still says how
        #     the chain missed the desired state (measured: skipping those ticks leaves 6 joints
        #     at 2-3x the error on a path whose base commands clamp at a stop). Targets are the
        #     applied, saturated torques, so the weights cannot wind up beyond the torque limits.
        if train_mode == 1 and learn_on and tick % train_every == 0:
            if not ff_on:   # the lookup did not run: address the desired state here
                for i in range(n):
                    xin[i] = S[QDES, i]
                    xin[n + i] = S[VDES, i]
                    xin[2 * n + i] = S[ADES, i]
                _cmac_addresses(xin, tables, addr, act)
            ss = 0.0
            for kk in range(addr.shape[0]):
                ss += act[kk] * act[kk]
                bitmap[addr[kk]] = 1
            _cmac_learn_addr(weights, counts, addr, act, ss, S[TAU], eta, work)
        err = 0.0
        for i in range(n):
            e = S[QDES, i] - q[i]
            err += e * e
            S[QP, i] = q[i]
            S[QDP, i] = qd[i]
            S[TAUP, i] = S[TAU, i]
        sc[SSE] += err
        sc[SSE_N] += n
        if k < log_q.shape[0]:
            for i in range(n):
                log_q[k, i] = q[i]
                log_qd[k, i] = qd[i]
                log_qdes[k, i] = S[QDES, i]
                log_tau[k, i] = S[TAU, i]
        # 4. plant
        _rk4_step(q, qd, S[TAU], dt, K, inertia, grav, fric, M, h, cs, wk)
        hit = _apply_joint_stops(q, qd, lo, hi, K, inertia, grav, fric, M, h, cs, wk)
        sc[STOPPED] = 1.0 if hit else 0.0
        if hit:
            sc[STOP_HITS] += 1.0
        sc[HAVE_PREV] = 1.0
        sc[T_SEG] += dt
        sc[TIME] += dt
        sc[TICK] += 1.0


@njit(cache=True)
def _servo_loop_until_settled(max_ticks, min_ticks, tol, vel_tol, dt, S, sc, coef, dyn, gains, mem, ws, nolog):
    """Run ticks (one servo_loop tick at a time, compiled: no per-tick call overhead) until the
    current segment has ended and every joint is within ``tol`` (rad) of the target and slower
    than ``vel_tol`` (rad/s) -- but at least ``min_ticks`` and at most ``max_ticks``. Returns the
    ticks run. The other arguments are servo_loop's; ``nolog`` a TickLog of zero rows.

    max_ticks, min_ticks  int      ticks at most, at least
    tol             float          position tolerance (rad)
    vel_tol         float          velocity tolerance (rad/s)
    dt, S, sc, coef, dyn, gains, mem, ws   as servo_loop
    nolog           TickLog        of zero rows
    """
    n = S.shape[1]
    k = 0
    while k < max_ticks:
        if k >= min_ticks and sc[T_SEG] >= sc[T_LEN]:
            ok = True
            for i in range(n):
                if abs(S[Q, i] - S[TARGET, i]) > tol or abs(S[QD, i]) > vel_tol:
                    ok = False
                    break
            if ok:
                return k
        _servo_loop(1, dt, S, sc, coef, dyn, gains, mem, ws, nolog)
        k += 1
    return k


class ServoSimulator:
    """Simulated SERVO level: planar arm dynamics driven by PD + CMAC feedforward at 1/dt Hz."""

    def __init__(self, config: ServoConfig, feedforward: CMAC | None = None):
        self.config = config
        dcfg, ccfg = config.dynamics, config.controller
        self.n = n = dcfg.num_joints
        self._p = dyn_params(dcfg)
        self._M = np.zeros((n, n))
        self._h = np.zeros(n)
        self._cs = np.zeros((4, n))
        self._wk = np.zeros((10, n))
        self.S = np.zeros((S_ROWS, n))
        self.sc = np.zeros(SC_LEN)
        self.cmac_config = ccfg.cmac_config(n)
        if feedforward is not None and feedforward.config != self.cmac_config:
            raise ConfigError("the feedforward CMAC given does not match controller's cmac_* settings")
        self.cmac = feedforward if feedforward is not None else CMAC(self.cmac_config)
        self._xin = np.zeros(3 * n)
        self._xl = np.zeros(3 * n)
        self._addr = np.zeros(self.cmac_config.generalization, dtype=np.int64)
        self._act = np.zeros(self.cmac_config.generalization)
        self._work = np.zeros(n)
        self._nolog = np.zeros((0, n))
        self._nolog_rec = TickLog(self._nolog, self._nolog, self._nolog, self._nolog)
        self._records_key: tuple | None = None
        self._records_cache: tuple[ServoGains, CMACArrays] | None = None
        self._ws = ServoScratch(self._addr, self._act, self._work, self._xin, self._xl, self._M, self._h, self._cs,
                                self._wk)
        self.feedforward_enabled = bool(ccfg.feedforward)
        self.learning_enabled = bool(ccfg.learning)
        self.eta = float(ccfg.eta)
        self.step_time = float(ccfg.step_time)
        self._train_mode = TRAINING_MODES.index(ccfg.training)
        self.reset(config.initial_joints)
        _mass_bias(self.S[Q], np.zeros(n), self._p.K, self._p.inertia, self._p.grav, self._p.friction,
                  self._M, self._h, self._cs)
        self.kp, self.kd = ccfg.gains(self._M.copy())

    def _records(self) -> tuple[ServoGains, CMACArrays]:
        """The controller and the feedforward memory as servo_loop takes them, rebuilt only when
        a flag, eta or the memory changed (advance() runs every few ms against the clock)."""
        key = (bool(self.feedforward_enabled), bool(self.learning_enabled), float(self.eta), id(self.cmac),
               id(self.kp), id(self.kd))
        if key != self._records_key:
            self._records_key = key
            self._records_cache = (ServoGains(self.kp, self.kd, key[0], key[1], key[2],
                                              int(self.config.controller.train_every), int(self._train_mode)),
                                   self.cmac.arrays)
        return self._records_cache

    # -- commands ------------------------------------------------------------------------------
    def reset(self, q: Sequence[float] | None = None) -> None:
        """Put the arm at rest at ``q`` (default: initial_joints) holding it; keeps the CMAC."""
        q = self.config.initial_joints if q is None else self._joints(q, "q")
        q = np.clip(q, self._p.lo, self._p.hi)
        self.S[:] = 0.0
        self.S[Q] = q
        self.S[QDES] = q
        self.S[TARGET] = q
        self.S[QP] = q
        self.sc[:] = 0.0
        self.coef = quintic_coefficients(q, np.zeros(self.n), np.zeros(self.n), q, self.step_time)
        self.sc[T_LEN] = self.step_time
        self.sc[T_SEG] = self.step_time

    def _joints(self, q, name: str) -> np.ndarray:
        return check_joints(q, self.n, name)

    def desired(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired (position, velocity, acceleration) at the current time."""
        p, v, a = np.zeros(self.n), np.zeros(self.n), np.zeros(self.n)
        _quintic_eval(self.coef, self.sc[T_SEG], self.sc[T_LEN], p, v, a)
        return p, v, a

    def command(self, q_desired: Sequence[float], step_time: float | None = None) -> np.ndarray:
        """Start a new segment from the current desired state to ``q_desired`` (clamped to the
        joint stops) over ``step_time`` (default: controller.step_time). Returns the target used."""
        q1 = np.clip(self._joints(q_desired, "q_desired"), self._p.lo, self._p.hi)
        T = self.step_time if step_time is None else float(step_time)
        if not np.isfinite(T) or T < self.config.dt:
            raise ValueError(f"step_time must be >= dt, got {step_time}")
        p0, v0, a0 = self.desired()
        self.coef = quintic_coefficients(p0, v0, a0, q1, T)
        self.sc[T_SEG] = 0.0
        self.sc[T_LEN] = T
        self.S[TARGET] = q1
        return q1.copy()

    def hold(self) -> None:
        """Hold the current posture: a segment from the current desired state to the *measured*
        posture (so velocity and acceleration stay continuous), then rest there."""
        self.command(self.S[Q].copy())

    # -- simulation ------------------------------------------------------------------------------
    def advance(self, sim_seconds: float, log: bool = False) -> dict[str, np.ndarray] | None:
        """Run round(sim_seconds / dt) ticks. With ``log`` returns per-tick q, qd, q_des and tau
        (state at the start of each tick and the torque applied during it)."""
        ticks = int(round(float(sim_seconds) / self.config.dt))
        if ticks <= 0:
            return {k: self._nolog for k in ("q", "qd", "q_des", "tau")} if log else None
        if log:
            lq, lv, lqd, lt = (np.zeros((ticks, self.n)) for _ in range(4))
        else:
            lq = lv = lqd = lt = self._nolog
        gains, mem = self._records()
        _servo_loop(ticks, self.config.dt, self.S, self.sc, self.coef, self._p, gains, mem, self._ws,
                   TickLog(lq, lv, lqd, lt) if log else self._nolog_rec)
        return {"q": lq, "qd": lv, "q_des": lqd, "tau": lt} if log else None

    def advance_until_settled(self, max_seconds: float, tol: float = 0.5 * np.pi / 180.0,
                              vel_tol: float = 0.05, min_seconds: float = 0.0) -> float:
        """Simulate (compiled) until :meth:`settled` (tol, vel_tol) holds, for at least
        ``min_seconds`` and at most ``max_seconds`` of simulated time; returns the simulated
        seconds run. Event-driven use: one call per command."""
        dt = self.config.dt
        max_ticks = int(round(float(max_seconds) / dt))
        min_ticks = int(round(float(min_seconds) / dt))
        if max_ticks <= 0:
            return 0.0
        gains, mem = self._records()
        k = _servo_loop_until_settled(max_ticks, min_ticks, float(tol), float(vel_tol), dt, self.S, self.sc,
                                     self.coef, self._p, gains, mem, self._ws, self._nolog_rec)
        return k * dt

    # -- observation ------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.sc[TIME])

    @property
    def stop_hits(self) -> int:
        """Ticks on which some joint was on (or driven into) a stop."""
        return int(self.sc[STOP_HITS])

    def state(self) -> ServoState:
        S = self.S
        q = S[Q].copy()
        return ServoState(
            time=self.time, position=q, velocity=S[QD].copy(), effort=S[TAU].copy(),
            desired_position=S[QDES].copy(), desired_velocity=S[VDES].copy(), target=S[TARGET].copy(),
            feedforward=S[FF].copy(), feedback=S[FB].copy(),
            hand=np.array(_fk(q, self.config.dynamics.links)), contacts=self.contacts())

    def measured(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, applied torque) copies: the joint_states of a node, without the
        forward kinematics and contact search of :meth:`state`."""
        return self.S[Q].copy(), self.S[QD].copy(), self.S[TAU].copy()

    def contacts(self) -> list[Contact]:
        if self.config.obstacles.shape[0] == 0:
            return []
        return link_contacts(self.S[Q], self.config.dynamics.links, self.config.obstacles,
                             self.config.link_radius)

    def set_obstacles(self, obstacles: Sequence[Sequence[float]]) -> None:
        obs = np.asarray(obstacles if len(obstacles) else np.zeros((0, 3)), dtype=np.float64).reshape(-1, 3)
        if not np.all(np.isfinite(obs)) or np.any(obs[:, 2] < 0):
            raise ValueError(f"obstacles must be (cx, cy, radius >= 0), got {obstacles!r}")
        self.config.obstacles = obs

    def joint_positions(self) -> np.ndarray:
        """(n+1, 2) base, elbows and hand."""
        out = np.zeros((self.n + 1, 2))
        _joint_positions(self.S[Q], self.config.dynamics.links, out)
        return out

    def energy(self) -> tuple[float, float]:
        p = self._p
        return _energy_kernel(self.S[Q], self.S[QD], p.K, p.inertia, p.mlev, p.gravity, self._M, self._h, self._cs)

    def settled(self, tol: float = 0.5 * np.pi / 180.0, vel_tol: float = 0.05) -> bool:
        """True once the current segment has ended and every joint is within ``tol`` (rad) of the
        commanded target and slower than ``vel_tol`` (rad/s)."""
        if self.sc[T_SEG] < self.sc[T_LEN]:
            return False
        return bool(np.all(np.abs(self.S[Q] - self.S[TARGET]) <= tol) and np.all(np.abs(self.S[QD]) <= vel_tol))

    def tracking_sse(self, reset: bool = False) -> tuple[float, int]:
        """(sum of squared q_des - q over ticks and joints, count) since the last reset."""
        out = (float(self.sc[SSE]), int(self.sc[SSE_N]))
        if reset:
            self.sc[SSE] = 0.0
            self.sc[SSE_N] = 0.0
        return out

    # -- feedforward persistence --------------------------------------------------------------
    def save_feedforward(self, path: str | os.PathLike[str], metadata: dict[str, Any] | None = None) -> Path:
        """Atomically save the feedforward CMAC (temp file, fsync, rename; see CMAC.save)."""
        meta = {"kind": "servo_feedforward", "num_joints": self.n,
                "links": self.config.dynamics.links.tolist()}
        meta.update(metadata or {})
        return self.cmac.save(path, metadata=meta)

    def load_feedforward(self, path: str | os.PathLike[str]) -> None:
        """Load a saved feedforward CMAC; refuses (MemoryFileError) a corrupt file or one made
        for a different CMAC configuration. The weights are copied into the live CMAC."""
        loaded = CMAC.load(path, expect=self.cmac_config)
        self.cmac.weights[:] = loaded.weights
        self.cmac.counts[:] = loaded.counts
        self.cmac.bitmap[:] = loaded.bitmap


__all__ = ["ServoConfig", "ServoState", "ServoSimulator", "_servo_loop", "_servo_loop_until_settled"]
