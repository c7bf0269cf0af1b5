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
