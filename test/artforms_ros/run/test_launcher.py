"""Launcher pieces that need no DDS: argument formatting, the launch file, the CLI wiring, and
failure handling (a node that dies at start-up is reported, nothing is left running)."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from artforms_ros.ros.ros_params import ros_args_for

ROOT = Path(__file__).resolve().parents[3]


def test_ros_args_formatting():
    assert ros_args_for({"__node": "x", "a": 1.5, "b": "p q", "c": [1.0, 2.0], "d": True}) == [
        "--ros-args", "-r", "__node:=x", "-p", "a:=1.5", "-p", 'b:="p q"', "-p", "c:=[1.0, 2.0]", "-p", "d:=true"]


def test_launch_file_is_valid_python():
    src = (ROOT / "launch" / "hierarchy_launch.py").read_text()
    compile(src, "hierarchy_launch.py", "exec")
    assert "generate_launch_description" in src and "OnProcessExit" in src
    for exe in ("servo_sim", "artforms_prim", "task_sim", "artforms_record"):
        assert f'executable="{exe}"' in src


def test_node_dying_at_startup_is_reported_and_cleaned_up(tmp_path, ros_domain):
    from artforms_ros.core.errors import HierarchyError
    from artforms_ros.run.launcher import run_hierarchy

    bad = tmp_path / "bad.yaml"
    bad.write_text("artforms:\n  acura: 1.0\n  targets: [[0.0, 25.0]]\n")
    with pytest.raises(HierarchyError, match="exited with code 2"):
        run_hierarchy(bad, segments=2, record=False, out_dir=tmp_path / "out", domain_id=ros_domain,
                      progress=False, timeout_s=60, node_params={"servo_sim": {"bogus": 1}})
    import subprocess

    left = subprocess.run(["pgrep", "-f", str(tmp_path)], capture_output=True, text=True).stdout.split()
    assert left == [], f"processes left behind: {left}"


def test_a_domain_running_this_packages_nodes_is_refused(ros_context, ros_domain):
    from rclpy.node import Node

    from artforms_ros.core.errors import HierarchyError
    from artforms_ros.run.run_policy import choose_domain

    node = Node("artforms_prim", context=ros_context)      # as if another run's PRIM were there
    try:
        with pytest.raises(HierarchyError, match=f"ROS_DOMAIN_ID {ros_domain} already runs"):
            choose_domain(ros_domain)
    finally:
        node.destroy_node()
    d, lease = choose_domain(None)                         # the default: a leased domain of its own
    try:
        assert 110 <= d <= 232 and lease is not None and lease.held and d != ros_domain
    finally:
        lease.release()


@pytest.mark.parametrize("sig", ["SIGHUP", "SIGKILL"])
def test_no_node_outlives_the_launcher(tmp_path, ros_domain, sig):
    """`artforms run` hung up or SIGKILLed: every node goes too (parent-death signal); after a
    SIGHUP they are stopped in order (PRIM writes its summary)."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    launcher = subprocess.Popen([sys.executable, "-m", "artforms_ros.cli.main", "run", "--segments", "5000", "--no-record",
                                 "--out", str(out), "--domain-id", str(ros_domain)], cwd=tmp_path,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)

    def nodes() -> list[str]:   # the node processes (their arguments name the output directory)
        pids = subprocess.run(["pgrep", "-f", f"output_dir:=.*{out}|feedforward_file:=.*{out}"], capture_output=True,
                              text=True).stdout.split()
        return [p for p in pids if int(p) != launcher.pid]

    try:
        deadline = time.monotonic() + 90
        while not ((out / "metrics.csv").is_file() and len((out / "metrics.csv").read_text().splitlines()) > 3):
            assert launcher.poll() is None and time.monotonic() < deadline, launcher.stderr.read()
            time.sleep(0.1)
        assert len(nodes()) == 3
        launcher.send_signal(getattr(signal, sig))
        deadline = time.monotonic() + 30
        while nodes() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert nodes() == [], f"left running after {sig} of the launcher"
        if sig == "SIGHUP":
            assert launcher.wait(timeout=10) != 0 and (out / "summary.json").is_file()
    finally:
        if launcher.poll() is None:
            os.killpg(launcher.pid, 9)
        for pid in nodes():
            os.kill(int(pid), 9)


def test_a_run_refused_for_its_targets_starts_nothing_and_writes_nothing(tmp_path):
    """Every target out of reach: `artforms run` refuses before any node starts, with the reason,
    and creates neither the output directory nor the bag; the same directory then takes a run."""
    from artforms_ros.core.errors import TargetError
    from artforms_ros.run.launcher import run_hierarchy

    cfg = tmp_path / "far.yaml"
    cfg.write_text("artforms:\n  num_joints: 3\n  linkages: [10.0, 12.0, 15.0]\n  home_posture_deg: [90, 120, 120]\n"
                   "  targets: [[500.0, 0.0], [0.0, 900.0]]\n")
    out, bag = tmp_path / "runs" / "r1", tmp_path / "bags" / "b1"
    with pytest.raises(TargetError, match="none of the 2 targets is usable"):
        run_hierarchy(cfg, segments=2, record=bag, out_dir=out, progress=False, timeout_s=30)
    assert not out.exists() and not (tmp_path / "runs").exists() and not bag.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["far.yaml"]


def _sockets(pid: int) -> list[tuple[str, str, int]]:
    """(protocol, local address, port) of the UDP and TCP sockets process ``pid`` holds (/proc)."""
    import re

    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            m = re.match(r"socket:\[(\d+)\]", os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            continue
        if m:
            inodes.add(m.group(1))
    out = []
    for table in ("udp", "udp6", "tcp", "tcp6"):
        for line in Path(f"/proc/net/{table}").read_text().splitlines()[1:]:
            f = line.split()
            if f[9] in inodes:
                addr, port = f[1].split(":")
                ip = (".".join(str(int(addr[i:i + 2], 16)) for i in (6, 4, 2, 0)) if len(addr) == 8 else addr)
                out.append((table, ip, int(port, 16)))
    return out


def test_the_launcher_and_every_node_bind_loopback_only(tmp_path, ros_domain):
    """While `artforms run` is up, every socket of the launcher process (its monitor and domain
    probe) and of each node is bound to loopback or joined to the loopback multicast group: none
    on 0.0.0.0 or the host's external address."""
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    env = {k: v for k, v in os.environ.items() if k not in ("FASTDDS_DEFAULT_PROFILES_FILE",
                                                            "FASTRTPS_DEFAULT_PROFILES_FILE")}
    launcher = subprocess.Popen([sys.executable, "-m", "artforms_ros.cli.main", "run", "--segments", "5000", "--no-record",
                                 "--out", str(out), "--domain-id", str(ros_domain)], cwd=tmp_path, env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while not ((out / "metrics.csv").is_file() and len((out / "metrics.csv").read_text().splitlines()) > 3):
            assert launcher.poll() is None and time.monotonic() < deadline, launcher.stderr.read()
            time.sleep(0.1)
        pids = [launcher.pid] + [int(p) for p in subprocess.run(
            ["pgrep", "-f", f"output_dir:=.*{out}|feedforward_file:=.*{out}"], capture_output=True,
            text=True).stdout.split() if int(p) != launcher.pid]
        assert len(pids) == 4
        listing = {pid: _sockets(pid) for pid in pids}
        assert all(listing.values()), listing
        loopback = ("127.0.0.1", "00000000000000000000000001000000")
        bad = {pid: [s for s in socks if s[1] not in loopback and not s[1].startswith("239.")]
               for pid, socks in listing.items()}
        assert not any(bad.values()), f"sockets off loopback: {bad}"
    finally:
        if launcher.poll() is None:
            os.killpg(launcher.pid, 9)


def test_a_hung_dds_teardown_does_not_keep_a_saved_node_alive():
    """node_main's teardown watchdog: once a node's own shutdown is done, a DDS teardown that does not
    return (Fast DDS can deadlock in destroy_node) ends the process with the run's exit code after
    TEARDOWN_TIMEOUT_S, saying so; a teardown that returns cancels it."""
    import subprocess
    import sys

    code = ("import time, artforms_ros.ros.node_main as m\n"
            "m.TEARDOWN_TIMEOUT_S = 0.3\n"
            "m._teardown_watchdog('artforms_prim', 0)\n"
            "time.sleep(20)\n"
            "print('the teardown returned')\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "the teardown returned" not in p.stdout   # ended by the watchdog
    assert "did not return within 0.3 s" in p.stderr
    code = ("import time, artforms_ros.ros.node_main as m\n"
            "m.TEARDOWN_TIMEOUT_S = 0.3\n"
            "m._teardown_watchdog('x', 3).cancel()\n"
            "time.sleep(1.0)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=50)
    assert p.returncode == 0 and "did not return" not in p.stderr


def test_the_start_up_wait_says_why_when_it_takes_long_and_ends_when_a_node_dies():
    """The wait for the recorder's 'matched' notes once after its note time (a first start
    compiles the kernels), returns when the status comes, and ends at once with the dead node's
    name and log when one dies, however long its bound."""
    from artforms_ros.core.errors import HierarchyError
    from artforms_ros.run.launcher import _wait_for_status

    class Monitor:
        def __init__(self, after):
            self.t_ready = time.monotonic() + after

        def ready_state(self, node):
            assert node == "bag_recorder"
            return "matched" if time.monotonic() >= self.t_ready else "recording"

    class Proc:
        def __init__(self, name, dies_after=None):
            self.name, self.t_dead = name, None if dies_after is None else time.monotonic() + dies_after
            self.node_name = "bag_recorder" if name == "recorder" else name

        def alive(self):
            return self.t_dead is None or time.monotonic() < self.t_dead

        def ended(self):
            return "exited with code 1"

        def log_tail(self):
            return f"<{self.name}'s log>"

    notes = []
    _wait_for_status(Monitor(0.3), Proc("recorder"), ("matched",), 60.0, note=(0.1, lambda: notes.append(1)))
    assert notes == [1]
    _wait_for_status(Monitor(0.0), Proc("recorder"), ("matched",), 60.0, note=(5.0, lambda: notes.append(2)))
    assert notes == [1]                                   # quick: nothing said
    # the dead node's error, not the bound's ("did not report ... within 600 s"): no time is asserted
    with pytest.raises(HierarchyError, match=r"artforms_prim exited with code 1 at start-up:\n<artforms_prim's log>"):
        _wait_for_status(Monitor(1e9), Proc("recorder"), ("matched",), 600.0, also=[Proc("artforms_prim", 0.2)])


def test_task_waits_for_the_nodes_as_long_as_the_launcher_does():
    from artforms_ros.run.launcher import START_TIMEOUT_S, _node_params

    p = _node_params(Path("arm.yaml"), Path("out"), None, {}, segments=5, resume=False, autosave_period=None,
                     recorder_flush_s=None)
    assert p["task_sim"]["startup_timeout"] == START_TIMEOUT_S
    mine = _node_params(Path("arm.yaml"), Path("out"), None, {"task_sim": {"startup_timeout": 30.0}}, segments=5,
                        resume=False, autosave_period=None, recorder_flush_s=None)
    assert mine["task_sim"]["startup_timeout"] == 30.0       # the caller's own value wins


CRASHER = '''"""A node whose construction crashes in native code ({how})."""
import ctypes, os, signal, sys, time
from artforms_ros.ros.node_main import run_node


def build_the_node():
    how = "{how}"
    if how == "segv":
        ctypes.string_at(0)              # a read of address 0: SIGSEGV inside a C call
    if how == "exit":
        raise SystemExit(1)
    time.sleep(60)


sys.exit(run_node(build_the_node, sys.argv, "crasher"))
'''


def _module(tmp_path, name, how):
    (tmp_path / f"{name}.py").write_text(CRASHER.replace("{how}", how))
    return name


def test_a_native_crash_leaves_the_python_stack_in_the_nodes_log(tmp_path, ros_domain):
    """run_node turns faulthandler on: a node killed by SIGSEGV inside a C call has the Python
    stack of the crash (the function it died in) in its log."""
    import signal

    from artforms_ros.run.processes import NodeProcess, node_env

    env = node_env(ros_domain)
    env["PYTHONPATH"] = f"{tmp_path}{os.pathsep}{env['PYTHONPATH']}"
    p = NodeProcess("crasher", _module(tmp_path, "crash_segv", "segv"), {}, tmp_path / "logs" / "crasher.log", env)
    p.proc.wait(timeout=60)
    assert p.poll() == -signal.SIGSEGV, p.log_tail()
    p.stop()
    log = (tmp_path / "logs" / "crasher.log").read_text()
    assert "Segmentation fault" in log and "build_the_node" in log, log


class _FakeProc:
    """A node process as the launcher sees it; ``code`` None while it runs."""

    def __init__(self, name, log_path, code=None):
        self.name, self.log_path, self.code = name, Path(log_path), code
        self.node_name = "bag_recorder" if name == "recorder" else name
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self.log_path.write_text(f"[launcher] {name}\nFatal Python error: Segmentation fault\n")
        self.stopped = False

    def poll(self):
        return self.code

    def alive(self):
        return self.code is None

    def stop(self, grace_s=5.0):
        self.stopped = True
        return self.code

    def ended(self):
        from artforms_ros.run.processes import exit_text

        return exit_text(self.code)

    def log_tail(self):
        return f"<{self.name}'s log>"


def test_a_node_that_crashes_while_the_run_starts_is_started_again_once(tmp_path):
    """StartupRevival: a crash signal (SIGSEGV, SIGABRT, ...) is revived once per node, with the
    node's parameters, the crash log kept beside the new log, a recorder's bag moved aside and
    its status forgotten; a second crash, an exit code, SIGKILL or SIGTERM are not revived."""
    import signal

    from artforms_ros.run.launcher import StartupRevival

    class Monitor:
        def __init__(self):
            self.forgotten = []

        def forget(self, node):
            self.forgotten.append(node)

    started, said = [], []

    def start(name, params, out, env):
        started.append((name, dict(params)))
        return _FakeProc(name, out / "logs" / f"{name}.log")

    out, bag = tmp_path / "run", tmp_path / "bag"
    bag.mkdir()
    (bag / "bag_0.mcap").write_bytes(b"x")
    procs = {"recorder": _FakeProc("recorder", out / "logs" / "recorder.log", -signal.SIGSEGV),
             "artforms_prim": _FakeProc("artforms_prim", out / "logs" / "artforms_prim.log", -signal.SIGABRT),
             "servo_sim": _FakeProc("servo_sim", out / "logs" / "servo_sim.log", 1)}
    params = {"recorder": {"output": str(bag)}, "artforms_prim": {"a": 1}, "servo_sim": {}}
    monitor = Monitor()
    rev = StartupRevival(procs, params, out, {}, monitor, bag, said.append, start=start)
    old = procs["recorder"]
    new = rev.revive(old)
    assert new is procs["recorder"] and new is not old and old.stopped
    assert started == [("recorder", {"output": str(bag)})]
    assert "Segmentation fault" in (out / "logs" / "recorder.crash.log").read_text()
    assert (tmp_path / "bag.crash" / "bag_0.mcap").is_file() and not bag.exists()
    assert monitor.forgotten == ["bag_recorder"]
    assert "recorder was killed by SIGSEGV (signal 11) while the run started" in said[0]
    assert str(out / "logs" / "recorder.crash.log") in said[0] and "bag.crash" in said[0]
    # the same node crashing again, an exit code: not revived
    new.code = -signal.SIGSEGV
    assert rev.revive(new) is None
    assert rev.revive(procs["servo_sim"]) is None
    for sig in (signal.SIGKILL, signal.SIGTERM, signal.SIGINT):
        assert rev.revive(_FakeProc("hand_fk", out / "logs" / "hand_fk.log", -sig)) is None
    assert rev.revive(procs["artforms_prim"]) is procs["artforms_prim"]
    assert [s[0] for s in started] == ["recorder", "artforms_prim"] and set(rev.revived) == {"recorder", "artforms_prim"}


def test_the_start_up_wait_goes_on_with_a_revived_node_and_stops_on_its_second_crash(tmp_path):
    """_wait_for_status with a revival: the recorder crashing while it is waited for is replaced
    and the wait ends when the new one reports; a node of ``also`` likewise; a second crash of the
    same node ends the run with its log."""
    import signal

    from artforms_ros.core.errors import HierarchyError
    from artforms_ros.run.launcher import StartupRevival, _wait_for_status

    class Monitor:
        state = "recording"

        def forget(self, node):
            if node == "bag_recorder":
                self.state = ""

        def ready_state(self, node):
            return self.state if node == "bag_recorder" else ""

    monitor = Monitor()
    crash_next = []

    def start(name, params, out, env):
        p = _FakeProc(name, out / "logs" / f"{name}.log", -signal.SIGSEGV if crash_next else None)
        if not crash_next and name == "recorder":
            monitor.state = "matched"        # the new recorder reports
        return p

    out = tmp_path / "run"
    procs = {"recorder": _FakeProc("recorder", out / "logs" / "recorder.log", -signal.SIGSEGV),
             "artforms_prim": _FakeProc("artforms_prim", out / "logs" / "artforms_prim.log")}
    rev = StartupRevival(procs, {"recorder": {}, "artforms_prim": {}}, out, {}, monitor, None, start=start)
    _wait_for_status(monitor, procs["recorder"], ("matched",), 30.0, also=procs.values(), revival=rev)
    assert set(rev.revived) == {"recorder"} and procs["recorder"].alive()
    crash_next.append(1)                     # PRIM crashes, and so does the one started again
    procs["artforms_prim"].code = -signal.SIGSEGV
    monitor.state = "recording"
    with pytest.raises(HierarchyError, match=r"artforms_prim was killed by SIGSEGV \(signal 11\) at start-up"):
        _wait_for_status(monitor, procs["recorder"], ("matched",), 30.0, also=procs.values(), revival=rev)
    assert set(rev.revived) == {"recorder", "artforms_prim"}


def test_settings_of_the_wrong_type_in_the_parameter_file_stop_the_run_naming_the_file(tmp_path):
    """_from_params_file: joint_names that is not a list of names, an empty hand_type, a file that
    is not a parameter file: HierarchyError naming the file, before anything starts; what the
    arguments give wins over the file."""
    from artforms_ros.core.errors import HierarchyError
    from artforms_ros.run.launcher import _from_params_file

    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    joint_names: shoulder\n    hand_type: point\n")
    with pytest.raises(HierarchyError, match=r"p\.yaml: joint_names must be a list of names"):
        _from_params_file(f, None, None, None, None)
    assert _from_params_file(f, None, ["a", "b"], "/js", None) == (["a", "b"], "/js", "point")
    f.write_text("/**:\n  ros__parameters:\n    hand_type: ''\n")
    with pytest.raises(HierarchyError, match="hand_type must be a name"):
        _from_params_file(f, None, None, None, None)
    f.write_text("- not a parameter file\n")
    with pytest.raises(HierarchyError, match=r"p\.yaml"):
        _from_params_file(f, None, None, None, None)
