"""bags.cli: `artforms bag check` and `artforms bag recover`."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import yaml

from artforms_ros import bags


def test_bag_cli_check_and_recover(sample: Path, tmp_path: Path, capsys):
    from artforms_ros.cli.main import main

    assert main(["bag", "check", str(sample)]) == 0
    assert main(["bag", "info", str(sample)]) == 0
    assert "joint_states" in capsys.readouterr().out
    bad = tmp_path / "bad"
    shutil.copytree(sample, bad)
    with open(bad / "run1_0.mcap", "ab") as fh:
        fh.write(b"\x00garbage" * 50)
    (bad / "metadata.yaml").unlink()
    assert main(["bag", "check", str(bad)]) == 1
    out = capsys.readouterr().out
    assert "no metadata.yaml" in out and "NOT OK" in out
    assert main(["bag", "recover", str(bad)]) == 0
    assert bags.check_bag(tmp_path / "bad_recovered").ok
    assert main(["bag", "recover", str(bad)]) == 2  # refuses to overwrite
    assert "exists already" in capsys.readouterr().err
    empty = tmp_path / "e.mcap"
    empty.write_bytes(b"")
    assert main(["bag", "info", str(empty)]) == 2
    assert "empty (0 bytes)" in capsys.readouterr().err
