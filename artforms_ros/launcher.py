"""Start the TASK/PRIM/SERVO hierarchy (and a recorder) as separate processes over DDS.

``run_hierarchy`` is what ``artforms run`` does; ``bench_hierarchy`` measures the planning
steps per second of the whole hierarchy over DDS (for ``artforms bench``).

Processes: ``servo_sim``, ``artforms_prim``, ``task_sim`` and ``artforms_record`` (unless
``record`` is False), each started as ``sys.executable -m <module> --ros-args -p ...`` (the
same code as the console scripts; no dependence on PATH), each in its own session/process
group (so a terminal's Ctrl-C reaches only the launcher, which then stops them in order), with

* ``ROS_DOMAIN_ID``: ``domain_id`` if given, else ``110 + pid % 100`` (110..209): a domain of
  this run's own, away from the default 0 and from the ids the tests use (< 110 and 140..229 for
  the recorder tests are unlikely to collide with a pid-derived id at the same time; pass
  ``--domain-id`` to be sure);
* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: DDS discovery stays on this machine;
* stdout/stderr of each node in ``<out>/logs/<node>.log``.

Start order: recorder (it must be subscribed before the first target), SERVO, PRIM, TASK.
When recording, TASK is started only once the recorder reports that it is matched to the
publishers of SERVO and PRIM (:func:`recorder_main`, a thin wrapper of recorder_node's main),
and TASK itself waits (``wait_for_nodes``) until the recorder is matched to its ``target``
and ``obstacle`` publishers, so the bag holds the run from its first step. Progress: TASK's ``progress:`` log lines are
relayed (tail of its log file). When TASK exits, PRIM (which then writes summary.json and saves
its memory), SERVO and the recorder (last, so it records to the end) are stopped, each with
SIGINT, then SIGTERM after ``grace_s``, then SIGKILL; the same happens in ``finally`` on
Ctrl-C/SIGTERM of the launcher or when a node dies, so no process is left behind. A node that
dies early raises :class:`HierarchyError` with the tail of its log.

Outputs: ``<out>/metrics.csv``, ``summary.json``, ``memory.npz`` (or the config's
``memory_file``), ``servo_feedforward.npz`` (the dynamic servo's learned CMAC feedforward),
``task.json``, ``logs/``; the bag in ``record`` (default ``bags/run_<timestamp>``).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, TextIO

from .dds import fastdds_env
from .errors import ArtformsError
from .paths import DEFAULT_CONFIG, config_file
from .ros_params import ros_args_for

__all__ = ["HierarchyError", "RunResult", "NodeProcess", "run_hierarchy", "bench_hierarchy", "default_domain_id",
           "MODULES"]

MODULES = {
    "servo_sim": "servo_sim.servo_node",
    "artforms_prim": "artforms_ros.prim_node",
    "task_sim": "task_sim.task_node",
    "recorder": "artforms_ros.launcher",     # recorder_main(): BagRecorder + "matched" line
}


NODE_NAMES = {"recorder": "bag_recorder"}


class HierarchyError(ArtformsError):
    """A node of the hierarchy failed (died, or TASK did not finish)."""


def default_domain_id() -> int:
    return 110 + os.getpid() % 100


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


class NodeProcess:
    """One node process in its own process group, output to a log file."""

    def __init__(self, name: str, module: str, params: Mapping[str, Any], log_path: Path, env: Mapping[str, str],
                 python: str | None = None, node_name: str | None = None):
        self.name = name
        self.log_path = Path(log_path)
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self.argv = [python or sys.executable, "-m", module, *ros_args_for({"__node": node_name or name, **params})]
        self._log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(self.argv, stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=dict(env), start_new_session=True)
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
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""


class LogTail:
    """Incrementally read new complete lines of a growing log file."""

    def __init__(self, path: Path):
        self.path = path
        self.pos = 0
        self.buf = b""

    def lines(self) -> list[str]:
        try:
            with open(self.path, "rb") as f:
                f.seek(self.pos)
                data = f.read()
        except OSError:
            return []
        self.pos += len(data)
        self.buf += data
        *complete, self.buf = self.buf.split(b"\n")
        return [c.decode(errors="replace") for c in complete]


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


def _timestamp() -> str:
    return time.strftime("%Y%m%d_%H%M%S")


def start_node(name: str, params: Mapping[str, Any], out: Path, env: Mapping[str, str]) -> NodeProcess:
    return NodeProcess(name, MODULES[name], params, out / "logs" / f"{name}.log", env,
                       node_name=NODE_NAMES.get(name, name))


def run_hierarchy(config: str | os.PathLike = DEFAULT_CONFIG, *, segments: int | None = None,
                  record: str | os.PathLike | bool | None = None, out_dir: str | os.PathLike | None = None,
                  domain_id: int | None = None, node_params: Mapping[str, Mapping[str, Any]] | None = None,
                  progress: bool = True, stream: TextIO | None = None, timeout_s: float | None = None,
                  grace_s: float = 10.0, on_started: Callable[[dict[str, NodeProcess]], None] | None = None,
                  recorder_flush_s: float = 0.5) -> RunResult:
    """Run the hierarchy until TASK finishes (see the module docstring).

    ``record``: a bag directory, None for ``bags/run_<timestamp>``, False for no recording.
    ``node_params``: extra ROS parameters per node name (``servo_sim``, ``artforms_prim``,
    ``task_sim``, ``recorder``). ``timeout_s``: give up (HierarchyError) if TASK has not
    finished by then. ``on_started(procs)`` is called once all processes are started (tests use
    it for fault injection)."""
    stream = stream or sys.stderr
    cfg_path = config_file(config).resolve()
    from .config import load_config

    load_config(cfg_path)  # refuse a bad configuration before starting anything
    stamp = _timestamp()
    out = Path(out_dir) if out_dir else Path("runs") / f"run_{stamp}"
    out.mkdir(parents=True, exist_ok=True)
    out = out.resolve()
    bag: Path | None
    if record is False:
        bag = None
    elif record is None or record is True:
        bag = (Path("bags") / f"run_{stamp}").resolve()
    else:
        bag = Path(record).resolve()
    if bag is not None and bag.exists() and any(bag.iterdir()):
        raise HierarchyError(f"bag directory {bag} exists and is not empty; choose another with --record")
    domain = default_domain_id() if domain_id is None else int(domain_id)
    env = node_env(domain)
    extra = {k: dict(v) for k, v in (node_params or {}).items()}
    common = {"config_file": str(cfg_path)}
    params = {
        # the dynamic arm's learned feedforward persists next to PRIM's memory
        "servo_sim": {**common, "feedforward_file": str(out / "servo_feedforward.npz"), **extra.get("servo_sim", {})},
        "artforms_prim": {**common, "output_dir": str(out), **extra.get("artforms_prim", {})},
        "task_sim": {**common, "output_dir": str(out), **({"segments": int(segments)} if segments else {}),
                     **({"wait_for_nodes": [NODE_NAMES["recorder"]]} if bag else {}),
                     **extra.get("task_sim", {})},
        "recorder": {"output": str(bag) if bag else "", "flush_period": float(recorder_flush_s), "queue_depth": 1000,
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
    old_term = signal.getsignal(signal.SIGTERM)

    def on_term(signum, frame):  # SIGTERM of the launcher: stop the nodes like Ctrl-C
        raise KeyboardInterrupt

    in_main = _in_main_thread()
    old_int = signal.getsignal(signal.SIGINT)
    if in_main:
        signal.signal(signal.SIGTERM, on_term)
        # Ctrl-C must stop the run even when SIGINT was inherited as ignored (a background job)
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        if bag is not None:
            procs["recorder"] = start_node("recorder", params["recorder"], out, env)
            _wait_for_line(procs["recorder"], "recording", 20.0)
        procs["servo_sim"] = start_node("servo_sim", params["servo_sim"], out, env)
        procs["artforms_prim"] = start_node("artforms_prim", params["artforms_prim"], out, env)
        if bag is not None:
            _wait_for_line(procs["recorder"], "recorder matched publishers", 60.0, also=procs.values())
        procs["task_sim"] = start_node("task_sim", params["task_sim"], out, env)
        if on_started is not None:
            on_started(procs)
        task_log = LogTail(procs["task_sim"].log_path)
        while True:
            rc = procs["task_sim"].poll()
            for line in task_log.lines():
                if "progress:" in line or "skipped" in line or "failed" in line or "task finished" in line:
                    say("  " + line.split("]: ", 1)[-1])
            if rc is not None:
                break
            for name in ("servo_sim", "artforms_prim", "recorder"):
                p = procs.get(name)
                if p is not None and not p.alive():
                    raise HierarchyError(f"{name} exited with code {p.poll()} while TASK was running:\n"
                                         f"{p.log_tail()}")
            if timeout_s is not None and time.monotonic() - t0 > timeout_s:
                raise HierarchyError(f"TASK did not finish within {timeout_s} s:\n{procs['task_sim'].log_tail()}")
            time.sleep(0.1)
        if rc != 0:
            raise HierarchyError(f"task_sim exited with code {rc}:\n{procs['task_sim'].log_tail()}")
    finally:
        codes = _stop_all(procs, grace_s)
        if in_main:
            signal.signal(signal.SIGTERM, old_term)
            signal.signal(signal.SIGINT, old_int)
    for name in ("artforms_prim", "servo_sim"):
        if codes.get(name, 0) not in (0, -signal.SIGINT):
            say(f"warning: {name} exited with code {codes[name]}:\n{procs[name].log_tail(8)}")
    summary_path = out / "summary.json"
    if not summary_path.is_file():
        raise HierarchyError(f"PRIM wrote no {summary_path}:\n{procs['artforms_prim'].log_tail()}")
    summary = json.loads(summary_path.read_text())
    task = json.loads((out / "task.json").read_text()) if (out / "task.json").is_file() else {}
    return RunResult(summary=summary, out_dir=out, bag=bag, memory_file=Path(summary.get("memory_file", out / "memory.npz")),
                     task=task, returncodes=codes, domain_id=domain, wall_time_s=time.monotonic() - t0)


#: topics SERVO and PRIM publish: the recorder must be matched to them before TASK starts
RECORDER_WAIT_TOPICS = ("joint_states", "hand_position", "contact", "joint_command", "markers")


def recorder_main(args: list[str] | None = None) -> int:
    """The recorder process of ``artforms run``: recorder_node.BagRecorder plus a log line
    ``recorder matched publishers`` once each of RECORDER_WAIT_TOPICS has a matched publisher
    (the launcher starts TASK only then, so the bag holds the run from its first step)."""
    from .recorder_node import main as recorder_node_main

    def announce_when_matched(node) -> None:
        want = {node.resolve_topic_name(t) for t in RECORDER_WAIT_TOPICS}
        subs = [s for s in node._subs if s.topic_name in want]
        state = {"said": False}

        def check() -> None:
            if not state["said"] and all(s.get_publisher_count() > 0 for s in subs):
                state["said"] = True
                node.get_logger().info(f"recorder matched publishers on {sorted(want)}")

        node.create_timer(0.05, check)

    return recorder_node_main(args if args is not None else sys.argv, setup=announce_when_matched)


def _in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _wait_for_line(p: NodeProcess, text: str, timeout: float, also=()) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for q in [p, *also]:
            if not q.alive():
                raise HierarchyError(f"{q.name} exited with code {q.poll()} at start-up:\n{q.log_tail()}")
        try:
            if text in p.log_path.read_text(errors="replace"):
                return
        except OSError:
            pass
        time.sleep(0.05)
    raise HierarchyError(f"{p.name} did not report '{text}' within {timeout} s:\n{p.log_tail()}")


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


def bench_hierarchy(config: str | os.PathLike = DEFAULT_CONFIG, segments: int = 80, *, record: bool = False,
                    domain_id: int | None = None, out_dir: str | os.PathLike | None = None,
                    plant: str = "dynamic") -> dict[str, Any]:
    """Planning steps per second of the full hierarchy over DDS (three processes, optionally
    with the recorder), from PRIM's own counters: steps / active stepping time (PRIM's
    summary.json). Also the run's wall time and the end-to-end rate including TASK's target
    turn-around."""
    import shutil
    import tempfile

    tmp = Path(tempfile.mkdtemp(prefix="artforms_bench_")) if out_dir is None else Path(out_dir)
    try:
        res = run_hierarchy(config, segments=segments, record=(tmp / "bag") if record else False,
                            out_dir=tmp / "out", domain_id=domain_id, progress=False,
                            node_params={"artforms_prim": {"marker_rate": 10.0}, "servo_sim": {"plant": plant}},
                            timeout_s=300)
        s = res.summary
        elapsed = float(res.task.get("elapsed_s", float("nan")))
        return {
            "dds_steps_per_second": float(s["steps_per_second"]),
            "dds_total_steps": int(s["total_steps"]),
            "dds_active_time_s": float(s["wall_time_s"]),
            "dds_segments": int(s["segments"]),
            "dds_completed_segments": int(s["completed_segments"]),
            "dds_task_elapsed_s": elapsed,
            "dds_end_to_end_steps_per_second": float(s["total_steps"]) / elapsed if elapsed > 0 else float("nan"),
            "dds_recording": bool(record),
            "dds_run_wall_time_s": res.wall_time_s,
        }
    finally:
        if out_dir is None:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(recorder_main())
