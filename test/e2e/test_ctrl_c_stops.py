"""Ctrl-C of a running hierarchy (rclpy nodes as separate processes), five times in a row through
scripts/ctrl_c_stops.py (the 50-round version of the same script is the measured figure in the
README): every node exits 0 each time, and the memory each stop saves loads intact at the next
start (its vector count never drops across the resumed rounds)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ROUNDS = 5


def test_five_consecutive_ctrl_c_stops_exit_0_and_keep_the_memory(tmp_path):
    out = tmp_path / "rows.json"
    p = subprocess.run([sys.executable, str(ROOT / "scripts" / "ctrl_c_stops.py"), "--rounds", str(ROUNDS),
                        "--json", str(out)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-4000:]
    rows = json.loads(out.read_text())
    assert len(rows) == ROUNDS and all(r["ok"] for r in rows), rows
    assert all(c == 0 for r in rows for c in r["codes"].values())
    assert len({name for r in rows for name in r["codes"]}) == 3
    vectors = [r["memory_vectors"] for r in rows]
    assert vectors[0] > 0 and vectors == sorted(vectors), vectors      # loaded at each start, grown on
    assert all(r["segments"] >= 1 for r in rows)                         # stopped while running
    assert f"{ROUNDS}/{ROUNDS} rounds passed" in p.stdout


#: A node process whose Ctrl-C lands at a chosen moment of run_node's start-up (``where``): after
#: run_node has put its SIGINT handler in place and before rclpy.init installs rclpy's (the
#: transport set-up runs in between), or while the node is being built (rclpy's handler is in
#: place then). Its node has a timer, as every node here: a lost stop spins it forever.
EARLY_STOP = r"""
import os, signal, sys
import artforms_ros.ros.dds as dds
from artforms_ros.ros.node_main import run_node
from rclpy.node import Node

where = sys.argv[1]
apply = dds.apply_fastdds_env

def ctrl_c_before_rclpy_init():
    os.kill(os.getpid(), signal.SIGINT)
    apply()

if where == "before_init":
    dds.apply_fastdds_env = ctrl_c_before_rclpy_init

class Probe(Node):
    def __init__(self):
        super().__init__("early_stop_probe")
        self.create_timer(0.05, lambda: None)
        if where == "while_building":
            os.kill(os.getpid(), signal.SIGINT)

    def on_shutdown(self):
        print("on_shutdown ran", flush=True)

sys.exit(run_node(Probe, [sys.argv[0]], "early_stop_probe"))
"""


import pytest  # noqa: E402


@pytest.mark.parametrize("where", ["before_init", "while_building"])
def test_a_ctrl_c_during_start_up_stops_the_node_with_exit_0(where, ros_domain, tmp_path):
    """A Ctrl-C recorded by run_node's handler before rclpy's handler exists used to be lost: the
    node then started and spun until killed (the servo_sim that outlived its SIGINT). Now
    run_node honours it: nothing is built (before init) or the node is shut down as after any
    Ctrl-C, and the process exits 0 without a traceback."""
    import os

    from artforms_ros.run.processes import node_env

    script = tmp_path / "early_stop.py"
    script.write_text(EARLY_STOP)
    env = dict(node_env(ros_domain), PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    try:
        p = subprocess.run([sys.executable, str(script), where], env=env, capture_output=True, text=True,
                           timeout=60)
    except subprocess.TimeoutExpired as e:
        raise AssertionError(f"the node outlived its Ctrl-C ({where}): {e.stdout!r} {e.stderr!r}") from None
    assert p.returncode == 0 and "Traceback" not in p.stderr, (p.returncode, p.stdout, p.stderr)
    assert ("on_shutdown ran" in p.stdout) == (where == "while_building"), p.stdout


def test_a_ctrl_c_while_the_nodes_are_stopped_lets_the_stopping_finish(tmp_path, ros_domain, monkeypatch):
    """A Ctrl-C that lands while ``artforms run`` stops its nodes (TASK has finished) does not cut
    the stopping short (before: the KeyboardInterrupt left the monitor's rclpy context and the
    domain lease behind, and the process aborted at exit, code 134): every node is stopped, the
    run says what it holds and ends as interrupted (KeyboardInterrupt: exit 130)."""
    import io
    import os
    import signal

    import artforms_ros.run.launcher as launcher

    stop_all = launcher._stop_all
    seen: dict = {}

    def ctrl_c_then_stop(procs, grace_s):
        os.kill(os.getpid(), signal.SIGINT)      # delivered at once, in this (the main) thread
        seen["codes"] = stop_all(procs, grace_s)
        seen["alive"] = [n for n, p in procs.items() if p.alive()]
        return seen["codes"]

    monkeypatch.setattr(launcher, "_stop_all", ctrl_c_then_stop)
    out = io.StringIO()
    before = signal.getsignal(signal.SIGINT)   # SIG_IGN when pytest runs as a background job
    with pytest.raises(KeyboardInterrupt):
        launcher.run_hierarchy("seed_3joint_chained", segments=3, record=False, out_dir=tmp_path / "run",
                               domain_id=ros_domain, stream=out, progress_bar=False, timeout_s=120)
    text = out.getvalue()
    assert seen["alive"] == [] and set(seen["codes"]) == {"task_sim", "artforms_prim", "servo_sim"}, seen
    assert seen["codes"]["artforms_prim"] in (0, -signal.SIGINT), seen
    assert "stopping the nodes already" in text, text
    assert "interrupted: 3 segments in metrics.csv" in text, text
    assert (tmp_path / "run" / "summary.json").is_file() and (tmp_path / "run" / "memory.npz").is_file()
    assert signal.getsignal(signal.SIGINT) is before   # the handlers are restored
