"""``artforms_foxglove``: the run's topics live in Foxglove, with no ROS on the viewer's side.

The node subscribes to the contract's topics (``topics``; default: what a recording holds) as
serialized messages and relays each, unchanged, on a channel of a Foxglove WebSocket server
(foxglove-sdk, ``ws://host:port``): CDR with the message's full ``ros2msg`` definition as the
schema, exactly what a bag's MCAP channel carries, so Foxglove decodes JointState, Point,
MarkerArray and DiagnosticArray as it does from a bag. In Foxglove: *Open connection* ->
*Foxglove WebSocket* -> ``ws://localhost:8765``; the 3D panel shows ``markers`` (the arm, the
targets, the hand path) and the plot panels ``joint_states`` and ``hand_position``. Nothing is
sent back: Foxglove clients cannot publish, call services or set parameters through it.

``artforms run --foxglove [PORT]`` starts it beside the hierarchy and starts TASK only once the
relay is matched to the run's publishers (``ready_topics``: a ``ready`` status, ``relaying`` then
``matched``, as the recorder's), so Foxglove sees the run from its first target. Messages are logged with the
node's ROS time (simulated time under ``use_sim_time``). Ctrl-C stops the server and exits 0.
"""

from __future__ import annotations

import sys
from typing import Any

from rclpy.node import Node

from artforms_ros.core.errors import ArtformsError
from artforms_ros.ros.foxglove_params import NODE_NAME, PARAMS


class FoxgloveUnavailable(ArtformsError):
    """foxglove-sdk is not installed."""


class FoxgloveRelay(Node):
    """Contract topics -> a Foxglove WebSocket server; ``**kwargs`` go to rclpy's Node."""

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs: Any):
        super().__init__(node_name, **kwargs)
        try:
            import foxglove
        except ImportError as e:
            raise FoxgloveUnavailable(f"the Foxglove relay needs foxglove-sdk ({e}): pip install foxglove-sdk "
                                      "(scripts/setup.sh installs it)") from None
        from artforms_ros.bags.messages import typestore
        from artforms_ros.core.contract import ContractError, recorded_topics
        from artforms_ros.ros.diagnostics import announce_ready
        from artforms_ros.ros.ros_contract import contract_topics, message_class, qos_profile
        from artforms_ros.ros.ros_params import declare, guard_parameters, runtime_checks
        from artforms_ros.ros.ros_sources import ControlGuard

        p = {spec.name: declare(self, spec, recorded_topics() if spec.name == "topics" else None) for spec in PARAMS}
        try:
            specs = contract_topics(self, [str(t) for t in p["topics"]], str(p["hand_type"]))
        except ContractError as exc:
            raise ArtformsError(f"foxglove_relay parameter 'topics': {exc}") from None
        self.counts: dict[str, int] = {full: 0 for full in specs}
        self.server = foxglove.start_server(name="artforms", host=str(p["host"]), port=int(p["port"]))
        store = typestore()
        self.channels: dict[str, Any] = {}
        self._subs = []
        try:
            for full, spec in specs.items():
                msgdef, _ = store.generate_msgdef(spec.msgtype, ros_version=2)
                ch = foxglove.Channel(full, message_encoding="cdr",
                                      schema=foxglove.Schema(name=spec.msgtype, encoding="ros2msg",
                                                             data=msgdef.encode("utf-8")))
                self.channels[full] = ch
                self._subs.append(self.create_subscription(
                    message_class(spec.msgtype), full, self._relay(full, ch),
                    qos_profile(spec.subscriber_qos, depth=int(p["queue_depth"])), raw=True))
            try:
                self._ready_timer = announce_ready(self, self._subs, [str(t) for t in p["ready_topics"]], "relaying")
            except ValueError as exc:
                raise ArtformsError(f"foxglove_relay parameter {exc}") from None
        except BaseException:
            self.server.stop()
            raise
        guard_parameters(self, runtime_checks(PARAMS))
        self.control_counts: dict[str, int] = {}
        ControlGuard(self, p["control_sources"], self.control_counts).guard_parameter_writes()
        self.port = int(self.server.port)
        self.get_logger().info(f"Foxglove WebSocket server on ws://{p['host']}:{self.port} relaying "
                               f"{sorted(specs)} (Foxglove: Open connection -> Foxglove WebSocket)")

    def _relay(self, full: str, ch: Any):
        clock, counts, log = self.get_clock(), self.counts, self.get_logger()

        def callback(data: bytes) -> None:
            ch.log(data, log_time=clock.now().nanoseconds)
            counts[full] += 1
            if counts[full] == 1:   # a topic that never says this is one whose publisher never matched
                log.info(f"relaying {full}: its first message")

        return callback

    def counts_text(self) -> str:
        """``relayed N messages (/a 12, /b 3, /c 0)``: every topic, the silent ones too."""
        return (f"relayed {sum(self.counts.values())} messages ("
                + ", ".join(f"{t} {n}" for t, n in sorted(self.counts.items())) + ")")

    def on_shutdown(self) -> None:
        self.server.stop()
        text = f"server stopped; {self.counts_text()}"
        if self.context.ok():
            self.get_logger().info(text)
        else:  # after shutdown the rosout publisher is gone
            print(f"[{NODE_NAME}] {text}", file=sys.stderr, flush=True)


def main(args: list[str] | None = None) -> int:
    from artforms_ros.ros.node_main import run_node

    return run_node(lambda: FoxgloveRelay(), args, NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
