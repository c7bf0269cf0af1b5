"""Shared helpers of the hierarchy's rclpy nodes (TASK, PRIM, SERVO).

* :func:`qos` -- the contract QoS of a topic (from :mod:`artforms_ros.ros_contract`, which
  builds it from :mod:`artforms_ros.contract`).
* :class:`JointStateFilter` -- validates an incoming ``sensor_msgs/JointState`` against the
  arm's joint names: wrong length, unknown or missing names and NaN/inf positions are rejected
  (counted per reason); names may come in any order (reordered by name, cached); a message
  without names is taken in arm order when its length fits. Given the joint stops, a posture
  beyond them by more than ``margin`` is rejected too (``out_of_range``): a measurement of the
  configured arm cannot be there.
* :class:`Throttle` -- at most one log line per key and period (a flood of bad messages must
  not flood the log).
* :func:`safe_publish` -- ``publish()`` can raise ``RCLError`` under flood (docs/architecture.md): it
  is caught and counted, never fatal.
* :func:`diag_status`, :func:`diag_array` -- message builders; :func:`read_statuses` -- the
  typed side: a DiagnosticArray as :class:`Status` records (node, kind, state, values), so
  TASK and the launcher act on named fields, never on log text.
* :func:`run_node` -- the main() idiom of every node: ``rclpy.init`` with rclpy's own
  SIGINT/SIGTERM handlers, a SingleThreadedExecutor spun until the node's ``finished`` future
  completes (TASK) or forever (PRIM, SERVO), a Ctrl-C that came before rclpy's handler was
  installed honoured right after ``rclpy.init`` (nothing is built or spun; it used to be lost, and
  the node ran on), ``KeyboardInterrupt``/``ExternalShutdownException`` as a normal stop
  (and so any error raised inside rclpy once a signal has shut the context down: the Ctrl-C
  race never exits non-zero), ``-h``/``--help`` prints the node's parameters and starts nothing, a clear
  FATAL line and exit code 2 for a configuration error, and in ``finally``: the node's
  ``on_shutdown()`` (save state), ``destroy_node()``, ``rclpy.try_shutdown()``.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .contract import KEY_SEQ, KEY_STATE, split_status_name
from .errors import ArtformsError, ConfigError, JointStateError, TargetError

__all__ = ["qos", "JointStateFilter", "Throttle", "planner_posture", "autosave", "finite_hand", "check_obstacle",
           "safe_publish", "diag_status", "Status",
           "read_statuses",
           "diag_array", "run_node", "EXIT_CONFIG"]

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
    """Turn JointState messages into posture arrays in arm joint order, rejecting bad ones.

    Joints are matched by name (:meth:`artforms_ros.joint_map.JointMap.index`, the one
    matching rule). A message without names is taken in arm order only when ``by_position``;
    the default (None) allows that only for an arm whose joints have the default names
    ``joint_1 .. joint_n`` (servo_sim's own arm): an arm with configured names gets its
    joints by name or not at all (reason ``unnamed``). ``min_joints`` / ``max_joints`` (in the
    message's convention) with ``margin``: a posture beyond them is refused (``out_of_range``)."""

    REASONS = ("wrong_length", "unknown_names", "non_finite")

    def __init__(self, names: Sequence[str], min_joints: Sequence[float] | None = None,
                 max_joints: Sequence[float] | None = None, margin: float = 0.0, *, by_position: bool | None = None):
        from .joint_map import JointMap, default_joint_names

        self._map = JointMap(names)
        self.names = self._map.names
        self.n = len(self.names)
        self.by_position = (list(self.names) == default_joint_names(self.n)) if by_position is None \
            else bool(by_position)
        self.rejected = {r: 0 for r in self.REASONS}
        if not self.by_position:
            self.rejected["unnamed"] = 0
        self._lo = self._hi = None
        if min_joints is not None and max_joints is not None:
            self._lo = np.asarray(min_joints, dtype=np.float64) - margin
            self._hi = np.asarray(max_joints, dtype=np.float64) + margin
            self.rejected["out_of_range"] = 0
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
        if pos.ndim != 1 or pos.shape[0] != self.n or (names and len(names) != self.n):
            raise self._reject("wrong_length", f"JointState has {len(names)} names and {pos.size} positions, "
                                               f"the arm has {self.n} joints {list(self.names)}")
        order: np.ndarray | None = None
        if names:
            if names != self.names:
                try:
                    order = self._map.index(names)
                except JointStateError as e:
                    raise self._reject("unknown_names", str(e)) from None
                pos = pos[order]
        elif not self.by_position:
            raise self._reject("unnamed", f"JointState has no joint names; this arm's joints {list(self.names)} are "
                                          "matched by name (fill JointState.name)")
        self.last_order = order
        if not np.all(np.isfinite(pos)):
            raise self._reject("non_finite", f"JointState positions are not finite: {pos.tolist()}")
        if self._lo is not None and (np.any(pos < self._lo) or np.any(pos > self._hi)):
            def fmt(a: np.ndarray) -> str:
                return "[" + ", ".join(f"{v:.4g}" for v in a) + "]"

            raise self._reject("out_of_range", f"JointState positions {fmt(pos)} rad are beyond the joint stops "
                                               f"{fmt(self._lo)} .. {fmt(self._hi)} (margin included)")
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


def planner_posture(node, msg, topic: str, note: str = "") -> np.ndarray | None:
    """The joint positions of ``msg`` (a JointState in the robot's convention, read by
    ``node.filter``, which counts the rejected ones) in the planner's convention (``node.jmap``),
    or None after a warning (throttled by ``node.throttle``) naming ``topic`` and the reason."""
    try:
        return node.jmap.to_planner(node.filter.position(msg))
    except JointStateError as e:
        if node.throttle.ok(f"rejected {topic}"):
            node.get_logger().warning(f"{topic} rejected{note}: {e} [{node.filter.rejected_total} rejected so far]")
        return None


def autosave(node, save: Callable[[], Any], what: str) -> bool:
    """A periodic save (``save()``, atomic): counted in ``node.counts['autosaves']``; a failure
    (disk full, directory gone) is logged naming ``what`` and the node keeps running."""
    try:
        save()
    except Exception as e:
        node.get_logger().error(f"autosave of {what} failed: {e}")
        return False
    node.counts["autosaves"] += 1
    return True


def finite_hand(node, msg, reach: float = math.inf) -> np.ndarray | None:
    """The (x, y) of a hand message (Point, PointStamped or PoseStamped: :func:`artforms_ros.hand.hand_xy`),
    or None after counting (``node.counts['rejected_hand']``) and logging (throttled by
    ``node.throttle``) one that is not finite or farther from the base than ``reach`` (the arm's
    reach plus a margin: no measurement of this arm is there)."""
    from .hand import hand_xy

    x, y = hand_xy(msg)
    if math.isfinite(x) and math.isfinite(y) and math.hypot(x, y) <= reach:
        return np.array((x, y))
    node.counts["rejected_hand"] += 1
    if node.throttle.ok("bad_hand"):
        why = "not finite" if not (math.isfinite(x) and math.isfinite(y)) else f"beyond the reach {reach:.4g}"
        node.get_logger().warning(f"hand_position rejected: {why} ({x}, {y}) [{node.counts['rejected_hand']} so far]")
    return None


def check_obstacle(msg: Any, default_radius: float, reach: float, known: Sequence[tuple[float, float, float]],
                   capacity: int) -> tuple[float, float, float] | None:
    """An ``obstacle`` Point (z > 0: its radius, else ``default_radius``) checked against the arm:
    (x, y, radius), None for one already ``known`` at that place, TargetError with the reason
    for one that is not finite, has a radius outside (0, reach], lies farther than reach +
    radius from the base (it can never touch the arm), or would exceed ``capacity``. PRIM and
    SERVO use this one check, so they hold the same obstacles."""
    if not all(math.isfinite(v) for v in (msg.x, msg.y, msg.z)):
        raise TargetError(f"obstacle ({msg.x}, {msg.y}, {msg.z}) is not finite")
    radius = float(msg.z) if msg.z > 0 else float(default_radius)
    if not 0.0 < radius <= reach:
        raise TargetError(f"obstacle radius {radius:.6g} lu is not in (0, {reach:.3f}] (the arm's reach)")
    if math.hypot(msg.x, msg.y) > reach + radius:
        raise TargetError(f"obstacle at ({msg.x:.6g}, {msg.y:.6g}) is farther than reach + radius from the base; "
                          "the arm cannot touch it")
    if any(abs(o[0] - msg.x) < 1e-9 and abs(o[1] - msg.y) < 1e-9 for o in known):
        return None
    if len(known) >= capacity:
        raise TargetError(f"{capacity} obstacles are held already (the capacity)")
    return float(msg.x), float(msg.y), radius


def safe_publish(pub, msg, counter: dict | None = None, key: str = "publish_errors") -> bool:
    """publish(); an RCLError (flood, shutdown) is counted in ``counter[key]`` and swallowed."""
    try:
        pub.publish(msg)
        return True
    except Exception:  # rclpy._rclpy_pybind11.RCLError and friends
        if counter is not None:
            counter[key] = counter.get(key, 0) + 1
        return False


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


@dataclass(frozen=True)
class Status:
    """One DiagnosticStatus of the contract (named ``"<node>: <kind>"``), typed."""

    node: str
    kind: str
    level: int
    message: str
    values: Mapping[str, str]
    hardware_id: str = ""     # the publishing node's fully qualified name (contract convention)

    @property
    def state(self) -> str:
        return self.values.get(KEY_STATE, "")

    def number(self, key: str, default: float = math.nan) -> float:
        """A numeric value (``default`` when missing or not a number)."""
        try:
            return float(self.values[key])
        except (KeyError, ValueError):
            return default

    @property
    def seq(self) -> float:
        return self.number(KEY_SEQ, 0.0)


def read_statuses(msg: Any) -> list[Status]:
    """The statuses of a DiagnosticArray as :class:`Status` records."""
    out = []
    for s in msg.status:
        node, kind = split_status_name(s.name)
        level = s.level[0] if isinstance(s.level, (bytes, bytearray)) else int(s.level)
        out.append(Status(node=node, kind=kind, level=int(level), message=s.message,
                          values={kv.key: kv.value for kv in s.values}, hardware_id=s.hardware_id))
    return out


def _in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _wants_help(argv: Sequence[str]) -> bool:
    """-h / --help before any --ros-args section."""
    for a in argv[1:]:
        if a == "--ros-args":
            return False
        if a in ("-h", "--help"):
            return True
    return False


def node_help(name: str) -> str:
    """Usage of a node executable: how to pass parameters and its own parameter table."""
    from .params import describe_line
    from .ros_params import own_parameters

    specs = own_parameters(name)
    configured = any(p.name == "config_file" for p in specs)
    lines = [f"usage: {name} [--ros-args -p NAME:=VALUE ... | --params-file FILE]", "",
             f"{name}'s own parameters" + (" (and every configuration parameter: `artforms params`):" if configured
                                           else ":")]
    lines += ["  " + describe_line(p) for p in specs]
    return "\n".join(lines)


def run_node(make: Callable[[], Any], args: list[str] | None = None, name: str = "node") -> int:
    """main() of a node: see the module docstring. ``make()`` builds the node (after init); a
    node with a ``finished`` Future ends the process when it completes (``exit_code`` is the
    process's exit code), and may define
    ``on_shutdown()`` (called in finally, before destroy_node, also after SIGINT/SIGTERM)."""
    import signal

    argv = list(args if args is not None else sys.argv)
    if _wants_help(argv):
        print(node_help(name))
        return 0
    # SIGINT: only recorded here; rclpy's own handler (chained in front of this one) shuts the
    # context down and the executor ends with ExternalShutdownException. Python's default
    # handler would also raise KeyboardInterrupt at a random point inside rclpy, where pybind
    # turns it into a RuntimeError: the exit code then depended on timing.
    # Until rclpy.init has installed rclpy's handler, a SIGINT reaches only this one: it must be
    # honoured after init (else the node starts and spins until killed).
    stopped: list[int] = []
    if _in_main_thread():
        signal.signal(signal.SIGINT, lambda signum, frame: stopped.append(signum))

    import faulthandler

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from .dds import apply_fastdds_env

    if _in_main_thread():
        # a stop that hangs can be looked at: SIGUSR1 writes every thread's Python stack to stderr
        faulthandler.register(signal.SIGUSR1, all_threads=True, chain=False)

    def stop_requested() -> bool:
        # a Python call: a Python-level handler still pending runs before this returns
        return bool(stopped)

    apply_fastdds_env()   # one machine unless the environment says otherwise (dds.py)
    rclpy.init(args=argv)
    node = None
    executor = None
    rc = 0
    try:
        # the executor first: built on a context that a Ctrl-C has just shut down, rclpy's
        # Executor fails half-way and prints a traceback from its __del__
        executor = SingleThreadedExecutor()
        if stop_requested():        # Ctrl-C before rclpy's handler existed: build nothing
            return 0
        node = make()
        executor.add_node(node)
        finished = getattr(node, "finished", None)
        if not stop_requested():    # (a Ctrl-C while the node was built: rclpy shut the context down)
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
    except Exception:
        if rclpy.ok() and not stopped:
            raise
        # Ctrl-C / SIGTERM landed inside rclpy (a take or publish on a context being shut down
        # raises RCLError / RuntimeError): that is the requested stop, not a failure
        rc = 0
    finally:
        if node is not None:
            try:
                hook = getattr(node, "on_shutdown", None)
                if hook is not None:
                    hook()
            except Exception as e:  # never lose the destroy/shutdown below
                print(f"[{name}] error during shutdown: {e!r}", file=sys.stderr, flush=True)
                rc = rc or 1
            try:
                if executor is not None:
                    executor.shutdown(timeout_sec=1.0)
                node.destroy_node()
            except Exception as e:  # the same shutdown race, on the way out
                if rclpy.ok() and not stopped:
                    raise
                print(f"[{name}] note: {type(e).__name__} while destroying the node after shutdown", file=sys.stderr,
                      flush=True)
        elif executor is not None:   # stopped before the node existed
            executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()
    return rc
