"""Shared helpers of the hierarchy's rclpy nodes (TASK, PRIM, SERVO).

* :func:`qos` -- the contract QoS of a topic (from :mod:`artforms_ros.ros_contract`, which
  builds it from :mod:`artforms_ros.contract`).
* :class:`JointStateFilter` -- validates an incoming ``sensor_msgs/JointState`` against the
  arm's joint names: wrong length, unknown or missing names and NaN/inf positions are rejected
  (counted per reason); names may come in any order (reordered by name, cached); a message
  without names is taken in arm order when its length fits.
* :class:`Throttle` -- at most one log line per key and period (a flood of bad messages must
  not flood the log).
* :func:`safe_publish` -- ``publish()`` can raise ``RCLError`` under flood (PLATFORM.md): it
  is caught and counted, never fatal.
* :func:`joint_state_msg`, :func:`diag_status`, :func:`diag_array` -- message builders.
* :func:`run_node` -- the main() idiom of every node: ``rclpy.init`` with rclpy's own
  SIGINT/SIGTERM handlers, a SingleThreadedExecutor spun until the node's ``finished`` future
  completes (TASK) or forever (PRIM, SERVO), ``KeyboardInterrupt``/``ExternalShutdownException`` as a normal stop, a clear
  FATAL line and exit code 2 for a configuration error, and in ``finally``: the node's
  ``on_shutdown()`` (save state), ``destroy_node()``, ``rclpy.try_shutdown()``.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .errors import ArtformsError, ConfigError, JointStateError

__all__ = ["qos", "JointStateFilter", "Throttle", "finite_hand", "safe_publish", "joint_state_msg", "diag_status",
           "diag_array", "run_node", "spin_until", "EXIT_CONFIG"]

EXIT_CONFIG = 2


def qos(topic: str, depth: int | None = None):
    """The rclpy QoSProfile of a contract topic (ros_contract.subscription_qos)."""
    from .ros_contract import qos as contract_qos

    return contract_qos(topic, depth)


class Throttle:
    """Rate-limit log lines per key: ``if throttle.ok('bad_js'): log(...)``."""

    def __init__(self, period_s: float = 2.0):
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self.suppressed: dict[str, int] = {}

    def ok(self, key: str) -> bool:
        now = time.monotonic()
        if now - self._last.get(key, -math.inf) >= self.period_s:
            self._last[key] = now
            return True
        self.suppressed[key] = self.suppressed.get(key, 0) + 1
        return False


class JointStateFilter:
    """Turn JointState messages into posture arrays in arm joint order, rejecting bad ones."""

    REASONS = ("wrong_length", "unknown_names", "non_finite")

    def __init__(self, names: Sequence[str]):
        self.names = tuple(names)
        self.n = len(self.names)
        self._index = {n: i for i, n in enumerate(self.names)}
        self._order: dict[tuple[str, ...], np.ndarray | None] = {self.names: None}
        self.rejected = {r: 0 for r in self.REASONS}
        self.accepted = 0
        self.last_order: np.ndarray | None = None

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def _reject(self, reason: str, text: str) -> JointStateError:
        self.rejected[reason] += 1
        return JointStateError(text)

    def position(self, msg: Any, field: str = "position") -> np.ndarray:
        """The message's ``field`` in arm order (float64 array) or JointStateError (counted)."""
        pos = np.asarray(getattr(msg, field), dtype=np.float64)
        names = tuple(msg.name)
        if pos.shape[0] != self.n or (names and len(names) != self.n):
            raise self._reject("wrong_length", f"JointState has {len(names)} names and {pos.shape[0]} positions, "
                                               f"the arm has {self.n} joints {list(self.names)}")
        if names:
            try:
                order = self._order[names]
            except KeyError:
                if set(names) != set(self.names) or len(set(names)) != len(names):
                    unknown = sorted(set(names) - set(self.names))
                    missing = sorted(set(self.names) - set(names))
                    raise self._reject("unknown_names", f"JointState names {list(names)}: unknown {unknown}, "
                                                        f"missing {missing}") from None
                order = np.array([names.index(n) for n in self.names])
                if len(self._order) < 64:
                    self._order[names] = order
            if order is not None:
                pos = pos[order]
        else:
            order = None
        self.last_order = order
        if not np.all(np.isfinite(pos)):
            raise self._reject("non_finite", f"JointState positions are not finite: {pos.tolist()}")
        self.accepted += 1
        return pos

    def velocity(self, msg: Any) -> np.ndarray | None:
        """The velocities of the message last accepted by :meth:`position`, in arm order, or
        None when the message has none (a driver may leave them empty) or they are not finite."""
        if len(msg.velocity) != self.n:
            return None
        v = np.asarray(msg.velocity, dtype=np.float64)
        if self.last_order is not None:
            v = v[self.last_order]
        return v if np.all(np.isfinite(v)) else None

    def stats(self) -> dict[str, int]:
        return {"accepted": self.accepted, **{f"rejected_{k}": v for k, v in self.rejected.items()}}


def finite_hand(node, msg) -> np.ndarray | None:
    """The (x, y) of a hand_position Point, or None after counting (``node.counts['rejected_hand']``)
    and logging (throttled by ``node.throttle``) a non-finite one."""
    if math.isfinite(msg.x) and math.isfinite(msg.y):
        return np.array((msg.x, msg.y))
    node.counts["rejected_hand"] += 1
    if node.throttle.ok("bad_hand"):
        node.get_logger().warning(f"hand_position rejected: not finite ({msg.x}, {msg.y})")
    return None


def safe_publish(pub, msg, counter: dict | None = None, key: str = "publish_errors") -> bool:
    """publish(); an RCLError (flood, shutdown) is counted in ``counter[key]`` and swallowed."""
    try:
        pub.publish(msg)
        return True
    except Exception:  # rclpy._rclpy_pybind11.RCLError and friends
        if counter is not None:
            counter[key] = counter.get(key, 0) + 1
        return False


def joint_state_msg(names: Sequence[str], position: np.ndarray, velocity: np.ndarray | None = None,
                    effort: np.ndarray | None = None, stamp=None):
    from sensor_msgs.msg import JointState

    m = JointState()
    if stamp is not None:
        m.header.stamp = stamp
    m.name = list(names)
    m.position = np.asarray(position, dtype=np.float64).tolist()
    if velocity is not None:
        m.velocity = np.asarray(velocity, dtype=np.float64).tolist()
    if effort is not None:
        m.effort = np.asarray(effort, dtype=np.float64).tolist()
    return m


def diag_status(name: str, values: Mapping[str, Any], level: int = 0, message: str = "", hardware_id: str = ""):
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    s = DiagnosticStatus()
    s.level = bytes([int(level)])
    s.name = name
    s.message = message
    s.hardware_id = hardware_id
    s.values = [KeyValue(key=str(k), value=(f"{v:.6g}" if isinstance(v, float) else str(v)))
                for k, v in values.items()]
    return s


def diag_array(node, statuses: Sequence[Any]):
    """The DiagnosticArray of ``statuses``, stamped now; a status without a ``hardware_id`` gets
    the node's (ros_contract.hardware_id: namespace + name)."""
    from diagnostic_msgs.msg import DiagnosticArray

    from .ros_contract import hardware_id

    for s in statuses:
        if not s.hardware_id:
            s.hardware_id = hardware_id(node)
    a = DiagnosticArray()
    a.header.stamp = node.get_clock().now().to_msg()
    a.status = list(statuses)
    return a


def spin_until(executor, cond: Callable[[], bool], timeout: float, step: float = 0.01) -> bool:
    """Spin ``executor`` until ``cond()`` or the deadline; returns cond()."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        executor.spin_once(timeout_sec=step)
    return bool(cond())


def run_node(make: Callable[[], Any], args: list[str] | None = None, name: str = "node") -> int:
    """main() of a node: see the module docstring. ``make()`` builds the node (after init); a
    node with a ``finished`` Future ends the process when it completes (``exit_code`` is the
    process's exit code), and may define
    ``on_shutdown()`` (called in finally, before destroy_node, also after SIGINT/SIGTERM)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from .dds import apply_fastdds_env

    apply_fastdds_env()   # one machine unless the environment says otherwise (dds.py)
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    executor = None
    rc = 0
    try:
        node = make()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        finished = getattr(node, "finished", None)
        if finished is None:
            executor.spin()
        else:
            # no timeout: a timeout makes rclpy create a timer on every spin_once (slow)
            executor.spin_until_future_complete(finished)
        rc = int(getattr(node, "exit_code", 0) or 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        rc = 0
    except ConfigError as e:
        print(f"[{name}] FATAL: invalid configuration: {e}", file=sys.stderr, flush=True)
        rc = EXIT_CONFIG
    except ArtformsError as e:
        print(f"[{name}] FATAL: {e}", file=sys.stderr, flush=True)
        rc = 1
    finally:
        if node is not None:
            try:
                hook = getattr(node, "on_shutdown", None)
                if hook is not None:
                    hook()
            except Exception as e:  # never lose the destroy/shutdown below
                print(f"[{name}] error during shutdown: {e!r}", file=sys.stderr, flush=True)
                rc = rc or 1
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            node.destroy_node()
        rclpy.try_shutdown()
    return rc
