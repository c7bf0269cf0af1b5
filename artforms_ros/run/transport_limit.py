"""The transport's own limit, measured: the ping-pong of ``ros.pingpong`` between an echo node
process and this process, on a leased domain of this machine (``artforms bench``)."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Any

from artforms_ros.run.processes import NodeProcess, node_env
from artforms_ros.run.run_policy import choose_domain

__all__ = ["measure_pingpong"]


def measure_pingpong(exchanges: int = 3000, joints: int = 9, blocks: int = 5, *, domain_id: int | None = None,
                     log_dir: str | Path | None = None) -> dict[str, Any]:
    """Exchanges per second and round-trip times between this process and an echo process (see
    ``ros.pingpong.exchange_rounds``); the echo process is stopped before this returns. Its log
    goes to ``log_dir`` (default: a temporary directory, removed)."""
    from artforms_ros.ros.pingpong import ECHO_NODE, exchange_rounds
    from artforms_ros.ros.ros_domain import localhost_context

    domain, lease = choose_domain(domain_id)
    tmp = Path(tempfile.mkdtemp(prefix="artforms_pingpong_")) if log_dir is None else Path(log_dir)
    echo = NodeProcess("pingpong_echo", "artforms_ros.ros.pingpong", {}, tmp / "pingpong_echo.log",
                       node_env(domain), node_name=ECHO_NODE)
    ctx = None
    try:
        ctx = localhost_context(domain)
        return exchange_rounds(ctx, exchanges, joints, blocks,
                               lambda: None if echo.alive() else f"{echo.ended()}:\n{echo.log_tail()}")
    finally:
        if ctx is not None:
            ctx.try_shutdown()
        echo.stop(grace_s=3.0)
        lease.release()
        if log_dir is None:
            shutil.rmtree(tmp, ignore_errors=True)
