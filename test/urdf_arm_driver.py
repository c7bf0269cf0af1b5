"""A stand-in for a ros2_control robot that does NOT use the planner's conventions (a test tool).

* joint zero = straight, counter-clockwise positive (the URDF habit), base from +x;
* its own joint names, published in its own order (``--order``) on the global ``/joint_states``,
  RELIABLE (as joint_state_broadcaster), with velocities, at 50 Hz and after each command;
* commands as std_msgs/Float64MultiArray on ``forward_position_controller/commands`` (in the
  namespace), ``data`` in the controller's joint order (``--controller``);
* it moves toward each command at a finite speed (``--speed`` deg/s, integrated at 200 Hz), so
  postures in between are published, and clamps commands to its own joint limits;
* no hand: an encoder-only arm (``hand_fk`` supplies it).

Run: ``python test/urdf_arm_driver.py --ns /arm --names shoulder,elbow,wrist --order wrist,shoulder,elbow
--controller elbow,wrist,shoulder --home 90,-60,-60 --lower 10,-170,-170 --upper 210,30,30``.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ns", default="/arm")
    ap.add_argument("--names", required=True)
    ap.add_argument("--order", required=True, help="order of the names in joint_states")
    ap.add_argument("--controller", required=True, help="order of the names in the command data")
    ap.add_argument("--home", required=True, help="deg, in --names order")
    ap.add_argument("--lower", required=True)
    ap.add_argument("--upper", required=True)
    ap.add_argument("--speed", type=float, default=90.0, help="deg/s")
    a = ap.parse_args(argv)
    names = a.names.split(",")
    order = [names.index(s) for s in a.order.split(",")]
    ctrl = [names.index(s) for s in a.controller.split(",")]
    deg = lambda s: np.radians([float(v) for v in s.split(",")])   # noqa: E731
    q, lo, hi = deg(a.home), deg(a.lower), deg(a.upper)
    goal = q.copy()
    speed = math.radians(a.speed)

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    # SIGINT only recorded in Python (as the nodes' run_node does): rclpy's own handler, chained in
    # front of it, shuts the context down and spin ends with ExternalShutdownException. Python's
    # default handler raised KeyboardInterrupt at a random point, once inside rclpy's Task
    # constructor, and that half-built Task's __del__ printed a traceback into the test's log
    signal.signal(signal.SIGINT, lambda signum, frame: None)
    rclpy.init()
    node = rclpy.create_node("urdf_arm_driver", namespace=a.ns)
    pub = node.create_publisher(JointState, "/joint_states", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    state = {"q": q, "v": np.zeros_like(q), "goal": goal, "t": time.monotonic()}

    def publish():
        m = JointState()
        m.header.stamp = node.get_clock().now().to_msg()
        m.name = [names[i] for i in order]
        m.position = [float(state["q"][i]) for i in order]
        m.velocity = [float(state["v"][i]) for i in order]
        pub.publish(m)

    def on_cmd(msg):
        data = np.asarray(msg.data, dtype=np.float64)
        if data.shape[0] != len(names) or not np.all(np.isfinite(data)):
            return
        g = np.empty_like(data)
        g[ctrl] = data
        state["goal"] = np.clip(g, lo, hi)

    def on_tick():
        now = time.monotonic()
        dt, state["t"] = now - state["t"], now
        step = np.clip(state["goal"] - state["q"], -speed * dt, speed * dt)
        state["q"] = state["q"] + step
        state["v"] = step / dt if dt > 0 else np.zeros_like(step)

    node.create_subscription(Float64MultiArray, "forward_position_controller/commands", on_cmd, 10)
    node.create_timer(0.005, on_tick)
    node.create_timer(0.02, publish)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # Ctrl-C: rclpy shuts the context down from its signal thread, possibly while a callback
        # publishes (RCLError "publisher's context is invalid"): the requested stop, not a failure
        if rclpy.ok():
            raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
