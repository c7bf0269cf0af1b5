"""``servo_sim``: the SERVO level as a ROS 2 node.

The arm inside (parameter ``plant``; the node talks to it through ``servo_sim.plant.Plant``):

* ``dynamic`` (default): :class:`servo_sim.sim.ServoSimulator` -- planar rigid-body dynamics
  at 1 kHz (RK4, hard joint stops, viscous friction, torque limits) driven by a fixed-gain PD
  plus a CMAC inverse-dynamics feedforward that learns online (feedback-error learning). Each
  command starts a quintic interpolation over ``step_time`` from the current desired state to
  the command, at rest. Links, joint stops, home posture and obstacles come from the
  configuration; masses, friction, torque limits, gravity, gains and the CMAC are node
  parameters (defaults derived from the links, see :func:`servo_sim.plant_config.dynamics_config`).
* ``kinematic``: :class:`KinematicPlant` -- every accepted command is executed at once
  (clamped, optionally rate-limited); for fast tests and comparisons. It has no time:
  ``real_time_factor`` and ``/clock`` do not apply to it.

Time (``real_time_factor``, dynamic plant):

* ``0`` (default) -- event-driven: on each accepted command the simulation runs (compiled, at
  1 kHz of simulated time) until the command is *executed*, then ``hand_position`` and
  ``joint_states`` are published (in that order: PRIM pairs a posture with the hand published
  just before it). The simulated world stands still between commands, so the hierarchy steps as
  fast as DDS allows.

A command is executed when, after its interpolation has ended, the arm has *settled* (every
joint within ``settle_tolerance_deg`` = 0.0005 deg of it and slower than ``settle_velocity`` =
1e-3 rad/s: kinematic-plant precision, 100 x inside PRIM's 0.05 deg), or is *at rest* (it came
within ``rest_tolerance_deg`` = 0.01 deg and ``rest_time`` = 0.1 s more did not settle it: e.g.
a chain pressed on a joint stop, whose sampled velocities never vanish, or the feedforward's
integral action ringing at the 0.001-deg level), or ``settle_timeout`` (2 s) passed after the
interpolation ended. The interpolation takes ``step_time`` (0.15 s), longer for a large change:
its peak joint speed is at most ``max_joint_velocity`` (1 rad/s; a planner step of 1-2 deg is
unaffected, a 40-deg jump takes 1.3 s) -- large steps at full speed saturate the torques, and the
feedforward learning from them destabilised the 9-joint arm. Gains follow the posture
(``gain_schedule``): derived from the inertia where each command starts.
* ``1`` -- a wall timer (200 Hz) advances the simulation in lock-step with the wall clock;
  ``> 1`` -- faster by that factor (if the computer cannot keep up, the lag is dropped and
  reported in ``diagnostics``). The state is published at ``publish_rate`` Hz and at once when
  a command has settled.

One clock: with ``publish_clock`` (default off) and ``real_time_factor != 1`` the node publishes
``/clock`` (rosgraph_msgs/Clock, the contract's ``clock`` QoS) with the simulated time and
stamps ``joint_states`` with it; otherwise there is no ``/clock`` and every stamp is the node's
clock (wall time), the clock of a bag's log times. ``/clock`` is global: in a domain with several
arms turn it on for one at most. Other nodes *may* run with ``use_sim_time`` when
``real_time_factor > 0``; with ``0`` they must not (simulated time stands still between commands,
so sim-time timers would stall): PRIM and TASK measure every timeout on the wall clock
(``time.monotonic``) by design, and ``artforms run`` does not set ``use_sim_time``. The servo
itself refuses ``use_sim_time`` (it is the clock).

Watchdog (as MoveIt Servo / ros2_control do, adapted to one-shot posture commands): a command is
*executed* when the arm has settled on it or ``settle_timeout`` passed. When no new command
arrives for ``command_timeout`` after that (wall time in event-driven mode, simulated time
otherwise) the servo *holds the current (measured) posture* -- it stops pushing toward an old
command, e.g. one it could not reach -- and reports it once (log line, ``stale_holds`` count,
``state = holding`` and WARN level in ``diagnostics``). The next valid command resumes.
The clock starts only once the previous command has been executed because a planner that
commands one step at a time and waits for the arm to settle (PRIM) is not stale while the arm
is still moving.

The joint mapping (``joint_directions``, ``joint_offsets_deg``; artforms_ros/core/joint_map.py): the
node plays the robot, so ``joint_command`` and ``joint_states`` are in the robot's convention and
mapped at the boundary; the simulated arm, its stops and the hand are the planner's.

Command sources: a ``joint_command`` is executed only when its publisher (its endpoint gid, from
the message's MessageInfo, matched against the ROS graph) belongs to a node named in
``command_sources`` (default PRIM, ``artforms_prim``, and ``artforms check-driver``'s node, both in
this node's namespace; ``'*'`` accepts any publisher, with a WARN at start-up). Any other
publisher's command -- another run on the domain, a stray tool, a forger -- is refused before it
is looked at (``refused_source``, throttled WARN naming the publishing node and gid), the arm
keeps its posture. artforms_ros/ros/command_sources.py says how and what it does not protect against.

Validation: a ``joint_command`` with wrong length, unknown/missing names or NaN/inf positions is
rejected (throttled log line, counted per reason) and the arm keeps its posture; one beyond a
joint stop by more than ``command_margin_deg`` (10 deg; e.g. a forged 1e308) is refused
(``refused_out_of_range``, throttled log line, posture held); one beyond by less is clamped
(counted, throttled log line). Names may come in any order. ``diagnostics``
(diagnostic_msgs/DiagnosticArray, status ``servo_sim: health``, ``hardware_id`` = the node's
full name, key/values) at 1 Hz and within 0.1 s of any rejection, clamp, hold or resume.

Feedforward persistence (``feedforward_file``, '' = none): loaded at start if the file exists --
a corrupt file or one made for another arm/CMAC stops start-up with a clear message (as PRIM does
with its memory; move the file away or set ``feedforward_file:=''`` to start empty) -- and saved
atomically (temp file, fsync, rename) every ``autosave_period`` s and on shutdown.

Topics (relative names, contract QoS from ``bags.CONTRACT_TOPICS``):
  sub ``joint_command`` (JointState), ``obstacle`` (Point: centre, ``z`` > 0 is the radius, else
  the configuration's ``obstacle_radius``; the simulator needs the world's obstacles to sense
  contact -- a real arm's driver ignores this topic);
  pub ``joint_states`` (RELIABLE, as joint_state_broadcaster; position rad, velocity rad/s,
  effort = applied torque), ``hand_position``,
  ``contact`` (Point: closest point on a link that touches an obstacle, at most every
  ``contact_period`` s; z = link index), ``diagnostics``, ``/clock`` (only with publish_clock).

Run: ``servo_sim --ros-args -p config_file:=seed_3joint_chained.yaml`` (or
``ros2 run artforms_ros servo_sim ...`` on a distribution).
"""

from __future__ import annotations

import math
import sys
import time
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.node import Node

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.errors import ConfigError
from servo_sim.plant import DynamicPlant, Plant
from servo_sim.plant_config import build_plant, warm_up_plant
from servo_sim.servo_params import NODE_NAME, PARAMS

SIM_TIMER_PERIOD = 0.005      # s of wall time between simulation updates when running against the clock


class ServoMode(StrEnum):
    """How servo_sim runs its plant: the kinematic arm (each command executed at once), the
    dynamic arm event-driven (``real_time_factor`` 0: each command simulated to its end as fast as
    the machine can) or against the clock (``real_time_factor`` > 0)."""

    KINEMATIC = "kinematic"
    EVENT_DRIVEN = "dynamic, event-driven"
    REALTIME = "dynamic, against the clock"


class ServoState(StrEnum):
    """What the arm is doing (``state`` in the health status): no command yet, executing one,
    executed (settled on it, at rest short of it, or still moving at ``settle_timeout``), or
    holding its posture after ``command_timeout`` without commands."""

    IDLE = "idle"
    MOVING = "moving"
    SETTLED = "settled"
    AT_REST = "at_rest"
    UNSETTLED = "unsettled"
    HOLDING = "holding"


#: the counts key of each way a command ends
_ENDED_COUNT = {ServoState.SETTLED: "settled", ServoState.AT_REST: "at_rest", ServoState.UNSETTLED: "settle_timeouts"}


def _time_msg(t: float):
    from builtin_interfaces.msg import Time

    sec = int(math.floor(t))
    return Time(sec=sec, nanosec=min(999_999_999, int(round((t - sec) * 1e9))))


# ---------------------------------------------------------------------------------------------


class ServoNode(Node):
    """The SERVO node; ``**kwargs`` go to rclpy's Node (context=, parameter_overrides=, ...)."""

    @property
    def dynamic(self) -> bool:
        """The dynamic arm (either mode of it)."""
        return self.mode is not ServoMode.KINEMATIC

    @property
    def event_driven(self) -> bool:
        """Each command executed to its end as it arrives (the kinematic arm, or the dynamic one
        at real_time_factor 0), not against the clock."""
        return self.mode is not ServoMode.REALTIME

    def __init__(self, *, node_name: str = NODE_NAME, plant: Plant | None = None, **kwargs: Any):
        super().__init__(node_name, **kwargs)
        from geometry_msgs.msg import Point

        from artforms_ros.ros.ros_params import load_node_config
        from artforms_ros.ros.inputs import JointStateFilter, Throttle

        self.setup = setup = load_node_config(self, PARAMS)
        self.cfg = cfg = setup.cfg
        self.p = p = setup.params
        self.names = setup.joint_names
        self.jmap = setup.jmap   # it plays the robot: the wire is in its convention
        if self.get_parameter("use_sim_time").value:
            raise ConfigError("use_sim_time must not be set on servo_sim: it is the source of simulated time "
                              "(/clock)")
        self.arm = PlanarArm.from_config(cfg, ratchet=False)
        self.ff_path: Path | None = None
        if plant is not None:
            self.plant = plant
        else:
            self.plant, self.ff_path = build_plant(cfg, p, self.arm)
            if self.ff_path is not None and self.ff_path.is_file():
                self.get_logger().info(f"feedforward loaded from {self.ff_path}: "
                                       f"{self.plant.sim.cmac.memory_vectors()} vectors")
        if not isinstance(self.plant, Plant):
            raise ConfigError(f"plant {type(self.plant).__name__} does not implement servo_sim.plant.Plant")
        if plant is None:
            from artforms_ros.ros.node_main import warming_up

            with warming_up(self.get_logger(), f"the {self.plant.kind} arm"):
                warm_up_plant(cfg, p, self.arm)
        self.kind = str(self.plant.kind)
        rtf = float(p["real_time_factor"])
        dynamic = isinstance(self.plant, DynamicPlant)
        self.rtf = rtf if dynamic else 0.0
        self.mode = (ServoMode.KINEMATIC if not dynamic else ServoMode.EVENT_DRIVEN if self.rtf == 0.0
                     else ServoMode.REALTIME)
        self.clocked = dynamic and self.rtf != 1.0 and bool(p["publish_clock"])
        self.filter = JointStateFilter(self.names)
        self.throttle = Throttle(2.0)
        self.counts: dict[str, int] = {"commands": 0, "clamped": 0, "refused_out_of_range": 0, "refused_source": 0,
                                       "held_for_discovery": 0,
                                       "rate_limited": 0,
                                       "stale_holds": 0,
                                       "settled": 0, "at_rest": 0, "settle_timeouts": 0, "contacts": 0,
                                       "publish_errors": 0, "obstacles": 0, "autosaves": 0}
        self.state = ServoState.IDLE
        self.holding = False
        self._pending = False            # realtime mode: a command is being executed
        self._t_rest: float | None = None  # realtime mode: when the arm came within rest_tolerance_deg
        self._t_cmd_sim = 0.0
        self._t_done_wall: float | None = None
        self._t_done_sim = 0.0
        self.sim_time_executed = 0.0     # simulated s spent on commands (event-driven)
        self.lag_s = 0.0                 # realtime mode: simulated time dropped (could not keep up)
        self._Point = Point
        self._obstacles: list[tuple[float, float, float]] = []
        self._last_pub = 0.0
        self._last_contact = -1e9
        rate = float(p["publish_rate"])
        self._period = 1.0 / rate if rate > 0 else 0.0
        now = self._now()
        self._next_health = now + 1.0
        self._last_health = -math.inf
        self._diag_dirty = False
        self._next_autosave = now + float(p["autosave_period"])
        self._wall_anchor = now
        self._sim_anchor = self.plant.time
        self._connect()
        self.publish_state()
        self._publish_clock()
        self.get_logger().info(self._describe())

    def _connect(self) -> None:
        """Publishers, subscriptions (behind command_sources / control_sources) and the timer."""
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Point
        from sensor_msgs.msg import JointState

        from artforms_ros.core.contract import DIAGNOSTICS_TOPIC
        from artforms_ros.ros.ros_contract import publisher_qos, qos, qos_profile
        from artforms_ros.ros.command_sources import DISCOVERY_HOLD_S, HeldMessages
        from artforms_ros.ros.ros_sources import ControlGuard, command_gate

        p = self.p
        # reliable, as ros2_control's joint_state_broadcaster (a best-effort subscriber matches it too)
        self.pub_js = self.create_publisher(JointState, "joint_states", publisher_qos("joint_states"))
        self.pub_hand = self.create_publisher(Point, "hand_position", qos("hand_position"))
        self.pub_contact = self.create_publisher(Point, "contact", qos("contact"))
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos("diagnostics"))
        self.pub_clock = None
        if self.clocked:
            from rosgraph_msgs.msg import Clock

            self._Clock = Clock
            self.pub_clock = self.create_publisher(Clock, "/clock", qos("/clock"))
        self.sources = command_gate(self, p["command_sources"])
        # a command whose publisher discovery has not named yet waits for the name a bounded time,
        # counted (held_for_discovery), instead of being refused with a WARN
        self.commands = HeldMessages(self.sources, self._take_command, self._refuse_source, hold_s=DISCOVERY_HOLD_S)
        self.commands.poll_with_timer(self)
        self.create_subscription(JointState, "joint_command", self._on_command, qos("joint_command", 100))
        # obstacles are latched by TASK: ask for their history (a volatile publisher still matches)
        self.control = ControlGuard(self, p["control_sources"], self.counts)
        self.control.subscribe(Point, "obstacle", self._on_obstacle, qos_profile("latched", 32))
        self.control.guard_parameter_writes()
        if self.event_driven:
            self.create_timer(self._period if self._period > 0 else 0.1, self._on_timer)
        else:
            self.create_timer(SIM_TIMER_PERIOD, self._on_timer)
        self._js_msg = JointState()
        self._js_msg.name = list(self.names)
        self._hand_msg = Point()

    def _describe(self) -> str:
        cfg, p = self.cfg, self.p
        arm = (f"{cfg.n} joints {self.names}, links {cfg['linkages']} lu, home {cfg['home_posture_deg']} deg, "
               f"rate limit {p['rate_limit_deg']} deg/command, joint mapping {self.jmap.describe()}")
        if not self.dynamic:
            extra = " (real_time_factor does not apply)" if float(p["real_time_factor"]) != 0 else ""
            return f"{self.kind} arm of {arm}{extra}"
        sim = self.plant.sim
        d = sim.config.dynamics
        mode = ("event-driven (real_time_factor 0)" if self.event_driven
                else f"real_time_factor {self.rtf:g}")
        return (f"dynamic arm of {arm}; masses {np.round(d.masses, 4).tolist()} kg ({d.link_model}), friction "
                f"{np.round(d.friction, 3).tolist()}, torque limits {np.round(d.torque_limits, 1).tolist()}, "
                f"gravity {d.gravity:g}; PD {p['bandwidth_hz']} Hz {p['gain_mode']}"
                f"{' scheduled per command' if self.plant.gain_schedule else ' fixed'}, step_time {p['step_time']} s; "
                f"feedforward {'on' if sim.feedforward_enabled else 'off'} (learning "
                f"{'on' if sim.learning_enabled else 'off'}, eta {sim.eta}, C {p['feedforward_generalization']}, "
                f"file {self.ff_path or 'none'}); {mode}, settle {p['settle_tolerance_deg']} deg / "
                f"{p['settle_velocity']} rad/s within {p['settle_timeout']} s, command_timeout "
                f"{p['command_timeout']} s{', publishing /clock' if self.clocked else ''}")

    # -- callbacks --------------------------------------------------------------------------
    def _count_event(self, key: str) -> bool:
        """Count an event in ``counts[key]`` and mark the health for publishing; True when it
        may be logged now (throttled per key)."""
        self.counts[key] += 1
        self._diag_dirty = True
        return self.throttle.ok(key)

    def _on_command(self, msg, info) -> None:
        """A joint_command with its MessageInfo (two arguments: rclpy then passes the info)."""
        from artforms_ros.ros.ros_sources import message_gid

        held = len(self.commands)
        self.commands.offer(message_gid(info), msg)
        if len(self.commands) > held:
            self.counts["held_for_discovery"] += 1
            self._diag_dirty = True

    def _refuse_source(self, source) -> None:
        if self._count_event("refused_source"):
            self.get_logger().warning(self.sources.refusal(source, "joint_command refused (holding posture)",
                                                           self.counts["refused_source"]))

    def _take_command(self, msg) -> None:
        """A joint_command from a command source: checked, then given to the plant."""
        from artforms_ros.core.joint_map import degrees_text, limit_command
        from artforms_ros.ros.inputs import planner_posture

        q = planner_posture(msg, self.filter, self.jmap, "joint_command", note=" (holding posture)",
                            warn=self.get_logger().warning, throttle=self.throttle)
        if q is None:
            self._diag_dirty = True
            return
        _, verdict = limit_command(q, self.arm.min_joints, self.arm.max_joints,
                                   math.radians(self.p["command_margin_deg"]))
        if verdict == "refused":
            if self._count_event("refused_out_of_range"):
                self.get_logger().warning(
                    f"joint_command refused (holding posture): {degrees_text(q)} deg lies more than "
                    f"command_margin_deg = {self.p['command_margin_deg']} beyond the joint stops "
                    f"[{self.counts['refused_out_of_range']} refused so far]")
            return
        self.counts["commands"] += 1
        self._apply_runtime()
        used = self.plant.command(q)
        if self.plant.clamped:
            if self._count_event("clamped"):
                self.get_logger().info(f"joint_command clamped to the joint stops: "
                                       f"{np.degrees(q).round(3).tolist()} -> {np.degrees(used).round(3).tolist()} "
                                       f"deg [{self.counts['clamped']} commands so far]")
        if self.plant.limited:
            self.counts["rate_limited"] += 1
        if self.holding:
            self.holding = False
            self._diag_dirty = True
            if self.throttle.ok("resume"):
                self.get_logger().info("joint_command received: resuming")
        self.state = ServoState.MOVING
        if self.event_driven:
            self._execute()
        else:
            self._pending = True
            self._t_cmd_sim = self.plant.time

    def _apply_runtime(self) -> None:
        if self.dynamic:
            sim = self.plant.sim
            sim.feedforward_enabled = bool(self.p["feedforward"])
            sim.learning_enabled = bool(self.p["feedforward_learning"])
            sim.eta = float(self.p["feedforward_eta"])
        self.plant.rate_limit = math.radians(self.p["rate_limit_deg"])
        self.plant.max_velocity = float(self.p["max_joint_velocity"])

    def _settle_args(self) -> tuple[float, float]:
        return math.radians(self.p["settle_tolerance_deg"]), float(self.p["settle_velocity"])

    def _run(self) -> str:
        """Event-driven execution of the current segment; returns how it ended (see _executed)."""
        tol, vtol = self._settle_args()
        rest = math.radians(self.p["rest_tolerance_deg"])
        bound = float(self.plant.last_duration) + float(self.p["settle_timeout"])
        self.sim_time_executed += self.plant.run_until_settled(tol, vtol, bound, rest, float(self.p["rest_time"]))
        if self.plant.settled(tol, vtol):
            return ServoState.SETTLED
        return ServoState.AT_REST if self.plant.settled(rest, math.inf) else ServoState.UNSETTLED

    def _execute(self) -> None:
        """Event-driven: simulate the command until executed (settled, at rest, settle_timeout),
        then publish."""
        self._executed(self._run())
        self.publish_state()
        self._publish_clock()

    def _executed(self, how: ServoState) -> None:
        """The current command is executed: how = SETTLED | AT_REST | UNSETTLED (settle_timeout)."""
        self._pending = False
        self._t_rest = None
        self._t_done_wall = self._now()
        self._t_done_sim = self.plant.time
        if self.state is ServoState.MOVING:
            self.state = how
            self.counts[_ENDED_COUNT[how]] += 1

    def _on_obstacle(self, msg) -> None:
        from artforms_ros.core.constraints import MAX_OBSTACLES
        from artforms_ros.core.errors import TargetError
        from artforms_ros.ros.inputs import check_obstacle

        try:   # the same check as PRIM's: both hold the same obstacles
            ob = check_obstacle(msg, self.cfg["obstacle_radius"], float(self.arm.reach), self._obstacles, MAX_OBSTACLES)
        except TargetError as e:
            self.counts["rejected_obstacles"] = self.counts.get("rejected_obstacles", 0) + 1
            if self.throttle.ok("bad_obstacle"):
                self.get_logger().warning(f"obstacle rejected: {e} [{self.counts['rejected_obstacles']} so far]")
            return
        if ob is None:
            return
        self._obstacles.append(ob)
        self.counts["obstacles"] = len(self._obstacles)
        self.plant.set_obstacles(self._obstacles)
        self.get_logger().info(f"obstacle at ({ob[0]:.3f}, {ob[1]:.3f}) radius {ob[2]:.3f} lu")

    def _on_timer(self) -> None:
        now = self._now()
        self.control.poll()
        if not self.event_driven:
            self._step_realtime(now)
        if self._period > 0 and now - self._last_pub >= 0.9 * self._period:
            self.publish_state()
        self._watchdog(now)
        if self.ff_path is not None and self.p["autosave_period"] > 0 and now >= self._next_autosave:
            self._next_autosave = now + float(self.p["autosave_period"])
            self._autosave()
        if now >= self._next_health or (self._diag_dirty and now - self._last_health >= 0.1):
            self._next_health = now + 1.0
            self._publish_health(now)

    def _step_realtime(self, now: float) -> None:
        """Advance the simulation to rtf x (wall time since the anchor); publish at settle."""
        dt = 1e-3
        need = self._sim_anchor + self.rtf * (now - self._wall_anchor) - self.plant.time
        cap = max(0.05, 4.0 * self.rtf * SIM_TIMER_PERIOD)
        if need > cap:   # cannot keep up (or the process was paused): drop the excess, report it
            self.lag_s += need - cap
            need = cap
            self._wall_anchor = now
            self._sim_anchor = self.plant.time + need
        if need < 0.5 * dt:
            return
        if self._pending:
            tol, vtol = self._settle_args()
            ran = self.plant.run_until_settled(tol, vtol, need)
            t = self.plant.time
            if self.plant.settled(tol, vtol):
                self._executed(ServoState.SETTLED)
                self.publish_state()
            elif self.plant.settled(math.radians(self.p["rest_tolerance_deg"]), math.inf):
                if self._t_rest is None:
                    self._t_rest = t
                elif t - self._t_rest >= float(self.p["rest_time"]):
                    self._executed(ServoState.AT_REST)
                    self.publish_state()
            else:
                self._t_rest = None
            bound = float(self.plant.last_duration) + float(self.p["settle_timeout"])
            if self._pending and t - self._t_cmd_sim >= bound:
                self._executed(ServoState.UNSETTLED)
            if need - ran >= 0.5 * dt:
                self.plant.advance(need - ran)
        else:
            self.plant.advance(need)
        self._publish_clock()

    def _watchdog(self, now: float) -> None:
        if self._t_done_wall is None or self.holding or self._pending:
            return
        idle = now - self._t_done_wall if self.event_driven else self.plant.time - self._t_done_sim
        if idle < float(self.p["command_timeout"]):
            return
        self.holding = True
        self.state = ServoState.HOLDING
        if self._count_event("stale_holds"):
            self.get_logger().info(f"no joint_command for {idle:.3f} s (command_timeout "
                                   f"{self.p['command_timeout']} s) after the last one was executed: holding "
                                   f"the current posture [{self.counts['stale_holds']} times so far]")
        self.plant.hold()
        if self.event_driven:
            self._run()
            self.publish_state()
            self._publish_clock()

    @staticmethod
    def _now() -> float:
        return time.monotonic()

    # -- publishing ------------------------------------------------------------------------
    def _stamp(self):
        if self.clocked:
            return _time_msg(self.plant.time)
        return self.get_clock().now().to_msg()

    def _publish_clock(self) -> None:
        if self.pub_clock is None:
            return
        from artforms_ros.ros.ros_contract import safe_publish

        safe_publish(self.pub_clock, self._Clock(clock=_time_msg(self.plant.time)), self.counts)

    def publish_state(self) -> None:
        from artforms_ros.ros.ros_contract import safe_publish

        q, v, e, hand = self.plant.state()
        h = self._hand_msg
        h.x, h.y, h.z = float(hand[0]), float(hand[1]), 0.0
        safe_publish(self.pub_hand, h, self.counts)
        js = self._js_msg
        js.header.stamp = self._stamp()
        jm = self.jmap
        js.position = jm.to_robot(q).tolist()
        js.velocity = jm.rate_to_robot(v).tolist()
        js.effort = jm.rate_to_robot(e).tolist()
        safe_publish(self.pub_js, js, self.counts)
        self._last_pub = self._now()
        if self._obstacles:
            now = self._last_pub
            if now - self._last_contact >= float(self.p["contact_period"]):
                contacts = self.plant.contacts(float(self.p["link_radius"]))
                if contacts:
                    self._last_contact = now
                    link, pt = contacts[0].link, contacts[0].point
                    self.counts["contacts"] += 1
                    safe_publish(self.pub_contact, self._Point(x=float(pt[0]), y=float(pt[1]), z=float(link)),
                                 self.counts)

    def health(self, reset: bool = False) -> dict[str, Any]:
        """Health key/values; ``tracking_rms_deg`` is over the 1 kHz ticks since the last reset."""
        out: dict[str, Any] = {"plant": self.kind, "state": self.state.value,
                               "real_time_factor": self.rtf, "sim_time": float(self.plant.time),
                               **self.counts, "rejected": self.filter.rejected_total, **self.filter.stats()}
        if self.dynamic:
            sim = self.plant.sim
            sse, cnt = sim.tracking_sse(reset=reset)
            out.update({"feedforward": bool(sim.feedforward_enabled),
                        "feedforward_learning": bool(sim.learning_enabled),
                        "tracking_rms_deg": math.degrees(math.sqrt(sse / cnt)) if cnt else 0.0,
                        "stop_hits": sim.stop_hits, "lag_s": self.lag_s,
                        "sim_s_per_command": self.sim_time_executed / max(1, self.counts["commands"])})
        return out

    def _publish_health(self, now: float | None = None) -> None:
        from artforms_ros.ros.ros_contract import publish_health

        self._last_health = self._now() if now is None else now
        self._diag_dirty = False
        level = 1 if self.holding else 0
        msg = (f"holding: no joint_command for {self.p['command_timeout']} s" if self.holding else self.state.value)
        publish_health(self, self.pub_diag, self.health(True), self.counts, level, msg)

    # -- persistence -----------------------------------------------------------------------
    def save_feedforward(self, why: str) -> Path | None:
        if self.ff_path is None or not self.dynamic:
            return None
        sim = self.plant.sim
        return sim.save_feedforward(self.ff_path, metadata={"source": f"servo_sim {why}", "sim_time": sim.time,
                                                            "commands": self.counts["commands"]})

    def _autosave(self) -> None:
        from artforms_ros.ros.persistence import autosave

        autosave(lambda: self.save_feedforward("autosave"), f"the feedforward to {self.ff_path}", self.counts,
                 self.get_logger().error)

    def on_shutdown(self) -> None:
        """Save the feedforward (run_node calls this in finally)."""
        if getattr(self, "_shut", False):
            return
        self._shut = True
        path = self.save_feedforward("shutdown")
        if path is not None:
            print(f"[{NODE_NAME}] saved feedforward {path} ({self.plant.sim.cmac.memory_vectors()} vectors)",
                  file=sys.stderr, flush=True)


def main(args: list[str] | None = None) -> int:
    from artforms_ros.ros.node_main import run_node

    return run_node(lambda: ServoNode(), args, NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
