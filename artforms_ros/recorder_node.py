"""BagRecorder: record contract topics to a rosbag2/MCAP bag from rclpy, without rosbag2.

Subscriptions are raw (no deserialisation): the CDR bytes go straight to
:class:`artforms_ros.bags.BagWriter` with the receive time of the node's clock (ROS time, so
simulated time when ``use_sim_time`` is set, as ``ros2 bag record --use-sim-time`` does). The
pending chunk is flushed to disk every ``flush_period`` seconds, so a SIGKILL loses at most that
much (the truncated bag still reads and :func:`artforms_ros.bags.recover_bag` repairs it);
SIGINT / SIGTERM / shutdown close the bag properly in ``finally``.

Subscription QoS per topic (the contract's profile names, see ``bags.QOS_PROFILES``):
``target`` latched (reliable, transient local, so the current target is caught even if it was
published before the recorder started); ``joint_states``/``hand_position`` sensor_data (best
effort, which matches both reliable and best-effort publishers, e.g. a real arm's driver);
everything else reliable/volatile. Subscriptions keep up to ``queue_depth`` (default 100)
samples to ride out bursts; the bag's metadata records the contract's offered profile.

Parameters: ``output`` (bag directory, must not exist; default ``runs/bag_<time>``),
``topics`` (string list, relative names resolve in the node's namespace; default: the whole
contract except /clock), ``flush_period`` (s), ``queue_depth``.

Run::

    python -m artforms_ros.recorder_node --ros-args -p output:=/tmp/run1 \
        -p topics:="['joint_states','hand_position']"
"""

from __future__ import annotations

import importlib
import sys
import time
from typing import Any, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .bags import QOS_PROFILES, BagWriter, contract_topics
from .errors import BagError

__all__ = ["BagRecorder", "qos_profile", "main"]


def qos_profile(name: str, depth: int | None = None) -> QoSProfile:
    """The rclpy QoSProfile of a named contract profile (``bags.QOS_PROFILES``)."""
    try:
        spec = QOS_PROFILES[name]
    except KeyError:
        raise BagError(f"unknown QoS profile {name!r}; known: {sorted(QOS_PROFILES)}") from None
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=int(depth if depth is not None else spec["depth"]),
        reliability=ReliabilityPolicy.RELIABLE if spec["reliability"] == "reliable" else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if spec["durability"] == "transient_local"
        else DurabilityPolicy.VOLATILE,
    )


def _msg_class(msgtype: str):
    pkg, sub, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{sub}"), name)


class BagRecorder(Node):
    """Records the given contract topics into one bag; call :meth:`close` (or destroy_node)."""

    def __init__(self, output: str | None = None, topics: Sequence[str] | None = None, *,
                 node_name: str = "bag_recorder", **node_kwargs: Any):
        super().__init__(node_name, **node_kwargs)
        self.declare_parameter("output", output or f"runs/bag_{time.strftime('%Y%m%d_%H%M%S')}")
        self.declare_parameter("topics", list(topics) if topics else list(contract_topics()))
        self.declare_parameter("flush_period", 1.0)
        self.declare_parameter("queue_depth", 100)
        out = str(self.get_parameter("output").value)
        names = [str(x) for x in self.get_parameter("topics").value]
        depth = int(self.get_parameter("queue_depth").value)
        flush_period = float(self.get_parameter("flush_period").value)
        spec = contract_topics(names)
        self.counts: dict[str, int] = {}
        bag_topics: dict[str, tuple[str, str]] = {}
        resolved: dict[str, tuple[str, str, str]] = {}
        for name, (msgtype, qos_name) in spec.items():
            full = self.resolve_topic_name(name)
            resolved[name] = (full, msgtype, qos_name)
            bag_topics[full] = (msgtype, qos_name)
            self.counts[full] = 0
        self.writer = BagWriter(out, bag_topics)
        self.output = self.writer.path
        self._subs = []
        try:
            for name, (full, msgtype, qos_name) in resolved.items():
                qos = qos_profile(qos_name, depth=max(depth, 1))
                self._subs.append(self.create_subscription(
                    _msg_class(msgtype), name, self._make_callback(full), qos, raw=True))
            self._flush_timer = self.create_timer(flush_period, self._flush) if flush_period > 0 else None
        except BaseException:
            self.writer.close()
            raise
        self.get_logger().info(f"recording {sorted(bag_topics)} to {self.output}")

    def _make_callback(self, topic: str):
        writer = self.writer
        clock = self.get_clock()
        counts = self.counts

        def callback(data: bytes) -> None:
            if writer.closed:
                return
            writer.write(topic, clock.now().nanoseconds, data)
            counts[topic] += 1

        return callback

    def _flush(self) -> None:
        try:
            self.writer.flush()
        except Exception as exc:  # a full disk must not kill the node silently
            self.get_logger().error(f"flushing the bag failed: {exc}")

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    def close(self) -> None:
        """Finish the bag (idempotent)."""
        if not self.writer.closed:
            self.writer.close()
            text = f"bag closed: {self.output} ({self.message_count} messages)"
            if self.context.ok():
                self.get_logger().info(text)
            else:  # after shutdown the rosout publisher is gone
                print(f"[bag_recorder] {text}", file=sys.stderr)

    def destroy_node(self) -> None:
        try:
            self.close()
        finally:
            super().destroy_node()


def main(args: list[str] | None = None, setup=None) -> int:
    """Console entry (``artforms_record``): record until SIGINT/SIGTERM, then close the bag.
    ``setup(node)``, if given, runs once the recorder exists (``artforms run`` adds a readiness
    announcement this way)."""
    rclpy.init(args=args)
    node = None
    executor = None
    try:
        node = BagRecorder()
        if setup is not None:
            setup(node)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
