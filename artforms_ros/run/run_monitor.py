"""What ``artforms run`` hears and shows while a run is up: :class:`RunMonitor` (the launcher's
own node on the run's domain, keeping TASK's progress statuses in order and the ready states of
the nodes that report one: the recorder, the Foxglove relay) and :class:`ProgressDisplay` (a bar with an ETA on a terminal, lines otherwise)."""

from __future__ import annotations

import collections
import math
import threading
from typing import Mapping, TextIO

from artforms_ros.core.contract import TASK_NODE_NAME

__all__ = ["RunMonitor", "ProgressDisplay"]


class RunMonitor:
    """The launcher's own node on the run's domain: keeps the latest typed statuses of TASK
    (``progress``) and of every node's ``ready`` status from ``/diagnostics``, spun in a thread, and
    every progress status in the order it came (:meth:`drain`), so that none is skipped however
    fast segments end."""

    def __init__(self, domain_id: int):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        from artforms_ros.core.contract import DIAGNOSTICS_TOPIC
        from artforms_ros.ros.ros_domain import localhost_context
        from artforms_ros.ros.ros_contract import qos

        self.ctx = localhost_context(domain_id)
        self.node = Node("artforms_run_monitor", context=self.ctx, enable_rosout=False,
                         start_parameter_services=False)
        self.progress: dict[str, float] = {}
        self._queue: collections.deque[tuple[dict[str, float], str]] = collections.deque()
        self.last_reason = ""
        #: the latest ``ready`` state by node name (``recording``/``relaying``, then ``matched``)
        self.ready: dict[str, str] = {}
        self._lock = threading.Lock()
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diag, qos(DIAGNOSTICS_TOPIC, 200))
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="artforms-run-monitor", daemon=True)
        self._thread.start()

    def _on_diag(self, msg) -> None:
        from artforms_ros.core.contract import StatusKind
        from artforms_ros.ros.diagnostics import read_statuses

        for st in read_statuses(msg):
            with self._lock:
                if st.node == TASK_NODE_NAME and st.kind == StatusKind.PROGRESS.value:
                    self.progress = {k: st.number(k) for k in ("segments", "of", "reached", "failed", "elapsed_s")}
                    self.last_reason = st.values.get("last_reason", "")
                    self._queue.append((dict(self.progress), self.last_reason))
                elif st.kind == StatusKind.READY.value:
                    self.ready[st.node] = st.state

    def _spin(self) -> None:
        while not self._stop.is_set():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except Exception:  # the context went away under us at shutdown
                if self._stop.is_set() or not self.ctx.ok():
                    return
                raise

    def drain(self) -> list[tuple[dict[str, float], str]]:
        """Every progress status (values, last failure reason) since the last drain, in order."""
        with self._lock:
            out = list(self._queue)
            self._queue.clear()
        return out

    def forget(self, node: str) -> None:
        """``node``'s ready state back to none (its process was replaced: the new one reports anew)."""
        with self._lock:
            self.ready.pop(node, None)

    def snapshot(self) -> tuple[dict[str, float], str]:
        """TASK's latest progress values and the last failure reason."""
        with self._lock:
            return dict(self.progress), self.last_reason

    def ready_state(self, node: str) -> str:
        """The latest ``ready`` state ``node`` reported ('' before its first)."""
        with self._lock:
            return self.ready.get(node, "")

    def close(self) -> None:
        import rclpy

        self._stop.set()
        self._thread.join(timeout=5.0)
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            rclpy.try_shutdown(context=self.ctx)


class ProgressDisplay:
    """TASK's progress: a one-line bar with an ETA on a terminal; otherwise (a log, a pipe) a line
    every ``every_s`` seconds of the run (TASK's ``elapsed_s``, so it does not depend on how often
    statuses come) and a last line with the true count when the run ends or is stopped."""

    def __init__(self, stream: TextIO, every_s: float = 10.0, bar: bool | None = None, width: int = 30):
        self.stream = stream
        self.every_s = max(0.0, float(every_s))
        self.bar = bool(bar) if bar is not None else bool(getattr(stream, "isatty", lambda: False)())
        self.width = width
        self.shown = -1
        self.lined = -1         # the segment count of the last progress line written
        self.lined_s = 0.0      # and the run's time then
        self.failed = 0
        self._open = False
        self._text = ""

    def update(self, p: Mapping[str, float], reason: str = "") -> None:
        k = int(p.get("segments", 0) or 0)
        elapsed = float(p.get("elapsed_s", 0.0) or 0.0)
        if k == self.shown and (self.bar or elapsed - self.lined_s < self.every_s):
            return      # off a terminal a slow segment still gets its line every every_s (TASK's periodic status)
        of = int(p.get("of", 0) or 0)
        failed = int(p.get("failed", 0) or 0)
        if failed > self.failed:
            self._line(f"  segment {k - 1} failed: {reason or 'see task.json'}")
        self.failed = failed
        self.shown = k
        text = f"{k}/{of} segments, {int(p.get('reached', 0) or 0)} reached, {failed} failed, {elapsed:.1f} s"
        self._text = text
        if self.bar:
            eta = elapsed / k * (of - k) if k > 0 and of >= k else math.nan
            filled = int(self.width * k / of) if of > 0 else 0
            self.stream.write(f"\r  [{'#' * filled}{'-' * (self.width - filled)}] {text}, ETA "
                              f"{'?' if math.isnan(eta) else f'{eta:.0f} s'}\x1b[K")
            self.stream.flush()
            self._open = True
        elif elapsed - self.lined_s >= self.every_s or (k == of and k != self.lined):
            self.lined, self.lined_s = k, elapsed
            self._line(f"  progress: {text}")

    def _line(self, text: str) -> None:
        if self._open:
            self.stream.write("\n")
            self._open = False
        self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        """End the display: a terminal's bar gets its newline; a log its last line with the true
        count, unless the last line written already says it."""
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False
        elif not self.bar and self._text and self.shown != self.lined:
            self.lined = self.shown
            self._line(f"  progress: {self._text}")
