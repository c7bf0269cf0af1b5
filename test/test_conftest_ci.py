"""The suite's own guard: without rclpy, CI fails at once instead of skipping the node tests."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _pytest_without_rclpy(tmp_path: Path, ci: bool) -> subprocess.CompletedProcess:
    fake = tmp_path / "fake"
    (fake / "rclpy").mkdir(parents=True)
    (fake / "rclpy" / "__init__.py").write_text("raise ImportError('rclpy hidden for this test')\n")
    env = dict(os.environ, PYTHONPATH=f"{fake}{os.pathsep}{ROOT}", CI="true" if ci else "")
    # the whole test directory (files named on the command line are collected whatever the hooks say)
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(ROOT / "test"),
                           "-k", "sequencer"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)


def test_ci_without_rclpy_fails(tmp_path):
    r = _pytest_without_rclpy(tmp_path, ci=True)
    assert r.returncode != 0 and "rclpy is not importable" in r.stdout + r.stderr, r.stdout + r.stderr


def test_without_rclpy_elsewhere_node_files_are_left_out_and_said_so(tmp_path):
    r = _pytest_without_rclpy(tmp_path, ci=False)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "rclpy not importable: node test files are not collected" in r.stdout
    assert "test_nodes_params" not in r.stdout and " passed" in r.stdout
