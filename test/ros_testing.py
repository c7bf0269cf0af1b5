"""Helpers of the node tests (fixtures are in conftest.py): the one bounded :func:`spin_until`,
:class:`NodeHarness` (nodes of one private Context on one executor, a probe node, teardown) and
:func:`stop_process` (end a node process started in its own session)."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from typing import Callable

from rclpy.context import Context


def spin_until(executor, cond: Callable[[], bool], timeout: float = 10.0, step: float = 0.005) -> bool:
    """Spin ``executor`` until ``cond()`` holds or ``timeout`` s passed; returns ``cond()``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        executor.spin_once(timeout_sec=step)
    return bool(cond())


def stop_process(p: subprocess.Popen, timeout: float = 10.0) -> None:
    """SIGINT the process group of ``p`` (started with ``start_new_session=True``), as Ctrl-C
    would; SIGKILL it if it has not ended within ``timeout`` s."""
    os.killpg(p.pid, signal.SIGINT)
    try:
        p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()


class NodeHarness:
    """Nodes of one private context on one SingleThreadedExecutor, a `probe` node for the test's
    own publishers/subscriptions, bounded spinning, and orderly teardown (on_shutdown first)."""

    DEFAULT_TIMEOUT = 10.0

    def __init__(self, ctx: Context, tmp):
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        self.ctx = ctx
        self.tmp = tmp
        self.executor = SingleThreadedExecutor(context=ctx)
        self.nodes: list = []
        self.probe = self.add(Node("probe", context=ctx))

    @staticmethod
    def params(**kw):
        from rclpy.parameter import Parameter

        return [Parameter(k, value=v) for k, v in kw.items()]

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def remove(self, node) -> None:
        if hasattr(node, "on_shutdown"):
            node.on_shutdown()
        self.executor.remove_node(node)
        self.nodes.remove(node)
        node.destroy_node()

    def spin_until(self, cond, timeout: float | None = None) -> bool:
        return spin_until(self.executor, cond, self.DEFAULT_TIMEOUT if timeout is None else timeout)

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def close(self) -> None:
        for n in list(self.nodes):
            self.remove(n)
        self.executor.shutdown(timeout_sec=1.0)

    def __enter__(self) -> "NodeHarness":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def watch_ready(ctx, node_name: str):
    """A probe node on ``ctx`` that collects the ``state`` of ``node_name``'s ``ready`` statuses on
    /diagnostics (the recorder's and the Foxglove relay's): (the probe, the states as they come)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node

    from artforms_ros.core.contract import DIAGNOSTICS_TOPIC
    from artforms_ros.ros.ros_contract import qos

    probe = Node("ready_probe", context=ctx)
    states: list[str] = []
    probe.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, lambda m: states.extend(
        kv.value for st in m.status if st.name == f"{node_name}: ready" for kv in st.values if kv.key == "state"),
        qos(DIAGNOSTICS_TOPIC, 100))
    return probe, states
