"""``artforms_prim``: the PRIM level (the ARTFORMS-2 planner) as a ROS 2 node.

A thin node: messages are validated and turned into numbers, :class:`artforms_ros.core.stepper.Stepper`
decides (command in flight, settle, timeout, what is trained, segment bookkeeping; see its
docstring) and the node publishes what it decides. ``hand_position`` (a Point, PointStamped or
PoseStamped: ``hand_type``) is subscribed before ``joint_states`` (SERVO publishes the hand
first), so the hand belonging to a posture is normally in hand when the posture arrives.

The wire is in the robot's joint convention: PRIM maps ``joint_states`` to the planner's (180
deg = straight) and its ``joint_command`` back with the configuration's ``joint_directions`` /
``joint_offsets_deg`` (artforms_ros/core/joint_map.py), joints matched by name (a JointState without
names is refused when ``joint_names`` are configured). Nothing else in PRIM sees the robot's
angles: the memory, the stops, the markers and the services are in the planner's convention.

Inputs are validated against the configured arm and refused with a throttled log line and a
counter (health status on ``diagnostics`` every ``diagnostics_period``): joint_states of the
wrong length, unknown names, non-finite or beyond the stops by more than ``joint_margin_deg``;
non-finite hand positions; targets that ``planner.check_target`` refuses (NaN/inf, out of
reach); obstacles that are not finite, whose radius is not in (0, reach] or that lie farther
than reach + radius from the base (they can never touch the arm), beyond the retina's capacity.
A second publisher on ``joint_states``, ``joint_command`` or ``target`` (another run on the
domain, a stray tool) is reported loudly (ERROR, throttled; ``extra_publishers`` count).

Each new ``target`` ends the current segment (completed or not) -- its metrics go to
``diagnostics`` (status ``<node>: segment``, the SegmentMetrics as key/values, key ``state``
one of ``completed|failed|abandoned``) and to ``<output_dir>/metrics.csv`` -- and begins the
next one. A target whose ``z`` equals that of the segment in progress (TASK numbers its targets
in ``z``) at the same place is a repeat: acknowledged, not restarted. Every accepted target is
acknowledged (status ``<node>: target``, ``state = accepted``, ``seq`` = its z).

Restarts (std_srvs/Trigger, answered when the arm has settled or ``home_timeout`` passed):
``go_home`` and ``go_segment_start``. Memory: loaded from ``memory_file`` (default
``<output_dir>/memory.npz``) if it exists (a corrupt or mismatched file stops start-up);
saved atomically after ``autosave_segments`` segments, then every ``autosave_segments``
segments and every ``autosave_period`` s, and on shutdown; services ``save_memory`` and
``clear_memory``. On shutdown ``summary.json`` (metrics.summarize plus this process's step
rate: planning steps / active stepping time). With ``resume`` (default) an existing
metrics.csv is continued; the start-up line says what is resumed.

``markers`` (visualization_msgs/MarkerArray in ``frame_id``, lu scaled by ``marker_scale``): a
DELETEALL first, then the arm as a LINE_STRIP plus a SPHERE_LIST of its joints, coloured by the
local training level (grey, white, green, yellow, red, blue with increasing experience; level =
mean update count of the LTM cells at the current context, bins 0 | <2 | <8 | <32 | <128 |
>=128), a TEXT_VIEW_FACING label naming the level, the target, obstacles and the last contact.
Published at each segment end and at most ``marker_rate`` Hz.

Run: ``artforms_prim --ros-args -p config_file:=seed_3joint_chained.yaml -p output_dir:=runs/x``
(``ros2 run artforms_ros artforms_prim ...`` on a distribution).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.node import Node
from rclpy.task import Future

from artforms_ros.core.config import Config
from artforms_ros.core.constraints import MAX_OBSTACLES
from artforms_ros.core.contract import DIAGNOSTICS_TOPIC, KEY_SEQ, KEY_STATE, SegmentState, StatusKind, status_name
from artforms_ros.core.errors import TargetError
from artforms_ros.core.metrics import MetricsWriter, SegmentMetrics, summarize, write_summary
from artforms_ros.core.planner import ArtformsPlanner, parameter_arrays
from artforms_ros.ros.inputs import finite_hand, planner_posture
from artforms_ros.ros.persistence import autosave
from artforms_ros.core.stepper import Mode, Stepper, StepperSettings
from artforms_ros.ros.prim_params import NODE_NAME, PARAMS

#: topics on which PRIM expects exactly one publisher (SERVO; PRIM itself; TASK)
SINGLE_PUBLISHER_TOPICS = ("joint_states", "joint_command", "target")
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


def warm_up(cfg: Config) -> None:
    """Run one planning step of a throw-away planner so the numba kernels are loaded (compiled or
    from their cache) before PRIM reports that it is up: the first segment is not skewed."""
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

        from artforms_ros.ros.hand import hand_message_type
        from artforms_ros.ros.ros_contract import qos, qos_profile
        from artforms_ros.ros.ros_params import load_node_config
        from artforms_ros.ros.ros_sources import ControlGuard
        from artforms_ros.ros.inputs import JointStateFilter, Throttle

        self.t_start = time.monotonic()
        self.done = False
        self.exit_code = 0
        self.setup = setup = load_node_config(self, PARAMS, apply=self._apply_config)
        self.cfg: Config = setup.cfg
        self.p, self.names = setup.params, setup.joint_names
        # the robot's joint convention <-> the planner's, applied here and nowhere else in PRIM:
        # joint_states in (to_planner), joint_command out (to_robot)
        self.jmap = setup.jmap
        self.out_dir = Path(self.p["output_dir"])
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.memory_path = Path(self.cfg["memory_file"]) if self.cfg["memory_file"] else self.out_dir / "memory.npz"
        if self.memory_path.is_file():  # MemoryFileError: fatal, with a clear message
            self.planner = ArtformsPlanner.from_memory(self.cfg, self.memory_path)
        else:
            self.planner = ArtformsPlanner(self.cfg)
        from artforms_ros.ros.node_main import warming_up

        with warming_up(self.get_logger(), "PRIM"):
            warm_up(self.cfg)
        self.metrics = MetricsWriter(self.out_dir / "metrics.csv", append=bool(self.p["resume"]))
        # the filter sees the wire (robot convention): the stops are mapped to it
        lo, hi = self.jmap.limits_to_robot(self.planner.arm.min_joints, self.planner.arm.max_joints)
        self.filter = JointStateFilter(self.names, lo, hi, math.radians(float(self.p["joint_margin_deg"])))
        self.throttle = Throttle(2.0)
        self.counts: dict[str, int] = {"rejected_targets": 0, "rejected_hand": 0, "rejected_obstacles": 0,
                                       "rejected_contacts": 0, "contacts": 0, "publish_errors": 0, "autosaves": 0,
                                       "extra_publishers": 0, "repeated_targets": 0, "joint_commands": 0}
        self._hand_limit = 1.1 * float(self.planner.arm.reach)   # a measured hand cannot be farther out
        self.stepper = Stepper(self.planner, self, self._settings(), first_segment=len(self.metrics.rows),
                               counts=self.counts)
        self.obstacles: list[tuple[float, float, float]] = []
        self.last_contact: tuple[float, float] | None = None
        self._last_markers = -math.inf
        self._shut = False
        # depth 1000: the contract's reliable profile, with a history deep enough that a slow
        # subscriber (a recorder on a busy machine) catches up instead of losing commands
        self.pub_cmd = self.create_publisher(JointState, "joint_command", qos("joint_command", 1000))
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos(DIAGNOSTICS_TOPIC, 100))
        self.pub_markers = self.create_publisher(MarkerArray, "markers", qos("markers"))
        # subscriptions: hand first (see the module docstring)
        self.create_subscription(hand_message_type(str(self.p["hand_type"])), "hand_position", self._on_hand,
                                 qos("hand_position", 10))
        self.create_subscription(JointState, "joint_states", self._on_joint_states, qos("joint_states", 10))
        # latched (transient local) as the contract says; depth 10 on this side so that targets
        # arriving close together are all seen, in order (TASK re-issues one that is lost)
        # control inputs (targets, obstacles, the services, parameter writes) only from control_sources
        self.control = control = ControlGuard(self, self.p["control_sources"], self.counts)
        control.subscribe(Point, "target", self._on_target, qos("target", 10))
        control.subscribe(Point, "obstacle", self._on_obstacle, qos_profile("latched", 32))
        self.create_subscription(Point, "contact", self._on_contact, qos("contact", 10))
        control.service(Trigger, "~/save_memory", self._srv_save)
        control.service(Trigger, "~/clear_memory", self._srv_clear)
        # the restart services await the arm settling: they need a callback group of their own,
        # or the default (mutually exclusive) group would block the joint_states callbacks
        from rclpy.callback_groups import MutuallyExclusiveCallbackGroup

        moves = MutuallyExclusiveCallbackGroup()
        control.service(Trigger, "~/go_home", self._srv_go_home, callback_group=moves)
        control.service(Trigger, "~/go_segment_start", self._srv_go_segment_start, callback_group=moves)
        control.guard_parameter_writes()
        # one timer does everything periodic (every entity costs the executor time on each wait)
        self._next_autosave = self.t_start + float(self.p["autosave_period"])
        self._memory_edits = 0   # clear_memory calls: a change that trains no step
        self._saved_state: tuple[int, int] | None = (self.planner.total_steps, 0) if self.memory_path.is_file() else None
        self._next_autosave_segment = int(self.p["autosave_segments"]) + self.stepper.seg_index
        self._next_health = self.t_start + float(self.p["diagnostics_period"])
        self._next_graph_check = self.t_start + 1.0
        self.create_timer(0.02, self._on_tick)
        self._cmd_msg = JointState()
        self._cmd_msg.name = list(self.names)
        resumed = (f"resuming: {len(self.metrics.rows)} segments in {self.metrics.path}, memory {self.memory_path} "
                   f"with {self.planner.ltm.memory_vectors()} vectors (K field {self.planner.kcmac.memory_vectors()})"
                   if self.metrics.rows or self.memory_path.is_file() else "starting fresh (no memory, no metrics)")
        self.get_logger().info(
            f"ARTFORMS planner ready: {self.cfg.n} joints {self.names}, joint mapping {self.jmap.describe()}, hand "
            f"as {self.p['hand_type']}, output {self.out_dir}, config {setup.config_path}; {resumed}")

    # -- stepper <-> node ---------------------------------------------------------------------------
    def _settings(self) -> StepperSettings:
        p = self.p
        return StepperSettings(step_timeout=float(p["step_timeout"]),
                               settle_tolerance=math.radians(float(p["settle_tolerance_deg"])),
                               settle_velocity=float(p["settle_velocity"]), hand_timeout=float(p["hand_timeout"]),
                               follow_margin=math.radians(float(p["follow_margin_deg"])))

    # the stepper's state as the node shows it (the markers, in-process tests)
    @property
    def theta(self) -> np.ndarray | None:
        return self.stepper.theta

    @property
    def mode(self) -> Mode:
        return self.stepper.mode

    @property
    def seg_steps(self) -> int:
        return self.stepper.seg_steps

    def send(self, cmd: np.ndarray) -> None:
        from artforms_ros.ros.ros_contract import safe_publish

        m = self._cmd_msg
        m.header.stamp = self.get_clock().now().to_msg()
        m.position = self.jmap.to_robot(cmd).tolist()
        if safe_publish(self.pub_cmd, m, self.counts):
            # every command published (planning steps, restart moves, and steps that time out or
            # that the arm does not follow, which are not trained and not counted as steps)
            self.counts["joint_commands"] += 1

    def segment_ended(self, m: SegmentMetrics, completed: bool) -> None:
        self.metrics.write(m)
        if self.context.ok():
            state = SegmentState.COMPLETED if completed else SegmentState.FAILED
            self._publish_diag_status(StatusKind.SEGMENT, {KEY_STATE: state.value, KEY_SEQ: self._seq_text(),
                                                           **m.as_diagnostics()},
                                      level=0 if completed else 1,
                                      message=f"segment {m.segment} {'completed' if completed else 'failed'}")
            self._publish_markers(time.monotonic())
        if self.p["autosave_segments"] > 0 and self.stepper.seg_index >= self._next_autosave_segment:
            self._next_autosave_segment = self.stepper.seg_index + int(self.p["autosave_segments"])
            self._autosave()

    def segment_reached(self, segment: int) -> None:
        self._publish_markers(time.monotonic())

    def segment_abandoned(self, segment: int, steps: int) -> None:
        self.get_logger().warning(f"segment {segment}: no success after {steps} steps; holding")
        self._publish_diag_status(StatusKind.SEGMENT, {KEY_STATE: SegmentState.ABANDONED.value, "segment": segment,
                                                       "steps": steps, KEY_SEQ: self._seq_text()},
                                  level=1, message="segment abandoned")

    def hand_stale(self, count: int) -> None:
        if self.throttle.ok("hand_stale"):
            self.get_logger().warning("hand_position is stale or missing: using forward kinematics of the measured "
                                      f"posture [{count} times so far]")

    def move_timed_out(self, timeout: float) -> None:
        self.get_logger().warning(f"the arm did not settle at the requested posture within {timeout} s")

    def _seq_text(self) -> str:
        return f"{self.stepper.target_tag:g}"

    # -- configuration at run time --------------------------------------------------------------
    def _apply_config(self, cfg: Config) -> None:
        """Take a new configuration that differs only in RUNTIME parameters (ros_params checked)."""
        changed = {k for k in cfg if cfg[k] != self.cfg[k]}
        self.planner.cfg = cfg
        self.planner.fp, self.planner.ip = parameter_arrays(cfg)
        self.planner.kv[:] = np.asarray(cfg["kv"], dtype=np.float64)
        self.cfg = cfg
        self.get_logger().info(f"parameters changed: {sorted(changed)}")

    # -- callbacks ------------------------------------------------------------------------
    def _refuse(self, key: str, text: str) -> None:
        self.counts[key] = self.counts.get(key, 0) + 1
        if self.throttle.ok(key):
            self.get_logger().warning(f"{text} [{self.counts[key]} refused so far]")

    def _on_hand(self, msg) -> None:
        hand = finite_hand(msg, self._hand_limit, self.counts, warn=self.get_logger().warning, throttle=self.throttle)
        if hand is not None:
            self.stepper.on_hand(hand, time.monotonic())

    def _on_joint_states(self, msg) -> None:
        theta = planner_posture(msg, self.filter, self.jmap, "joint_states", warn=self.get_logger().warning,
                                throttle=self.throttle)
        if theta is None:
            return
        v = self.filter.velocity(msg)
        self.stepper.on_joint_states(theta, None if v is None else self.jmap.rate_to_planner(v), time.monotonic())

    def _target_index(self, t: np.ndarray) -> int:
        for i, c in enumerate(self.cfg["targets"]):
            if abs(c[0] - t[0]) < 1e-6 and abs(c[1] - t[1]) < 1e-6:
                return i
        return -1

    def _on_target(self, msg) -> None:
        try:
            tgt = self.planner.check_target((msg.x, msg.y))
            if not math.isfinite(msg.z):
                raise TargetError(f"target z (its sequence number) must be finite, got {msg.z}")
        except TargetError as e:
            self._refuse("rejected_targets", f"target rejected and ignored: {e}")
            if self.throttle.ok("target_diag"):
                self._publish_diag_status(StatusKind.TARGET, {KEY_STATE: SegmentState.REJECTED.value, "x": msg.x,
                                                              "y": msg.y, "reason": str(e),
                                                     "rejected_targets": self.counts["rejected_targets"]},
                                          level=1, message="target rejected")
            return
        st = self.stepper
        latest = st.latest_target()
        seq = float(msg.z)
        if seq != 0.0 and latest is not None and latest[1] == seq and np.allclose(latest[0], tgt, atol=1e-9):
            self.counts["repeated_targets"] += 1     # a re-issue of the segment in progress
        else:
            if st.theta is None:
                self.get_logger().info(f"target ({tgt[0]:.3f}, {tgt[1]:.3f}) received; waiting for joint_states")
            st.on_target(tgt, self._target_index(tgt), time.monotonic(), tag=seq)
        self._publish_diag_status(StatusKind.TARGET, {KEY_STATE: SegmentState.ACCEPTED.value, KEY_SEQ: f"{seq:g}",
                                                      "x": float(tgt[0]), "y": float(tgt[1]),
                                                      "segment": st.seg_index})

    def _on_obstacle(self, msg) -> None:
        from artforms_ros.ros.inputs import check_obstacle

        try:
            ob = check_obstacle(msg, self.cfg["obstacle_radius"], float(self.planner.arm.reach), self.obstacles,
                                MAX_OBSTACLES)
        except TargetError as e:
            return self._refuse("rejected_obstacles", f"obstacle rejected: {e}")
        if ob is None:
            return
        self.obstacles.append(ob)
        self.planner.add_obstacle(ob[:2], ob[2])
        self.get_logger().info(f"obstacle at ({ob[0]:.3f}, {ob[1]:.3f}) radius {ob[2]:.3f} lu presented to the "
                               "retina (R-CMAC)")

    def _on_contact(self, msg) -> None:
        reach = float(self.planner.arm.reach)
        if not (math.isfinite(msg.x) and math.isfinite(msg.y)) or math.hypot(msg.x, msg.y) > reach * 1.01:
            return self._refuse("rejected_contacts", f"contact rejected: ({msg.x}, {msg.y}) is not a finite point "
                                                     "within the arm's reach")
        self.counts["contacts"] += 1
        self.last_contact = (msg.x, msg.y)
        self.planner.touch((msg.x, msg.y))

    def _on_tick(self) -> None:
        now = time.monotonic()
        self.control.poll()
        self.stepper.s = self._settings()
        self.stepper.tick(now)
        if self.p["autosave_period"] > 0 and now >= self._next_autosave:
            self._next_autosave = now + float(self.p["autosave_period"])
            if self._unsaved():      # an idle PRIM does not rewrite the same memory every period
                self._autosave()
        if now >= self._next_health:
            self._next_health = now + float(self.p["diagnostics_period"])
            self._publish_health()
        if now >= self._next_graph_check:
            self._next_graph_check = now + 1.0
            self._check_single_publishers()
        rate = float(self.p["marker_rate"])
        if rate > 0 and now - self._last_markers >= 1.0 / rate and self.theta is not None:
            self._publish_markers(now)

    def _check_single_publishers(self) -> None:
        """A second publisher on joint_states / joint_command / target: report it loudly."""
        for topic in SINGLE_PUBLISHER_TOPICS:
            infos = self.get_publishers_info_by_topic(self.resolve_topic_name(topic))
            if len(infos) > 1:
                self.counts["extra_publishers"] += 1
                if self.throttle.ok(f"pubs_{topic}"):
                    who = ", ".join(f"{i.node_namespace.rstrip('/')}/{i.node_name} (gid "
                                    f"{bytes(i.endpoint_gid[:6]).hex()}..)" for i in infos)
                    self.get_logger().error(f"{len(infos)} publishers on {topic}, expected one: {who}. Another run "
                                            "or tool on this ROS_DOMAIN_ID is interfering")

    # -- services -----------------------------------------------------------------------------
    async def _move_to(self, posture: np.ndarray | None, what: str, response):
        if self.theta is None or posture is None:
            response.success = False
            response.message = f"{what}: no {'joint_states' if self.theta is None else 'segment start'} yet"
            return response
        fut = Future()
        cmd = self.stepper.move_to(posture, time.monotonic(), float(self.p["home_timeout"]),
                                   lambda ok: fut.done() or fut.set_result(ok))
        ok = await fut
        response.success = bool(ok)
        response.message = (f"{what}: at {np.degrees(cmd).round(3).tolist()} deg" if ok
                            else f"{what}: the arm did not settle within {self.p['home_timeout']} s")
        return response

    async def _srv_go_home(self, request, response):
        return await self._move_to(self.planner.home, "go_home", response)

    async def _srv_go_segment_start(self, request, response):
        return await self._move_to(self.stepper.seg_start_theta, "go_segment_start", response)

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
        self.planner.clear_memory()   # ARTFORMS-1's inhibitor and repeller with it
        self._memory_edits += 1
        response.success = True
        response.message = f"memory cleared ({before} vectors before; {self.memory_path} keeps the old memory until " \
                           f"the next save)"
        self.get_logger().info(response.message)
        return response

    # -- persistence -----------------------------------------------------------------------------
    def save_memory(self, why: str) -> None:
        steps = self.planner.total_steps
        self.planner.save_memory(self.memory_path, metadata={"source": f"artforms_prim {why}",
                                                             "segments": self.stepper.seg_index, "steps": steps})
        self._saved_state = (steps, self._memory_edits)

    def _unsaved(self) -> bool:
        """Whether the memory changed since the last save (steps trained, or cleared)."""
        return self._saved_state != (self.planner.total_steps, self._memory_edits)

    def _autosave(self) -> None:
        autosave(lambda: self.save_memory("autosave"), f"the memory to {self.memory_path}", self.counts,
                 self.get_logger().error)

    def summary(self) -> dict[str, Any]:
        st = self.stepper
        s = summarize(self.metrics.rows, memory_vectors=self.planner.ltm.memory_vectors(),
                      memory_fraction=self.planner.ltm.memory_fraction(), wall_time_s=st.active_time,
                      total_steps=self.planner.total_steps)
        s["run_wall_time_s"] = time.monotonic() - self.t_start
        s["steps_per_second_basis"] = "planning steps of this PRIM process / its active stepping time (DDS)"
        s["memory_file"] = str(self.memory_path)
        s["obstacles"] = len(self.obstacles)
        s.update({k: v for k, v in self.counts.items() if k != "steps"})
        s.update({f"joint_states_{k}": v for k, v in self.filter.stats().items()})
        return s

    def on_shutdown(self) -> None:
        """End the open segment, write summary.json, save the memory (run_node calls this)."""
        if self._shut:
            return
        self._shut = True
        try:
            self.stepper.end_segment(time.monotonic())
        finally:
            self.metrics.close()
            s = self.summary()
            write_summary(self.out_dir / "summary.json", s)
            self.save_memory("shutdown")
            print(f"[{NODE_NAME}] saved memory {self.memory_path} ({s['memory_vectors']} vectors), "
                  f"{self.out_dir / 'summary.json'}; {s['total_steps']} steps at {s['steps_per_second']:.0f} steps/s",
                  file=sys.stderr, flush=True)

    # -- diagnostics and markers ---------------------------------------------------------------
    def _publish_diag_status(self, kind: StatusKind, values: dict, level: int = 0, message: str = "") -> None:
        from artforms_ros.ros.ros_contract import hardware_id, safe_publish
        from artforms_ros.ros.diagnostics import diag_array, diag_status

        safe_publish(self.pub_diag, diag_array(self, [diag_status(status_name(self.get_name(), kind), values, level,
                                                                  message, hardware_id(self))]), self.counts)

    def _publish_health(self) -> None:
        st = self.stepper
        vals = {"mode": st.mode.value, "segments": st.seg_index, "total_steps": self.planner.total_steps,
                "memory_vectors": self.planner.ltm.memory_vectors(),
                "steps_per_second": self.planner.total_steps / st.active_time if st.active_time > 0 else 0.0,
                **self.counts, **self.filter.stats()}
        self._publish_diag_status(StatusKind.HEALTH, vals)

    def _publish_markers(self, now: float) -> None:
        if self.theta is None or not self.context.ok():
            return
        from artforms_ros.ros.ros_contract import safe_publish

        self._last_markers = now
        safe_publish(self.pub_markers, self.markers(), self.counts)

    def markers(self):
        from geometry_msgs.msg import Point
        from std_msgs.msg import ColorRGBA
        from visualization_msgs.msg import Marker, MarkerArray

        stamp = self.get_clock().now().to_msg()
        frame = str(self.p["frame_id"])
        k = float(self.p["marker_scale"])       # lu -> display units (m)
        theta = self.theta
        hand = self.stepper.hand if self.stepper.hand is not None else self.planner.arm.hand(theta)
        target = self.stepper.target
        if target is not None and float(np.hypot(*(target - hand))) > 1e-9:
            d = (target - hand) / float(np.hypot(*(target - hand)))
        else:
            d = np.array([1.0, 0.0])
        level = experience_level(self.planner.local_experience(theta, d))
        r, g, b = LEVEL_COLOURS[level]
        colour = ColorRGBA(r=r, g=g, b=b, a=1.0)

        def marker(ns: str, mid: int, mtype: int, scale: float, col=colour, at=None) -> Marker:
            m = Marker()
            m.header.frame_id = frame
            m.header.stamp = stamp
            m.ns, m.id, m.type, m.action = ns, mid, mtype, Marker.ADD
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = m.scale.z = scale * k
            m.color = col
            if at is not None:
                m.pose.position.x, m.pose.position.y = float(at[0]) * k, float(at[1]) * k
            return m

        clear = Marker()
        clear.header.frame_id = frame
        clear.header.stamp = stamp
        clear.action = Marker.DELETEALL
        pts = [Point(x=float(x) * k, y=float(y) * k, z=0.0) for x, y in self.planner.arm.positions(theta)]
        arm = marker("arm", 0, Marker.LINE_STRIP, 0.3)
        arm.points = pts
        arm.text = LEVEL_NAMES[level]
        joints = marker("arm", 1, Marker.SPHERE_LIST, 0.8)
        joints.points = pts
        label = marker("arm", 2, Marker.TEXT_VIEW_FACING, 1.5, ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0), at=hand)
        label.pose.position.z = 1.5 * k
        label.text = f"{LEVEL_NAMES[level]} (segment {self.stepper.seg_index})"
        out = [clear, arm, joints, label]
        if target is not None:
            out.append(marker("target", 0, Marker.SPHERE, 2.0 * float(self.cfg["acura"]),
                              ColorRGBA(r=1.0, g=0.5, b=0.0, a=0.8), at=target))
        for i, (x, y, rad) in enumerate(self.obstacles):
            o = marker("obstacles", i, Marker.CYLINDER, 1.0, ColorRGBA(r=0.6, g=0.2, b=0.8, a=0.6), at=(x, y))
            o.scale.x = o.scale.y = 2.0 * rad * k
            o.scale.z = 0.2 * k
            out.append(o)
        if self.last_contact is not None:
            out.append(marker("contact", 0, Marker.SPHERE, 0.6, ColorRGBA(r=1.0, g=0.0, b=1.0, a=1.0),
                              at=self.last_contact))
        ma = MarkerArray()
        ma.markers = out
        return ma


def main(args: list[str] | None = None) -> int:
    from artforms_ros.ros.node_main import run_node

    return run_node(lambda: PrimNode(), args, NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
