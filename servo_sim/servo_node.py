"""``servo_sim``: the SERVO level as a ROS 2 node (DESIGN §3, §5).

In this version the arm inside is *kinematic* (:class:`KinematicPlant`): every accepted
``joint_command`` is executed at once -- clamped to the joint stops (reported), optionally
limited to ``rate_limit_deg`` per joint and command -- and ``hand_position`` then
``joint_states`` are published immediately (position; velocity 0: the arm is at rest after each
move; effort 0). That order lets PRIM see the new hand before the posture it belongs to. While
no command arrives the state is also published at ``publish_rate`` Hz, so late joiners (TASK,
a restarted PRIM) see the arm. The dynamic simulator (``servo_sim.sim.ServoSimulator``) will
replace the plant behind the same small interface (``command(q) -> q_used``, ``advance(dt)``,
``state()``, ``hold()``, ``settled(tol)``, ``set_obstacles``, ``contacts()``); the node's topics
and parameters stay.

Topics (relative names, contract QoS from ``bags.CONTRACT_TOPICS``):
  sub ``joint_command`` (JointState, positions in any name order), ``obstacle`` (Point: centre,
  ``z`` > 0 is the radius, else the configuration's ``obstacle_radius``; the simulator needs the world's obstacles to
  sense contact -- a real arm's driver ignores this topic);
  pub ``joint_states``, ``hand_position``, ``contact`` (Point: closest point on a link that
  touches an obstacle, at most every ``contact_period`` s; z = link index), ``diagnostics``
  (1 Hz: commands accepted / rejected by reason / clamped / rate-limited, contacts).

A bad ``joint_command`` (wrong length, unknown/missing names, NaN/inf) is rejected with a
throttled log line, counted, and the arm holds its posture; the node keeps running.

Run: ``servo_sim --ros-args -p config_file:=seed_3joint_chained.yaml`` (or
``ros2 run artforms_ros servo_sim ...`` on a distribution).
"""

from __future__ import annotations

import sys
from typing import Any, Sequence

import numpy as np
from rclpy.node import Node

from artforms_ros.arm import PlanarArm, fk
from artforms_ros.errors import JointStateError
from servo_sim.dynamics import link_contacts

NODE_NAME = "servo_sim"


class KinematicPlant:
    """A kinematic arm: moves to each command at once (joint stops, optional rate limit)."""

    def __init__(self, arm: PlanarArm, q0: Sequence[float], rate_limit: float = 0.0):
        self.arm = arm
        self.rate_limit = float(rate_limit)   # rad per command, 0 = none
        self.q = arm.clamp(np.asarray(q0, dtype=np.float64))
        self.obstacles = np.zeros((0, 3))
        self.clamped = False
        self.limited = False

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

    def hold(self) -> None:
        return None

    def settled(self, tol: float = 0.0) -> bool:
        return True

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, effort, hand)."""
        n = self.q.shape[0]
        return self.q, np.zeros(n), np.zeros(n), np.array(fk(self.q, self.arm.links))

    def set_obstacles(self, obstacles: Sequence[Sequence[float]]) -> None:
        self.obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)

    def contacts(self, link_radius: float = 0.0):
        """Links touching an obstacle: [servo_sim.dynamics.Contact(link, obstacle, point, depth)]."""
        return link_contacts(self.q, self.arm.links, self.obstacles, link_radius)


class ServoNode(Node):
    """The SERVO node; ``**kwargs`` go to rclpy's Node (context=, parameter_overrides=, ...)."""

    def __init__(self, *, node_name: str = NODE_NAME, plant: Any | None = None, **kwargs: Any):
        super().__init__(node_name, **kwargs)
        from geometry_msgs.msg import Point
        from sensor_msgs.msg import JointState

        from artforms_ros.ros_params import load_node_config
        from artforms_ros.recorder_node import qos_profile
        from artforms_ros.ros_util import JointStateFilter, Throttle, qos

        setup = load_node_config(self, NODE_NAME, runtime=("rate_limit_deg", "contact_period"))
        self.setup = setup
        self.cfg = cfg = setup.cfg
        self.p = setup.params
        self.names = setup.joint_names
        self.arm = PlanarArm(np.asarray(cfg["linkages"]), np.radians(cfg["min_joints_deg"]),
                             np.radians(cfg["max_joints_deg"]), ratchet=False)
        home = np.radians(np.asarray(cfg["home_posture_deg"], dtype=np.float64))
        self.plant = plant if plant is not None else KinematicPlant(self.arm, home,
                                                                    np.radians(self.p["rate_limit_deg"]))
        self.filter = JointStateFilter(self.names)
        self.throttle = Throttle(2.0)
        self.counts: dict[str, int] = {"commands": 0, "clamped": 0, "rate_limited": 0, "contacts": 0,
                                       "publish_errors": 0, "obstacles": 0}
        self._Point = Point
        self.pub_js = self.create_publisher(JointState, "joint_states", qos("joint_states"))
        self.pub_hand = self.create_publisher(Point, "hand_position", qos("hand_position"))
        self.pub_contact = self.create_publisher(Point, "contact", qos("contact"))
        from diagnostic_msgs.msg import DiagnosticArray

        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", qos("diagnostics"))
        self.create_subscription(JointState, "joint_command", self._on_command, qos("joint_command", 100))
        # obstacles are latched by TASK: ask for their history (a volatile publisher still matches)
        self.create_subscription(Point, "obstacle", self._on_obstacle, qos_profile("latched", 32))
        self._obstacles: list[tuple[float, float, float]] = []
        self._last_pub = 0.0
        self._last_contact = -1e9
        rate = float(self.p["publish_rate"])
        self._period = 1.0 / rate if rate > 0 else 0.0
        self._next_health = self._now() + 1.0
        self.create_timer(self._period if rate > 0 else 0.1, self._on_timer)
        self._js_msg = JointState()
        self._js_msg.name = list(self.names)
        self._hand_msg = Point()
        self.publish_state()
        self.get_logger().info(
            f"kinematic arm of {cfg.n} joints {self.names}, links {cfg['linkages']} lu, home "
            f"{cfg['home_posture_deg']} deg, rate limit {self.p['rate_limit_deg']} deg/command")

    # -- callbacks --------------------------------------------------------------------------
    def _on_command(self, msg) -> None:
        try:
            q = self.filter.position(msg)
        except JointStateError as e:
            if self.throttle.ok("bad_command"):
                self.get_logger().warning(f"joint_command rejected (holding posture): {e} "
                                          f"[{self.filter.rejected_total} rejected so far]")
            return
        self.counts["commands"] += 1
        self.plant.command(q)
        if getattr(self.plant, "clamped", False):
            self.counts["clamped"] += 1
            if self.throttle.ok("clamped"):
                self.get_logger().info(f"joint_command clamped to the joint stops "
                                       f"[{self.counts['clamped']} commands so far]")
        if getattr(self.plant, "limited", False):
            self.counts["rate_limited"] += 1
        self.publish_state()

    def _on_obstacle(self, msg) -> None:
        import math

        if not (math.isfinite(msg.x) and math.isfinite(msg.y) and math.isfinite(msg.z)):
            if self.throttle.ok("bad_obstacle"):
                self.get_logger().warning(f"obstacle rejected: not finite ({msg.x}, {msg.y}, {msg.z})")
            return
        r = msg.z if msg.z > 0 else float(self.cfg["obstacle_radius"])
        ob = (float(msg.x), float(msg.y), float(r))
        if any(abs(o[0] - ob[0]) < 1e-9 and abs(o[1] - ob[1]) < 1e-9 for o in self._obstacles):
            return
        self._obstacles.append(ob)
        self.counts["obstacles"] = len(self._obstacles)
        self.plant.set_obstacles(self._obstacles)
        self.get_logger().info(f"obstacle at ({ob[0]:.3f}, {ob[1]:.3f}) radius {ob[2]:.3f} lu")

    def _on_timer(self) -> None:
        now = self._now()
        if self._period > 0 and now - self._last_pub >= 0.9 * self._period:
            self.publish_state()
        if now >= self._next_health:
            self._next_health = now + 1.0
            self._publish_health()

    @staticmethod
    def _now() -> float:
        import time

        return time.monotonic()

    # -- publishing ------------------------------------------------------------------------
    def publish_state(self) -> None:
        from artforms_ros.ros_util import safe_publish

        q, v, e, hand = self.plant.state()
        h = self._hand_msg
        h.x, h.y, h.z = float(hand[0]), float(hand[1]), 0.0
        safe_publish(self.pub_hand, h, self.counts)
        js = self._js_msg
        js.header.stamp = self.get_clock().now().to_msg()
        js.position = q.tolist()
        js.velocity = v.tolist()
        js.effort = e.tolist()
        safe_publish(self.pub_js, js, self.counts)
        self._last_pub = self._now()
        if self._obstacles:
            now = self._last_pub
            if now - self._last_contact >= float(self.p["contact_period"]):
                contacts = self.plant.contacts(float(self.p["link_radius"]))
                if contacts:
                    self._last_contact = now
                    link, p = contacts[0].link, contacts[0].point
                    self.counts["contacts"] += 1
                    safe_publish(self.pub_contact, self._Point(x=float(p[0]), y=float(p[1]), z=float(link)),
                                 self.counts)

    def health(self) -> dict[str, Any]:
        return {**self.counts, **self.filter.stats()}

    def _publish_health(self) -> None:
        from artforms_ros.ros_util import diag_array, diag_status, safe_publish

        safe_publish(self.pub_diag, diag_array(self, [diag_status(f"{self.get_name()}: health", self.health())]),
                     self.counts)


def main(args: list[str] | None = None) -> int:
    from artforms_ros.ros_util import run_node

    return run_node(lambda: ServoNode(), args, NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
