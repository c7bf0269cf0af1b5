"""The analytic comparator: damped-least-squares (DLS) resolved-rate control of the same arm.

Unlike the planner it needs the kinematic model (the Jacobian). Each step moves the hand one
step length toward the target: dtheta = J^T (J J^T + mu^2 I)^-1 dx over the joints not held
at a stop, plus a null-space term pulling toward the curvate posture (the same objective as
eq. 4.7) and away from the joint stops, with the planner's clamping and ratchet, so the two can
be compared on the same targets, starts and metrics (``artforms compare``). The kernels live in
``core/resolved_rate.py`` (the planner's stall detour borrows their move).
"""

from __future__ import annotations

import numpy as np

from artforms_ros.core.arm import ArmArrays
from artforms_ros.core.errors import ConfigError
from artforms_ros.core.resolved_rate import DLSScratch, _dls_segment, _dls_step


class DLSController:
    def __init__(self, links: np.ndarray, lo: np.ndarray, hi: np.ndarray, *, mu: float = 0.5, step: float = 1.0,
                 acura: float = 1.0, kv: np.ndarray | None = None, null_gain: float = 0.0, limit_gain: float = 0.0,
                 ratchet: bool = False):
        self.links = np.asarray(links, float)
        self.lo, self.hi = np.array(lo, float), np.array(hi, float)   # copies: the ratchet tightens them
        n = len(self.links)
        self.mu, self.step, self.acura = float(mu), float(step), float(acura)
        self.null_gain, self.limit_gain, self.ratchet = float(null_gain), float(limit_gain), bool(ratchet)
        self.kv = np.ones(n - 1) if kv is None else np.asarray(kv, float)
        self.engaged = np.zeros(1, dtype=np.bool_)
        self._arm = ArmArrays(self.links, self.lo, self.hi)
        self._sc = DLSScratch.allocate(n)

    def step_once(self, theta: np.ndarray, direction: np.ndarray) -> np.ndarray:
        sc = self._sc
        _dls_step(theta, self.links, float(direction[0]), float(direction[1]), self.mu, sc.pts, sc.jac, sc.dth)
        return sc.dth.copy()

    def segment(self, theta: np.ndarray, target: np.ndarray, max_steps: int = 1000) -> tuple[bool, int]:
        done, steps = _dls_segment(theta, float(target[0]), float(target[1]), self._arm, self.step, self.acura, self.mu,
                                  self.kv, self.null_gain, self.limit_gain, self.ratchet, self.engaged, max_steps,
                                  self._sc)
        return bool(done), int(steps)


START_KINDS = ("config", "curvate", "folded")


def start_posture_deg(cfg, kind: str) -> list[float]:
    """The start (home) posture of a comparison, in degrees: ``config`` = the configuration's
    home; ``curvate`` = base 90 deg and every other joint 150 deg (the equal-angle arm), clipped
    into the stops; ``folded`` = the non-base joints alternately at 10 % and 95 % of their stop
    range (for stops of 10-210 deg: 30 and 200 deg, the seed's folded 9-joint start, Fig. 4.21)."""
    lo, hi = np.asarray(cfg["min_joints_deg"], float), np.asarray(cfg["max_joints_deg"], float)
    if kind == "config":
        return list(map(float, cfg["home_posture_deg"]))
    n = cfg.n
    if kind == "curvate":
        th = np.array([90.0] + [150.0] * (n - 1))
    elif kind == "folded":
        th = np.array([90.0] + [lo[i] + (0.1 if i % 2 else 0.95) * (hi[i] - lo[i]) for i in range(1, n)])
    else:
        raise ConfigError(f"start must be one of {list(START_KINDS)}, got {kind!r}")
    return [float(v) for v in np.clip(th, lo, hi)]


def run_dls_experiment(cfg, segments: int, *, mu: float = 0.5, null_gain: float | None = None,
                       limit_gain: float = 0.0, ratchet: bool | None = None):
    """The DLS comparator on the same targets, sequencing and metrics as the planner's in-process
    experiment (``artforms compare``). ``null_gain`` defaults to the planner's postural gain
    (lambda / joint_scale), applied in the Jacobian's null space; ``limit_gain`` weighs the
    joint-limit-avoidance term; ``ratchet`` defaults to the configuration's. Returns SegmentMetrics
    rows."""
    import time

    from artforms_ros.core.sequencer import RESTART_HOME, RESTART_SEGMENT

    from artforms_ros.studies.experiment import make_sequencer
    from artforms_ros.core.metrics import SegmentMetrics, _accumulate_step, new_accumulator, set_segment_line
    from artforms_ros.core.planner import ArtformsPlanner

    planner = ArtformsPlanner(cfg)   # for the arm model, home posture and sequencing only
    arm = planner.arm
    gain = cfg["lambda"] / cfg["joint_scale"] if null_gain is None else null_gain
    ctl = DLSController(arm.links, arm.min_joints, arm.max_joints, mu=mu, step=cfg["step_length"], acura=cfg["acura"],
                        kv=np.asarray(cfg["kv"]), null_gain=gain, limit_gain=limit_gain,
                        ratchet=bool(cfg["ratchet"]) if ratchet is None else ratchet)
    inv_q = 1.0 / np.asarray(planner.ltm.config.quantization)
    theta = np.clip(planner.home, ctl.lo, ctl.hi)
    start = theta.copy()
    rows = []
    for plan in make_sequencer(cfg, planner, segments):
        if plan.restart == RESTART_HOME:
            theta = np.clip(planner.home, ctl.lo, ctl.hi)
        elif plan.restart == RESTART_SEGMENT:
            theta = start.copy()
        start = theta.copy()
        tgt = np.asarray(plan.target)
        acc = new_accumulator()
        prev = np.zeros(len(theta) + 2)
        h0 = arm.hand(theta)
        set_segment_line(acc, h0, tgt)
        t0 = time.perf_counter()
        done = False
        for _ in range(cfg["max_steps_per_segment"]):
            h = arm.hand(theta)
            r = tgt - h
            dist = float(np.hypot(*r))
            if dist <= cfg["acura"]:
                done = True
                break
            before = theta.copy()
            ctl.segment(theta, tgt, max_steps=1)
            h1 = arm.hand(theta)
            d = r / dist
            _accumulate_step(acc, theta, theta - before, h1[0] - h[0], h1[1] - h[1], d[0], d[1], False,
                            np.asarray(cfg["kv"], dtype=np.float64), np.concatenate([d, before]), prev, inv_q,
                            cfg["general"])
        rows.append(SegmentMetrics.from_accumulator(
            acc, segment=plan.segment, target_index=plan.target_index, target=tgt, completed=done,
            pathlength=float(np.hypot(*(tgt - h0))), memory_vectors=0, memory_fraction=0.0,
            wall_time_s=time.perf_counter() - t0))
    return rows
