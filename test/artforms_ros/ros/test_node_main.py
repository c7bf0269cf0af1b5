"""ros.node_main: a node process from the command line: --help starts nothing, wrong --ros-args
give one line and exit 2, SIGINT while stepping exits 0 with what was learned saved."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
MODULES = {"artforms_prim": "artforms_ros.ros.prim_node", "servo_sim": "servo_sim.servo_node",
           "task_sim": "task_sim.task_node"}


def _env():
    # ROS_DOMAIN_ID: the test's leased domain (the ros_domain fixture sets it)
    return dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONPATH=str(ROOT))


def test_help_starts_nothing(tmp_path):
    for name, mod in MODULES.items():
        p = subprocess.run([sys.executable, "-m", mod, "--help"], cwd=tmp_path, capture_output=True, text=True,
                           timeout=60, env=_env())
        assert p.returncode == 0, p.stderr
        assert p.stdout.startswith(f"usage: {name}") and "config_file" in p.stdout
        assert "ready" not in p.stdout + p.stderr and list(tmp_path.iterdir()) == []   # no runs/ directory


def test_wrong_ros_args_give_one_line_and_exit_2(tmp_path):
    """A malformed or unknown --ros-args gave rclpy's traceback; now one FATAL line naming it, and
    nothing else (rcl's own "[ERROR] ... Failed to parse" line before it is dropped)."""
    for args, said in ((["--ros-args", "-p"], "trailing -p flag"), (["--ros-args", "--bogus"], "['--bogus']"),
                       (["--ros-args", "--params-file", str(tmp_path / "none.yaml")], "none.yaml")):
        p = subprocess.run([sys.executable, "-m", MODULES["servo_sim"], *args], cwd=tmp_path, capture_output=True,
                           text=True, timeout=60, env=_env())
        assert p.returncode == 2, p.stderr
        assert "Traceback" not in p.stderr and "[FATAL] servo_sim: the command line's ROS arguments are not valid" \
            in p.stderr and said in p.stderr, p.stderr
        assert len(p.stderr.strip().splitlines()) == 1, p.stderr


def test_sigint_while_stepping_always_exits_zero(tmp_path, ros_domain):
    """rclpy's shutdown race (a KeyboardInterrupt raised inside a take turned into RuntimeError
    by pybind) made about one Ctrl-C in five exit 1; every one must exit 0."""
    from artforms_ros.run.launcher import start_node
    from artforms_ros.run.processes import node_env

    env = node_env(ros_domain)
    codes = []
    for k in range(6):
        out = tmp_path / f"r{k}"
        procs = {"servo_sim": start_node("servo_sim", {}, out, env),
                 "artforms_prim": start_node("artforms_prim", {"output_dir": str(out)}, out, env),
                 "task_sim": start_node("task_sim", {"output_dir": str(out), "segments": 5000}, out, env)}
        try:
            deadline = time.monotonic() + 60
            while not ((out / "metrics.csv").is_file() and len((out / "metrics.csv").read_text().splitlines()) > 2):
                assert time.monotonic() < deadline and all(p.alive() for p in procs.values())
                time.sleep(0.02)
            time.sleep(0.05 * k)
            for p in procs.values():
                p.signal(2)
            codes.append({n: p.proc.wait(timeout=30) for n, p in procs.items()})
        finally:
            for p in procs.values():
                p.stop(grace_s=1)
    assert all(c == {"servo_sim": 0, "artforms_prim": 0, "task_sim": 0} for c in codes), codes


class _Log:
    def __init__(self):
        self.lines: list[str] = []

    def info(self, text: str) -> None:
        self.lines.append(text)


def test_a_slow_warm_up_says_it_is_compiling_and_when_it_is_ready_a_quick_one_nothing():
    from artforms_ros.ros.node_main import warming_up

    quick = _Log()
    with warming_up(quick, "PRIM", after=5.0):
        pass
    assert quick.lines == []
    slow = _Log()
    with warming_up(slow, "the dynamic arm", after=0.05) as w:
        deadline = time.monotonic() + 5.0
        while not slow.lines and time.monotonic() < deadline:   # the announcement comes from its timer
            time.sleep(0.01)
    assert len(slow.lines) == 2 and slow.lines[0].startswith("compiling the dynamic arm's kernels")
    assert slow.lines[1] == f"the dynamic arm's kernels ready after {w.took:.1f} s"
