"""ArtformsPlanner: the ARTISTS / ARTFORMS-2 per-step loop (§2.4.3, §3.2, §4.1, Fig. 4.1,
Appendix F parts III, VII, VIII). Pure python + numpy + numba; no ROS.

One planning step (``plan_step``):
 1. context: posture theta and unit direction d from hand to target: CMAC input (d, theta).
 2. recall dtheta from the LTM. If sum |dtheta| < n * agc_threshold the memory has nothing
    here (code 9): go to 5.
 3. AGC: scale dtheta until the predicted hand step is within [agc_low, agc_high] (code 10 if
    it cannot). At a well-trained context (its cells updated ``agc_trust_count`` times on
    average) the gain is bounded by ``agc_max_gain_ltm``.
 4. training critic: accept when the predicted step lies in the allowed cone (else code 11).
 5. heuristics: the configured generator (Berkinblitt by default) for the first suggestion, the
    fallback generator (random flailing) after that, each carrying eq. 4.7's postural step
    projected into the hand's null space (``heuristic_posture``); each suggestion AGC-scaled and
    judged by the heuristic critic (codes 4, 5, 6, 8); ``heuristic_tries`` suggestions at most
    (code 7), then one more round with the cone widened to ``escape_phi_90_deg`` (code 13).
Then the plant executes the move and ``train_step`` learns what it actually did:
 6. direct inverse step: learn dtheta_observed at the observed context (teacher 0), the desired
    context (1) or both (2) -- code 1 for no joint motion, 2 for no hand motion;
 7. postural step (constraints = 5): recall at the same context, add eq. 4.7's delta_theta
    taken at the posture the recalled move leads to (``postural_target: end``; the seed takes
    it at the context posture, ``start``), learn again (skipped on the step that reaches the
    target: the seed's CloseEnough()).
docs/learning.md says why steps 3, 5 and 7 differ from the seed: long runs and untuned arms.

Both are numba kernels; ``kinematic_segment`` fuses them with a kinematic plant for in-process
experiments, and the ROS node calls ``propose``/``observe`` around the real plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from .arm import PlanarArm, clamp_joints, fk, jacobian, project_null, ratchet_update
from .cmac import CMAC, CMACConfig, cmac_addresses, cmac_learn_addr, cmac_lookup, cmac_lookup_addr
from .config import Config
from .constraints import MAX_OBSTACLES, clearance, local_k, obstacle_step, postural_step
from .critics import AGC_OK, AGC_ZERO, agc, cone_critic
from .errors import JointStateError, MemoryFileError, TargetError
from .heuristics import suggest
from .metrics import (A_NOMOVE, SegmentMetrics, accumulate_obstacles, accumulate_step, count_code, set_segment_line,
                      new_accumulator, reset_accumulator)
from .rng import make_state

# float parameters
F_AGC_THR, F_AGC_LO, F_AGC_HI, F_MAX_STEP, F_COS0, F_COS90, F_NOISE, F_ETA, F_GAIN, F_ACURA, F_STEP, F_AGC_MAX, F_PMAX, F_AGC_MAX_LTM, F_COS_ESC, F_TRUST = range(16)
# int parameters
I_HMODE, I_FALLBACK, I_HTRIES, I_AGC_IT, I_TEACHER, I_CONSTRAINTS, I_TRAIN_CRITIC, I_PTARGET, I_HPOSTURE = range(9)

SOURCE_LTM = 0
SOURCE_HEURISTIC = 1
STATUS_OK = 0
STATUS_NO_MOVE = -1


def ltm_config(cfg: Config) -> CMACConfig:
    """The LTM CMAC structure a configuration implies: inputs (dx, dy, theta_1..n), outputs dtheta."""
    n = cfg.n
    qj = math.radians(cfg["quantization_joint_deg"])
    return CMACConfig(input_dims=n + 2, output_dims=n,
                      quantization=(cfg["quantization_hand"],) * 2 + (qj,) * n,
                      generalization=cfg["general"], memory_size=cfg["memsize"], field=cfg["tapered"],
                      hashing=cfg["hashing"], seed=cfg["cmac_seed"])


def parameter_arrays(cfg: Config) -> tuple[np.ndarray, np.ndarray]:
    cos0 = math.cos(math.radians(cfg["phi_0_deg"]))
    cos90 = math.cos(math.radians(cfg["phi_90_deg"]))
    noise_amp = math.sqrt(3.0 * cfg["noise"] * max(cos0 - cos90, 0.0))  # uniform: var = a^2 / 3
    fp = np.zeros(16)
    fp[F_PMAX] = math.radians(cfg["postural_step_max_deg"])
    fp[F_AGC_MAX] = cfg["agc_max_gain"]
    fp[F_AGC_MAX_LTM] = cfg["agc_max_gain_ltm"]
    fp[F_TRUST] = cfg["agc_trust_count"]
    esc = cfg["escape_phi_90_deg"]
    fp[F_COS_ESC] = math.cos(math.radians(esc)) if esc > cfg["phi_90_deg"] else 2.0
    fp[F_AGC_THR] = math.radians(cfg["agc_threshold_deg"])
    fp[F_AGC_LO] = cfg["agc_low"]
    fp[F_AGC_HI] = cfg["agc_high"]
    fp[F_MAX_STEP] = math.radians(cfg["max_step_deg"])
    fp[F_COS0] = cos0
    fp[F_COS90] = cos90
    fp[F_NOISE] = noise_amp
    fp[F_ETA] = cfg["eta"]
    fp[F_GAIN] = cfg["lambda"] / cfg["joint_scale"]
    fp[F_ACURA] = cfg["acura"]
    fp[F_STEP] = cfg["step_length"]
    ip = np.zeros(9, dtype=np.int64)
    ip[I_HMODE] = cfg["heuristic_mode"]
    ip[I_FALLBACK] = cfg["fallback_heuristic_mode"]
    ip[I_HTRIES] = cfg["heuristic_tries"]
    ip[I_AGC_IT] = cfg["agc_iterations"]
    ip[I_TEACHER] = cfg["teacher"]
    ip[I_CONSTRAINTS] = cfg["constraints"]
    ip[I_TRAIN_CRITIC] = 0 if cfg["no_adaptive_critic"] else 1
    ip[I_PTARGET] = 1 if cfg["postural_target"] == "end" else 0
    ip[I_HPOSTURE] = 1 if cfg["heuristic_posture"] else 0
    return fp, ip


class Workspace:
    """Scratch arrays of the kernels (allocated once per planner)."""

    def __init__(self, n: int, C: int):
        self.xd = np.zeros(n + 2)     # desired context of the current step
        self.xt = np.zeros(n + 2)     # training context
        self.addr = np.zeros(C, dtype=np.int64)
        self.act = np.zeros(C)
        self.y = np.zeros(n)
        self.trial = np.zeros(n)
        self.pts = np.zeros((n + 1, 2))
        self.jac = np.zeros((2, n))
        self.work = np.zeros(n)
        self.dth = np.zeros(n)
        self.ddj = np.zeros(n)
        self.prev_x = np.zeros(n + 2)
        self.kloc = np.zeros(n - 1)

    def as_tuple(self) -> tuple:
        return (self.xd, self.xt, self.addr, self.act, self.y, self.trial, self.pts, self.jac, self.work,
                self.dth, self.ddj, self.prev_x, self.kloc)


@njit(cache=True)
def plan_step(theta, hx, hy, tx, ty, links, lo, hi, W, bitmap, counts, tables, fp, ip, kv, rng, ws, cmd, acc):
    """Choose the next move. Writes the commanded posture to ``cmd``; returns (status, source).
    ``ws.xd`` holds the desired context afterwards."""
    xd, xt, addr, act, y, trial, pts, jac, work, dth, ddj, prev_x, kloc = ws
    n = theta.shape[0]
    dx = tx - hx
    dy = ty - hy
    dist = np.sqrt(dx * dx + dy * dy)
    if dist <= 1e-12:
        count_code(acc, 2)
        return STATUS_NO_MOVE, SOURCE_LTM
    dx /= dist
    dy /= dist
    xd[0] = dx
    xd[1] = dy
    for i in range(n):
        xd[2 + i] = theta[i]
    step = fp[F_STEP]
    cmac_lookup(W, bitmap, tables, xd, addr, act, y)
    s = 0.0
    for i in range(n):
        s += abs(y[i])
    if s >= n * fp[F_AGC_THR] and s > 0.0:
        # an experienced context (its cells trained agc_trust_count times on average) whose recall
        # needs a large gain is inconsistent, not merely faint: its gain is bounded by
        # agc_max_gain_ltm, since every executed move is trained back (docs/learning.md)
        exp = 0.0
        for k in range(addr.shape[0]):
            exp += counts[addr[k]]
        gmax = fp[F_AGC_MAX_LTM] if exp >= fp[F_TRUST] * addr.shape[0] else fp[F_AGC_MAX]
        st, sx, sy = agc(theta, hx, hy, y, links, lo, hi, step, fp[F_AGC_LO], fp[F_AGC_HI], ip[I_AGC_IT], gmax, trial)
        if st == AGC_OK:
            if ip[I_TRAIN_CRITIC] == 0 or cone_critic(dx, dy, sx, sy, fp[F_COS0], fp[F_COS90], fp[F_NOISE], rng):
                for i in range(n):
                    cmd[i] = trial[i]
                return STATUS_OK, SOURCE_LTM
            count_code(acc, 11)
        else:
            count_code(acc, 10)
    else:
        count_code(acc, 9)
    for t in range(ip[I_HTRIES]):
        mode = ip[I_HMODE] if t == 0 else ip[I_FALLBACK]
        c = suggest(mode, theta, links, dx, dy, fp[F_MAX_STEP], rng, pts, jac, y)
        if c != 0:
            count_code(acc, c)
            continue
        if ip[I_HPOSTURE] != 0 and ip[I_CONSTRAINTS] != 0:
            # the suggestion carries eq. 4.7's postural step too, projected into the hand's null
            # space (the heuristics, like the critics, may use the arm's model) and no larger than
            # the suggestion itself: heuristic moves then do not kink the arm onto its stops
            # (docs/learning.md)
            postural_step(theta, kv, fp[F_GAIN], ddj)
            jacobian(theta, links, pts, jac)
            project_null(jac, ddj)
            m = 0.0
            for i in range(n):
                m = max(m, abs(ddj[i]))
            f = 1.0 if m <= fp[F_MAX_STEP] else fp[F_MAX_STEP] / m
            for i in range(n):
                y[i] += f * ddj[i]
        st, sx, sy = agc(theta, hx, hy, y, links, lo, hi, step, fp[F_AGC_LO], fp[F_AGC_HI], ip[I_AGC_IT], fp[F_AGC_MAX], trial)
        if st != AGC_OK:
            count_code(acc, 5 if st == AGC_ZERO else 8)
            continue
        if cone_critic(dx, dy, sx, sy, fp[F_COS0], fp[F_COS90], fp[F_NOISE], rng):
            for i in range(n):
                cmd[i] = trial[i]
            return STATUS_OK, SOURCE_HEURISTIC
        count_code(acc, 6)
    count_code(acc, 7)
    if fp[F_COS_ESC] < fp[F_COS90]:
        # stuck: no suggestion keeps the hand inside the allowed cone (typically joints pinned on
        # their stops in a kinked posture). Try the fallback generator once more with the cone
        # widened to escape_phi_90 (the seed's Lyapunov counter-example, section 4.9: a move
        # that first increases the distance to the target can be the only way on).
        for t in range(ip[I_HTRIES]):
            c = suggest(ip[I_FALLBACK], theta, links, dx, dy, fp[F_MAX_STEP], rng, pts, jac, y)
            if c != 0:
                continue
            st, sx, sy = agc(theta, hx, hy, y, links, lo, hi, step, fp[F_AGC_LO], fp[F_AGC_HI], ip[I_AGC_IT],
                             fp[F_AGC_MAX], trial)
            if st == AGC_OK and cone_critic(dx, dy, sx, sy, fp[F_COS0], fp[F_COS_ESC], fp[F_NOISE], rng):
                for i in range(n):
                    cmd[i] = trial[i]
                count_code(acc, 13)
                return STATUS_OK, SOURCE_HEURISTIC
    return STATUS_NO_MOVE, SOURCE_HEURISTIC


@njit(cache=True)
def _train_at(x, theta0, dth, W, bitmap, counts, tables, fp, ip, kv, ws, obs, constrain):
    xd, xt, addr, act, y, trial, pts, jac, work, _dth, ddj, prev_x, kloc = ws
    ss = cmac_addresses(x, tables, addr, act)
    for k in range(addr.shape[0]):
        bitmap[addr[k]] = 1
    cmac_learn_addr(W, counts, addr, act, ss, dth, fp[F_ETA], work)
    if constrain:
        cmac_lookup_addr(W, addr, act, y)
        # eq. 4.7's gradient at the context posture (the seed) or at the posture the recalled
        # move leads to ('end': F is linear, so this adds -gain * H * y, a damping of the stored
        # constraint-violating motion that the seed's integrating update lacks; docs/learning.md)
        if ip[I_PTARGET] == 1:
            for i in range(y.shape[0]):
                trial[i] = theta0[i] + y[i]
        else:
            for i in range(y.shape[0]):
                trial[i] = theta0[i]
        if obs[0][0] != 0:
            local_k(obs, x, kv, kloc)
            postural_step(trial, kloc, fp[F_GAIN], ddj)
        else:
            postural_step(trial, kv, fp[F_GAIN], ddj)
        pmax = fp[F_PMAX]
        for i in range(y.shape[0]):
            y[i] += min(max(ddj[i], -pmax), pmax)
        cmac_learn_addr(W, counts, addr, act, ss, y, fp[F_ETA], work)


@njit(cache=True)
def train_step(theta0, h0x, h0y, theta1, h1x, h1y, dx, dy, tx, ty, W, bitmap, counts, tables, fp, ip, kv, ws, obs,
               links):
    """Learn what the plant did. Returns (code, k_adjustments): code 0 trained, 1 no joint
    motion, 2 no hand motion; k_adjustments = elbows the retina found near an obstacle."""
    xd, xt, addr, act, y, trial, pts, jac, work, dth, ddj, prev_x, kloc = ws
    n = theta0.shape[0]
    moved = False
    for i in range(n):
        dth[i] = theta1[i] - theta0[i]
        if dth[i] != 0.0:
            moved = True
    if not moved:
        return 1, 0
    sx = h1x - h0x
    sy = h1y - h0y
    L = np.sqrt(sx * sx + sy * sy)
    if L <= 0.0:
        return 2, 0
    rx = tx - h1x
    ry = ty - h1y
    constrain = ip[I_CONSTRAINTS] != 0 and np.sqrt(rx * rx + ry * ry) > fp[F_ACURA]
    teacher = ip[I_TEACHER]
    nadj = 0
    for pass_ in range(2):
        if pass_ == 0 and not (teacher == 0 or teacher == 2):
            continue
        if pass_ == 1 and not (teacher == 1 or teacher == 2):
            continue
        xt[0] = sx / L if pass_ == 0 else dx
        xt[1] = sy / L if pass_ == 0 else dy
        for i in range(n):
            xt[2 + i] = theta0[i]
        if obs[0][0] != 0 and constrain and nadj == 0:
            nadj = obstacle_step(theta1, links, pts, xt, obs, fp[F_ETA])
        _train_at(xt, theta0, dth, W, bitmap, counts, tables, fp, ip, kv, ws, obs, constrain)
    return 0, nadj


@njit(cache=True)
def kinematic_segment(theta, tx, ty, max_steps, links, lo, hi, ratchet, engaged, W, bitmap, counts, tables,
                      fp, ip, kv, rng, ws, obs, acc, inv_q, C):
    """Run one path segment on a kinematic plant (joint stops, ratchet). ``theta`` is updated in
    place. Returns (completed, steps_taken)."""
    xd, xt, addr, act, y, trial, pts, jac, work, dth, ddj, prev_x, kloc = ws
    n = theta.shape[0]
    cmd = np.empty(n)
    theta1 = np.empty(n)
    acura = fp[F_ACURA]
    steps = 0
    while steps < max_steps:
        hx, hy = fk(theta, links)
        rx = tx - hx
        ry = ty - hy
        dist = np.sqrt(rx * rx + ry * ry)
        if dist <= acura:
            return True, steps
        steps += 1
        status, src = plan_step(theta, hx, hy, tx, ty, links, lo, hi, W, bitmap, counts, tables, fp, ip, kv, rng, ws, cmd, acc)
        if status != STATUS_OK:
            acc[A_NOMOVE] += 1.0
            continue
        clamp_joints(cmd, lo, hi, theta1)
        h1x, h1y = fk(theta1, links)
        code, nadj = train_step(theta, hx, hy, theta1, h1x, h1y, rx / dist, ry / dist, tx, ty, W, bitmap, counts,
                                tables, fp, ip, kv, ws, obs, links)
        count_code(acc, code)
        if obs[0][1] > 0:
            accumulate_obstacles(acc, clearance(theta1, links, pts, obs), nadj)
        for i in range(n):
            dth[i] = theta1[i] - theta[i]
        accumulate_step(acc, theta1, dth, h1x - hx, h1y - hy, rx / dist, ry / dist, src == SOURCE_HEURISTIC, kv, xd,
                        prev_x, inv_q, C)
        for i in range(n):
            theta[i] = theta1[i]
        if ratchet:
            engaged[0] = ratchet_update(theta, lo, hi, engaged[0])
    hx, hy = fk(theta, links)
    return np.sqrt((tx - hx) ** 2 + (ty - hy) ** 2) <= acura, steps


@dataclass
class Proposal:
    command: np.ndarray   # commanded posture (rad), joint stops applied
    ok: bool              # False: no acceptable move was found (hold posture)
    heuristic: bool       # the move came from a heuristic, not from the LTM
    direction: np.ndarray  # desired unit hand direction of this step


class ArtformsPlanner:
    """The planner for one arm. The LTM is a :class:`CMAC`; metrics accumulate per segment."""

    def __init__(self, cfg: Config, ltm: CMAC | None = None):
        self.cfg = cfg
        n = cfg.n
        self.arm = PlanarArm(np.asarray(cfg["linkages"]), np.radians(cfg["min_joints_deg"]),
                             np.radians(cfg["max_joints_deg"]), ratchet=bool(cfg["ratchet"]))
        want = ltm_config(cfg)
        if ltm is not None and ltm.config != want:
            raise MemoryFileError(f"the memory given was made for {ltm.config}, the configuration needs {want}")
        self.ltm = ltm if ltm is not None else CMAC(want)
        self.kv = np.asarray(cfg["kv"], dtype=np.float64)
        self.fp, self.ip = parameter_arrays(cfg)
        self.rng = make_state(cfg["seed"])
        self.ws = Workspace(n, cfg["general"])
        self._ws = self.ws.as_tuple()
        self.acc = new_accumulator()
        self._inv_q = 1.0 / np.asarray(self.ltm.config.quantization)
        self._engaged = np.zeros(1, dtype=np.bool_)
        self._cmd = np.zeros(n)
        self.home = np.radians(np.asarray(cfg["home_posture_deg"], dtype=np.float64))
        self.segment_start: np.ndarray | None = None
        self.segment_target: np.ndarray | None = None
        self.total_steps = 0
        self._init_obstacle_layer(cfg)

    # -- obstacle layer (section 5.3) ---------------------------------------------------------
    def _init_obstacle_layer(self, cfg: Config) -> None:
        n, C = cfg.n, cfg["general"]
        rq = cfg["retina_quantization"]
        self.retina = CMAC(CMACConfig(input_dims=2, output_dims=1, quantization=(rq, rq),
                                      generalization=cfg["retina_general"], memory_size=cfg["retina_memsize"],
                                      seed=cfg["cmac_seed"] + 1))
        kc = ltm_config(cfg)
        self.kcmac = CMAC(CMACConfig(input_dims=kc.input_dims, output_dims=n - 1, quantization=kc.quantization,
                                     generalization=kc.generalization, memory_size=kc.memory_size, field=kc.field,
                                     hashing=kc.hashing, seed=cfg["cmac_seed"] + 2))
        self._obs_state = np.zeros(2, dtype=np.int64)
        self._obs_fp = np.array([cfg["retina_threshold"], cfg["k_gain"]])
        self._obs_centers = np.zeros((MAX_OBSTACLES, 3))
        Cr = cfg["retina_general"]
        self._obs = (self._obs_state, self.retina.weights, self.retina.bitmap, self.retina.tables, self.kcmac.weights,
                     self.kcmac.bitmap, self.kcmac.counts, self.kcmac.tables, self._obs_fp, self._obs_centers,
                     np.zeros(Cr, dtype=np.int64), np.zeros(Cr), np.zeros(1), np.zeros(C, dtype=np.int64),
                     np.zeros(C), np.zeros(n - 1), np.zeros(n - 1))
        for ob in cfg["obstacles"]:  # known for the clearance metric; the retina sees them when presented
            self._register_obstacle(np.asarray(ob, dtype=np.float64), cfg["obstacle_radius"])

    def _register_obstacle(self, p: np.ndarray, radius: float) -> None:
        k = int(self._obs_state[1])
        if any(np.allclose(self._obs_centers[i, :2], p) for i in range(k)) or k >= MAX_OBSTACLES:
            return
        self._obs_centers[k] = (p[0], p[1], radius)
        self._obs_state[1] = k + 1

    @property
    def obstacles(self) -> np.ndarray:
        """Presented obstacles as rows (x, y, radius)."""
        return self._obs_centers[: self._obs_state[1]].copy()

    def add_obstacle(self, point: object, radius: float | None = None) -> None:
        """Present an exterior obstacle: train the retina (R-CMAC) to 1.0 there with eta = 1."""
        p = np.asarray(point, dtype=np.float64).reshape(-1)[:2]
        if p.shape[0] != 2 or not np.all(np.isfinite(p)):
            raise TargetError(f"obstacle must be a finite (x, y), got {point!r}")
        self.retina.learn(p, [1.0], eta=1.0)
        self._register_obstacle(p, self.cfg["obstacle_radius"] if radius is None else float(radius))
        self._obs_state[0] = 1

    def touch(self, point: object) -> None:
        """A contact reported by the arm's touch sheath (section 5.3.2.1): mark it on the retina."""
        p = np.asarray(point, dtype=np.float64).reshape(-1)[:2]
        if p.shape[0] != 2 or not np.all(np.isfinite(p)):
            raise TargetError(f"contact point must be a finite (x, y), got {point!r}")
        self.retina.learn(p, [1.0], eta=1.0)
        self._obs_state[0] = 1

    def clear_obstacles(self) -> None:
        """Forget the retina (a short-term memory); the learned K field stays in the K-CMAC."""
        self.retina.clear()
        self._obs_state[0] = 0

    def local_k(self, theta: object, direction: object) -> np.ndarray:
        """The K vector the postural step uses at context (direction, theta)."""
        x = np.concatenate([np.asarray(direction, dtype=np.float64)[:2], self.check_posture(theta)])
        out = np.zeros(self.num_joints - 1)
        local_k(self._obs, x, self.kv, out)
        return out

    def clearance(self, theta: object) -> float:
        """Smallest distance from a link to a presented obstacle's surface (inf without obstacles)."""
        return float(clearance(self.check_posture(theta), self.arm.links, self.ws.pts, self._obs))

    # -- input validation ---------------------------------------------------------------
    @property
    def num_joints(self) -> int:
        return self.cfg.n

    def check_posture(self, theta: object, what: str = "posture") -> np.ndarray:
        arr = np.asarray(theta, dtype=np.float64).reshape(-1)
        if arr.shape[0] != self.num_joints:
            raise JointStateError(f"{what} has {arr.shape[0]} joints, the arm has {self.num_joints}")
        if not np.all(np.isfinite(arr)):
            raise JointStateError(f"{what} is not finite: {arr}")
        return arr

    def check_target(self, target: object) -> np.ndarray:
        t = np.asarray(target, dtype=np.float64).reshape(-1)[:2]
        if t.shape[0] != 2 or not np.all(np.isfinite(t)):
            raise TargetError(f"target must be a finite (x, y), got {target!r}")
        if not self.arm.reachable(t):
            raise TargetError(f"target ({t[0]:.3f}, {t[1]:.3f}) is out of reach: no posture within the joint stops "
                              f"puts the hand there (PlanarArm.reachable)")
        return t

    # -- segments -------------------------------------------------------------------------
    def begin_segment(self, hand: object, target: object) -> None:
        self.segment_target = self.check_target(target)
        self.segment_start = np.asarray(hand, dtype=np.float64).reshape(-1)[:2].copy()
        reset_accumulator(self.acc)
        set_segment_line(self.acc, self.segment_start, self.segment_target)

    def end_segment(self, completed: bool, *, segment: int, target_index: int, wall_time_s: float) -> SegmentMetrics:
        if self.segment_start is None or self.segment_target is None:
            raise RuntimeError("end_segment() without begin_segment()")
        pathlength = float(np.hypot(*(self.segment_target - self.segment_start)))
        return SegmentMetrics.from_accumulator(
            self.acc, segment=segment, target_index=target_index, target=self.segment_target, completed=completed,
            pathlength=pathlength, memory_vectors=self.ltm.memory_vectors(),
            memory_fraction=self.ltm.memory_fraction(), wall_time_s=wall_time_s)

    def reached(self, hand: object) -> bool:
        assert self.segment_target is not None
        return float(np.hypot(*(np.asarray(hand)[:2] - self.segment_target))) <= self.cfg["acura"]

    # -- one step around an external plant (ROS) ----------------------------------------
    def propose(self, theta: object, hand: object, target: object | None = None) -> Proposal:
        th = self.check_posture(theta)
        tgt = self.segment_target if target is None else self.check_target(target)
        if tgt is None:
            raise TargetError("no target: call begin_segment() or pass a target")
        h = np.asarray(hand, dtype=np.float64).reshape(-1)[:2]
        if not np.all(np.isfinite(h)):
            raise JointStateError(f"hand position is not finite: {h}")
        status, src = plan_step(th, float(h[0]), float(h[1]), float(tgt[0]), float(tgt[1]), self.arm.links,
                                self.arm.min_joints, self.arm.max_joints, self.ltm.weights, self.ltm.bitmap,
                                self.ltm.counts, self.ltm.tables, self.fp, self.ip, self.kv, self.rng, self._ws, self._cmd,
                                self.acc)
        if status != STATUS_OK:
            self.acc[A_NOMOVE] += 1.0
        return Proposal(command=self._cmd.copy() if status == STATUS_OK else th.copy(), ok=status == STATUS_OK,
                        heuristic=src == SOURCE_HEURISTIC, direction=self.ws.xd[:2].copy())

    def observe(self, theta0: object, hand0: object, theta1: object, hand1: object, proposal: Proposal,
                target: object | None = None) -> int:
        """Train on what the arm actually did after ``proposal`` and add the step's metrics."""
        t0 = self.check_posture(theta0, "posture before the step")
        t1 = self.check_posture(theta1, "posture after the step")
        h0 = np.asarray(hand0, dtype=np.float64)[:2]
        h1 = np.asarray(hand1, dtype=np.float64)[:2]
        tgt = self.segment_target if target is None else np.asarray(target, dtype=np.float64)[:2]
        assert tgt is not None
        d = proposal.direction
        xd = np.concatenate([d, t0])
        code, nadj = train_step(t0, h0[0], h0[1], t1, h1[0], h1[1], d[0], d[1], tgt[0], tgt[1], self.ltm.weights,
                                self.ltm.bitmap, self.ltm.counts, self.ltm.tables, self.fp, self.ip, self.kv, self._ws,
                                self._obs, self.arm.links)
        count_code(self.acc, code)
        if self._obs_state[1] > 0:
            accumulate_obstacles(self.acc, clearance(t1, self.arm.links, self.ws.pts, self._obs), nadj)
        accumulate_step(self.acc, t1, t1 - t0, h1[0] - h0[0], h1[1] - h0[1], d[0], d[1], proposal.heuristic, self.kv,
                        xd, self.ws.prev_x, self._inv_q, self.cfg["general"])
        self.arm.update_ratchet(t1)
        self.total_steps += 1
        return int(code)

    def train_exemplar(self, theta0: np.ndarray, hand0: np.ndarray, theta1: np.ndarray, hand1: np.ndarray) -> int:
        """Playback training (§4.8.10.1): direct inverse + postural step from a recorded move."""
        far = np.asarray(hand1, dtype=np.float64)[:2] + 1e9  # no CloseEnough() skip in playback
        code, _ = train_step(np.asarray(theta0, dtype=np.float64), hand0[0], hand0[1],
                             np.asarray(theta1, dtype=np.float64), hand1[0], hand1[1], 0.0, 0.0, far[0], far[1],
                             self.ltm.weights, self.ltm.bitmap, self.ltm.counts, self.ltm.tables, self.fp,
                             self._playback_ip(), self.kv, self._ws, self._obs, self.arm.links)
        return int(code)

    def _playback_ip(self) -> np.ndarray:
        ip = self.ip.copy()
        ip[I_TEACHER] = 0
        return ip

    # -- fused in-process segment on a kinematic plant -----------------------------------
    def run_kinematic_segment(self, theta: np.ndarray, target: object, max_steps: int | None = None) -> tuple[bool, int]:
        """Run a whole segment on the built-in kinematic plant; ``theta`` is updated in place."""
        tgt = self.segment_target if target is None else self.check_target(target)
        assert tgt is not None
        self._engaged[0] = self.arm.ratchet_engaged
        done, steps = kinematic_segment(theta, float(tgt[0]), float(tgt[1]),
                                        int(max_steps or self.cfg["max_steps_per_segment"]), self.arm.links,
                                        self.arm.min_joints, self.arm.max_joints, bool(self.cfg["ratchet"]),
                                        self._engaged, self.ltm.weights, self.ltm.bitmap, self.ltm.counts,
                                        self.ltm.tables, self.fp, self.ip, self.kv, self.rng, self._ws, self._obs,
                                        self.acc, self._inv_q, self.cfg["general"])
        self.arm.ratchet_engaged = bool(self._engaged[0])
        self.total_steps += int(steps)
        return bool(done), int(steps)

    # -- persistence ---------------------------------------------------------------------------
    @staticmethod
    def k_field_path(memory_path: str | Path) -> Path:
        """Where the K-CMAC (the learned constraint field) is kept beside an LTM file."""
        p = Path(memory_path)
        return p.with_name(p.stem + ".kfield" + p.suffix)

    def save_memory(self, path: str | Path, metadata: dict | None = None) -> Path:
        """Atomically save the LTM to ``path`` and, once obstacles have shaped it, the K-CMAC
        beside it (``k_field_path``); the retina is a short-term memory and is not saved."""
        out = self.ltm.save(path, metadata=metadata)
        if self.kcmac.memory_vectors() > 0:
            self.kcmac.save(self.k_field_path(path), metadata=metadata)
        return out

    @classmethod
    def from_memory(cls, cfg: Config, path: str | Path) -> "ArtformsPlanner":
        """A planner whose LTM (and K field, if saved) come from ``path``; MemoryFileError when a
        file is corrupt or was made for another configuration."""
        planner = cls(cfg, ltm=CMAC.load(path, expect=ltm_config(cfg)))
        kpath = cls.k_field_path(path)
        if kpath.is_file():
            k = CMAC.load(kpath, expect=planner.kcmac.config)
            planner.kcmac.weights[:], planner.kcmac.counts[:] = k.weights, k.counts
        return planner

    def local_experience(self, theta: np.ndarray, direction: np.ndarray) -> float:
        """Training level of the LTM around (direction, theta): mean update count of its cells."""
        return self.ltm.experience(np.concatenate([np.asarray(direction, dtype=np.float64)[:2],
                                                   np.asarray(theta, dtype=np.float64)]))
