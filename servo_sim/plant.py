"""The arms behind ``servo_sim``: a :class:`Plant` protocol and its two implementations.

* :class:`KinematicPlant` -- moves to each command at once (joint stops, optional rate limit).
* :class:`DynamicPlant` -- :class:`servo_sim.sim.ServoSimulator` (rigid-body dynamics, PD + CMAC
  feedforward at 1 kHz), each command interpolated over ``step_time`` (longer for large changes).

The node talks to the arm only through :class:`Plant`, so a test (or another simulator) can
hand ``ServoNode(plant=...)`` any object with these members. Angles are radians in the
planner's convention (the node applies the joint mapping at its boundary).
"""

from __future__ import annotations

import math
from typing import Protocol, Sequence, runtime_checkable

import numpy as np

from artforms_ros.core.arm import PlanarArm, _fk
from servo_sim.dynamics import Contact, link_contacts

__all__ = ["Plant", "KinematicPlant", "DynamicPlant"]


@runtime_checkable
class Plant(Protocol):
    """What the servo node needs from an arm."""

    kind: str               # "kinematic" | "dynamic" | a custom name (shown in diagnostics)
    rate_limit: float       # rad per command (0 = none), set by the node from rate_limit_deg
    max_velocity: float     # rad/s peak of an interpolation (0 = none); ignored by instant plants
    clamped: bool           # the last command was clamped to the joint stops
    limited: bool           # the last command was rate limited
    last_duration: float    # s of simulated time the last command's interpolation takes (0: instant)

    @property
    def time(self) -> float:
        """Simulated time (s); 0 for a plant without time."""
        ...

    @property
    def q(self) -> np.ndarray:
        """Measured posture (rad)."""
        ...

    def command(self, q: Sequence[float]) -> np.ndarray:
        """Start moving to ``q`` (clamped to the stops, rate limited); returns the target used."""
        ...

    def advance(self, sim_seconds: float) -> None: ...

    def run_until_settled(self, tol: float, vel_tol: float, max_seconds: float, rest_tol: float | None = None,
                          rest_time: float = 0.0) -> float:
        """Simulate until settled (see DynamicPlant); returns the simulated seconds run."""
        ...

    def hold(self) -> None:
        """Stop pushing toward the last command: hold the measured posture."""
        ...

    def settled(self, tol: float, vel_tol: float) -> bool: ...

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, effort, hand)."""
        ...

    def set_obstacles(self, obstacles: Sequence[Sequence[float]]) -> None: ...

    def contacts(self, link_radius: float = 0.0) -> list[Contact]: ...


class KinematicPlant:
    """A kinematic arm: moves to each command at once (joint stops, optional rate limit)."""

    kind = "kinematic"

    def __init__(self, arm: PlanarArm, q0: Sequence[float], rate_limit: float = 0.0):
        self.arm = arm
        self.rate_limit = float(rate_limit)   # rad per command, 0 = none
        self.max_velocity = 0.0               # instant: no interpolation
        self.last_duration = 0.0
        self.q = arm.clamp(np.asarray(q0, dtype=np.float64))
        self.obstacles = np.zeros((0, 3))
        self.clamped = False
        self.limited = False

    @property
    def time(self) -> float:
        return 0.0

    def command(self, q: Sequence[float]) -> np.ndarray:
        q = np.asarray(q, dtype=np.float64)
        if self.rate_limit > 0:
            dq = np.clip(q - self.q, -self.rate_limit, self.rate_limit)
            self.limited = bool(np.any(dq != q - self.q))
            q = self.q + dq
        else:
            self.limited = False
        qc = self.arm.clamp(q)
        self.clamped = bool(np.any(qc != q))
        self.q = qc
        return qc.copy()

    def advance(self, sim_seconds: float) -> None:  # kinematic: nothing happens between commands
        return None

    def run_until_settled(self, tol: float, vel_tol: float, max_seconds: float, rest_tol: float | None = None,
                          rest_time: float = 0.0) -> float:
        return 0.0

    def hold(self) -> None:
        return None

    def settled(self, tol: float, vel_tol: float) -> bool:
        return True

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, effort, hand)."""
        n = self.q.shape[0]
        return self.q, np.zeros(n), np.zeros(n), np.array(_fk(self.q, self.arm.links))

    def set_obstacles(self, obstacles: Sequence[Sequence[float]]) -> None:
        self.obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)

    def contacts(self, link_radius: float = 0.0) -> list[Contact]:
        """Links touching an obstacle: [servo_sim.dynamics.Contact(link, obstacle, point, depth)]."""
        return link_contacts(self.q, self.arm.links, self.obstacles, link_radius)


class DynamicPlant:
    """:class:`~servo_sim.sim.ServoSimulator` behind the plant interface of the node."""

    kind = "dynamic"

    def __init__(self, sim, rate_limit: float = 0.0, gain_schedule: bool = False, max_velocity: float = 0.0):
        from servo_sim.dynamics import dyn_params

        self.sim = sim
        self.rate_limit = float(rate_limit)
        self.max_velocity = float(max_velocity)   # rad/s peak of the interpolation, 0 = none
        self.last_duration = sim.step_time
        ccfg = sim.config.controller
        # explicit kp/kd are constant by definition; derived gains may follow the posture
        self.gain_schedule = bool(gain_schedule) and ccfg.kp is None
        n = sim.n
        self._dp = dyn_params(sim.config.dynamics)
        self._M, self._h, self._cs = np.zeros((n, n)), np.zeros(n), np.zeros((4, n))
        dcfg = sim.config.dynamics
        self.links = dcfg.links
        self.lo, self.hi = dcfg.min_joints, dcfg.max_joints
        self.obstacles = np.zeros((0, 3))
        self.clamped = False
        self.limited = False

    @property
    def q(self) -> np.ndarray:
        """Measured posture (rad)."""
        return self.sim.measured()[0]

    @property
    def time(self) -> float:
        return self.sim.time

    def command(self, q: Sequence[float]) -> np.ndarray:
        q = np.asarray(q, dtype=np.float64)
        if self.rate_limit > 0:
            cur = self.sim.measured()[0]
            dq = np.clip(q - cur, -self.rate_limit, self.rate_limit)
            self.limited = bool(np.any(dq != q - cur))
            q = cur + dq
        else:
            self.limited = False
        qc = np.clip(q, self.lo, self.hi)
        self.clamped = bool(np.any(qc != q))
        if self.gain_schedule:
            self.schedule_gains()
        T = self.sim.step_time
        if self.max_velocity > 0:   # a quintic to rest peaks at 1.875 x (change / duration)
            T = max(T, 1.875 * float(np.max(np.abs(qc - self.sim.desired()[0]))) / self.max_velocity)
        self.last_duration = T
        self.sim.command(qc, step_time=T)
        return qc

    def schedule_gains(self) -> None:
        """PD gains from the inertia at the measured posture (fixed while this command runs)."""
        from servo_sim.dynamics import _mass_bias

        dp = self._dp
        q = self.sim.measured()[0]
        _mass_bias(q, np.zeros_like(q), dp.K, dp.inertia, dp.grav, dp.friction, self._M, self._h, self._cs)
        self.sim.kp, self.sim.kd = self.sim.config.controller.gains(self._M.copy())

    def advance(self, sim_seconds: float) -> None:
        self.sim.advance(sim_seconds)

    def run_until_settled(self, tol: float, vel_tol: float, max_seconds: float, rest_tol: float | None = None,
                          rest_time: float = 0.0) -> float:
        """Simulate until settled (tol, vel_tol) or, with ``rest_tol``: until within rest_tol
        (position only) and then at most ``rest_time`` more for tol; at most ``max_seconds``."""
        if rest_tol is None or rest_tol <= tol:
            return self.sim.advance_until_settled(max_seconds, tol, vel_tol)
        ran = self.sim.advance_until_settled(max_seconds, rest_tol, math.inf)
        if ran < max_seconds - 0.5e-3 and not self.sim.settled(tol, vel_tol):
            ran += self.sim.advance_until_settled(min(rest_time, max_seconds - ran), tol, vel_tol)
        return ran

    def hold(self) -> None:
        self.sim.hold()

    def settled(self, tol: float, vel_tol: float) -> bool:
        return self.sim.settled(tol, vel_tol)

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, effort, hand). The velocity is the position change over the last
        1 ms tick, as an encoder-based driver reports it: on a joint stop the simulator's state
        velocity stays non-zero although the chain does not move (the stop impulses), and PRIM's
        "moved and at rest" test must see the arm at rest there."""
        from servo_sim.sim import Q, QP

        S = self.sim.S
        q, _, tau = self.sim.measured()
        v = (S[Q] - S[QP]) / self.sim.config.dt
        return q, v, tau, np.array(_fk(q, self.links))

    def set_obstacles(self, obstacles: Sequence[Sequence[float]]) -> None:
        self.obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
        self.sim.set_obstacles(self.obstacles)

    def contacts(self, link_radius: float = 0.0) -> list[Contact]:
        return link_contacts(self.sim.S[0], self.links, self.obstacles, link_radius)
