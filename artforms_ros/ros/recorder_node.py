"""BagRecorder: record contract topics to a rosbag2/MCAP bag from rclpy, without rosbag2.

Subscriptions are raw (no deserialisation): the CDR bytes go straight to
:class:`artforms_ros.bags.BagWriter` with the receive time of the node's clock (ROS time, so
simulated time when ``use_sim_time`` is set, as ``ros2 bag record --use-sim-time`` does).

Every ``flush_period`` seconds the pending chunk goes to disk followed by a closing tail, and
``metadata.yaml`` is rewritten atomically whenever a topic appears and at most every
METADATA_PERIOD_S otherwise (it exists from the start): a recorder killed with SIGKILL leaves a
directory that rosbags, mcap and ``ros2 bag`` open as it is, holding every message up to the last
flush (its metadata lists every topic; its counts may be up to METADATA_PERIOD_S old). SIGINT / SIGTERM / shutdown close the bag properly in
``finally`` (full summary and indexes).

Topics and QoS come from :mod:`artforms_ros.core.contract`: each topic is subscribed with the
contract's *subscriber* profile (``joint_states``/``hand_position`` best effort, which matches
reliable and best-effort publishers, e.g. a real arm's driver; ``target`` latched, so the
current target is caught even if it was published before the recorder started; the rest
reliable) with up to ``queue_depth`` samples to ride out bursts. The bag records, per topic, the
QoS its publishers really offer (``offered_qos_profiles``, one entry per publisher, as
``ros2 bag record`` does): a topic's channel is written with its first message, when its
publisher has been discovered, from ``get_publishers_info_by_topic``; a topic whose publisher
is unknown then (none yet, or discovery lagging) falls back to the contract's *offered*
profile (``qos_source`` says which, per topic). DDS discovery does not carry a writer's history
depth: it is recorded as rosbag2 records it (``history: unknown``, ``depth: 0``). ``/clock`` is
subscribed too and gets a topic in the bag only once a message arrives (simulated time is then
recorded with the run).

Parameters: ``output`` (bag directory, must not exist; default ``runs/bag_<time>``),
``topics`` (string list, relative names resolve in the node's namespace; default: the whole
contract, ``/diagnostics`` and ``/clock`` included), ``flush_period`` (s), ``queue_depth``,
``ready_topics`` (a ``ready`` status on ``/diagnostics``, ``state`` ``recording`` then
``matched`` once each of them has a matched publisher: ``artforms run`` starts TASK only then,
so the bag holds the run from its first step).
Parameters cannot be changed at run time (a set is refused with the reason).

Run::

    python -m artforms_ros.ros.recorder_node --ros-args -p output:=/tmp/run1 \
        -p topics:="['joint_states','hand_position']"
"""

from __future__ import annotations

import sys
import time
from typing import Any, Sequence

from rclpy.node import Node

from artforms_ros.bags import BagWriter
from artforms_ros.core.contract import ContractError, recorded_topics
from artforms_ros.core.errors import BagError
from artforms_ros.ros.recorder_params import NODE_NAME, PARAMS
from artforms_ros.ros.ros_contract import contract_topics, message_class, offered_qos_profiles, qos_profile

__all__ = ["BagRecorder", "qos_profile", "main", "METADATA_PERIOD_S"]

#: the recorder rewrites metadata.yaml at most this often (s) between topics appearing
METADATA_PERIOD_S = 1.0


class BagRecorder(Node):
    """Records the given contract topics into one bag; call :meth:`close` (or destroy_node)."""

    def __init__(self, output: str | None = None, topics: Sequence[str] | None = None, *,
                 node_name: str = NODE_NAME, **node_kwargs: Any):
        super().__init__(node_name, **node_kwargs)
        from artforms_ros.ros.ros_params import declare, guard_parameters, runtime_checks

        defaults = {"output": output or f"runs/bag_{time.strftime('%Y%m%d_%H%M%S')}",
                    "topics": list(topics) if topics else recorded_topics()}
        p = {spec.name: declare(self, spec, defaults.get(spec.name)) for spec in PARAMS}
        out, names = str(p["output"]), [str(x) for x in p["topics"]]
        depth, flush_period = int(p["queue_depth"]), float(p["flush_period"])
        try:
            specs = contract_topics(self, names, str(p["hand_type"]))
        except ContractError as exc:
            raise BagError(f"recorder parameter 'topics': {exc}") from None
        self.counts: dict[str, int] = {}
        bag_topics: dict[str, tuple[str, str]] = {}
        optional = []
        for full, spec in specs.items():
            bag_topics[full] = (spec.msgtype, spec.publisher_qos)
            self.counts[full] = 0
            if spec.optional:
                optional.append(full)
        # metadata.yaml at most once a second (and whenever a topic appears): its rewrite costs ~40
        # checkpoints, and the flush period is short so that a kill loses little
        self.writer = BagWriter(out, bag_topics, optional=optional, late_channels=True,
                                metadata_period_s=METADATA_PERIOD_S)
        #: per topic: "publishers" (their discovered QoS is in the bag) or "contract" (the fallback)
        self.qos_source: dict[str, str] = {}
        self.output = self.writer.path
        self._subs = []
        try:
            for full, spec in specs.items():
                qos = qos_profile(spec.subscriber_qos, depth=max(depth, 1))
                self._subs.append(self.create_subscription(
                    message_class(spec.msgtype), full, self._make_callback(full), qos, raw=True))
            self._flush_timer = self.create_timer(flush_period, self._flush) if flush_period > 0 else None
            self._announce_ready([str(x) for x in p["ready_topics"]])
        except BaseException:
            self.writer.close()
            raise
        guard_parameters(self, runtime_checks(PARAMS))
        from artforms_ros.ros.ros_sources import ControlGuard

        #: refused parameter writes (the recorder's only control input)
        self.control_counts: dict[str, int] = {}
        ControlGuard(self, p["control_sources"], self.control_counts).guard_parameter_writes()
        self.get_logger().info(f"recording {sorted(bag_topics)} to {self.output}")

    def _announce_ready(self, topics: list[str]) -> None:
        """The ``ready`` status (see the module docstring): ``recording``, then ``matched``."""
        from artforms_ros.ros.diagnostics import announce_ready

        try:
            self._ready_timer = announce_ready(self, self._subs, topics, "recording")
        except ValueError as exc:
            raise BagError(f"recorder parameter {exc}") from None

    def _make_callback(self, topic: str):
        writer = self.writer
        clock = self.get_clock()
        counts = self.counts

        def callback(data: bytes) -> None:
            if writer.closed:
                return
            if not writer.has_channel(topic):   # its first message: the channel gets the publishers' QoS
                self._take_offered_qos(topic)
            writer.write(topic, clock.now().nanoseconds, data)
            counts[topic] += 1

        return callback

    def _take_offered_qos(self, topic: str) -> None:
        """Give ``topic``'s channel (not yet written) the QoS its discovered publishers offer;
        the contract's profile stays when none is known."""
        profiles = offered_qos_profiles(self, topic)
        if profiles and self.writer.set_offered_qos(topic, profiles):
            self.qos_source[topic] = "publishers"
        else:
            self.qos_source.setdefault(topic, "contract")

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
            for topic in self.writer.topics:   # topics without a message: publishers known by now?
                if not self.writer.has_channel(topic) and topic in self.counts and self.context.ok():
                    self._take_offered_qos(topic)
            self.writer.close()
            text = f"bag closed: {self.output} ({self.message_count} messages)"
            if self.context.ok():
                self.get_logger().info(text)
            else:  # after shutdown the rosout publisher is gone
                print(f"[bag_recorder] {text}", file=sys.stderr)

    def on_shutdown(self) -> None:
        """Close the bag (the node runner calls this in ``finally``, before destroy_node)."""
        self.close()

    def destroy_node(self) -> None:
        try:
            self.close()
        finally:
            super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console entry (``artforms_record``; ``artforms run``'s recorder process): record until
    SIGINT/SIGTERM, then close the bag."""
    from artforms_ros.ros.node_main import run_node

    return run_node(BagRecorder, args, NODE_NAME)


if __name__ == "__main__":
    raise SystemExit(main())
