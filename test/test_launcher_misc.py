"""Launcher pieces that need no DDS: argument formatting, the launch file, the CLI wiring, and
failure handling (a node that dies at start-up is reported, nothing is left running)."""

from __future__ import annotations

from pathlib import Path

import pytest

from artforms_ros.ros_params import ros_args_for

ROOT = Path(__file__).resolve().parents[1]


def test_ros_args_formatting():
    assert ros_args_for({"__node": "x", "a": 1.5, "b": "p q", "c": [1.0, 2.0], "d": True}) == [
        "--ros-args", "-r", "__node:=x", "-p", "a:=1.5", "-p", 'b:="p q"', "-p", "c:=[1.0, 2.0]", "-p", "d:=true"]


def test_launch_file_is_valid_python():
    src = (ROOT / "launch" / "hierarchy_launch.py").read_text()
    compile(src, "hierarchy_launch.py", "exec")
    assert "generate_launch_description" in src and "OnProcessExit" in src
    for exe in ("servo_sim", "artforms_prim", "task_sim", "artforms_record"):
        assert f'executable="{exe}"' in src


def test_cli_registers_run_and_playback():
    from artforms_ros.cli import build_parser

    p = build_parser()
    a = p.parse_args(["run", "--segments", "5", "--no-record", "--domain-id", "7"])
    assert a.segments == 5 and a.no_record and a.domain_id == 7
    with pytest.raises(SystemExit):
        p.parse_args(["run", "--record", "x", "--no-record"])
    a = p.parse_args(["playback", "b", "--out", "o.npz"])
    assert a.bag == "b" and a.memory is None


def test_node_dying_at_startup_is_reported_and_cleaned_up(tmp_path, ros_domain):
    from artforms_ros.launcher import HierarchyError, run_hierarchy

    bad = tmp_path / "bad.yaml"
    bad.write_text("artforms:\n  acura: 1.0\n")
    with pytest.raises(HierarchyError, match="exited with code 2"):
        run_hierarchy(bad, segments=2, record=False, out_dir=tmp_path / "out", domain_id=ros_domain,
                      progress=False, timeout_s=60, node_params={"servo_sim": {"bogus": 1}})
    import subprocess

    left = subprocess.run(["pgrep", "-f", str(tmp_path)], capture_output=True, text=True).stdout.split()
    assert left == [], f"processes left behind: {left}"
