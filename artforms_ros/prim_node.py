"""``artforms_prim``: the PRIM level (the ARTFORMS-2 planner) as a ROS 2 node (DESIGN §3, §4).

A thin node around :class:`artforms_ros.planner.ArtformsPlanner`: messages <-> numpy and calls
into the core. Stepping is event-driven (no fast timer):

1. A command is *in flight* after PRIM publishes ``joint_command``. It completes when a
   ``joint_states`` sample shows the arm *settled* -- every joint within
   ``settle_tolerance_deg`` of the command, or moved and at rest (all |velocity| <=
   ``settle_velocity``; a rate-limited or blocked arm stops short of the command) -- and a
   ``hand_position`` newer than the command has arrived; or when ``step_timeout`` passes.
2. Then ``planner.observe(posture before, hand before, posture now, hand now)`` trains on what
   the arm ACTUALLY did (measured hand from ``hand_position``; only if that is stale for
   ``hand_timeout`` the hand is computed by forward kinematics, and that is logged and counted),
   and ``planner.propose`` gives the next command, published at once. SERVO publishes
   ``hand_position`` before ``joint_states`` and PRIM's hand subscription is created first, so
   the hand belonging to a posture is normally in hand when the posture arrives.
3. When the measured hand is within ``acura`` of the target PRIM holds (TASK decides, from
   ``hand_position``, that the target is reached and sends the next one). After
   ``max_steps_per_segment`` steps PRIM gives up on the segment, holds and reports it on
   ``diagnostics`` (status ``<node>: segment`` with ``state = abandoned``, WARN).

Each new ``target`` (latched) ends the current segment (completed or not) -- its metrics go to
``diagnostics`` (status ``<node>: segment``, the SegmentMetrics as key/values) and to
``<output_dir>/metrics.csv`` -- and begins the next one from the measured hand. A target that
``planner.check_target`` refuses (NaN/inf, out of reach) is logged, counted and ignored; the
current segment goes on. Bad ``joint_states`` (wrong length, unknown names, NaN) are rejected
with a throttled log line and counted (health status on ``diagnostics`` every
``diagnostics_period``).

Restarts (radial reaching, practices) -- services (std_srvs/Trigger), answered when the arm has
settled at the posture (or ``home_timeout`` passed, success False):
  ``go_home``           end the current segment and command the home posture;
  ``go_segment_start``  end it and command the posture the last segment started from.
Memory: loaded from ``memory_file`` (default ``<output_dir>/memory.npz``) if it exists (a
corrupt or mismatched file stops start-up with a clear message); saved atomically
(ArtformsPlanner.save_memory: temp file, fsync, rename; the K field beside it) every ``autosave_period`` s and on shutdown. Services
``save_memory`` and ``clear_memory`` (std_srvs/Trigger). On shutdown ``summary.json``
(metrics.summarize, plus the DDS step rate: ``steps_per_second`` = this process's planning
steps / its active stepping time, i.e. the time segments were being worked on;
``run_wall_time_s`` is the process's whole life). With ``resume`` (default) an existing
metrics.csv is appended to, so a PRIM restarted after a crash continues its run.

``markers`` (visualization_msgs/MarkerArray in ``frame_id``): the arm as a LINE_STRIP plus a
SPHERE_LIST of its joints, coloured by the local training level (Appendix F part V: grey,
white, green, yellow, red, blue with increasing experience; level = mean update count of the
LTM cells at the current context, bins 0 | <2 | <8 | <32 | <128 | >=128), the target (sphere),
obstacles (cylinders) and the last contact. Published at each segment end and at most
``marker_rate`` Hz.

Obstacles (``obstacle``: centre, z > 0 the radius, else ``obstacle_radius``) are presented to
the planner's retina (``planner.add_obstacle``, section 5.3); contacts (``contact``) mark the
retina (``planner.touch``, the touch sheath of section 5.3.2.1). Both are counted and drawn.

Run: ``artforms_prim --ros-args -p config_file:=seed_3joint_chained.yaml -p output_dir:=runs/x``
(``ros2 run artforms_ros artforms_prim ...`` on a distribution).
"""

from __future__ import annotations

import csv
import math
import sys
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.node import Node
from rclpy.task import Future

from .config import Config, kv_for_segment
from .errors import ConfigError, JointStateError, TargetError
from .metrics import CSV_FIELDS, SegmentMetrics, summarize, write_summary
from .planner import ArtformsPlanner, Proposal, parameter_arrays
from .ros_util import finite_hand

NODE_NAME = "artforms_prim"
RUNTIME_CHANGEABLE = {"eta", "lambda", "joint_scale", "step_length", "agc_threshold_deg", "agc_low", "agc_high",
                      "agc_iterations", "agc_max_gain", "max_step_deg", "heuristic_mode", "fallback_heuristic_mode",
                      "heuristic_tries", "phi_0_deg", "phi_90_deg", "noise", "no_adaptive_critic", "teacher",
                      "constraints", "kv", "acura", "max_steps_per_segment"}
# Appendix F part V colours, by increasing experience
LEVEL_BOUNDS = (0.0, 2.0, 8.0, 32.0, 128.0)
LEVEL_COLOURS = ((0.5, 0.5, 0.5), (1.0, 1.0, 1.0), (0.0, 0.8, 0.0), (1.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.3, 1.0))
LEVEL_NAMES = ("grey", "white", "green", "yellow", "red", "blue")


def experience_level(exp: float) -> int:
    """Index into LEVEL_COLOURS for a mean update count: 0 grey (untrained) .. 5 blue."""
    if exp <= LEVEL_BOUNDS[0]:
        return 0
    for i, b in enumerate(LEVEL_BOUNDS[1:], 1):
        if exp < b:
            return i
    return 5


@dataclass
class _Pending:
    kind: str                 # "step" | "move"
    cmd: np.ndarray
    theta0: np.ndarray
    hand0: np.ndarray
    proposal: Proposal | None
    t_sent: float
    hand_seq: int
    js_seq: int
    discard: bool = False
    future: Future | None = None
    timeout: float = 0.0


class _MetricsAppender:
    """metrics.csv, one flushed row per segment; appends to an existing file when resuming."""

    def __init__(self, path: Path, resume: bool):
        self.path = path
        self.rows: list[SegmentMetrics] = []
        if resume and path.is_file() and path.stat().st_size > 0:
            self.rows = read_metric_rows(path)
            self._f = open(path, "a", newline="")
            self._w = csv.DictWriter(self._f, fieldnames=CSV_FIELDS)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._f = open(path, "w", newline="")
            self._w = csv.DictWriter(self._f, fieldnames=CSV_FIELDS)
            self._w.writeheader()
            self._f.flush()

    def write(self, m: SegmentMetrics) -> None:
        self.rows.append(m)
        self._w.writerow(asdict(m))
        self._f.flush()

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()


def read_metric_rows(path: Path) -> list[SegmentMetrics]:
    """SegmentMetrics rows of a metrics.csv (an incomplete last line, e.g. after SIGKILL, is dropped)."""
    conv = {}
    for f in fields(SegmentMetrics):
        t = str(f.type)
        conv[f.name] = (int if t == "int" else float if t == "float" else (lambda v: v == "True") if t == "bool"
                        else str)
    rows = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            try:
                rows.append(SegmentMetrics(**{k: conv[k](r[k]) for k in CSV_FIELDS}))
            except (KeyError, TypeError, ValueError):
                continue
    return rows


def _warm_up(cfg: Config) -> None:
    """Load the numba kernels now (from their cache) so the first segment's timing is not skewed."""
    pl = ArtformsPlanner(cfg)
    th = pl.arm.clamp(pl.home)
    h = pl.arm.hand(th)
    try:
        tgt = next(t for t in cfg["targets"] if pl.arm.reachable(t))
    except StopIteration:
        return
    pl.begin_segment(h, tgt)
    prop = pl.propose(th, h)
    pl.observe(th, h, prop.command, pl.arm.hand(prop.command), prop)
    pl.end_segment(False, segment=0, target_index=0, wall_time_s=0.0)
    pl.local_experience(th, prop.direction)


class PrimNode(Node):
    """The PRIM node. ``**kwargs`` go to rclpy's Node (context=, parameter_overrides=, ...)."""

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs: Any):
        super().__init__(node_name, **kwargs)
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Point
        from sensor_msgs.msg import JointState
        from std_srvs.srv import Trigger
        from visualization_msgs.msg import MarkerArray

        from .ros_contract import qos_profile
        from .ros_params import load_node_config
        from .ros_util import JointStateFilter, Throttle, qos

        self.t_start = time.monotonic()
        self.done = False
        self.exit_code = 0
        setup = load_node_config(self, NODE_NAME, apply=self._apply_config,
                                 runtime=("step_timeout", "settle_tolerance_deg", "settle_velocity", "hand_timeout",
                                          "marker_rate", "home_timeout"))
        self.setup = setup
        self.cfg: Config = setup.cfg
        self.p = setup.params
        self.names = setup.joint_names
        self.out_dir = Path(self.p["output_dir"])
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.memory_path = Path(self.cfg["memory_file"]) if self.cfg["memory_file"] else self.out_dir / "memory.npz"
        if self.memory_path.is_file():  # MemoryFileError: fatal, with a clear message
            self.planner = ArtformsPlanner.from_memory(self.cfg, self.memory_path)
            self.get_logger().info(f"memory loaded from {self.memory_path}: {self.planner.ltm.memory_vectors()} "
                                   f"vectors (K field: {self.planner.kcmac.memory_vectors()})")
        else:
            self.planner = ArtformsPlanner(self.cfg)
        _warm_up(self.cfg)
        self.metrics = _MetricsAppender(self.out_dir / "metrics.csv", bool(self.p["resume"]))
        self.filter = JointStateFilter(self.names)
        self.throttle = Throttle(2.0)
        self.counts: dict[str, int] = {"rejected_targets": 0, "rejected_hand": 0, "hand_fallbacks": 0,
                                       "step_timeouts": 0, "no_move": 0, "abandoned_segments": 0, "contacts": 0,
                                       "publish_errors": 0, "autosaves": 0, "steps": 0}
        # state
        self.theta: np.ndarray | None = None
        self.vel: np.ndarray | None = None
        self.js_seq = 0
        self.prev_theta: np.ndarray | None = None
        self.hand: np.ndarray | None = None
        self.hand_t = -math.inf
        self.hand_seq = 0
        self.pending: _Pending | None = None
        self.mode = "idle"           # idle | stepping | reached | abandoned | moving
        self.target: np.ndarray | None = None
        self.waiting_target: np.ndarray | None = None
        self.next_target: np.ndarray | None = None
        self.seg_active = False
        self.seg_index = len(self.metrics.rows)
        self.seg_t0 = 0.0
        self.seg_active_time = 0.0
        self.seg_steps = 0
        self.seg_start_theta: np.ndarray | None = None
        self.active_time = 0.0       # time segments were being worked on (steps/s basis)
        self.obstacles: list[tuple[float, float, float]] = []
        self.last_contact: tuple[float, float] | None = None
        self._last_markers = -math.inf
        self._shut = False
        # publishers
        # depth 1000: the contract's reliable profile, with a history deep enough that a slow
        # subscriber (a recorder on a busy machine) catches up instead of losing commands
        self.pub_cmd = self.create_publisher(JointState, "joint_command", qos("joint_command", 1000))
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", qos("diagnostics"))
        self.pub_markers = self.create_publisher(MarkerArray, "markers", qos("markers"))
        # subscriptions: hand first (see the module docstring)
        self.create_subscription(Point, "hand_position", self._on_hand, qos("hand_position", 10))
        self.create_subscription(JointState, "joint_states", self._on_joint_states, qos("joint_states", 10))
        # latched (transient local) as the contract says; depth 10 on this side so that targets
        # arriving close together (several publishers, a burst) are all seen, in order
        self.create_subscription(Point, "target", self._on_target, qos("target", 10))
        self.create_subscription(Point, "obstacle", self._on_obstacle, qos_profile("latched", 32))
        self.create_subscription(Point, "contact", self._on_contact, qos("contact", 10))
        # services
        self.create_service(Trigger, "~/save_memory", self._srv_save)
        self.create_service(Trigger, "~/clear_memory", self._srv_clear)
        # the restart services await the arm settling: they need a callback group of their own,
        # or the default (mutually exclusive) group would block the joint_states callbacks
        from rclpy.callback_groups import MutuallyExclusiveCallbackGroup

        moves = MutuallyExclusiveCallbackGroup()
        self.create_service(Trigger, "~/go_home", self._srv_go_home, callback_group=moves)
        self.create_service(Trigger, "~/go_segment_start", self._srv_go_segment_start, callback_group=moves)
        # timers
        # one timer does everything periodic (every entity costs the executor time on each wait)
        self._next_autosave = self.t_start + float(self.p["autosave_period"])
        self._next_health = self.t_start + float(self.p["diagnostics_period"])
        self.create_timer(0.02, self._on_tick)
        self._cmd_msg = JointState()
        self._cmd_msg.name = list(self.names)
        self.get_logger().info(
            f"ARTFORMS planner: {self.cfg.n} joints {self.names}, memory {self.memory_path} "
            f"({self.planner.ltm.memory_vectors()} vectors), output {self.out_dir}, config {setup.config_path}")

    # -- configuration at run time --------------------------------------------------------------
    def _apply_config(self, cfg: Config) -> None:
        changed = {k for k in cfg if cfg[k] != self.cfg[k]}
        bad = sorted(changed - RUNTIME_CHANGEABLE)
        if bad:
            raise ConfigError(f"{bad} cannot change while {self.get_name()} runs; restart it")
        self.planner.cfg = cfg
        self.planner.fp, self.planner.ip = parameter_arrays(cfg)
        self.planner.kv[:] = np.asarray(cfg["kv"], dtype=np.float64)
        self.cfg = cfg
        self.get_logger().info(f"parameters changed: {sorted(changed)}")

    # -- callbacks ------------------------------------------------------------------------
    def _on_hand(self, msg) -> None:
        hand = finite_hand(self, msg)
        if hand is None:
            return
        self.hand = hand
        self.hand_t = time.monotonic()
        self.hand_seq += 1
        if self.pending is not None:
            self._try_step(self.hand_t)

    def _on_joint_states(self, msg) -> None:
        try:
            theta = self.filter.position(msg)
        except JointStateError as e:
            if self.throttle.ok("bad_js"):
                self.get_logger().warning(f"joint_states rejected: {e} [{self.filter.rejected_total} so far]")
            return
        self.prev_theta = self.theta
        self.theta = theta
        self.vel = self.filter.velocity(msg)
        self.js_seq += 1
        now = time.monotonic()
        if self.waiting_target is not None:
            t, self.waiting_target = self.waiting_target, None
            self._begin_segment(t, now)
        self._try_step(now)

    def _on_target(self, msg) -> None:
        t = (msg.x, msg.y)
        try:
            tgt = self.planner.check_target(t)
        except TargetError as e:
            self.counts["rejected_targets"] += 1
            self.get_logger().warning(f"target rejected and ignored: {e} "
                                      f"[{self.counts['rejected_targets']} rejected so far]")
            self._publish_diag_status("target", {"state": "rejected", "x": msg.x, "y": msg.y, "reason": str(e)},
                                      level=1, message="target rejected")
            return
        now = time.monotonic()
        if self.pending is not None:
            # finish (and learn) the move in flight first: its hand may be the one that reached
            self.next_target = tgt
            self._try_step(now)
            return
        self._switch_target(tgt, now)

    def _switch_target(self, tgt: np.ndarray, now: float) -> None:
        self.next_target = None
        self._end_segment(now)
        if self.theta is None:
            self.waiting_target = tgt
            self.get_logger().info(f"target ({tgt[0]:.3f}, {tgt[1]:.3f}) received; waiting for joint_states")
            return
        self._begin_segment(tgt, now)
        self._try_step(now)

    def _on_obstacle(self, msg) -> None:
        if not all(math.isfinite(v) for v in (msg.x, msg.y, msg.z)):
            if self.throttle.ok("bad_obstacle"):
                self.get_logger().warning("obstacle rejected: not finite")
            return
        if any(abs(o[0] - msg.x) < 1e-9 and abs(o[1] - msg.y) < 1e-9 for o in self.obstacles):
            return
        radius = float(msg.z) if msg.z > 0 else float(self.cfg["obstacle_radius"])
        self.obstacles.append((msg.x, msg.y, radius))
        self.planner.add_obstacle((msg.x, msg.y), radius)
        self.get_logger().info(f"obstacle at ({msg.x:.3f}, {msg.y:.3f}) radius {radius:.3f} lu presented to the "
                               "retina (R-CMAC)")

    def _on_contact(self, msg) -> None:
        if not (math.isfinite(msg.x) and math.isfinite(msg.y)):
            return
        self.counts["contacts"] += 1
        self.last_contact = (msg.x, msg.y)
        self.planner.touch((msg.x, msg.y))

    def _on_tick(self) -> None:
        now = time.monotonic()
        pend = self.pending
        if pend is not None and pend.kind == "move" and now - pend.t_sent > pend.timeout:
            self.pending = None
            self.mode = "idle"
            self.get_logger().warning(f"the arm did not settle at the requested posture within {pend.timeout} s")
            if pend.future is not None and not pend.future.done():
                pend.future.set_result(False)
        elif pend is not None or self.mode == "stepping":
            self._try_step(now)
        if self.p["autosave_period"] > 0 and now >= self._next_autosave:
            self._next_autosave = now + float(self.p["autosave_period"])
            self._autosave()
        if now >= self._next_health:
            self._next_health = now + float(self.p["diagnostics_period"])
            self._publish_health()
        rate = float(self.p["marker_rate"])
        if rate > 0 and now - self._last_markers >= 1.0 / rate and self.theta is not None:
            self._publish_markers(now)

    # -- stepping -------------------------------------------------------------------------
    def _current_hand(self, now: float) -> np.ndarray:
        assert self.theta is not None
        if self.hand is not None and now - self.hand_t <= self.p["hand_timeout"]:
            return self.hand
        self.counts["hand_fallbacks"] += 1
        if self.throttle.ok("hand_stale"):
            self.get_logger().warning("hand_position is stale or missing: using forward kinematics of the measured "
                                      f"posture [{self.counts['hand_fallbacks']} times so far]")
        return self.planner.arm.hand(self.theta)

    def _settled(self, pend: _Pending) -> bool:
        theta = self.theta
        tol = math.radians(self.p["settle_tolerance_deg"])
        if float(np.max(np.abs(theta - pend.cmd))) <= tol:
            return True
        if self.js_seq <= pend.js_seq or float(np.max(np.abs(theta - pend.theta0))) <= tol:
            return False   # no new sample yet, or the arm has not moved (a sample from before the command)
        if self.vel is not None:
            return bool(np.all(np.abs(self.vel) <= self.p["settle_velocity"]))
        return (self.prev_theta is not None and self.js_seq >= pend.js_seq + 2
                and float(np.max(np.abs(theta - self.prev_theta))) <= tol)

    def _try_step(self, now: float) -> None:
        if self.theta is None:
            return
        pend = self.pending
        if pend is not None:
            timed_out = now - pend.t_sent >= self.p["step_timeout"]
            if pend.kind == "move":
                if self._settled(pend):
                    self.pending = None
                    self.mode = "idle"
                    if pend.future is not None and not pend.future.done():
                        pend.future.set_result(True)
                    if self.next_target is not None:
                        self._switch_target(self.next_target, now)
                return
            if not timed_out and not self._settled(pend):
                return
            hand_live = self.hand is not None and now - self.hand_t <= self.p["hand_timeout"]
            if hand_live and self.hand_seq <= pend.hand_seq and not timed_out:
                return   # wait for the hand that belongs to this posture
            if timed_out:
                self.counts["step_timeouts"] += 1
            hand1 = self.hand if hand_live else self._current_hand(now)
            self.pending = None
            if not pend.discard and pend.proposal is not None:
                self.planner.observe(pend.theta0, pend.hand0, self.theta, hand1, pend.proposal)
                self.counts["steps"] += 1
            if self.next_target is not None:
                self._switch_target(self.next_target, now)
                return
        else:
            hand1 = self._current_hand(now) if self.mode == "stepping" else None
        if self.mode != "stepping":
            return
        if self.planner.reached(hand1):
            self._stop_segment_clock(now, "reached")
            self._publish_markers(now)
            return
        if self.seg_steps >= self.cfg["max_steps_per_segment"]:
            self._stop_segment_clock(now, "abandoned")
            self.counts["abandoned_segments"] += 1
            self.get_logger().warning(f"segment {self.seg_index}: no success after {self.seg_steps} steps; holding")
            self._publish_diag_status("segment", {"state": "abandoned", "segment": self.seg_index,
                                                  "steps": self.seg_steps}, level=1, message="segment abandoned")
            return
        prop = None
        for _ in range(3):
            self.seg_steps += 1
            prop = self.planner.propose(self.theta, hand1)
            if prop.ok:
                break
        if prop is None or not prop.ok:
            self.counts["no_move"] += 1
            return   # retried from the tick timer
        self._send(prop.command)
        self.pending = _Pending("step", prop.command, self.theta.copy(), np.array(hand1, dtype=np.float64), prop, now,
                                self.hand_seq, self.js_seq)

    def _send(self, cmd: np.ndarray) -> None:
        from .ros_util import safe_publish

        m = self._cmd_msg
        m.header.stamp = self.get_clock().now().to_msg()
        m.position = cmd.tolist()
        safe_publish(self.pub_cmd, m, self.counts)

    # -- segments ---------------------------------------------------------------------------
    def _target_index(self, t: np.ndarray) -> int:
        for i, c in enumerate(self.cfg["targets"]):
            if abs(c[0] - t[0]) < 1e-6 and abs(c[1] - t[1]) < 1e-6:
                return i
        return -1

    def _begin_segment(self, tgt: np.ndarray, now: float) -> None:
        hand = self._current_hand(now)
        if self.cfg["kv_schedule"]:
            self.planner.kv[:] = np.asarray(kv_for_segment(self.cfg, self.seg_index), dtype=np.float64)
        self.planner.begin_segment(hand, tgt)
        self.target = tgt
        self.seg_active = True
        self.seg_t0 = now
        self.seg_active_time = 0.0
        self.seg_steps = 0
        self.seg_start_theta = self.theta.copy()
        self.mode = "stepping"

    def _stop_segment_clock(self, now: float, mode: str) -> None:
        if self.mode == "stepping":
            dt = now - self.seg_t0
            self.seg_active_time = dt
            self.active_time += dt
        self.mode = mode

    def _end_segment(self, now: float) -> SegmentMetrics | None:
        if not self.seg_active:
            return None
        self._stop_segment_clock(now, self.mode if self.mode != "stepping" else "idle")
        hand = self.hand if self.hand is not None else self.planner.arm.hand(self.theta)
        completed = bool(self.planner.reached(hand))
        m = self.planner.end_segment(completed, segment=self.seg_index, target_index=self._target_index(self.target),
                                     wall_time_s=self.seg_active_time)
        self.metrics.write(m)
        self.seg_active = False
        self.seg_index += 1
        if self.context.ok():
            self._publish_diag_status("segment", {"state": "completed" if completed else "failed",
                                                  **m.as_diagnostics()}, level=0 if completed else 1,
                                      message=f"segment {m.segment} {'completed' if completed else 'failed'}")
            self._publish_markers(now)
        return m

    # -- services -----------------------------------------------------------------------------
    async def _move_to(self, posture: np.ndarray | None, what: str, response):
        if self.theta is None or posture is None:
            response.success = False
            response.message = f"{what}: no {'joint_states' if self.theta is None else 'segment start'} yet"
            return response
        now = time.monotonic()
        self._end_segment(now)
        cmd = self.planner.arm.clamp(posture)
        fut = Future()
        self.mode = "moving"
        self._send(cmd)
        self.pending = _Pending("move", cmd, self.theta.copy(), np.zeros(2), None, now, self.hand_seq, self.js_seq,
                                future=fut, timeout=float(self.p["home_timeout"]))
        ok = await fut
        response.success = bool(ok)
        response.message = (f"{what}: at {np.degrees(cmd).round(3).tolist()} deg" if ok
                            else f"{what}: the arm did not settle within {self.p['home_timeout']} s")
        return response

    async def _srv_go_home(self, request, response):
        return await self._move_to(self.planner.home, "go_home", response)

    async def _srv_go_segment_start(self, request, response):
        return await self._move_to(self.seg_start_theta, "go_segment_start", response)

    def _srv_save(self, request, response):
        try:
            self.save_memory("service")
            response.success = True
            response.message = f"saved {self.planner.ltm.memory_vectors()} vectors to {self.memory_path}"
        except Exception as e:
            response.success = False
            response.message = f"saving {self.memory_path} failed: {e}"
        return response

    def _srv_clear(self, request, response):
        before = self.planner.ltm.memory_vectors()
        self.planner.ltm.clear()
        response.success = True
        response.message = f"memory cleared ({before} vectors before; {self.memory_path} keeps the old memory until " \
                           f"the next save)"
        self.get_logger().info(response.message)
        return response

    # -- persistence -----------------------------------------------------------------------------
    def save_memory(self, why: str) -> None:
        self.planner.save_memory(self.memory_path, metadata={"source": f"artforms_prim {why}",
                                                             "segments": self.seg_index,
                                                             "steps": self.planner.total_steps})

    def _autosave(self) -> None:
        try:
            self.save_memory("autosave")
            self.counts["autosaves"] += 1
        except Exception as e:
            self.get_logger().error(f"autosave to {self.memory_path} failed: {e}")

    def summary(self) -> dict[str, Any]:
        s = summarize(self.metrics.rows, memory_vectors=self.planner.ltm.memory_vectors(),
                      memory_fraction=self.planner.ltm.memory_fraction(), wall_time_s=self.active_time,
                      total_steps=self.planner.total_steps)
        s["run_wall_time_s"] = time.monotonic() - self.t_start
        s["steps_per_second_basis"] = "planning steps of this PRIM process / its active stepping time (DDS)"
        s["memory_file"] = str(self.memory_path)
        s.update({k: v for k, v in self.counts.items() if k != "steps"})
        s.update({f"joint_states_{k}": v for k, v in self.filter.stats().items()})
        return s

    def on_shutdown(self) -> None:
        """End the open segment, write summary.json, save the memory (run_node calls this)."""
        if self._shut:
            return
        self._shut = True
        now = time.monotonic()
        try:
            self._end_segment(now)
        finally:
            self.metrics.close()
            s = self.summary()
            write_summary(self.out_dir / "summary.json", s)
            self.save_memory("shutdown")
            print(f"[{NODE_NAME}] saved memory {self.memory_path} ({s['memory_vectors']} vectors), "
                  f"{self.out_dir / 'summary.json'}; {s['total_steps']} steps at {s['steps_per_second']:.0f} steps/s",
                  file=sys.stderr, flush=True)

    # -- diagnostics and markers ---------------------------------------------------------------
    def _publish_diag_status(self, what: str, values: dict, level: int = 0, message: str = "") -> None:
        from .ros_util import diag_array, diag_status, safe_publish

        safe_publish(self.pub_diag, diag_array(self, [diag_status(f"{self.get_name()}: {what}", values, level,
                                                                  message)]), self.counts)

    def _publish_health(self) -> None:
        vals = {"mode": self.mode, "segments": self.seg_index, "total_steps": self.planner.total_steps,
                "memory_vectors": self.planner.ltm.memory_vectors(),
                "steps_per_second": self.planner.total_steps / self.active_time if self.active_time > 0 else 0.0,
                **self.counts, **self.filter.stats()}
        self._publish_diag_status("health", vals)

    def _publish_markers(self, now: float) -> None:
        if self.theta is None or not self.context.ok():
            return
        from .ros_util import safe_publish

        self._last_markers = now
        safe_publish(self.pub_markers, self.markers(), self.counts)

    def markers(self):
        from geometry_msgs.msg import Point
        from std_msgs.msg import ColorRGBA
        from visualization_msgs.msg import Marker, MarkerArray

        stamp = self.get_clock().now().to_msg()
        frame = str(self.p["frame_id"])
        theta = self.theta
        hand = self.hand if self.hand is not None else self.planner.arm.hand(theta)
        if self.target is not None and float(np.hypot(*(self.target - hand))) > 1e-9:
            d = (self.target - hand) / float(np.hypot(*(self.target - hand)))
        else:
            d = np.array([1.0, 0.0])
        level = experience_level(self.planner.local_experience(theta, d))
        r, g, b = LEVEL_COLOURS[level]
        colour = ColorRGBA(r=r, g=g, b=b, a=1.0)

        def marker(ns: str, mid: int, mtype: int, scale: float, col=colour) -> Marker:
            m = Marker()
            m.header.frame_id = frame
            m.header.stamp = stamp
            m.ns, m.id, m.type, m.action = ns, mid, mtype, Marker.ADD
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = m.scale.z = scale
            m.color = col
            return m

        pts = [Point(x=float(x), y=float(y), z=0.0) for x, y in self.planner.arm.positions(theta)]
        arm = marker("arm", 0, Marker.LINE_STRIP, 0.3)
        arm.points = pts
        arm.text = LEVEL_NAMES[level]
        joints = marker("arm", 1, Marker.SPHERE_LIST, 0.8)
        joints.points = pts
        out = [arm, joints]
        if self.target is not None:
            t = marker("target", 0, Marker.SPHERE, 2.0 * float(self.cfg["acura"]),
                       ColorRGBA(r=1.0, g=0.5, b=0.0, a=0.8))
            t.pose.position.x, t.pose.position.y = float(self.target[0]), float(self.target[1])
            out.append(t)
        for i, (x, y, rad) in enumerate(self.obstacles):
            o = marker("obstacles", i, Marker.CYLINDER, 1.0, ColorRGBA(r=0.6, g=0.2, b=0.8, a=0.6))
            o.pose.position.x, o.pose.position.y = float(x), float(y)
            o.scale.x = o.scale.y = 2.0 * rad
            o.scale.z = 0.2
            out.append(o)
        if self.last_contact is not None:
            c = marker("contact", 0, Marker.SPHERE, 0.6, ColorRGBA(r=1.0, g=0.0, b=1.0, a=1.0))
            c.pose.position.x, c.pose.position.y = float(self.last_contact[0]), float(self.last_contact[1])
            out.append(c)
        ma = MarkerArray()
        ma.markers = out
        return ma


def main(args: list[str] | None = None) -> int:
    from .ros_util import run_node

    return run_node(lambda: PrimNode(), args, NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
