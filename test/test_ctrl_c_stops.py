"""Ctrl-C of a running hierarchy (rclpy nodes as separate processes), five times in a row through
scripts/ctrl_c_stops.py (the 50-round version of the same script is the measured figure in the
README): every node exits 0 each time, and the memory each stop saves loads intact at the next
start (its vector count never drops across the resumed rounds)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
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
