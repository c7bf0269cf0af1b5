"""Shared helpers of the node tests: a private rclpy Context on a test-specific domain, with
DDS discovery kept on this machine."""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

import rclpy
from rclpy.context import Context


@contextmanager
def private_context(monkeypatch, domain_id: int) -> Iterator[Context]:
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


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
        import time

        deadline = time.monotonic() + (self.DEFAULT_TIMEOUT if timeout is None else timeout)
        while time.monotonic() < deadline:
            if cond():
                return True
            self.executor.spin_once(timeout_sec=0.005)
        return bool(cond())

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def close(self) -> None:
        for n in list(self.nodes):
            self.remove(n)
        self.executor.shutdown(timeout_sec=1.0)
