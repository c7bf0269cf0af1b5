"""Node processes of a run: each in its own session and process group, with a parent-death
signal, its output in a log file that opens with the launcher's own line (so a node that dies
before writing anything still has a log that says what was started), stopped with SIGINT, then
SIGTERM, then SIGKILL; and the environment that keeps them on this machine (:func:`node_env`)."""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any, Callable, Mapping

from artforms_ros.ros.dds import fastdds_env
from artforms_ros.ros.ros_params import ros_args_for

__all__ = ["NodeProcess", "node_env", "exit_text"]


PR_SET_PDEATHSIG = 1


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
    root = str(Path(__file__).resolve().parents[2])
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
        #: the ROS node's name (what its statuses on /diagnostics carry)
        self.node_name = node_name or name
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
