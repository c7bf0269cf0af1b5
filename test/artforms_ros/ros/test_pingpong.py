"""The transport's reference (``artforms bench``): a ping-pong between two processes over DDS on
this machine, and the profile every node process writes when ``ARTFORMS_PROFILE`` is set."""

from __future__ import annotations

import pstats
import signal
import subprocess
import sys
import time

from artforms_ros.ros.node_main import PROFILE_ENV
from artforms_ros.run.processes import node_env


def test_a_node_process_writes_its_profile_when_asked(tmp_path):
    """With ARTFORMS_PROFILE=DIR a node's spin runs under cProfile and DIR/<node>_<pid>.pstats is
    written when it stops (here by Ctrl-C); without it nothing is written."""
    env = node_env(233 - 1)
    env[PROFILE_ENV] = str(tmp_path / "prof")
    p = subprocess.Popen([sys.executable, "-m", "artforms_ros.ros.pingpong"], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 30
        line = ""
        while "echoing" not in line and time.monotonic() < deadline:
            line = p.stdout.readline()
            if not line and p.poll() is not None:
                break
        assert "echoing" in line, line
        p.send_signal(signal.SIGINT)
        assert p.wait(timeout=20) == 0
    finally:
        if p.poll() is None:
            p.kill()
    files = list((tmp_path / "prof").glob("artforms_pingpong_echo_*.pstats"))
    assert len(files) == 1, files
    assert pstats.Stats(str(files[0])).total_calls > 0


def test_bench_profile_writes_where_each_node_process_spends_its_time(tmp_path):
    """`artforms bench --profile DIR`: one short hierarchy run with every node under cProfile;
    profile.md has a section per node process with its time per planning step."""
    from artforms_ros.studies.bench import profile_hierarchy

    s = profile_hierarchy(tmp_path, plant="kinematic", record=False, segments=6)
    assert s["profile_steps"] > 0
    text = (tmp_path / "profile.md").read_text()
    for node in ("artforms_prim", "servo_sim", "task_sim"):
        assert f"## {node} (" in text and s[f"profile_{node}_us_per_step"] > 0, node
        assert list(tmp_path.glob(f"{node}_*.pstats")) and list(tmp_path.glob(f"{node}_*.txt"))


def test_bench_refuses_no_dds_with_dds_only():
    import pytest

    from artforms_ros.cli.main import main

    with pytest.raises(SystemExit) as e:
        main(["bench", "--no-dds", "--dds-only"])
    assert "exclude each other" in str(e.value)
