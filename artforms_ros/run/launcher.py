"""Start the TASK/PRIM/SERVO hierarchy (and a recorder) as separate processes over DDS.

``run_hierarchy`` is what ``artforms run`` does (``artforms bench`` times it:
:func:`artforms_ros.studies.bench.bench_hierarchy`).

Processes: ``servo_sim``, ``artforms_prim``, ``task_sim`` and ``artforms_record`` (unless
``record`` is False), each started as ``sys.executable -m <module> --ros-args -p ...`` (the
same code as the console scripts; no dependence on PATH), each in its own session/process
group (so a terminal's Ctrl-C reaches only the launcher, which then stops them in order) and
with a parent-death signal (``PR_SET_PDEATHSIG``: SIGTERM when the launcher goes, however it
goes -- SIGKILL or a crash included -- so no node outlives it), with

* ``ROS_DOMAIN_ID``: ``domain_id`` if given (refused when this package's nodes already run
  there: two runs on one domain wreck each other), else a domain of this run's own in
  110..232, leased for the run (:mod:`artforms_ros.ros.ros_domain`: no other ``artforms run`` or
  test on this machine gets it) and checked to have no nodes at all;
* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: DDS discovery stays on this machine;
* stdout/stderr of each node in ``<out>/logs/<node>.log``.

Start order: recorder (it must be subscribed before the first target), SERVO, PRIM, TASK. The
launcher learns the nodes' state from their typed statuses on ``/diagnostics`` (a monitor node
of its own, :class:`RunMonitor`), never from log text: TASK is started once the recorder's
``ready`` status says it is matched to the publishers of SERVO and PRIM
(the recorder's ``ready_topics``), and TASK itself waits (``wait_for_nodes``) until the recorder is
matched to its ``target`` and ``obstacle`` publishers, so the bag holds the run from its first
step. The Foxglove relay (``foxglove``) is started before all of them and waited for the same
way, so a viewer sees every target. Progress comes from TASK's ``progress`` status: a one-line bar with an ETA on a
terminal, a line every PROGRESS_EVERY_S seconds otherwise and a last one with the true count.
When TASK exits, PRIM (which then writes summary.json and saves its memory), SERVO and the recorder (last, so it records to the
end) are stopped, each with SIGINT, then SIGTERM after ``grace_s``, then SIGKILL; the same
happens in ``finally`` on Ctrl-C/SIGTERM/SIGHUP of the launcher or when a node dies. A node
that dies early raises :class:`HierarchyError` with the tail of its log, except one crash: a
node killed by SIGSEGV, SIGBUS, SIGABRT, SIGFPE or SIGILL (native code: rclpy, the middleware)
while the run starts, before TASK, is started again once (:class:`StartupRevival`; its log is kept
as ``logs/<node>.crash.log`` with the Python stack the crash wrote, a recorder's bag of the
seconds before the run moved to ``<bag>.crash``); a second crash, or any other death, stops the run.

Output directory: a new one by default. An existing one that holds a run (metrics.csv,
memory.npz, task.json) is refused unless ``resume`` (PRIM and TASK continue it; the launcher
says what it resumes) or ``force`` (the old run's files are removed first).

Outputs: ``<out>/metrics.csv``, ``summary.json``, ``memory.npz`` (or the config's
``memory_file``), ``servo_feedforward.npz`` (the dynamic servo's learned CMAC feedforward),
``task.json``, ``run.json`` (the run's settings and every bag recorded into the directory:
``core.run_dir.record_run``), ``logs/``; the bag in ``record`` (default ``bags/run_<timestamp>``).
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence, TextIO

from artforms_ros.core.errors import HierarchyError
from artforms_ros.ros.node_main import in_main_thread
from artforms_ros.core.paths import DEFAULT_CONFIG, config_file
from artforms_ros.run.processes import NodeProcess, exit_text, node_env
from artforms_ros.ros.diagnostics import MATCHED
from artforms_ros.ros.foxglove_params import NODE_NAME as FOXGLOVE_NODE_NAME
from artforms_ros.ros.recorder_params import NODE_NAME as RECORDER_NODE_NAME
from artforms_ros.run.run_monitor import ProgressDisplay, RunMonitor
from artforms_ros.core.run_dir import describe_run, missing_dirs, prepare_out_dir, record_run, remove_empty
from artforms_ros.run.run_policy import check_run_config, choose_domain

__all__ = ["RunResult", "run_hierarchy", "start_node", "StartupRevival", "CRASH_SIGNALS", "MODULES", "RECORDER_WAIT_TOPICS"]

MODULES = {
    "servo_sim": "servo_sim.servo_node",
    "artforms_prim": "artforms_ros.ros.prim_node",
    "task_sim": "task_sim.task_node",
    "recorder": "artforms_ros.ros.recorder_node",
    "joint_command_bridge": "servo_sim.bridge_node",
    "hand_fk": "artforms_ros.ros.hand_fk_node",
    "foxglove": "artforms_ros.ros.foxglove_node",
}
#: what ``driver`` may be: the simulated arm, or a driver that is already running (a real arm)
DRIVERS = ("sim", "external")
#: the recorder's ``ready_topics`` in front of an external driver (``contact`` is the simulator's)
EXTERNAL_WAIT_TOPICS = ("joint_states", "hand_position", "joint_command", "markers")
#: the recorder of a run reports ``matched`` once these have publishers (its ``ready_topics``):
#: SERVO's and PRIM's topics, so TASK starts only when the bag will hold the run from its first step
RECORDER_WAIT_TOPICS = ("joint_states", "hand_position", "contact", "joint_command", "markers")


NODE_NAMES = {"recorder": RECORDER_NODE_NAME, "foxglove": FOXGLOVE_NODE_NAME}
#: off a terminal, a progress line this often (s of the run)
PROGRESS_EVERY_S = 10.0
#: how long the nodes may take to come up: a first start after an install compiles PRIM's and
#: SERVO's kernels (~40 s on the 2-core development machine, longer on a slower one); a node that
#: dies ends the wait at once, so the bound only has to catch a node that hangs
START_TIMEOUT_S = 600.0
#: when the nodes take longer than this to come up, the run says why it waits
START_NOTE_AFTER_S = 10.0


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
                  recorder_flush_s: float | None = None, resume: bool = False, force: bool = False,
                  autosave_period: float | None = None, progress_bar: bool | None = None,
                  namespace: str | None = None, joint_names: Sequence[str] | None = None,
                  driver: str = "sim", params_file: str | os.PathLike | None = None, hand_fk: bool = False,
                  bridge: bool = False, joint_states_topic: str | None = None, hand_type: str | None = None,
                  check_timeout: float = 10.0, foxglove: int | None = None) -> RunResult:
    """Run the hierarchy until TASK finishes (see the module docstring).

    ``record``: a bag directory, None for ``bags/run_<timestamp>``, False for no recording.
    ``node_params``: extra ROS parameters per node name (``servo_sim``, ``artforms_prim``,
    ``task_sim``, ``recorder``). ``timeout_s``: give up (HierarchyError) if TASK has not
    finished by then. ``on_started(procs)`` is called once all processes are started (tests use
    it for fault injection). ``resume`` / ``force``: see the module docstring.
    ``autosave_period``: PRIM saves its memory this often (s; it also saves by segments).
    ``progress_bar``: None = a bar when ``stream`` is a terminal. ``namespace``: every node of the
    run in it (``/arm``: the arm's topics are ``/arm/joint_states`` ...; ``/diagnostics`` stays
    global). ``joint_names``: the arm's joint names, base to hand (SERVO publishes them, PRIM
    expects them; default joint_1 .. joint_n).

    ``driver="external"``: no servo_sim; the arm is a driver already running in ``namespace`` (a
    real robot). The joint_command bridge (``bridge``, a ros2_control robot) and ``hand_fk`` (a
    robot without a hand sensor) are started as asked, then ``artforms check-driver`` runs
    against the driver with the run's settings, and the run stops with its report unless every
    rule passes. ``params_file``: a ROS parameter file given to every node started (the
    bridge's ``controller_joints`` and ``output``, say; the launcher's own ``-p`` values win);
    ``joint_states_topic`` where the driver publishes (``/joint_states`` for a ros2_control
    joint_state_broadcaster: PRIM, hand_fk, the recorder and the check are pointed there);
    ``hand_type`` the hand's message type (point, point_stamped, pose_stamped).

    ``foxglove``: a TCP port; the run's topics are relayed live to a Foxglove WebSocket server
    there (``ros/foxglove_node.py``), started first; a relay that cannot start (the port taken,
    foxglove-sdk missing) stops the run at start-up with its log."""
    if driver not in DRIVERS:
        raise HierarchyError(f"driver must be one of {DRIVERS}, got {driver!r}")
    if foxglove is not None and not 1 <= int(foxglove) <= 65535:
        raise HierarchyError(f"the Foxglove port must be 1..65535, got {foxglove}")
    stream = stream or sys.stderr
    if driver == "external" and domain_id is None:   # the driver's domain, not one of the run's own
        domain_id = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    if params_file is not None:   # what the file gives, the check and the launcher's own wiring use too
        joint_names, joint_states_topic, hand_type = _from_params_file(params_file, namespace, joint_names,
                                                                       joint_states_topic, hand_type)
    cfg_path, out, bag, resumed, domain, lease = _prepare_run(
        config, out_dir, record, resume, force, domain_id,
        {"namespace": namespace or "", "joint_names": list(joint_names or []) or None,
         "joint_states_topic": joint_states_topic, "hand_type": hand_type, "driver": driver})
    env = node_env(domain)
    extra = {k: dict(v) for k, v in (node_params or {}).items()}
    params = _node_params(cfg_path, out, bag, extra, segments=segments, resume=resume,
                          autosave_period=autosave_period, recorder_flush_s=recorder_flush_s,
                          namespace=namespace, joint_names=joint_names, params_file=params_file,
                          joint_states_topic=joint_states_topic, hand_type=hand_type, external=driver == "external",
                          foxglove=foxglove)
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

    monitor = None
    display = ProgressDisplay(stream, PROGRESS_EVERY_S, progress_bar)
    interrupted = False
    with _stop_signals():
        try:
            monitor = RunMonitor(domain)
            revival = StartupRevival(procs, params, out, env, monitor, bag, say)
            start_arm = None
            if driver == "external":
                check = _check_args(cfg_path, namespace, joint_names, joint_states_topic, hand_type, check_timeout)
                start_arm = functools.partial(_external_arm, procs, params, out, env, bridge=bridge, hand_fk=hand_fk,
                                              check=check, say=say, revival=revival)
            if foxglove is not None:
                _start_foxglove(procs, params, out, env, int(foxglove), say)
            _start_nodes(procs, monitor, params, out, env, recording=bag is not None, start_arm=start_arm, say=say,
                         revival=revival)
            if on_started is not None:
                on_started(procs)
            _follow_task(procs, monitor, display if progress else None, timeout_s, t0)
        except KeyboardInterrupt:
            interrupted = True
            raise
        finally:
            codes = _stop_run(procs, monitor, display if progress else None, lease, grace_s, out, say, interrupted)
    summary, task = _outcome(out, procs, codes, say)
    return RunResult(summary=summary, out_dir=out, bag=bag, memory_file=Path(summary.get("memory_file", out / "memory.npz")),
                     task=task, returncodes=codes, domain_id=domain, wall_time_s=time.monotonic() - t0,
                     resumed=resumed)


def _prepare_run(config: str | os.PathLike, out_dir: str | os.PathLike | None,
                 record: str | os.PathLike | bool | None, resume: bool, force: bool,
                 domain_id: int | None, settings: Mapping[str, Any]) -> tuple[Path, Path, Path | None, str, int, Any]:
    """Before anything starts: the configuration checked (a bad one or its task refused), the
    output directory made or continued (``prepare_out_dir``), the bag directory, the domain
    chosen and leased, the run written down in ``run.json`` (``settings`` and the configuration
    path: ``record_run``). Returns (config path, output directory, bag or None, what is resumed,
    domain, lease or None); a refused run leaves the file system as it found it and its domain free."""
    from artforms_ros.core.config import load_config

    cfg_path = config_file(config).resolve()
    check_run_config(load_config(cfg_path))
    stamp = _timestamp()
    out = Path(out_dir) if out_dir else Path("runs") / f"run_{stamp}"
    made = missing_dirs(out)
    out.mkdir(parents=True, exist_ok=True)
    out = out.resolve()
    try:
        resumed = prepare_out_dir(out, resume=resume, force=force)
        bag = _bag_dir(record, stamp)
        domain, lease = choose_domain(domain_id)
    except BaseException:
        remove_empty(made)
        raise
    try:
        record_run(out, {"config": str(cfg_path), **settings}, bag)
    except BaseException:
        if lease is not None:
            lease.release()
        raise
    return cfg_path, out, bag, resumed, domain, lease


@contextlib.contextmanager
def _stop_signals() -> Iterator[None]:
    """While a run goes: SIGTERM and SIGHUP of the launcher stop it as Ctrl-C does (a
    KeyboardInterrupt, so the nodes are stopped in order), and Ctrl-C stops it even when SIGINT
    was inherited as ignored (a background job); the handlers before are restored after. Outside
    the main thread (where Python takes no handlers) nothing changes."""
    if not in_main_thread():
        yield
        return

    def on_term(signum, frame):
        raise KeyboardInterrupt

    old = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)}
    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGHUP, on_term)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def _stop_run(procs: dict[str, NodeProcess], monitor: RunMonitor | None, display: ProgressDisplay | None,
              lease: Any, grace_s: float, out: Path, say: Callable[[str], None], interrupted: bool) -> dict[str, int]:
    """The end of every run, however it ends: the nodes stopped in order (a stop signal meanwhile
    only noted: :func:`_deferred_interrupts`), TASK's last statuses shown and the display's last
    line, the monitor closed, the domain lease released; an interrupted run (``interrupted``, or
    a stop signal while stopping: then KeyboardInterrupt is raised here) says what its directory
    holds. Returns the nodes' exit codes."""
    with _deferred_interrupts(say) as late:
        codes = _stop_all(procs, grace_s)
        if monitor is not None:
            if display is not None:   # TASK's last statuses, sent on its way out
                for p, reason in monitor.drain():
                    display.update(p, reason)
            monitor.close()
        if display is not None:
            display.close()
        if lease is not None:
            lease.release()
    if interrupted or late:
        say(f"interrupted: {describe_run(out)} (continue with --resume)")
        if not interrupted:
            raise KeyboardInterrupt
    return codes


def _from_params_file(path: str | os.PathLike, namespace: str | None, joint_names: Sequence[str] | None,
                      joint_states_topic: str | None, hand_type: str | None
                      ) -> tuple[Sequence[str] | None, str | None, str | None]:
    """The run's joint names, joint-states topic and hand type where the arguments leave them
    open, from the ROS parameter file every node gets: ``joint_names`` and ``hand_type`` as PRIM
    reads them (its section over ``/**``), ``joint_states_topic`` as hand_fk reads it. So the
    file is written once: check-driver, the recorder's and relay's readiness and PRIM's
    ``joint_states`` remapping follow it. HierarchyError naming the file on a value of the wrong type."""
    from artforms_ros.core.errors import ConfigError
    from artforms_ros.core.contract import PRIM_NODE_NAME
    from artforms_ros.ros.hand_fk_params import NODE_NAME as HAND_FK_NODE_NAME
    from artforms_ros.ros.ros_params import params_file_value

    ns = namespace or ""
    try:
        names = params_file_value(path, "joint_names", PRIM_NODE_NAME, ns) if joint_names is None else joint_names
        topic = (params_file_value(path, "joint_states_topic", HAND_FK_NODE_NAME, ns)
                 if joint_states_topic is None else joint_states_topic)
        hand = params_file_value(path, "hand_type", PRIM_NODE_NAME, ns) if hand_type is None else hand_type
    except ConfigError as e:
        raise HierarchyError(str(e)) from None
    if names is not None and (not isinstance(names, list) or not all(isinstance(x, str) and x for x in names)):
        raise HierarchyError(f"parameter file {path}: joint_names must be a list of names, got {names!r}")
    for what, v in (("joint_states_topic", topic), ("hand_type", hand)):
        if v is not None and (not isinstance(v, str) or not v):
            raise HierarchyError(f"parameter file {path}: {what} must be a name, got {v!r}")
    return names, topic, hand


@contextlib.contextmanager
def _deferred_interrupts(say: Callable[[str], None]) -> Iterator[list[int]]:
    """While the nodes are stopped: Ctrl-C, SIGTERM and SIGHUP do not cut the stopping short (that
    would leave nodes running, the domain leased and rclpy aborting at exit); each is noted (the
    list yielded) and said once, and the caller ends the run as interrupted when everything is
    stopped. Outside the main thread nothing changes."""
    got: list[int] = []
    if not in_main_thread():
        yield got
        return

    def note(signum, frame):
        if not got:
            say("  stopping the nodes already; the run ends as interrupted once they are stopped")
        got.append(signum)

    old = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)}
    for sig in old:
        signal.signal(sig, note)
    try:
        yield got
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def _bag_dir(record: str | os.PathLike | bool | None, stamp: str) -> Path | None:
    """Where the run's bag goes (None: not recorded); a directory that holds files is refused."""
    if record is False:
        return None
    bag = (Path("bags") / f"run_{stamp}").resolve() if record is None or record is True else Path(record).resolve()
    if bag.exists() and any(bag.iterdir()):
        raise HierarchyError(f"bag directory {bag} exists and is not empty; choose another with --record")
    return bag


def _node_params(cfg_path: Path, out: Path, bag: Path | None, extra: Mapping[str, Mapping[str, Any]], *,
                 segments: int | None, resume: bool, autosave_period: float | None,
                 recorder_flush_s: float | None, namespace: str | None = None,
                 joint_names: Sequence[str] | None = None, params_file: str | os.PathLike | None = None,
                 joint_states_topic: str | None = None, hand_type: str | None = None,
                 external: bool = False, foxglove: int | None = None) -> dict[str, dict[str, Any]]:
    """The ROS parameters of each node of a run (``extra``: the caller's, per node, win)."""
    ns = {"__ns": "/" + namespace.strip("/")} if namespace and namespace.strip("/") else {}
    if params_file:
        ns["__params_file"] = str(Path(params_file).resolve())
    common = {**ns, "config_file": str(cfg_path)}
    names = {"joint_names": [str(n) for n in joint_names]} if joint_names else {}
    js = {"__remap:joint_states": joint_states_topic} if joint_states_topic else {}
    hand = {"hand_type": hand_type} if hand_type else {}
    prim_extra = {"resume": bool(resume), **({"autosave_period": float(autosave_period)}
                                             if autosave_period is not None else {})}
    # the recorder and the Foxglove relay hear the run from its first step: the launcher waits
    # until they are matched to SERVO's and PRIM's publishers, TASK until they are to its own
    ready_topics = [joint_states_topic if t == "joint_states" and joint_states_topic else t
                    for t in (EXTERNAL_WAIT_TOPICS if external else RECORDER_WAIT_TOPICS)]
    listeners = [NODE_NAMES[k] for k, on in (("recorder", bag), ("foxglove", foxglove is not None)) if on]
    return {
        # the dynamic arm's learned feedforward persists next to PRIM's memory
        "servo_sim": {**common, **names, "feedforward_file": str(out / "servo_feedforward.npz"),
                      **extra.get("servo_sim", {})},
        "artforms_prim": {**common, **names, **js, **hand, "output_dir": str(out), **prim_extra,
                          **extra.get("artforms_prim", {})},
        # TASK waits for SERVO and PRIM as long as the launcher does (it watches them: a dead one ends the run)
        "task_sim": {**common, **hand, "output_dir": str(out), "resume": bool(resume), "startup_timeout": START_TIMEOUT_S,
                     **({"segments": int(segments)} if segments else {}),
                     **({"wait_for_nodes": listeners} if listeners else {}),
                     **extra.get("task_sim", {})},
        "recorder": {**ns, **js, **hand, "output": str(bag) if bag else "", "queue_depth": 1000,
                     "ready_topics": ready_topics,
                     **({"flush_period": float(recorder_flush_s)} if recorder_flush_s is not None else {}),
                     **extra.get("recorder", {})},
        "joint_command_bridge": {**common, **names, **extra.get("joint_command_bridge", {})},
        "hand_fk": {**common, **names, **hand, **({"joint_states_topic": joint_states_topic} if joint_states_topic else {}),
                    **extra.get("hand_fk", {})},
        "foxglove": {**ns, **js, **hand, "ready_topics": ready_topics,
                     **({"port": int(foxglove)} if foxglove is not None else {}),
                     **extra.get("foxglove", {})},
    }


def _start_foxglove(procs: dict[str, NodeProcess], params: Mapping[str, Mapping[str, Any]], out: Path,
                    env: Mapping[str, str], port: int, say: Callable[[str], None], timeout: float = 30.0) -> None:
    """The Foxglove relay, ready once its port accepts a connection; HierarchyError with its log
    when it ends first (the port taken, foxglove-sdk missing) or does not listen in time."""
    import socket

    try:
        with socket.create_connection(("127.0.0.1", port), timeout=0.2):
            raise HierarchyError(f"port {port} is taken already (another Foxglove relay or server?): choose another "
                                 "with --foxglove PORT")
    except OSError:
        pass   # nothing listens there: the relay can have it
    p = procs["foxglove"] = start_node("foxglove", params["foxglove"], out, env)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not p.alive():
            raise HierarchyError(f"the Foxglove relay {p.ended()} at start-up (port {port}; another one there? "
                                 f"--foxglove PORT takes another):\n{p.log_tail()}")
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                say(f"Foxglove: open ws://localhost:{port} (Open connection -> Foxglove WebSocket)")
                return
        except OSError:
            time.sleep(0.1)
    raise HierarchyError(f"the Foxglove relay did not listen on port {port} within {timeout:.0f} s:\n{p.log_tail()}")


def _start_nodes(procs: dict[str, NodeProcess], monitor: RunMonitor, params: Mapping[str, Mapping[str, Any]],
                 out: Path, env: Mapping[str, str], *, recording: bool,
                 start_arm: Callable[[], None] | None = None, say: Callable[[str], None] = lambda _: None,
                 revival: StartupRevival | None = None) -> None:
    """Start order: the recorder (and its ``recording``), the arm's side (SERVO, or what
    ``start_arm`` starts and checks in front of an external driver), PRIM, the recorder and the
    Foxglove relay (when ``procs`` has one) ``matched`` to their publishers (up to
    START_TIMEOUT_S; after START_NOTE_AFTER_S ``say`` tells why), TASK. ``procs`` is filled as
    they start (the caller stops them); ``revival`` starts a node that crashed on the way again once."""
    if recording:
        procs["recorder"] = start_node("recorder", params["recorder"], out, env)
        _wait_for_status(monitor, procs["recorder"], ("recording", "matched"), 20.0, revival=revival)
    if start_arm is None:
        procs["servo_sim"] = start_node("servo_sim", params["servo_sim"], out, env)
    else:
        start_arm()
    procs["artforms_prim"] = start_node("artforms_prim", params["artforms_prim"], out, env)
    noted = [False]

    def note() -> None:     # said once, however many listeners are waited for
        if not noted[0]:
            noted[0] = True
            say(WAITING_NOTE)

    for name in (("recorder",) if recording else ()) + (("foxglove",) if "foxglove" in procs else ()):
        _wait_for_status(monitor, procs[name], (MATCHED,), START_TIMEOUT_S, also=procs.values(),
                         note=(START_NOTE_AFTER_S, note), revival=revival)
    procs["task_sim"] = start_node("task_sim", params["task_sim"], out, env)


def _check_args(cfg_path: Path, namespace: str | None, joint_names: Sequence[str] | None,
                joint_states_topic: str | None, hand_type: str | None, timeout: float) -> list[str]:
    """``artforms check-driver`` with the run's settings (a process of its own on the run's domain)."""
    args = [sys.executable, "-m", "artforms_ros.cli.main", "check-driver", "--config", str(cfg_path), "--json",
            "--timeout", str(float(timeout))]
    if namespace:
        args += ["--namespace", "/" + namespace.strip("/")]
    if joint_names:
        args += ["--joint-names", ",".join(joint_names)]
    if joint_states_topic:
        args += ["--joint-states-topic", joint_states_topic]
    if hand_type:
        args += ["--hand-type", hand_type]
    return args


def _external_arm(procs: dict[str, NodeProcess], params: Mapping[str, Mapping[str, Any]], out: Path,
                  env: Mapping[str, str], *, bridge: bool, hand_fk: bool, check: list[str],
                  say: Callable[[str], None], revival: StartupRevival | None = None) -> None:
    """The arm's side in front of a running driver: the bridge and hand_fk as asked, then
    check-driver; HierarchyError with the failing rules unless every rule passes (PRIM and TASK
    are then never started). A node that crashed during the check and is revived (``revival``)
    is in place afterwards; when it was the bridge or hand_fk, the check is run again."""
    import subprocess

    for name, wanted in (("joint_command_bridge", bridge), ("hand_fk", hand_fk)):
        if wanted:
            procs[name] = start_node(name, params[name], out, env)
    while True:
        say("checking the driver (artforms check-driver) ...")
        with open(out / "logs" / "check_driver.log", "wb") as log:
            done = subprocess.run(check, stdout=subprocess.PIPE, stderr=log, env=dict(env), timeout=600)
        again = False
        for name, p in list(procs.items()):
            if not p.alive():
                if (revival.revive(p) if revival is not None else None) is None:
                    raise HierarchyError(f"{name} {p.ended()} while the driver was checked:\n{p.log_tail()}")
                again = again or name in ("joint_command_bridge", "hand_fk")
        if not again:    # (each node is revived once: this ends)
            break
    try:
        report = json.loads(done.stdout.decode())
    except ValueError:
        raise HierarchyError(f"check-driver gave no report (exit {done.returncode}); see "
                             f"{out / 'logs' / 'check_driver.log'}") from None
    (out / "check_driver.json").write_text(json.dumps(report, indent=2) + "\n")
    results = report.get("results", [])
    failed = [r for r in results if not r.get("passed")]
    if done.returncode != 0 or failed:
        lines = [f"  {r.get('rule')}: {r.get('reason')}" for r in failed]
        raise HierarchyError("the driver failed artforms check-driver, so nothing was started against it:\n"
                             + "\n".join(lines) + f"\n(the whole report: {out / 'check_driver.json'})")
    say(f"check-driver: {len(results)} of {len(results)} rules passed")


def _follow_task(procs: Mapping[str, NodeProcess], monitor: RunMonitor, display: ProgressDisplay | None,
                 timeout_s: float | None, t0: float) -> None:
    """Relay TASK's progress (every status, in order) until TASK exits 0; HierarchyError when
    another node dies first, TASK fails or ``timeout_s`` passes."""
    def relay() -> None:
        if display is not None:
            for p, reason in monitor.drain():
                display.update(p, reason)

    while True:
        rc = procs["task_sim"].poll()
        relay()
        if rc is not None:
            if display is not None:
                time.sleep(0.2)    # the last statuses TASK published on its way out
                relay()
            break
        for name in ("servo_sim", "artforms_prim", "recorder"):
            q = procs.get(name)
            if q is not None and not q.alive():
                raise HierarchyError(f"{name} {q.ended()} while TASK was running:\n{q.log_tail()}")
        if timeout_s is not None and time.monotonic() - t0 > timeout_s:
            raise HierarchyError(f"TASK did not finish within {timeout_s} s:\n{procs['task_sim'].log_tail()}")
        time.sleep(0.1)
    if rc != 0:
        raise HierarchyError(f"task_sim {exit_text(rc)}:\n{procs['task_sim'].log_tail()}")


def _outcome(out: Path, procs: Mapping[str, NodeProcess], codes: Mapping[str, int],
             say: Callable[[str], None]) -> tuple[dict[str, Any], dict[str, Any]]:
    """PRIM's summary.json and TASK's task.json of a finished run; a warning for a node that did
    not stop cleanly; HierarchyError without a summary."""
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
    return summary, task


#: what a run says while its nodes take long to come up
WAITING_NOTE = ("  waiting for PRIM and SERVO to come up (a first start after an install compiles their kernels: "
                "a minute or more; the next start is quick)")


#: the signals of a crash in native code (rclpy, the middleware), not of a stop or a kill
CRASH_SIGNALS = frozenset({signal.SIGSEGV, signal.SIGBUS, signal.SIGABRT, signal.SIGFPE, signal.SIGILL})


class StartupRevival:
    """While a run starts (before TASK): a node process killed by a crash signal
    (:data:`CRASH_SIGNALS`) is started again, once per node, with the same parameters, as ROS 2
    launch's ``respawn`` would; nothing of the run has happened yet, so nothing is lost. Its log is
    kept as ``logs/<node>.crash.log`` (the Python stack ``faulthandler`` wrote when it crashed), a
    recorder's bag (the seconds before the run) moved to ``<bag>.crash``, the monitor told to
    forget the dead recorder's status, and ``say`` says so. Any other death, or a second crash,
    is not revived: the caller stops the run with the log."""

    def __init__(self, procs: dict[str, NodeProcess], params: Mapping[str, Mapping[str, Any]], out: Path,
                 env: Mapping[str, str], monitor: RunMonitor | None, bag: Path | None,
                 say: Callable[[str], None] = lambda _: None, start: Callable[..., NodeProcess] | None = None):
        self.procs, self.params, self.out, self.env = procs, params, out, env
        self.monitor, self.bag, self.say = monitor, bag, say
        self.start = start or start_node
        #: the nodes started again (name -> how the first one ended)
        self.revived: dict[str, str] = {}

    def revive(self, q: NodeProcess) -> NodeProcess | None:
        """``q`` (dead) started again and put in ``procs``, or None when it is not to be revived."""
        code = q.poll()
        if code is None or -code not in CRASH_SIGNALS or q.name in self.revived:
            return None
        ended = q.ended()
        self.revived[q.name] = ended
        q.stop()                                   # closes its log file
        crash_log = q.log_path.with_name(q.log_path.stem + ".crash.log")
        os.replace(q.log_path, crash_log)
        where = f"its log: {crash_log}"
        if self.monitor is not None:
            self.monitor.forget(q.node_name)
        if q.name == "recorder":
            if self.bag is not None and self.bag.exists():
                aside = _unused(self.bag.with_name(self.bag.name + ".crash"))
                os.replace(self.bag, aside)
                where += f"; the bag of the seconds before the run: {aside}"
        self.say(f"warning: {q.name} {ended} while the run started; starting it again ({where})")
        new = self.procs[q.name] = self.start(q.name, self.params[q.name], self.out, self.env)
        return new


def _unused(path: Path) -> Path:
    """``path``, or ``path.1``, ``path.2``, ... : the first that does not exist."""
    k = 0
    cand = path
    while cand.exists():
        k += 1
        cand = path.with_name(f"{path.name}.{k}")
    return cand


def _wait_for_status(monitor: RunMonitor, p: NodeProcess, states: tuple[str, ...], timeout: float, also=(),
                     note: tuple[float, Callable[[], None]] | None = None,
                     revival: StartupRevival | None = None) -> None:
    """Until ``p`` reports one of ``states`` on diagnostics: HierarchyError when it or one of
    ``also`` dies first (and ``revival`` does not start it again) or ``timeout`` s pass;
    ``note = (after_s, fn)`` calls fn once when it takes longer than after_s."""
    t0 = time.monotonic()
    deadline = t0 + timeout
    noted = note is None
    while time.monotonic() < deadline:
        if not noted and time.monotonic() - t0 >= note[0]:
            noted = True
            note[1]()
        dead = next((q for q in [p, *also] if not q.alive()), None)
        if dead is not None:
            new = revival.revive(dead) if revival is not None else None
            if new is None:
                raise HierarchyError(f"{dead.name} {dead.ended()} at start-up:\n{dead.log_tail()}")
            if dead is p:
                p = new
            continue        # ``also`` (the caller's procs) holds the new one now
        if monitor.ready_state(p.node_name) in states:
            return
        time.sleep(0.05)
    raise HierarchyError(f"{p.name} did not report {' or '.join(states)} within {timeout} s:\n{p.log_tail()}")


def _stop_all(procs: dict[str, NodeProcess], grace_s: float) -> dict[str, int]:
    """Stop in order: TASK (if still running), PRIM, SERVO, recorder. Never raises."""
    codes: dict[str, int] = {}
    for name in ("task_sim", "artforms_prim", "servo_sim", "joint_command_bridge", "hand_fk", "recorder", "foxglove"):
        p = procs.get(name)
        if p is None:
            continue
        try:
            codes[name] = p.stop(grace_s=grace_s if name in ("artforms_prim", "recorder") else 5.0)
        except Exception as e:  # keep stopping the others
            codes[name] = -1
            sys.stderr.write(f"stopping {name} failed: {e!r}\n")
    return codes


