"""Start the TASK/PRIM/SERVO hierarchy (and a recorder) as separate processes over DDS.

``run_hierarchy`` is what ``artforms run`` does (``artforms bench`` times it:
:func:`artforms_ros.bench.bench_hierarchy`).

Processes: ``servo_sim``, ``artforms_prim``, ``task_sim`` and ``artforms_record`` (unless
``record`` is False), each started as ``sys.executable -m <module> --ros-args -p ...`` (the
same code as the console scripts; no dependence on PATH), each in its own session/process
group (so a terminal's Ctrl-C reaches only the launcher, which then stops them in order) and
with a parent-death signal (``PR_SET_PDEATHSIG``: SIGTERM when the launcher goes, however it
goes -- SIGKILL or a crash included -- so no node outlives it), with

* ``ROS_DOMAIN_ID``: ``domain_id`` if given (refused when this package's nodes already run
  there: two runs on one domain wreck each other), else a domain of this run's own in
  110..232, leased for the run (:mod:`artforms_ros.ros_domain`: no other ``artforms run`` or
  test on this machine gets it) and checked to have no nodes at all;
* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: DDS discovery stays on this machine;
* stdout/stderr of each node in ``<out>/logs/<node>.log``.

Start order: recorder (it must be subscribed before the first target), SERVO, PRIM, TASK. The
launcher learns the nodes' state from their typed statuses on ``/diagnostics`` (a monitor node
of its own, :class:`RunMonitor`), never from log text: TASK is started once the recorder's
``ready`` status says it is matched to the publishers of SERVO and PRIM
(the recorder's ``ready_topics``), and TASK itself waits (``wait_for_nodes``) until the recorder is
matched to its ``target`` and ``obstacle`` publishers, so the bag holds the run from its first
step. Progress comes from TASK's ``progress`` status: a one-line bar with an ETA on a
terminal, a line every ``progress_every`` segments otherwise. When TASK exits, PRIM (which then
writes summary.json and saves its memory), SERVO and the recorder (last, so it records to the
end) are stopped, each with SIGINT, then SIGTERM after ``grace_s``, then SIGKILL; the same
happens in ``finally`` on Ctrl-C/SIGTERM/SIGHUP of the launcher or when a node dies. A node
that dies early raises :class:`HierarchyError` with the tail of its log.

Output directory: a new one by default. An existing one that holds a run (metrics.csv,
memory.npz, task.json) is refused unless ``resume`` (PRIM and TASK continue it; the launcher
says what it resumes) or ``force`` (the old run's files are removed first).

Outputs: ``<out>/metrics.csv``, ``summary.json``, ``memory.npz`` (or the config's
``memory_file``), ``servo_feedforward.npz`` (the dynamic servo's learned CMAC feedforward),
``task.json``, ``logs/``; the bag in ``record`` (default ``bags/run_<timestamp>``).
"""

from __future__ import annotations

import collections
import json
import math
import os
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, TextIO

from .dds import fastdds_env
from .errors import ArtformsError
from .paths import DEFAULT_CONFIG, config_file
from .ros_params import ros_args_for

__all__ = ["HierarchyError", "RunResult", "NodeProcess", "run_hierarchy", "MODULES", "RECORDER_WAIT_TOPICS",
           "RunMonitor", "RUN_FILES", "DEFAULT_DOMAINS"]

MODULES = {
    "servo_sim": "servo_sim.servo_node",
    "artforms_prim": "artforms_ros.prim_node",
    "task_sim": "task_sim.task_node",
    "recorder": "artforms_ros.recorder_node",
}
#: the recorder of a run reports ``matched`` once these have publishers (its ``ready_topics``):
#: SERVO's and PRIM's topics, so TASK starts only when the bag will hold the run from its first step
RECORDER_WAIT_TOPICS = ("joint_states", "hand_position", "contact", "joint_command", "markers")


NODE_NAMES = {"recorder": "bag_recorder"}
#: the range the default ROS_DOMAIN_ID of a run is leased from
DEFAULT_DOMAINS = (110, 232)
#: what a run leaves in its output directory (what --force removes)
RUN_FILES = ("metrics.csv", "summary.json", "memory.npz", "memory.kfield.npz", "task.json",
             "servo_feedforward.npz")
PR_SET_PDEATHSIG = 1


class HierarchyError(ArtformsError):
    """A node of the hierarchy failed (died, or TASK did not finish), or the run cannot start."""


def _child_setup(parent_pid: int) -> Callable[[], None]:
    """preexec_fn of a node process: SIGTERM when the launcher dies (Linux prctl), and exit at
    once if it died before that was set."""
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        prctl = libc.prctl
    except (OSError, AttributeError):  # not Linux: the process group still lets the launcher stop them
        prctl = None

    def setup() -> None:
        if prctl is not None:
            prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        if os.getppid() != parent_pid:
            os._exit(1)

    return setup


def node_env(domain_id: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    env.update(fastdds_env(env))   # one machine: Fast DDS on loopback + shared memory only (dds.py)
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    root = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def exit_text(code: int | None) -> str:
    """'exited with code N', 'was killed by SIGKILL (signal 9)' (a negative Popen return code), or
    'is still running'."""
    if code is None:
        return "is still running"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = "an unknown signal"
        return f"was killed by {name} (signal {-code})"
    return f"exited with code {code}"


class NodeProcess:
    """One node process in its own process group, output to a log file."""

    def __init__(self, name: str, module: str, params: Mapping[str, Any], log_path: Path, env: Mapping[str, str],
                 python: str | None = None, node_name: str | None = None):
        self.name = name
        self.log_path = Path(log_path)
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self.argv = [python or sys.executable, "-m", module, *ros_args_for({"__node": node_name or name, **params})]
        self._log = open(self.log_path, "wb")
        # the log's first line is the launcher's: a node that dies before it writes anything
        # (killed during its imports) still has a log that says what was started
        self._log.write(f"[launcher] {name}: {shlex.join(self.argv)}\n".encode())
        self._log.flush()
        self.proc = subprocess.Popen(self.argv, stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=dict(env), start_new_session=True, preexec_fn=_child_setup(os.getpid()))
        self.pid = self.proc.pid

    def poll(self) -> int | None:
        return self.proc.poll()

    def alive(self) -> bool:
        return self.proc.poll() is None

    def signal(self, sig: int) -> None:
        try:
            os.killpg(self.pid, sig)
        except ProcessLookupError:
            pass

    def stop(self, grace_s: float = 5.0, term_s: float = 3.0) -> int:
        """SIGINT, wait ``grace_s``; SIGTERM, wait ``term_s``; SIGKILL. Returns the exit code."""
        try:
            for sig, wait in ((signal.SIGINT, grace_s), (signal.SIGTERM, term_s)):
                if self.proc.poll() is not None:
                    break
                self.signal(sig)
                try:
                    self.proc.wait(timeout=wait)
                except subprocess.TimeoutExpired:
                    continue
            if self.proc.poll() is None:
                self.signal(signal.SIGKILL)
                self.proc.wait(timeout=10)
            # children of the node (none expected) go with its group
            self.signal(signal.SIGKILL)
        finally:
            self._log.close()
        return int(self.proc.returncode)

    def kill(self) -> None:
        """SIGKILL now (fault injection)."""
        self.signal(signal.SIGKILL)
        self.proc.wait(timeout=10)

    def log_tail(self, lines: int = 20) -> str:
        """The last ``lines`` lines of the node's log, under a line naming the log; when the node
        wrote nothing (it died during its imports), says so."""
        try:
            text = self.log_path.read_text(errors="replace").splitlines()
        except OSError as e:
            return f"(its log {self.log_path} cannot be read: {e})"
        own = [t for t in text if not t.startswith("[launcher] ")]
        if not own:
            return f"(the node wrote nothing to its log {self.log_path} before it ended: it died while starting)"
        return "\n".join([f"(last lines of {self.log_path})", *text[-lines:]])

    def ended(self) -> str:
        """How the process ended: 'exited with code N' or 'was killed by SIGNAME (signal N)'."""
        return exit_text(self.proc.poll())


@dataclass
class RunResult:
    summary: dict[str, Any]
    out_dir: Path
    bag: Path | None
    memory_file: Path
    task: dict[str, Any]
    returncodes: dict[str, int] = field(default_factory=dict)
    domain_id: int = 0
    wall_time_s: float = 0.0
    resumed: str = ""          # what the run continued ("" for a fresh run)


class RunMonitor:
    """The launcher's own node on the run's domain: keeps the latest typed statuses of TASK
    (``progress``) and the recorder (``ready``) from ``/diagnostics``, spun in a thread, and
    every progress status in the order it came (:meth:`drain`), so that none is skipped however
    fast segments end."""

    def __init__(self, domain_id: int):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        from .contract import DIAGNOSTICS_TOPIC
        from .ros_domain import localhost_context
        from .ros_util import qos

        self.ctx = localhost_context(domain_id)
        self.node = Node("artforms_run_monitor", context=self.ctx, enable_rosout=False,
                         start_parameter_services=False)
        self.progress: dict[str, float] = {}
        self._queue: collections.deque[tuple[dict[str, float], str]] = collections.deque()
        self.last_reason = ""
        self.recorder_state = ""
        self._lock = threading.Lock()
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diag, qos(DIAGNOSTICS_TOPIC, 200))
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="artforms-run-monitor", daemon=True)
        self._thread.start()

    def _on_diag(self, msg) -> None:
        from .contract import StatusKind
        from .ros_util import read_statuses

        for st in read_statuses(msg):
            with self._lock:
                if st.node == "task_sim" and st.kind == StatusKind.PROGRESS.value:
                    self.progress = {k: st.number(k) for k in ("segments", "of", "reached", "failed", "elapsed_s")}
                    self.last_reason = st.values.get("last_reason", "")
                    self._queue.append((dict(self.progress), self.last_reason))
                elif st.node == NODE_NAMES["recorder"] and st.kind == StatusKind.READY.value:
                    self.recorder_state = st.state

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

    def snapshot(self) -> tuple[dict[str, float], str, str]:
        with self._lock:
            return dict(self.progress), self.last_reason, self.recorder_state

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
    """TASK's progress: a one-line bar with an ETA on a terminal, else a line every ``every`` segments."""

    def __init__(self, stream: TextIO, every: int = 10, bar: bool | None = None, width: int = 30):
        self.stream = stream
        self.every = max(1, int(every))
        self.bar = bool(bar) if bar is not None else bool(getattr(stream, "isatty", lambda: False)())
        self.width = width
        self.shown = -1
        self.lined = 0          # the segment count of the last progress line written
        self.failed = 0
        self._open = False

    def update(self, p: Mapping[str, float], reason: str = "") -> None:
        k = int(p.get("segments", 0) or 0)
        if k == self.shown:
            return
        of = int(p.get("of", 0) or 0)
        failed = int(p.get("failed", 0) or 0)
        elapsed = float(p.get("elapsed_s", 0.0) or 0.0)
        if failed > self.failed:
            self._line(f"  segment {k - 1} failed: {reason or 'see task.json'}")
        self.failed = failed
        self.shown = k
        text = f"{k}/{of} segments, {int(p.get('reached', 0) or 0)} reached, {failed} failed, {elapsed:.1f} s"
        if self.bar:
            eta = elapsed / k * (of - k) if k > 0 and of >= k else math.nan
            filled = int(self.width * k / of) if of > 0 else 0
            self.stream.write(f"\r  [{'#' * filled}{'-' * (self.width - filled)}] {text}, ETA "
                              f"{'?' if math.isnan(eta) else f'{eta:.0f} s'}\x1b[K")
            self.stream.flush()
            self._open = True
        elif k // self.every > self.lined // self.every or (k == of and k != self.lined):
            # every multiple of ``every`` crossed gets its line, also when a status was missed
            self.lined = k
            self._line(f"  progress: {text}")

    def _line(self, text: str) -> None:
        if self._open:
            self.stream.write("\n")
            self._open = False
        self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False


def _timestamp() -> str:
    return time.strftime("%Y%m%d_%H%M%S")


def start_node(name: str, params: Mapping[str, Any], out: Path, env: Mapping[str, str]) -> NodeProcess:
    return NodeProcess(name, MODULES[name], params, out / "logs" / f"{name}.log", env,
                       node_name=NODE_NAMES.get(name, name))


def check_run_config(cfg) -> None:
    """Refuse (TargetError) a run whose task TASK would refuse, before any node starts or any
    file is written: no target usable (not finite, or out of reach within the joint stops)."""
    from task_sim.sequencer import Sequencer

    from .arm import PlanarArm

    arm = PlanarArm.from_config(cfg)
    Sequencer(cfg["targets"], segments=1, reachable=lambda p: arm.reachable(p))


def _missing_dirs(path: Path) -> list[Path]:
    """``path`` and those of its parents that do not exist yet, deepest first."""
    out = []
    p = Path(path).absolute()
    while not p.exists():
        out.append(p)
        p = p.parent
    return out


def _remove_empty(dirs: list[Path]) -> None:
    """Remove the directories of :func:`_missing_dirs` again, deepest first, where still empty."""
    for d in dirs:
        try:
            d.rmdir()
        except OSError:
            return


def prepare_out_dir(out: Path, *, resume: bool, force: bool) -> str:
    """Check ``out`` before a run: a directory holding a run is continued (``resume``), cleared
    (``force``) or refused (HierarchyError). Returns what is resumed ("" for a fresh run)."""
    found = [f for f in RUN_FILES if (out / f).is_file()]
    if not found:
        return ""
    if resume and force:
        raise HierarchyError("--resume and --force contradict each other")
    if resume:
        return describe_run(out)
    if force:
        for f in found:
            (out / f).unlink()
        shutil.rmtree(out / "logs", ignore_errors=True)
        return ""
    raise HierarchyError(f"output directory {out} holds a run ({describe_run(out)}); pass --resume to continue it, "
                         f"--force to replace it, or choose another --out")


def describe_run(out: Path) -> str:
    """One line: what a run directory holds (segments in metrics.csv, memory vectors)."""
    from .metrics import read_metric_rows

    parts = []
    if (out / "metrics.csv").is_file():
        parts.append(f"{len(read_metric_rows(out / 'metrics.csv'))} segments in metrics.csv")
    if (out / "memory.npz").is_file():
        try:
            from .cmac import CMAC

            parts.append(f"memory.npz with {CMAC.load(out / 'memory.npz').memory_vectors()} vectors")
        except Exception as e:  # reported; PRIM refuses a corrupt memory at start-up with the reason
            parts.append(f"memory.npz that does not load ({e})")
    if (out / "task.json").is_file():
        parts.append("task.json")
    return ", ".join(parts) or "files of a run"


def choose_domain(domain_id: int | None):
    """(domain id, lease). A given id is leased exactly (the same lock a chosen one takes, so of
    two runs started together on one id the second is refused at once, the holder named) and
    refused when this package's nodes run there all the same (started by hand); the default is
    leased from DEFAULT_DOMAINS and must have no nodes at all."""
    from .ros_domain import DomainBusyError, domain_nodes, lease_domain, package_nodes

    if domain_id is not None:
        try:
            lease = lease_domain(exact=int(domain_id))
        except DomainBusyError as e:
            raise HierarchyError(str(e)) from None
        ours = package_nodes(domain_nodes(int(domain_id)))
        if ours:
            lease.release()
            raise HierarchyError(f"ROS_DOMAIN_ID {domain_id} already runs {ours} (another artforms run?); two runs "
                                 "on one domain wreck each other: choose another --domain-id")
        return int(domain_id), lease
    try:
        lease = lease_domain(*DEFAULT_DOMAINS, accept=lambda d: not domain_nodes(d))
    except DomainBusyError as e:
        raise HierarchyError(str(e)) from None
    return lease.domain_id, lease


def run_hierarchy(config: str | os.PathLike = DEFAULT_CONFIG, *, segments: int | None = None,
                  record: str | os.PathLike | bool | None = None, out_dir: str | os.PathLike | None = None,
                  domain_id: int | None = None, node_params: Mapping[str, Mapping[str, Any]] | None = None,
                  progress: bool = True, stream: TextIO | None = None, timeout_s: float | None = None,
                  grace_s: float = 10.0, on_started: Callable[[dict[str, NodeProcess]], None] | None = None,
                  recorder_flush_s: float | None = None, resume: bool = False, force: bool = False,
                  autosave_period: float | None = None, progress_bar: bool | None = None) -> RunResult:
    """Run the hierarchy until TASK finishes (see the module docstring).

    ``record``: a bag directory, None for ``bags/run_<timestamp>``, False for no recording.
    ``node_params``: extra ROS parameters per node name (``servo_sim``, ``artforms_prim``,
    ``task_sim``, ``recorder``). ``timeout_s``: give up (HierarchyError) if TASK has not
    finished by then. ``on_started(procs)`` is called once all processes are started (tests use
    it for fault injection). ``resume`` / ``force``: see the module docstring.
    ``autosave_period``: PRIM saves its memory this often (s; it also saves by segments).
    ``progress_bar``: None = a bar when ``stream`` is a terminal."""
    stream = stream or sys.stderr
    cfg_path = config_file(config).resolve()
    from .config import load_config

    check_run_config(load_config(cfg_path))  # refuse a bad configuration or task before starting anything
    stamp = _timestamp()
    out = Path(out_dir) if out_dir else Path("runs") / f"run_{stamp}"
    made = _missing_dirs(out)
    out.mkdir(parents=True, exist_ok=True)
    out = out.resolve()
    try:
        resumed = prepare_out_dir(out, resume=resume, force=force)
        bag: Path | None
        if record is False:
            bag = None
        elif record is None or record is True:
            bag = (Path("bags") / f"run_{stamp}").resolve()
        else:
            bag = Path(record).resolve()
        if bag is not None and bag.exists() and any(bag.iterdir()):
            raise HierarchyError(f"bag directory {bag} exists and is not empty; choose another with --record")
        domain, lease = choose_domain(domain_id)
    except BaseException:
        _remove_empty(made)     # a refused run leaves the file system as it found it
        raise
    env = node_env(domain)
    extra = {k: dict(v) for k, v in (node_params or {}).items()}
    common = {"config_file": str(cfg_path)}
    prim_extra = {"resume": bool(resume), **({"autosave_period": float(autosave_period)}
                                             if autosave_period is not None else {})}
    params = {
        # the dynamic arm's learned feedforward persists next to PRIM's memory
        "servo_sim": {**common, "feedforward_file": str(out / "servo_feedforward.npz"), **extra.get("servo_sim", {})},
        "artforms_prim": {**common, "output_dir": str(out), **prim_extra, **extra.get("artforms_prim", {})},
        "task_sim": {**common, "output_dir": str(out), "resume": bool(resume),
                     **({"segments": int(segments)} if segments else {}),
                     **({"wait_for_nodes": [NODE_NAMES["recorder"]]} if bag else {}),
                     **extra.get("task_sim", {})},
        "recorder": {"output": str(bag) if bag else "", "queue_depth": 1000, "ready_topics": list(RECORDER_WAIT_TOPICS),
                     **({"flush_period": float(recorder_flush_s)} if recorder_flush_s is not None else {}),
                     **extra.get("recorder", {})},
    }
    procs: dict[str, NodeProcess] = {}
    t0 = time.monotonic()

    def say(text: str) -> None:
        if progress:
            stream.write(text + "\n")
            stream.flush()

    say(f"artforms run: ROS_DOMAIN_ID={domain} (localhost only), config {cfg_path}, output {out}"
        + (f", bag {bag}" if bag else ", not recording"))
    if resumed:
        say(f"resuming {out}: {resumed}")

    def on_term(signum, frame):  # SIGTERM / SIGHUP of the launcher: stop the nodes like Ctrl-C
        raise KeyboardInterrupt

    in_main = _in_main_thread()
    old = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)}
    if in_main:
        signal.signal(signal.SIGTERM, on_term)
        signal.signal(signal.SIGHUP, on_term)
        # Ctrl-C must stop the run even when SIGINT was inherited as ignored (a background job)
        signal.signal(signal.SIGINT, signal.default_int_handler)
    monitor = None
    display = ProgressDisplay(stream, int(extra.get("task_sim", {}).get("progress_every", 10)), progress_bar)
    try:
        monitor = RunMonitor(domain)
        if bag is not None:
            procs["recorder"] = start_node("recorder", params["recorder"], out, env)
            _wait_for_status(monitor, procs["recorder"], ("recording", "matched"), 20.0)
        procs["servo_sim"] = start_node("servo_sim", params["servo_sim"], out, env)
        procs["artforms_prim"] = start_node("artforms_prim", params["artforms_prim"], out, env)
        if bag is not None:
            _wait_for_status(monitor, procs["recorder"], ("matched",), 60.0, also=procs.values())
        procs["task_sim"] = start_node("task_sim", params["task_sim"], out, env)
        if on_started is not None:
            on_started(procs)
        while True:
            rc = procs["task_sim"].poll()
            if progress:
                for p, reason in monitor.drain():
                    display.update(p, reason)
            if rc is not None:
                if progress:
                    time.sleep(0.2)    # the last statuses TASK published on its way out
                    for p, reason in monitor.drain():
                        display.update(p, reason)
                break
            for name in ("servo_sim", "artforms_prim", "recorder"):
                q = procs.get(name)
                if q is not None and not q.alive():
                    raise HierarchyError(f"{name} {q.ended()} while TASK was running:\n"
                                         f"{q.log_tail()}")
            if timeout_s is not None and time.monotonic() - t0 > timeout_s:
                raise HierarchyError(f"TASK did not finish within {timeout_s} s:\n{procs['task_sim'].log_tail()}")
            time.sleep(0.1)
        if rc != 0:
            raise HierarchyError(f"task_sim {exit_text(rc)}:\n{procs['task_sim'].log_tail()}")
    finally:
        display.close()
        codes = _stop_all(procs, grace_s)
        if monitor is not None:
            monitor.close()
        if lease is not None:
            lease.release()
        if in_main:
            for sig, handler in old.items():
                signal.signal(sig, handler)
    for name in ("artforms_prim", "servo_sim"):
        if codes.get(name, 0) not in (0, -signal.SIGINT):
            say(f"warning: {name} {exit_text(codes[name])}:\n{procs[name].log_tail(8)}")
    summary_path = out / "summary.json"
    if not summary_path.is_file():
        raise HierarchyError(f"PRIM wrote no {summary_path}:\n{procs['artforms_prim'].log_tail()}")
    summary = json.loads(summary_path.read_text())
    task = json.loads((out / "task.json").read_text()) if (out / "task.json").is_file() else {}
    for s in task.get("skipped", []):
        say(f"  target {s.get('target_index')} skipped: {s.get('reason')}")
    return RunResult(summary=summary, out_dir=out, bag=bag, memory_file=Path(summary.get("memory_file", out / "memory.npz")),
                     task=task, returncodes=codes, domain_id=domain, wall_time_s=time.monotonic() - t0,
                     resumed=resumed)


#: topics SERVO and PRIM publish: the recorder must be matched to them before TASK starts
def _in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _wait_for_status(monitor: RunMonitor, p: NodeProcess, states: tuple[str, ...], timeout: float, also=()) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for q in [p, *also]:
            if not q.alive():
                raise HierarchyError(f"{q.name} {q.ended()} at start-up:\n{q.log_tail()}")
        if monitor.snapshot()[2] in states:
            return
        time.sleep(0.05)
    raise HierarchyError(f"{p.name} did not report {' or '.join(states)} within {timeout} s:\n{p.log_tail()}")


def _stop_all(procs: dict[str, NodeProcess], grace_s: float) -> dict[str, int]:
    """Stop in order: TASK (if still running), PRIM, SERVO, recorder. Never raises."""
    codes: dict[str, int] = {}
    for name in ("task_sim", "artforms_prim", "servo_sim", "recorder"):
        p = procs.get(name)
        if p is None:
            continue
        try:
            codes[name] = p.stop(grace_s=grace_s if name in ("artforms_prim", "recorder") else 5.0)
        except Exception as e:  # keep stopping the others
            codes[name] = -1
            sys.stderr.write(f"stopping {name} failed: {e!r}\n")
    return codes


