"""ArtformsPlanner: the ARTISTS / ARTFORMS-2 per-step loop (§2.4.3, §3.2, §4.1, Fig. 4.1,
Appendix F parts III, VII, VIII). Pure python + numpy + numba; no ROS.

One planning step (``_plan_step``):
 1. context: posture theta and unit direction d from hand to target: CMAC input (d, theta); with
    ``line_lookahead`` > 0 from hand to the point that far ahead on the segment's straight line
    (``_aim_point``: a hand that left the line is steered back onto it).
 2. recall dtheta from the LTM. If sum |dtheta| < n * agc_threshold at a context that is not
    experienced (below) the memory has nothing here (code 9): go to 5.
 3. AGC: scale dtheta until the predicted hand step is within [agc_low, agc_high] (code 10 if
    it cannot). At a well-trained context (its cells updated ``agc_trust_count`` times on
    average) the gain is bounded by ``agc_max_gain_ltm``.
 4. training critic: accept when the predicted step lies in the allowed cone (else code 11).
 5. heuristics: the configured generator (Berkinblitt by default) for the first suggestion, the
    fallback generator (random flailing) after that, each carrying eq. 4.7's postural step
    projected into the hand's null space (``heuristic_posture``); each suggestion AGC-scaled and
    judged by the heuristic critic (codes 4, 5, 6, 8); ``heuristic_tries`` suggestions at most
    (code 7), then one more round with the cone widened to ``escape_phi_90_deg`` (code 13).
Then the plant executes the move and ``_train_step`` learns what it actually did:
 6. direct inverse step: learn dtheta_observed at the observed context (teacher 0), the desired
    context (1) or both (2) -- code 1 for no joint motion, 2 for no hand motion;
 7. postural step (constraints = 5): recall at the same context, add eq. 4.7's delta_theta
    taken at the posture the recalled move leads to (``postural_target: end``; the seed takes
    it at the context posture, ``start``), with ``postural_projection`` ranked under the hand
    (projected into its null space over the joints the stops leave free), learn again (skipped
    on the step that reaches the target: the seed's CloseEnough()).
docs/learning.md says why steps 3, 5 and 7 differ from the seed: long runs and untuned arms.

ARTFORMS-1's layers (core/artforms1.py, docs/artforms1.md; off unless ``dontinhibit`` /
``dontrepel`` is false): the repeller's output is added to the recall of step 2; in step 6 the
inhibitor and the repeller learn first at each training context (SLAP, a link inside a presented
obstacle after the step, trains the inhibitor to 0 and the negated move into the repeller), then
the LTM learns at rate 1 - the inhibitor's output the move plus the repeller's output.

Both are numba kernels; ``_kinematic_segment`` fuses them with a kinematic plant for in-process
experiments, and the ROS node calls ``propose``/``observe`` around the real plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit

from artforms_ros.core.arm import (PlanarArm, check_joints, _clamp_joints, _descend, _fk, _jacobian, _project_null, _project_null_stops,
                  _ratchet_update, reach_starts, _stop_aware_dls, _to_target)
from artforms_ros.core.arrivals import METADATA_KEY as ARRIVAL_KEY, ArrivalGoals, segment_cost
from artforms_ros.core.vias import METADATA_KEY as VIAS_KEY, LineVias, via_cost
from artforms_ros.core.artforms1 import (Artforms1Layers, _inhibit, inhibitor_config, layers_record, _repel, _repel_recall,
                                        repeller_config)
from artforms_ros.core.resolved_rate import DLSScratch, _dls_move
from artforms_ros.core.cmac import CMAC, CMACConfig, _cmac_addresses, _cmac_learn_addr, _cmac_lookup, _cmac_lookup_addr
from artforms_ros.core.config import Config
from artforms_ros.core.constraints import (MAX_OBSTACLES, N_OBS_FP, N_OBS_STATE, OBS_ACTIVE, OBS_COUNT, OFP_K_GAIN, OFP_THRESHOLD,
                          ObstacleLayer, _clearance, _local_k, _obstacle_step, _postural_step, _posture_optimal_step,
                          _residual_sq_sum)
from artforms_ros.core.adaptive_critic import (AdaptiveCritic, confidence_config, critic_record, _fm_learn, _fm_read,
                                              forward_model_config)
from artforms_ros.core.arm import ArmArrays
from artforms_ros.core.critics import (AGC_NO_FIT, AGC_OK, AGC_ZERO, _agc_model, _cone_critic, _critic_accepts,
                                       _model_step, _stop_share_model)
from artforms_ros.core.errors import JointStateError, MemoryFileError, TargetError
from artforms_ros.core.heuristics import _suggest_model
from artforms_ros.core.metrics import (A_CODES, A_NOMOVE, CODE_DETOUR, CODE_ESCAPE, CODE_HEURISTICS_FAILED, CODE_LTM_AGC_FAILED, CODE_LTM_CRITIC,
                      CODE_NO_DATA, CODE_NO_HAND_MOTION, CODE_NO_JOINT_MOTION, CODE_NO_UNIT_STEP, CODE_OK,
                      CODE_JOINT_DOT, CODE_NO_RETRAIN, CODE_OUTSIDE_CONE, CODE_RECONFIGURE, CODE_SETTLE, CODE_SLAP,
                      CODE_ZERO_SUGGESTION, SegmentMetrics, _accumulate_obstacles, _accumulate_step,
                      _count_code, new_accumulator, _reset_accumulator, set_segment_line)
from artforms_ros.core.rng import make_state
from artforms_ros.core.paths import beside_memory

# The kernels' parameter vectors, built from a Config by parameter_arrays(). The one home of
# their indices (module-level ints: numba compiles them as constants).
#
# fp: float64[N_FP]
# | index          | from the configuration                         | unit        |
# |----------------|------------------------------------------------|-------------|
# | F_AGC_THR      | agc_threshold_deg (no data below n * this)     | rad         |
# | F_AGC_LO       | agc_low                                        | step_length |
# | F_AGC_HI       | agc_high                                       | step_length |
# | F_MAX_STEP     | max_step_deg (largest heuristic joint change)  | rad         |
# | F_COS0         | cos(phi_0_deg)                                 | 1           |
# | F_COS90        | cos(phi_90_deg)                                | 1           |
# | F_NOISE        | critic noise half-width sqrt(3 noise (cos0 - cos90)) | 1     |
# | F_ETA          | eta (LTM and K-CMAC learning rate)             | 1           |
# | F_GAIN         | lambda / joint_scale (eq. 4.7's gain)          | 1           |
# | F_ACURA        | acura (target reached within)                  | lu          |
# | F_STEP         | step_length                                    | lu          |
# | F_AGC_MAX      | agc_max_gain                                   | 1           |
# | F_PMAX         | postural_step_max_deg                          | rad         |
# | F_AGC_MAX_LTM  | agc_max_gain_ltm                               | 1           |
# | F_COS_ESC      | cos(escape_phi_90_deg), 2.0 when no escape     | 1           |
# | F_TRUST        | agc_trust_count                                | updates     |
# | F_LOOK         | line_lookahead (0: aim at the target)          | lu          |
# | F_NULL_RATIO   | postural_null_ratio (0: unbounded)             | 1           |
# | F_DETOUR_MU    | detour_damping                                 | 1           |
# | F_GUARD        | line_guard (0: no guard)                       | lu          |
# | F_AGC_RANGE    | agc_max_gain_range (0: off)                    | 1           |
# | F_INH_ETA      | inhibitor_eta (ARTFORMS-1's inhibitor, toward 1) | 1           |
# | F_REP_DECAY    | repeller_decay (ARTFORMS-1's repeller, toward 0) | 1           |
# | F_AC_GAIN      | critic_max_gain with adaptive_critic, else inf  | 1           |
# | F_AC_ETA       | critic_eta (the adaptive critic's forward model)  | 1           |
# | F_CONF_ETA     | confidence_eta (the adaptive critic's confidence) | 1           |
F_AGC_THR = 0
F_AGC_LO = 1
F_AGC_HI = 2
F_MAX_STEP = 3
F_COS0 = 4
F_COS90 = 5
F_NOISE = 6
F_ETA = 7
F_GAIN = 8
F_ACURA = 9
F_STEP = 10
F_AGC_MAX = 11
F_PMAX = 12
F_AGC_MAX_LTM = 13
F_COS_ESC = 14
F_TRUST = 15
F_LOOK = 16
F_NULL_RATIO = 17
F_DETOUR_MU = 18
F_GUARD = 19
F_AGC_RANGE = 20
F_INH_ETA = 21
F_REP_DECAY = 22
F_AC_GAIN = 23
F_AC_ETA = 24
F_CONF_ETA = 25
N_FP = 26
#
# ip: int64[N_IP]
# | index           | from the configuration                              |
# |-----------------|-----------------------------------------------------|
# | I_HMODE         | heuristic_mode (first suggestion)                   |
# | I_FALLBACK      | fallback_heuristic_mode (later suggestions, escape) |
# | I_HTRIES        | heuristic_tries                                     |
# | I_AGC_IT        | agc_iterations                                      |
# | I_TEACHER       | teacher: 0 observed, 1 desired, 2 both, 3 endpoint  |
# | I_CONSTRAINTS   | constraints (0: no postural step)                   |
# | I_TRAIN_CRITIC  | 0 if no_adaptive_critic else 1                      |
# | I_PTARGET       | postural_target: 1 end, 0 start                     |
# | I_HPOSTURE      | heuristic_posture (0/1)                             |
# | I_PNULL         | postural_projection: 0 none, 1 nullspace, 2 graded   |
# | I_STALL         | stall_steps (0: never detour)                       |
# | I_INHIBIT       | 0 if dontinhibit else 1 (ARTFORMS-1's inhibitor)    |
# | I_REPEL         | 0 if dontrepel else 1 (ARTFORMS-1's repeller)       |
# | I_ADAPTIVE      | 1 if adaptive_critic (core/adaptive_critic.py) else 0 |
# | I_RETRAIN       | RETRAIN_ALWAYS; RETRAIN_DOT if not nodot; RETRAIN_NEVER if dontretrain |
# | I_ENDPOINT      | 1 if dontnormalize (endpoint control) else 0        |
I_HMODE = 0
I_FALLBACK = 1
I_HTRIES = 2
I_AGC_IT = 3
I_TEACHER = 4
I_CONSTRAINTS = 5
I_TRAIN_CRITIC = 6
I_PTARGET = 7
I_HPOSTURE = 8
I_PNULL = 9
I_STALL = 10
I_INHIBIT = 11
I_REPEL = 12
I_ADAPTIVE = 13
I_RETRAIN = 14
I_ENDPOINT = 15
N_IP = 16
RETRAIN_ALWAYS = 0   # every step is learned (the seed's ARM.INI: dontretrain 0, nodot 1)
RETRAIN_DOT = 1      # where the LTM has data, only a step whose joint change does not point against it
RETRAIN_NEVER = 2    # only where the LTM has no data (dontretrain)

NO_TARGET = math.inf   # train_step's target when there is none (playback): never within acura
SOURCE_LTM = 0
SOURCE_HEURISTIC = 1
RECONFIGURE_MAX_JOINT = 0.35  # rad: a reconfiguring step turns no joint further (20 deg)
RECONFIGURE_AFTER = 2     # stall_steps times: steps without progress before a segment reconfigures
RECONFIGURE_STARTS = 16   # start postures of the reconfiguring search for a posture on the target
ARRIVAL_RAMP = 1.0        # the postural training heads for an arrival goal over this share of a segment's line
ARRIVAL_GAIN = 0.5        # share of the way to the arrival posture a postural step asks for (_train_at)
ARRIVAL_SETTLE = 20      # posture-optimal steps of no hand motion on a candidate start posture (arrival_search)
SETTLE_MAX_JOINT = 0.035  # rad: a settling step (settle_move) turns no joint further (2 deg)
SETTLE_CORRECTIONS = 3    # least-squares corrections holding the hand on its point after a settling step
SETTLE_DAMPING = 1e-6     # their damping, in units of the arm's reach squared
SETTLE_REACHED = 0.0175   # rad RMS per joint: a settling segment is in its goal within this (1 deg)
SETTLE_PROGRESS = 1e-5    # rad RMS: a settling step that comes no nearer the goal than this ends the settling
VIA_OFFSETS = (0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3)   # a via's distance off its line, in line lengths (via_search)
VIA_FRACTIONS = (0.1, 0.25, 0.4, 0.5, 0.6, 0.75, 0.9)   # and where along it
VIA_BISECTIONS = 4        # halvings of the offset between two levels that find the least one that still works
VIA_NOT_NEEDED = 0        # via_search: the straight line is followed on the model
VIA_FOUND = 1             # a via found
VIA_NOT_FOUND = 2         # none of the points tried
GUARD_EXCURSIONS = 2      # the line guard brings the hand back this often per segment at most (guard_line)
DETOUR_LIMIT_GAIN = 1.0   # the detour's pull toward mid-range (rad per step at a stop; baseline.dls_move)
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


def ltm_gain_bound(n: int) -> float:
    """The default bound on the AGC gain of a well-trained LTM recall, max(1.5, 1 + 6 / (n - 1)):
    an arm of n joints has n - 2 null-space directions that an amplified recall amplifies too
    (measured on the generated suite, docs/learning.md: 4 suits 3-7 joints, 1.5 suits 9-20; below
    1.5 the routine shortfall of a well-aimed recall on 20 joints, 0.70-0.75 of a unit step, was
    refused and left to the heuristics)."""
    return max(1.5, 1.0 + 6.0 / (n - 1))


def parameter_arrays(cfg: Config) -> tuple[np.ndarray, np.ndarray]:
    """The kernels' (fp, ip) vectors of a configuration (index table above)."""
    cos0 = math.cos(math.radians(cfg["phi_0_deg"]))
    cos90 = math.cos(math.radians(cfg["phi_90_deg"]))
    noise_amp = math.sqrt(3.0 * cfg["noise"] * max(cos0 - cos90, 0.0))  # uniform: var = a^2 / 3
    fp = np.zeros(N_FP)
    fp[F_PMAX] = math.radians(cfg["postural_step_max_deg"])
    fp[F_AGC_MAX] = cfg["agc_max_gain"]
    fp[F_AGC_MAX_LTM] = cfg["agc_max_gain_ltm"] if cfg["agc_max_gain_ltm"] > 0 else ltm_gain_bound(cfg.n)
    fp[F_TRUST] = cfg["agc_trust_count"]
    fp[F_LOOK] = cfg["line_lookahead"]
    fp[F_NULL_RATIO] = cfg["postural_null_ratio"]
    fp[F_DETOUR_MU] = cfg["detour_damping"]
    fp[F_GUARD] = cfg["line_guard"]
    fp[F_AGC_RANGE] = cfg["agc_max_gain_range"]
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
    fp[F_INH_ETA] = cfg["inhibitor_eta"]
    fp[F_REP_DECAY] = cfg["repeller_decay"]
    fp[F_AC_GAIN] = cfg["critic_max_gain"] if cfg["adaptive_critic"] else math.inf
    fp[F_AC_ETA] = cfg["critic_eta"]
    fp[F_CONF_ETA] = cfg["confidence_eta"]
    ip = np.zeros(N_IP, dtype=np.int64)
    ip[I_HMODE] = cfg["heuristic_mode"]
    ip[I_FALLBACK] = cfg["fallback_heuristic_mode"]
    ip[I_HTRIES] = cfg["heuristic_tries"]
    ip[I_AGC_IT] = cfg["agc_iterations"]
    ip[I_TEACHER] = cfg["teacher"]
    ip[I_CONSTRAINTS] = cfg["constraints"]
    ip[I_TRAIN_CRITIC] = 0 if cfg["no_adaptive_critic"] else 1
    ip[I_PTARGET] = 1 if cfg["postural_target"] == "end" else 0
    ip[I_HPOSTURE] = 1 if cfg["heuristic_posture"] else 0
    ip[I_PNULL] = {"none": 0, "nullspace": 1, "graded": 2}[cfg["postural_projection"]]
    ip[I_STALL] = cfg["stall_steps"]
    ip[I_INHIBIT] = 0 if cfg["dontinhibit"] else 1
    ip[I_REPEL] = 0 if cfg["dontrepel"] else 1
    ip[I_ADAPTIVE] = 1 if cfg["adaptive_critic"] else 0
    ip[I_RETRAIN] = RETRAIN_NEVER if cfg["dontretrain"] else (RETRAIN_ALWAYS if cfg["nodot"] else RETRAIN_DOT)
    ip[I_ENDPOINT] = 1 if cfg["dontnormalize"] else 0
    return fp, ip


class Workspace(NamedTuple):
    """Scratch arrays of the kernels for an ``n``-joint arm and an LTM of ``C`` layers (allocated
    once per planner by :meth:`allocate`; the kernels take it as it is)."""

    xd: np.ndarray       # float64[n+2]: desired context of the current step (direction, posture)
    xt: np.ndarray       # float64[n+2]: training context
    addr: np.ndarray     # int64[C]: LTM addresses
    act: np.ndarray      # float64[C]: LTM activations
    y: np.ndarray        # float64[n]: recalled / suggested move (rad)
    trial: np.ndarray    # float64[n]: predicted posture (rad)
    pts: np.ndarray      # float64[n+1, 2]: joint positions (lu)
    jac: np.ndarray      # float64[2, n]: hand Jacobian (lu / rad)
    work: np.ndarray     # float64[n]: CMAC learning scratch
    dth: np.ndarray      # float64[n]: executed joint change (rad)
    ddj: np.ndarray      # float64[n]: postural step (rad)
    prev_x: np.ndarray   # float64[n+2]: the previous step's context (slew rate)
    kloc: np.ndarray     # float64[n-1]: the local K vector near obstacles
    orig: np.ndarray     # float64[n]: projection scratch
    frozen: np.ndarray   # bool[n]: joints held at a stop by the projection
    prog: np.ndarray     # float64[5]: the segment's progress (reset_progress at a segment's start): nearest
                         # distance to the target so far (lu), steps since it last shrank; the line
                         # guard (guard_line): 1 this step detours, 0 not, -1 released; its least
                         # distance off the line (lu) and steps since that shrank; its excursions;
                         # 1 once the segment reconfigures (reconfigure_step)
    kkt: np.ndarray      # float64[n+2, n+2]: posture_optimal_step's system
    rhs: np.ndarray      # float64[n+2]: its right-hand side
    goal: np.ndarray     # float64[n]: the posture on the target a reconfiguring segment moves to (rad)
    arrive: np.ndarray   # float64[n+1]: the segment's arrival posture (rad) in [1:], set by the planner at
                         # the segment's start; [0] the distance from the target (lu) at which the
                         # postural training starts to head for it, 0: none (train_step)
    starts: np.ndarray   # float64[RECONFIGURE_STARTS, n]: start postures of its search (the stop box's
                         # centre and a Halton sequence in it, arm.reach_starts; set by the planner)
    inv_q: np.ndarray    # float64[n+2]: 1 / the LTM's quantization (the slew rate; set by the planner)
    stm: np.ndarray      # float64[n]: the repeller's output at the step's desired context (rad; plan_step sets it
                         # with the repeller on, ltm_step adds it to the LTM's recall)
    exemplar: np.ndarray  # float64[n]: the LTM's training exemplar of a step (train_step: the move, plus the
                          # repeller's output with the repeller on)
    dls: DLSScratch      # the stall detour's DLS move: pts, jac, frozen, ddj above and orig as its proj
                         # (the same arrays), dth its own

    @classmethod
    def allocate(cls, n: int, C: int) -> "Workspace":
        pts, jac, ddj, orig, frozen = np.zeros((n + 1, 2)), np.zeros((2, n)), np.zeros(n), np.zeros(n), np.zeros(n, dtype=np.bool_)
        return cls(xd=np.zeros(n + 2), xt=np.zeros(n + 2), addr=np.zeros(C, dtype=np.int64), act=np.zeros(C),
                   y=np.zeros(n), trial=np.zeros(n), pts=pts, jac=jac, work=np.zeros(n), dth=np.zeros(n), ddj=ddj,
                   prev_x=np.zeros(n + 2), kloc=np.zeros(n - 1), orig=orig, frozen=frozen,
                   prog=np.array([np.inf, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), kkt=np.zeros((n + 2, n + 2)), rhs=np.zeros(n + 2),
                   goal=np.zeros(n), arrive=np.zeros(n + 1), starts=np.zeros((RECONFIGURE_STARTS, n)), inv_q=np.ones(n + 2),
                   stm=np.zeros(n), exemplar=np.zeros(n),
                   dls=DLSScratch(pts=pts, jac=jac, frozen=frozen, ddj=ddj, proj=orig, dth=np.zeros(n)))


@njit(cache=True)
def _aim_point(sx, sy, tx, ty, hx, hy, look):
    """Where a step aims: with ``look`` > 0 the point ``look`` lu ahead of the hand's foot on the
    straight line from the segment's start (sx, sy) to the target (tx, ty), the target itself once
    that is nearer (pure pursuit: a hand off the line is steered back onto it); with ``look`` <= 0
    the target (the seed). Returns (x, y) in lu.

    sx, sy          float          the segment's line starts here (lu)
    tx, ty          float          target (lu)
    hx, hy          float          the hand (lu)
    look            float          line_lookahead (lu)
    """
    if look <= 0.0:
        return tx, ty
    ux = tx - sx
    uy = ty - sy
    L = np.sqrt(ux * ux + uy * uy)
    if L <= 1e-12:
        return tx, ty
    ux /= L
    uy /= L
    a = (hx - sx) * ux + (hy - sy) * uy + look
    if a >= L:
        return tx, ty
    a = max(a, 0.0)
    return sx + a * ux, sy + a * uy


@njit(cache=True)
def _reset_progress(prog):
    """A new segment: no distance seen yet.

    prog            float64[7]     the segment's progress (Workspace.prog)
    """
    for i in range(prog.shape[0]):
        prog[i] = 0.0
    prog[0] = np.inf


@njit(cache=True)
def _note_progress(prog, dist, step, stall):
    """Count a step that starts ``dist`` lu from the target; returns True when the segment is
    stalled: ``stall`` > 0 steps have passed since the distance last fell below its least value
    by a tenth of ``step``. A stalled segment stays so until the hand is nearer than ever before
    in the segment (by that tenth of a step); then the LTM leads again.

    prog            float64[7]     the segment's progress (Workspace.prog), updated
    dist            float          the hand's distance from the target at this step (lu)
    step            float          the unit hand step (lu)
    stall           int            stall_steps (0: never stalled)
    """
    if dist < prog[0] - 0.1 * step or not np.isfinite(prog[0]):
        prog[0] = dist
        prog[1] = 0.0
    else:
        prog[1] += 1.0
    return _stalled(prog, stall)


@njit(cache=True)
def _stalled(prog, stall):
    """Whether the segment of ``prog`` (note_progress) is stalled: ``stall`` > 0 steps without progress."""
    return stall > 0 and prog[1] >= stall


@njit(cache=True)
def _reconfigure_step(theta, tx, ty, arm, fp, ws, y):
    """A step of a reconfiguring segment into ``y``: on its first call (``ws.prog[6]`` = 0) the
    posture nearest ``theta`` (in joint space) found to put the hand on the target (tx, ty) within
    a tenth of acura, by projected descent from ``theta`` and from ``ws.starts``, goes to
    ``ws.goal`` and ``ws.prog[6]`` to 1; then each call moves straight toward it by at most
    RECONFIGURE_MAX_JOINT rad per joint and about one hand step. Returns False when no such
    posture was found or the goal is reached (the caller goes on as without).

    theta           float64[n]     posture (rad)
    tx, ty          float          target (lu)
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    fp              float64[N_FP]  parameters (index table above)
    ws              Workspace      its goal, starts, prog[6] and scratch
    y               float64[n]     out: the step (rad)
    """
    links, lo, hi = arm.links, arm.lo, arm.hi
    n = theta.shape[0]
    step = fp[F_STEP]
    if ws.prog[6] == 0.0:
        tol = 0.1 * fp[F_ACURA]
        best = np.inf
        th = np.empty(n)
        for k in range(ws.starts.shape[0] + 1):
            for i in range(n):
                th[i] = theta[i] if k == 0 else min(max(ws.starts[k - 1, i], lo[i]), hi[i])
            err = _descend(th, tx, ty, links, lo, hi, 200, tol, ws.pts, ws.jac, ws.frozen)
            if err <= tol:
                d = 0.0
                for i in range(n):
                    d += (th[i] - theta[i]) ** 2
                if d < best:
                    best = d
                    for i in range(n):
                        ws.goal[i] = th[i]
        if not np.isfinite(best):
            return False
        ws.prog[6] = 1.0
    big = 0.0
    for i in range(n):
        y[i] = ws.goal[i] - theta[i]
        big = max(big, abs(y[i]))
    if big <= 1e-9:
        return False
    a = min(1.0, RECONFIGURE_MAX_JOINT / big)
    hx, hy = _fk(theta, links)
    for _ in range(8):
        for i in range(n):
            ws.trial[i] = theta[i] + a * y[i]
        px, py = _fk(ws.trial, links)
        if np.sqrt((px - hx) ** 2 + (py - hy) ** 2) <= 1.5 * step:
            break
        a *= 0.5
    for i in range(n):
        y[i] *= a
    return True


@njit(cache=True)
def _detour_move(theta, arm, ex, ey, kv, fp, ws, y):
    """The stall detour's joint move for the hand step (ex, ey) lu at ``theta``, into ``y``: the
    comparator's (resolved_rate.dls_move, its null-space pulls bounded as a stored move's are).

    theta           float64[n]     posture (rad)
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    ex, ey          float          the hand step (lu)
    kv              float64[n-1]   the K vector of eq. 4.7
    fp              float64[N_FP]  parameters (index table above)
    ws              Workspace      scratch (its DLSScratch)
    y               float64[n]     out: the joint move (rad)
    """
    step = fp[F_STEP]
    _dls_move(theta, arm, ex, ey, 0.25 * step * step, kv, fp[F_GAIN], DETOUR_LIMIT_GAIN, ws.dls, y)
    if fp[F_NULL_RATIO] > 0.0:
        _bound_null_motion(theta, arm.links, y, fp[F_NULL_RATIO], ws)


@njit(cache=True)
def _guard_move(theta, arm, ex, ey, kv, fp, ws, y):
    """The line guard's joint move for the hand step (ex, ey) lu at ``theta``, into ``y``: the
    posture-optimal step (constraints.posture_optimal_step) with detour_damping > 0, else the stall
    detour's move.

    theta           float64[n]     posture (rad)
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    ex, ey          float          the hand step (lu)
    kv              float64[n-1]   the K vector of eq. 4.7
    fp              float64[N_FP]  parameters (index table above)
    ws              Workspace      scratch
    y               float64[n]     out: the joint move (rad)
    """
    links, lo, hi = arm.links, arm.lo, arm.hi
    if fp[F_DETOUR_MU] > 0.0:
        _jacobian(theta, links, ws.pts, ws.jac)
        _posture_optimal_step(theta, ws.jac, lo, hi, ex, ey, kv, fp[F_DETOUR_MU], ws.kkt, ws.rhs, ws.frozen, y)
    else:
        _detour_move(theta, arm, ex, ey, kv, fp, ws, y)


@njit(cache=True)
def _route_cost(theta, arm, sx, sy, tx, ty, kv, fp, stall, ws):
    """route (below) from a copy of ``theta``, the guard's move to within acura of the target:
    (held, density).

    theta           float64[n]     posture (rad)
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    sx, sy          float          the line starts here (lu)
    tx, ty          float          target (lu)
    kv              float64[n-1]   the K vector of eq. 4.7
    fp              float64[N_FP]  parameters (index table above)
    stall           int            stall_steps
    ws              Workspace      scratch
    """
    return _route(theta.copy(), arm, sx, sy, tx, ty, fp[F_ACURA], kv, fp, stall, ws, False)


@njit(cache=True)
def _route(th, arm, sx, sy, tx, ty, radius, kv, fp, stall, ws, bounded):
    """The line guard's own move (the posture-optimal step toward the aim point on the line
    (sx, sy) -> (tx, ty), detour_damping), or with ``bounded`` the stall detour's (its posture
    pulls bounded as a stored move's are: the pace at which the LTM's own moves change the
    posture), repeated from ``th`` on the arm's model: returns
    (held, density): held is True when it brings the hand within ``radius`` of the target, at most 4 times as many
    steps as the line and the way back to it are long, giving up after ``stall`` steps without
    coming nearer the target (by a tenth of a step); density is the postural error density of
    the postures it passed (RMS of sqrt(sum f_i^2) over its steps, rad; inf when not held).
    ``th`` ends as the last posture the route passed. ``ws.kkt``, ``ws.rhs``, ``ws.frozen`` are
    scratch.

    th              float64[n]     posture (rad), updated
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    sx, sy          float          the line starts here (lu)
    tx, ty          float          target (lu)
    radius          float          how near the target the hand must come (lu)
    kv              float64[n-1]   the K vector of eq. 4.7
    fp              float64[N_FP]  parameters (index table above)
    stall           int            stall_steps
    ws              Workspace      scratch
    bounded         bool           the stall detour's move, not the guard's
    """
    links, lo, hi = arm.links, arm.lo, arm.hi
    n = th.shape[0]
    d = np.empty(n)
    step = fp[F_STEP]
    hx, hy = _fk(th, links)
    best = np.sqrt((tx - hx) ** 2 + (ty - hy) ** 2)
    limit = int(4.0 * (best + np.sqrt((sx - hx) ** 2 + (sy - hy) ** 2)) / step) + 10
    idle = 0
    acc = 0.0
    taken = 0
    for _ in range(limit):
        dist = np.sqrt((tx - hx) ** 2 + (ty - hy) ** 2)
        if dist <= radius:
            return True, np.sqrt(acc / taken) if taken > 0 else np.sqrt(_residual_sq_sum(th, kv))
        if dist < best - 0.1 * step:
            best = dist
            idle = 0
        else:
            idle += 1
            if stall > 0 and idle >= stall:
                return False, np.inf
        ax, ay = _aim_point(sx, sy, tx, ty, hx, hy, max(fp[F_LOOK], step))
        ex = ax - hx
        ey = ay - hy
        e = np.sqrt(ex * ex + ey * ey)
        if e <= 1e-12:
            return False, np.inf
        s = min(step, e) / e
        if bounded:
            _detour_move(th, arm, s * ex, s * ey, kv, fp, ws, d)
        else:
            _guard_move(th, arm, s * ex, s * ey, kv, fp, ws, d)
        for i in range(n):
            th[i] = min(max(th[i] + d[i], lo[i]), hi[i])
        hx, hy = _fk(th, links)
        acc += _residual_sq_sum(th, kv)
        taken += 1
    return False, np.inf


@njit(cache=True)
def _arrival_search(theta, arm, sx, sy, tx, ty, kv, fp, stall, margin, ws, out):
    """How well the line (sx, sy) -> (tx, ty) can be followed from ``theta`` (its start) and from
    the other postures that put the hand on its start: route_cost from ``theta`` as it is, and
    from each of ``ws.starts`` brought onto (sx, sy) (projected descent, within a tenth of acura)
    and then, the hand held there, ARRIVAL_SETTLE posture-optimal steps of no hand motion (the
    self-motion a null-space controller makes at rest). Of those whose density is below the one
    from ``theta`` by more than ``margin``, the nearest to ``theta`` (joint space) goes to ``out``
    (unchanged when there is none). Returns (the density from ``theta``, that posture's; inf when
    none).

    theta           float64[n]     the posture at the line's start (rad)
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    sx, sy          float          the line starts here (lu)
    tx, ty          float          target (lu)
    kv              float64[n-1]   the K vector of eq. 4.7
    fp              float64[N_FP]  parameters (index table above)
    stall           int            stall_steps
    margin          float          a start posture counts only if its density is below ``theta``'s by
                                   more than this (rad)
    ws              Workspace      its starts; scratch
    out             float64[n]     out: the start posture found (rad)
    """
    links, lo, hi = arm.links, arm.lo, arm.hi
    n = theta.shape[0]
    held, here = _route_cost(theta, arm, sx, sy, tx, ty, kv, fp, stall, ws)
    if not held:
        here = np.inf
    if here <= margin:
        return here, np.inf     # no density is below 0: none can do better by more than margin
    tol = 0.1 * fp[F_ACURA]
    mu = max(fp[F_DETOUR_MU], 1e-3)
    th = np.empty(n)
    d = np.empty(n)
    best = np.inf
    near = np.inf
    for k in range(ws.starts.shape[0]):
        for i in range(n):
            th[i] = min(max(ws.starts[k, i], lo[i]), hi[i])
        if _descend(th, sx, sy, links, lo, hi, 200, tol, ws.pts, ws.jac, ws.frozen) > tol:
            continue
        for _ in range(ARRIVAL_SETTLE):
            hx, hy = _fk(th, links)
            _jacobian(th, links, ws.pts, ws.jac)
            if not _posture_optimal_step(th, ws.jac, lo, hi, sx - hx, sy - hy, kv, mu, ws.kkt, ws.rhs, ws.frozen, d):
                break
            for i in range(n):
                th[i] = min(max(th[i] + d[i], lo[i]), hi[i])
        hx, hy = _fk(th, links)
        if np.sqrt((sx - hx) ** 2 + (sy - hy) ** 2) > fp[F_ACURA]:
            continue
        ok, c = _route_cost(th, arm, sx, sy, tx, ty, kv, fp, stall, ws)
        if not ok or c + margin >= here:
            continue
        dj = 0.0
        for i in range(n):
            dj += (th[i] - theta[i]) ** 2
        if dj < near:
            near = dj
            best = c
            for i in range(n):
                out[i] = th[i]
    return here, best


@njit(cache=True)
def _via_search(theta, arm, sx, sy, tx, ty, corner, kv, fp, stall, limit, ws, out):
    """A via for the line (sx, sy) -> (tx, ty) from ``theta`` (its start; core/vias.py): when
    route (bounded: at the pace of the LTM's own posture changes) does not follow the straight
    line from ``theta``, the points beside it at VIA_FRACTIONS of its length and VIA_OFFSETS of it
    across (either side, those below ``limit`` only), the smallest offset first, each tried as
    route to it and then route from there to the target (via_legs); of the smallest offset at
    which some point's two legs both hold, the one whose legs pass the lowest postural error,
    brought nearer the line by VIA_BISECTIONS halvings toward the level below while it still
    works, goes to ``out`` (x, y, and the offset). Returns VIA_FOUND when one was found,
    VIA_NOT_NEEDED when the straight line is followed, VIA_NOT_FOUND when no point's legs are.

    theta           float64[n]     the posture at the line's start (rad)
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    sx, sy          float          the line starts here (lu)
    tx, ty          float          target (lu)
    corner          float          the first leg hands over to the second this near the via (lu;
                                   ArtformsPlanner._via_corner)
    kv              float64[n-1]   the K vector of eq. 4.7
    fp              float64[N_FP]  parameters (index table above)
    stall           int            stall_steps
    limit           float          only vias nearer the line than this (line lengths)
    ws              Workspace      scratch
    out             float64[3]     out: the via (lu) and its offset (line lengths)
    """
    th = theta.copy()
    if _route(th, arm, sx, sy, tx, ty, fp[F_ACURA], kv, fp, stall, ws, True)[0]:
        return VIA_NOT_NEEDED
    ux = tx - sx
    uy = ty - sy
    L = np.sqrt(ux * ux + uy * uy)
    if L <= 1e-12:
        return VIA_NOT_NEEDED
    best = np.inf
    bf = bs = 0.0
    below = 0.0   # the offset level below the one tried
    for o in VIA_OFFSETS:
        if o >= limit:
            break
        for f in VIA_FRACTIONS:
            for side in (1.0, -1.0):
                c = _via_legs(theta, th, arm, sx, sy, tx, ty, f, o, side, corner, kv, fp, stall, ws)
                if c < best:
                    best, bf, bs = c, f, side
        if np.isfinite(best):
            # the least offset between the level below and this one at which the point still works
            hi = o
            lo = below
            for _ in range(VIA_BISECTIONS):
                mid = 0.5 * (lo + hi)
                if np.isfinite(_via_legs(theta, th, arm, sx, sy, tx, ty, bf, mid, bs, corner, kv, fp, stall, ws)):
                    hi = mid
                else:
                    lo = mid
            out[0] = sx + bf * ux - bs * hi * uy
            out[1] = sy + bf * uy + bs * hi * ux
            out[2] = hi
            return VIA_FOUND
        below = o
    return VIA_NOT_FOUND


@njit(cache=True)
def _via_legs(theta, th, arm, sx, sy, tx, ty, f, o, side, corner, kv, fp, stall, ws):
    """via_search's trial of one point: ``f`` of the way along the line (sx, sy) -> (tx, ty) and
    ``o`` of its length off it on ``side`` (+1: left of the way to the target), the route to it
    from ``theta`` (handing over ``corner`` lu before it) and on from there to the target; returns
    the sum of the two legs' squared postural error densities, inf when either is not held.

    theta           float64[n]     the posture at the line's start (rad)
    th              float64[n]     scratch: the routes' posture
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    sx, sy          float          the line starts here (lu)
    tx, ty          float          target (lu)
    f, o, side      float          where the point is: share of the way, offset (line lengths), side
    corner          float          the first leg ends this near the point (lu)
    kv              float64[n-1]   the K vector of eq. 4.7
    fp              float64[N_FP]  parameters (index table above)
    stall           int            stall_steps
    ws              Workspace      scratch
    """
    ux = tx - sx
    uy = ty - sy
    vx = sx + f * ux - side * o * uy
    vy = sy + f * uy + side * o * ux
    for i in range(th.shape[0]):
        th[i] = theta[i]
    ok, c1 = _route(th, arm, sx, sy, vx, vy, corner, kv, fp, stall, ws, True)
    if not ok:
        return np.inf
    ok, c2 = _route(th, arm, vx, vy, tx, ty, fp[F_ACURA], kv, fp, stall, ws, True)
    return c1 * c1 + c2 * c2 if ok else np.inf


@njit(cache=True)
def _settle_move(theta, goal, px, py, arm, ws, cmd):
    """One step of self-motion toward the posture ``goal`` with the hand held on (px, py): the
    way to the goal projected into the null space of the hand Jacobian over the joints the stops
    leave free (project_null_stops), no joint turned further than SETTLE_MAX_JOINT, then
    SETTLE_CORRECTIONS stop-aware least-squares corrections putting the hand back on the point
    (the drift of the first-order projection). The commanded posture goes to ``cmd``; returns
    its RMS distance from the goal (rad). ``ws.ddj``, ``ws.orig``, ``ws.frozen``, ``ws.pts``,
    ``ws.jac``, ``ws.y`` are scratch.

    theta           float64[n]     posture (rad)
    goal            float64[n]     the posture to move to (rad)
    px, py          float          where the hand is held (lu)
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    ws              Workspace      scratch
    cmd             float64[n]     out: the commanded posture (rad), within the stops
    """
    links, lo, hi = arm.links, arm.lo, arm.hi
    n = theta.shape[0]
    v = ws.ddj
    for i in range(n):
        v[i] = goal[i] - theta[i]
    _jacobian(theta, links, ws.pts, ws.jac)
    _project_null_stops(theta, lo, hi, ws.jac, v, ws.orig, ws.frozen)
    big = 0.0
    for i in range(n):
        big = max(big, abs(v[i]))
    f = 1.0 if big <= SETTLE_MAX_JOINT else SETTLE_MAX_JOINT / big
    for i in range(n):
        cmd[i] = min(max(theta[i] + f * v[i], lo[i]), hi[i])
    mu2 = SETTLE_DAMPING * links.sum() ** 2
    for _ in range(SETTLE_CORRECTIONS):
        hx, hy = _fk(cmd, links)
        _jacobian(cmd, links, ws.pts, ws.jac)
        _stop_aware_dls(cmd, lo, hi, ws.jac, px - hx, py - hy, mu2, ws.frozen, ws.y)
        for i in range(n):
            cmd[i] = min(max(cmd[i] + ws.y[i], lo[i]), hi[i])
    d = 0.0
    for i in range(n):
        d += (cmd[i] - goal[i]) ** 2
    return np.sqrt(d / n)


@njit(cache=True)
def _guard_line(prog, theta, arm, sx, sy, tx, ty, hx, hy, kv, fp, stall, ws):
    """Set ``prog[2]`` to 1 (this step detours back toward the line) when line_guard > 0 and the
    hand (hx, hy) at ``theta`` is farther than line_guard lu from the straight line
    (sx, sy) -> (tx, ty), else to 0. The guard takes over only where its own move can finish the
    segment from there (route_cost, checked once per excursion off the line); it is released for
    the rest of the segment (``prog[2]`` = -1) when it cannot, when the segment stalled
    (note_progress), after GUARD_EXCURSIONS excursions, or after ``stall`` > 0 guarded steps
    without bringing the hand nearer the line (by a tenth of a step): the LTM and the stall detour
    then go on as without the guard.

    prog            float64[7]     the segment's progress (Workspace.prog), updated
    theta           float64[n]     posture (rad)
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    sx, sy          float          the line starts here (lu)
    tx, ty          float          target (lu)
    hx, hy          float          the hand at theta (lu)
    kv              float64[n-1]   the K vector of eq. 4.7
    fp              float64[N_FP]  parameters (index table above)
    stall           int            stall_steps
    ws              Workspace      scratch
    """
    guard = fp[F_GUARD]
    step = fp[F_STEP]
    if guard <= 0.0 or prog[2] < 0.0:
        return
    if _stalled(prog, stall):
        prog[2] = -1.0
        return
    ux = tx - sx
    uy = ty - sy
    L = np.sqrt(ux * ux + uy * uy)
    if L <= 1e-12:
        prog[2] = 0.0
        return
    off = abs((hx - sx) * uy - (hy - sy) * ux) / L
    if off <= guard:
        prog[2] = 0.0
        return
    if prog[2] == 0.0:
        prog[5] += 1.0     # a new excursion
        if prog[5] > GUARD_EXCURSIONS or not _route_cost(theta, arm, sx, sy, tx, ty, kv, fp, stall, ws)[0]:
            prog[2] = -1.0
            return
        prog[3] = off
        prog[4] = 0.0
    elif off < prog[3] - 0.1 * step:
        prog[3] = off
        prog[4] = 0.0
    else:
        prog[4] += 1.0
    prog[2] = 1.0
    if stall > 0 and prog[4] >= stall:
        prog[2] = -1.0


@njit(cache=True)
def _range_agc(theta, hx, hy, arm, step, fp, ip, ws, y, trial):
    """The AGC of a trusted recall (``ws.work``, as recalled) that the bound refuses, on its
    hand-moving part alone: null + g * range (range = J+ J recall at ``theta``, null the rest), g
    rescaled to a unit hand step, at most agc_max_gain_range (critics.agc_part; its first try is
    the recall itself). The bound is there because a gain amplifies the null-space content that is
    trained back with the move; scaling the range part leaves that content as recalled. Writes
    ``trial`` (``y`` = the scaled range part, ``ws.ddj`` = the null part); returns agc's (status, sx, sy).

    theta           float64[n]     posture (rad)
    hx, hy          float          the hand at theta (lu)
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    step            float          the unit hand step (lu)
    fp              float64[N_FP]  parameters (index table above)
    ip              int64[N_IP]    parameters (index table above)
    ws              Workspace      ``ws.work``: the recall; scratch
    y               float64[n]     out: the scaled range part (rad)
    trial           float64[n]     out: the predicted posture (rad)
    """
    links, lo, hi = arm.links, arm.lo, arm.hi
    n = theta.shape[0]
    for i in range(n):
        ws.ddj[i] = ws.work[i]
    _jacobian(theta, links, ws.pts, ws.jac)
    _project_null(ws.jac, ws.ddj)
    for i in range(n):
        y[i] = ws.work[i] - ws.ddj[i]
    return _agc_model(theta, hx, hy, ws.ddj, y, links, ws.jac, False, lo, hi, step, fp[F_AGC_LO], fp[F_AGC_HI],
                     ip[I_AGC_IT] + 1, fp[F_AGC_RANGE], np.inf, trial)


@njit(cache=True)
def _recall_has_data(y, counts, addr, fp):
    """Returns (has data, trusted): whether the LTM's recall ``y`` (at the cells ``addr``) is data
    by the seed's test, its size |y|_1 at least n agc_threshold, or comes from an experienced
    context (``trusted``: its cells trained agc_trust_count times on average, whatever the size:
    a long chain of short links moves its hand a unit step with less than n * agc_threshold of
    joint motion).

    y               float64[n]     the recall (rad)
    counts          int64[M]       the LTM's training counts per cell
    addr            int64[C]       the recall's cells
    fp              float64[N_FP]  parameters (F_AGC_THR, F_TRUST)
    """
    n = y.shape[0]
    s = 0.0
    for i in range(n):
        s += abs(y[i])
    if s <= 0.0:
        return False, False
    exp = 0.0
    for k in range(addr.shape[0]):
        exp += counts[addr[k]]
    trusted = exp >= fp[F_TRUST] * addr.shape[0]
    return s >= n * fp[F_AGC_THR] or trusted, trusted


@njit(cache=True)
def _endpoint_step(theta, hx, hy, y, links, jac, use_jac, lo, hi, limit, trial):
    """Endpoint control's move (dontnormalize): the recall ``y`` taken as recalled, clamped at the
    stops into ``trial``; returns (AGC status, predicted hand step): AGC_ZERO when it moves no
    joint, AGC_NO_FIT when the model predicts a hand step longer than ``limit`` (lu).

    theta, hx, hy   float64[n], float, float  posture (rad) and hand (lu)
    y               float64[n]     the recall (rad)
    links, jac, use_jac            the arm's model, as critics.agc_model
    lo, hi          float64[n]     joint stops (rad)
    limit           float          the longest hand step taken (lu)
    trial           float64[n]     out: the commanded posture (rad)
    """
    moved = False
    for i in range(theta.shape[0]):
        trial[i] = min(max(theta[i] + y[i], lo[i]), hi[i])
        if trial[i] != theta[i]:
            moved = True
    if not moved:
        return AGC_ZERO, 0.0, 0.0
    sx, sy = _model_step(theta, trial, hx, hy, links, jac, use_jac)
    if sx * sx + sy * sy > limit * limit:
        return AGC_NO_FIT, sx, sy
    return AGC_OK, sx, sy


@njit(cache=True)
def _ltm_step(theta, hx, hy, dx, dy, arm, mem, ac, fp, ip, rng, ws, cmd, acc):
    """The LTM's move for hand direction (dx, dy) at ``theta`` (plan_step's arguments): the recall
    at context ``ws.xd`` (plus the repeller's output ``ws.stm`` with ARTFORMS-1's repeller on,
    ``ip[I_REPEL]``), scaled by the AGC to a unit hand step and judged by the training critic
    (both with the analytic forward model, or with ``ip[I_ADAPTIVE]`` the adaptive critic's, read
    at ``theta`` beforehand by adaptive_critic.fm_read).
    Writes ``cmd`` and returns STATUS_OK, or counts why not and returns STATUS_NO_MOVE.

    theta           float64[n]     posture (rad)
    hx, hy          float          the hand at theta (lu)
    dx, dy          float          the desired unit hand direction
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    mem             CMACArrays     the LTM
    ac              AdaptiveCritic  the adaptive critic: ``ac.jac`` and ``ac.sigma`` at theta (read with it on)
    fp              float64[N_FP]  parameters (index table above)
    ip              int64[N_IP]    parameters (index table above)
    rng             uint64[1]      generator state, advanced
    ws              Workspace      ``ws.xd``: the desired context; ``ws.stm``: the repeller's output there
                                   (read with the repeller on); scratch
    cmd             float64[n]     out: the commanded posture (rad)
    acc             float64[ACC_SIZE]  the segment's metrics accumulator (failure codes)
    """
    links, lo, hi = arm.links, arm.lo, arm.hi
    W, bitmap, counts, tables = mem.weights, mem.bitmap, mem.counts, mem.tables
    y, trial = ws.y, ws.trial
    n = theta.shape[0]
    step = fp[F_STEP]
    # ``ac is None`` (the critic off) is pruned at compile time: numba types a record argument on
    # every call, so an off feature is passed as None and costs nothing (docs/architecture.md)
    if ac is None:
        adaptive = False
        jac = ws.jac
        sigma = 0.0
    else:
        adaptive = ip[I_ADAPTIVE] != 0
        jac = ac.jac
        sigma = ac.sigma[0]
    cap = fp[F_AC_GAIN]   # inf with the analytic critic
    _cmac_lookup(W, bitmap, tables, ws.xd, ws.addr, ws.act, y)
    if ip[I_REPEL] != 0:
        # the STM's output is summed into the LTM's forward activation (section 3.3, Fig. 3.2)
        for i in range(n):
            y[i] += ws.stm[i]
    data, trusted = _recall_has_data(y, counts, ws.addr, fp)
    if not data:
        _count_code(acc, CODE_NO_DATA)
        return STATUS_NO_MOVE
    if ip[I_ENDPOINT] != 0:
        # endpoint control: the recall as recalled (the desired context asked for the displacement)
        st, sx, sy = _endpoint_step(theta, hx, hy, y, links, jac, adaptive, lo, hi, fp[F_AGC_HI] * step, trial)
    else:
        # an experienced context whose recall needs a large gain is inconsistent, not merely
        # faint: its gain is bounded by agc_max_gain_ltm, since every executed move is trained
        # back (docs/learning.md)
        gmax = fp[F_AGC_MAX_LTM] if trusted else fp[F_AGC_MAX]
        bounded = gmax < fp[F_AGC_MAX]
        if bounded:
            for i in range(n):
                ws.work[i] = y[i]     # the recall as recalled, for a second try below
        st, sx, sy = _agc_model(theta, hx, hy, y[:0], y, links, jac, adaptive, lo, hi, step, fp[F_AGC_LO], fp[F_AGC_HI],
                                ip[I_AGC_IT], gmax, cap, trial)
        if st == AGC_NO_FIT and bounded:
            # ... unless a joint stop is what makes it short: the bound is on the recall's own
            # shortfall; the share of the hand step a stop cuts off may be made up by the other
            # joints (docs/learning.md, change 2)
            share = _stop_share_model(theta, hx, hy, ws.work, links, jac, adaptive, lo, hi, trial)
            if share > 1.0:
                for i in range(n):
                    y[i] = ws.work[i]
                st, sx, sy = _agc_model(theta, hx, hy, y[:0], y, links, jac, adaptive, lo, hi, step, fp[F_AGC_LO],
                                        fp[F_AGC_HI], ip[I_AGC_IT], min(gmax * share, fp[F_AGC_MAX]), cap, trial)
        if st == AGC_NO_FIT and bounded and fp[F_AGC_RANGE] > gmax:
            st, sx, sy = _range_agc(theta, hx, hy, arm, step, fp, ip, ws, y, trial)
    if st != AGC_OK:
        _count_code(acc, CODE_LTM_AGC_FAILED)
        return STATUS_NO_MOVE
    if ip[I_TRAIN_CRITIC] == 0 or _critic_accepts(dx, dy, sx, sy, fp[F_COS0], fp[F_COS90], fp[F_NOISE], rng,
                                                  adaptive, sigma):
        for i in range(n):
            cmd[i] = trial[i]
        return STATUS_OK
    _count_code(acc, CODE_LTM_CRITIC)
    return STATUS_NO_MOVE


@njit(cache=True)
def _plan_step(theta, hx, hy, tx, ty, arm, mem, a1, ac, fp, ip, kv, rng, ws, cmd, acc):
    """Choose the next move. Writes the commanded posture to ``cmd``; returns (status, source):
    STATUS_OK or STATUS_NO_MOVE, SOURCE_LTM or SOURCE_HEURISTIC. ``ws.xd`` holds the desired
    context afterwards; each failure on the way is counted in ``acc`` (metrics.CODE_*).

    theta           float64[n]     posture (rad)
    hx, hy          float          hand position at theta (lu)
    tx, ty          float          target (lu)
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    mem             CMACArrays     the LTM (weights float64[M, n], bitmap, counts, tables)
    a1              Artforms1Layers  ARTFORMS-1's inhibitor and repeller (the repeller is read at ``ws.xd``
                                   into ``ws.stm`` when ``ip[I_REPEL]``)
    ac              AdaptiveCritic  with ``ip[I_ADAPTIVE]`` the forward model and confidence, read at theta:
                                   they replace the links in the AGC, the critics, the Jacobian heuristics
                                   and heuristic_posture's projection (the stall detour, line guard and
                                   reconfiguration use the links; adaptive_critic refuses their keys)
    fp, ip          float64[N_FP], int64[N_IP]  parameters (index table above)
    kv              float64[n-1]   the K vector of eq. 4.7
    rng             uint64[1]      generator state, advanced
    ws              Workspace (``ws.prog`` says whether the segment is stalled: note_progress)
    cmd             float64[n]     out: the commanded posture (rad)
    acc             float64[ACC_SIZE]  the segment's metrics accumulator
    """
    xd = ws.xd
    n = theta.shape[0]
    dx = tx - hx
    dy = ty - hy
    dist = np.sqrt(dx * dx + dy * dy)
    if dist <= 1e-12:
        _count_code(acc, CODE_NO_HAND_MOTION)
        return STATUS_NO_MOVE, SOURCE_LTM
    dx /= dist
    dy /= dist
    step = fp[F_STEP]
    if ip[I_ENDPOINT] != 0:
        # endpoint control: the desired hand displacement, toward the aim point and at most a step
        m = min(dist, step)
        xd[0] = dx * m
        xd[1] = dy * m
    else:
        xd[0] = dx
        xd[1] = dy
    for i in range(n):
        xd[2 + i] = theta[i]
    if ac is None:
        adaptive = False
        sigma = 0.0
        jac = ws.jac
    else:
        adaptive = ip[I_ADAPTIVE] != 0
        sigma = _fm_read(ac, theta) if adaptive else 0.0
        jac = ac.jac if adaptive else ws.jac
    if _stalled(ws.prog, ip[I_STALL]) or ws.prog[2] > 0.5:
        if _stall_step(theta, hx, hy, tx, ty, dx, dy, dist, arm, fp, ip, kv, rng, ws, cmd, acc):
            return STATUS_OK, SOURCE_HEURISTIC
    else:
        if a1 is not None:
            if ip[I_REPEL] != 0:
                _repel_recall(a1, xd, ws.stm)
        if _ltm_step(theta, hx, hy, dx, dy, arm, mem, ac, fp, ip, rng, ws, cmd, acc) == STATUS_OK:
            return STATUS_OK, SOURCE_LTM
    if _heuristic_step(theta, hx, hy, dx, dy, arm, jac, adaptive, sigma, fp, ip, kv, rng, ws, cmd, acc) == STATUS_OK:
        return STATUS_OK, SOURCE_HEURISTIC
    return STATUS_NO_MOVE, SOURCE_HEURISTIC


@njit(cache=True)
def _stall_step(theta, hx, hy, tx, ty, dx, dy, dist, arm, fp, ip, kv, rng, ws, cmd, acc):
    """The move of a stalled segment (the stops hold the hand off the way it was going): the
    comparator's move, the stop-aware resolved-rate step toward (dx, dy) (the caller aims at the
    target itself) with the posture and joint-limit pulls in its null space (no larger than the rule
    for a stored move allows), in any direction the escape cone allows; or, once the detour has
    stalled as long again, the reconfiguration: straight in joint space to a posture on the target.
    The LTM is not asked (it led here). Writes ``cmd`` and returns True, or False when the cone
    refused the move (the heuristics are tried next).

    theta, hx, hy   float64[n], float, float  posture (rad) and hand (lu)
    tx, ty          float          the point aimed at (lu)
    dx, dy, dist    float          the unit direction to it and its distance (lu)
    arm, fp, ip, kv, rng, ws, cmd, acc   as plan_step
    """
    links, lo, hi = arm.links, arm.lo, arm.hi
    y, trial = ws.y, ws.trial
    n = theta.shape[0]
    step = fp[F_STEP]
    s = min(step, dist)
    if ws.prog[6] > 0.0 or (ip[I_STALL] > 0 and ws.prog[1] >= RECONFIGURE_AFTER * ip[I_STALL]):
        # the detour stalled as long again: straight in joint space to a posture on the target
        # (the stop box is convex, so that way stays inside it); held for the rest of the segment
        if _reconfigure_step(theta, tx, ty, arm, fp, ws, y):
            for i in range(n):
                cmd[i] = min(max(theta[i] + y[i], lo[i]), hi[i])
            _count_code(acc, CODE_RECONFIGURE)
            return True
    if _stalled(ws.prog, ip[I_STALL]):
        _detour_move(theta, arm, s * dx, s * dy, kv, fp, ws, y)
    else:
        _guard_move(theta, arm, s * dx, s * dy, kv, fp, ws, y)
    for i in range(n):
        y[i] += theta[i]
    _clamp_joints(y, lo, hi, trial)
    sx, sy = _fk(trial, links)
    if _cone_critic(dx, dy, sx - hx, sy - hy, fp[F_COS0], min(fp[F_COS_ESC], fp[F_COS90]), fp[F_NOISE], rng):
        for i in range(n):
            cmd[i] = trial[i]
        _count_code(acc, CODE_DETOUR)
        return True
    return False


@njit(cache=True)
def _heuristic_step(theta, hx, hy, dx, dy, arm, jac, adaptive, sigma, fp, ip, kv, rng, ws, cmd, acc):
    """The heuristics' move toward the unit direction (dx, dy) when the LTM gave none: up to
    heuristic_tries suggestions (the first of heuristic_mode, then of fallback_heuristic_mode),
    each with eq. 4.7's postural step in the hand's null space when heuristic_posture is on,
    scaled by the AGC to a hand step and judged by the heuristic critic; then, stuck, the fallback
    once more with the cone widened to escape_phi_90. Writes ``cmd`` and returns STATUS_OK, or
    STATUS_NO_MOVE; each failure is counted in ``acc``.

    theta, hx, hy   float64[n], float, float  posture (rad) and hand (lu)
    dx, dy          float          the desired unit hand direction
    arm             ArmArrays      link lengths (lu; not read with ``adaptive``) and joint stops (rad)
    jac             float64[2, n]  the adaptive critic's Jacobian at theta (read with ``adaptive``)
    adaptive        bool           the adaptive critic judges and predicts
    sigma           float          its confidence at theta (with ``adaptive``)
    fp, ip, kv, rng, ws, cmd, acc   as plan_step
    """
    links, lo, hi = arm.links, arm.lo, arm.hi
    y, trial = ws.y, ws.trial
    n = theta.shape[0]
    step = fp[F_STEP]
    cap = fp[F_AC_GAIN]   # inf with the analytic critic
    for t in range(ip[I_HTRIES]):
        mode = ip[I_HMODE] if t == 0 else ip[I_FALLBACK]
        c = _suggest_model(mode, theta, links, adaptive, dx, dy, fp[F_MAX_STEP], rng, ws.pts,
                          jac, y)
        if c != CODE_OK:
            _count_code(acc, c)
            continue
        if ip[I_HPOSTURE] != 0 and ip[I_CONSTRAINTS] != 0:
            # the suggestion carries eq. 4.7's postural step too, projected into the hand's null
            # space (the heuristics, like the critics, may use the arm's model) and no larger than
            # the suggestion itself: heuristic moves then do not kink the arm onto its stops
            # (docs/learning.md)
            _postural_step(theta, kv, fp[F_GAIN], ws.ddj)
            if adaptive:
                _project_null(jac, ws.ddj)
            else:
                _jacobian(theta, links, ws.pts, ws.jac)
                _project_null(ws.jac, ws.ddj)
            m = 0.0
            for i in range(n):
                m = max(m, abs(ws.ddj[i]))
            f = 1.0 if m <= fp[F_MAX_STEP] else fp[F_MAX_STEP] / m
            for i in range(n):
                y[i] += f * ws.ddj[i]
        st, sx, sy = _agc_model(theta, hx, hy, y[:0], y, links, jac, adaptive, lo, hi, step, fp[F_AGC_LO], fp[F_AGC_HI],
                               ip[I_AGC_IT], fp[F_AGC_MAX], cap, trial)
        if st != AGC_OK:
            _count_code(acc, CODE_ZERO_SUGGESTION if st == AGC_ZERO else CODE_NO_UNIT_STEP)
            continue
        if _critic_accepts(dx, dy, sx, sy, fp[F_COS0], fp[F_COS90], fp[F_NOISE], rng, adaptive, sigma):
            for i in range(n):
                cmd[i] = trial[i]
            return STATUS_OK
        _count_code(acc, CODE_OUTSIDE_CONE)
    _count_code(acc, CODE_HEURISTICS_FAILED)
    if fp[F_COS_ESC] < fp[F_COS90]:
        # stuck: no suggestion keeps the hand inside the allowed cone (typically joints pinned on
        # their stops in a kinked posture). Try the fallback generator once more with the cone
        # widened to escape_phi_90 (the seed's Lyapunov counter-example, section 4.9: a move
        # that first increases the distance to the target can be the only way on).
        for t in range(ip[I_HTRIES]):
            c = _suggest_model(ip[I_FALLBACK], theta, links, adaptive, dx, dy, fp[F_MAX_STEP], rng, ws.pts,
                              jac, y)
            if c != CODE_OK:
                continue
            st, sx, sy = _agc_model(theta, hx, hy, y[:0], y, links, jac, adaptive, lo, hi, step, fp[F_AGC_LO],
                                   fp[F_AGC_HI], ip[I_AGC_IT], fp[F_AGC_MAX], cap, trial)
            if st == AGC_OK and _critic_accepts(dx, dy, sx, sy, fp[F_COS0], fp[F_COS_ESC], fp[F_NOISE], rng, adaptive,
                                               sigma):
                for i in range(n):
                    cmd[i] = trial[i]
                _count_code(acc, CODE_ESCAPE)
                return STATUS_OK
    return STATUS_NO_MOVE


@njit(cache=True)
def _bound_null_motion(theta0, links, y, ratio, ws):
    """Scale the part of move ``y`` that leaves the hand still (at ``theta0``, first order) down to
    at most ``ratio`` times the rest (the minimum-norm joint motion of the same hand step), in
    place; ``ws.ddj`` is scratch. The stored move then carries a posture correction proportional
    to its hand step, as a null-space controller's gain does, however far the posture is from
    the constraint.

    theta0          float64[n]     the posture the move starts from (rad)
    links           float64[n]     link lengths (lu)
    y               float64[n]     the move (rad), bounded in place
    ratio           float          postural_null_ratio
    ws              Workspace      scratch
    """
    n = y.shape[0]
    for i in range(n):
        ws.ddj[i] = y[i]
    _jacobian(theta0, links, ws.pts, ws.jac)
    _project_null(ws.jac, ws.ddj)
    nn = 0.0
    rr = 0.0
    for i in range(n):
        nn += ws.ddj[i] * ws.ddj[i]
        r = y[i] - ws.ddj[i]
        rr += r * r
    lim = ratio * np.sqrt(rr)
    nn = np.sqrt(nn)
    if nn > lim:
        f = 1.0 - lim / nn
        for i in range(n):
            y[i] -= f * ws.ddj[i]


@njit(cache=True)
def _train_at(x, theta0, dth, mem, eta, fp, ip, kv, ws, obs, constrain, arm, pull):
    """Learn the move ``dth`` at context ``x`` and, if ``constrain``, the postural step after it
    (a share ``pull`` of it toward the segment's arrival posture ``ws.arrive[1:]`` instead), both
    at the learning rate ``eta``. Returns CODE_OK, or without learning anything CODE_NO_RETRAIN
    (``ip[I_RETRAIN]`` RETRAIN_NEVER and the LTM has data at ``x``) or CODE_JOINT_DOT
    (RETRAIN_DOT, the LTM has data at ``x`` and ``dth`` points against it in joint space).

    x               float64[n+2]   the training context (direction, posture)
    theta0          float64[n]     the posture before the move (rad)
    dth             float64[n]     the exemplar: the move (rad; plus the repeller's output with it on)
    mem             CMACArrays     the LTM, trained
    eta             float          the LTM's learning rate (eta; 1 - the inhibitor's output with it on)
    fp              float64[N_FP]  parameters (index table above)
    ip              int64[N_IP]    parameters (index table above)
    kv              float64[n-1]   the K vector of eq. 4.7
    ws              Workspace      scratch
    obs             ObstacleLayer  its K field near obstacles
    constrain       bool           the postural step is trained too
    arm             ArmArrays      link lengths (lu) and joint stops (rad)
    pull            float          0..1: the share of the postural step that moves toward the arrival
                                   posture (train_step: it grows as the hand nears the target)
    """
    links, lo, hi = arm.links, arm.lo, arm.hi
    W, bitmap, counts, tables = mem.weights, mem.bitmap, mem.counts, mem.tables
    addr, act, y = ws.addr, ws.act, ws.y
    ss = _cmac_addresses(x, tables, addr, act)
    if ip[I_RETRAIN] != RETRAIN_ALWAYS:
        # the retraining rules (dontretrain, nodot false) ask what the LTM holds here already
        _cmac_lookup_addr(W, addr, act, y)
        data, _ = _recall_has_data(y, counts, addr, fp)
        if data:
            if ip[I_RETRAIN] == RETRAIN_NEVER:
                return CODE_NO_RETRAIN
            dot = 0.0
            for i in range(y.shape[0]):
                dot += y[i] * dth[i]
            if dot < 0.0:
                return CODE_JOINT_DOT
    for k in range(addr.shape[0]):
        bitmap[addr[k]] = 1
    _cmac_learn_addr(W, counts, addr, act, ss, dth, eta, ws.work)
    if constrain:
        _cmac_lookup_addr(W, addr, act, y)
        # eq. 4.7's gradient at the context posture (the seed) or at the posture the recalled
        # move leads to ('end': F is linear, so this adds -gain * H * y, a damping of the stored
        # constraint-violating motion that the seed's integrating update lacks; docs/learning.md)
        if ip[I_PTARGET] == 1:
            for i in range(y.shape[0]):
                ws.trial[i] = theta0[i] + y[i]
        else:
            for i in range(y.shape[0]):
                ws.trial[i] = theta0[i]
        if obs.state[OBS_ACTIVE] != 0:
            _local_k(obs, x, kv, ws.kloc)
            _postural_step(ws.trial, ws.kloc, fp[F_GAIN], ws.ddj)
        else:
            _postural_step(ws.trial, kv, fp[F_GAIN], ws.ddj)
        if pull > 0.0:
            # near a target whose following line the stops forbid from the posture eq. 4.7 leads
            # to, the step heads for the arrival posture that line was found to need (arrival_search)
            for i in range(y.shape[0]):
                ws.ddj[i] = (1.0 - pull) * ws.ddj[i] + pull * ARRIVAL_GAIN * (ws.arrive[1 + i] - ws.trial[i])
        if ip[I_PNULL] != 0:
            # the primary task first: only the part of the postural step that leaves the hand
            # still and that the stops let happen (at the posture the move leads to) is added, so
            # where the constraint cannot be held the stored move still puts the hand on the line
            for i in range(y.shape[0]):
                ws.trial[i] = min(max(theta0[i] + y[i], lo[i]), hi[i])
            _jacobian(theta0, links, ws.pts, ws.jac)
            _project_null_stops(ws.trial, lo, hi, ws.jac, ws.ddj, ws.orig, ws.frozen)
            if ip[I_PNULL] == 2:
                # graded: the share of the step that the hand's null space holds decides how much of
                # the rest (the part that would move the hand) is kept
                pn = 0.0
                po = 0.0
                for i in range(y.shape[0]):
                    pn += ws.ddj[i] * ws.ddj[i]
                    po += ws.orig[i] * ws.orig[i]
                w = np.sqrt(pn / po) if po > 0.0 else 0.0
                for i in range(y.shape[0]):
                    ws.ddj[i] += w * (ws.orig[i] - ws.ddj[i])
        pmax = fp[F_PMAX]
        for i in range(y.shape[0]):
            y[i] += min(max(ws.ddj[i], -pmax), pmax)
        if fp[F_NULL_RATIO] > 0.0:
            _bound_null_motion(theta0, links, y, fp[F_NULL_RATIO], ws)
        _cmac_learn_addr(W, counts, addr, act, ss, y, eta, ws.work)
    return CODE_OK


@njit(cache=True)
def _train_step(theta0, h0x, h0y, theta1, h1x, h1y, dx, dy, tx, ty, mem, a1, fp, ip, kv, ws, obs, arm, slap):
    """Learn what the plant did. Returns (code, k_adjustments): code CODE_OK (trained),
    CODE_NO_JOINT_MOTION or CODE_NO_HAND_MOTION, or the retraining rules' CODE_NO_RETRAIN /
    CODE_JOINT_DOT (a context not learned: _train_at); the training context's hand part is the
    unit direction, or with teacher 3 (endpoint control) the hand displacement itself; k_adjustments = elbows the retina found near an
    obstacle. At each training context ARTFORMS-1's layers learn first (artforms1.inhibit,
    artforms1.repel, when on); the LTM then learns at rate 1 - the inhibitor's output there (else
    eta) the move plus the repeller's output there (else the move).

    theta0          float64[n]  posture before the step (rad)
    h0x, h0y        float       hand before the step (lu)
    theta1          float64[n]  posture after the step (rad)
    h1x, h1y        float       hand after the step (lu)
    dx, dy          float       desired unit hand direction of the step (the desired context)
    tx, ty          float       target (lu): no postural step within acura of it; NO_TARGET (inf):
                                none, every step is constrained (playback has no CloseEnough())
    mem             CMACArrays  the LTM (trained)
    a1              Artforms1Layers  ARTFORMS-1's inhibitor and repeller (trained when ``ip[I_INHIBIT]``,
                                ``ip[I_REPEL]``)
    fp, ip          float64[N_FP], int64[N_IP]  parameters (index table above)
    kv              float64[n-1]  the K vector of eq. 4.7
    ws              Workspace (left holding the step's joint change theta1 - theta0 in ``ws.dth``;
                                ``ws.arrive``: the segment's arrival posture, if any)
    obs             ObstacleLayer (its K-CMAC is trained near obstacles)
    arm             ArmArrays   link lengths (lu) and joint stops (rad): the postural step's null-space
                                projection holds the stops
    slap            bool        SLAP: the step put a link inside a presented obstacle (learn_step)
    """
    links = arm.links
    xt = ws.xt
    dth = ws.dth
    n = theta0.shape[0]
    moved = False
    for i in range(n):
        dth[i] = theta1[i] - theta0[i]
        if dth[i] != 0.0:
            moved = True
    if not moved:
        return CODE_NO_JOINT_MOTION, 0
    sx = h1x - h0x
    sy = h1y - h0y
    L = np.sqrt(sx * sx + sy * sy)
    if L <= 0.0:
        return CODE_NO_HAND_MOTION, 0
    rx = tx - h1x
    ry = ty - h1y
    d1 = np.sqrt(rx * rx + ry * ry)
    constrain = ip[I_CONSTRAINTS] != 0 and d1 > fp[F_ACURA]
    pull = max(0.0, 1.0 - d1 / ws.arrive[0]) if ws.arrive[0] > 0.0 else 0.0
    teacher = ip[I_TEACHER]
    nadj = 0
    code = CODE_OK
    for pass_ in range(2):
        if pass_ == 0 and not (teacher == 0 or teacher == 2 or teacher == 3):
            continue
        if pass_ == 1 and not (teacher == 1 or teacher == 2):
            continue
        # teacher 3 (endpoint control): the observed hand displacement itself, not its direction
        norm = 1.0 if teacher == 3 else L
        xt[0] = sx / norm if pass_ == 0 else dx
        xt[1] = sy / norm if pass_ == 0 else dy
        for i in range(n):
            xt[2 + i] = theta0[i]
        if obs.state[OBS_ACTIVE] != 0 and constrain and nadj == 0:
            nadj = _obstacle_step(theta1, links, ws.pts, xt, obs, fp[F_ETA])
        eta = fp[F_ETA]
        ex = ws.exemplar
        for i in range(n):
            ex[i] = dth[i]
        if a1 is not None:   # pruned at compile time with ARTFORMS-1's layers off (None)
            if ip[I_INHIBIT] != 0:
                eta = _inhibit(a1, xt, slap, fp[F_INH_ETA])
            if ip[I_REPEL] != 0:
                _repel(a1, xt, dth, slap, fp[F_REP_DECAY])
                for i in range(n):
                    ex[i] += a1.rep_out[i]
        c = _train_at(xt, theta0, ex, mem, eta, fp, ip, kv, ws, obs, constrain, arm, pull)
        if c != CODE_OK:
            code = c
    return code, nadj


@njit(cache=True)
def _propose_step(theta, hx, hy, tx, ty, sx, sy, on_line, arm, mem, a1, ac, fp, ip, kv, rng, ws, cmd, acc):
    """One step's choice, the same on both paths (kinematic_segment; ArtformsPlanner.propose around
    an external plant): the segment's progress noted, the aim point on the line (the target once
    stalled), the line guard, then plan_step. Returns plan_step's (status, source); a step with no
    move is counted in ``acc``.

    theta           float64[n]  posture (rad)
    hx, hy          float       hand at theta (lu)
    tx, ty          float       target (lu)
    sx, sy          float       where the segment's straight line starts (lu)
    on_line         bool        the step belongs to a segment begun on that line (else it aims at
                                the target, unguarded)
    arm, mem, a1, ac, fp, ip, kv, rng, ws, cmd, acc   as plan_step
    """
    dist = np.sqrt((tx - hx) * (tx - hx) + (ty - hy) * (ty - hy))
    if _note_progress(ws.prog, dist, fp[F_STEP], ip[I_STALL]) or not on_line:
        ax, ay = tx, ty
    else:
        ax, ay = _aim_point(sx, sy, tx, ty, hx, hy, fp[F_LOOK])
    if on_line:
        _guard_line(ws.prog, theta, arm, sx, sy, tx, ty, hx, hy, kv, fp, ip[I_STALL], ws)
    status, src = _plan_step(theta, hx, hy, ax, ay, arm, mem, a1, ac, fp, ip, kv, rng, ws, cmd, acc)
    if status != STATUS_OK:
        acc[A_NOMOVE] += 1.0
    return status, src


@njit(cache=True)
def _learn_step(theta0, h0x, h0y, theta1, h1x, h1y, tx, ty, heuristic, arm, mem, a1, ac, fp, ip, kv, ws, obs, acc):
    """What a step did, learned and measured, the same on both paths: train_step with the
    direction to the target from the hand before the step (``ws.xd``'s when the hand is on it),
    the step's code, clearance and metrics into ``acc`` against the desired context ``ws.xd``
    (propose_step's). With ARTFORMS-1's inhibitor or repeller on, SLAP is the step's putting a
    link inside a presented obstacle (clearance < 0 with the retina holding obstacles); a trained
    SLAP step is counted as CODE_SLAP. With ``ip[I_ADAPTIVE]`` the adaptive critic learns the step first
    (adaptive_critic.fm_learn: what the arm did, the posture before, the joint and hand changes).
    Returns train_step's code.

    theta0, h0x, h0y    float64[n], float, float  posture and hand before the step (rad, lu)
    theta1, h1x, h1y    float64[n], float, float  posture and hand after it
    tx, ty              float       target (lu)
    heuristic           bool        the move came from a heuristic (metrics)
    arm, mem, a1, fp, ip, kv, ws, obs   as train_step; ``ws.inv_q`` and the LTM's generalization
                                    (``ws.addr``'s length) weigh the slew rate
    ac                  AdaptiveCritic  the forward model and confidence (trained with ``ip[I_ADAPTIVE]``)
    acc                 float64[ACC_SIZE]  the segment's metrics accumulator
    """
    if ac is not None:   # pruned at compile time with the adaptive critic off (None)
        if ip[I_ADAPTIVE] != 0:
            for i in range(theta0.shape[0]):
                ws.dth[i] = theta1[i] - theta0[i]
            _fm_learn(ac, theta0, ws.dth, h1x - h0x, h1y - h0y, fp[F_AC_ETA], fp[F_CONF_ETA])
    rx = tx - h0x
    ry = ty - h0y
    dist = np.sqrt(rx * rx + ry * ry)
    if dist > 0.0:
        dx = rx / dist
        dy = ry / dist
    else:
        dx = ws.xd[0]
        dy = ws.xd[1]
    clear = _clearance(theta1, arm.links, ws.pts, obs) if obs.state[OBS_COUNT] > 0 else np.inf
    slap = (ip[I_INHIBIT] != 0 or ip[I_REPEL] != 0) and obs.state[OBS_ACTIVE] != 0 and clear < 0.0
    code, nadj = _train_step(theta0, h0x, h0y, theta1, h1x, h1y, dx, dy, tx, ty, mem, a1, fp, ip, kv, ws, obs, arm, slap)
    _count_code(acc, code)
    if slap and code == CODE_OK:
        _count_code(acc, CODE_SLAP)
    if obs.state[OBS_COUNT] > 0:
        _accumulate_obstacles(acc, clear, nadj)
    # ws.dth: the step's joint change, which train_step leaves there
    _accumulate_step(acc, theta1, ws.dth, h1x - h0x, h1y - h0y, dx, dy, heuristic, kv, ws.xd, ws.prev_x, ws.inv_q,
                    ws.addr.shape[0])
    return code


@njit(cache=True)
def _settle_metrics(theta0, h0x, h0y, theta1, h1x, h1y, tx, ty, arm, kv, ws, obs, acc):
    """A settling step (settle_move) measured as every executed step is, not trained (it moves
    no hand, and the LTM maps hand steps): code CODE_SETTLE, a heuristic step (it uses the arm's
    model), the clearance and the step's metrics into ``acc`` against the direction to the target.

    theta0, h0x, h0y    float64[n], float, float  posture and hand before the step (rad, lu)
    theta1, h1x, h1y    float64[n], float, float  posture and hand after it
    tx, ty              float       target (lu)
    arm                 ArmArrays   link lengths (lu) and joint stops (rad)
    kv                  float64[n-1]  the K vector of eq. 4.7
    ws                  Workspace   ``ws.xd`` and ``ws.dth`` are set (the step's context and joint change)
    obs                 ObstacleLayer
    acc                 float64[ACC_SIZE]  the segment's metrics accumulator
    """
    n = theta0.shape[0]
    rx = tx - h0x
    ry = ty - h0y
    dist = np.sqrt(rx * rx + ry * ry)
    dx = rx / dist if dist > 0.0 else 0.0
    dy = ry / dist if dist > 0.0 else 0.0
    ws.xd[0] = dx
    ws.xd[1] = dy
    for i in range(n):
        ws.xd[2 + i] = theta0[i]
        ws.dth[i] = theta1[i] - theta0[i]
    _count_code(acc, CODE_SETTLE)
    if obs.state[OBS_COUNT] > 0:
        _accumulate_obstacles(acc, _clearance(theta1, arm.links, ws.pts, obs), 0)
    _accumulate_step(acc, theta1, ws.dth, h1x - h0x, h1y - h0y, dx, dy, True, kv, ws.xd, ws.prev_x, ws.inv_q,
                    ws.addr.shape[0])


@njit(cache=True)
def _kinematic_segment(theta, sx, sy, tx, ty, radius, max_steps, arm, plant, ratchet, engaged, mem, a1, ac, fp, ip, kv, rng,
                       ws, obs, acc):
    """Run one path segment on a kinematic plant (joint stops, ratchet): propose_step, the move
    clamped to the stops, learn_step. ``theta`` is updated in place. Returns (completed,
    steps_taken). The plant (the world: where the hand is) has its own link lengths ``plant``; the
    planner's model is ``arm`` (its links NaN with the adaptive critic, which reads none).

    theta           float64[n]  posture (rad), updated
    sx, sy          float       where the segment's straight line starts (lu; the aim point's line)
    tx, ty          float       target (lu)
    radius          float       the segment ends with the hand this near the target (lu): acura, or the
                                lookahead on a via's first leg (the next leg takes over there)
    max_steps       int         steps at most
    arm             ArmArrays   the planner's model: link lengths (lu) and joint stops (rad); the ratchet
                                tightens the stops
    plant           float64[n]  the plant's link lengths (lu): the hand positions the planner is given
    ratchet         bool        the seed's ratchet is on
    engaged         bool[1]     the ratchet's state, updated
    mem             CMACArrays  the LTM (trained)
    a1              Artforms1Layers  ARTFORMS-1's inhibitor and repeller (used and trained when on)
    ac              AdaptiveCritic  the adaptive critic's forward model and confidence (used and trained when on)
    fp, ip          float64[N_FP], int64[N_IP]  parameters (index table above)
    kv              float64[n-1]  the K vector of eq. 4.7
    rng             uint64[1]   generator state, advanced
    ws              Workspace
    obs             ObstacleLayer
    acc             float64[ACC_SIZE]  the segment's metrics accumulator
    """
    links, lo, hi = plant, arm.lo, arm.hi
    n = theta.shape[0]
    cmd = np.empty(n)
    theta1 = np.empty(n)
    steps = 0
    while steps < max_steps:
        hx, hy, rx, ry, dist = _to_target(theta, links, tx, ty)
        if dist <= radius:
            return True, steps
        steps += 1
        status, src = _propose_step(theta, hx, hy, tx, ty, sx, sy, True, arm, mem, a1, ac, fp, ip, kv, rng, ws, cmd, acc)
        if status != STATUS_OK:
            continue
        _clamp_joints(cmd, lo, hi, theta1)
        h1x, h1y = _fk(theta1, links)
        _learn_step(theta, hx, hy, theta1, h1x, h1y, tx, ty, src == SOURCE_HEURISTIC, arm, mem, a1, ac, fp, ip, kv, ws,
                   obs, acc)
        for i in range(n):
            theta[i] = theta1[i]
        if ratchet:
            engaged[0] = _ratchet_update(theta, lo, hi, engaged[0])
    hx, hy = _fk(theta, links)
    return np.sqrt((tx - hx) ** 2 + (ty - hy) ** 2) <= radius, steps


@dataclass
class Proposal:
    command: np.ndarray   # commanded posture (rad), joint stops applied
    ok: bool              # False: no acceptable move was found (hold posture)
    heuristic: bool       # the move came from a heuristic, not from the LTM
    direction: np.ndarray  # desired unit hand direction of this step
    settle: bool = False  # a settling step (self-motion into the start's arrival goal): measured, not trained,
                          # and not one of the segment's max_steps_per_segment


class ArtformsPlanner:
    """The planner for one arm. The LTM is a :class:`CMAC`; metrics accumulate per segment."""

    def __init__(self, cfg: Config, ltm: CMAC | None = None):
        self.cfg = cfg
        n = cfg.n
        self.arm = PlanarArm.from_config(cfg)
        want = ltm_config(cfg)
        if ltm is not None and ltm.config != want:
            raise MemoryFileError(f"the memory given was made for {ltm.config}, the configuration needs {want}")
        self.ltm = ltm if ltm is not None else CMAC(want)
        self.kv = np.asarray(cfg["kv"], dtype=np.float64)
        self.fp, self.ip = parameter_arrays(cfg)
        self.rng = make_state(cfg["seed"])
        self.ws = Workspace.allocate(n, cfg["general"])
        lo, hi = self.arm.reach_limits()
        self.ws.starts[:] = reach_starts(lo, hi, RECONFIGURE_STARTS)
        self.acc = new_accumulator()
        self.ws.inv_q[:] = 1.0 / np.asarray(self.ltm.config.quantization)
        self._engaged = np.zeros(1, dtype=np.bool_)
        self._cmd = np.zeros(n)
        self.home = np.radians(np.asarray(cfg["home_posture_deg"], dtype=np.float64))
        self.segment_start: np.ndarray | None = None
        self.segment_target: np.ndarray | None = None
        self.total_steps = 0
        # arrival goals (begin_segment, end_segment; core/arrivals.py)
        self.arrivals = ArrivalGoals(n, cfg["acura"])
        self._found = np.zeros(n)
        self._tracked = False   # the segment was begun with its posture: its cost goes to the arrivals
        self._settle: np.ndarray | None = None   # the goal this segment settles into before it starts (arrival_settle)
        self._settle_left = 0
        # line vias (begin_segment, end_segment; core/vias.py): the segment's via and its leg (0: to the via)
        self.vias = LineVias(cfg["acura"])
        self._via: np.ndarray | None = None
        self._leg = 1
        self._arrive0 = 0.0       # ws.arrive[0] of the segment, held off while it heads for its via
        self._via_tracked = False
        self._via_out = np.zeros(3)
        self._init_obstacle_layer(cfg)
        # ARTFORMS-1's layers (core/artforms1.py): None unless dontinhibit / dontrepel is false
        self.inhibitor: CMAC | None = None if cfg["dontinhibit"] else CMAC(inhibitor_config(cfg))
        self.repeller: CMAC | None = None if cfg["dontrepel"] else CMAC(repeller_config(cfg))
        self._a1: Artforms1Layers | None = layers_record(cfg, self.inhibitor, self.repeller)
        # the adaptive critic (core/adaptive_critic.py): None unless adaptive_critic is on; then the
        # kernels' model of the arm has no link lengths (NaN: any read of them would poison the run)
        adaptive = bool(cfg["adaptive_critic"])
        self.forward_model: CMAC | None = CMAC(forward_model_config(cfg)) if adaptive else None
        self.confidence: CMAC | None = CMAC(confidence_config(cfg)) if adaptive else None
        self._ac: AdaptiveCritic | None = critic_record(cfg, self.forward_model, self.confidence)
        self._model_links = np.full(n, np.nan) if adaptive else self.arm.links

    @property
    def model(self) -> ArmArrays:
        """The arm as the planning kernels know it: the plant's joint stops (the same arrays: the
        ratchet tightens them) and its link lengths, or with ``adaptive_critic`` none (NaN). The
        plant itself (:attr:`arm`, a :class:`PlanarArm`) is the in-process world of
        :meth:`run_kinematic_segment`, whose hand positions the planner is given."""
        rec = self.arm.arrays
        if self._model_links is self.arm.links:
            return rec
        return ArmArrays(self._model_links, rec.lo, rec.hi)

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
        self._obs_state = np.zeros(N_OBS_STATE, dtype=np.int64)
        ofp = np.zeros(N_OBS_FP)
        ofp[OFP_THRESHOLD], ofp[OFP_K_GAIN] = cfg["retina_threshold"], cfg["k_gain"]
        self._obs_centers = np.zeros((MAX_OBSTACLES, 3))
        Cr = cfg["retina_general"]
        self._obs = ObstacleLayer(
            state=self._obs_state, retina_w=self.retina.weights, retina_bitmap=self.retina.bitmap,
            retina_tables=self.retina.tables, k_w=self.kcmac.weights, k_bitmap=self.kcmac.bitmap,
            k_counts=self.kcmac.counts, k_tables=self.kcmac.tables, ofp=ofp, centers=self._obs_centers,
            r_addr=np.zeros(Cr, dtype=np.int64), r_act=np.zeros(Cr), r_out=np.zeros(self.retina.config.output_dims),
            k_addr=np.zeros(C, dtype=np.int64), k_act=np.zeros(C), k_vec=np.zeros(n - 1), k_work=np.zeros(n - 1))
        for ob in cfg["obstacles"]:  # known for the clearance metric; the retina sees them when presented
            self._register_obstacle(np.asarray(ob, dtype=np.float64), cfg["obstacle_radius"])

    def _register_obstacle(self, p: np.ndarray, radius: float) -> None:
        k = int(self._obs_state[OBS_COUNT])
        if any(np.allclose(self._obs_centers[i, :2], p) for i in range(k)) or k >= MAX_OBSTACLES:
            return
        self._obs_centers[k] = (p[0], p[1], radius)
        self._obs_state[OBS_COUNT] = k + 1

    @property
    def obstacles(self) -> np.ndarray:
        """Presented obstacles as rows (x, y, radius)."""
        return self._obs_centers[: self._obs_state[OBS_COUNT]].copy()

    def add_obstacle(self, point: object, radius: float | None = None) -> None:
        """Present an exterior obstacle: train the retina (R-CMAC) to 1.0 there with eta = 1."""
        p = np.asarray(point, dtype=np.float64).reshape(-1)[:2]
        if p.shape[0] != 2 or not np.all(np.isfinite(p)):
            raise TargetError(f"obstacle must be a finite (x, y), got {point!r}")
        self.retina.learn(p, [1.0], eta=1.0)
        self._register_obstacle(p, self.cfg["obstacle_radius"] if radius is None else float(radius))
        self._obs_state[OBS_ACTIVE] = 1

    def touch(self, point: object) -> None:
        """A contact reported by the arm's touch sheath (section 5.3.2.1): mark it on the retina."""
        p = np.asarray(point, dtype=np.float64).reshape(-1)[:2]
        if p.shape[0] != 2 or not np.all(np.isfinite(p)):
            raise TargetError(f"contact point must be a finite (x, y), got {point!r}")
        self.retina.learn(p, [1.0], eta=1.0)
        self._obs_state[OBS_ACTIVE] = 1

    def clear_obstacles(self) -> None:
        """Forget the retina (a short-term memory); the learned K field stays in the K-CMAC."""
        self.retina.clear()
        self._obs_state[OBS_ACTIVE] = 0

    def local_k(self, theta: object, direction: object) -> np.ndarray:
        """The K vector the postural step uses at context (direction, theta)."""
        x = np.concatenate([np.asarray(direction, dtype=np.float64)[:2], self.check_posture(theta)])
        out = np.zeros(self.num_joints - 1)
        _local_k(self._obs, x, self.kv, out)
        return out

    def clearance(self, theta: object) -> float:
        """Smallest distance from a link to a presented obstacle's surface (inf without obstacles)."""
        return float(_clearance(self.check_posture(theta), self.arm.links, self.ws.pts, self._obs))

    # -- input validation ---------------------------------------------------------------
    @property
    def num_joints(self) -> int:
        return self.cfg.n

    def check_posture(self, theta: object, what: str = "posture") -> np.ndarray:
        return check_joints(theta, self.num_joints, what)

    def check_target(self, target: object) -> np.ndarray:
        t = np.asarray(target, dtype=np.float64).reshape(-1)[:2]
        if t.shape[0] != 2 or not np.all(np.isfinite(t)):
            raise TargetError(f"target must be a finite (x, y), got {target!r}")
        # with the adaptive critic the planner knows no link lengths, so not the reach either: a
        # target out of reach is then a segment that does not complete
        if self.forward_model is None and not self.arm.reachable(t):
            raise TargetError(f"target ({t[0]:.3f}, {t[1]:.3f}) is out of reach: no posture within the joint stops "
                              f"puts the hand there (PlanarArm.reachable)")
        return t

    # -- segments -------------------------------------------------------------------------
    def begin_segment(self, hand: object, target: object, theta: object | None = None) -> None:
        """Start a segment from ``hand`` to ``target``. With the posture ``theta`` at its start and
        ``arrival_goals`` on, the arrival there is judged against the start's goal, the line checked
        on the arm's model on the start's first visits with no goal on trial (:meth:`_check_arrival`),
        and the segment's training heads for the arrival goal of its target, if it has one; its
        cost goes to the goal on trial at its end (core/arrivals.py). With ``arrival_settle`` the
        segment first settles into its start's goal while the arrivals have not reached it
        (:meth:`_settle_command`)."""
        self.segment_target = self.check_target(target)
        self.segment_start = np.asarray(hand, dtype=np.float64).reshape(-1)[:2].copy()
        _reset_accumulator(self.acc)
        _reset_progress(self.ws.prog)
        set_segment_line(self.acc, self.segment_start, self.segment_target)
        self.ws.arrive[0] = 0.0
        self._settle = None
        self._tracked = bool(self.cfg["arrival_goals"]) and theta is not None
        if self._tracked:
            th = self.check_posture(theta)
            if self.arrivals.begin(self.segment_start, th):
                self.arrivals.checked(self.segment_start, self._check_arrival(th, self.segment_start, self.segment_target))
            goal = self.arrivals.goal(self.segment_target)
            if goal is not None:
                self.ws.arrive[0] = ARRIVAL_RAMP * float(np.hypot(*(self.segment_target - self.segment_start)))
                self.ws.arrive[1:] = goal
            settle = self.arrivals.settle_goal(self.segment_start) if self.cfg["arrival_settle"] > 0 else None
            if settle is not None:
                self._settle, self._settle_left = settle.copy(), int(self.cfg["arrival_settle"])
        self._begin_via(theta)

    def _begin_via(self, theta: object | None) -> None:
        """With ``line_vias`` and the posture at the segment's start: look for a via where the
        line's segments stall (the table asks: LineVias.search_limit; via_search on the arm's
        model from ``theta``), and send the segment through its line's via, if it has one
        (core/vias.py)."""
        self._via, self._leg = None, 1
        self._via_tracked = bool(self.cfg["line_vias"]) and theta is not None
        if not self._via_tracked:
            return
        s, t = self.segment_start, self.segment_target
        assert s is not None and t is not None
        limit = self.vias.search_limit(s, t)
        if limit is not None:
            found = _via_search(self.check_posture(theta), self.model, float(s[0]), float(s[1]), float(t[0]),
                                float(t[1]), self._via_corner(), self.kv, self.fp, int(self.ip[I_STALL]),
                                min(limit, 1e300), self.ws, self._via_out)
            self.vias.found(s, t, self._via_out[:2].copy() if found == VIA_FOUND else None, float(self._via_out[2]),
                            needed=found != VIA_NOT_NEEDED)
        self._via = self.vias.via(s, t)
        if self._via is not None:
            self._leg, self._arrive0 = 0, float(self.ws.arrive[0])
            self.ws.arrive[0] = 0.0   # the arrival goal is the target's, not the via's

    def _leg_line(self) -> tuple[np.ndarray, np.ndarray]:
        """The straight line the segment follows now: start to target, or through its via, the
        start to the via and then the via to the target."""
        s, t = self.segment_start, self.segment_target
        assert s is not None and t is not None
        if self._via is None:
            return s, t
        return (s, self._via) if self._leg == 0 else (self._via, t)

    def _via_corner(self) -> float:
        """How near a via the hand hands over from the first leg to the second: the lookahead (the
        aim point then already lies on the second leg: the corner is cut as pure pursuit along the
        two legs cuts it, with no stop at the via), at least the target radius."""
        return max(float(self.cfg["acura"]), float(self.cfg["line_lookahead"]))

    def _leg_radius(self) -> float:
        """How near its end the hand must come on the leg it is on: the target radius, or on a
        via's first leg the corner (_via_corner)."""
        return self._via_corner() if self._via is not None and self._leg == 0 else float(self.cfg["acura"])

    def _next_leg(self) -> None:
        """The hand is at the via: on to the target, the progress counted afresh."""
        self._leg = 1
        _reset_progress(self.ws.prog)
        self.ws.arrive[0] = self._arrive0

    @property
    def settling(self) -> bool:
        """The segment begun last settles into its start's arrival goal before it starts (or is still at it)."""
        return self._settle is not None

    def _settle_command(self, theta: np.ndarray) -> np.ndarray | None:
        """The next settling step of the segment from ``theta`` (settle_move: self-motion toward the
        start's arrival goal, the hand held on the start), or None once it is settled: in the goal
        (SETTLE_REACHED), no step comes nearer it (SETTLE_PROGRESS: the stops or the other branch of
        a short arm's self-motion hold it off), or ``arrival_settle`` steps were taken. The LTM's
        arrivals are taught to arrive in the goal over many passes (``_train_at``); where the goal
        lies across the self-motion of the point from where they arrive, that teaching alone does
        not get there (docs/learning.md, change 16)."""
        goal = self._settle
        if goal is None:
            return None
        here = float(np.sqrt(np.mean((theta - goal) ** 2)))
        if self._settle_left <= 0 or here <= SETTLE_REACHED:
            self._settle = None
            return None
        start = self.segment_start
        assert start is not None   # _settle is set by begin_segment only
        d = _settle_move(theta, goal, float(start[0]), float(start[1]), self.model, self.ws, self._cmd)
        if d > here - SETTLE_PROGRESS:
            self._settle = None
            return None
        self._settle_left -= 1
        return self._cmd.copy()

    def _settle_measured(self, theta0: np.ndarray, hand0: np.ndarray, theta1: np.ndarray, hand1: np.ndarray) -> None:
        tgt = self.segment_target
        assert tgt is not None
        _settle_metrics(theta0, float(hand0[0]), float(hand0[1]), theta1, float(hand1[0]), float(hand1[1]), float(tgt[0]),
                       float(tgt[1]), self.model, self.kv, self.ws, self._obs, self.acc)
        self.arm.update_ratchet(theta1)
        self.total_steps += 1

    def _check_arrival(self, theta: np.ndarray, start: np.ndarray, target: np.ndarray) -> np.ndarray | None:
        """The line from ``start`` to ``target`` followed on the arm's model from ``theta`` and from
        the other postures on ``start`` (arrival_search): the nearest to ``theta`` of those that
        follow it with a postural error density lower by more than the postural bound (3 deg per
        constraint row in quadrature), None when there is none."""
        margin = math.radians(3.0 * math.sqrt(max(self.num_joints - 2, 1)))
        here, best = _arrival_search(theta, self.model, float(start[0]), float(start[1]), float(target[0]),
                                    float(target[1]), self.kv, self.fp, int(self.ip[I_STALL]), margin, self.ws,
                                    self._found)
        return self._found.copy() if best + margin < here else None

    def end_segment(self, completed: bool, *, segment: int, target_index: int, wall_time_s: float) -> SegmentMetrics:
        if self.segment_start is None or self.segment_target is None:
            raise RuntimeError("end_segment() without begin_segment()")
        pathlength = float(np.hypot(*(self.segment_target - self.segment_start)))
        used = self.ltm.memory_vectors()
        m = SegmentMetrics.from_accumulator(
            self.acc, segment=segment, target_index=target_index, target=self.segment_target, completed=completed,
            pathlength=pathlength, memory_vectors=used, memory_fraction=used / self.ltm.config.memory_size,
            wall_time_s=wall_time_s)
        cost = segment_cost(m.postural_error, m.heuristic_steps, completed)
        if self._tracked:
            self.arrivals.end(cost)
        if self._via_tracked:
            stalled = not completed or self.acc[A_CODES + CODE_DETOUR] + self.acc[A_CODES + CODE_RECONFIGURE] > 0
            self.vias.end(self.segment_start, self.segment_target, via_cost(cost, m.path_deviation), bool(stalled))
        self._via, self._leg = None, 1
        return m

    def reached(self, hand: object) -> bool:
        tgt = self._target(None)
        h = np.asarray(hand, dtype=np.float64)
        return math.hypot(float(h[0]) - float(tgt[0]), float(h[1]) - float(tgt[1])) <= self.cfg["acura"]

    def _target(self, target: object | None) -> np.ndarray:
        """``target`` checked, or the segment's; TargetError when there is neither."""
        tgt = self.segment_target if target is None else self.check_target(target)
        if tgt is None:
            raise TargetError("no target: call begin_segment() or pass a target")
        return tgt

    # -- one step around an external plant (ROS) ----------------------------------------
    def propose(self, theta: object, hand: object, target: object | None = None) -> Proposal:
        th = self.check_posture(theta)
        tgt = self._target(target)
        h = np.asarray(hand, dtype=np.float64).reshape(-1)[:2]
        if not np.all(np.isfinite(h)):
            raise JointStateError(f"hand position is not finite: {h}")
        on_line = self.segment_start is not None and target is None
        settle = self._settle_command(th) if on_line else None
        if settle is not None:
            r = tgt - h
            return Proposal(command=settle, ok=True, heuristic=True, direction=r / max(float(np.hypot(*r)), 1e-300),
                            settle=True)
        start = self.segment_start if on_line else tgt
        if on_line and self._via is not None:
            if self._leg == 0 and math.hypot(float(h[0]) - float(self._via[0]), float(h[1]) - float(self._via[1])) <= self._leg_radius():
                self._next_leg()
            start, tgt = self._leg_line()
        status, src = _propose_step(th, float(h[0]), float(h[1]), float(tgt[0]), float(tgt[1]), float(start[0]),
                                   float(start[1]), on_line, self.model, self.ltm.arrays, self._a1, self._ac, self.fp,
                                   self.ip, self.kv, self.rng, self.ws, self._cmd, self.acc)
        return Proposal(command=self._cmd.copy() if status == STATUS_OK else th.copy(), ok=status == STATUS_OK,
                        heuristic=src == SOURCE_HEURISTIC, direction=self.ws.xd[:2].copy())

    def observe(self, theta0: object, hand0: object, theta1: object, hand1: object, proposal: Proposal,
                target: object | None = None) -> int:
        """Train on what the arm actually did after ``proposal`` and add the step's metrics."""
        t0 = self.check_posture(theta0, "posture before the step")
        t1 = self.check_posture(theta1, "posture after the step")
        h0 = np.asarray(hand0, dtype=np.float64)[:2]
        h1 = np.asarray(hand1, dtype=np.float64)[:2]
        tgt = self._target(target) if target is not None or self._via is None else self._leg_line()[1]
        if proposal.settle:
            self._settle_measured(t0, h0, t1, h1)
            return CODE_SETTLE
        # the desired context is the step's aim (the proposal's direction) at the posture before it;
        # learn_step reckons the training and the hand effort against the target's direction from
        # the hand, as the fused loop (kinematic_segment) does: both paths learn and measure the same
        self.ws.xd[:2] = proposal.direction
        self.ws.xd[2:] = t0
        code = _learn_step(t0, float(h0[0]), float(h0[1]), t1, float(h1[0]), float(h1[1]), float(tgt[0]), float(tgt[1]),
                          bool(proposal.heuristic), self.model, self.ltm.arrays, self._a1, self._ac, self.fp, self.ip,
                          self.kv, self.ws, self._obs, self.acc)
        self.arm.update_ratchet(t1)
        self.total_steps += 1
        return int(code)

    def train_exemplar(self, theta0: np.ndarray, hand0: np.ndarray, theta1: np.ndarray, hand1: np.ndarray) -> int:
        """Playback training (§4.8.10.1): direct inverse + postural step from a recorded move."""
        code, _ = _train_step(np.asarray(theta0, dtype=np.float64), hand0[0], hand0[1],
                             np.asarray(theta1, dtype=np.float64), hand1[0], hand1[1], 0.0, 0.0, NO_TARGET, NO_TARGET,
                             self.ltm.arrays, self._a1, self.fp, self._playback_ip(), self.kv, self.ws, self._obs,
                             self.model, False)
        return int(code)

    def _playback_ip(self) -> np.ndarray:
        ip = self.ip.copy()
        # the observed context (a recording has no desired one): endpoint control's displacement with it on
        ip[I_TEACHER] = 3 if ip[I_ENDPOINT] else 0
        return ip

    # -- fused in-process segment on a kinematic plant -----------------------------------
    def run_kinematic_segment(self, theta: np.ndarray, target: object, max_steps: int | None = None) -> tuple[bool, int]:
        """Run a whole segment on the built-in kinematic plant; ``theta`` is updated in place."""
        tgt = self._target(target)
        # the line runs from where begin_segment() put its start for this target, also when the
        # segment is run a step at a time (a traced first pass, a recorded pass); else from the hand
        begun = (self.segment_start is not None and self.segment_target is not None
                 and bool(np.array_equal(tgt, self.segment_target)))
        start = self.segment_start if begun else self.arm.hand(theta)
        if not begun:
            _reset_progress(self.ws.prog)
        settled = 0   # settling steps first (arrival_settle): not counted against max_steps_per_segment
        while begun and self._settle is not None:
            cmd = self._settle_command(theta)
            if cmd is None:
                break
            h0 = self.arm.hand(theta)
            self._settle_measured(theta, h0, cmd, self.arm.hand(cmd))
            theta[:] = cmd
            settled += 1
            if max_steps is not None and settled >= max_steps:   # a segment run a step at a time
                return bool(self.reached(self.arm.hand(theta))), settled
        self._engaged[0] = self.arm.ratchet_engaged
        budget = int(max_steps or self.cfg["max_steps_per_segment"])
        taken = 0
        while True:
            if begun and self._via is not None:
                start, tgt = self._leg_line()
            radius = self._leg_radius() if begun else float(self.cfg["acura"])
            done, steps = _kinematic_segment(theta, float(start[0]), float(start[1]), float(tgt[0]), float(tgt[1]),
                                            radius, budget - taken, self.model, self.arm.links, bool(self.cfg["ratchet"]),
                                            self._engaged, self.ltm.arrays, self._a1, self._ac, self.fp, self.ip,
                                            self.kv, self.rng, self.ws, self._obs, self.acc)
            taken += int(steps)
            if not (done and begun and self._via is not None and self._leg == 0):
                break
            self._next_leg()   # at the via: on to the target
            done = False
            if taken >= budget:
                break
        self.arm.ratchet_engaged = bool(self._engaged[0])
        self.total_steps += taken
        return bool(done), taken + settled

    # -- persistence ---------------------------------------------------------------------------
    @staticmethod
    def memory_file(memory_path: str | Path, tag: str) -> Path:
        """Where the memory ``tag`` is kept beside an LTM file (paths.MEMORY_SIDECARS: "kfield" the
        K-CMAC, "inhibitor" / "repeller" ARTFORMS-1's layers, "forward" / "confidence" the adaptive
        critic's)."""
        return beside_memory(memory_path, tag)

    def _sidecars(self) -> list[tuple[str, CMAC | None]]:
        """The memories kept beside the LTM file, by tag (None: not built)."""
        return [("inhibitor", self.inhibitor), ("repeller", self.repeller), ("forward", self.forward_model),
                ("confidence", self.confidence)]

    def save_memory(self, path: str | Path, metadata: dict | None = None) -> Path:
        """Atomically save the LTM to ``path`` (the arrival goals in its metadata), once obstacles
        have shaped it the K-CMAC beside it, and ARTFORMS-1's inhibitor and repeller and the
        adaptive critic's forward model and confidence beside it when they are built (each in
        ``memory_file(path, tag)``); the retina is a short-term memory and is not saved."""
        meta = dict(metadata or {})
        if len(self.arrivals):
            meta[ARRIVAL_KEY] = self.arrivals.to_metadata()
        if len(self.vias):
            meta[VIAS_KEY] = self.vias.to_metadata()
        out = self.ltm.save(path, metadata=meta)
        if self.kcmac.memory_vectors() > 0:
            self.kcmac.save(self.memory_file(path, "kfield"), metadata=metadata)
        for tag, layer in self._sidecars():
            if layer is not None:
                layer.save(self.memory_file(path, tag), metadata=metadata)
        return out

    def clear_memory(self) -> None:
        """Forget what the LTM learned, and ARTFORMS-1's inhibitor and repeller with it (an
        inhibitor left habituated would keep a new LTM from learning), and the adaptive critic's
        forward model and confidence; the K field stays."""
        self.ltm.clear()
        for layer in (self.inhibitor, self.repeller, self.forward_model, self.confidence):
            if layer is not None:
                layer.clear()

    @classmethod
    def from_memory(cls, cfg: Config, path: str | Path) -> "ArtformsPlanner":
        """A planner whose LTM (and K field, and ARTFORMS-1's inhibitor and repeller and the adaptive
        critic's forward model and confidence when the configuration builds them, if saved) come from
        ``path``; MemoryFileError when a file is
        corrupt or was made for another configuration."""
        planner = cls(cfg, ltm=CMAC.load(path, expect=ltm_config(cfg)))
        header = CMAC.read_header(path).get("metadata", {})
        saved = header.get(ARRIVAL_KEY)
        if saved is not None:
            planner.arrivals.restore(saved, *planner.arm.reach_limits(), path)
        if header.get(VIAS_KEY) is not None:
            planner.vias.restore(header[VIAS_KEY], path)
        kpath = cls.memory_file(path, "kfield")
        if kpath.is_file():
            k = CMAC.load(kpath, expect=planner.kcmac.config)
            planner.kcmac.weights[:], planner.kcmac.counts[:] = k.weights, k.counts
        for tag, layer in planner._sidecars():
            lpath = cls.memory_file(path, tag)
            if layer is not None and lpath.is_file():
                saved_layer = CMAC.load(lpath, expect=layer.config)
                layer.weights[:], layer.counts[:], layer.bitmap[:] = saved_layer.weights, saved_layer.counts, saved_layer.bitmap
        return planner

    def local_experience(self, theta: np.ndarray, direction: np.ndarray) -> float:
        """Training level of the LTM around (direction, theta): mean update count of its cells."""
        return self.ltm.experience(np.concatenate([np.asarray(direction, dtype=np.float64)[:2],
                                                   np.asarray(theta, dtype=np.float64)]))
