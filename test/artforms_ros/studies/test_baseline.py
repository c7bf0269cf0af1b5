import json

import numpy as np
import pytest

from artforms_ros.studies.baseline import run_dls_experiment
from artforms_ros.cli.main import main
from artforms_ros.core.config import load_config


def test_dls_experiment_completes_with_straight_paths(config_dir):
    cfg = load_config(config_dir / "seed_3joint_chained.yaml")
    rows = run_dls_experiment(cfg, 16)
    assert all(r.completed for r in rows)
    assert np.mean([r.hand_effort for r in rows]) < 0.1


def test_cli_experiment_writes_every_output(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["experiment", "--config", "seed_3joint_chained.yaml", "--segments", "24", "--out", str(out),
                 "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    for k in ("segments", "completed_segments", "memory_vectors", "memory_fraction", "heuristic_steps_last_100",
              "postural_error_last_100", "hand_effort_last_100", "slew_rate_last_100", "steps_per_second",
              "wall_time_s"):
        assert k in summary
    assert summary["segments"] == 24
    for f in ("metrics.csv", "metrics.png", "postures.png", "memory.npz"):
        assert (out / f).stat().st_size > 0
    assert len((out / "metrics.csv").read_text().splitlines()) == 25


def test_cli_reports_config_errors_clearly(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("artforms:\n  num_joints: 3\n  memsize: -1\n")
    assert main(["experiment", "--config", str(bad), "--segments", "2", "--out", str(tmp_path / "o")]) == 2
    assert "memsize" in capsys.readouterr().err


def test_cli_compare_prints_both_columns(capsys):
    assert main(["compare", "--segments", "16", "--window", "8"]) == 0
    out = capsys.readouterr().out
    assert "ARTFORMS" in out and "DLS" in out and "hand_effort" in out


def test_bench_quick_reports_every_figure(capsys):
    assert main(["bench", "--quick", "--json", "--no-dds"]) == 0
    res = json.loads(capsys.readouterr().out)
    for k in ("cmac_rectangular_compiled_lookup_us", "cmac_rectangular_compiled_in_loop_lookup_learn_us",
              "cmac_tapered_numpy_lookup_learn_us", "planner_3joint_trained_steps_per_second",
              "planner_9joint_trained_steps_per_second", "dls_step_3joint_us", "servo_9joint_1khz_realtime_factor"):
        assert res[k] > 0, k


def test_comparison_start_postures(config_dir):
    from artforms_ros.studies.baseline import start_posture_deg

    cfg = load_config(config_dir / "seed_9joint_uncurl.yaml")
    assert start_posture_deg(cfg, "folded") == [90.0] + [30.0, 200.0] * 4
    assert start_posture_deg(cfg, "curvate") == [90.0] + [150.0] * 8
    assert start_posture_deg(cfg, "config") == cfg["home_posture_deg"]


def test_cli_compare_starts_and_gains(capsys):
    assert main(["compare", "--segments", "8", "--window", "4", "--start", "curvate", "folded", "--null-gain", "0.1",
                 "--limit-gain", "0.05", "--ratchet", "off"]) == 0
    out = capsys.readouterr().out
    assert "curvate start" in out and "folded start" in out and "null-space gain 0.1" in out
    assert out.count("reached, fraction of all 8 segments") == 2
