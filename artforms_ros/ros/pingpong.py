"""The transport's own limit on this machine: a bare rclpy ping-pong between two processes.

One exchange is what a planning step needs at least: a JointState from the planner's process to
the arm's (``joint_command``'s QoS) and one back (``joint_states``' QoS), nothing computed on
either side. ``artforms bench`` runs it beside the hierarchy and reports every DDS figure as a
fraction of it, so a figure measured on a loaded machine still says how near the transport the
hierarchy runs (the two are measured within the same minute, under the same load).

Both sides use what the nodes use: a ``SingleThreadedExecutor`` spun until a future completes,
the next message sent from the callback of the last. The echo side is a node process of its
own (``python -m artforms_ros.ros.pingpong``, started like PRIM and SERVO with the run's
environment: ``run.transport_limit``); the measuring side, :func:`exchange_rounds`, runs in the
caller's process on a private Context.
"""

from __future__ import annotations

import statistics
import time
from typing import Any, Callable

__all__ = ["ECHO_NODE", "PING_TOPIC", "PONG_TOPIC", "exchange_rounds", "main"]

ECHO_NODE = "artforms_pingpong_echo"
PING_TOPIC = "artforms_ping"
PONG_TOPIC = "artforms_pong"


def _make_echo():
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from artforms_ros.ros.ros_contract import publisher_qos, subscription_qos

    class EchoNode(Node):
        """Sends every JointState it gets on ``artforms_ping`` back on ``artforms_pong``."""

        def __init__(self) -> None:
            super().__init__(ECHO_NODE)
            self.pub = self.create_publisher(JointState, PONG_TOPIC, publisher_qos("joint_states"))
            self.create_subscription(JointState, PING_TOPIC, self.pub.publish, subscription_qos("joint_command"))
            self.get_logger().info(f"echoing {PING_TOPIC} on {PONG_TOPIC}")

    return EchoNode()


def main(args: list[str] | None = None) -> int:
    from artforms_ros.ros.node_main import run_node

    return run_node(_make_echo, args, name=ECHO_NODE)


def exchange_rounds(ctx, exchanges: int, joints: int, blocks: int, alive: Callable[[], str | None],
                    discovery_timeout_s: float = 20.0) -> dict[str, Any]:
    """The measuring side, on the initialised Context ``ctx`` (the echo process already
    started): exchanges per second (median, min and max over ``blocks`` blocks of
    ``exchanges // blocks``, after a warm-up) and the round trip's median and 90th percentile in
    microseconds. ``alive()`` returns None while the echo process runs, else why it does not."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.task import Future
    from sensor_msgs.msg import JointState

    from artforms_ros.ros.ros_contract import publisher_qos, subscription_qos

    node = Node("artforms_pingpong", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    try:
        ex.add_node(node)
        pub = node.create_publisher(JointState, PING_TOPIC, publisher_qos("joint_command"))
        msg = JointState()
        msg.name = [f"joint_{i + 1}" for i in range(joints)]
        msg.position = [0.1 * i for i in range(joints)]
        msg.velocity = [0.0] * joints
        state: dict[str, Any] = {"left": 0, "sent": 0.0, "rtt": [], "done": None}

        def on_pong(_m) -> None:
            now = time.perf_counter()
            if state["done"] is None:
                return
            state["rtt"].append(now - state["sent"])
            state["left"] -= 1
            if state["left"] <= 0:
                if not state["done"].done():
                    state["done"].set_result(True)
                return
            state["sent"] = time.perf_counter()
            pub.publish(msg)

        node.create_subscription(JointState, PONG_TOPIC, on_pong, subscription_qos("joint_states"))

        def run(n: int) -> tuple[float, list[float]]:
            state.update(left=n, rtt=[], done=Future())
            t0 = time.perf_counter()
            state["sent"] = t0
            pub.publish(msg)
            deadline = t0 + max(10.0, n * 0.01)
            while not state["done"].done() and time.perf_counter() < deadline:
                ex.spin_once(timeout_sec=0.05)
            wall = time.perf_counter() - t0
            got = list(state["rtt"])
            state["done"] = None
            if len(got) < n:
                raise TimeoutError(f"ping-pong: {len(got)} of {n} echoes came back within {deadline - t0:.0f} s")
            return n / wall, got

        t_end = time.monotonic() + discovery_timeout_s
        while (pub.get_subscription_count() < 1 or node.count_publishers(PONG_TOPIC) < 1) and time.monotonic() < t_end:
            why = alive()
            if why:
                raise RuntimeError(f"the ping-pong echo process {why}")
            ex.spin_once(timeout_sec=0.05)
        if pub.get_subscription_count() < 1 or node.count_publishers(PONG_TOPIC) < 1:
            raise TimeoutError(f"ping-pong: the echo process was not discovered within {discovery_timeout_s:.0f} s")
        run(200)   # warm-up: matching completes, both sides' paths hot
        rates, rtts = [], []
        per = max(1, exchanges // blocks)
        for _ in range(blocks):
            r, got = run(per)
            rates.append(r)
            rtts.extend(got)
        rtts.sort()
        return {"pingpong_exchanges_per_second": statistics.median(rates),
                "pingpong_exchanges_per_second_min": min(rates),
                "pingpong_exchanges_per_second_max": max(rates),
                "pingpong_round_trip_median_us": rtts[len(rtts) // 2] * 1e6,
                "pingpong_round_trip_p90_us": rtts[min(len(rtts) - 1, int(len(rtts) * 0.9))] * 1e6,
                "pingpong_joints": joints, "pingpong_exchanges": per * blocks}
    finally:
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()


if __name__ == "__main__":
    raise SystemExit(main())
